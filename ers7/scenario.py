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

KINDS = ("posture",)
WORLD_TYPES = ("empty",)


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
    _check_keys(data, {"scenario", "world", "poses", "keyframes"}, str(p))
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
    _check_keys(world, {"type", "start_pose"}, f"{p} [world]")
    if world.get("type", "empty") not in WORLD_TYPES:
        raise ConfigError(f"{p} [world]: type {world.get('type')!r} is not valid; valid: {', '.join(WORLD_TYPES)}")
    scenario = Scenario(name=str(sc.get("name", p.stem)), kind=kind, description=str(sc.get("description", "")),
                        path=p, max_robot_time_s=float(limit), world=world, data=data)
    if kind == "posture":
        posture_script(scenario)  # validate now, not half-way through a run
        start_pose_rad(scenario)
    return scenario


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
