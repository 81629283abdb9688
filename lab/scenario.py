"""Scenario files (``scenarios/*.toml``): what the world holds and what the robot is asked to do.

A scenario has a ``[scenario]`` table (name, kind, limits), a ``[world]`` table read by the body
side (``fieldsim``) and robot-side tables read by the runtime.  Unknown keys are refused with
their name, so a typo never silently changes an experiment.  This module knows the ``posture``
kind; later kinds add their own tables.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ers7.errors import ConfigError

KINDS = ("posture", "walk", "acquire", "gait-trial", "steer-walk")
WORLD_TYPES = ("empty", "field")
WALK_KEYS = {"gait", "speed_fraction", "turn_deg", "stand_s"}
TIMING_KEYS = {"start_line_x_mm", "finish_line_x_mm", "lane_y_mm", "traversals", "run_up_mm",
               "heading_sd_deg", "max_traversal_s", "max_attempts"}


@dataclass(frozen=True)
class Scenario:
    name: str
    kind: str
    description: str
    path: Path
    max_robot_time_s: float
    world: dict
    data: dict  # the whole parsed file, for the kind-specific readers

    @property
    def max_ticks(self) -> int:
        from ers7 import spec

        return int(math.ceil(self.max_robot_time_s / spec.TICK_S))


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(allowed))}")


def load_scenario(path: str | Path) -> Scenario:
    """Parse and validate a scenario file; raises ``ConfigError`` naming the bad key or value."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"scenario file {str(p)!r} does not exist") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"scenario file {str(p)!r} is not valid TOML: {e}") from e
    _check_keys(data, {"scenario", "world", "poses", "keyframes", "walk", "timing", "faults", "acquire",
                       "gait_trial", "experimenter", "steer", "steer_timing", "approach"}, str(p))
    sc = data.get("scenario")
    if not isinstance(sc, dict):
        raise ConfigError(f"{p}: missing [scenario] table")
    _check_keys(sc, {"name", "kind", "description", "max_robot_time_s"}, f"{p} [scenario]")
    kind = sc.get("kind")
    if kind not in KINDS:
        raise ConfigError(f"{p} [scenario]: kind {kind!r} is not valid; valid: {', '.join(KINDS)}")
    limit = sc.get("max_robot_time_s", 60.0)
    if not isinstance(limit, (int, float)) or not (0 < limit < 1e7):
        raise ConfigError(f"{p} [scenario]: max_robot_time_s = {limit!r} must be a positive number of seconds")
    world = data.get("world", {"type": "empty"})
    _check_keys(world, {"type", "start_pose", "robot", "ball", "camera", "battery_s"}, f"{p} [world]")
    if world.get("camera", False) and world.get("type") != "field":
        raise ConfigError(f"{p} [world]: camera = true needs type = \"field\" (there is nothing to see)")
    if world.get("type", "empty") not in WORLD_TYPES:
        raise ConfigError(f"{p} [world]: type {world.get('type')!r} is not valid; valid: {', '.join(WORLD_TYPES)}")
    for key, fields in (("robot", {"x_mm", "y_mm", "heading_deg"}), ("ball", {"x_mm", "y_mm"})):
        if key in world:
            if world.get("type") != "field":
                raise ConfigError(f"{p} [world]: {key} placement needs type = \"field\"")
            _check_keys(world[key], fields, f"{p} [world.{key}]")
            for f, v in world[key].items():
                _number(v, f"{p} [world.{key}] {f}")
    scenario = Scenario(name=str(sc.get("name", p.stem)), kind=kind, description=str(sc.get("description", "")),
                        path=p, max_robot_time_s=float(limit), world=world, data=data)
    if kind == "posture":
        posture_script(scenario)  # validate now, not half-way through a run
    elif kind == "walk":
        if world.get("type") != "field":
            raise ConfigError(f"{p}: a walk scenario needs [world] type = \"field\"")
        walk_settings(scenario)
        timing_settings(scenario)
    elif kind in ("acquire", "gait-trial"):
        if world.get("type") != "field" or not world.get("camera", False):
            raise ConfigError(f"{p}: a {kind} scenario needs [world] type = \"field\" and camera = true "
                              f"(the robot finds its way by vision)")
        trial_settings(scenario)
        experimenter_settings(scenario)
    elif kind == "steer-walk":
        from lab import steer

        steer.check(scenario)
    start_pose_rad(scenario)
    bus_faults(scenario)
    return scenario


