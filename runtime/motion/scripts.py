"""Scripted motions: the capture ("chin pinch", seed 000) and the two kicks, as keyframe data.

A script is a tuple of :class:`Segment`: over ``duration_s`` each channel moves (cosine blend)
from where the previous segment left it to the segment's values.  Channels: the three head
joints (rad) and a ground-frame offset (mm) of one front foot from its stance position.  The
engine then rate-limits the head to Sony's joint speeds, so a segment faster than a joint can
move simply arrives late.  The poses are ours (the seeds name the motions, not their angles):

* capture -- neck down over the ball (tilt1 -40 deg, head nodded up 30 deg so the chin leads),
  then "the chin all the way down to its chest" (tilt1 -75 deg, the lower limit; tilt2 +10 deg,
  inside Sony's 5..45 deg range for tilt2 while tilt1 < -39 deg), held.
* kick -- from the capture pose, sweep the pan 80 deg toward the kick side while the opposite
  front foot pushes 30 mm across and 20 mm forward, lift the neck to release, recentre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ers7.validation import check_number

_D = math.radians


@dataclass(frozen=True)
class Segment:
    """One keyframe: reach these values after ``duration_s`` seconds."""

    name: str
    duration_s: float
    head_rad: tuple[float, float, float]          # tilt1, pan, tilt2
    foot_offset_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ground frame X, Y, Z

    def __post_init__(self) -> None:
        check_number(f"Segment({self.name!r})", "duration_s", self.duration_s, lo=0.0, lo_open=True)


CAPTURE_POSE_RAD = (_D(-75.0), 0.0, _D(10.0))

CAPTURE: tuple[Segment, ...] = (
    Segment("over_ball", 0.15, (_D(-40.0), 0.0, _D(30.0))),
    Segment("chin_to_chest", 0.35, CAPTURE_POSE_RAD),
)


def kick_script(direction: str) -> tuple[tuple[Segment, ...], int]:
    """(segments, index of the kicking front leg in spec.LEGS) for a kick to ``direction``."""
    if direction not in ("left", "right"):
        raise ValueError(f"kick direction {direction!r}; valid: 'left', 'right'")
    s = 1.0 if direction == "left" else -1.0
    leg = 1 if direction == "left" else 0   # kick left with the right front leg, and vice versa
    segments = (
        Segment("settle", 0.10, CAPTURE_POSE_RAD),
        Segment("sweep", 0.15, (_D(-65.0), s * _D(80.0), _D(10.0)), (20.0, s * 30.0, 0.0)),
        Segment("release", 0.20, (_D(-20.0), s * _D(80.0), 0.0)),
        Segment("recentre", 0.25, (_D(-20.0), 0.0, 0.0)),
    )
    return segments, leg


def script_duration_s(segments: tuple[Segment, ...]) -> float:
    return sum(seg.duration_s for seg in segments)
