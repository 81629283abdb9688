"""Scenario files (``scenarios/*.toml``): what the world holds and what the robot is asked to do.

A scenario has a ``[scenario]`` table (name, kind, limits), a ``[world]`` table read by the body
side (``fieldsim``) and robot-side tables read by the runtime.  Unknown keys are refused with
their name, so a typo never silently changes an experiment.  This module knows the ``posture``
kind; later kinds add their own tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ers7.errors import ConfigError
from ers7.validation import (Bool, Integer, Items, Number, Table, Text, Where, check_number, check_table,
                             check_text, located, read_toml)

KINDS = ("posture", "walk", "acquire", "gait-trial", "steer-walk")
WORLD_TYPES = ("empty", "field")
CAPTURE_SENSORS = ("head_tilt", "chest_ir")

_SECONDS = Number(lo=0.0, lo_open=True, hi=1e7)  # a duration that must pass: > 0, finite
_POS_MM = Number(lo=-1e5, hi=1e5)                 # a place on (or near) the field, mm
_RATE = Number(lo=0.0, hi=1.0)                    # a probability

# One spec per table (ers7.validation): type and bounds of every key a scenario may hold; what
# depends on several keys or on the field is checked by the value objects, inside located().
SCENARIO_KEYS = {"name": Text(), "kind": Text(KINDS), "description": Text(empty=True), "max_robot_time_s": _SECONDS}
WORLD_KEYS = {"type": Text(WORLD_TYPES), "start_pose": Text(), "camera": Bool(), "battery_s": _SECONDS,
              "robot": Table({"x_mm": _POS_MM, "y_mm": _POS_MM, "heading_deg": Number(-360.0, 360.0)}),
              "ball": Table({"x_mm": _POS_MM, "y_mm": _POS_MM}, required=("x_mm", "y_mm"))}
WALK_KEYS = {"gait": Text(), "speed_fraction": Number(-1.0, 1.0), "turn_deg": Number(-90.0, 90.0),
             "stand_s": Number(0.0, 1e6)}
TIMING_KEYS = {"start_line_x_mm": _POS_MM, "finish_line_x_mm": _POS_MM, "lane_y_mm": _POS_MM,
               "traversals": Integer(lo=1, hi=10_000), "run_up_mm": Number(0.0, 1e5),
               "heading_sd_deg": Number(0.0, 45.0), "max_traversal_s": _SECONDS,
               "max_attempts": Integer(lo=1, hi=10_000)}
POLICY4_KEYS = {"slowdown_dist_mm", "slowdown_factor", "capture_angle_deg", "capture_dist_mm"}
POLICY_SPEC = Table({k: Number() for k in POLICY4_KEYS | {"turn_cutoff_deg"}}, required=tuple(sorted(POLICY4_KEYS)))
ACQUIRE_KEYS = {"gait": Text(), "policy": POLICY_SPEC, "capture_sensor": Text(CAPTURE_SENSORS),
                "trials": Integer(lo=1, hi=100_000), "trial_timeout_s": _SECONDS,
                "default_kick": Text(("left", "right"))}
GAIT_TRIAL_KEYS = {"gait": Text(), "landmark_a": Text(), "landmark_b": Text(),
                   "traversals": Integer(lo=1, hi=10_000), "start_dist_mm": Number(0.0, 1e5, lo_open=True),
                   "finish_dist_mm": Number(0.0, 1e5, lo_open=True)}
EXPERIMENTER_KEYS = {"random_start": Bool(), "margin_mm": Number(0.0, 1e4), "stuck_ball_s": _SECONDS,
                     "swap_after_s": Number(0.0, 1e7)}
FAULT_KEYS = {"drop_rate": _RATE, "corrupt_rate": _RATE, "camera_loss_rate": _RATE, "camera_corrupt_rate": _RATE,
              "latency_ticks": Integer(lo=0, hi=1000), "jitter_ticks": Integer(lo=0, hi=1000),
              "silences": Items(Items(Number(0.0, 1e7), length=2, what="[start_s, duration_s]"),
                                what="a list of [start_s, duration_s]")}
KEYFRAME_KEYS = {"pose": Text(), "move_s": Number(0.0, 1e6), "hold_s": Number(0.0, 1e6), "name": Text()}
#: the tables a scenario may hold, by key; kind-specific ones are checked when their kind reads them
TOP_KEYS = {"scenario": Table(SCENARIO_KEYS, required=("kind",)), "world": Table(WORLD_KEYS),
            "poses": Table(), "keyframes": Items(Table(KEYFRAME_KEYS), what="a list of [[keyframes]] tables"),
            "walk": Table(WALK_KEYS), "timing": Table(TIMING_KEYS), "faults": Table(FAULT_KEYS),
            "acquire": Table(ACQUIRE_KEYS), "gait_trial": Table(GAIT_TRIAL_KEYS),
            "experimenter": Table(EXPERIMENTER_KEYS), "steer": Table(), "steer_timing": Table(),
            "approach": Table()}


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

    def where(self, table: str = "") -> Where:
        """This file and ``table``, for messages ``FILE: [table] key = value: ...``."""
        return Where(str(self.path), table)


def load_scenario(path: str | Path) -> Scenario:
    """Parse and validate a scenario file; raises ``ConfigError`` naming the file, key and value."""
    p = Path(path)
    data = read_toml(p, "scenario file")
    check_table(Where(str(p)), None, data, TOP_KEYS)
    sc = data.get("scenario")
    if sc is None:
        raise ConfigError(f"{p}: missing [scenario] table")
    kind = sc["kind"]
    limit = sc.get("max_robot_time_s", 60.0)
    world = data.get("world", {"type": "empty"})
    if world.get("camera", False) and world.get("type") != "field":
        raise ConfigError(f"{p}: [world] camera = true needs type = \"field\" (there is nothing to see)")
    for key in ("robot", "ball"):
        if key in world and world.get("type") != "field":
            raise ConfigError(f"{p}: [world] {key} placement needs type = \"field\"")
    lo_deg, hi_deg = _command_range_deg()
    for name, pose in data.get("poses", {}).items():
        check_table(Where(str(p), "poses"), name, pose)
        for j, v in pose.items():
            if j == "base":
                check_text(Where(str(p), f"poses.{name}"), j, v)
            else:
                # a DBC-bound value: the bus carries a JointCommand angle only inside its signal's range
                check_number(Where(str(p), f"poses.{name}"), j, v, lo=lo_deg, hi=hi_deg)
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
        from lab.sim import steer

        steer.check(scenario)
    start_pose_rad(scenario)
    bus_faults(scenario)
    return scenario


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
    key = "acquire" if sc.kind == "acquire" else "gait_trial"
    t = dict(sc.data.get(key, {}))
    out = {"gait": _gait(sc, gait_override if gait_override is not None else t.pop("gait", "kohl_stone_learned"))}
    t.pop("gait", None)
    if sc.kind == "acquire":
        from behaviors.acquire import AcquisitionConfig
        from behaviors.acquisition_policy import AcquisitionPolicy4, AcquisitionPolicy5

        pol = dict(t.pop("policy", {"slowdown_dist_mm": 200.0, "slowdown_factor": 0.8, "capture_angle_deg": 15.0,
                                     "capture_dist_mm": 110.0, "turn_cutoff_deg": 90.0}))
        vals = {k: float(v) for k, v in pol.items()}
        with located(sc.where("acquire.policy")):
            out["policy"] = AcquisitionPolicy5(**vals) if "turn_cutoff_deg" in vals else AcquisitionPolicy4(**vals)
        with located(sc.where("acquire")):  # fail now, not when the robot side is built
            AcquisitionConfig(**{k: v for k, v in t.items()})
    else:
        from behaviors.gait_trial import GaitTrialConfig

        with located(sc.where("gait_trial")):
            GaitTrialConfig(**t)
    out.update(t)
    return out


def experimenter_settings(sc: Scenario) -> dict:
    return dict(sc.data.get("experimenter", {}))


def bus_faults(sc: Scenario):
    """The ``[faults]`` table as :class:`fieldsim.faults.BusFaults` (all zero when absent)."""
    from fieldsim.faults import BusFaults

    f = dict(sc.data.get("faults", {}))
    silences = tuple((float(a), float(b)) for a, b in f.pop("silences", []))
    with located(sc.where("faults")):
        return BusFaults(silences=silences, **f)


def walk_settings(sc: Scenario, gait_override: str | Path | None = None) -> dict:
    """The robot-side walk settings, with the gait loaded (a shipped name or a TOML path)."""
    w = dict(sc.data.get("walk", {}))
    gait = gait_override if gait_override is not None else w.get("gait", "kohl_stone_initial")
    out = {"gait": _gait(sc, gait)}
    for key, default in (("speed_fraction", 1.0), ("turn_deg", 0.0), ("stand_s", 1.0)):
        out[key] = float(w.get(key, default))
    return out


def timing_settings(sc: Scenario) -> dict:
    """The world-side traversal timing of a walk scenario (see fieldsim.drivers.TraversalDriver)."""
    return {k: (v if k in ("traversals", "max_attempts") else float(v))
            for k, v in sc.data.get("timing", {}).items()}


def _command_range_deg() -> tuple[float, float]:
    """The joint angles (deg) a JointCommand can carry: the range its signals deliver
    (:func:`ers7.contract.endpoint.joint_bounds_rad`, ±2.3561 rad inside the DBC's ±2.3562),
    rounded inward to 0.01 deg (±134.99 deg in ers7-3)."""
    from ers7.contract.endpoint import joint_bounds_rad

    lo, hi = joint_bounds_rad("JointCommand")
    return math.ceil(math.degrees(max(lo)) * 100) / 100, math.floor(math.degrees(min(hi)) * 100) / 100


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
        pose = kf.get("pose")
        if pose not in poses:
            raise ConfigError(f"{sc.path} keyframe {i + 1}: pose {pose!r} is not defined; "
                              f"defined: {', '.join(sorted(poses))}")
        frames.append(Keyframe(name=str(kf.get("name", pose)), pose_rad=poses[pose],
                               move_s=float(kf.get("move_s", 1.0)), hold_s=float(kf.get("hold_s", 0.0))))
    return PostureScript(frames)
