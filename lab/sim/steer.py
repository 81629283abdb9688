"""The ``steer-walk`` scenario kind: a gait walked at a target under closed-loop heading control.

Robot side ``[steer]`` (:class:`behaviors.steer_walk.SteerWalkConfig` plus ``gait``); world side
either ``[steer_timing]`` (:class:`fieldsim.steering.SteeredTraversalDriver`: timed traversals
put down off-axis, the L1 task's ``steer = true``) or ``[approach]``
(:class:`fieldsim.steering.BallApproachDriver`: walk at a ball placed off the robot's axis).
The robot finds its way by vision, so ``[world]`` needs ``camera = true``.
"""

from __future__ import annotations

from pathlib import Path

from ers7.errors import ConfigError
from ers7.validation import Integer, Number, Text, check_table, located

_NUM = Number()
STEER_KEYS = {"gait": Text(), "target": Text(), "speed_fraction": _NUM, "heading_gain": _NUM, "max_turn_deg": _NUM,
              "stand_s": _NUM, "lost_s": _NUM, "scan_pan_deg": _NUM, "head_nod_up_rad": _NUM}
STEER_TIMING_KEYS = {"start_line_x_mm": _NUM, "finish_line_x_mm": _NUM, "lane_y_mm": _NUM,
                     "gate_half_width_mm": _NUM, "off_course_mm": _NUM, "heading_offset_deg": _NUM,
                     "heading_sd_deg": _NUM, "traversals": Integer(lo=1, hi=10_000), "warmup_mm": _NUM,
                     "max_traversal_s": Number(0.0, 1e7, lo_open=True), "max_attempts": Integer(lo=1, hi=10_000),
                     "turned_tol_deg": _NUM}
APPROACH_KEYS = {"reach_mm": _NUM, "max_time_s": _NUM, "facing_deg": _NUM}
TABLES = ("steer", "steer_timing", "approach")


def _gait(sc, name):
    """A shipped gait's name or a gait file's path (relative to the scenario if not found)."""
    from runtime.motion import GAITS_DIR, load_gait

    gp = Path(str(name))
    if not gp.suffix:
        gp = GAITS_DIR / f"{name}.toml"
    elif not gp.is_absolute() and not gp.exists():
        gp = sc.path.parent / gp
    return load_gait(gp)


def steer_settings(sc, gait_override: str | Path | None = None) -> dict:
    """``{"gait": GaitParams, "config": SteerWalkConfig}`` from ``[steer]``; raises ``ConfigError``."""
    from behaviors.steer_walk import SteerWalkConfig

    t = dict(check_table(sc.where("steer"), None, sc.data.get("steer", {}), STEER_KEYS))
    gait = _gait(sc, gait_override if gait_override is not None else t.pop("gait", "kohl_stone_initial"))
    t.pop("gait", None)
    kw = {k: (v if k == "target" else float(v)) for k, v in t.items()}
    with located(sc.where("steer")):
        return {"gait": gait, "config": SteerWalkConfig(**kw)}


def _world_table(sc) -> tuple[str, dict]:
    have = [k for k in ("steer_timing", "approach") if k in sc.data]
    if len(have) != 1:
        raise ConfigError(f"{sc.path}: a steer-walk scenario needs exactly one of [steer_timing] or [approach]"
                          f" (has {', '.join(have) or 'neither'})")
    key = have[0]
    t = check_table(sc.where(key), None, sc.data[key], STEER_TIMING_KEYS if key == "steer_timing" else APPROACH_KEYS)
    return key, {k: (v if k in ("traversals", "max_attempts") else float(v)) for k, v in t.items()}


def make_driver(sc, world, rng):
    """The world side of a steer-walk scenario; raises ``ConfigError`` naming a bad value."""
    from fieldsim.steering import BallApproachDriver, SteeredTraversalDriver

    key, kw = _world_table(sc)
    if key == "approach":
        if "ball" not in sc.world:
            raise ConfigError(f"{sc.path}: [approach] needs a ball placed in [world]")
        with located(sc.where("approach")):
            return BallApproachDriver(world, **kw)
    kw.setdefault("max_attempts", kw.get("traversals", 3))
    with located(sc.where("steer_timing")):
        return SteeredTraversalDriver(world, rng, **kw)


def check(sc) -> None:
    """Validate a steer-walk scenario now, not half-way through a run."""
    if sc.world.get("type") != "field" or not sc.world.get("camera", False):
        raise ConfigError(f"{sc.path}: a steer-walk scenario needs [world] type = \"field\" and camera = true "
                          f"(the robot steers by vision)")
    steer_settings(sc)
    _world_table(sc)


def make_controller(sc, gait, ring):
    """The robot side: the steered walk, seeing through the camera ``ring``."""
    from behaviors.steer_walk import SteerWalkController
    from runtime.percept_source import WorldModelPercepts
    from runtime.perception import Perception

    if ring is None:
        raise ConfigError("a steer-walk scenario needs the camera's frame ring")
    s = steer_settings(sc, gait)
    return SteerWalkController(s["gait"], WorldModelPercepts(Perception(ring)), config=s["config"])
