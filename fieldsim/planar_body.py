"""The robot in pymunk's plane: the torso's footprint and the head's circle, driven by the body model.

The robot is a dynamic pymunk body (1.6 kg, the torso's footprint) pulled towards the body
model's velocity by a kinematic *control body* through a pivot and a gear joint with force
limits (pymunk's tank pattern), so a wall stops it and the feet are taken to slip.  The head has
a planar circle that walls (not the ball) stop, following the head's horizontal position.
:class:`BodyFrame` is one step's body-to-field transform: this planar pose with the body
model's attitude and height, for the 3-D contact checks and the IR rays.

>>> import pymunk
>>> robot = PlanarBody(pymunk.Space(), restitution=0.8, mu=0.7)
>>> robot.place(-500.0, 0.0, 0.0)
>>> robot.to_robot_frame(-400.0, 10.0)
(100.0, 10.0)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import pymunk

from ers7 import spec

from . import chipmunk as cp
from . import ers7_shape as shape
from .body import head_point
from .field import CAT_BALL, CAT_HEAD, CAT_ROBOT, CAT_WALL


class BodyFrame(NamedTuple):
    """One step's body-to-field transform: the planar pose (mm, and the heading's cosine and
    sine), the body model's basis (up, forward, left in the body frame) and its height (mm).

    A named tuple rather than a frozen dataclass: one is built every physics step.
    """

    x_mm: float
    y_mm: float
    cos: float
    sin: float
    basis: tuple
    height_mm: float

    def to_world(self, p_body):
        """A body-frame point (mm) in the field frame (x, y, z above the carpet)."""
        X, Y, c, s, (up, fwd, left), h = self
        px, py, pz = p_body
        hx = px * fwd[0] + py * fwd[1] + pz * fwd[2]
        hy = px * left[0] + py * left[1] + pz * left[2]
        return (X + c * hx - s * hy, Y + s * hx + c * hy, h + px * up[0] + py * up[1] + pz * up[2])

    def dir_to_world(self, d_body):
        """A body-frame direction in the field frame."""
        X, Y, c, s, (up, fwd, left), h = self
        px, py, pz = d_body
        hx = px * fwd[0] + py * fwd[1] + pz * fwd[2]
        hy = px * left[0] + py * left[1] + pz * left[2]
        return (c * hx - s * hy, s * hx + c * hy, px * up[0] + py * up[1] + pz * up[2])


class PlanarBody:
    """The robot's pymunk bodies, shapes and drive joints, added to ``space`` (mm, kg, s).

    ``restitution``: the torso's bounce (the ball's off the chest); ``mu``: the carpet traction
    that limits the drive joints' force.
    """

    def __init__(self, space: pymunk.Space, restitution: float, mu: float,
                 torso_front_mm: float = shape.TORSO_FRONT_MM) -> None:
        self._space = space
        # the torso's footprint (chest = front edge), driven through a control body
        m = spec.BODY_MASS_KG
        box = self._torso_box(torso_front_mm)
        self.body = pymunk.Body(m, pymunk.moment_for_poly(m, box))
        self.torso = self._torso(box, restitution)
        self.head_shape = pymunk.Circle(self.body, shape.HEAD_WALL_RADIUS_MM, (150.0, 0.0))
        self.head_shape.elasticity = 0.0
        self.head_shape.friction = 0.3
        self.head_shape.filter = pymunk.ShapeFilter(categories=CAT_HEAD, mask=CAT_WALL)
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        traction_mN = mu * m * spec.GRAVITY_MM_S2  # kg*mm/s^2
        self._pivot = pymunk.PivotJoint(self.control, self.body, (0.0, 0.0), (0.0, 0.0))
        self._pivot.max_bias = 0.0  # match velocity only: position comes from the simulation
        self._pivot.max_force = traction_mN
        self._gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        self._gear.max_bias = 0.0
        self._gear.max_force = traction_mN * 100.0  # the same traction at a 100 mm lever
        space.add(self.body, self.torso, self.head_shape, self.control, self._pivot, self._gear)

    @staticmethod
    def _torso_box(front_mm: float):
        return ((shape.TORSO_REAR_MM, -shape.TORSO_HALF_WIDTH_MM), (front_mm, -shape.TORSO_HALF_WIDTH_MM),
                (front_mm, shape.TORSO_HALF_WIDTH_MM), (shape.TORSO_REAR_MM, shape.TORSO_HALF_WIDTH_MM))

    def _torso(self, box, restitution: float) -> pymunk.Poly:
        torso = pymunk.Poly(self.body, box)
        torso.elasticity = restitution
        torso.friction = 0.3
        torso.filter = pymunk.ShapeFilter(categories=CAT_ROBOT, mask=CAT_WALL | CAT_BALL)
        return torso

    def reshape_torso(self, front_mm: float, restitution: float) -> None:
        """Replace the torso's shape: its front edge (the chest face, mm ahead of the centre) and
        its bounce.  The body's mass and moment stay (a sweep changes the contact, not the inertia)."""
        self._space.remove(self.torso)
        self.torso = self._torso(self._torso_box(front_mm), restitution)
        self._space.add(self.torso)

    def place(self, x_mm: float, y_mm: float, heading_rad: float) -> None:
        """Put the robot at (x, y) facing ``heading_rad`` (field frame), standing still."""
        for b in (self.body, self.control):
            b.position = (x_mm, y_mm)
            b.angle = heading_rad
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self._space.reindex_shapes_for_body(self.body)

    def drive(self, velocity_mm_s, yaw_rate_rad_s: float) -> None:
        """Set the control body to the body model's planar velocity (robot frame) and yaw rate."""
        a = cp.angle(self.body)
        c, s = math.cos(a), math.sin(a)
        vx, vy = velocity_mm_s
        cp.set_velocity(self.control, c * vx - s * vy, s * vx + c * vy)
        cp.set_angular_velocity(self.control, yaw_rate_rad_s)

    def frame(self, basis, height_mm: float) -> BodyFrame:
        """This step's body-to-field transform with the body model's ``basis`` and height."""
        X, Y = cp.position(self.body)
        a = cp.angle(self.body)
        return BodyFrame(X, Y, math.cos(a), math.sin(a), basis, height_mm)

    def follow_head(self, head_pose, basis) -> None:
        """Move the head's circle under the head's capsule (``head_pose`` from the true neck angles)."""
        mid = head_point(head_pose, ((shape.HEAD_CAPSULE_A_MM[0] + shape.HEAD_CAPSULE_B_MM[0]) / 2, 0.0, 0.0))
        up, fwd, left = basis
        cp.set_circle_offset(self.head_shape, mid[0] * fwd[0] + mid[1] * fwd[1] + mid[2] * fwd[2],
                             mid[0] * left[0] + mid[1] * left[1] + mid[2] * left[2])

    def to_robot_frame(self, x_mm: float, y_mm: float) -> tuple[float, float]:
        """A field point (mm) in the robot's planar frame (x forward along the heading, y left)."""
        X, Y = cp.position(self.body)
        a = cp.angle(self.body)
        c, s = math.cos(a), math.sin(a)
        dx, dy = x_mm - X, y_mm - Y
        return c * dx + s * dy, -s * dx + c * dy
