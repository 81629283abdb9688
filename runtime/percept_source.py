"""The runtime's percepts as the behaviours want them (``behaviors.percepts.PerceptSource``).

An adapter over :class:`runtime.perception.Perception`: it runs the perception loop on every tick
with that tick's measured joints, and hands out the ball filter's state and the latest landmark
observations.

Ball distances are measured from the neck (the head's tilt1/pan axis, ``ers7.spec.NECK_TILT1_AXIS_MM``,
67.5 mm ahead of the body centre), not from the body centre.  Interpretation: the seeds' capture
distances (110 mm in the seed 000 and 001 initial policies) would lie inside the chest if taken
from the body centre; from the neck, 110 mm puts the ball just ahead of the chest, where lowering
the head can still trap it.  (Taken from the chest front, every capture began so early that the
descending head met the ball's back and knocked it away.)
``pose()`` is None: there is no localisation yet, so the acquisition trial kicks to its default
side (it logs ``kick_side_unknown``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ers7 import spec
from runtime.frames import TickInput


@dataclass(frozen=True)
class BallFromFront:
    """The ball filter's estimate with the distance taken from the neck (mm, rad, s)."""

    valid: bool
    distance_mm: float
    bearing_rad: float
    last_seen_s: float | None
    x_mm: float
    y_mm: float


class WorldModelPercepts:
    """``PerceptSource`` over a :class:`runtime.perception.Perception`."""

    def __init__(self, perception, front_offset_mm: float = spec.NECK_TILT1_AXIS_MM[0]) -> None:
        self.perception = perception
        self.front_offset_mm = front_offset_mm

    def update(self, inp: TickInput) -> None:
        self.perception.update(inp.sim_time_s, inp.joints.angles_rad)

    def ball(self) -> BallFromFront:
        s = self.perception.world.ball.state
        return BallFromFront(s.valid, max(0.0, math.hypot(s.x_mm, s.y_mm) - self.front_offset_mm),
                             math.atan2(s.y_mm, s.x_mm), s.last_seen_s, s.x_mm, s.y_mm)

    def landmark(self, name: str):
        return self.perception.world.landmarks.latest.get(name)

    def pose(self):
        return None
