"""Scenarios as typed data: what the world holds and what the robot is asked to do.

A :class:`Scenario` is a frozen dataclass with one frozen type per TOML table and the defaults in
the types: ``[scenario]`` (its own fields), ``[world]`` (:class:`World`), ``[poses.*]``
(:class:`Pose`), ``[faults]`` (:class:`fieldsim.faults.BusFaults`), and the tables of its kind
(``settings``: the kind's own type, :mod:`lab.sim.kinds`).  A variant is
``dataclasses.replace``, as Gymnasium's ``make(**kwargs)`` makes one; nothing passes through text:

>>> import dataclasses
>>> sc = load_scenario(SCENARIOS_DIR / "acquire.toml")
>>> three = dataclasses.replace(sc, settings=sc.settings.replace_trials(trials=3))
>>> three.settings.acquire.config.trials, sc.settings.acquire.config.trials
(3, 12)

TOML is read once, at the edge (:func:`load_scenario`, :func:`scenario_from_tables`), which
refuses unknown keys with their name, so a typo never silently changes an experiment;
:meth:`Scenario.to_tables` writes the object back as the same tables (a recording's meta keeps
them).  Every type validates itself on construction; what needs a file (a gait, a pose's base)
is resolved when a run is built.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import (Bool, Integer, Items, Number, Table, Text, Where, check_number, check_table, check_text,
                             located, read_toml)
from fieldsim.faults import BusFaults
from fieldsim.unit import DEFAULT_UNIT, FITTED_ERROR_SCALE, RobotUnit
from lab.paths import SCENARIOS_DIR
from lab.sim.kinds import BUILTIN_KINDS, get_kind, kind_names
from runtime.motion import GAITS_DIR, GaitParams, load_gait

__all__ = ["Scenario", "World", "RobotPlacement", "BallPlacement", "Pose", "GaitRef", "load_scenario",
           "scenario_from_tables", "resolve_gait", "WORLD_TYPES", "SCENARIOS_DIR"]

WORLD_TYPES = ("empty", "field")
#: a gait as a scenario names it: a shipped gait's name, a gait file's path, or the gait itself
GaitRef = str | Path | GaitParams

SECONDS = Number(lo=0.0, lo_open=True, hi=1e7)  # a duration that must pass: > 0, finite
POS_MM = Number(lo=-1e5, hi=1e5)                 # a place on (or near) the field, mm
RATE = Number(lo=0.0, hi=1.0)                    # a probability

# One spec per table (ers7.validation): type and bounds of every key the file may hold; the value
# types below check what depends on several keys.
SCENARIO_KEYS = {"name": Text(), "kind": Text(tuple(BUILTIN_KINDS)), "description": Text(empty=True),
                 "max_robot_time_s": SECONDS}
WORLD_KEYS = {"type": Text(WORLD_TYPES), "start_pose": Text(), "camera": Bool(), "battery_s": SECONDS,
              "unit": Integer(0, 10**6), "error_scale": Number(0.0, 5.0),
              "robot": Table({"x_mm": POS_MM, "y_mm": POS_MM, "heading_deg": Number(-360.0, 360.0)}),
              "ball": Table({"x_mm": POS_MM, "y_mm": POS_MM}, required=("x_mm", "y_mm"))}
FAULT_KEYS = {"drop_rate": RATE, "corrupt_rate": RATE, "camera_loss_rate": RATE, "camera_corrupt_rate": RATE,
              "latency_ticks": Integer(lo=0, hi=1000), "jitter_ticks": Integer(lo=0, hi=1000),
              "silences": Items(Items(Number(0.0, 1e7), length=2, what="[start_s, duration_s]"),
                                what="a list of [start_s, duration_s]")}
#: the tables every scenario may hold, whatever its kind
VISION_KEYS = {"colour_table": Text()}
COMMON_TABLES = {"scenario": Table(SCENARIO_KEYS, required=("kind",)), "world": Table(WORLD_KEYS),
                 "poses": Table(), "faults": Table(FAULT_KEYS), "vision": Table(VISION_KEYS)}


@dataclass(frozen=True)
class RobotPlacement:
    """Where the robot is put down at tick 0 (field frame: mm, deg)."""

    x_mm: float = -1500.0
    y_mm: float = 0.0
    heading_deg: float = 0.0


@dataclass(frozen=True)
class BallPlacement:
    """Where the ball lies at tick 0 (field frame, mm)."""

    x_mm: float
    y_mm: float


@dataclass(frozen=True)
class World:
    """The ``[world]`` table: ``type`` "empty" (flat ground) or "field" (the RoboCup field);
    ``camera``: the head camera renders (needs the field); ``start_pose``: a pose's name for the
    joints at tick 0 (None: all zeros, or a walk's stance); ``battery_s`` of robot time on one
    charge.  ``robot`` None puts the robot at :class:`RobotPlacement`'s place.  ``unit`` is which
    ERS-7 of the pool runs (its camera's colours and its body's tolerances,
    :class:`fieldsim.unit.RobotUnit`), ``error_scale`` how far every sensing error is scaled
    (1: the sourced magnitudes, 0: the ideal robot; default the fitted
    :data:`fieldsim.unit.FITTED_ERROR_SCALE`).  Raises ``ConfigError`` naming a bad value."""

    type: str = "empty"
    camera: bool = False
    start_pose: str | None = None
    battery_s: float = 3600.0
    robot: RobotPlacement | None = None
    ball: BallPlacement | None = None
    unit: int = DEFAULT_UNIT
    error_scale: float = FITTED_ERROR_SCALE

    def __post_init__(self) -> None:
        check_text("World", "type", self.type, choices=WORLD_TYPES)
        if self.camera and self.type != "field":
            raise ConfigError("camera = true needs type = \"field\" (there is nothing to see)")
        for key in ("robot", "ball"):
            if getattr(self, key) is not None and self.type != "field":
                raise ConfigError(f"{key} placement needs type = \"field\"")
        self.robot_unit  # checks unit and error_scale

    @property
    def robot_unit(self) -> RobotUnit:
        """The ERS-7 that runs, as the world knows it."""
        return RobotUnit(unit_id=self.unit, error_scale=self.error_scale)

    @property
    def field(self) -> bool:
        return self.type == "field"


@dataclass(frozen=True)
class Pose:
    """A named pose (``[poses.NAME]``): joint angles in degrees by joint or leg-group name
    (:func:`runtime.posture.pose_from_degrees`), on top of pose ``base`` if given."""

    name: str
    joints_deg: tuple[tuple[str, float], ...] = ()
    base: str | None = None


def resolve_gait(ref: GaitRef, relative_to: Path | None = None) -> GaitParams:
    """The gait ``ref`` names: itself, a shipped gait's name, or a gait file (tried as given,
    then beside ``relative_to``, the scenario's file).  Raises ``ConfigError`` naming the file."""
    if isinstance(ref, GaitParams):
        return ref
    gp = Path(str(ref))
    if not gp.suffix:
        gp = GAITS_DIR / f"{ref}.toml"
    elif not gp.is_absolute() and not gp.exists() and relative_to is not None:
        gp = relative_to.parent / gp
    return load_gait(gp)


def gait_table_value(ref: GaitRef) -> str | dict[str, float]:
    """``ref`` as a TOML value: a name or path as text, a gait as the table of its parameters."""
    return ref.as_dict() if isinstance(ref, GaitParams) else str(ref)


def pop_gait(where: Where, table: dict[str, Any], default: GaitRef) -> GaitRef:
    """The ``gait`` key taken out of a kind's ``table`` (:func:`gait_from_table_value`), or
    ``default`` (the table type's) when it has none."""
    return gait_from_table_value(where, table.pop("gait")) if "gait" in table else default


def gait_from_table_value(where: Where, value: Any) -> GaitRef:
    """A gait key's value read from TOML: text (a name or a path) or an inline table of the 12
    parameters (:meth:`runtime.motion.GaitParams.from_mapping`)."""
    if isinstance(value, Mapping):
        return GaitParams.from_mapping(value, where=where.key("gait"))
    return check_text(where, "gait", value)


@dataclass(frozen=True)
class Scenario:
    """A whole scenario (module docstring).  ``settings`` is the kind's type (:mod:`lab.sim.kinds`);
    ``source`` the file it was read from (gait paths are relative to it; messages name it), or
    None for one built in code.  Raises ``ConfigError`` naming a bad value."""

    kind: str
    settings: Any = None
    name: str = ""
    description: str = ""
    max_robot_time_s: float = 60.0
    world: World = World()
    poses: tuple[Pose, ...] = ()
    faults: BusFaults = BusFaults()
    source: Path | None = None
    #: the robot side's colour table (``[vision] colour_table``, a ``.ctab`` path, relative to the
    #: scenario's file); None: the shipped ``vision/default.ctab``.  The robot's own calibration,
    #: never the world's truth.
    colour_table: str | None = None

    def __post_init__(self) -> None:
        kind = get_kind(self.kind)  # an unknown kind: ConfigError listing the known ones
        if self.settings is None:
            object.__setattr__(self, "settings", kind.settings_type())
        elif not isinstance(self.settings, kind.settings_type):
            raise ConfigError(f"scenario {self.name!r}: settings {type(self.settings).__name__} are not a "
                              f"{self.kind} scenario's ({kind.settings_type.__name__})")
        if not self.name:
            object.__setattr__(self, "name", self.source.stem if self.source is not None else self.kind)
        check_number(self.where("scenario"), "max_robot_time_s", self.max_robot_time_s, lo=0.0, hi=1e7,
                     lo_open=True)
        if kind.needs_field and not self.world.field:
            raise ConfigError(f"{self.origin}: a {self.kind} scenario needs [world] type = \"field\"")
        if kind.needs_camera and not self.world.camera:
            raise ConfigError(f"{self.origin}: a {self.kind} scenario needs [world] type = \"field\" and "
                              f"camera = true (the robot finds its way by vision)")
        names = [p.name for p in self.poses]
        if len(set(names)) != len(names):
            raise ConfigError(f"{self.origin}: a pose is defined twice in {names}")
        if self.world.start_pose is not None and self.world.start_pose not in names:
            raise ConfigError(f"{self.origin} [world]: start_pose {self.world.start_pose!r} is not defined; "
                              f"defined: {', '.join(sorted(names))}")
        if self.faults.camera and not self.world.camera:
            raise ConfigError(f"{self.origin} [faults]: camera faults need [world] camera = true")
        if self.colour_table is not None:
            check_text(self.where("vision"), "colour_table", self.colour_table)
            if not self.world.camera:
                raise ConfigError(f"{self.origin} [vision]: colour_table needs [world] camera = true")
        kind.check(self)

    @property
    def colour_table_path(self) -> Path | None:
        """``colour_table`` as a path (tried as given, then beside the scenario's file), or None."""
        if self.colour_table is None:
            return None
        p = Path(self.colour_table)
        if not p.is_absolute() and not p.exists() and self.source is not None:
            p = self.source.parent / p
        return p

    @property
    def origin(self) -> str:
        """What messages call this scenario: its file, or its name in angle brackets."""
        return str(self.source) if self.source is not None else f"<scenario {self.name}>"

    @property
    def max_ticks(self) -> int:
        return int(math.ceil(self.max_robot_time_s / spec.TICK_S))

    @property
    def kind_spec(self):
        """The scenario kind (:class:`lab.sim.kinds.ScenarioKind`) that runs this scenario."""
        return get_kind(self.kind)

    def where(self, table: str = "") -> Where:
        """This scenario and ``table``, for messages ``FILE: [table] key = value: ...``."""
        return Where(self.origin, table)

    def gait(self, ref: GaitRef) -> GaitParams:
        """The gait ``ref`` names, file paths relative to this scenario's file."""
        return resolve_gait(ref, self.source)

    def poses_rad(self) -> dict[str, tuple[float, ...]]:
        """Every pose's 15 joint angles (rad), bases resolved; raises ``ConfigError`` for an
        undefined base or a pose that is its own base."""
        from runtime.posture import pose_from_degrees

        raw = {p.name: p for p in self.poses}
        out: dict[str, tuple[float, ...]] = {}

        def resolve(name: str, chain: tuple[str, ...] = ()) -> tuple[float, ...]:
            if name in out:
                return out[name]
            if name not in raw:
                raise ConfigError(f"{self.origin}: pose {name!r} is not defined; defined: {', '.join(sorted(raw))}")
            if name in chain:
                raise ConfigError(f"{self.origin}: pose {name!r} is its own base ({' -> '.join(chain + (name,))})")
            p = raw[name]
            base = resolve(p.base, chain + (name,)) if p.base is not None else None
            out[name] = pose_from_degrees(name, dict(p.joints_deg), base)
            return out[name]

        for n in raw:
            resolve(n)
        return out

    def start_pose_rad(self) -> tuple[float, ...] | None:
        """The body's joint angles at tick 0 from ``[world] start_pose``, or None."""
        name = self.world.start_pose
        return None if name is None else self.poses_rad()[name]

    def to_tables(self) -> dict[str, Any]:
        """The scenario as TOML-ready tables (:func:`scenario_from_tables` reads them back to an
        equal scenario, ``source`` aside)."""
        head = {"name": self.name, "kind": self.kind, "description": self.description,
                "max_robot_time_s": self.max_robot_time_s}
        w = self.world
        world: dict[str, Any] = {"type": w.type, "camera": w.camera, "battery_s": w.battery_s,
                                 "unit": w.unit, "error_scale": w.error_scale}
        if w.start_pose is not None:
            world["start_pose"] = w.start_pose
        if w.robot is not None:
            world["robot"] = dataclasses.asdict(w.robot)
        if w.ball is not None:
            world["ball"] = dataclasses.asdict(w.ball)
        out: dict[str, Any] = {"scenario": head, "world": world}
        if self.poses:
            out["poses"] = {p.name: {**({"base": p.base} if p.base is not None else {}), **dict(p.joints_deg)}
                            for p in self.poses}
        if self.faults != BusFaults():
            f = dataclasses.asdict(self.faults)
            f["silences"] = [list(s) for s in self.faults.silences]
            out["faults"] = {k: v for k, v in f.items() if v != getattr(BusFaults(), k)}
        if self.colour_table is not None:
            out["vision"] = {"colour_table": self.colour_table}
        out.update(self.kind_spec.to_tables(self.settings))
        return out


def _command_range_deg() -> tuple[float, float]:
    """The joint angles (deg) a JointCommand can carry: the range its signals deliver
    (:func:`ers7.contract.endpoint.joint_bounds_rad`, ±2.3561 rad inside the DBC's ±2.3562),
    rounded inward to 0.01 deg (±134.99 deg in ers7-3)."""
    from ers7.contract.endpoint import joint_bounds_rad

    lo, hi = joint_bounds_rad("JointCommand")
    return math.ceil(math.degrees(max(lo)) * 100) / 100, math.floor(math.degrees(min(hi)) * 100) / 100


def _read_world(where: Where, t: Mapping[str, Any]) -> World:
    r, b = t.get("robot"), t.get("ball")
    with located(where):
        return World(type=t.get("type", "empty"), camera=t.get("camera", False), start_pose=t.get("start_pose"),
                     battery_s=float(t.get("battery_s", 3600.0)), unit=t.get("unit", DEFAULT_UNIT),
                     error_scale=float(t.get("error_scale", FITTED_ERROR_SCALE)),
                     robot=None if r is None else RobotPlacement(**{k: float(v) for k, v in r.items()}),
                     ball=None if b is None else BallPlacement(float(b["x_mm"]), float(b["y_mm"])))


def _read_poses(where: Where, t: Mapping[str, Any]) -> tuple[Pose, ...]:
    lo_deg, hi_deg = _command_range_deg()
    poses = []
    for name, pose in t.items():
        check_table(where, name, pose)
        base = None
        joints = []
        for j, v in pose.items():
            if j == "base":
                base = check_text(where.sub(name), j, v)
            else:
                # a DBC-bound value: the bus carries a JointCommand angle only inside its signal's range
                check_number(where.sub(name), j, v, lo=lo_deg, hi=hi_deg)
                joints.append((j, v))
        poses.append(Pose(name, tuple(joints), base))
    return tuple(poses)


def _read_faults(where: Where, t: Mapping[str, Any]) -> BusFaults:
    f = dict(t)
    silences = tuple((float(a), float(b)) for a, b in f.pop("silences", []))
    with located(where):
        return BusFaults(silences=silences, **f)


def scenario_from_tables(data: Mapping[str, Any], source: Path | None = None) -> Scenario:
    """A scenario from its TOML tables (as read from a file, or :meth:`Scenario.to_tables`);
    raises ``ConfigError`` naming the file, table, key and value."""
    origin = str(source) if source is not None else "<scenario>"
    top = Where(origin)
    # the kinds registered by now are valid too
    head_spec = Table({**SCENARIO_KEYS, "kind": Text(tuple(kind_names()))}, required=("kind",))
    check_table(top, None, {k: v for k, v in data.items() if k == "scenario"}, {"scenario": head_spec})
    head = data.get("scenario")
    if head is None:
        raise ConfigError(f"{origin}: missing [scenario] table")
    with located(top.sub("scenario")):
        kind = get_kind(head["kind"])
    check_table(top, None, data, {**COMMON_TABLES, "scenario": head_spec, **kind.tables})
    world = _read_world(top.sub("world"), data.get("world", {}))
    poses = _read_poses(top.sub("poses"), data.get("poses", {}))
    faults = _read_faults(top.sub("faults"), data.get("faults", {}))
    settings = kind.read(data, top)
    try:
        return Scenario(kind=kind.name, settings=settings, name=str(head.get("name", source.stem if source else "")),
                        description=str(head.get("description", "")),
                        max_robot_time_s=float(head.get("max_robot_time_s", 60.0)), world=world, poses=poses,
                        faults=faults, source=source, colour_table=data.get("vision", {}).get("colour_table"))
    except ConfigError as e:
        if str(e).startswith(origin):
            raise
        raise ConfigError(f"{origin}: {e}") from e


def load_scenario(path: str | Path) -> Scenario:
    """Parse and validate a scenario file, and check that what it names loads (its gait, its
    poses); raises ``ConfigError`` naming the file, key and value."""
    p = Path(path)
    sc = scenario_from_tables(read_toml(p, "scenario file"), p)
    sc.poses_rad()
    sc.kind_spec.check_files(sc)  # fail now, not half-way through a run
    if sc.colour_table_path is not None:
        from vision.colour_table import ColourTable, ColourTableError

        try:
            ColourTable.load(sc.colour_table_path)
        except ColourTableError as e:
            raise ConfigError(f"{sc.origin} [vision] colour_table: {e}") from e
    return sc


def as_scenario(scenario: Scenario | str | Path) -> Scenario:
    """``scenario`` itself, or the scenario file it names read (the edge of every run)."""
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


_SPEC_OF_TYPE = {"float": Number(), "int": Integer(), "bool": Bool(), "str": Text()}


def fields_spec(cls, *, skip: tuple[str, ...] = (), **overrides) -> dict[str, Any]:
    """A TOML table's key spec from a frozen config type: every field by its type (``float``,
    ``int``, ``bool``, ``str``), ``overrides`` by name (tighter bounds), ``skip`` left out; the
    type's own ``__post_init__`` checks the rest when it is built."""
    out = {}
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        spec_ = overrides.get(f.name, _SPEC_OF_TYPE.get(str(f.type)))
        if spec_ is not None:
            out[f.name] = spec_
    return out


def config_table(config, *, always: tuple[str, ...] = ()) -> dict[str, Any]:
    """A frozen config's fields as TOML values: those in ``always`` and those that differ from the
    type's defaults (so a table stays as short as the file it came from)."""
    default = type(config)()
    return {f.name: getattr(config, f.name) for f in dataclasses.fields(config)
            if f.name in always or getattr(config, f.name) != getattr(default, f.name)}
