"""Motion requests: small frozen values a behaviour hands to :class:`runtime.motion.MotionEngine`.

Leg requests (:class:`Stand`, :class:`Walk`, :class:`TurnInPlace`) replace each other; head
requests (:class:`HeadPosture`, :class:`Capture`) replace each other; a :class:`Kick` takes legs
and head until it ends, and requests made meanwhile take effect after it.  Angles in radians
unless the name says otherwise; each request validates itself (:mod:`ers7.validation`) and
raises ``ConfigError``, a ``ValueError``, naming the bad value.
"""

from __future__ import annotations

from dataclasses import dataclass

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_fields, check_number

#: (field, lowest, highest angle) of HeadPosture's joints: the ers7.spec limits
_HEAD_LIMITS_RAD = tuple((name, spec.JOINT_MIN_RAD[j], spec.JOINT_MAX_RAD[j])
                         for name, j in (("tilt1_rad", spec.NECK_TILT1), ("pan_rad", spec.NECK_PAN),
                                         ("tilt2_rad", spec.NECK_TILT2)))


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
        check_fields(self, ("speed_fraction",), lo=-1.0, hi=1.0)
        check_fields(self, ("turn_deg",), lo=-90.0, hi=90.0)


#: Fastest turn in place we accept (rad/s); the engine may further cap it by the stroke it can make.
MAX_TURN_RATE_RAD_S = 6.0


@dataclass(frozen=True)
class TurnInPlace:
    """Turn on the spot at ``rate_rad_s`` (+ counter-clockwise, i.e. left), no-slip estimate."""

    rate_rad_s: float

    def __post_init__(self) -> None:
        check_fields(self, ("rate_rad_s",), lo=-MAX_TURN_RATE_RAD_S, hi=MAX_TURN_RATE_RAD_S)


@dataclass(frozen=True)
class HeadPosture:
    """Move the head to (tilt1, pan, tilt2) rad, rate-limited to ``speed_fraction`` of Sony's
    maximum joint speeds.  Conventions (ours, stated in ``docs/gait.md``): tilt1 negative lowers
    the neck, pan positive turns left, tilt2 positive nods the head up.  Raises ``ConfigError`` for
    angles outside the :mod:`ers7.spec` limits or a speed fraction outside (0, 1].
    """

    tilt1_rad: float = 0.0
    pan_rad: float = 0.0
    tilt2_rad: float = 0.0
    speed_fraction: float = 1.0

    def __post_init__(self) -> None:
        owner = type(self).__name__  # check_fields' checks, one by one (a request or more every buffer)
        for name, lo, hi in _HEAD_LIMITS_RAD:
            check_number(owner, name, getattr(self, name), lo=lo, hi=hi)
        check_number(owner, "speed_fraction", self.speed_fraction, lo=0.0, hi=1.0, lo_open=True)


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
            raise ConfigError(f"Kick.direction = {self.direction!r}; valid: 'left', 'right'")


LegRequest = Stand | Walk | TurnInPlace
HeadRequest = HeadPosture | Capture
MotionRequest = Stand | Walk | TurnInPlace | HeadPosture | Capture | Kick