ACQUIRE_KEYS = {"gait", "policy", "capture_sensor", "trials", "trial_timeout_s", "default_kick"}
GAIT_TRIAL_KEYS = {"gait", "landmark_a", "landmark_b", "traversals", "start_dist_mm", "finish_dist_mm"}
EXPERIMENTER_KEYS = {"random_start", "margin_mm", "stuck_ball_s", "swap_after_s"}
POLICY4_KEYS = {"slowdown_dist_mm", "slowdown_factor", "capture_angle_deg", "capture_dist_mm"}


def _gait(sc: Scenario, name) -> "object":
    from runtime.motion import GAITS_DIR, load_gait

    gp = Path(str(name))
    if not gp.suffix:
        gp = GAITS_DIR / f"{name}.toml"
    elif not gp.is_absolute() and not gp.exists():
        gp = sc.path.parent / gp
    return load_gait(gp)


def trial_settings(sc: Scenario, gait_override=None) -> dict:
    """The robot-side settings of an ``acquire`` or ``gait-trial`` scenario, validated."""
    key, allowed = ("acquire", ACQUIRE_KEYS) if sc.kind == "acquire" else ("gait_trial", GAIT_TRIAL_KEYS)
    t = dict(sc.data.get(key, {}))
    _check_keys(t, allowed, f"{sc.path} [{key}]")
    out = {"gait": _gait(sc, gait_override if gait_override is not None else t.pop("gait", "kohl_stone_learned"))}
    t.pop("gait", None)
    if sc.kind == "acquire":
        from behaviors.acquisition_policy import AcquisitionPolicy4, AcquisitionPolicy5

        pol = dict(t.pop("policy", {"slowdown_dist_mm": 200.0, "slowdown_factor": 0.8, "capture_angle_deg": 15.0,
                                     "capture_dist_mm": 110.0, "turn_cutoff_deg": 90.0}))
        _check_keys(pol, POLICY4_KEYS | {"turn_cutoff_deg"}, f"{sc.path} [acquire.policy]")
        missing = sorted(POLICY4_KEYS - set(pol))
        if missing:
            raise ConfigError(f"{sc.path} [acquire.policy]: missing {missing[0]!r}")
        vals = {k: _number(v, f"{sc.path} [acquire.policy] {k}") for k, v in pol.items()}
        try:
            out["policy"] = AcquisitionPolicy5(**vals) if "turn_cutoff_deg" in vals else AcquisitionPolicy4(**vals)
        except ValueError as e:
            raise ConfigError(f"{sc.path} [acquire.policy]: {e}") from e
    out.update(t)
    return out


def experimenter_settings(sc: Scenario) -> dict:
    e = dict(sc.data.get("experimenter", {}))
    _check_keys(e, EXPERIMENTER_KEYS, f"{sc.path} [experimenter]")
    return e


FAULT_KEYS = {"drop_rate", "corrupt_rate", "latency_ticks", "jitter_ticks", "silences", "camera_loss_rate",
              "camera_corrupt_rate"}


