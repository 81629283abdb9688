"""The ``steer-walk`` scenario kind: a gait walked at a target under closed-loop heading control.

Robot side ``[steer]`` (:class:`behaviors.steer_walk.SteerWalkConfig` plus ``gait``); world side
either ``[steer_timing]`` (:class:`fieldsim.steering.SteeredTraversalDriver`: timed traversals
put down off-axis, the L1 task's ``steer = true``) or ``[approach]``
(:class:`fieldsim.steering.BallApproachDriver`: walk at a ball placed off the robot's axis).
The robot finds its way by vision, so ``[world]`` needs ``camera = true``.
"""

from __future__ import annotations

import math
from pathlib import Path

from ers7.errors import ConfigError

STEER_KEYS = {"gait", "target", "speed_fraction", "heading_gain", "max_turn_deg", "stand_s", "lost_s",
              "scan_pan_deg", "head_nod_up_rad"}
STEER_TIMING_KEYS = {"start_line_x_mm", "finish_line_x_mm", "lane_y_mm", "gate_half_width_mm", "off_course_mm",
                     "heading_offset_deg", "heading_sd_deg", "traversals", "warmup_mm", "max_traversal_s",
                     "max_attempts", "turned_tol_deg"}
APPROACH_KEYS = {"reach_mm", "max_time_s", "facing_deg"}
TABLES = ("steer", "steer_timing", "approach")


# lab.scenario imports this module to validate a steer-walk scenario, so its helpers are not
# imported back (no cycle); these three are theirs in small.
def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(allowed))}")


def _number(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where} = {v!r} is not a finite number")
    return float(v)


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

    t = dict(sc.data.get("steer", {}))
    _check_keys(t, STEER_KEYS, f"{sc.path} [steer]")
    gait = _gait(sc, gait_override if gait_override is not None else t.pop("gait", "kohl_stone_initial"))
    t.pop("gait", None)
    kw = {k: (v if k == "target" else _number(v, f"{sc.path} [steer] {k}")) for k, v in t.items()}
    try:
        return {"gait": gait, "config": SteerWalkConfig(**kw)}
    except ConfigError as e:
        raise ConfigError(f"{sc.path} [steer]: {e}") from e


def _world_table(sc) -> tuple[str, dict]:
    have = [k for k in ("steer_timing", "approach") if k in sc.data]
    if len(have) != 1:
        raise ConfigError(f"{sc.path}: a steer-walk scenario needs exactly one of [steer_timing] or [approach]"
                          f" (has {', '.join(have) or 'neither'})")
    key = have[0]
    t = dict(sc.data[key])
    _check_keys(t, STEER_TIMING_KEYS if key == "steer_timing" else APPROACH_KEYS, f"{sc.path} [{key}]")
    out = {}
    for k, v in t.items():
        n = _number(v, f"{sc.path} [{key}] {k}")
        if k in ("traversals", "max_attempts"):
            if n != int(n):
                raise ConfigError(f"{sc.path} [{key}] {k} = {v!r} is not a whole number")
            n = int(n)
        out[k] = n
    return key, out


def make_driver(sc, world, rng):
    """The world side of a steer-walk scenario; raises ``ConfigError`` naming a bad value."""
    from fieldsim.steering import BallApproachDriver, SteeredTraversalDriver

    key, kw = _world_table(sc)
    if key == "approach":
        if "ball" not in sc.world:
            raise ConfigError(f"{sc.path}: [approach] needs a ball placed in [world]")
        return BallApproachDriver(world, **kw)
    kw.setdefault("max_attempts", kw.get("traversals", 3))
    try:
        return SteeredTraversalDriver(world, rng, **kw)
    except ConfigError as e:
        raise ConfigError(f"{sc.path} [steer_timing]: {e}") from e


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
