"""What the behaviours need from perception, as small Protocols (B-Human "requires").

The behaviours never see images or the world model's internals, only these representations;
whoever wires a controller provides an object satisfying :class:`PerceptSource`.  The shapes
match ``runtime.world_model`` on purpose: ``BallState`` already is a :class:`BallEstimate` and
``LandmarkObservation`` already is a :class:`LandmarkPercept`, so the adapter is a few lines.

Frames: robot frame, x ahead, y left; bearings in radians, positive to the left; distances in
millimetres (the runtime's source measures ball distances from the neck, see
``runtime.percept_source``); times are sim seconds.

>>> b = BallSighting(valid=True, distance_mm=500.0, bearing_rad=0.1, last_seen_s=2.0)
>>> isinstance(b, BallEstimate)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from runtime.frames import TickInput


@runtime_checkable
class BallEstimate(Protocol):
    """The ball as the world model believes it now.  ``valid`` is False when it has not been seen
    recently enough to act on (then distance and bearing are stale and must not be used)."""

    valid: bool
    distance_mm: float
    bearing_rad: float
    last_seen_s: float | None


@runtime_checkable
class LandmarkPercept(Protocol):
    """The latest sighting of one landmark (beacon or goal).

    ``t_s`` is the capture time of the frame it came from: a new frame gives a new ``t_s``, which
    is how the gait trial counts each frame once.  ``centroid_offset_px`` is (dx, dy) of the
    landmark's centroid from the image centre; ``slope_deg`` the angle of its vertical axis in the
    image (90 = upright).  Either is None when the recogniser could not measure it.
    """

    name: str
    t_s: float
    distance_mm: float | None
    bearing_rad: float
    centroid_offset_px: tuple[float, float] | None
    slope_deg: float | None


@dataclass(frozen=True)
class Pose2D:
    """The robot's pose estimate on the field (field frame, centre at the origin): mm, rad."""

    x_mm: float
    y_mm: float
    heading_rad: float

    def __post_init__(self) -> None:
        for name in ("x_mm", "y_mm", "heading_rad"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"Pose2D.{name} = {v!r} must be a finite number")

    def bearing_to_rad(self, x_mm: float, y_mm: float) -> float:
        """Bearing (rad, + left, in (-pi, pi]) from this pose to the field point (x, y) mm."""
        a = math.atan2(y_mm - self.y_mm, x_mm - self.x_mm) - self.heading_rad
        return math.atan2(math.sin(a), math.cos(a))


@runtime_checkable
class PerceptSource(Protocol):
    """The percepts a behaviour reads.  ``update`` is called once per tick, first, with that
    tick's input (so an adapter can run perception on the measured joints); the getters then
    answer for that tick.  ``pose`` may return None: there is no localisation yet (see
    ``docs/behaviors.md`` on where the kick direction comes from)."""

    def update(self, inp: TickInput) -> None: ...

    def ball(self) -> BallEstimate: ...

    def landmark(self, name: str) -> LandmarkPercept | None: ...

    def pose(self) -> Pose2D | None: ...


@dataclass(frozen=True)
class BallSighting:
    """A plain :class:`BallEstimate` value, for fakes and adapters."""

    valid: bool = False
    distance_mm: float = math.inf
    bearing_rad: float = 0.0
    last_seen_s: float | None = None


@dataclass(frozen=True)
class LandmarkSighting:
    """A plain :class:`LandmarkPercept` value, for fakes and adapters."""

    name: str
    t_s: float
    distance_mm: float | None
    bearing_rad: float
    centroid_offset_px: tuple[float, float] | None = None
    slope_deg: float | None = None