def bus_faults(sc: Scenario):
    """The ``[faults]`` table as :class:`fieldsim.faults.BusFaults` (all zero when absent)."""
    from fieldsim.faults import BusFaults

    f = dict(sc.data.get("faults", {}))
    _check_keys(f, FAULT_KEYS, f"{sc.path} [faults]")
    sil = f.pop("silences", [])
    if not isinstance(sil, list):
        raise ConfigError(f"{sc.path} [faults] silences = {sil!r} must be a list of [start_s, duration_s]")
    silences = []
    for s in sil:
        if not (isinstance(s, list) and len(s) == 2):
            raise ConfigError(f"{sc.path} [faults] silence {s!r} must be [start_s, duration_s]")
        silences.append((_number(s[0], f"{sc.path} [faults] silence start"),
                         _number(s[1], f"{sc.path} [faults] silence duration")))
    return BusFaults(silences=tuple(silences), **f)


def _number(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where} = {v!r} is not a finite number")
    return float(v)


def walk_settings(sc: Scenario, gait_override: str | Path | None = None) -> dict:
    """The robot-side walk settings, with the gait loaded (a shipped name or a TOML path)."""
    w = dict(sc.data.get("walk", {}))
    _check_keys(w, WALK_KEYS, f"{sc.path} [walk]")
    gait = gait_override if gait_override is not None else w.get("gait", "kohl_stone_initial")
    out = {"gait": _gait(sc, gait)}
    for key, default in (("speed_fraction", 1.0), ("turn_deg", 0.0), ("stand_s", 1.0)):
        out[key] = _number(w.get(key, default), f"{sc.path} [walk] {key}")
    return out


def timing_settings(sc: Scenario) -> dict:
    """The world-side traversal timing of a walk scenario (see fieldsim.drivers.TraversalDriver)."""
    t = dict(sc.data.get("timing", {}))
    _check_keys(t, TIMING_KEYS, f"{sc.path} [timing]")
    out = {}
    for k, v in t.items():
        out[k] = int(_number(v, f"{sc.path} [timing] {k}")) if k in ("traversals", "max_attempts") \
            else _number(v, f"{sc.path} [timing] {k}")
    return out


def _poses(sc: Scenario) -> dict[str, tuple[float, ...]]:
    from runtime.posture import pose_from_degrees

    raw = sc.data.get("poses", {})
    out: dict[str, tuple[float, ...]] = {}

    def resolve(name: str, chain: tuple[str, ...] = ()) -> tuple[float, ...]:
        if name in out:
            return out[name]
        if name not in raw:
            raise ConfigError(f"{sc.path}: pose {name!r} is not defined; defined: {', '.join(sorted(raw))}")
        if name in chain:
            raise ConfigError(f"{sc.path}: pose {name!r} is its own base ({' -> '.join(chain + (name,))})")
        table = dict(raw[name])
        base_name = table.pop("base", None)
        base = resolve(base_name, chain + (name,)) if base_name is not None else None
        out[name] = pose_from_degrees(name, table, base)
        return out[name]

    for n in raw:
        resolve(n)
    return out


def start_pose_rad(sc: Scenario) -> tuple[float, ...] | None:
    """The body's joint angles at tick 0, or None for all zeros."""
    name = sc.world.get("start_pose")
    if name is None:
        return None
    poses = _poses(sc)
    if name not in poses:
        raise ConfigError(f"{sc.path} [world]: start_pose {name!r} is not defined; defined: {', '.join(sorted(poses))}")
    return poses[name]


def posture_script(sc: Scenario):
    """The robot-side script of a ``posture`` scenario."""
    from runtime.posture import Keyframe, PostureScript

    poses = _poses(sc)
    frames = []
    for i, kf in enumerate(sc.data.get("keyframes", [])):
        _check_keys(kf, {"pose", "move_s", "hold_s", "name"}, f"{sc.path} keyframe {i + 1}")
        pose = kf.get("pose")
        if pose not in poses:
            raise ConfigError(f"{sc.path} keyframe {i + 1}: pose {pose!r} is not defined; "
                              f"defined: {', '.join(sorted(poses))}")
        frames.append(Keyframe(name=str(kf.get("name", pose)), pose_rad=poses[pose],
                               move_s=float(kf.get("move_s", 1.0)), hold_s=float(kf.get("hold_s", 0.0))))
    return PostureScript(frames)
