"""The motion engine: motion requests in, 15 joint targets out, once per 8 ms motion frame.

Each :meth:`MotionEngine.step` advances the trot clock by the sim time elapsed since the last
call, moves every smoothed quantity (stroke, lift, posture, head) a rate-limited step toward what
the current requests ask for, builds the four foot targets on their loci, and solves the leg IK
(both in one call of :mod:`runtime.motion.gait_kernel`, compiled unless ``ERS7_COMPILED=0``).
Transitions are smooth because nothing jumps: strokes, lift, body heights, locus centres and the
ground fraction all slew at bounded rates, the trot phase is integrated, and the head never
exceeds Sony's joint speeds.  It reads no clock and no
randomness: the same requests at the same sim times give the same targets, bit for bit.

>>> from runtime.motion import MotionEngine, GaitParams, Walk, HeadPosture
>>> engine = MotionEngine(GaitParams.kohl_stone_initial())
>>> engine.request(Walk(speed_fraction=1.0, turn_deg=0.0))
>>> engine.request(HeadPosture(tilt1_rad=-0.3))
>>> targets = [engine.step(k * 0.008) for k in range(125)]   # one second of 8 ms ticks
>>> targets[-1].shape, engine.status.leg_mode
((15,), 'walk')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7 import spec
from runtime.motion import gait_kernel
from runtime.motion.gait import (LEG_PHASE, LEG_X_SIGN, GaitParams, body_pitch, expected_speed_mm_s,
                                 locus_centres_mm)
from runtime.motion.requests import (Capture, HeadPosture, Kick, MotionRequest, Stand,
                                     TurnInPlace, Walk)
from runtime.motion.scripts import CAPTURE, Segment, kick_script

#: Slew rates of the smoothed gait quantities (ours, chosen so a start or stop takes about a
#: quarter of a Fig 7 cycle and no foot target jumps by more than ~2 mm per tick).
STROKE_RATE_MM_S = 250.0
LIFT_RATE_PER_S = 5.0
POSTURE_RATE_MM_S = 100.0
GROUND_FRACTION_RATE_PER_S = 1.0
#: Caps on the stroke a turn may ask for (mm): beyond these the IK would only clamp.
MAX_SKEW_MM = 40.0
MAX_TURN_STROKE_MM = 100.0

_HEAD0 = spec.LEG_JOINT_COUNT
_HEAD_MAX_SPEED = tuple(spec.JOINT_MAX_SPEED_RAD_S[_HEAD0:])
_HEAD_MIN = tuple(spec.JOINT_MIN_RAD[_HEAD0:])
_HEAD_MAX = tuple(spec.JOINT_MAX_RAD[_HEAD0:])


@dataclass(frozen=True)
class MotionStatus:
    """What the engine is doing, for behaviours and tests (times in sim seconds)."""

    time_s: float
    leg_mode: str            # "stand", "walk", "turn" or "kick"
    head_mode: str           # "posture", "capture" or "kick"
    kick_active: bool
    head_settled: bool       # the head has reached its posture / the script's last pose
    cycle_phase: float       # trot phase in [0, 1)
    ik_clamped_legs: int     # legs whose target was clamped on the last tick
    ik_clamped_total: int    # sum of ik_clamped_legs over all ticks


def _rigid_fit(stroke, posture, stance_s: float) -> tuple[float, float, float]:
    """(vx, vy, yaw rate) of the body centre whose rigid motion best fits the feet's strokes
    (``stroke``: (sx, sy) x 4 in mm over ``stance_s``; ``posture``: the locus centres at [2:10])."""
    ux = [stroke[2 * i] / stance_s for i in range(4)]
    uy = [stroke[2 * i + 1] / stance_s for i in range(4)]
    cx = [posture[2 + 2 * i] for i in range(4)]
    cy = [posture[3 + 2 * i] for i in range(4)]
    vx, vy = sum(ux) / 4.0, sum(uy) / 4.0
    mx, my = sum(cx) / 4.0, sum(cy) / 4.0
    num = sum((cx[i] - mx) * (uy[i] - vy) - (cy[i] - my) * (ux[i] - vx) for i in range(4))
    den = sum((cx[i] - mx) ** 2 + (cy[i] - my) ** 2 for i in range(4))
    w = num / den
    return vx + w * my, vy - w * mx, w  # at the body centre, not the feet's centroid


_LEG_PHASE = tuple(float(v) for v in LEG_PHASE)  # the kernel's: floats, one signature


def _slew(cur: float, goal: float, max_step: float) -> float:
    d = goal - cur
    if d > max_step:
        return cur + max_step
    if d < -max_step:
        return cur - max_step
    return goal


class MotionEngine:
    """Turns motion requests into joint targets; call :meth:`step` once per motion frame.

    ``gait`` is the :class:`GaitParams` to trot with (change it with :meth:`set_gait`).  The
    engine starts standing on the gait's stance posture with the head level.
    """

    def __init__(self, gait: GaitParams) -> None:
        if not isinstance(gait, GaitParams):
            raise ValueError(f"gait must be a GaitParams, got {type(gait).__name__}")
        self._gait = gait
        self._leg_request: MotionRequest = Stand()
        self._head_request: MotionRequest = HeadPosture()
        self._kick: Kick | None = None
        self._pending_head: MotionRequest | None = None
        self._last_t: float | None = None
        self._phase = 0.0
        self._posture_goal = self._posture_of(gait)
        self._posture = list(self._posture_goal)
        self._stroke_goal = [0.0] * 8
        self._stroke = [0.0] * 8
        self._lift_goal = 0.0
        self._lift = 0.0
        self._head = [0.0, 0.0, 0.0]
        self._head_goal = [0.0, 0.0, 0.0]
        self._head_rate = list(_HEAD_MAX_SPEED)
        self._script: tuple[Segment, ...] | None = None
        self._script_t0 = 0.0
        self._script_from = (0.0,) * 6
        self._kick_leg = -1
        self._foot_offset = [0.0, 0.0, 0.0]
        self._angles = np.zeros(15)  # the kernel's output, the head's joints added after it
        gait_kernel.warm()  # compiled or loaded now, not inside a buffer
        self._posture_in = self._stroke_in = None  # the kernel's copies (floats), renewed when they slew
        self._clamped = 0
        self._clamped_total = 0
        self._turn_per_mm: tuple[GaitParams | None, float] = (None, 0.0)  # (gait, yaw rate per mm of skew)
        self._update_leg_goals()

    # --- requests -------------------------------------------------------------------------

    @property
    def gait(self) -> GaitParams:
        return self._gait

    def set_gait(self, gait: GaitParams) -> None:
        """Trot with ``gait`` from now on; posture and stroke slew to it (no jump)."""
        if not isinstance(gait, GaitParams):
            raise ValueError(f"gait must be a GaitParams, got {type(gait).__name__}")
        self._gait = gait
        self._posture_goal = self._posture_of(gait)
        self._update_leg_goals()

    def request(self, req: MotionRequest) -> None:
        """Serve ``req`` from the next :meth:`step` on.  During a kick, leg and head requests are
        kept and take effect when the kick ends.  Raises ``ValueError`` for anything that is not
        a request type from :mod:`runtime.motion.requests`."""
        if isinstance(req, (Stand, Walk, TurnInPlace)):
            self._leg_request = req
            if self._kick is None:
                self._update_leg_goals()
        elif isinstance(req, (HeadPosture, Capture)):
            if self._kick is None:
                self._head_request = req
                self._start_head(req)
            else:
                self._pending_head = req
        elif isinstance(req, Kick):
            self._kick = req
            # After the kick the legs stand and the head holds its last pose, unless other
            # requests arrive meanwhile.
            self._leg_request = Stand()
            self._pending_head = None
            segments, self._kick_leg = kick_script(req.direction)
            self._start_script(segments)
            self._update_leg_goals()
        else:
            raise ValueError(f"not a motion request: {req!r}")

    @property
    def status(self) -> MotionStatus:
        if self._kick is not None:
            leg_mode, head_mode = "kick", "kick"
        else:
            leg_mode = {Stand: "stand", Walk: "walk", TurnInPlace: "turn"}[type(self._leg_request)]
            head_mode = "capture" if isinstance(self._head_request, Capture) else "posture"
        settled = self._script is None and all(
            abs(a - b) < 1e-6 for a, b in zip(self._head, self._head_goal))
        return MotionStatus(
            time_s=self._last_t if self._last_t is not None else 0.0,
            leg_mode=leg_mode, head_mode=head_mode, kick_active=self._kick is not None,
            head_settled=settled, cycle_phase=self._phase, ik_clamped_legs=self._clamped,
            ik_clamped_total=self._clamped_total)

    @property
    def odometry(self) -> tuple[float, float, float]:
        """The walk's own estimate of the body's motion now: (forward mm/s, left mm/s, yaw rad/s).

        Leg kinematics with no slip: a stance foot slides back by its stroke in
        ``locus_time_s * ground_fraction`` seconds, so the body moves by the stroke over that
        time; the rigid motion that best fits the four feet's strokes (least squares about the
        locus centres) gives the yaw rate and the body centre's velocity.  Slip and servo lag
        make the true motion differ (``docs/gait.md``); standing and kicking give 0.
        """
        if self._kick is not None or not any(self._stroke):
            return 0.0, 0.0, 0.0
        return _rigid_fit(self._stroke, self._posture, self._gait.locus_time_s * self._posture[12])

    def turn_deg_for(self, yaw_rate_rad_s: float) -> float:
        """The ``Walk.turn_deg`` whose skew turns the trot at ``yaw_rate_rad_s`` by the same
        no-slip fit as :attr:`odometry`, clipped to what the skew cap and [-90, 90] allow."""
        g = self._gait
        if self._turn_per_mm[0] is not g:  # a function of the (frozen) gait alone: fitted once a gait
            p = self._posture_of(g)
            unit = [0.0] * 8
            for i in range(4):
                unit[2 * i + 1] = LEG_X_SIGN[i]  # 1 mm of skew, front and hind feet opposite ways
            self._turn_per_mm = (g, _rigid_fit(unit, p, g.locus_time_s * g.ground_fraction)[2])
        per_mm = self._turn_per_mm[1]
        if per_mm == 0.0 or g.skew_multiplier == 0.0:
            return 0.0
        skew = max(-MAX_SKEW_MM, min(MAX_SKEW_MM, yaw_rate_rad_s / per_mm))
        return max(-90.0, min(90.0, skew / g.skew_multiplier))

    def nominal_speed_mm_s(self, speed_fraction: float = 1.0) -> float:
        """The straight trot's no-slip forward speed at ``speed_fraction`` (mm/s)."""
        return speed_fraction * expected_speed_mm_s(self._gait)

    # --- the tick -------------------------------------------------------------------------

    def step_buffer(self, frame_times_s) -> np.ndarray:
        """One command buffer: :meth:`step` at each frame's sim time, as a (frames, 15) array."""
        return np.array([self.step(t) for t in frame_times_s])

    def step(self, sim_time_s: float) -> np.ndarray:
        """Joint targets (15, rad, :data:`ers7.spec.JOINT_NAMES` order) for sim time ``sim_time_s``.

        Time must not run backward (raises ``ValueError`` naming both times); the first call
        only establishes the clock.
        """
        t = float(sim_time_s)
        if not math.isfinite(t):
            raise ValueError(f"sim_time_s = {sim_time_s!r} must be finite")
        last = self._last_t
        if last is not None and t < last:
            raise ValueError(f"sim time ran backward: {t} s after {last} s")
        dt = 0.0 if last is None else t - last
        self._last_t = t
        g = self._gait

        if self._script is not None:
            self._run_script(t)

        # Slew the smoothed quantities toward their goals.
        step = POSTURE_RATE_MM_S * dt
        post, pgoal = self._posture, self._posture_goal
        slewed = False
        for i in range(12):
            if post[i] != pgoal[i]:
                post[i] = _slew(post[i], pgoal[i], step)
                slewed = True
        if post[12] != pgoal[12]:
            post[12] = _slew(post[12], pgoal[12], GROUND_FRACTION_RATE_PER_S * dt)
            slewed = True
        step = STROKE_RATE_MM_S * dt
        stroke, sgoal = self._stroke, self._stroke_goal
        for i in range(8):
            if stroke[i] != sgoal[i]:
                stroke[i] = _slew(stroke[i], sgoal[i], step)
                slewed = True
        if self._lift != self._lift_goal:
            self._lift = _slew(self._lift, self._lift_goal, LIFT_RATE_PER_S * dt)

        self._phase = (self._phase + dt / g.locus_time_s) % 1.0
        if slewed or self._posture_in is None:  # posture and stroke change only by the slews above
            self._posture_in, self._stroke_in = tuple(map(float, post)), tuple(map(float, stroke))
        sin_p, cos_p, hc, inv_air = self._pitch()
        fo = self._foot_offset
        self._clamped = gait_kernel.targets_and_ik(self._posture_in, self._stroke_in, self._lift, self._phase,
                                                   _LEG_PHASE, sin_p, cos_p, hc, inv_air, self._kick_leg,
                                                   fo[0], fo[1], fo[2], self._angles,
                                                   gait_kernel.IK, gait_kernel.TWO_PI)
        self._clamped_total += self._clamped

        head, goal, rate = self._head, self._head_goal, self._head_rate
        ang = self._angles
        for j in range(3):
            if head[j] != goal[j]:
                head[j] = _slew(head[j], goal[j], rate[j] * dt)
            ang[12 + j] = head[j]
        return np.array(ang)

    def _pitch(self) -> tuple[float, float, float, float]:
        """(sin, cos) of the body's pitch from the smoothed hip heights, their mean (mm) and
        1 / (1 - ground fraction): what the foot targets share."""
        p = self._posture
        hf, hr = p[0], p[1]
        sin_p = (hr - hf) / (2.0 * spec.HIP_X_MM)
        return sin_p, math.sqrt(1.0 - sin_p * sin_p), 0.5 * (hf + hr), 1.0 / (1.0 - p[12])

    # --- internals ------------------------------------------------------------------------

    @staticmethod
    def _posture_of(g: GaitParams) -> list[float]:
        """[front h, rear h, (cx, cy) x 4, front lift, rear lift, ground fraction], mm / fraction."""
        out = [g.front_height_mm, g.rear_height_mm]
        for cx, cy in locus_centres_mm(g):
            out += [cx, cy]
        return out + [g.front_locus_height_mm, g.rear_locus_height_mm, g.ground_fraction]

    def _update_leg_goals(self) -> None:
        g, req = self._gait, self._leg_request
        goal = [0.0] * 8
        lift = 0.0
        if self._kick is None and isinstance(req, Walk):
            length = req.speed_fraction * g.locus_length_mm
            skew = max(-MAX_SKEW_MM, min(MAX_SKEW_MM, g.skew_multiplier * req.turn_deg))
            for i in range(4):
                goal[2 * i] = length
                goal[2 * i + 1] = LEG_X_SIGN[i] * skew
            lift = 1.0
        elif self._kick is None and isinstance(req, TurnInPlace):
            # Stance feet move opposite to the body's rotation about its centre: for a foot at
            # p the stroke is (-w p_y, w p_x) times the stance time (no-slip rotation).
            stance_s = g.locus_time_s * g.ground_fraction
            for i, (cx, cy) in enumerate(locus_centres_mm(g)):
                sx, sy = -req.rate_rad_s * cy * stance_s, req.rate_rad_s * cx * stance_s
                n = math.hypot(sx, sy)
                if n > MAX_TURN_STROKE_MM:
                    sx, sy = sx * MAX_TURN_STROKE_MM / n, sy * MAX_TURN_STROKE_MM / n
                goal[2 * i], goal[2 * i + 1] = sx, sy
            lift = 1.0
        self._stroke_goal = goal
        self._lift_goal = lift

    def _start_head(self, req) -> None:
        if isinstance(req, HeadPosture):
            self._script = None
            self._head_goal = [req.tilt1_rad, req.pan_rad, req.tilt2_rad]
            self._head_rate = [v * req.speed_fraction for v in _HEAD_MAX_SPEED]
        else:
            self._start_script(CAPTURE)

    def _start_script(self, segments: tuple[Segment, ...]) -> None:
        self._script = segments
        # A request made between ticks starts at the next tick's time.
        self._script_t0 = None
        self._script_from = tuple(self._head) + tuple(self._foot_offset)
        self._head_rate = list(_HEAD_MAX_SPEED)

    def _run_script(self, t: float) -> None:
        if self._script_t0 is None:
            self._script_t0 = t
        el = t - self._script_t0
        start = self._script_from
        for seg in self._script:
            end = seg.head_rad + seg.foot_offset_mm
            if el < seg.duration_s:
                w = 0.5 - 0.5 * math.cos(math.pi * el / seg.duration_s)
                vals = [a + (b - a) * w for a, b in zip(start, end)]
                self._head_goal = [min(max(v, lo), hi)
                                   for v, lo, hi in zip(vals[:3], _HEAD_MIN, _HEAD_MAX)]
                self._foot_offset = vals[3:]
                return
            el -= seg.duration_s
            start = end
        # Script over: hold its last pose.
        self._head_goal = list(start[:3])
        self._foot_offset = [0.0, 0.0, 0.0]
        self._script = None
        if self._kick is not None:
            self._kick = None
            self._kick_leg = -1
            self._update_leg_goals()
            if self._pending_head is not None:
                self._head_request, self._pending_head = self._pending_head, None
                self._start_head(self._head_request)
            else:
                self._head_request = HeadPosture(*self._head_goal)
