"""What the behaviours read of perception (:class:`PerceptSource`, B-Human "requires"), and the
runtime's source of it over the world model (:class:`WorldModelPercepts`).

The behaviours never see images or the world model's internals, only these representations;
whoever wires a controller hands it a :class:`PerceptSource`.  ``runtime.world_model``'s
``BallState`` already is a :class:`BallEstimate`, and its
:class:`~runtime.world_model.LandmarkObservation` is the one landmark value, so the adapter is a
few lines.

Frames: robot frame, x ahead, y left; bearings in radians, positive to the left; distances in
millimetres; times are sim seconds.

Ball distances from :class:`WorldModelPercepts` are measured from the neck (the head's tilt1/pan
axis, ``ers7.spec.NECK_TILT1_AXIS_MM``, 67.5 mm ahead of the body centre), not from the body
centre.  Interpretation: the seeds' capture distances (110 mm in the seed 000 and 001 initial
policies) would lie inside the chest if taken from the body centre; from the neck, 110 mm puts
the ball just ahead of the chest, where lowering the head can still trap it.  (Taken from the
chest front, every capture began so early that the descending head met the ball's back and
knocked it away.)  ``pose()`` is the :class:`~runtime.localisation.Localiser`'s estimate (Monte
Carlo localisation from leg odometry and beacon and goal sightings) when one is given and it is
confident -- particles within 300 mm and 20 degrees -- else None; then the acquisition trial
kicks to its default side (it logs ``kick_side_unknown``).  ``Pose2D`` lives in
:mod:`runtime.localisation` and is re-exported here.

>>> b = BallSighting(valid=True, distance_mm=500.0, bearing_rad=0.1, last_seen_s=2.0)
>>> isinstance(b, BallEstimate)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from ers7 import spec
from ers7.errors import ConfigError
from runtime.field_map import GOALS
from runtime.frames import BufferInput
from runtime.localisation import LegOdometry, Localiser, Pose2D, compose
from runtime.world_model import LandmarkObservation
from vision.geometry import GroundFeet

if TYPE_CHECKING:
    from runtime.perception import Perception


@runtime_checkable
class BallEstimate(Protocol):
    """The ball as the world model believes it now.  ``valid`` is False when it has not been seen
    recently enough to act on (then distance and bearing are stale and must not be used)."""

    valid: bool
    distance_mm: float
    bearing_rad: float
    last_seen_s: float | None


@runtime_checkable
class PerceptSource(Protocol):
    """The percepts a behaviour reads.  ``update`` is called once per tick, first, with that
    tick's input (so an adapter can run perception on the measured joints); the getters then
    answer for that tick.  ``pose`` may return None: the robot does not know where it is
    (see ``docs/behaviors.md`` on where the kick direction comes from).  ``perception`` is the
    perception loop feeding the source, whose ``on_frame_ready`` the link must call; None when
    no camera frames feed it (a fake)."""

    perception: Perception | None

    def update(self, inp: BufferInput) -> None: ...

    def ball(self) -> BallEstimate: ...

    def landmark(self, name: str) -> LandmarkObservation | None: ...

    def pose(self) -> Pose2D | None: ...


@dataclass(frozen=True)
class BallSighting:
    """A plain :class:`BallEstimate` value, for fakes and adapters."""

    valid: bool = False
    distance_mm: float = math.inf
    bearing_rad: float = 0.0
    last_seen_s: float | None = None


@dataclass(frozen=True)
class BallFromNeck:
    """The ball filter's estimate with ``distance_mm`` taken from the neck (mm, rad, s); ``x_mm``,
    ``y_mm`` are the filter's position, from the body centre."""

    valid: bool
    distance_mm: float
    bearing_rad: float
    last_seen_s: float | None
    x_mm: float
    y_mm: float


class WorldModelPercepts:
    """:class:`PerceptSource` over a :class:`runtime.perception.Perception` (module docstring);
    ``neck_x_mm`` is how far ahead of the body centre ball distances are measured from.
    ``localiser``, if given, is fed leg odometry from every 8 ms sample and each new beacon and
    goal sighting, and answers :meth:`pose`; without one ``pose()`` is None."""

    def __init__(self, perception: Perception, neck_x_mm: float = spec.NECK_TILT1_AXIS_MM[0],
                 localiser: Localiser | None = None) -> None:
        if localiser is not None and not isinstance(localiser, Localiser):
            raise ConfigError(f"WorldModelPercepts localiser must be a Localiser, got {type(localiser).__name__}")
        self.perception = perception
        self.neck_x_mm = neck_x_mm
        self.localiser = localiser
        self.odometry = LegOdometry()
        self.ground = GroundFeet()
        self._odo_t_s: float | None = None
        self._fused: dict[str, float] = {}  # landmark -> capture time of the sighting last fused

    def update(self, inp: BufferInput) -> None:
        # each 8 ms sample's time, from the buffer's Sync time (the body is the clock master)
        # with where the carpet is under the feet (the paw switches), for the camera's pose
        # -- and leg odometry per 8 ms sample, (t_s, dx, dy, dtheta): the ball filter carries the
        # ball through the robot's own motion between sightings, the localiser its pose; one
        # forward kinematics a sample serves both
        samples, steps = [], []
        for j, s in inp.samples or ((inp.joints, inp.sensors),):
            t_s = inp.sim_time_s - (inp.tick - j.tick) * spec.TICK_S
            if inp.samples:
                ground, step = self.odometry.sample(j.angles_rad, s.paws, self.ground)
                samples.append((t_s, j.angles_rad, ground))
                steps.append((t_s, *step))
            else:
                steps.append((t_s, *self.odometry.step(j.angles_rad, s.paws)))
        samples, steps = tuple(samples), tuple(steps)
        self.perception.update(inp.sim_time_s, inp.joints.angles_rad, samples, odometry=steps)
        if self.localiser is not None:
            self._localise(inp, steps)

    def _localise(self, inp: BufferInput, steps) -> None:
        loc = self.localiser
        pose = (0.0, 0.0, 0.0)
        for _, dx, dy, dth in steps:
            pose = compose(pose, (dx, dy, dth))
        dt = 0.0 if self._odo_t_s is None else max(0.0, inp.sim_time_s - self._odo_t_s)
        self._odo_t_s = inp.sim_time_s
        loc.predict(*pose, dt_s=dt)
        for name, obs in self.perception.world.landmarks.latest.items():
            if self._fused.get(name) == obs.t_s:
                continue
            self._fused[name] = obs.t_s
            if name in GOALS or (obs.distance_mm is not None and obs.distance_mm > 0):
                loc.observe(name, obs.distance_mm, obs.bearing_rad)

    def ball(self) -> BallFromNeck:
        s = self.perception.world.ball.state
        return BallFromNeck(s.valid, max(0.0, math.hypot(s.x_mm, s.y_mm) - self.neck_x_mm),
                            math.atan2(s.y_mm, s.x_mm), s.last_seen_s, s.x_mm, s.y_mm)

    def landmark(self, name: str) -> LandmarkObservation | None:
        return self.perception.world.landmarks.latest.get(name)

    def pose(self) -> Pose2D | None:
        """The localiser's pose when it is confident (:meth:`runtime.localisation.Localiser.pose`),
        else None; None without a localiser."""
        return None if self.localiser is None else self.localiser.pose()
