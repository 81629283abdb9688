"""The ball against the robot in 3-D: the head and the front feet push it, the chin pinches and holds it.

Per physics step, in the robot's frame: the head (a capsule moved by the true neck angles and
the body's attitude) and the front feet (spheres) are kinematic pushers against the ball's
sphere.  A pusher that overlaps the ball pushes it along the contact normal's horizontal part
with the pusher's own velocity (restitution ``BallParams.robot_restitution``) -- the descending
head knocks a ball that is ahead of the pocket forward.  When the head lands on the ball's top
(within ``POCKET_TOP_CONE_DEG``) while the ball sits in the pocket in front of the chest and
between the front legs, the ball is *held*: a force-limited pivot joint ties it to the robot (a
hard turn or a kick tears it loose) and the head-tilt servo is blocked at the contact angle (the
seed 000 capture sensor).  A chin that comes down on the ball's top beyond its centre, the ball
between the legs but short of the pocket, drags it back into the pocket: the pinch.  A ball that
reaches the chest first is bumped away by pymunk (the torso is a pymunk shape).

With ``journal`` on, :class:`BallContact` notes each contact as it begins (a
:class:`ContactEvent`: which part, where the ball was relative to chest and midline, the head's
angle and speed, the robot's speed) -- for tracing why trials fail; it changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from ers7 import spec
from ers7.validation import check_fields

from . import chipmunk as cp
from . import ers7_shape as shape
from .body import head_point
from .field import Ball
from .planar_body import BodyFrame, PlanarBody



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


#: The parts a :class:`ContactEvent` names.  ``chin_capture``/``chin_pinch``/``head_push``: the
#: head's first touch held, pinched or pushed the ball; ``foot``: a front foot pushed it;
#: ``chest``: the ball reached the chest face (pymunk bounces it).
CONTACT_PARTS = ("chin_capture", "chin_pinch", "head_push", "foot", "chest")


@dataclass(frozen=True)
class ContactEvent:
    """The ball's first touch of one robot part after a step without that touch (a trace record).

    ``gap_mm``: the ball's surface ahead of the chest face (0 = touching it), ``lateral_mm``: its
    centre left of the midline, both in the robot's horizontal frame; ``normal_z``: the upward
    part of the contact normal from the part to the ball's centre (-1 = pressed straight down on
    its top); ``tilt1_deg``/``tilt1_rate_deg_s``: the true neck tilt and its rate (negative =
    coming down); ``robot_speed_mm_s``: the body's forward speed; ``ball_speed_mm_s``: the ball's
    speed relative to the robot there.
    """

    time_s: float
    part: str
    gap_mm: float
    lateral_mm: float
    normal_z: float
    tilt1_deg: float
    tilt1_rate_deg_s: float
    robot_speed_mm_s: float
    ball_speed_mm_s: float

    def to_dict(self) -> dict:
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def _closest_on_segment(a, b, p):
    """Parameter t in [0, 1] and point on segment a-b closest to p (3-D tuples)."""
    ex, ey, ez = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    L2 = ex * ex + ey * ey + ez * ez
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey
                                               + (p[2] - a[2]) * ez) / L2))
    return t, (a[0] + t * ex, a[1] + t * ey, a[2] + t * ez)


def pusher_positions(frame: BodyFrame, head_pose, feet_body_mm):
    """Field positions (3-D, mm) of the head capsule's ends and the two front feet."""
    a = frame.to_world(head_point(head_pose, shape.HEAD_CAPSULE_A_MM))
    b = frame.to_world(head_point(head_pose, shape.HEAD_CAPSULE_B_MM))
    return a, b, frame.to_world(feet_body_mm[0]), frame.to_world(feet_body_mm[1])


