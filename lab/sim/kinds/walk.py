"""The ``walk`` kind: a gait walked blind, timed by the experimenter between two lines (seed 002).

Tables: ``[walk]`` (:class:`Walk`, the robot side: :class:`runtime.walk.WalkController`) and
``[timing]`` (:class:`fieldsim.drivers.TraversalTiming`, the world side:
:class:`fieldsim.drivers.TraversalDriver`).  The world decides the end: the run is over when the
driver has timed its traversals.
"""

from __future__ import annotations

from dataclasses import dataclass

from ers7.validation import Integer, Number, Table, Text, check_number, located
from fieldsim.drivers import TraversalTiming
from lab.sim.kinds import ScenarioKind
from lab.sim.scenario import POS_MM, SECONDS, GaitRef, gait_table_value, pop_gait
from runtime.motion import FIG7_INITIAL

WALK_KEYS = {"gait": Text(), "speed_fraction": Number(-1.0, 1.0), "turn_deg": Number(-90.0, 90.0),
             "stand_s": Number(0.0, 1e6)}
TIMING_KEYS = {"start_line_x_mm": POS_MM, "finish_line_x_mm": POS_MM, "lane_y_mm": POS_MM,
               "traversals": Integer(lo=1, hi=10_000), "run_up_mm": Number(0.0, 1e5),
               "heading_sd_deg": Number(0.0, 45.0), "max_traversal_s": SECONDS,
               "max_attempts": Integer(lo=1, hi=10_000)}
_INTEGERS = ("traversals", "max_attempts")


@dataclass(frozen=True)
class Walk:
    """The ``[walk]`` table: walk ``gait`` at ``speed_fraction`` of its speed turning ``turn_deg``,
    after standing ``stand_s`` in its stance.  Raises ``ConfigError`` naming a bad value."""

    gait: GaitRef = FIG7_INITIAL
    speed_fraction: float = 1.0
    turn_deg: float = 0.0
    stand_s: float = 1.0

    def __post_init__(self) -> None:
        check_number("[walk]", "speed_fraction", self.speed_fraction, lo=-1.0, hi=1.0)
        check_number("[walk]", "turn_deg", self.turn_deg, lo=-90.0, hi=90.0)
        check_number("[walk]", "stand_s", self.stand_s, lo=0.0, hi=1e6)


@dataclass(frozen=True)
class WalkSettings:
    """A walk scenario's own tables."""

    walk: Walk = Walk()
    timing: TraversalTiming = TraversalTiming()


class WalkKind(ScenarioKind):
    name = "walk"
    settings_type = WalkSettings
    tables = {"walk": Table(WALK_KEYS), "timing": Table(TIMING_KEYS)}
    needs_field = True
    world_decides_end = True

    def read(self, data, where) -> WalkSettings:
        w = dict(data.get("walk", {}))
        gait = pop_gait(where.sub("walk"), w, Walk.gait)
        with located(where.sub("walk")):
            walk = Walk(gait=gait, **{k: float(v) for k, v in w.items()})
        with located(where.sub("timing")):
            timing = TraversalTiming(**{k: (v if k in _INTEGERS else float(v))
                                        for k, v in data.get("timing", {}).items()})
        return WalkSettings(walk, timing)

    def to_tables(self, settings: WalkSettings) -> dict:
        w = settings.walk
        return {"walk": {"gait": gait_table_value(w.gait), "speed_fraction": w.speed_fraction,
                         "turn_deg": w.turn_deg, "stand_s": w.stand_s},
                "timing": {k: v for k, v in vars(settings.timing).items() if v is not None}}

    def gait(self, scenario, override):
        return scenario.gait(override if override is not None else scenario.settings.walk.gait)

    def driver(self, scenario, world, rng):
        from fieldsim.drivers import TraversalDriver

        return TraversalDriver(world, rng, scenario.settings.timing)

    def controller(self, scenario, gait, *, ring, seed, truth):
        from runtime.walk import WalkController

        w = scenario.settings.walk
        return WalkController(self.gait(scenario, gait), speed_fraction=w.speed_fraction, turn_deg=w.turn_deg,
                              stand_s=w.stand_s)

    def headline(self, report) -> str:
        outcomes = report.get("traversal_outcomes", [])
        return (f"walk: {outcomes.count('done')}/{len(outcomes)} traversals timed, "
                f"{report.get('speed_mm_s', 0.0)} mm/s")


KIND = WalkKind()
