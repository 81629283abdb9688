"""World-side scenario drivers: what the experimenter does on the field while the robot runs.

A driver sees the world after every tick (``after_tick``), may move things (carry the robot
back to the start, swap the battery), decides when the scenario is over (``finished``) and
reports ground truth (``report``).  Nothing here reaches the runtime except through the world.

:class:`TraversalDriver` times walks between two landmark lines the way the seed 002 team timed
their robots between two beacons -- with ground truth here, standing in for the stopwatch (the
vision-timed gait trial is a behaviour of its own).  Departure from the papers: after each
traversal the robot is carried back behind the start line instead of turning round, so every
traversal is a straight forward walk; a small random heading error (from the seeded generator)
makes repeated traversals differ the way placements by hand do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_bool, check_fields


def line_crossing_s(line_x_mm: float, t_s: float, x_mm: float, x_prev_mm: float, dt_s: float) -> float | None:
    """When, within the last step of ``dt_s``, a robot moving from ``x_prev`` to ``x`` crossed
    the line ``x = line_x`` going forward (linear interpolation), or None if it did not."""
    if x_prev_mm < line_x_mm <= x_mm:
        return t_s - dt_s * (x_mm - line_x_mm) / (x_mm - x_prev_mm)
    return None


class WorldDriver:
    """No-op driver: the scenario ends when the runtime says so."""

    finished = False

    def after_tick(self, world, tick: int) -> None:
        pass

    def report(self) -> dict:
        return {}


@dataclass
class Traversal:
    start_s: float | None = None
    end_s: float | None = None
    outcome: str = "running"  # "done", "fell", "timeout"
    speed_mm_s: float | None = None


@dataclass(frozen=True)
class TraversalTiming:
    """The experimenter's course for :class:`TraversalDriver` (a scenario's ``[timing]`` table):
    ``traversals`` walks from the line ``start_line_x_mm`` to ``finish_line_x_mm``, each started
    ``run_up_mm`` behind the start line with a heading error of ``heading_sd_deg`` (normal,
    seeded), given up after ``max_traversal_s``, at most ``max_attempts`` tries in all (None: twice
    ``traversals``, so a long run is not cut off at 6).  Raises ``ConfigError`` naming a bad value.
    """

    start_line_x_mm: float = -1000.0
    finish_line_x_mm: float = 1000.0
    lane_y_mm: float = 0.0
    traversals: int = 3
    run_up_mm: float = 300.0
    heading_sd_deg: float = 1.0
    max_traversal_s: float = 30.0
    max_attempts: int | None = None

    def __post_init__(self) -> None:
        if not self.finish_line_x_mm - self.start_line_x_mm >= 500.0:
            raise ConfigError(f"finish line {self.finish_line_x_mm} mm must be at least 500 mm past the "
                              f"start line {self.start_line_x_mm} mm")
        if self.traversals < 1:
            raise ConfigError(f"traversals = {self.traversals} must be at least 1")
        if self.attempts < self.traversals:
            raise ConfigError(f"max_attempts = {self.max_attempts} must be at least traversals = "
                              f"{self.traversals}: the run would end before its traversals were timed")

    @property
    def attempts(self) -> int:
        """``max_attempts``, or twice ``traversals`` when it is None."""
        return 2 * self.traversals if self.max_attempts is None else self.max_attempts


@dataclass
class TraversalDriver(WorldDriver):
    """Time the walks of a :class:`TraversalTiming` course.

    A traversal fails on a fall or after ``max_traversal_s``; the robot is then carried back
    (after getting up) and tries again, up to ``max_attempts`` in all.  Speeds are line distance
    / time between the crossings (interpolated within the tick), mm/s.
    """

    world: object
    rng: np.random.Generator
    settings: TraversalTiming = TraversalTiming()
    done: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self.max_attempts = self.settings.attempts
        self.finished = False
        self._cur = Traversal()
        self._attempts = 0
        self._t_s = 0.0
        self._attempt_t0_s = 0.0
        self._prev_x: float | None = None
        self._falls_seen = 0
        self._wait_get_up = False
        self._path_mm = 0.0
        self._prev_xy: tuple[float, float] | None = None
        self._place()

    def _place(self) -> None:
        c = self.settings
        heading = math.radians(self.rng.normal(0.0, c.heading_sd_deg))
        self.world.place_robot(c.start_line_x_mm - c.run_up_mm, c.lane_y_mm, heading)
        self._attempts += 1
        self._attempt_t0_s = self._t_s
        self._cur = Traversal()
        self._prev_x = None
        self._prev_xy = None

    def _end(self, outcome: str) -> None:
        c = self._cur
        c.outcome = outcome
        c.end_s = self._t_s if c.end_s is None else c.end_s
        self.done.append(c)
        ok = sum(1 for t in self.done if t.outcome == "done")
        if ok >= self.settings.traversals or self._attempts >= self.max_attempts:
            self.finished = True
        elif outcome == "fell":
            self._wait_get_up = True  # carry it back once it is up again
        else:
            self._place()

    def after_tick(self, world, tick: int) -> None:
        if self.finished:
            return
        t = (tick + 1) * spec.TICK_S
        dt = t - self._t_s
        self._t_s = t
        gt = world.ground_truth()
        r = gt["robot"]
        x, y = r["x_mm"], r["y_mm"]
        if self._prev_xy is not None:
            self._path_mm += math.hypot(x - self._prev_xy[0], y - self._prev_xy[1])
        self._prev_xy = (x, y)
        if self._wait_get_up:
            if not gt["fallen"]:
                self._wait_get_up = False
                self._place()
            return
        c = self._cur
        if gt["falls"] > self._falls_seen:
            self._falls_seen = gt["falls"]
            self._end("fell")
            return
        px = self._prev_x
        self._prev_x = x
        if px is not None:
            if c.start_s is None:
                c.start_s = line_crossing_s(self.settings.start_line_x_mm, t, x, px, dt)
            elif (end := line_crossing_s(self.settings.finish_line_x_mm, t, x, px, dt)) is not None:
                c.end_s = end
                c.speed_mm_s = (self.settings.finish_line_x_mm - self.settings.start_line_x_mm) / (c.end_s - c.start_s)
                self._end("done")
                return
        if t - self._attempt_t0_s > self.settings.max_traversal_s:
            self._end("timeout")

    def report(self) -> dict:
        speeds = [t.speed_mm_s for t in self.done if t.outcome == "done"]
        return {
            "speed_mm_s": round(float(np.mean(speeds)), 2) if speeds else 0.0,
            "traversal_speeds_mm_s": [round(v, 2) for v in speeds],
            "traversal_outcomes": [t.outcome for t in self.done],
            "timed_distance_mm": self.settings.finish_line_x_mm - self.settings.start_line_x_mm,
            "distance_mm": round(self._path_mm, 1),
            "timing": "ground truth at two landmark lines (the experimenter's stopwatch)",
        }


def random_open_field_point(world, rng: np.random.Generator, margin_mm: float) -> tuple[float, float]:
    """A uniformly random point at least ``margin_mm`` inside the walls (the open field)."""
    g = world.field.geometry
    hl, hw = g.spec.half_length_mm - margin_mm, g.spec.half_width_mm - margin_mm
    for _ in range(1000):
        x, y = float(rng.uniform(-hl, hl)), float(rng.uniform(-hw, hw))
        if g.inside(x, y, margin_mm):
            return x, y
    raise ConfigError(f"no open-field point {margin_mm} mm inside the walls")


@dataclass(frozen=True)
class ExperimenterSettings:
    """What the person beside the field does (a scenario's ``[experimenter]`` table): with
    ``random_start``, robot and ball start at random places at least ``margin_mm`` inside the
    walls; a ball within ``wall_mm`` of a wall for ``stuck_ball_s`` is put back; a flat battery is
    swapped ``swap_after_s`` after it ran out.  Raises ``ConfigError`` naming a bad value."""

    random_start: bool = False
    margin_mm: float = 500.0
    stuck_ball_s: float = 15.0
    wall_mm: float = 120.0
    swap_after_s: float = 10.0

    def __post_init__(self) -> None:
        check_bool("ExperimenterSettings", "random_start", self.random_start)
        check_fields(self, ("margin_mm", "wall_mm"), lo=0.0, hi=1e4)
        check_fields(self, ("stuck_ball_s",), lo=0.0, hi=1e7, lo_open=True)
        check_fields(self, ("swap_after_s",), lo=0.0, hi=1e7)


@dataclass
class ExperimenterDriver(WorldDriver):
    """What the person beside the field does during acquisition and gait trials.

    * At the start, with ``random_start``, robot and ball go to random open-field places (the
      seeds started trials from random field locations, preferring the open field).
    * A ball that has lain against a wall (or in a corner) for ``stuck_ball_s``, not held by the
      robot, is picked up and put back on the open field.
    * A flat battery is swapped ``swap_after_s`` after it ran out (seed 000: "battery change").

    The run ends when the robot says it is done, not here.  Counts go in the report.
    """

    world: object
    rng: np.random.Generator
    settings: ExperimenterSettings = ExperimenterSettings()
    ball_replacements: int = 0
    battery_swaps: int = 0

    def __post_init__(self) -> None:
        self.finished = False
        self._ball_at_wall_s = 0.0
        self._flat_s = 0.0
        if self.settings.random_start:
            x, y = random_open_field_point(self.world, self.rng, self.settings.margin_mm)
            self.world.place_robot(x, y, float(self.rng.uniform(-math.pi, math.pi)))
            self.world.place_ball(*random_open_field_point(self.world, self.rng, self.settings.margin_mm))

    def after_tick(self, world, tick: int) -> None:
        g = world.field.geometry
        if not world.ball_held and not g.inside(*world.ball_mm, self.settings.wall_mm):
            self._ball_at_wall_s += spec.TICK_S
            if self._ball_at_wall_s >= self.settings.stuck_ball_s:
                world.place_ball(*random_open_field_point(world, self.rng, self.settings.margin_mm))
                self.ball_replacements += 1
                self._ball_at_wall_s = 0.0
        else:
            self._ball_at_wall_s = 0.0
        if world.battery.empty:
            self._flat_s += spec.TICK_S
            if self._flat_s >= self.settings.swap_after_s:
                world.battery.swap()
                self.battery_swaps += 1
                self._flat_s = 0.0

    def report(self) -> dict:
        return {"ball_replacements": self.ball_replacements, "battery_swaps": self.battery_swaps}


class Stopwatch(WorldDriver):
    """The experimenter's stopwatch and tape beside a trial the robot times itself (seed 002's
    Fig 5 course): ``inner`` drives the world as before, and the robot's true position is kept
    after every tick, so each traversal the robot clocked can be measured again on ground truth
    (:meth:`measure`).  World side only: the robot never reads it.
    """

    def __init__(self, inner: WorldDriver) -> None:
        self.inner = inner
        self._x_mm: list[float] = []
        self._y_mm: list[float] = []

    @property
    def finished(self) -> bool:
        return self.inner.finished

    def after_tick(self, world, tick: int) -> None:
        self.inner.after_tick(world, tick)
        x, y = world.robot.position  # after tick ``tick``: at (tick + 1) * TICK_S
        self._x_mm.append(x)
        self._y_mm.append(y)

    def report(self) -> dict:
        return self.inner.report()

    def position_at(self, t_s: float) -> tuple[float, float] | None:
        """The robot's true (x, y) mm at robot time ``t_s`` (the nearest tick), None outside the run."""
        k = round(t_s / spec.TICK_S) - 1
        if not 0 <= k < len(self._x_mm):
            return None
        return self._x_mm[k], self._y_mm[k]

    def measure(self, start_s: float, end_s: float) -> dict | None:
        """The true straight-line distance (mm) covered between robot times ``start_s`` and
        ``end_s``, and the speed over it (mm/s): what a tape from the start mark to the finish
        mark and a stopwatch give.  None when the interval is empty or outside the run."""
        a, b = self.position_at(start_s), self.position_at(end_s)
        if a is None or b is None or end_s <= start_s:
            return None
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        return {"distance_mm": d, "speed_mm_s": d / (end_s - start_s)}