class BallContact:
    """The ball against the robot's head and front feet, and the chin's hold on it (see the
    module docstring).  ``captures`` and ``releases`` count the holds made and lost; with
    ``journal`` on, ``events`` lists the :class:`ContactEvent` s (the world sets ``time_s``)."""

    def __init__(self, space: pymunk.Space, ball: Ball, robot: PlanarBody,
                 params: HoldParams = HoldParams(), journal: bool = False,
                 geometry: shape.ContactGeometry = shape.ContactGeometry()) -> None:
        self.params = params
        #: the chest face, pocket and pinch reach (``ers7_shape.ContactGeometry``)
        self.geometry = geometry
        self._space = space
        self._ball = ball
        self._robot = robot
        self._body = robot.body
        self._hold_joint: pymunk.PivotJoint | None = None
        self._hold_anchor = (0.0, 0.0)
        self._unblock_pending = False
        self._prev_pushers = None
        #: the ball's bounce off the head and feet (and, in pymunk, the chest): ``BallParams``'s
        self.robot_restitution = ball.params.robot_restitution
        self.captures = 0
        self.releases = 0
        self.journal = journal
        self.events: list[ContactEvent] = []
        self.time_s = 0.0
        self._touching: set[str] = set()
        self._prev_tilt1: float | None = None

    @property
    def held(self) -> bool:
        return self._hold_joint is not None

    def forget(self) -> None:
        """Drop the pushers' last positions: the next contact step has no velocities for them."""
        self._prev_pushers = None

    def free_tilt(self, servos) -> None:
        """Unblock the head tilt of a hold released without the servos at hand (by a placement)."""
        if self._unblock_pending:
            servos.unblock(spec.NECK_TILT1)
            self._unblock_pending = False

    def touch(self, pushers, tilt1_rad: float, dt_s: float, servos) -> None:
        """One physics step of the ball against the pushers (:func:`pusher_positions`): a held
        ball the head has left is released; a landing chin captures, pinches or pushes it; the
        front feet push it.  ``tilt1_rad``: the true head tilt, where a capture blocks it."""
        ha, hb, f0, f1 = pushers
        prev = self._prev_pushers
        self._prev_pushers = (ha, hb, f0, f1)
        r = self._ball.radius_mm
        bx, by = cp.position(self._ball.body)
        centre = (bx, by, r)

        t, qh = _closest_on_segment(ha, hb, centre)
        d_head = math.dist(qh, centre)
        reach = r + shape.HEAD_RADIUS_MM
        if self._hold_joint is not None:
            ax, ay = self._body.local_to_world(self._hold_anchor)
            if (math.hypot(bx - ax, by - ay) > self.params.release_mm
                    or d_head > reach + self.params.lift_mm):
                self.release(servos)
        if prev is None:
            self._prev_tilt1 = tilt1_rad
            return
        touching: set[str] = set()
        if self.journal:
            fx, fy = self._robot.to_robot_frame(bx, by)
            if (-r <= fx - r - self.geometry.torso_front_mm <= 0.5   # at the chest face, not beside the torso
                    and abs(fy) <= shape.TORSO_HALF_WIDTH_MM + 0.5 * r):
                touching.add("chest")
        if self._hold_joint is None and d_head < reach:
            n = ((centre[0] - qh[0]) / d_head, (centre[1] - qh[1]) / d_head, (centre[2] - qh[2]) / d_head)
            fx, fy = self._robot.to_robot_frame(*cp.position(self._ball.body))
            g = self.geometry
            gap = fx - r - g.torso_front_mm
            in_pocket = (g.pocket_gap_min_mm <= gap <= g.pocket_gap_max_mm
                         and abs(fy) <= g.pocket_half_width_mm)
            on_top = -n[2] >= math.cos(math.radians(shape.POCKET_TOP_CONE_DEG))
            if in_pocket and on_top:
                rvx, rvy = self._body.velocity_at_world_point((bx, by))
                vbx, vby = self._ball.body.velocity
                in_pocket = math.hypot(vbx - rvx, vby - rvy) <= self.params.capture_speed_mm_s
            pinches = not (in_pocket and on_top) and on_top and self._pinches(n, gap, fy)
            if self.journal:  # noted before the contact acts, so the record is of its start
                touching.add("head")
                if "head" not in self._touching:
                    part = "chin_capture" if in_pocket and on_top else "chin_pinch" if pinches else "head_push"
                    self._note(part, n[2], tilt1_rad, dt_s)
            if in_pocket and on_top:
                self._capture(servos, tilt1_rad)
            elif pinches:
                self._pinch(n, reach - d_head, gap)
            else:
                pa, pb = prev[0], prev[1]
                qp = tuple(pa[i] + t * (pb[i] - pa[i]) for i in range(3))
                self._push(n, tuple((qh[i] - qp[i]) / dt_s for i in range(3)), reach - d_head)
        rf = r + shape.FRONT_FOOT_PUSH_RADIUS_MM
        for foot, foot_prev in ((f0, prev[2]), (f1, prev[3])):
            bx, by = cp.position(self._ball.body)
            d = math.dist(foot, (bx, by, r))
            if 0 < d < rf:
                n = ((bx - foot[0]) / d, (by - foot[1]) / d, (r - foot[2]) / d)
                if self.journal:
                    touching.add("foot")
                    if "foot" not in self._touching:
                        self._note("foot", n[2], tilt1_rad, dt_s)
                self._push(n, tuple((foot[i] - foot_prev[i]) / dt_s for i in range(3)), rf - d)
        if self.journal:
            if "chest" in touching and "chest" not in self._touching:
                self._note("chest", 0.0, tilt1_rad, dt_s)
            self._touching = touching
        self._prev_tilt1 = tilt1_rad

    def _note(self, part: str, normal_z: float, tilt1_rad: float, dt_s: float) -> None:
        """Journal the start of a contact (see :class:`ContactEvent`)."""
        bx, by = self._ball.body.position
        fx, fy = self._robot.to_robot_frame(bx, by)
        c, s = math.cos(self._body.angle), math.sin(self._body.angle)
        vx, vy = self._body.velocity
        rvx, rvy = self._body.velocity_at_world_point((bx, by))
        vbx, vby = self._ball.body.velocity
        rate = 0.0 if self._prev_tilt1 is None else (tilt1_rad - self._prev_tilt1) / dt_s
        self.events.append(ContactEvent(
            self.time_s, part, fx - self._ball.radius_mm - self.geometry.torso_front_mm, fy, normal_z,
            math.degrees(tilt1_rad), math.degrees(rate), vx * c + vy * s,
            math.hypot(vbx - rvx, vby - rvy)))

    def _pinches(self, n, gap_mm: float, lateral_mm: float) -> bool:
        """The chin on the ball's top beyond its centre, the ball between the legs: a pinch."""
        c, s = math.cos(self._body.angle), math.sin(self._body.angle)
        toward_chest = n[0] * c + n[1] * s < 0.0
        g = self.geometry
        return (toward_chest and g.pocket_gap_min_mm <= gap_mm <= g.pinch_reach_mm
                and abs(lateral_mm) <= g.pocket_half_width_mm)

    def _pinch(self, n, overlap_mm: float, gap_mm: float) -> None:
        """The chin drags the ball back towards the chest: moved by the overlap, no bounce.

        The ball is wedged between chin and floor, so it moves with the robot plus the chin's
        backward slide, not off it with restitution; it stops at the pocket's near edge.
        """
        nh = math.hypot(n[0], n[1])
        c, s = math.cos(self._body.angle), math.sin(self._body.angle)
        k = 1.0 / max(nh, 0.5)
        move = min(20.0, overlap_mm * k, max(0.0, gap_mm - self.geometry.pocket_gap_min_mm))
        bx, by = self._ball.body.position
        self._ball.body.position = (bx - move * c, by - move * s)
        self._ball.body.velocity = self._body.velocity_at_world_point((bx, by))

    def _push(self, n, v_pusher, overlap_mm: float) -> None:
        """Push the ball (a sphere on the floor) along the horizontal part of contact normal n."""
        nh = math.hypot(n[0], n[1])
        if nh < 1e-6:
            c, s = math.cos(self._body.angle), math.sin(self._body.angle)
            ux, uy = c, s  # straight down on the top, outside the pocket: it squirts forward
        else:
            ux, uy = n[0] / nh, n[1] / nh
        # a near-vertical normal wedges the ball out fast; cap the wedge gain
        k = 1.0 / max(nh, 0.5)
        vbx, vby = self._ball.body.velocity
        v_rel = (v_pusher[0] - vbx) * n[0] + (v_pusher[1] - vby) * n[1] + v_pusher[2] * n[2]
        if v_rel > 0:
            dv = (1.0 + self.robot_restitution) * v_rel * k
            self._ball.body.velocity = (vbx + dv * ux, vby + dv * uy)
        move = min(20.0, overlap_mm * k)
        bx, by = self._ball.body.position
        self._ball.body.position = (bx + move * ux, by + move * uy)

    def _capture(self, servos, tilt1_rad: float) -> None:
        bx, by = self._ball.body.position
        self._hold_anchor = tuple(self._body.world_to_local((bx, by)))
        j = pymunk.PivotJoint(self._body, self._ball.body, self._hold_anchor, (0.0, 0.0))
        j.max_force = self.params.force_n * 1000.0  # N -> kg*mm/s^2
        j.collide_bodies = True
        self._space.add(j)
        self._hold_joint = j
        self._ball.body.velocity = self._body.velocity_at_world_point((bx, by))
        servos.block(spec.NECK_TILT1, lo_rad=tilt1_rad)
        self.captures += 1

    def release(self, servos=None) -> None:
        """Let a held ball go and free the head tilt (now, or at the next step without ``servos``)."""
        if self._hold_joint is None:
            return
        self._space.remove(self._hold_joint)
        self._hold_joint = None
        self.releases += 1
        if servos is not None:
            servos.unblock(spec.NECK_TILT1)
        else:
            self._unblock_pending = True
