"""Motion requests: small frozen values a behaviour hands to :class:`runtime.motion.MotionEngine`.

Leg requests (:class:`Stand`, :class:`Walk`, :class:`TurnInPlace`) replace each other; head
requests (:class:`HeadPosture`, :class:`Capture`) replace each other; a :class:`Kick` takes legs
and head until it ends, and requests made meanwhile take effect after it.  Angles in radians
unless the name says otherwise; each request validates itself and raises ``ValueError`` naming
the bad value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ers7 import spec

_TILT1, _PAN, _TILT2 = (spec.joint_index(n) for n in spec.HEAD_JOINTS)


def _finite(owner: str, name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{owner}.{name} = {value!r} must be a finite number")


def _within(owner: str, name: str, value: float, lo: float, hi: float, unit: str) -> None:
    _finite(owner, name, value)
    if not lo <= value <= hi:
        raise ValueError(f"{owner}.{name} = {value} {unit} is outside [{lo}, {hi}]")


@dataclass(frozen=True)
class Stand:
    """Stand still on the gait's stance posture (feet at their locus centres)."""


@dataclass(frozen=True)
class Walk:
    """Trot with the current gait.

    ``speed_fraction`` in [-1, 1] scales the stroke (1 = the gait's full locus length, negative
    walks backward; the seed 000 ``slowdown_factor`` maps here).  ``turn_deg`` in [-90, 90] is
    the heading the robot wishes to move at (+ left); the loci skew by
    ``skew_multiplier * turn_deg`` mm, as seed 002 describes.
    """

    speed_fraction: float = 1.0
    turn_deg: float = 0.0

    def __post_init__(self) -> None:
        _within("Walk", "speed_fraction", self.speed_fraction, -1.0, 1.0, "")
        _within("Walk", "turn_deg", self.turn_deg, -90.0, 90.0, "deg")


#: Fastest turn in place we accept (rad/s); the engine may further cap it by the stroke it can make.
MAX_TURN_RATE_RAD_S = 6.0


@dataclass(frozen=True)
class TurnInPlace:
    """Turn on the spot at ``rate_rad_s`` (+ counter-clockwise, i.e. left), no-slip estimate."""

    rate_rad_s: float

    def __post_init__(self) -> None:
        _within("TurnInPlace", "rate_rad_s", self.rate_rad_s,
                -MAX_TURN_RATE_RAD_S, MAX_TURN_RATE_RAD_S, "rad/s")


@dataclass(frozen=True)
class HeadPosture:
    """Move the head to (tilt1, pan, tilt2) rad, rate-limited to ``speed_fraction`` of Sony's
    maximum joint speeds.  Conventions (ours, stated in ``docs/gait.md``): tilt1 negative lowers
    the neck, pan positive turns left, tilt2 positive nods the head up.  Raises ``ValueError`` for
    angles outside the :mod:`ers7.spec` limits or a speed fraction outside (0, 1].
    """

    tilt1_rad: float = 0.0
    pan_rad: float = 0.0
    tilt2_rad: float = 0.0
    speed_fraction: float = 1.0

    def __post_init__(self) -> None:
        for name, j in (("tilt1_rad", _TILT1), ("pan_rad", _PAN), ("tilt2_rad", _TILT2)):
            _within("HeadPosture", name, getattr(self, name),
                    spec.JOINT_MIN_RAD[j], spec.JOINT_MAX_RAD[j], "rad")
        _finite("HeadPosture", "speed_fraction", self.speed_fraction)
        if not 0.0 < self.speed_fraction <= 1.0:
            raise ValueError(f"HeadPosture.speed_fraction = {self.speed_fraction} must be in (0, 1]")


@dataclass(frozen=True)
class Capture:
    """The seed 000 capturing motion: lower the head over the ball, chin down to the chest, and
    hold.  Legs keep doing what they were asked (the robot lowers its head while it walks)."""


@dataclass(frozen=True)
class Kick:
    """A scripted kick of a ball held under the chin: ``"left"`` or ``"right"``.  The legs stand,
    the head sweeps sideways and the opposite front foot pushes toward the kick side."""

    direction: str

    def __post_init__(self) -> None:
        if self.direction not in ("left", "right"):
            raise ValueError(f"Kick.direction = {self.direction!r}; valid: 'left', 'right'")


LegRequest = Stand | Walk | TurnInPlace
HeadRequest = HeadPosture | Capture
MotionRequest = Stand | Walk | TurnInPlace | HeadPosture | Capture | Kick
