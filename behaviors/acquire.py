"""The ball-acquisition trial of seed 000 Fig 3 (5 parameters) and seed 001 Fig 3 (4 parameters).

One trial, as a state machine (``acquire/...``)::

    begin  (decision: all trials done -> done, else a new trial -> search)
    search/scan -> search/turn      head scan (random first direction), then turn in place
    approach/{turn, walk, slow}     |bearing| > turn_cutoff: turn toward the ball;
                                    else farther than slowdown_dist: walk at max speed;
                                    else walk at slowdown_factor x max speed
    capture                         closer than capture_dist and within capture_angle:
                                    lower the head over the ball (Capture), then read the sensor
    look                            not captured: head up, see where the ball went
    record (decision)               append the trial's result -> kick if captured, else turn_around
    kick                            kick toward the side the field centre lies on
    turn_around                     turn ~180 deg in place (Fig 3 line 27), then begin

Capture is decided by the robot's own sensors, selectable (``AcquisitionConfig.capture_sensor``):
``"head_tilt"`` (seed 000: the measured tilt1 stops short of its command because the ball blocks
the chin) or ``"chest_ir"`` (seed 001: the chest IR reads near).  Score = captures / trials.

How the robot tells failures apart, from its own percepts (``TrialResult.outcome``), and where it
cannot (``TrialResult.truth``, filled by the optional ``ground_truth_outcome`` hook from the
scenario, for reports only -- decisions never use it):

* ``captured`` -- the capture sensor says so.  Wrong only when the sensor is (a ball against
  the chin but not held reads as blocked; a noisy chest IR).
* ``bumped_by_body`` -- during the approach, within ``bump_near_mm``, the perceived ball
  distance jumped away by more than ``bump_jump_mm``: the chest or legs pushed it before the
  head came down.  A ball rolling away on its own looks the same.
* ``knocked_by_head`` -- not captured, and after lifting the head the ball is out of sight or
  more than ``knock_jump_mm`` farther than when the capture began: the descending head pushed it.
* ``missed`` -- not captured and the ball is still about where it was: the head came down
  beside or short of it.  The robot cannot see under its chin, so knocked-vs-missed is its
  best guess; the ground truth hook is the referee.
* ``lost_ball`` -- not seen for ``lost_ball_limit_s`` during the trial.
* ``timeout`` -- the trial ran for ``trial_timeout_s`` without a capture attempt finishing.
* ``stuck`` -- walking at the ball without getting closer for ``stuck_window_s`` (a wall).
  Not in the issue's list; a trial that ends this way is a failed one.
* ``fell`` -- the supervisor saw a fall during the trial.

Departures from the seeds (each also in ``docs/behaviors.md``): the 4-parameter policy has no
``turn_cutoff``, yet the robot must turn when the ball is behind it, so it uses the fixed
``AcquisitionConfig.fixed_turn_cutoff_deg`` (90 deg, the seed 000 initial value); a bump ends the
trial (``end_on_bump``; Fig 3 would keep chasing the ball, which makes the next "trial" start
beside it); the ~180 deg turn is timed from the commanded rate (the ERS-7 has no gyro).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_fields, check_integer
from runtime.frames import BufferInput
from runtime.motion import Capture, HeadPosture, Kick, Stand, TurnInPlace, Walk
from runtime.motion.requests import MAX_TURN_RATE_RAD_S
from runtime.motion.scripts import CAPTURE_POSE_RAD
from runtime.percept_source import PerceptSource, Pose2D

from .acquisition_policy import AcquisitionPolicy, AcquisitionPolicy4, AcquisitionPolicy5
from .chest_ir import body_pitch_rad, chest_ir_floor_mm
from .machine import Machine, State, Transition
from .motion_port import MotionPort
from .results import Event, ResultLog
from .supervisor import StuckDetector, lost_for_s

OUTCOMES = ("captured", "knocked_by_head", "bumped_by_body", "missed", "lost_ball", "timeout",
            "fell", "stuck")
#: What ground truth may say besides an outcome: the capture sensor was wrong -- it said captured
#: and the ball was not held (``not_held``: a noisy chest IR), or the reverse (``held_but_missed``).
TRUTH_LABELS = OUTCOMES + ("not_held", "held_but_missed")
CAPTURE_SENSORS = ("head_tilt", "chest_ir")


#: How far the neck (tilt1) and the nod (tilt2) may look down at the ball on the approach (rad
#: below the body's own level).  The nod goes to its own limit (15 deg), the neck stays level:
#: nodding turns the camera 15 deg down for an 18 mm drop of the nose, where lowering the neck
#: drops it ~1.7 mm a degree.  On the Fig 7 learned walk the chin then clears the ball's top by
#: ~17 mm (8 mm on the fast PG walk, which stands lower) -- more than the trot's +-4 mm bob -- and
#: the ball's centre stays in view down to ~175 mm from the neck instead of ~260 with the head
#: level, so the capture decision rests on sightings, not on dead reckoning (docs/behaviors.md).
APPROACH_MAX_NECK_RAD = 0.0
APPROACH_MAX_NOD_RAD = math.radians(15.0)


@dataclass(frozen=True)
class AcquisitionConfig:
    """Everything about the trial that is not the learned policy (units in the names; the
    values are ours unless a seed is named).  Raises ``ConfigError`` naming a bad value.

    Sensor thresholds: ``tilt_block_margin_deg`` -- measured tilt1 this far above its command
    means blocked (the body model stops > 8 deg short when it holds the ball);
    ``chest_ir_capture_mm`` -- a chest IR reading below this is the ball (the body model reads
    < 120 mm with the ball held and about 15 mm more over bare carpet: calibrate per body).
    """

    capture_sensor: str = "head_tilt"
    trials: int = 12                     # seed 000/001: n = 12 per policy
    max_speed_fraction: float = 1.0      # Fig 3 "maxspeed", as a Walk.speed_fraction
    fixed_turn_cutoff_deg: float = 90.0  # for the 4-parameter policy (departure, see module doc)
    turn_gain_per_s: float = 3.0         # turn rate = gain x bearing, clipped to the two below
    min_turn_rate_rad_s: float = 0.6
    max_turn_rate_rad_s: float = 2.5
    scan_pan_deg: float = 80.0
    scan_tilt1_deg: float = -30.0        # the near row (see search_far_depression_deg)
    search_far_depression_deg: float = 10.0
    scan_s: float = 3.0                  # head scan before turning in place
    search_turn_rate_rad_s: float = 1.5
    lost_ball_limit_s: float = 15.0
    trial_timeout_s: float = 60.0
    stuck_window_s: float = 4.0
    stuck_progress_mm: float = 40.0
    capture_walk_s: float = 0.25         # keep walking while the head comes down, then stand
    capture_settle_s: float = 0.2        # after the commanded head arrives, let the servo catch up
    capture_check_max_s: float = 1.2
    tilt_block_margin_deg: float = 8.0
    chest_ir_capture_mm: float = 110.0
    chest_window_s: float = 0.25
    look_s: float = 0.6
    knock_jump_mm: float = 100.0
    bump_near_mm: float = 250.0
    bump_jump_mm: float = 100.0
    end_on_bump: bool = True
    kick_timeout_s: float = 3.0
    turn_around_rate_rad_s: float = 1.5
    turn_around_deg: float = 180.0
    default_kick: str = "left"           # when there is no pose estimate

    def __post_init__(self) -> None:
        n = "AcquisitionConfig"
        if self.capture_sensor not in CAPTURE_SENSORS:
            raise ConfigError(f"{n}.capture_sensor = {self.capture_sensor!r}; valid: "
                              f"{', '.join(CAPTURE_SENSORS)}")
        if self.default_kick not in ("left", "right"):
            raise ConfigError(f"{n}.default_kick = {self.default_kick!r}; valid: left, right")
        check_integer(n, "trials", self.trials, lo=1)
        if not isinstance(self.end_on_bump, bool):
            raise ConfigError(f"{n}.end_on_bump = {self.end_on_bump!r}: must be a bool")
        check_fields(self, ("max_speed_fraction",), lo=0.0, hi=1.0, lo_open=True)
        check_fields(self, ("fixed_turn_cutoff_deg",), lo=0.0, hi=180.0, lo_open=True)
        check_fields(self, ("min_turn_rate_rad_s", "max_turn_rate_rad_s", "search_turn_rate_rad_s",
                            "turn_around_rate_rad_s"), lo=0.0, hi=MAX_TURN_RATE_RAD_S, lo_open=True)
        if self.min_turn_rate_rad_s > self.max_turn_rate_rad_s:
            raise ConfigError(f"{n}.min_turn_rate_rad_s = {self.min_turn_rate_rad_s}: exceeds "
                              f"max_turn_rate_rad_s = {self.max_turn_rate_rad_s}")
        check_fields(self, ("scan_pan_deg",), lo=0.0, hi=88.0)
        check_fields(self, ("scan_tilt1_deg",), lo=-75.0, hi=0.0)
        check_fields(self, ("search_far_depression_deg",), lo=-20.0, hi=45.0)
        check_fields(self, ("turn_gain_per_s", "scan_s", "lost_ball_limit_s", "trial_timeout_s",
                            "stuck_window_s", "stuck_progress_mm", "capture_check_max_s",
                            "tilt_block_margin_deg", "chest_ir_capture_mm", "chest_window_s", "look_s",
                            "knock_jump_mm", "bump_near_mm", "bump_jump_mm", "kick_timeout_s",
                            "turn_around_deg"), lo=0.0, hi=1e6, lo_open=True)
        check_fields(self, ("capture_walk_s", "capture_settle_s"), lo=0.0, hi=1e6)


@dataclass(frozen=True)
class TrialResult:
    """One finished acquisition trial.  ``outcome`` is the robot's own label (one of
    :data:`OUTCOMES`), ``truth`` the scenario's (or None), ``detail`` the sensor evidence."""

    index: int
    outcome: str
    truth: str | None
    detail: str
    start_s: float
    end_s: float
    sensor: str
    kick: str | None = None

    @property
    def captured(self) -> bool:
        return self.outcome == "captured"

    def to_dict(self) -> dict:
        d = asdict(self)
        d["duration_s"] = self.end_s - self.start_s
        return d


