"""Seed 004's compensatory head motion: the head swept through an ellipse centred on the landmark.

Seed 004 §3.1 and Fig 2: "two parameters were used to specify the head tilt angle limit and head
tilt increment at each timestep. Similarly, two parameters describe the head pan motions", which
"have the overall effect of moving the head in an ellipse" whose "center ... is determined by the
landmark the Aibo is looking at"; limits lie in [-10, 10] deg.  Read literally: at every timestep
the tilt offset moves by its increment toward its limit and turns back at it (a triangle wave
between -|limit| and +|limit|), and so does the pan offset, a quarter cycle apart, so that equal
half-periods trace a diamond inscribed in the ellipse of semi-axes |pan limit|, |tilt limit|.

Our readings where the seed is silent (assumptions, stated in ``docs/REPRODUCTION.md``):

* **the timestep is one camera frame** (30 Hz, the rate the team's behaviours ran at).  At the
  125 Hz motion rate the seed's learned 0.88 deg increment would sweep its 4.93 deg limit in 45 ms,
  faster than any stride; at 30 Hz one cycle lasts 0.75 s, a stride's length;
* **a limit's sign is the sense of the sweep** (negative: the offset first moves the other way),
  so the seed's signed bounds mean something; its magnitude is the amplitude;
* **the centre** is the landmark's bearing for pan (the head points at what it walks to; the
  last sighting is held while it is unseen) and the trial's fixed nod for tilt (the beacons stand
  at one height, so their elevation changes by under 2 deg over the course).

The motion is a pure function of the frame count, so it is deterministic and needs no state
beyond the count.

>>> h = HeadMotion(tilt_limit_deg=4.0, tilt_increment_deg=1.0, pan_limit_deg=4.0, pan_increment_deg=1.0)
>>> [h.offsets_deg(k) for k in (0, 4, 8, 12, 16)]
[(4.0, 0.0), (0.0, 4.0), (-4.0, 0.0), (0.0, -4.0), (4.0, 0.0)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ers7.validation import check_fields

#: seed 004 §3.1: "with a limit from -10 deg to 10 deg"
LIMIT_DEG = 10.0
#: increments above this sweep a 10 deg limit in under one frame (bound ours)
MAX_INCREMENT_DEG = 10.0
#: the timestep of the sweep (module docstring: one camera frame; assumption)
STEP_HZ = 30.0


def triangle(s: float, amplitude: float) -> float:
    """A triangle wave of ``amplitude`` (>= 0) at path length ``s``: 0 at s = 0, rising to
    +amplitude at s = amplitude, back through 0 to -amplitude at 3 amplitude, period 4 amplitude."""
    if amplitude <= 0.0:
        return 0.0
    p = (s + amplitude) % (4.0 * amplitude)  # 0 at the trough
    return (p if p <= 2.0 * amplitude else 4.0 * amplitude - p) - amplitude


@dataclass(frozen=True)
class HeadMotion:
    """The four parameters of seed 004's head motion (deg, deg per frame).  All zero: no motion.
    Raises ``ConfigError`` naming a value outside [-10, 10] deg (limits) or [0, 10] deg (increments)."""

    tilt_limit_deg: float = 0.0
    tilt_increment_deg: float = 0.0
    pan_limit_deg: float = 0.0
    pan_increment_deg: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, ("tilt_limit_deg", "pan_limit_deg"), lo=-LIMIT_DEG, hi=LIMIT_DEG)
        check_fields(self, ("tilt_increment_deg", "pan_increment_deg"), lo=0.0, hi=MAX_INCREMENT_DEG)

    @property
    def moves(self) -> bool:
        return (self.tilt_limit_deg != 0.0 and self.tilt_increment_deg > 0.0) or \
            (self.pan_limit_deg != 0.0 and self.pan_increment_deg > 0.0)

    def offsets_deg(self, step: int) -> tuple[float, float]:
        """(tilt, pan) offsets in deg from the ellipse's centre at frame ``step``: pan starts at 0
        rising, tilt a quarter cycle ahead (at its limit), so equal rates go round the ellipse."""
        at, ap = abs(self.tilt_limit_deg), abs(self.pan_limit_deg)
        tilt = math.copysign(1.0, self.tilt_limit_deg) * triangle(step * self.tilt_increment_deg + at, at)
        pan = math.copysign(1.0, self.pan_limit_deg) * triangle(step * self.pan_increment_deg, ap)
        return tilt, pan

    def offsets_rad(self, t_s: float, since_s: float) -> tuple[float, float]:
        """(tilt, pan) offsets in rad at robot time ``t_s`` of a sweep begun at ``since_s``."""
        step = int(math.floor(max(0.0, t_s - since_s) * STEP_HZ + 1e-9))
        tilt, pan = self.offsets_deg(step)
        return math.radians(tilt), math.radians(pan)
