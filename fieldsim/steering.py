"""World-side drivers of the steering checks: a timed traversal that starts off-axis, and a walk
at a ball placed off the robot's axis.  Ground truth here is the experimenter's stopwatch and
tape measure; nothing reaches the robot except through the world.

:class:`SteeredTraversalDriver` (the L1 gait task with ``steer = true``, ``docs/learner.md``):
the robot first walks ``warmup_mm`` straight up to the start line to get into its stride; then,
for each traversal, the experimenter puts it down (still trotting, as :class:`TraversalDriver`
carries it back) on the start line, its body turned ``heading_offset_deg`` away from the course
axis -- left and right in turn -- and starts the stopwatch.  The robot steers back at its
target by itself; the watch stops when it crosses the finish line, and the traversal counts only
if it passes between the gate posts (``|y - lane_y| <= gate_half_width_mm``).  Speed = course
length / time, mm/s: a gait that turns quickly loses little to the offset, one that cannot turn
misses the gate or leaves the course (|y - lane_y| > ``off_course_mm``) and scores 0.

:class:`BallApproachDriver`: the robot walks at a ball (placed by the scenario); the run ends
when the robot's centre is within ``reach_mm`` of the ball's or after ``max_time_s``.  It
*arrived facing* the ball when the ball was then within ``facing_deg`` of its axis (brushing past
a ball it could not turn to is not arriving at it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_fields, check_integer

from .drivers import WorldDriver, line_crossing_s


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class SteeredTraversal:
    """One traversal (sim s, mm, deg); ``speed_mm_s`` is None unless ``outcome == "done"``.
    ``turned_s``: time from the put-down until the heading was within ``turned_tol_deg`` of the
    course axis (None if never)."""

    offset_deg: float
    start_s: float
    end_s: float | None = None
    outcome: str = "running"  # done, missed_gate, off_course, fell, timeout
    speed_mm_s: float | None = None
    gate_y_mm: float | None = None
    turned_s: float | None = None
    max_offset_mm: float = 0.0

    def to_dict(self) -> dict:
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class SteeredTiming:
    """The course of :class:`SteeredTraversalDriver` (a scenario's ``[steer_timing]`` table; the
    module docstring says what each value does).  Raises ``ConfigError`` naming a bad value."""

    start_line_x_mm: float = -1200.0
    finish_line_x_mm: float = 300.0
    lane_y_mm: float = 0.0
    gate_half_width_mm: float = 400.0
    off_course_mm: float = 1000.0
    heading_offset_deg: float = 45.0
    heading_sd_deg: float = 1.0
    traversals: int = 3
    warmup_mm: float = 400.0
    max_traversal_s: float = 25.0
    max_attempts: int = 3
    turned_tol_deg: float = 10.0

    def __post_init__(self) -> None:
        n = "SteeredTiming"
        if not self.finish_line_x_mm - self.start_line_x_mm >= 500.0:
            raise ConfigError(f"{n}: finish line {self.finish_line_x_mm} mm must be at least 500 mm past the "
                              f"start line {self.start_line_x_mm} mm")
        check_integer(n, "traversals", self.traversals, lo=1)
        check_integer(n, "max_attempts", self.max_attempts, lo=self.traversals)
        check_fields(self, ("gate_half_width_mm", "off_course_mm", "warmup_mm", "max_traversal_s",
                            "turned_tol_deg"), lo=0.0, hi=1e5, lo_open=True)
        check_fields(self, ("heading_offset_deg",), lo=0.0, hi=90.0)
        check_fields(self, ("heading_sd_deg",), lo=0.0, hi=45.0)
        check_fields(self, ("lane_y_mm", "start_line_x_mm", "finish_line_x_mm"), lo=-1e4, hi=1e4)
        if self.off_course_mm < self.gate_half_width_mm:
            raise ConfigError(f"{n}.off_course_mm = {self.off_course_mm}: must be at least "
                              f"gate_half_width_mm = {self.gate_half_width_mm}")


@dataclass
class SteeredTraversalDriver(WorldDriver):
    """Time the off-axis starts of a :class:`SteeredTiming` course (module docstring)."""

    world: object
    rng: np.random.Generator
    settings: SteeredTiming = SteeredTiming()
    done: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self.finished = False
        self._t_s = 0.0
        self._attempts = 0
        self._sign = 1.0 if self.rng.random() < 0.5 else -1.0  # first put-down turned left or right
        self._cur: SteeredTraversal | None = None               # None while warming up
        self._warmup_t0_s = 0.0
        self._prev_x: float | None = None
        self._falls_seen = 0
        self._wait_get_up = False
        self.world.place_robot(self.settings.start_line_x_mm - self.settings.warmup_mm, self.settings.lane_y_mm,
                               math.radians(self.rng.normal(0.0, self.settings.heading_sd_deg)))

    def _put_down(self) -> None:
        offset = self._sign * self.settings.heading_offset_deg
        self._sign = -self._sign
        heading = math.radians(offset + self.rng.normal(0.0, self.settings.heading_sd_deg))
        self.world.place_robot(self.settings.start_line_x_mm, self.settings.lane_y_mm, heading)
        self._attempts += 1
        self._cur = SteeredTraversal(offset_deg=offset, start_s=self._t_s)
        self._prev_x = None

    def _end(self, outcome: str) -> None:
        c = self._cur
        c.outcome = outcome
        c.end_s = self._t_s if c.end_s is None else c.end_s
        self.done.append(c)
        ok = sum(1 for t in self.done if t.outcome == "done")
        if ok >= self.settings.traversals or self._attempts >= self.settings.max_attempts:
            self.finished = True
        elif outcome == "fell":
            self._wait_get_up = True  # put it down again once it is up
        else:
            self._put_down()

    def after_tick(self, world, tick: int) -> None:
        if self.finished:
            return
        t = (tick + 1) * spec.TICK_S
        dt = t - self._t_s
        self._t_s = t
        gt = world.ground_truth()
        r = gt["robot"]
        x, y = r["x_mm"], r["y_mm"]
        fell = gt["falls"] > self._falls_seen
        self._falls_seen = gt["falls"]
        if self._wait_get_up:
            if not gt["fallen"]:
                self._wait_get_up = False
                self._put_down()
            return
        c = self._cur
        if c is None:  # the warm-up walk up to the start line
            px, self._prev_x = self._prev_x, x
            if fell:
                self._wait_get_up = True
            elif (px is not None and line_crossing_s(self.settings.start_line_x_mm, t, x, px, dt) is not None) \
                    or t - self._warmup_t0_s > self.settings.max_traversal_s:
                self._put_down()
            return
        if fell:
            self._end("fell")
            return
        off = abs(y - self.settings.lane_y_mm)
        c.max_offset_mm = max(c.max_offset_mm, off)
        if c.turned_s is None and abs(_wrap(r["heading_rad"])) <= math.radians(self.settings.turned_tol_deg):
            c.turned_s = t - c.start_s
        px, self._prev_x = self._prev_x, x
        if px is not None and (end := line_crossing_s(self.settings.finish_line_x_mm, t, x, px, dt)) is not None:
            c.end_s, c.gate_y_mm = end, y - self.settings.lane_y_mm
            if off <= self.settings.gate_half_width_mm:
                c.speed_mm_s = (self.settings.finish_line_x_mm - self.settings.start_line_x_mm) / (end - c.start_s)
                self._end("done")
            else:
                self._end("missed_gate")
            return
        if off > self.settings.off_course_mm:
            self._end("off_course")
        elif t - c.start_s > self.settings.max_traversal_s:
            self._end("timeout")

    def report(self) -> dict:
        speeds = [t.speed_mm_s for t in self.done if t.outcome == "done"]
        n = len(self.done) or 1
        turned = [t.turned_s for t in self.done if t.turned_s is not None]
        return {
            # failed traversals count as 0 mm/s, as the learner scores them
            "speed_mm_s": round(float(sum(speeds) / n), 2) if self.done else 0.0,
            "traversal_speeds_mm_s": [round(v, 2) for v in speeds],
            "traversal_outcomes": [t.outcome for t in self.done],
            "traversals_detail": [t.to_dict() for t in self.done],
            "turned_s": round(float(np.mean(turned)), 3) if turned else None,
            "timed_distance_mm": self.settings.finish_line_x_mm - self.settings.start_line_x_mm,
            "heading_offset_deg": self.settings.heading_offset_deg,
            "timing": "ground truth: put down on the start line turned heading_offset_deg off the "
                      "course axis, stopped at the finish line within the gate (the experimenter's stopwatch)",
        }


@dataclass(frozen=True)
class ApproachSettings:
    """The ball approach of :class:`BallApproachDriver` (a scenario's ``[approach]`` table):
    reached within ``reach_mm`` (centre to centre), given up after ``max_time_s``, arrived facing
    the ball when it is within ``facing_deg`` of the robot's axis.  Raises ``ConfigError`` naming
    a bad value."""

    reach_mm: float = 250.0
    max_time_s: float = 20.0
    facing_deg: float = 30.0

    def __post_init__(self) -> None:
        check_fields(self, ("reach_mm", "max_time_s"), lo=0.0, hi=1e5, lo_open=True)
        check_fields(self, ("facing_deg",), lo=0.0, hi=180.0, lo_open=True)


@dataclass
class BallApproachDriver(WorldDriver):
    """Ends the run when the robot's centre comes within ``reach_mm`` of the ball's, or after
    ``max_time_s``; reports the ball's bearing at the start and the end, the robot's heading
    change (ground truth, deg) and whether it arrived facing the ball (module docstring)."""

    world: object
    settings: ApproachSettings = ApproachSettings()

    def __post_init__(self) -> None:
        self.finished = False
        gt = self.world.ground_truth()
        r, b = gt["robot"], gt["ball"]
        self._h0 = r["heading_rad"]
        self.start_bearing_deg = math.degrees(_wrap(math.atan2(b["y_mm"] - r["y_mm"], b["x_mm"] - r["x_mm"])
                                                    - self._h0))
        self.reached_s: float | None = None
        self.min_distance_mm = math.inf
        self.heading_change_deg = 0.0
        self.final_bearing_deg = self.start_bearing_deg

    def after_tick(self, world, tick: int) -> None:
        if self.finished:
            return
        t = (tick + 1) * spec.TICK_S
        gt = world.ground_truth()
        r, b = gt["robot"], gt["ball"]
        d = math.hypot(b["x_mm"] - r["x_mm"], b["y_mm"] - r["y_mm"])
        self.min_distance_mm = min(self.min_distance_mm, d)
        self.heading_change_deg = math.degrees(r["heading_rad"] - self._h0)
        self.final_bearing_deg = math.degrees(_wrap(math.atan2(b["y_mm"] - r["y_mm"], b["x_mm"] - r["x_mm"])
                                                    - r["heading_rad"]))
        if d <= self.settings.reach_mm:
            self.reached_s = t
            self.finished = True
        elif t >= self.settings.max_time_s:
            self.finished = True

    def report(self) -> dict:
        reached = self.reached_s is not None
        return {"reached": reached, "reached_s": self.reached_s,
                "arrived_facing": reached and abs(self.final_bearing_deg) <= self.settings.facing_deg,
                "facing_deg": self.settings.facing_deg,
                "start_bearing_deg": round(self.start_bearing_deg, 2),
                "heading_change_deg": round(self.heading_change_deg, 2),
                "final_bearing_deg": round(self.final_bearing_deg, 2),
                "min_distance_mm": round(self.min_distance_mm, 1), "reach_mm": self.settings.reach_mm}
