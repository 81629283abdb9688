"""The ``steer-walk`` kind: a gait walked at a target under closed-loop heading control.

Tables: ``[steer]`` (:class:`Steer`: the gait and :class:`behaviors.steer_walk.SteerWalkConfig`,
whose keys sit beside ``gait``), and on the world side exactly one of ``[steer_timing]``
(:class:`fieldsim.steering.SteeredTiming`: timed traversals put down off-axis, the L1 task's
``steer = true``) or ``[approach]`` (:class:`fieldsim.steering.ApproachSettings`: walk at a ball
placed off the robot's axis).  The robot steers by vision, so ``[world]`` needs ``camera = true``.
"""

from __future__ import annotations

from dataclasses import dataclass

from behaviors.steer_walk import SteerWalkConfig
from ers7.errors import ConfigError
from ers7.validation import Integer, Number, Table, Text, located
from fieldsim.steering import ApproachSettings, SteeredTiming
from lab.sim.kinds import ScenarioKind
from lab.sim.kinds.acquire import seeing_percepts
from lab.sim.scenario import GaitRef, config_table, fields_spec, gait_table_value, pop_gait
from runtime.motion import FIG7_INITIAL

STEER_KEYS = {"gait": Text(), **fields_spec(SteerWalkConfig)}
STEER_TIMING_KEYS = {**fields_spec(SteeredTiming), "traversals": Integer(lo=1, hi=10_000),
                     "max_traversal_s": Number(0.0, 1e7, lo_open=True), "max_attempts": Integer(lo=1, hi=10_000)}
APPROACH_KEYS = fields_spec(ApproachSettings)
_WORLD_TABLES = ("steer_timing", "approach")
_INTEGERS = ("traversals", "max_attempts")


@dataclass(frozen=True)
class Steer:
    """The ``[steer]`` table: walk ``gait`` steered by ``config``'s law at its target."""

    gait: GaitRef = FIG7_INITIAL
    config: SteerWalkConfig = SteerWalkConfig()


@dataclass(frozen=True)
class SteerWalkSettings:
    """A steer-walk scenario's own tables: the robot side and one world side."""

    steer: Steer = Steer()
    steer_timing: SteeredTiming | None = SteeredTiming()
    approach: ApproachSettings | None = None

    def __post_init__(self) -> None:
        have = [k for k in _WORLD_TABLES if getattr(self, k) is not None]
        if len(have) != 1:
            raise ConfigError(f"a steer-walk scenario needs exactly one of [steer_timing] or [approach]"
                              f" (has {', '.join(have) or 'neither'})")


class SteerWalkKind(ScenarioKind):
    name = "steer-walk"
    settings_type = SteerWalkSettings
    tables = {"steer": Table(STEER_KEYS), "steer_timing": Table(STEER_TIMING_KEYS), "approach": Table(APPROACH_KEYS)}
    needs_field = True
    needs_camera = True

    def read(self, data, where) -> SteerWalkSettings:
        t = dict(data.get("steer", {}))
        gait = pop_gait(where.sub("steer"), t, Steer.gait)
        with located(where.sub("steer")):
            steer = Steer(gait, SteerWalkConfig(**{k: (v if k == "target" else float(v)) for k, v in t.items()}))
        have = [k for k in _WORLD_TABLES if k in data]
        if len(have) != 1:
            raise ConfigError(f"{where.file}: a steer-walk scenario needs exactly one of [steer_timing] or [approach]"
                              f" (has {', '.join(have) or 'neither'})")
        key = have[0]
        kw = {k: (v if k in _INTEGERS else float(v)) for k, v in data[key].items()}
        with located(where.sub(key)):
            if key == "approach":
                return SteerWalkSettings(steer, steer_timing=None, approach=ApproachSettings(**kw))
            kw.setdefault("max_attempts", kw.get("traversals", 3))  # one try a traversal unless told
            return SteerWalkSettings(steer, steer_timing=SteeredTiming(**kw))

    def to_tables(self, settings: SteerWalkSettings) -> dict:
        s = settings.steer
        out = {"steer": {"gait": gait_table_value(s.gait), **config_table(s.config, always=("target",))}}
        if settings.approach is not None:
            out["approach"] = vars(settings.approach).copy()
        else:
            out["steer_timing"] = vars(settings.steer_timing).copy()
        return out

    def check(self, scenario) -> None:
        if scenario.settings.approach is not None and scenario.world.ball is None:
            raise ConfigError(f"{scenario.origin}: [approach] needs a ball placed in [world]")

    def gait(self, scenario, override):
        return scenario.gait(override if override is not None else scenario.settings.steer.gait)

    def driver(self, scenario, world, rng):
        from fieldsim.steering import BallApproachDriver, SteeredTraversalDriver

        s = scenario.settings
        if s.approach is not None:
            return BallApproachDriver(world, s.approach)
        return SteeredTraversalDriver(world, rng, s.steer_timing)

    def controller(self, scenario, gait, *, ring, seed, truth):
        from behaviors.steer_walk import SteerWalkController

        percepts = seeing_percepts(ring, seed, localiser=False, colour_table=scenario.colour_table_path)
        return SteerWalkController(self.gait(scenario, gait), percepts, config=scenario.settings.steer.config)

    def headline(self, report) -> str:
        if "reached" in report:
            return f"steer-walk: ball {'reached' if report['reached'] else 'not reached'}"
        outcomes = report.get("traversal_outcomes", [])
        return (f"steer-walk: {outcomes.count('done')}/{len(outcomes)} traversals through the gate, "
                f"{report.get('speed_mm_s', 0.0)} mm/s")


KIND = SteerWalkKind()