GroundTruthHook = Callable[[int, str], "str | None"]


def field_centre_side(pose: Pose2D | None) -> str | None:
    """``"left"`` or ``"right"``: the side of the robot the field centre (origin) lies on, from
    a pose estimate; None without one."""
    if pose is None:
        return None
    return "left" if pose.bearing_to_rad(0.0, 0.0) >= 0.0 else "right"


def head_tilt_says(measured_rad, margin_deg: float) -> tuple[bool, str]:
    """Seed 000's capture sensor: is the measured tilt1 (in ``measured_rad``, the 15 joint angles)
    more than ``margin_deg`` short of the capture command (the ball blocks the chin)?  Returns
    (held, the evidence in words)."""
    measured = float(measured_rad[spec.NECK_TILT1])
    short_deg = math.degrees(measured - CAPTURE_POSE_RAD[0])
    held = short_deg > margin_deg
    return held, (f"head tilt1 measured {math.degrees(measured):.1f} deg, {short_deg:.1f} deg short of "
                  f"its command ({'>' if held else '<='} {margin_deg} deg)")


class AcquisitionTrials:
    """The acquisition trials as a behaviour (module docstring).  Driven by a
    :class:`~behaviors.supervisor.Supervisor`, which calls :meth:`observe` then ticks
    :attr:`machine` each tick.

    ``rng`` decides each search's first scan/turn direction.  ``ground_truth_outcome(index,
    robot_outcome)`` may return the world's label for the trial (scenario side only).
    """

    def __init__(self, policy: AcquisitionPolicy, percepts: PerceptSource, motion: MotionPort,
                 rng: np.random.Generator, config: AcquisitionConfig = AcquisitionConfig(), *,
                 ground_truth_outcome: GroundTruthHook | None = None,
                 log: ResultLog | None = None) -> None:
        if not isinstance(policy, (AcquisitionPolicy4, AcquisitionPolicy5)):
            raise ConfigError(f"policy must be an AcquisitionPolicy4 or 5, got {policy!r}")
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.policy = policy
        self.config = config
        self.percepts = percepts
        self.motion = motion
        self.rng = rng
        self.truth_hook = ground_truth_outcome
        self.log = log if log is not None else ResultLog()
        self.turn_cutoff_rad = math.radians(policy.turn_cutoff_or(config.fixed_turn_cutoff_deg))
        self.stuck = StuckDetector(config.stuck_window_s, config.stuck_progress_mm)
        self.inp: BufferInput | None = None
        self.ball = percepts.ball()
        self._trial_open = False
        self._trial_start_s = 0.0
        self._pending: tuple[str, str] | None = None   # (outcome, detail) of the trial ending
        self._captured: bool | None = None
        self._capture_start_dist = math.inf
        self._chest: list[tuple[float, float | None]] = []
        self._chest_blind_checks = 0  # capture checks where the floor itself reads near
        self._min_dist = math.inf
        self._scan_sign = 1.0
        self._settled_at: float | None = None
        self._kick_side: str | None = None
        self._kick_seen = False
        self.machine = self._build()

    # --- the machine ----------------------------------------------------------------------

    def _build(self) -> Machine:
        c, tr = self.config, Transition
        fails = [tr("record", lambda v: self._trial_failed(), lambda v: self._pending[1])]
        modes = ("turn", "walk", "slow")
        approach = Machine("approach", [
            State(m, [tr(o, lambda v, o=o: self._approach_mode() == o, self._mode_reason)
                      for o in modes if o != m], action=getattr(self, f"_{m}_action"))
            for m in modes] + [
            State("choose", [tr(o, lambda v, o=o: self._approach_mode() == o, self._mode_reason)
                             for o in modes], decision=True)], initial="choose")
        search = Machine("search", [
            State("scan", [tr("turn", lambda v: v.state_time_s >= c.scan_s,
                              f"no ball after a {c.scan_s} s head scan")], action=self._scan_action),
            State("turn", action=self._search_turn_action),
        ], initial="scan")
        capture_ready = (lambda v: self.ball.valid
                         and self.ball.distance_mm < self.policy.capture_dist_mm
                         and abs(self.ball.bearing_rad) < math.radians(self.policy.capture_angle_deg))
        return Machine("acquire", [
            State("begin", [
                tr("done", lambda v: len(self.log.results) >= c.trials,
                   f"{c.trials} trials finished"),
                tr("search", lambda v: True, lambda v: f"trial {len(self.log.results)} begins"),
            ], on_enter=self._begin_trial, decision=True),
            State("search", fails + [
                tr("approach", lambda v: self.ball.valid,
                   lambda v: f"ball seen at {self.ball.distance_mm:.0f} mm, "
                             f"{math.degrees(self.ball.bearing_rad):.0f} deg"),
            ], sub=search, on_enter=self._enter_search),
            State("approach", fails + [
                tr("search", lambda v: not self.ball.valid, "ball lost"),
                tr("capture", capture_ready,
                   lambda v: f"ball at {self.ball.distance_mm:.0f} mm < capture_dist and "
                             f"{math.degrees(self.ball.bearing_rad):.1f} deg within capture_angle"),
            ], sub=approach, on_enter=self._enter_approach),
            State("capture", [
                tr("record", lambda v: self._pending is not None and self._pending[0] == "timeout",
                   "trial timeout"),
                tr("record", lambda v: self._captured is True, lambda v: self._pending[1]),
                tr("look", lambda v: self._captured is False, lambda v: self._pending[1]),
            ], action=self._capture_action, on_enter=self._enter_capture),
            State("look", [tr("record", lambda v: v.state_time_s >= c.look_s,
                              lambda v: self._classify_miss())],
                  action=self._look_action),
            State("record", [
                tr("kick", lambda v: self._last_outcome() == "captured", "captured: kick it away"),
                tr("turn_around", lambda v: True, lambda v: f"{self._last_outcome()}: turn around"),
            ], on_enter=self._record, decision=True),
            State("kick", [tr("turn_around", self._kick_over, "kick finished")],
                  on_enter=self._enter_kick, action=self._kick_action),
            State("turn_around", [
                tr("begin", lambda v: v.state_time_s >= self._turn_around_s(),
                   f"turned ~{c.turn_around_deg:.0f} deg"),
            ], action=self._turn_around_action),
            State("done", action=self._stand, final=True),
        ], initial="begin")

    # --- inputs ---------------------------------------------------------------------------

    def observe(self, inp: BufferInput) -> None:
        """This tick's input and percepts (the supervisor calls this before ticking)."""
        self.inp = inp
        self.ball = self.percepts.ball()
        t = inp.sim_time_s
        walking = (self.machine.state == "approach" and isinstance(self.motion.leg_request, Walk)
                   and self.motion.leg_request.speed_fraction > 0)
        self.stuck.update(t, walking, self.ball.distance_mm if self.ball.valid else None)
        if self.machine.state == "capture":
            self._chest.append((t, inp.sensors.chest_ir_mm))

    @property
    def done(self) -> bool:
        return self.machine.done

    def interrupt(self, kind: str, t_s: float) -> None:
        """The supervisor took over: ``"fell"`` ends an open trial as *fell*; anything else
        (battery change, link loss) drops the open trial, which runs again afterwards."""
        if not self._trial_open:
            return
        if kind == "fell":
            self._append_result("fell", "the supervisor saw a fall", t_s)
        else:
            self._trial_open = False
            self.log.append(Event(t_s, "trial_interrupted",
                                  f"trial {len(self.log.results)} dropped ({kind}); it runs again"))

    # --- outcome bookkeeping --------------------------------------------------------------

    def _t(self) -> float:
        return self.inp.sim_time_s if self.inp is not None else 0.0

    def _begin_trial(self, v) -> None:
        self._trial_open = len(self.log.results) < self.config.trials
        self._trial_start_s = v.t_s
        self._pending = None
        self._captured = None
        self._kick_side = None
        self.stuck.reset()

    def _trial_failed(self) -> bool:
        """Sets ``_pending`` when the open trial must end now (timeout, lost, stuck, bump)."""
        c, t = self.config, self._t()
        if t - self._trial_start_s >= c.trial_timeout_s:
            self._pending = ("timeout", f"trial ran {t - self._trial_start_s:.1f} s")
        elif lost_for_s(t, self.ball.last_seen_s, self._trial_start_s) >= c.lost_ball_limit_s:
            self._pending = ("lost_ball", f"ball unseen for {c.lost_ball_limit_s} s")
        elif self.stuck.stuck:
            self._pending = ("stuck", f"walking at the ball but < {c.stuck_progress_mm} mm "
                                      f"closer in {c.stuck_window_s} s")
        elif (c.end_on_bump and self.machine.state == "approach" and self.ball.valid
              and self._min_dist < c.bump_near_mm
              and self.ball.distance_mm > self._min_dist + c.bump_jump_mm):
            self._pending = ("bumped_by_body", f"ball jumped from {self._min_dist:.0f} to "
                                               f"{self.ball.distance_mm:.0f} mm during the approach")
        else:
            return False
        return True

    def _last_outcome(self) -> str | None:
        r = self.log.results
        return r[-1].outcome if r and not self._trial_open else None

    def _record(self, v) -> None:
        outcome, detail = self._pending
        kick = None
        if outcome == "captured":
            # Decided now, so the result is complete (and final) before the kick starts.
            kick = field_centre_side(self.percepts.pose())
            if kick is None:
                kick = self.config.default_kick
                self.log.append(Event(v.t_s, "kick_side_unknown",
                                      f"no pose estimate; kicking {kick} (default)"))
        self._kick_side = kick
        self._append_result(outcome, detail, v.t_s, kick)

    def _append_result(self, outcome: str, detail: str, t_s: float, kick: str | None = None) -> None:
        index = len(self.log.results)
        truth = self.truth_hook(index, outcome) if self.truth_hook is not None else None
        if truth is not None and truth not in TRUTH_LABELS:
            raise ValueError(f"ground_truth_outcome returned {truth!r}; valid: {', '.join(TRUTH_LABELS)}")
        self.log.append(TrialResult(index, outcome, truth, detail, self._trial_start_s, t_s,
                                    self.config.capture_sensor, kick))
        self._trial_open = False

    # --- search ---------------------------------------------------------------------------

    def _enter_search(self, v) -> None:
        # Seeded: which way the head scans first and the body turns (no left/right bias).
        self._scan_sign = 1.0 if self.rng.random() < 0.5 else -1.0

    def _search_head(self, far: bool, pan_rad: float = 0.0, speed_fraction: float = 1.0) -> HeadPosture:
        """The search's two head rows.  Far: neck level, the nod set so the camera looks
        ``search_far_depression_deg`` below the horizon whatever the stance's pitch (from the
        robot's own leg angles): the 45 deg view then reaches past the field's far end and down to
        ~260 mm from the body centre.  Near: the neck at ``scan_tilt1_deg``, for a ball closer."""
        c = self.config
        if not far:
            return HeadPosture(tilt1_rad=math.radians(c.scan_tilt1_deg), pan_rad=pan_rad,
                               speed_fraction=speed_fraction)
        pitch = body_pitch_rad(self.inp.joints.angles_rad[:12]) if self.inp is not None else 0.0
        nod = pitch - math.radians(c.search_far_depression_deg)  # positive tilt2 nods the head up
        lo, hi = spec.JOINT_MIN_RAD[spec.NECK_TILT2], spec.JOINT_MAX_RAD[spec.NECK_TILT2]
        return HeadPosture(tilt1_rad=0.0, pan_rad=pan_rad, tilt2_rad=min(hi, max(lo, nod)),
                           speed_fraction=speed_fraction)

    def _scan_action(self, v) -> None:
        c = self.config
        self.motion.legs(Stand())
        # Sweep pan between the two extremes, the far row then the near row; the engine
        # rate-limits the head.
        period_s = 1.5
        k = int(v.state_time_s // period_s)
        side = self._scan_sign * (1.0 if k % 2 == 0 else -1.0)
        self.motion.head(self._search_head(k % 2 == 0, side * math.radians(c.scan_pan_deg), 0.5))

    def _search_turn_action(self, v) -> None:
        c = self.config
        # one whole turn with the far row, the next with the near row
        rev_s = 2.0 * math.pi / c.search_turn_rate_rad_s
        self.motion.head(self._search_head(int(v.state_time_s // rev_s) % 2 == 0))
        self.motion.legs(TurnInPlace(self._scan_sign * c.search_turn_rate_rad_s))

    # --- approach -------------------------------------------------------------------------

    def _enter_approach(self, v) -> None:
        self._min_dist = self.ball.distance_mm if self.ball.valid else math.inf
        self.stuck.reset()

    def _approach_mode(self) -> str:
        b = self.ball
        if abs(b.bearing_rad) > self.turn_cutoff_rad:
            return "turn"
        return "walk" if b.distance_mm > self.policy.slowdown_dist_mm else "slow"

    def _mode_reason(self, v) -> str:
        b = self.ball
        return (f"ball {b.distance_mm:.0f} mm, {math.degrees(b.bearing_rad):.1f} deg "
                f"(turn_cutoff {math.degrees(self.turn_cutoff_rad):.0f} deg, "
                f"slowdown_dist {self.policy.slowdown_dist_mm:.0f} mm)")

    def _track_head(self) -> None:
        # Keep the ball in view: pan at its bearing, neck lowered as it comes closer (the camera
        # is about 200 mm up; ours, a heuristic until perception asks for something better).
        b = self.ball
        pan = max(-1.5, min(1.5, b.bearing_rad))
        # Look down at the ball with the nod (tilt2) first and the neck (tilt1) second, each only
        # as far as its APPROACH_MAX_*: a head lowered to look at a near ball puts it where the
        # ball is, and the head would knock it away before the capture begins.
        want = max(0.0, math.atan2(200.0, max(b.distance_mm, 1.0)) - 0.2)
        nod = min(want, APPROACH_MAX_NOD_RAD)
        neck = min(want - nod, APPROACH_MAX_NECK_RAD)
        self.motion.head(HeadPosture(tilt1_rad=-neck, pan_rad=pan, tilt2_rad=-nod))
        if self.ball.valid:
            self._min_dist = min(self._min_dist, b.distance_mm)

    def _turn_rate(self) -> float:
        c = self.config
        r = min(c.max_turn_rate_rad_s, max(c.min_turn_rate_rad_s,
                                           c.turn_gain_per_s * abs(self.ball.bearing_rad)))
        return math.copysign(r, self.ball.bearing_rad)

    def _walk_to_ball(self, speed: float) -> None:
        # Fig 3's "walk to ball": along the circular arc from here through the ball (pure
        # pursuit), whose yaw rate is 2 v sin(bearing) / distance -- the turn that keeps the ball
        # on the path, so it arrives centred.  The gait's skew turns it (the engine's no-slip
        # fit gives the skew for a yaw rate); distances here are from the body centre.
        b, engine = self.ball, self.motion.engine
        d_mm = max(b.distance_mm + spec.NECK_TILT1_AXIS_MM[0], 1.0)
        w = 2.0 * engine.nominal_speed_mm_s(speed) * math.sin(b.bearing_rad) / d_mm
        self.motion.legs(Walk(speed_fraction=speed, turn_deg=engine.turn_deg_for(w)))

    def _turn_action(self, v) -> None:
        self._track_head()
        self.motion.legs(TurnInPlace(self._turn_rate()))

    def _walk_action(self, v) -> None:
        self._track_head()
        self._walk_to_ball(self.config.max_speed_fraction)

    def _slow_action(self, v) -> None:
        self._track_head()
        self._walk_to_ball(self.config.max_speed_fraction * self.policy.slowdown_factor)

    # --- capture --------------------------------------------------------------------------

    def _enter_capture(self, v) -> None:
        self._capture_start_dist = self.ball.distance_mm if self.ball.valid else math.inf
        self._captured = None
        self._settled_at = None
        self._chest = []
        self.motion.head(Capture())

    def _capture_action(self, v) -> None:
        c = self.config
        if v.state_time_s >= c.capture_walk_s:
            self.motion.legs(Stand())
        if self.inp is not None and self.inp.sim_time_s - self._trial_start_s >= c.trial_timeout_s:
            self._pending = ("timeout", "trial timeout during the capture")
            return
        # The engine's head_settled goes True once the script's last pose is commanded; before
        # the Capture was forwarded it may still report the previous posture as settled.
        if self._settled_at is None and v.state_time_s > 0.0 and self.motion.head_settled:
            self._settled_at = v.t_s
        ready = ((self._settled_at is not None and v.t_s - self._settled_at >= c.capture_settle_s)
                 or v.state_time_s >= c.capture_check_max_s)
        if ready:
            self._captured, detail = self._sensor_says()
            self._pending = ("captured" if self._captured else "not_captured", detail)

    def _sensor_says(self) -> tuple[bool, str]:
        c = self.config
        if c.capture_sensor == "head_tilt":
            return head_tilt_says(self.inp.joints.angles_rad, c.tilt_block_margin_deg)
        t = self._t()
        reads = [r for (ts, r) in self._chest if t - ts <= c.chest_window_s]
        near = [r for r in reads if r is not None and r < c.chest_ir_capture_mm]
        held = bool(reads) and 2 * len(near) >= len(reads) and len(near) > 0
        detail = (f"chest IR near (< {c.chest_ir_capture_mm} mm) in {len(near)} of "
                  f"{len(reads)} ticks of the last {c.chest_window_s} s")
        # The seeds' rule, kept as is; but say when the floor itself reads near from this stance
        floor = chest_ir_floor_mm(self.inp.joints.angles_rad[:12])
        if floor is not None and floor < c.chest_ir_capture_mm:
            self._chest_blind_checks += 1
            detail += (f"; but the floor is {floor:.0f} mm along the ray from this stance, nearer "
                       f"than {c.chest_ir_capture_mm} mm: the chest IR cannot tell")
        return held, detail

    # --- not captured: where did it go? ---------------------------------------------------

    def _look_action(self, v) -> None:
        self.motion.legs(Stand())
        self.motion.head(HeadPosture(tilt1_rad=math.radians(-30.0)))

    def _classify_miss(self) -> str:
        c, b = self.config, self.ball
        sensor = self._pending[1]
        seen_recently = b.valid and b.last_seen_s is not None and b.last_seen_s > self._t() - c.look_s
        if not seen_recently:
            self._pending = ("knocked_by_head", f"{sensor}; ball out of sight after lifting the head")
        elif b.distance_mm > self._capture_start_dist + c.knock_jump_mm:
            self._pending = ("knocked_by_head", f"{sensor}; ball moved from "
                             f"{self._capture_start_dist:.0f} to {b.distance_mm:.0f} mm")
        else:
            self._pending = ("missed", f"{sensor}; ball still at {b.distance_mm:.0f} mm")
        return f"not captured: {self._pending[0]}"

    # --- after the trial ------------------------------------------------------------------

    def _enter_kick(self, v) -> None:
        self._kick_seen = False
        self.motion.kick(Kick(self._kick_side))

    def _kick_action(self, v) -> None:
        if self.motion.kick_active:
            self._kick_seen = True

    def _kick_over(self, v) -> bool:
        c = self.config
        return ((self._kick_seen and not self.motion.kick_active) or v.state_time_s >= c.kick_timeout_s)

    def _turn_around_s(self) -> float:
        c = self.config
        return math.radians(c.turn_around_deg) / c.turn_around_rate_rad_s

    def _turn_around_action(self, v) -> None:
        # Turn the way the kick went, so a ball still near is swept off (Fig 3 line 27).
        sign = -1.0 if self._kick_side == "right" else 1.0
        self.motion.head(HeadPosture())
        self.motion.legs(TurnInPlace(sign * self.config.turn_around_rate_rad_s))

    def _stand(self, v) -> None:
        self.motion.legs(Stand())
        self.motion.head(HeadPosture())

    # --- report ---------------------------------------------------------------------------

    def report_dict(self) -> dict:
        rs = self.log.results
        outcomes = {o: 0 for o in OUTCOMES}
        truth: dict[str, int] = {}
        for r in rs:
            outcomes[r.outcome] += 1
            if r.truth is not None:
                truth[r.truth] = truth.get(r.truth, 0) + 1
        captures = outcomes["captured"]
        warnings = []
        if self._chest_blind_checks:
            warnings.append(
                f"{self._chest_blind_checks} chest-IR capture checks were made from a stance whose "
                f"floor lies nearer than chest_ir_capture_mm along the sensor's ray: there the "
                "chest IR reads near with or without a ball, and its captures are no evidence "
                "(use capture_sensor = \"head_tilt\", or a gait that stands higher in front)")
        return {
            "policy": self.policy.to_dict(), "capture_sensor": self.config.capture_sensor,
            "trials": len(rs), "captures": captures,
            "score": captures / len(rs) if rs else None,
            "outcomes": outcomes, "outcomes_truth": truth or None,
            # the world's count: trials that ended with the ball held, whatever the robot said
            # (its captures that were held, and the holds it missed); None without a truth hook
            "captures_truth": (truth.get("captured", 0) + truth.get("held_but_missed", 0)
                               if self.truth_hook is not None else None),
            "kicks": {s: sum(1 for r in rs if r.kick == s) for s in ("left", "right")},
            "chest_ir_blind_checks": self._chest_blind_checks,
            "warnings": warnings,
        }
