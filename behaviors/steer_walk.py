"""Walk at a target under closed-loop heading control: the robot side of the L1 steering trial.

The robot trots with its gait toward a target it sees -- a landmark (``goal_yellow``, a beacon)
or the ball -- and steers every command buffer by the plain heading law the acquisition behaviour
walked at the ball with until issue 11 item 1 (``behaviors.acquire`` now asks for a pure-pursuit
yaw rate): ``Walk(turn_deg = clip(heading_gain x bearing_deg, ±max_turn_deg))``, its head panned
at the target to keep it in view.  The gait turns only through
its own skewed loci, so a gait that cannot turn cannot follow the target.  It never turns in
place and never finishes: the experimenter (the world side) times it, moves it and ends the run::

    steer/stand    stand for stand_s (the head looks for the target)
    steer/track    target seen within lost_s: walk at it, head on it
    steer/search   target unseen for lost_s: walk straight on, the head sweeping ±scan_pan_deg

A bearing is in the robot frame (the perception adds the head's pan), + left, as everywhere.

>>> SteerWalkConfig(target="goal_yellow").max_turn_deg
90.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ers7.errors import ConfigError
from ers7.validation import check_fields
from runtime.frames import BufferInput
from runtime.motion import GaitParams, HeadPosture, Stand, Walk
from runtime.percept_source import PerceptSource

from .controllers import _SupervisedController
from .machine import Machine, State, Transition
from .motion_port import MotionPort
from .results import Event, ResultLog
from .supervisor import SupervisionConfig, Supervisor

#: The head's pan limit we use (rad): the ERS-7's is ±93 deg; a little inside it, as acquire does.
PAN_LIMIT_RAD = 1.5


@dataclass(frozen=True)
class SteerWalkConfig:
    """The steering law and the head (units in the names; defaults: gain 1, clip 90 deg, the
    acquisition walk's former law).  ``target`` is ``"ball"`` or a landmark name.  Raises ``ConfigError``
    naming a bad value."""

    target: str = "goal_yellow"
    speed_fraction: float = 1.0
    heading_gain: float = 1.0          # Walk.turn_deg per degree of target bearing
    max_turn_deg: float = 90.0
    stand_s: float = 0.5
    lost_s: float = 0.3                # no sighting this long: search
    scan_pan_deg: float = 70.0
    # The trot pitches the body nose-down (about 15 deg for the Fig 7 gaits); nodding the head up
    # keeps a far landmark in view (as the gait trial does).  The ball is near: look level.
    head_nod_up_rad: float = 0.3

    def __post_init__(self) -> None:
        n = "SteerWalkConfig"
        if not isinstance(self.target, str) or not self.target:
            raise ConfigError(f"{n}.target = {self.target!r}: must be 'ball' or a landmark name")
        check_fields(self, ("speed_fraction",), lo=0.0, hi=1.0, lo_open=True)
        check_fields(self, ("heading_gain", "lost_s"), lo=0.0, hi=1e3, lo_open=True)
        check_fields(self, ("max_turn_deg",), lo=0.0, hi=90.0, lo_open=True)
        check_fields(self, ("stand_s",), lo=0.0, hi=1e3)
        check_fields(self, ("scan_pan_deg",), lo=0.0, hi=math.degrees(PAN_LIMIT_RAD), lo_open=True)
        check_fields(self, ("head_nod_up_rad",), lo=-0.5, hi=0.5)


class SteerWalk:
    """The steered walk as a behaviour (module docstring); driven by a Supervisor."""

    def __init__(self, percepts: PerceptSource, motion: MotionPort,
                 config: SteerWalkConfig = SteerWalkConfig(), *, log: ResultLog | None = None) -> None:
        self.config = config
        self.percepts = percepts
        self.motion = motion
        self.log = log if log is not None else ResultLog()
        self.inp: BufferInput | None = None
        self.bearing_rad: float | None = None   # latest sighting's bearing
        self.seen_s: float | None = None        # its capture time
        self.searches = 0                       # times the target was lost and looked for
        self.last_turn_deg = 0.0
        self._scan_sign = 1.0
        self._nod = 0.0 if config.target == "ball" else config.head_nod_up_rad
        c, tr = config, Transition
        self.machine = Machine("steer", [
            State("stand", [
                tr("track", lambda v: v.state_time_s >= c.stand_s and self._fresh(),
                   lambda v: f"{c.target} at {math.degrees(self.bearing_rad):.1f} deg"),
                tr("search", lambda v: v.state_time_s >= c.stand_s, f"{c.target} not in view"),
            ], action=self._stand_action),
            State("track", [
                tr("search", lambda v: not self._fresh(), f"{c.target} unseen for {c.lost_s} s"),
            ], action=self._track_action),
            State("search", [
                tr("track", lambda v: self._fresh(),
                   lambda v: f"{c.target} found at {math.degrees(self.bearing_rad):.1f} deg"),
            ], on_enter=self._enter_search, action=self._search_action),
        ], initial="stand")

    # --- inputs ---------------------------------------------------------------------------

    def observe(self, inp: BufferInput) -> None:
        self.inp = inp
        if self.config.target == "ball":
            b = self.percepts.ball()
            if b.valid and b.last_seen_s is not None:
                self.bearing_rad, self.seen_s = b.bearing_rad, b.last_seen_s
        else:
            obs = self.percepts.landmark(self.config.target)
            if obs is not None:
                self.bearing_rad, self.seen_s = obs.bearing_rad, obs.t_s

    def _fresh(self) -> bool:
        t = self.inp.sim_time_s if self.inp is not None else 0.0
        return self.seen_s is not None and t - self.seen_s < self.config.lost_s

    @property
    def done(self) -> bool:
        return False  # the experimenter ends a steered walk

    def interrupt(self, kind: str, t_s: float) -> None:
        self.log.append(Event(t_s, "steer_interrupted", kind))

    # --- states ---------------------------------------------------------------------------

    def _look_at_target(self) -> None:
        pan = max(-PAN_LIMIT_RAD, min(PAN_LIMIT_RAD, self.bearing_rad))
        self.motion.head(HeadPosture(pan_rad=pan, tilt2_rad=self._nod))

    def _stand_action(self, v) -> None:
        self.motion.legs(Stand())
        if self._fresh():
            self._look_at_target()
        else:
            self._sweep()

    def _track_action(self, v) -> None:
        c = self.config
        turn = max(-c.max_turn_deg, min(c.max_turn_deg, c.heading_gain * math.degrees(self.bearing_rad)))
        self.last_turn_deg = turn
        self._look_at_target()
        self.motion.legs(Walk(speed_fraction=c.speed_fraction, turn_deg=turn))

    def _enter_search(self, v) -> None:
        self.searches += 1
        # Look first on the side the target was last seen on.
        if self.bearing_rad is not None:
            self._scan_sign = 1.0 if self.bearing_rad >= 0.0 else -1.0
        self.motion.head(HeadPosture(pan_rad=self._scan_sign * math.radians(self.config.scan_pan_deg),
                                     tilt2_rad=self._nod))

    def _search_action(self, v) -> None:
        self.last_turn_deg = 0.0
        self.motion.legs(Walk(speed_fraction=self.config.speed_fraction, turn_deg=0.0))
        self._sweep()

    def _sweep(self) -> None:
        # Sweep between the two extremes; the engine rate-limits the head.
        if self.motion.head_settled:
            self._scan_sign = -self._scan_sign
        self.motion.head(HeadPosture(pan_rad=self._scan_sign * math.radians(self.config.scan_pan_deg),
                                     tilt2_rad=self._nod))

    # --- report ---------------------------------------------------------------------------

    def report_dict(self) -> dict:
        return {"target": self.config.target, "searches": self.searches}


class SteerWalkController(_SupervisedController):
    """The steered walk (module docstring) on ``gait``, supervised (falls, battery, link)."""

    def __init__(self, gait: GaitParams, percepts: PerceptSource, *,
                 config: SteerWalkConfig = SteerWalkConfig(),
                 supervision: SupervisionConfig = SupervisionConfig()) -> None:
        super().__init__(gait, percepts)
        self.behavior = SteerWalk(percepts, self.motion, config, log=self.results)
        self.supervisor = Supervisor(self.behavior, self.motion, supervision)
