"""The robot in the field: the body model drives a pymunk body that walls stop; the ball meets
the chest, the front feet and the head; the chin pinch emerges from the side-view geometry.

:class:`FieldWorld` composes the parts, one module each: the field and the ball
(:mod:`fieldsim.field`), the body model (:mod:`fieldsim.body`), the robot in pymunk's plane
(:mod:`fieldsim.planar_body`), the ball against head and feet and the chin's hold
(:mod:`fieldsim.ball_contact`) and the IR sensors and accelerometer (:mod:`fieldsim.sensors`).
A held ball is also what the chest IR, which looks down past the chest, sees (the seed 001
capture sensor).

>>> import numpy as np
>>> from fieldsim.servo import ServoBank
>>> w = FieldWorld()
>>> w.place_robot(-500.0, 0.0, 0.0); w.place_ball(0.0, 0.0)
>>> servos = ServoBank(np.random.default_rng(0))
>>> w.step(w.physics_dt_s, servos)
>>> sorted(w.ground_truth())[:3]
['ball', 'ball_held', 'battery_pct']
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import spec
from ers7.validation import check_number

from . import chipmunk as cp
from .ball_contact import BallContact, HoldParams, pusher_positions
from .body import BodyModel, BodyParams, head_pose, true_head_pose
from .ers7_shape import ContactGeometry
from .field import DT_TOLERANCE_S, BallParams, CarpetFriction, Field, FieldSpec
from .planar_body import BodyFrame, PlanarBody
from .sensors import FieldSensors, SensorParams
from .tolerances import BodyTolerances
from .world import Battery, SensorFrame, World

#: Beyond this distance (mm) neither the head nor the front feet can reach the ball or a wall
#: (the head reaches ~250 mm from the body centre), so the 3-D contact checks are skipped.
_NEAR_MM = 450.0


class FieldWorld(World):
    """The ERS-7 on the RoboCup 2004 field (see the module docstring).

    Raises ``ConfigError`` for a physics dt that does not divide 8 ms.  Deterministic: nothing
    here draws random numbers except :meth:`sense`, from the generator passed in, and nothing
    reads the wall clock; a ``carpet`` friction field is drawn once, from its own seeded
    generator, when it is built.  Every step the body model's stance-leg loads and the
    battery's voltage are passed to the servos (``ServoBank.set_load``).

    ``tolerances`` is the robot as built (:class:`fieldsim.tolerances.BodyTolerances`; None: the
    nominal ERS-7): its true legs carry the body, its true neck moves the head against the ball,
    its true camera renders (:func:`fieldsim.camera_pose.camera_pose_of_world`), and its joint
    sensors' offsets (:attr:`joint_sensor_offset_rad`) go to the node's servos.
    """

    def __init__(self, field_spec: FieldSpec = FieldSpec(), ball: BallParams = BallParams(),
                 body: BodyParams = BodyParams(), sensors: SensorParams = SensorParams(),
                 hold: HoldParams = HoldParams(), physics_dt_s: float = spec.TICK_S,
                 battery: Battery | None = None, carpet: CarpetFriction | None = None,
                 tolerances: BodyTolerances | None = None,
                 contact: ContactGeometry = ContactGeometry()) -> None:
        self.field = Field(field_spec, ball, physics_dt_s)
        #: The robot as built (the nominal ERS-7 unless a unit's tolerances are given).
        self.tolerances = tolerances if tolerances is not None else BodyTolerances()
        nominal = self.tolerances.nominal
        #: The camera pose kernel's true neck and camera offset, and the camera's mount in the head
        #: (None: nominal, the kernel's own constants and no mount rotation)
        self.head_constants = None if nominal else self.tolerances.head_constants()
        self.camera_mount = self.tolerances.camera_mount()
        #: Each joint sensor's reading less its true angle (15, rad), or None: exact sensors.
        self.joint_sensor_offset_rad = self.tolerances.joint_sensor_offset_rad()
        neck = self.tolerances.neck_length_mm
        self._neck_mm = None if neck == spec.NECK_LENGTH_MM else neck  # None: the nominal head_pose
        #: Friction across the carpet (None: uniform, ``body.mu`` everywhere).
        self.carpet = carpet
        self.physics_dt_s = physics_dt_s
        self.battery = battery if battery is not None else Battery()
        self.body = BodyModel(body, None if nominal else self.tolerances)
        self.space = self.field.space
        self.ball = self.field.ball
        self.planar = PlanarBody(self.space, ball.robot_restitution, body.mu, contact.torso_front_mm)
        #: The robot's pymunk body (its planar pose and velocity in the field frame).
        self.robot = self.planar.body
        self.contact = BallContact(self.space, self.ball, self.planar, hold, geometry=contact)
        self.sensors = FieldSensors(self.field, sensors, None if nominal else self.tolerances)
        self._closed = False
        self._time_s = 0.0
        self.place_robot(-1000.0, 0.0, 0.0)
        self.place_ball(0.0, 0.0)

    # --- placement -------------------------------------------------------------------------
    def place_robot(self, x_mm: float, y_mm: float, heading_rad: float) -> None:
        """Put the robot at (x, y) facing ``heading_rad`` (field frame), standing still.

        Raises ``ValueError`` when the torso's centre is not at least 150 mm inside the walls.
        """
        if not all(math.isfinite(v) for v in (x_mm, y_mm, heading_rad)):
            raise ValueError(f"robot pose must be finite, got {(x_mm, y_mm, heading_rad)!r}")
        if not self.field.geometry.inside(x_mm, y_mm, 150.0):
            raise ValueError(f"robot position ({x_mm!r}, {y_mm!r}) mm is not on the field")
        self.planar.place(x_mm, y_mm, heading_rad)
        self.body.reset()
        self.contact.release()
        self.contact.forget()

    def place_ball(self, x_mm: float, y_mm: float, vx_mm_s: float = 0.0, vy_mm_s: float = 0.0) -> None:
        """Put the ball at (x, y) with a velocity (field frame).  Raises ``ValueError`` off the field."""
        if not all(math.isfinite(v) for v in (x_mm, y_mm, vx_mm_s, vy_mm_s)):
            raise ValueError(f"ball state must be finite, got {(x_mm, y_mm, vx_mm_s, vy_mm_s)!r}")
        if not self.field.geometry.inside(x_mm, y_mm, self.ball.radius_mm):
            raise ValueError(f"ball position ({x_mm!r}, {y_mm!r}) mm is not on the field")
        self.contact.release()
        self.ball.body.position = (x_mm, y_mm)
        self.ball.body.velocity = (vx_mm_s, vy_mm_s)
        self.space.reindex_shapes_for_body(self.ball.body)

    def set_contact(self, geometry: ContactGeometry | None = None, robot_restitution: float | None = None) -> None:
        """Change the contact geometry (chest face, pocket, pinch reach) and/or the ball's
        restitution off the robot (chest, head, feet) -- for a sensitivity sweep, between runs or
        before the first contact.  Raises ``ValueError`` while the ball is held, ``ConfigError``
        for a restitution outside [0, 1]."""
        if self.contact.held:
            raise ValueError("set_contact while the ball is held: release it first")
        if robot_restitution is not None:
            check_number("FieldWorld.set_contact", "robot_restitution", robot_restitution, lo=0.0, hi=1.0)
            self.contact.robot_restitution = float(robot_restitution)
        if geometry is not None:
            self.contact.geometry = geometry
        self.planar.reshape_torso(self.contact.geometry.torso_front_mm, self.contact.robot_restitution)

    def frame(self) -> BodyFrame:
        """The body-to-field transform now: the planar pose with the body model's attitude."""
        return self.planar.frame(self.body.basis, self.body.height_mm)

    # --- stepping ----------------------------------------------------------------------------
    def step(self, dt_s: float, servos) -> None:
        """One physics step: body model, pushers and capture, pymunk, rolling resistance.

        Raises ``ValueError`` when ``dt_s`` is not this world's physics dt.
        """
        if abs(dt_s - self.physics_dt_s) > DT_TOLERANCE_S:
            raise ValueError(f"step dt_s={dt_s!r} differs from the world's physics dt "
                             f"{self.physics_dt_s!r}")
        self.contact.free_tilt(servos)
        q = servos.angle_rad
        if self.carpet is None:
            bs = self.body.step(q, dt_s)
        else:
            X, Y = cp.position(self.robot)
            bs = self.body.step(q, dt_s, self.carpet.mu_at(X, Y))
        # the stance legs' load and the pack's voltage set the servos' top speeds (next step)
        servos.set_load(self.body.joint_load_nm, self.battery.mv)
        self.planar.drive(bs.velocity_mm_s, bs.yaw_rate_rad_s)

        if bs.fallen:
            self.contact.release(servos)
            self.contact.forget()
        else:
            frame = self.frame()
            X, Y = frame.x_mm, frame.y_mm
            bx, by = cp.position(self.ball.body)
            s_ = self.field.spec
            near_ball = self.contact.held or math.hypot(bx - X, by - Y) < _NEAR_MM
            near_wall = (abs(X) > s_.half_length_mm - _NEAR_MM or abs(Y) > s_.half_width_mm - _NEAR_MM
                         or abs(X) + abs(Y) > s_.half_length_mm + s_.half_width_mm
                         - s_.corner_leg_mm - _NEAR_MM)
            if near_ball or near_wall:
                if self._neck_mm is None:
                    pose = head_pose(*(float(v) for v in q[spec.HEAD]))
                else:  # the robot's true neck
                    pose = true_head_pose(*(float(v) for v in q[spec.HEAD]), self._neck_mm)
                # the head's circle against the walls follows the head's horizontal position
                self.planar.follow_head(pose, self.body.basis)
            if near_ball:
                self.contact.touch(pusher_positions(frame, pose, bs.feet_body_mm), float(q[spec.NECK_TILT1]), dt_s,
                                   servos)
            else:
                self.contact.forget()
        self.field.step(dt_s)
        self.battery.drain(dt_s)
        self._time_s += dt_s
        self.contact.time_s = self._time_s

    # --- sensing -----------------------------------------------------------------------------
    def ray_mm(self, origin_body, dir_body, max_mm: float) -> float | None:
        """Distance (mm) along a body-frame ray to the floor, the ball or a wall; None past max."""
        return self.sensors.ray_mm(self.frame(), origin_body, dir_body, max_mm)

    def sense(self, servos, rng: np.random.Generator) -> SensorFrame:
        """Accelerometer, paws and the IR sensors (sample-and-hold at their own rates)."""
        if self.body.last is None:
            self.body.step(servos.angle_rad, self.physics_dt_s)
        # the body's frame is computed only on a tick an IR sensor reads it
        return self.sensors.sense(self.body.last, self.frame, servos, self.battery, rng)

    # --- ground truth ------------------------------------------------------------------------
    def ground_truth(self) -> dict:
        """Robot pose, body state, ball, falls, capture and contacts (field frame, mm, rad, s)."""
        bs = self.body.last
        X, Y = self.robot.position
        bx, by = self.ball.body.position
        bvx, bvy = self.ball.body.velocity
        contacts = set()

        def note(arb):
            for sh in arb.shapes:
                if sh is self.ball.shape:
                    contacts.add("ball")
                elif sh.body is self.space.static_body:
                    contacts.add("wall")
        self.robot.each_arbiter(note)
        return {
            "time_s": self._time_s,
            "robot": {"x_mm": X, "y_mm": Y, "heading_rad": self.robot.angle,
                      "height_mm": bs.height_mm if bs else None,
                      "pitch_rad": bs.pitch_rad if bs else None,
                      "roll_rad": bs.roll_rad if bs else None,
                      "vx_mm_s": self.robot.velocity.x, "vy_mm_s": self.robot.velocity.y,
                      "yaw_rate_rad_s": self.robot.angular_velocity,
                      "feet_contact": list(bs.contacts) if bs else None,
                      "airborne": bs.airborne if bs else False},
            "ball": {"x_mm": bx, "y_mm": by, "vx_mm_s": bvx, "vy_mm_s": bvy},
            "fallen": self.body.fallen,
            "falls": self.body.falls,
            "ball_held": self.contact.held,
            "captures": self.contact.captures,
            "releases": self.contact.releases,
            "contacts": sorted(contacts),
            "battery_pct": self.battery.pct,
        }

    @property
    def ball_mm(self) -> tuple[float, float]:
        """The ball's centre on the carpet (field frame, mm): ``ground_truth()["ball"]``'s x, y
        without building the whole dict (the experimenter reads it every 8 ms)."""
        return cp.position(self.ball.body)

    @property
    def ball_held(self) -> bool:
        return self.contact.held

    @property
    def captures(self) -> int:
        return self.contact.captures

    @property
    def releases(self) -> int:
        return self.contact.releases

    def close(self) -> None:
        """Drop the pymunk space; idempotent."""
        if not self._closed:
            self._closed = True
            self.contact.release()

    def __enter__(self) -> "FieldWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
