"""The landmark-timed gait trial of seed 002 Fig 5, with seed 004's stability measures.

The robot walks back and forth between a pair of landmarks (``a`` and ``b``), timing itself from
vision alone.  Each leg of the walk (``gait/...``)::

    begin (decision: enough traversals -> done, else find)
    find        turn in place until the landmark ahead is seen within align_tol_deg
    walk        walk at it with the current gait, head steady (or sweeping seed 004's compensatory
                ellipse, behaviors.head_compensation, when the config's head values ask); the clock starts when the
                landmark's perceived distance crosses start_dist_mm and stops when it crosses
                finish_dist_mm ("close enough": the robot then turns to the other landmark)

A traversal's time is interpolated between the two frames either side of each line, so the
30 Hz frame rate does not quantise it; its speed is the course ``start_dist_mm -
finish_dist_mm`` over that time.  Score: the mean speed of ``traversals`` (3, seed 002) timed
traversals, in mm/s.  A leg that starts inside the start line (the first one, from wherever the
robot was put down) is walked but not timed.

Per traversal (between the two crossings) also seed 004's measures, unnormalised and normalised:
the standard deviation of each accelerometer axis (``accel_std_m_s2`` is their mean, M_a before
normalisation), the mean distance of the landmark centroid from the image centre (px; ``m_d`` /
image half-diagonal) and the mean |slope - 90 deg| (``m_theta`` = that / 90 deg).  Each camera
frame counts once (by its capture time).  Departure: seed 004 normalises against the initial
gait's values, which belong to the learner, not the robot; the robot reports raw values.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ers7.errors import ConfigError
from ers7.validation import check_fields, check_integer
from runtime.frames import BufferInput
from runtime.motion import HeadPosture, Stand, TurnInPlace, Walk
from runtime.motion.requests import MAX_TURN_RATE_RAD_S
from runtime.percept_source import PerceptSource
from runtime.world_model import LandmarkObservation

from .head_compensation import HeadMotion
from .machine import Machine, State, Transition
from .motion_port import MotionPort
from .results import Event, ResultLog


#: the head's ellipse is centred at most this far off the body's axis (a landmark further round
#: is lost to the walk anyway: find turns the body to it)
_MAX_PAN_CENTRE_RAD = math.radians(45.0)


@dataclass(frozen=True)
class GaitTrialConfig:
    """The course and the trial (units in the names; values ours).  Raises ``ConfigError``
    naming a bad value."""

    landmark_a: str = "beacon_a"
    landmark_b: str = "beacon_b"
    traversals: int = 3                 # seed 002: each policy evaluated three times
    start_dist_mm: float = 2200.0
    finish_dist_mm: float = 700.0
    speed_fraction: float = 1.0
    heading_gain: float = 1.0           # Walk.turn_deg per degree of landmark bearing
    max_heading_turn_deg: float = 20.0
    align_tol_deg: float = 10.0
    find_turn_rate_rad_s: float = 1.5
    find_timeout_s: float = 30.0
    landmark_lost_s: float = 2.0
    traversal_timeout_s: float = 40.0
    image_half_diagonal_px: float = math.hypot(104.0, 80.0)
    # The trot pitches the body nose-down (about 15 deg for the Fig 7 gaits); nodding the head up
    # keeps a beacon's two bands in view, which its identity needs.
    head_nod_up_rad: float = 0.3
    # A traversal clocked faster than this many times the gait's no-slip speed (the engine's
    # kinematic bound for a trot whose feet do not slip) is a timing error -- a landmark's
    # distance read wrong at the start or the finish line -- and is discarded and walked again,
    # as a team would discard an Aibo clocked at 1.7 m/s.  Assumption, range 1.25-2: plausible
    # traversals reach about 0.8x, the errors seen 4-10x.
    max_speed_ratio: float = 1.5
    # Seed 004's compensatory head motion while walking (behaviors.head_compensation; all zero:
    # none, the head held level and centred as seed 002's trial and seed 004's first experiment).
    head_tilt_limit_deg: float = 0.0
    head_tilt_increment_deg: float = 0.0
    head_pan_limit_deg: float = 0.0
    head_pan_increment_deg: float = 0.0

    def __post_init__(self) -> None:
        n = "GaitTrialConfig"
        for name in ("landmark_a", "landmark_b"):
            v = getattr(self, name)
            if not isinstance(v, str) or not v:
                raise ConfigError(f"{n}.{name} = {v!r}: must be a landmark name")
        if self.landmark_a == self.landmark_b:
            raise ConfigError(f"{n}: landmark_a and landmark_b are both {self.landmark_a!r}")
        check_integer(n, "traversals", self.traversals, lo=1)
        check_fields(self, ("start_dist_mm", "finish_dist_mm", "heading_gain", "max_heading_turn_deg",
                            "align_tol_deg", "find_timeout_s", "landmark_lost_s", "traversal_timeout_s",
                            "image_half_diagonal_px"), lo=0.0, hi=1e6, lo_open=True)
        if not self.start_dist_mm > self.finish_dist_mm:
            raise ConfigError(f"{n}.start_dist_mm = {self.start_dist_mm}: must exceed "
                              f"finish_dist_mm = {self.finish_dist_mm}")
        check_fields(self, ("speed_fraction",), lo=0.0, hi=1.0, lo_open=True)
        check_fields(self, ("max_speed_ratio",), lo=1.0, hi=1e3)
        check_fields(self, ("find_turn_rate_rad_s",), lo=0.0, hi=MAX_TURN_RATE_RAD_S, lo_open=True)
        self.head_motion  # noqa: B018  (checks the four head values, naming a bad one)

    @property
    def head_motion(self) -> HeadMotion:
        return HeadMotion(self.head_tilt_limit_deg, self.head_tilt_increment_deg,
                          self.head_pan_limit_deg, self.head_pan_increment_deg)

    @property
    def course_mm(self) -> float:
        return self.start_dist_mm - self.finish_dist_mm


@dataclass(frozen=True)
class Traversal:
    """One timed traversal toward landmark ``to`` (times in sim s, speed mm/s)."""

    index: int
    to: str
    start_s: float
    end_s: float
    course_mm: float
    speed_mm_s: float
    accel_std_m_s2: float
    accel_std_xyz_m_s2: tuple[float, float, float]
    centroid_offset_px: float | None
    m_d: float | None
    slope_error_deg: float | None
    m_theta: float | None
    frames: int
    ticks: int

    @property
    def time_s(self) -> float:
        return self.end_s - self.start_s

    def to_dict(self) -> dict:
        d = asdict(self)
        d["time_s"] = self.time_s
        return d


def _crossing_s(line_mm: float, prev: tuple[float, float], now: tuple[float, float]) -> float | None:
    """Time (s) the distance crossed ``line_mm`` going down between two (t_s, d_mm) frames."""
    (t0, d0), (t1, d1) = prev, now
    if d0 > line_mm >= d1:
        return t0 + (t1 - t0) * (d0 - line_mm) / (d0 - d1)
    return None


class GaitTrials:
    """The gait trial as a behaviour (module docstring); driven by a Supervisor."""

    def __init__(self, percepts: PerceptSource, motion: MotionPort,
                 config: GaitTrialConfig = GaitTrialConfig(), *, log: ResultLog | None = None) -> None:
        self.config = config
        self.percepts = percepts
        self.motion = motion
        self.log = log if log is not None else ResultLog()
        self.target = config.landmark_b
        self.inp: BufferInput | None = None
        self.seen: LandmarkObservation | None = None   # latest sighting of the target
        self._new_frame = False
        self._prev: tuple[float, float] | None = None
        self._clock_s: float | None = None
        self._finish_s: float | None = None
        self._accel: list[tuple[float, float, float]] = []
        self._offsets: list[float] = []
        self._slopes: list[float] = []
        self._frames = 0
        self._walk_open = False
        self._since_s = -math.inf
        self._last_frame_s: float | None = None
        self._head = config.head_motion
        self._pan_centre_rad = 0.0
        self.stopped = False
        tr, c = Transition, config
        self.machine = Machine("gait", [
            State("begin", [
                tr("done", lambda v: len(self.log.results) >= c.traversals,
                   f"{c.traversals} traversals timed"),
                tr("find", lambda v: True, lambda v: f"next: walk to {self.target}"),
            ], decision=True),
            State("find", [
                tr("walk", self._aligned, lambda v: f"{self.target} ahead at "
                   f"{math.degrees(self.seen.bearing_rad):.1f} deg"),
                tr("stop", lambda v: v.state_time_s >= c.find_timeout_s,
                   f"no landmark found in {c.find_timeout_s} s"),
            ], on_enter=self._enter_find, action=self._find_action),
            State("walk", [
                tr("arrive", lambda v: self._finish_s is not None,
                   lambda v: f"{self.target} within {c.finish_dist_mm:.0f} mm"),
                tr("find", lambda v: self._lost(), f"landmark unseen for {c.landmark_lost_s} s"),
                tr("find", lambda v: v.state_time_s >= c.traversal_timeout_s,
                   f"no finish in {c.traversal_timeout_s} s"),
            ], on_enter=self._enter_walk, action=self._walk_action),
            State("arrive", [tr("begin", lambda v: True, "turn to the other landmark")],
                  on_enter=self._arrive, decision=True),
            # A course without its landmarks is a scenario error the robot cannot fix: it stops.
            State("stop", action=self._stand, on_enter=self._enter_stop, final=True),
            State("done", action=self._stand, final=True),
        ], initial="begin")

    # --- inputs ---------------------------------------------------------------------------

    def observe(self, inp: BufferInput) -> None:
        self.inp = inp
        self._refresh()
        if self.machine.state != "walk":
            return
        obs = self.seen
        if self._clock_s is not None and self._finish_s is None:
            # every 8 ms sample of the buffer, as seed 004 measured: not only the newest
            for _, sensors in (inp.samples or ((inp.joints, inp.sensors),)):
                self._accel.append(tuple(sensors.accel_m_s2))
        if self._new_frame and obs.distance_mm is not None:
            now = (obs.t_s, obs.distance_mm)
            if self._prev is not None:
                if self._clock_s is None:
                    self._clock_s = _crossing_s(self.config.start_dist_mm, self._prev, now)
                    if self._clock_s is None and obs.distance_mm <= self.config.finish_dist_mm:
                        self._finish_s = obs.t_s  # started inside the course: arrive, untimed
                elif self._finish_s is None:
                    self._finish_s = _crossing_s(self.config.finish_dist_mm, self._prev, now)
            elif obs.distance_mm <= self.config.finish_dist_mm:
                self._finish_s = obs.t_s  # already there: turn, untimed
            self._prev = now
            if self._clock_s is not None and self._finish_s is None:
                self._frames += 1
                if obs.centroid_offset_px is not None:
                    self._offsets.append(math.hypot(*obs.centroid_offset_px))
                if obs.slope_deg is not None:
                    self._slopes.append(abs(obs.slope_deg - 90.0))

    def _refresh(self) -> None:
        """The current target's sighting, if made since the current state began (an older one
        belongs to a previous leg, or the other side of a turn); and whether it is a new frame."""
        obs = self.percepts.landmark(self.target)
        if obs is not None and obs.t_s < self._since_s:
            obs = None
        self._new_frame = obs is not None and obs.t_s != self._last_frame_s
        if self._new_frame:
            self._last_frame_s = obs.t_s
        self.seen = obs

    @property
    def done(self) -> bool:
        return self.machine.done

    def interrupt(self, kind: str, t_s: float) -> None:
        """Any interruption discards the leg being walked (its timing is spoilt)."""
        if self._walk_open and self._clock_s is not None:
            self.log.append(Event(t_s, "traversal_discarded", f"{kind} while walking to {self.target}"))
        self._walk_open = False

    # --- states ---------------------------------------------------------------------------

    def _aligned(self, v) -> bool:
        self._refresh()   # the target may have changed on this very tick
        s = self.seen
        return s is not None and abs(s.bearing_rad) < math.radians(self.config.align_tol_deg)

    def _lost(self) -> bool:
        t = self.inp.sim_time_s if self.inp is not None else 0.0
        last = max(self.seen.t_s if self.seen is not None else -math.inf, self._since_s)
        return t - last >= self.config.landmark_lost_s

    def _enter_find(self, v) -> None:
        self._since_s = v.t_s
        self._refresh()

    def _find_action(self, v) -> None:
        s = self.seen
        # Turn the short way when the landmark is in view, else keep turning left.
        sign = -1.0 if (s is not None and not self._lost() and s.bearing_rad < 0) else 1.0
        self.motion.head(HeadPosture(tilt2_rad=self.config.head_nod_up_rad))
        self.motion.legs(TurnInPlace(sign * self.config.find_turn_rate_rad_s))

    def _enter_walk(self, v) -> None:
        # The aligning sighting was made in find; walk keeps using sightings from then on.
        self._pan_centre_rad = self.seen.bearing_rad if self.seen is not None else 0.0
        self._prev = None
        self._clock_s = self._finish_s = None
        self._accel, self._offsets, self._slopes = [], [], []
        self._frames = 0
        self._walk_open = True

    def _walk_action(self, v) -> None:
        c = self.config
        s = self.seen
        turn = 0.0
        if s is not None and not self._lost():
            turn = max(-c.max_heading_turn_deg,
                       min(c.max_heading_turn_deg, c.heading_gain * math.degrees(s.bearing_rad)))
        if self._head.moves:
            # seed 004 Fig 2: the head sweeps its ellipse about the landmark's direction
            if s is not None and not self._lost():
                self._pan_centre_rad = max(-_MAX_PAN_CENTRE_RAD, min(_MAX_PAN_CENTRE_RAD, s.bearing_rad))
            tilt_off, pan_off = self._head.offsets_rad(v.state_time_s, 0.0)
            self.motion.head(HeadPosture(tilt2_rad=c.head_nod_up_rad + tilt_off, pan_rad=self._pan_centre_rad + pan_off))
        else:
            # Head level and centred: seed 004's image measures assume a steady forward camera.
            self.motion.head(HeadPosture(tilt2_rad=c.head_nod_up_rad))
        self.motion.legs(Walk(speed_fraction=c.speed_fraction, turn_deg=turn))

    def _arrive(self, v) -> None:
        if self._clock_s is not None and self._walk_open:
            c = self.config
            t = self._finish_s - self._clock_s
            bound = c.max_speed_ratio * self.motion.engine.nominal_speed_mm_s(c.speed_fraction)
            if t > 0 and c.course_mm / t <= bound:
                self._append_traversal()
            else:
                self.log.append(Event(v.t_s, "traversal_implausible",
                                      f"to {self.target}: {c.course_mm:.0f} mm in {t:.2f} s is faster than "
                                      f"{bound:.0f} mm/s ({c.max_speed_ratio:g}x the gait's no-slip speed)"))
        else:
            self.log.append(Event(v.t_s, "traversal_untimed",
                                  f"to {self.target}: started inside the start line"))
        self._walk_open = False
        self.target = (self.config.landmark_a if self.target == self.config.landmark_b
                       else self.config.landmark_b)
        self._since_s = math.inf   # nothing seen of the new target counts until find begins
        self._last_frame_s = None

    def _append_traversal(self) -> None:
        c = self.config
        t = self._finish_s - self._clock_s
        acc = np.array(self._accel, dtype=float).reshape(-1, 3)
        std = tuple(float(x) for x in (acc.std(axis=0) if len(acc) > 1 else np.zeros(3)))
        off = float(np.mean(self._offsets)) if self._offsets else None
        slope = float(np.mean(self._slopes)) if self._slopes else None
        self.log.append(Traversal(
            index=len(self.log.results), to=self.target, start_s=self._clock_s,
            end_s=self._finish_s, course_mm=c.course_mm,
            speed_mm_s=c.course_mm / t if t > 0 else math.inf,
            accel_std_m_s2=float(np.mean(std)), accel_std_xyz_m_s2=std,
            centroid_offset_px=off, m_d=None if off is None else off / c.image_half_diagonal_px,
            slope_error_deg=slope, m_theta=None if slope is None else slope / 90.0,
            frames=self._frames, ticks=len(acc)))

    def _enter_stop(self, v) -> None:
        self.stopped = True
        self.log.append(Event(v.t_s, "trial_stopped", f"{self.target} not found"))

    def _stand(self, v) -> None:
        self.motion.legs(Stand())
        self.motion.head(HeadPosture(tilt2_rad=self.config.head_nod_up_rad))

    # --- report ---------------------------------------------------------------------------

    def report_dict(self) -> dict:
        rs = self.log.results

        def mean(key):
            vals = [getattr(r, key) for r in rs if getattr(r, key) is not None]
            return float(np.mean(vals)) if vals else None

        return {"traversals": len(rs), "speed_mm_s": mean("speed_mm_s"),
                "accel_std_m_s2": mean("accel_std_m_s2"),
                "centroid_offset_px": mean("centroid_offset_px"), "m_d": mean("m_d"),
                "slope_error_deg": mean("slope_error_deg"), "m_theta": mean("m_theta"),
                "stopped": self.stopped}
