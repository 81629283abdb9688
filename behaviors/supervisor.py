"""Supervision: falls, battery changes, a lost link, a ball lost too long, stuck against a wall.

The :class:`Supervisor` is the root state machine above a trial behaviour::

    supervise/<behaviour>/...                 -- trials (acquire/... or gait/...)
    supervise/fallen                          -- wait until the body is upright again
    supervise/battery_change                  -- stand, report, wait for the swap
    supervise/link_lost                       -- the body stopped hearing us; stand, then go on
    supervise/done                            -- all trials finished

Leaving ``run`` for a fall calls ``behavior.interrupt("fell", t)`` (the acquisition trial
records a *fell* outcome; the gait trial discards the traversal: a fall ruins its timing);
leaving it for the battery or the link calls ``interrupt("battery_change" | "link_lost", t)``
and the unfinished trial is dropped and run again.  Finished results are never touched.

The detectors are small objects of their own, fed sim time and sensors, so each is testable
alone: :class:`FallDetector` (accelerometer tilt and paw contacts), :class:`BatteryWatch`,
:class:`StuckDetector` (no progress toward a target while walking at it) and
:func:`lost_for_s` (how long the ball has not been seen).

The runtime has no get-up motion (``runtime.motion`` has none; the seeds' robots had a scripted
one).  The body model gets up by itself after lying a while, as if scripted, so the behaviour
stands, keeps its head level and waits for an upright accelerometer; after
``getup_timeout_s`` it reports ``needs_help`` once and keeps waiting (a person would right it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Protocol

from ers7.errors import ConfigError
from ers7.validation import check_fields, check_number
from runtime.frames import BufferInput
from runtime.motion import HeadPosture, Stand

from .machine import Machine, State, Transition
from .motion_port import MotionPort
from .results import Event, ResultLog

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class SupervisionConfig:
    """Thresholds of the supervisor (units in the names).  Raises ``ConfigError`` naming a bad one.

    * ``fall_tilt_deg``: low-passed gravity this far from the body's z axis is a fall (the body
      model lies on its side, ~90 deg; walking pitches by under 20 deg).
    * ``fall_confirm_s``, ``upright_confirm_s``: how long a tilt / upright reading must last.
    * ``accel_tau_s``: low-pass time constant that keeps trot impacts from looking like a fall.
    * ``no_paws_fall_s``: no paw touching for this long is also a fall (a trot keeps two down).
    * ``battery_low_pct`` / ``battery_resume_pct``: stop at or below, resume at or above (swap).
    * ``resume_settle_s``: stand this long after a link loss before trials go on.
    """

    fall_tilt_deg: float = 50.0
    fall_confirm_s: float = 0.25
    upright_confirm_s: float = 0.5
    accel_tau_s: float = 0.1
    no_paws_fall_s: float = 1.0
    getup_timeout_s: float = 15.0
    battery_low_pct: float = 3.0
    battery_resume_pct: float = 90.0
    resume_settle_s: float = 0.5

    def __post_init__(self) -> None:
        check_fields(self, [f.name for f in fields(self)], lo=0.0, lo_open=True)
        check_fields(self, ("fall_tilt_deg",), hi=90.0, hi_open=True)
        if not self.battery_low_pct < self.battery_resume_pct <= 100.0:
            raise ConfigError(f"SupervisionConfig.battery_low_pct = {self.battery_low_pct}: must be "
                              f"below battery_resume_pct = {self.battery_resume_pct} (<= 100)")


class FallDetector:
    """Fallen / upright from the accelerometer (specific force, body frame, z up when standing)
    and the paw switches, with confirmation times; all in sim seconds."""

    def __init__(self, config: SupervisionConfig = SupervisionConfig()) -> None:
        self.c = config
        self._g: tuple[float, float, float] | None = None
        self._t: float | None = None
        self._tilted_since: float | None = None
        self._upright_since: float | None = None
        self._no_paws_since: float | None = None
        self.tilt_deg = 0.0

    def update(self, t_s: float, accel_m_s2: tuple[float, float, float],
               paws: tuple[bool, ...]) -> None:
        ax, ay, az = accel_m_s2
        if self._g is None or self._t is None:
            self._g = (float(ax), float(ay), float(az))
        else:
            # First-order low-pass: trot impacts are short, lying on the side is not.
            k = min(1.0, max(0.0, t_s - self._t) / self.c.accel_tau_s)
            gx, gy, gz = self._g
            self._g = (gx + k * (ax - gx), gy + k * (ay - gy), gz + k * (az - gz))  # unrolled: every sample
        self._t = t_s
        gx, gy, gz = self._g
        n = math.sqrt(gx * gx + gy * gy + gz * gz)  # sum()'s order: from the left
        self.tilt_deg = 90.0 if n < 0.3 * GRAVITY_M_S2 else math.degrees(
            math.acos(max(-1.0, min(1.0, self._g[2] / n))))
        tilted = self.tilt_deg > self.c.fall_tilt_deg
        upright = self.tilt_deg < 0.5 * self.c.fall_tilt_deg and any(paws)
        self._tilted_since = (self._tilted_since if self._tilted_since is not None else t_s) if tilted else None
        self._upright_since = (self._upright_since if self._upright_since is not None else t_s) if upright else None
        self._no_paws_since = ((self._no_paws_since if self._no_paws_since is not None else t_s)
                               if not any(paws) else None)

    @property
    def fallen(self) -> bool:
        t = self._t
        if t is None:
            return False
        return ((self._tilted_since is not None and t - self._tilted_since >= self.c.fall_confirm_s)
                or (self._no_paws_since is not None and t - self._no_paws_since >= self.c.no_paws_fall_s))

    @property
    def upright(self) -> bool:
        t = self._t
        return (t is not None and self._upright_since is not None
                and t - self._upright_since >= self.c.upright_confirm_s)

    def why(self) -> str:
        return f"low-passed accelerometer {self.tilt_deg:.0f} deg from vertical" + (
            ", no paw contact" if self._no_paws_since is not None else "")


class BatteryWatch:
    """Low at or below ``battery_low_pct``; swapped at or above ``battery_resume_pct``."""

    def __init__(self, config: SupervisionConfig = SupervisionConfig()) -> None:
        self.c = config
        self.pct = 100.0

    def update(self, battery_pct: float) -> None:
        self.pct = float(battery_pct)

    @property
    def low(self) -> bool:
        return self.pct <= self.c.battery_low_pct

    @property
    def swapped(self) -> bool:
        return self.pct >= self.c.battery_resume_pct


class StuckDetector:
    """Stuck: walking at a target for ``window_s`` while its perceived distance fell by less than
    ``progress_mm`` (a wall holds the body; the stance feet slip).  Percept-only: there is no
    odometry to compare against, so a target that recedes as fast as we walk also looks stuck
    (the ball rolling away ahead -- which the approach then simply keeps chasing)."""

    def __init__(self, window_s: float = 4.0, progress_mm: float = 40.0) -> None:
        check_number("StuckDetector", "window_s", window_s, lo=0.0, lo_open=True)
        check_number("StuckDetector", "progress_mm", progress_mm, lo=0.0, lo_open=True)
        self.window_s = window_s
        self.progress_mm = progress_mm
        self._start: tuple[float, float] | None = None
        self.stuck = False

    def reset(self) -> None:
        self._start = None
        self.stuck = False

    def update(self, t_s: float, walking: bool, distance_mm: float | None) -> bool:
        if not walking or distance_mm is None or not math.isfinite(distance_mm):
            self.reset()
            return False
        if self._start is None:
            self._start = (t_s, distance_mm)
        t0, d0 = self._start
        if t_s - t0 >= self.window_s:
            self.stuck = d0 - distance_mm < self.progress_mm
            self._start = (t_s, distance_mm)  # next window
        return self.stuck


def lost_for_s(t_s: float, last_seen_s: float | None, since_s: float) -> float:
    """Seconds the ball has not been seen at ``t_s``; counted from ``since_s`` (the trial's start)
    if it was never seen or last seen before then."""
    ref = since_s if last_seen_s is None else max(last_seen_s, since_s)
    return max(0.0, t_s - ref)


class TrialBehavior(Protocol):
    """What the supervisor needs of a trial behaviour (acquisition, gait trial)."""

    machine: Machine
    log: ResultLog

    @property
    def done(self) -> bool: ...

    def interrupt(self, kind: str, t_s: float) -> None: ...

    def observe(self, inp: BufferInput) -> None: ...


class Supervisor:
    """The root machine over ``behavior`` (see the module docstring).  ``motion`` is the port
    the behaviour also uses; while paused the supervisor stands the robot with the head level."""

    def __init__(self, behavior: TrialBehavior, motion: MotionPort,
                 config: SupervisionConfig = SupervisionConfig()) -> None:
        self.behavior = behavior
        self.motion = motion
        self.config = config
        self.falls = FallDetector(config)
        self.battery = BatteryWatch(config)
        self.log = behavior.log
        self.link_ok = True
        self._link_was_lost = False
        self._help_reported = False
        self.fall_count = 0
        self.battery_changes = 0
        self.link_losses = 0
        tr = Transition
        # The run state is named after the behaviour: paths read "supervise/acquire/approach/slow".
        self.run_state = run = behavior.machine.name
        run_exits = [
            tr("fallen", lambda v: self.falls.fallen, lambda v: "fall: " + self.falls.why()),
            tr("battery_change", lambda v: self.battery.low,
               lambda v: f"battery low: {self.battery.pct:.1f} % <= {config.battery_low_pct} %"),
            tr("link_lost", lambda v: self._link_was_lost, "the link to the body was lost"),
            tr("done", lambda v: self.behavior.done, "all trials finished"),
        ]
        self.machine = Machine("supervise", [
            State(self.run_state, run_exits, sub=behavior.machine),
            State("fallen", [
                tr("battery_change", lambda v: self.battery.low, "battery low while fallen"),
                tr(run, lambda v: self.falls.upright, "upright again"),
            ], action=self._fallen_action, on_enter=self._enter_fallen),
            State("battery_change", [
                tr(run, lambda v: self.battery.swapped and not self.falls.fallen,
                   lambda v: f"battery swapped: {self.battery.pct:.1f} %"),
            ], action=self._pause_action, on_enter=self._enter_battery),
            State("link_lost", [
                tr(run, lambda v: self.link_ok and v.state_time_s >= config.resume_settle_s,
                   "link restored and settled"),
            ], action=self._pause_action, on_enter=self._enter_link_lost),
            State("done", action=self._pause_action, final=True),
        ], initial=run)

    # --- inputs ---------------------------------------------------------------------------

    def tick(self, inp: BufferInput) -> None:
        t = inp.sim_time_s
        s = inp.sensors
        self.falls.update(t, s.accel_m_s2, s.paws)
        self.battery.update(s.battery_pct)
        self.behavior.observe(inp)
        self.machine.tick(t)

    def on_link_lost(self) -> None:
        # No tick runs while the link is down; stand now so the last command is a safe one.
        self.link_ok = False
        self._link_was_lost = True
        self.motion.legs(Stand())

    def on_link_restored(self) -> None:
        self.link_ok = True

    @property
    def finished(self) -> bool:
        return self.machine.done

    # --- states ---------------------------------------------------------------------------

    def _pause_action(self, v) -> None:
        self.motion.legs(Stand())
        self.motion.head(HeadPosture())

    def _enter_fallen(self, v) -> None:
        self.fall_count += 1
        self._help_reported = False
        self.log.append(Event(v.t_s, "fall", self.falls.why()))
        self.behavior.interrupt("fell", v.t_s)

    def _fallen_action(self, v) -> None:
        self._pause_action(v)
        if v.state_time_s >= self.config.getup_timeout_s and not self._help_reported:
            self._help_reported = True
            self.log.append(Event(v.t_s, "needs_help", f"still down after {v.state_time_s:.1f} s"))

    def _enter_battery(self, v) -> None:
        self.battery_changes += 1
        self.log.append(Event(v.t_s, "battery_change", f"{self.battery.pct:.1f} %"))
        self.behavior.interrupt("battery_change", v.t_s)

    def _enter_link_lost(self, v) -> None:
        self._link_was_lost = False
        self.link_losses += 1
        self.log.append(Event(v.t_s, "link_lost", "resumed after the link came back"))
        self.behavior.interrupt("link_lost", v.t_s)

    def report_dict(self) -> dict:
        return {"state": self.machine.path, "falls": self.fall_count,
                "battery_changes": self.battery_changes, "link_losses": self.link_losses,
                "events": self.log.event_counts()}
