"""The camera as part of the body node: renders a frame when one is due and writes it to the ring.

Wiring into :class:`fieldsim.node.VirtualERS7` (one call per 8 ms tick, after the tick's
``JointState`` has been measured)::

    ring = FrameRing.create(n_slots=4)            # name it for a runtime in another process
    camera = CameraNode(ring, CameraRenderer(world.field.geometry,
                                             ball_radius_mm=world.ball.radius_mm), rng)
    ...
    for values in camera.on_tick(tick, sim_time_us, world, measured_rad):
        send(FrameReady, values)                  # values = (seq, slot, capture_time_us)

``on_tick`` returns a list of ``FrameReady`` value tuples in DBC signal order (empty when no
frame is due).  Frames are due at 30 Hz of *sim* time: frame k is taken on the first tick whose
time reaches ``k / 30`` s (so frames come 4 or 5 ticks apart, 30 per second on average), and its
capture time is that tick's sim time.  ``measured_rad`` are the 15 joint angles sent in
``JointState`` that tick less the joint sensors' offsets (:class:`fieldsim.servo.ServoBank`'s
``sensor_offset_rad``): the head's true angles, with the sensors' noise, so that with exact
sensors the camera and the runtime share the same angles; the body's attitude and pose, and the
robot's true neck and camera, come from the world.  Motion blur comes from the camera's motion
since the previous tick: the whole camera pose (the body's field pose, attitude and height, and
the head's three joints), so body sway, turning and head rotation all smear; the tick's motion
(8 ms) is stretched to the exposure (10 ms) as a straight line.  The head angles differ from the
true ones by the encoders' noise only (0.0003 rad, ~0.06 px of smear).  ``rng`` (a
``numpy.random.Generator``) draws the sensor noise.

:class:`BenchSampler` generates frames with ground truth from random poses, standing and
walking, for ``ers7 bench vision`` and calibration.
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import spec
from ers7.contract.frame_ring import FrameRing

from . import chipmunk as cp
from .camera import CameraRenderer, RenderedFrame
from .camera_pose import CameraPoseField, blur_from_poses, camera_pose_of_world



class CameraNode:
    """The head camera on the bus (see the module docstring)."""

    def __init__(self, ring: FrameRing, renderer: CameraRenderer, rng: np.random.Generator,
                 fps: int = spec.CAMERA_FPS) -> None:
        if not (isinstance(fps, int) and 1 <= fps <= 125):
            raise ValueError(f"camera fps must be an integer in [1, 125] (at most one per tick), got {fps!r}")
        self.ring = ring
        self.renderer = renderer
        self.rng = rng
        self.fps = fps
        self.frames = 0
        self._next_k = 0
        self._prev_pose: CameraPoseField | None = None
        self._prev_us: int | None = None
        self.last: RenderedFrame | None = None
        # the last frame's true camera pose and image motion over its exposure (du, dv px): what
        # a lab observer measures the shake by (seed 004's rotated and blurred frames)
        self.last_pose: CameraPoseField | None = None
        self.last_blur_px: tuple[float, float] = (0.0, 0.0)

    def _due(self, sim_time_us: int) -> bool:
        # integer arithmetic: frame k is due at ceil(k * 1e6 / fps) us (floats drift at the edges)
        return sim_time_us * self.fps >= self._next_k * 1_000_000

    def on_tick(self, tick: int, sim_time_us: int, world, measured_rad, truth: bool = False) -> list[tuple]:
        """Render and write a frame if one is due; returns the ``FrameReady`` values to send."""
        due = self._due(sim_time_us)
        # the pose is needed for a frame and, for its blur, on the tick before one
        if not (due or self._due(sim_time_us + spec.TICK_US)):
            self._prev_pose = self._prev_us = None
            return []
        pose = camera_pose_of_world(world, measured_rad)
        prev, prev_us = self._prev_pose, self._prev_us
        self._prev_pose, self._prev_us = pose, sim_time_us
        if not due:
            return []
        self._next_k = sim_time_us * self.fps // 1_000_000 + 1
        dt_s = 0.0 if prev_us is None else (sim_time_us - prev_us) * 1e-6
        blur = blur_from_poses(prev, pose, dt_s, self.renderer.params.exposure_s)
        X, Y = cp.position(world.robot)
        frame = self.renderer.render(pose, (X, Y, cp.angle(world.robot)), world.ball.position_mm,
                                     self.rng, blur_px=blur, truth=truth)
        self.last, self.last_pose, self.last_blur_px = frame, pose, (float(blur[0]), float(blur[1]))
        seq, slot = self.ring.write(frame.yuv, int(sim_time_us))
        self.frames += 1
        return [(seq, slot, int(sim_time_us))]


class BenchSampler:
    """Frames with ground truth from random robot poses, standing and walking.

    Each sample places the robot at a random pose on the field and the ball at a random place
    (half of them within 2 m in front of it), sets random head angles, and either lets the body
    settle standing or walks it for a random 0.5-1.5 s with a gait engine (its shaking is what
    the walking frames are for).  ``walk_engine_factory()`` must return an object whose
    ``step(sim_time_s)`` gives 15 joint targets of a walking gait (the runtime's MotionEngine
    already asked to ``Walk``); fieldsim does not import the runtime, so the caller passes it.
    ``unit`` and ``lighting_rng`` are the camera's (:class:`~fieldsim.camera.CameraRenderer`).
    """

    def __init__(self, rng: np.random.Generator, walk_engine_factory=None, field_spec=None,
                 params=None, unit=None, lighting_rng: np.random.Generator | None = None) -> None:
        from .camera import CameraParams
        from .field import FieldSpec
        from .field_world import FieldWorld
        from .servo import ServoBank

        self.rng = rng
        self.world = FieldWorld(field_spec if field_spec is not None else FieldSpec())
        self.renderer = CameraRenderer(self.world.field.geometry,
                                       params if params is not None else CameraParams(),
                                       ball_radius_mm=self.world.ball.radius_mm, unit=unit,
                                       lighting_rng=lighting_rng)
        self.servos = ServoBank(rng)
        self.walk_engine_factory = walk_engine_factory
        self._stand = None
        self.last_render_args = None

    def close(self) -> None:
        self.world.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _stand_targets(self):
        if self._stand is None:
            if self.walk_engine_factory is None:
                from ers7 import kinematics
                feet = np.array([[80.0, 62.5, -110.0], [80.0, -62.5, -110.0],
                                 [-75.0, 62.5, -120.0], [-75.0, -62.5, -120.0]])
                legs, _ = kinematics.leg_ik(feet)
                self._stand = np.concatenate([legs, np.zeros(3)])
            else:
                self._stand = np.asarray(self.walk_engine_factory(stand=True).step(0.0), float)
        return self._stand.copy()

    def sample(self, walking: bool) -> tuple[RenderedFrame, np.ndarray, dict]:
        """One frame: (frame with truth, measured joints at capture, world ground truth)."""
        rng, w = self.rng, self.world
        g = w.field.geometry
        s = g.spec
        while True:
            x = rng.uniform(-s.half_length_mm + 250, s.half_length_mm - 250)
            y = rng.uniform(-s.half_width_mm + 250, s.half_width_mm - 250)
            if g.inside(x, y, 250.0):
                break
        heading = rng.uniform(-math.pi, math.pi)
        w.place_robot(x, y, heading)
        pan = rng.uniform(-0.8, 0.8)
        for _ in range(50):
            if rng.random() < 0.7:
                # mostly where the head looks, so that most frames show the ball
                d, b = rng.uniform(150, 2000), rng.uniform(-0.45, 0.45) + heading + pan
                bx, by = x + d * math.cos(b), y + d * math.sin(b)
            else:
                bx = rng.uniform(-s.half_length_mm, s.half_length_mm)
                by = rng.uniform(-s.half_width_mm, s.half_width_mm)
            if g.inside(bx, by, 60.0) and math.hypot(bx - x, by - y) > 200:
                break
        w.place_ball(bx, by)
        head = np.array([rng.uniform(-0.9, 0.0), pan, rng.uniform(-0.1, 0.5)])
        targets = self._stand_targets()
        targets[12:] = head
        self.servos = type(self.servos)(rng, initial_rad=targets)
        engine = None
        n_ticks = 20
        if walking and self.walk_engine_factory is not None:
            engine = self.walk_engine_factory(stand=False)
            n_ticks = int(rng.integers(60, 190))
        dt = w.physics_dt_s
        prev_pose = None
        t0 = w.ground_truth()["time_s"]
        for k in range(n_ticks):
            if engine is not None:
                tg = np.asarray(engine.step(k * spec.TICK_S), float)
                tg[12:] = head
                self.servos.command(tg)
            else:
                self.servos.command(targets)
            for _ in range(w.field.steps_per_tick):
                self.servos.step(dt)
                w.step(dt, self.servos)
            if k == n_ticks - 2:
                prev_pose = camera_pose_of_world(w, self.servos.angle_rad)
        measured = self.servos.measured_rad()
        pose = camera_pose_of_world(w, measured)
        # the smear is the true camera's motion over the last tick (both poses from the true joints)
        blur = blur_from_poses(prev_pose, camera_pose_of_world(w, self.servos.angle_rad), spec.TICK_S,
                               self.renderer.params.exposure_s)
        gt = w.ground_truth()
        gt["time_s"] -= t0
        X, Y = w.robot.position
        self.last_render_args = (pose, (X, Y, w.robot.angle), w.ball.position_mm, blur)
        frame = self.renderer.render(pose, (X, Y, w.robot.angle), w.ball.position_mm, rng,
                                     blur_px=blur, truth=True)
        return frame, measured, gt
