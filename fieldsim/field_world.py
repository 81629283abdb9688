"""The robot in the field: the body model drives a pymunk body that walls stop; the ball meets
the chest, the front feet and the head; the chin pinch emerges from the side-view geometry.

Planar: the robot is a dynamic pymunk body (1.6 kg, the torso's footprint) pulled towards the
body model's velocity by a kinematic *control body* through a pivot and a gear joint with force
limits (pymunk's tank pattern), so a wall stops it and the feet are taken to slip.  The head has
a planar circle that walls (not the ball) stop.

3-D, per physics step, in the robot's frame: the head (a capsule moved by the true neck angles and
the body's attitude) and the front feet (spheres) are kinematic pushers against the ball's
sphere.  A pusher that overlaps the ball pushes it along the contact normal's horizontal part
with the pusher's own velocity (restitution ``BallParams.robot_restitution``) -- the descending
head knocks a ball that is ahead of the pocket forward.  When the head lands on the ball's top
(within ``POCKET_TOP_CONE_DEG``) while the ball sits in the pocket in front of the chest and
between the front legs, the ball is *held*: a force-limited pivot joint ties it to the robot (a
hard turn or a kick tears it loose), the head-tilt servo is blocked at the contact angle (the
seed 000 capture sensor), and the chest IR, which looks down past the chest, sees the ball (the
seed 001 capture sensor).  A ball that reaches the chest first is bumped away by pymunk.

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
from dataclasses import dataclass, field as dc_field

import numpy as np
import pymunk

from ers7 import spec
from ers7.validation import check_fields, check_integer

from . import ers7_shape as shape
from .body import BodyModel, BodyParams, head_point, head_pose
from .field import (CAT_BALL, CAT_HEAD, CAT_ROBOT, CAT_WALL, DT_TOLERANCE_S, BallParams, CarpetFriction,
                    Field, FieldSpec)
from .world import Battery, SensorFrame, World

_TILT1 = spec.joint_index("neck_tilt1")
_WALLS_ONLY = pymunk.ShapeFilter(mask=CAT_WALL)
#: Beyond this distance (mm) neither the head nor the front feet can reach the ball or a wall
#: (the head reaches ~250 mm from the body centre), so the 3-D contact checks are skipped.
_NEAR_MM = 450.0


@dataclass(frozen=True)
class SensorParams:
    """IR noise and update periods (ticks of 8 ms).  Modelling assumptions; raises ConfigError.

    Periods follow Sony: chest IR about 40 ms (5 ticks); head near and far IR alternate, each
    about 50 ms (every 3 ticks one of them, so each every 48 ms).  Noise: Gaussian, ``a + b *
    distance``; the chest IR is the noisier one (seed 001).  A target nearer than a sensor's
    minimum range reads the minimum (the sensor saturates; assumption).
    """

    chest_period_ticks: int = 5
    head_period_ticks: int = 3
    chest_noise_mm: float = 4.0
    chest_noise_frac: float = 0.04
    head_noise_mm: float = 2.0
    head_noise_frac: float = 0.02
    accel_noise_m_s2: float = 0.05

    def __post_init__(self) -> None:
        for name in ("chest_period_ticks", "head_period_ticks"):
            check_integer("SensorParams", name, getattr(self, name), lo=1)
        check_fields(self, ("chest_noise_mm", "chest_noise_frac", "head_noise_mm", "head_noise_frac",
                            "accel_noise_m_s2"), lo=0.0)


@dataclass(frozen=True)
class HoldParams:
    """The held ball's tie to the robot.  Modelling assumptions; raises ``ConfigError``.

    ``force_n``: the chin presses the ball with about 1 N and carpet-plastic friction is about
    0.3, so about 0.3 N holds it sideways -- a turn at up to ~6 rad/s keeps a 50 g ball 150 mm
    out, a sharp turn start or a kick does not.  ``release_mm``: the ball is lost once it is this
    far from where it was caught.  ``lift_mm``: the ball is lost once the head is this far off it.
    ``capture_speed_mm_s``: a ball moving faster than this relative to the robot (kicked, or
    bounding off the chest) slips out under a landing chin instead of being caught.
    """

    force_n: float = 0.3
    release_mm: float = 12.0
    lift_mm: float = 8.0
    capture_speed_mm_s: float = 300.0

    def __post_init__(self) -> None:
        check_fields(self, ("force_n", "release_mm", "lift_mm", "capture_speed_mm_s"), lo=0.0, lo_open=True)


def _closest_on_segment(a, b, p):
    """Parameter t in [0, 1] and point on segment a-b closest to p (3-D tuples)."""
    ex, ey, ez = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    L2 = ex * ex + ey * ey + ez * ez
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey
                                               + (p[2] - a[2]) * ez) / L2))
    return t, (a[0] + t * ex, a[1] + t * ey, a[2] + t * ez)


class FieldWorld(World):
    """The ERS-7 on the RoboCup 2004 field (see the module docstring).

    Raises ``ConfigError`` for a physics dt that does not divide 8 ms.  Deterministic: nothing
    here draws random numbers except :meth:`sense`, from the generator passed in, and nothing
    reads the wall clock; a ``carpet`` friction field is drawn once, from its own seeded
    generator, when it is built.  Every step the body model's stance-leg loads and the
    battery's voltage are passed to the servos (``ServoBank.set_load``).
    """

    def __init__(self, field_spec: FieldSpec = FieldSpec(), ball: BallParams = BallParams(),
                 body: BodyParams = BodyParams(), sensors: SensorParams = SensorParams(),
                 hold: HoldParams = HoldParams(), physics_dt_s: float = spec.TICK_S,
                 battery: Battery | None = None, carpet: CarpetFriction | None = None) -> None:
        self.field = Field(field_spec, ball, physics_dt_s)
        #: Friction across the carpet (None: uniform, ``body.mu`` everywhere).
        self.carpet = carpet
        self.physics_dt_s = physics_dt_s
        self.battery = battery if battery is not None else Battery()
        self.body = BodyModel(body)
        self.sensor_params = sensors
        self.hold_params = hold
        self.space = self.field.space
        self.ball = self.field.ball
        self._closed = False
        self._time_s = 0.0
        self._ticks = 0

        # the robot: torso footprint (chest = front edge), driven through a control body
        m = spec.BODY_MASS_KG
        box = ((shape.TORSO_REAR_MM, -shape.TORSO_HALF_WIDTH_MM),
               (shape.TORSO_FRONT_MM, -shape.TORSO_HALF_WIDTH_MM),
               (shape.TORSO_FRONT_MM, shape.TORSO_HALF_WIDTH_MM),
               (shape.TORSO_REAR_MM, shape.TORSO_HALF_WIDTH_MM))
        self.robot = pymunk.Body(m, pymunk.moment_for_poly(m, box))
        self.torso = pymunk.Poly(self.robot, box)
        self.torso.elasticity = ball.robot_restitution
        self.torso.friction = 0.3
        self.torso.filter = pymunk.ShapeFilter(categories=CAT_ROBOT, mask=CAT_WALL | CAT_BALL)
        self.head_shape = pymunk.Circle(self.robot, shape.HEAD_WALL_RADIUS_MM, (150.0, 0.0))
        self.head_shape.elasticity = 0.0
        self.head_shape.friction = 0.3
        self.head_shape.filter = pymunk.ShapeFilter(categories=CAT_HEAD, mask=CAT_WALL)
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        traction_mN = body.mu * m * spec.GRAVITY_MM_S2  # kg*mm/s^2
        self._pivot = pymunk.PivotJoint(self.control, self.robot, (0.0, 0.0), (0.0, 0.0))
        self._pivot.max_bias = 0.0  # match velocity only: position comes from the simulation
        self._pivot.max_force = traction_mN
        self._gear = pymunk.GearJoint(self.control, self.robot, 0.0, 1.0)
        self._gear.max_bias = 0.0
        self._gear.max_force = traction_mN * 100.0  # the same traction at a 100 mm lever
        self.space.add(self.robot, self.torso, self.head_shape, self.control, self._pivot, self._gear)

        self._hold_joint: pymunk.PivotJoint | None = None
        self._hold_anchor = (0.0, 0.0)
        self._unblock_pending = False
        self._prev_pushers = None
        self.captures = 0
        self.releases = 0
        self._chest_ir = self._head_near = self._head_far = None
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
        for b in (self.robot, self.control):
            b.position = (x_mm, y_mm)
            b.angle = heading_rad
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self.body.reset()
        self._release()
        self._prev_pushers = None
        self.space.reindex_shapes_for_body(self.robot)

    def place_ball(self, x_mm: float, y_mm: float, vx_mm_s: float = 0.0, vy_mm_s: float = 0.0) -> None:
        """Put the ball at (x, y) with a velocity (field frame).  Raises ``ValueError`` off the field."""
        if not all(math.isfinite(v) for v in (x_mm, y_mm, vx_mm_s, vy_mm_s)):
            raise ValueError(f"ball state must be finite, got {(x_mm, y_mm, vx_mm_s, vy_mm_s)!r}")
        if not self.field.geometry.inside(x_mm, y_mm, self.ball.radius_mm):
            raise ValueError(f"ball position ({x_mm!r}, {y_mm!r}) mm is not on the field")
        self._release()
        self.ball.body.position = (x_mm, y_mm)
        self.ball.body.velocity = (vx_mm_s, vy_mm_s)
        self.space.reindex_shapes_for_body(self.ball.body)

    # --- geometry helpers --------------------------------------------------------------------
    def _frame(self):
        """Cache this step's body-to-field transform (pymunk reads are not free)."""
        X, Y = self.robot.position
        a = self.robot.angle
        self._T = (X, Y, math.cos(a), math.sin(a), self.body.basis, self.body.height_mm)

    def _to_world(self, p_body):
        """A body-frame point (mm) in the field frame (x, y, z above the carpet)."""
        X, Y, c, s, (up, fwd, left), h = self._T
        px, py, pz = p_body
        hx = px * fwd[0] + py * fwd[1] + pz * fwd[2]
        hy = px * left[0] + py * left[1] + pz * left[2]
        return (X + c * hx - s * hy, Y + s * hx + c * hy, h + px * up[0] + py * up[1] + pz * up[2])

    def _dir_to_world(self, d_body):
        X, Y, c, s, (up, fwd, left), h = self._T
        px, py, pz = d_body
        hx = px * fwd[0] + py * fwd[1] + pz * fwd[2]
        hy = px * left[0] + py * left[1] + pz * left[2]
        return (c * hx - s * hy, s * hx + c * hy, px * up[0] + py * up[1] + pz * up[2])

    def _ball_in_robot_frame(self):
        bx, by = self.ball.body.position
        X, Y = self.robot.position
        c, s = math.cos(self.robot.angle), math.sin(self.robot.angle)
        dx, dy = bx - X, by - Y
        return c * dx + s * dy, -s * dx + c * dy

    # --- stepping ----------------------------------------------------------------------------
    def step(self, dt_s: float, servos) -> None:
        """One physics step: body model, pushers and capture, pymunk, rolling resistance.

        Raises ``ValueError`` when ``dt_s`` is not this world's physics dt.
        """
        if abs(dt_s - self.physics_dt_s) > DT_TOLERANCE_S:
            raise ValueError(f"step dt_s={dt_s!r} differs from the world's physics dt "
                             f"{self.physics_dt_s!r}")
        if self._unblock_pending:
            servos.unblock(_TILT1)
            self._unblock_pending = False
        q = servos.angle_rad
        if self.carpet is None:
            bs = self.body.step(q, dt_s)
        else:
            X, Y = self.robot.position
            bs = self.body.step(q, dt_s, self.carpet.mu_at(X, Y))
        # the stance legs' load and the pack's voltage set the servos' top speeds (next step)
        servos.set_load(self.body.joint_load_nm, self.battery.mv)
        c, s = math.cos(self.robot.angle), math.sin(self.robot.angle)
        vx, vy = bs.velocity_mm_s
        self.control.velocity = (c * vx - s * vy, s * vx + c * vy)
        self.control.angular_velocity = bs.yaw_rate_rad_s

        if bs.fallen:
            self._release(servos)
            self._prev_pushers = None
        else:
            self._frame()
            X, Y, _, _, _, _ = self._T
            bx, by = self.ball.body.position
            s_ = self.field.spec
            near_ball = self._hold_joint is not None or math.hypot(bx - X, by - Y) < _NEAR_MM
            near_wall = (abs(X) > s_.half_length_mm - _NEAR_MM or abs(Y) > s_.half_width_mm - _NEAR_MM
                         or abs(X) + abs(Y) > s_.half_length_mm + s_.half_width_mm
                         - s_.corner_leg_mm - _NEAR_MM)
            if near_ball or near_wall:
                self._contact_ball(q, dt_s, servos, near_ball)
            else:
                self._prev_pushers = None
        self.field.step(dt_s)
        self.battery.drain(dt_s)
        self._time_s += dt_s

    def _pushers(self, q):
        """World positions of the head capsule's ends and the two front feet (3-D, mm)."""
        pose = head_pose(float(q[_TILT1]), float(q[_TILT1 + 1]), float(q[_TILT1 + 2]))
        a = self._to_world(head_point(pose, shape.HEAD_CAPSULE_A_MM))
        b = self._to_world(head_point(pose, shape.HEAD_CAPSULE_B_MM))
        feet = self.body.last.feet_body_mm
        return a, b, self._to_world(feet[0]), self._to_world(feet[1]), pose

    def _contact_ball(self, q, dt_s: float, servos, near_ball: bool) -> None:
        ha, hb, f0, f1, pose = self._pushers(q)
        # the head's circle against the walls follows the head's horizontal position
        mid = head_point(pose, ((shape.HEAD_CAPSULE_A_MM[0] + shape.HEAD_CAPSULE_B_MM[0]) / 2, 0.0, 0.0))
        up, fwd, left = self.body.basis
        self.head_shape.unsafe_set_offset((mid[0] * fwd[0] + mid[1] * fwd[1] + mid[2] * fwd[2],
                                           mid[0] * left[0] + mid[1] * left[1] + mid[2] * left[2]))
        if not near_ball:
            self._prev_pushers = None
            return
        prev = self._prev_pushers
        self._prev_pushers = (ha, hb, f0, f1)
        r = self.ball.radius_mm
        bx, by = self.ball.body.position
        centre = (bx, by, r)

        t, qh = _closest_on_segment(ha, hb, centre)
        d_head = math.dist(qh, centre)
        reach = r + shape.HEAD_RADIUS_MM
        if self._hold_joint is not None:
            ax, ay = self.robot.local_to_world(self._hold_anchor)
            if (math.hypot(bx - ax, by - ay) > self.hold_params.release_mm
                    or d_head > reach + self.hold_params.lift_mm):
                self._release(servos)
        if prev is None:
            return
        if self._hold_joint is None and d_head < reach:
            n = ((centre[0] - qh[0]) / d_head, (centre[1] - qh[1]) / d_head, (centre[2] - qh[2]) / d_head)
            fx, fy = self._ball_in_robot_frame()
            gap = fx - r - shape.TORSO_FRONT_MM
            in_pocket = (shape.POCKET_GAP_MIN_MM <= gap <= shape.POCKET_GAP_MAX_MM
                         and abs(fy) <= shape.POCKET_HALF_WIDTH_MM)
            on_top = -n[2] >= math.cos(math.radians(shape.POCKET_TOP_CONE_DEG))
            if in_pocket and on_top:
                rvx, rvy = self.robot.velocity_at_world_point((bx, by))
                vbx, vby = self.ball.body.velocity
                in_pocket = math.hypot(vbx - rvx, vby - rvy) <= self.hold_params.capture_speed_mm_s
            if in_pocket and on_top:
                self._capture(servos, float(q[_TILT1]))
            elif on_top and self._pinches(n, gap, fy):
                self._pinch(n, reach - d_head, gap)
            else:
                pa, pb = prev[0], prev[1]
                qp = tuple(pa[i] + t * (pb[i] - pa[i]) for i in range(3))
                self._push(n, tuple((qh[i] - qp[i]) / dt_s for i in range(3)), reach - d_head)
        rf = r + shape.FRONT_FOOT_PUSH_RADIUS_MM
        for foot, foot_prev in ((f0, prev[2]), (f1, prev[3])):
            bx, by = self.ball.body.position
            d = math.dist(foot, (bx, by, r))
            if 0 < d < rf:
                n = ((bx - foot[0]) / d, (by - foot[1]) / d, (r - foot[2]) / d)
                self._push(n, tuple((foot[i] - foot_prev[i]) / dt_s for i in range(3)), rf - d)

    def _pinches(self, n, gap_mm: float, lateral_mm: float) -> bool:
        """The chin on the ball's top beyond its centre, the ball between the legs: a pinch."""
        c, s = math.cos(self.robot.angle), math.sin(self.robot.angle)
        toward_chest = n[0] * c + n[1] * s < 0.0
        return (toward_chest and shape.POCKET_GAP_MIN_MM <= gap_mm <= shape.PINCH_REACH_MM
                and abs(lateral_mm) <= shape.POCKET_HALF_WIDTH_MM)

    def _pinch(self, n, overlap_mm: float, gap_mm: float) -> None:
        """The chin drags the ball back towards the chest: moved by the overlap, no bounce.

        The ball is wedged between chin and floor, so it moves with the robot plus the chin's
        backward slide, not off it with restitution; it stops at the pocket's near edge.
        """
        nh = math.hypot(n[0], n[1])
        c, s = math.cos(self.robot.angle), math.sin(self.robot.angle)
        k = 1.0 / max(nh, 0.5)
        move = min(20.0, overlap_mm * k, max(0.0, gap_mm - shape.POCKET_GAP_MIN_MM))
        bx, by = self.ball.body.position
        self.ball.body.position = (bx - move * c, by - move * s)
        self.ball.body.velocity = self.robot.velocity_at_world_point((bx, by))

    def _push(self, n, v_pusher, overlap_mm: float) -> None:
        """Push the ball (a sphere on the floor) along the horizontal part of contact normal n."""
        nh = math.hypot(n[0], n[1])
        if nh < 1e-6:
            c, s = math.cos(self.robot.angle), math.sin(self.robot.angle)
            ux, uy = c, s  # straight down on the top, outside the pocket: it squirts forward
        else:
            ux, uy = n[0] / nh, n[1] / nh
        # a near-vertical normal wedges the ball out fast; cap the wedge gain
        k = 1.0 / max(nh, 0.5)
        vbx, vby = self.ball.body.velocity
        v_rel = (v_pusher[0] - vbx) * n[0] + (v_pusher[1] - vby) * n[1] + v_pusher[2] * n[2]
        if v_rel > 0:
            dv = (1.0 + self.ball.params.robot_restitution) * v_rel * k
            self.ball.body.velocity = (vbx + dv * ux, vby + dv * uy)
        move = min(20.0, overlap_mm * k)
        bx, by = self.ball.body.position
        self.ball.body.position = (bx + move * ux, by + move * uy)

    def _capture(self, servos, tilt1_rad: float) -> None:
        bx, by = self.ball.body.position
        self._hold_anchor = tuple(self.robot.world_to_local((bx, by)))
        j = pymunk.PivotJoint(self.robot, self.ball.body, self._hold_anchor, (0.0, 0.0))
        j.max_force = self.hold_params.force_n * 1000.0  # N -> kg*mm/s^2
        j.collide_bodies = True
        self.space.add(j)
        self._hold_joint = j
        self.ball.body.velocity = self.robot.velocity_at_world_point((bx, by))
        servos.block(_TILT1, lo_rad=tilt1_rad)
        self.captures += 1

    def _release(self, servos=None) -> None:
        if self._hold_joint is None:
            return
        self.space.remove(self._hold_joint)
        self._hold_joint = None
        self.releases += 1
        if servos is not None:
            servos.unblock(_TILT1)
        else:
            self._unblock_pending = True

    # --- sensing -----------------------------------------------------------------------------
    def ray_mm(self, origin_body, dir_body, max_mm: float) -> float | None:
        """Distance (mm) along a body-frame ray to the floor, the ball or a wall; None past max."""
        self._frame()
        o = self._to_world(origin_body)
        d = self._dir_to_world(dir_body)
        best = math.inf
        if d[2] < -1e-9:
            best = -o[2] / d[2]
        # ball sphere
        r = self.ball.radius_mm
        bx, by = self.ball.body.position
        lx, ly, lz = bx - o[0], by - o[1], r - o[2]
        tb = lx * d[0] + ly * d[1] + lz * d[2]
        disc = tb * tb - (lx * lx + ly * ly + lz * lz - r * r)
        if disc >= 0:
            t0 = tb - math.sqrt(disc)
            if 0 <= t0 < best:
                best = t0
        end = (o[0] + d[0] * max_mm, o[1] + d[1] * max_mm)
        if abs(d[0]) + abs(d[1]) > 1e-9:
            hit = self.space.segment_query_first((o[0], o[1]), end, 0.0, _WALLS_ONLY)
            if hit is not None:
                tw = hit.alpha * max_mm
                z = o[2] + d[2] * tw
                if 0 <= z <= self.field.wall_height_at(hit.shape) and tw < best:
                    best = tw
        return best if best <= max_mm else None

    def _ir(self, origin, direction, rng_range, noise_mm, noise_frac, rng):
        lo, hi = rng_range
        d = self.ray_mm(origin, direction, hi)
        if d is None:
            return None
        d = max(d, lo)
        d += rng.normal(0.0, noise_mm + noise_frac * d)
        return min(hi, max(lo, d))

    def sense(self, servos, rng: np.random.Generator) -> SensorFrame:
        """Accelerometer, paws and the IR sensors (sample-and-hold at their own rates)."""
        p = self.sensor_params
        bs = self.body.last
        if bs is None:
            self.body.step(servos.angle_rad, self.physics_dt_s)
            bs = self.body.last
        k = self._ticks
        self._ticks += 1
        if bs.fallen:
            self._chest_ir = self._head_near = self._head_far = None
        else:
            if k % p.chest_period_ticks == 0:
                cd = spec.CHEST_IR_DOWN_RAD
                self._chest_ir = self._ir((spec.CHEST_IR_X_MM, 0.0, shape.CHEST_IR_Z_MM),
                                          (math.cos(cd), 0.0, -math.sin(cd)), spec.CHEST_IR_RANGE_MM,
                                          p.chest_noise_mm, p.chest_noise_frac, rng)
            if k % p.head_period_ticks == 0:
                q = servos.angle_rad
                pose = head_pose(float(q[_TILT1]), float(q[_TILT1 + 1]), float(q[_TILT1 + 2]))
                cam = head_point(pose, (spec.CAMERA_FROM_TILT2_MM[0], 0.0, spec.CAMERA_FROM_TILT2_MM[1]))
                near = (k // p.head_period_ticks) % 2 == 0
                rr = spec.HEAD_NEAR_IR_RANGE_MM if near else spec.HEAD_FAR_IR_RANGE_MM
                val = self._ir(cam, pose[1][0], rr, p.head_noise_mm, p.head_noise_frac, rng)
                if near:
                    self._head_near = val
                else:
                    self._head_far = val
        ax, ay, az = bs.accel_m_s2
        noise = rng.normal(0.0, p.accel_noise_m_s2, 3).tolist()
        lim = spec.ACCEL_RANGE_M_S2
        accel = tuple(min(lim, max(-lim, v + e)) for v, e in zip((ax, ay, az), noise))
        return SensorFrame(chest_ir_mm=self._chest_ir, head_near_ir_mm=self._head_near,
                           head_far_ir_mm=self._head_far, accel_m_s2=accel, paws=bs.contacts,
                           battery_pct=self.battery.pct, battery_mv=self.battery.mv)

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
            "ball_held": self._hold_joint is not None,
            "captures": self.captures,
            "releases": self.releases,
            "contacts": sorted(contacts),
            "battery_pct": self.battery.pct,
        }

    @property
    def ball_held(self) -> bool:
        return self._hold_joint is not None

    def close(self) -> None:
        """Drop the pymunk space; idempotent."""
        if not self._closed:
            self._closed = True
            self._release()

    def __enter__(self) -> "FieldWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
