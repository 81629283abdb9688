"""ERS-7 leg kinematics in the body frame (mm, rad; x forward, y left, z up, origin body centre).

The model is a planar two-link leg (upper leg, then the rUNSWift knee-to-pad vector) swung by the
rotator J1 in the leg's sagittal plane, with the abductor J2 tilting that plane outward about the
body x axis.  Modelling conventions (ours; the sources do not give one common convention):

* Front legs: positive rotator swings the foot forward (+x); positive knee folds the lower leg
  forward and up (the elbow points backward, as on the robot).  Hind legs are the mirror image
  in x: positive rotator swings the foot backward, positive knee folds the lower leg backward
  and up (the knee points forward).  This matches the mirrored Tekkotsu/rUNSWift J1 limits,
  front (-115, 130) and hind (-130, 115) degrees.
* The knee folds towards the side the pad vector leans to.  The other choice (folding away from
  it) keeps a front foot at least 94 mm from its shoulder, which would make rUNSWift's own walk
  stance (shoulders 100 mm up, feet lifted 20 mm) unreachable; this one allows 46 mm.
* Positive abductor moves the foot outward (away from the body's midline).
* At all-zero angles a leg hangs straight down, the pad offset forward (front) or backward
  (hind) by the pad vector's first component.

>>> import numpy as np
>>> feet = foot_positions_mm(np.zeros(12))
>>> [round(float(v), 1) for v in feet[0]]   # left front foot at zero angles
[93.3, 62.5, -141.0]
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import spec

#: Leg order as in :data:`ers7.spec.LEGS`; per leg: fore/aft sign, left/right sign, pad vector.
LEG_X_SIGN = np.array([1.0, 1.0, -1.0, -1.0])
LEG_Y_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
HIP_POSITIONS_MM = np.array([[spec.HIP_X_MM * sx, spec.HIP_Y_MM * sy, 0.0]
                             for sx, sy in zip(LEG_X_SIGN, LEG_Y_SIGN)])
PAD_VECTORS_MM = np.array([spec.FRONT_LOWER_LEG_MM, spec.FRONT_LOWER_LEG_MM,
                           spec.HIND_LOWER_LEG_MM, spec.HIND_LOWER_LEG_MM])


def leg_plane_foot_mm(rotator_rad, knee_rad, pad_forward_mm, pad_down_mm):
    """Foot (u, z) in a leg's sagittal plane, u along the leg's own 'forward' (mirrored for hind).

    Works elementwise on numpy arrays.
    """
    u_knee = spec.UPPER_LEG_MM * np.sin(rotator_rad)
    z_knee = -spec.UPPER_LEG_MM * np.cos(rotator_rad)
    th = rotator_rad + knee_rad
    u = u_knee + pad_forward_mm * np.cos(th) + pad_down_mm * np.sin(th)
    z = z_knee + pad_forward_mm * np.sin(th) - pad_down_mm * np.cos(th)
    return u, z


#: Per leg, as plain floats for :func:`foot_positions_list`: hip x, hip y, x sign, y sign, pad
#: forward, pad down.
_FK_LEGS = tuple((float(h[0]), float(h[1]), float(sx), float(sy), float(pv[0]), float(pv[1]))
                 for h, sx, sy, pv in zip(HIP_POSITIONS_MM, LEG_X_SIGN, LEG_Y_SIGN, PAD_VECTORS_MM))


def foot_positions_list(leg_angles_rad) -> list:
    """:func:`foot_positions_mm` as a list of four ``[x, y, z]`` lists of floats (mm).

    The physics step's fast path: plain float arithmetic, the same operations in the same order
    as the vectorised form, so the values are identical.  Raises ``ValueError`` when the input
    does not hold 12 finite angles.
    """
    q = np.asarray(leg_angles_rad, dtype=float)
    if q.shape != (12,):
        raise ValueError(f"expected 12 finite leg angles in rad, got {q!r}")
    v = q.tolist()
    if not all(map(math.isfinite, v)):
        raise ValueError(f"expected 12 finite leg angles in rad, got {q!r}")
    upper = spec.UPPER_LEG_MM
    sin, cos = math.sin, math.cos
    out = []
    for i, (hx, hy, sx, sy, pf, pd) in enumerate(_FK_LEGS):
        r, ab, k = v[3 * i], v[3 * i + 1], v[3 * i + 2]
        th = r + k
        ct, st = cos(th), sin(th)
        u = upper * sin(r) + pf * ct + pd * st
        z = -upper * cos(r) + pf * st - pd * ct
        out.append([hx + sx * u, hy + sy * (-z * sin(ab)), z * cos(ab)])
    return out


def foot_positions_mm(leg_angles_rad) -> np.ndarray:
    """Foot pad centres in the body frame for 12 leg angles in :data:`ers7.spec.JOINT_NAMES` order.

    Returns a (4, 3) array, legs in :data:`ers7.spec.LEGS` order.  Raises ``ValueError`` when the
    input does not hold 12 finite angles.
    """
    return np.array(foot_positions_list(leg_angles_rad))


def ground_plane(feet_mm: np.ndarray) -> tuple[float, float, float]:
    """Least-squares plane ``z = c + a*x + b*y`` through the feet; returns (c, a, b).

    Used by the empty-world model, where all four feet stand on flat ground.
    """
    A = np.column_stack([np.ones(len(feet_mm)), feet_mm[:, 0], feet_mm[:, 1]])
    (c, a, b), *_ = np.linalg.lstsq(A, feet_mm[:, 2], rcond=None)
    return float(c), float(a), float(b)


def plane_slopes(pts) -> tuple[float, float] | None:
    """Slopes (a, b) of the least-squares plane z = c + a x + b y through 3-D points (plain floats).

    The normal equations in centred coordinates -- the solution :func:`ground_plane` finds by
    SVD, without numpy on a few points.  None when the points are (nearly) in a line:
    det <= 1e-9 (sxx + syy)^2, so the test does not depend on the units.
    """
    n = len(pts)
    sx = sum(p[0] for p in pts) / n
    sy = sum(p[1] for p in pts) / n
    sz = sum(p[2] for p in pts) / n
    xx = xy = yy = xz = yz = 0.0
    for x, y, z in pts:
        dx, dy, dz = x - sx, y - sy, z - sz
        xx += dx * dx
        xy += dx * dy
        yy += dy * dy
        xz += dx * dz
        yz += dy * dz
    det = xx * yy - xy * xy
    if not det > 1e-9 * (xx + yy) ** 2:
        return None
    return (xz * yy - yz * xy) / det, (yz * xx - xz * xy) / det


def ground_axes(a: float, b: float) -> tuple[tuple[float, float, float], ...]:
    """(up, forward, left) unit vectors in the body frame for a ground plane with slopes a, b:
    up is the plane's normal, forward the body x axis with its part along up removed, left
    up x forward.  Plain floats: perception runs this on every 8 ms sample."""
    n = math.sqrt(a * a + b * b + 1.0)
    ux, uy, uz = -a / n, -b / n, 1.0 / n
    fx, fy, fz = 1.0 - ux * ux, -ux * uy, -ux * uz
    m = math.sqrt(fx * fx + fy * fy + fz * fz)
    fx, fy, fz = fx / m, fy / m, fz / m
    return (ux, uy, uz), (fx, fy, fz), (uy * fz - uz * fy, uz * fx - ux * fz, ux * fy - uy * fx)


def up_vector_in_body(a: float, b: float) -> np.ndarray:
    """Unit 'up' (the ground normal) in the body frame for a ground plane with slopes a, b."""
    n = np.array([-a, -b, 1.0])
    return n / math.sqrt(float(n @ n))


# --- inverse kinematics -----------------------------------------------------------------------
#
# The exact inverse of ``foot_positions_mm``.  Per leg: the abductor is the angle of the foot
# about the body x axis seen from the J1 axis; the rest is a planar two-link problem in the leg's
# sagittal plane, the second link being the (straight) knee-to-pad vector of length ``L`` at a
# fixed angle ``gamma`` = atan2(pad_forward, pad_down) from the shin, so the lower link points at
# ``phi = knee + gamma`` from the upper leg.  We take the branch ``phi >= 0`` (knee >= -gamma,
# the lower leg folded the way positive knee folds it), which covers the whole workspace; the
# other branch (knee in [-25 deg, -gamma], at full extension) is used only when the folded one
# would need a rotator beyond its limits.

_TWO_PI = 2.0 * math.pi


class _LegIK:
    """Constants of one leg's IK, precomputed so a solve is plain float arithmetic (no numpy)."""

    __slots__ = ("hip_x", "hip_y", "sx", "sy", "upper", "lower", "gamma", "d_max", "d_min",
                 "r_lo", "r_hi", "ab_lo", "ab_hi", "k_lo", "k_hi", "ul2", "two_ul")

    def __init__(self, leg: int) -> None:
        base = 3 * leg
        self.hip_x = float(HIP_POSITIONS_MM[leg, 0])
        self.hip_y = float(HIP_POSITIONS_MM[leg, 1])
        self.sx = float(LEG_X_SIGN[leg])
        self.sy = float(LEG_Y_SIGN[leg])
        a, b = (float(v) for v in PAD_VECTORS_MM[leg])
        self.upper = spec.UPPER_LEG_MM
        self.lower = math.hypot(a, b)
        self.gamma = math.atan2(a, b)
        self.r_lo, self.r_hi = spec.JOINT_MIN_RAD[base], spec.JOINT_MAX_RAD[base]
        self.ab_lo, self.ab_hi = spec.JOINT_MIN_RAD[base + 1], spec.JOINT_MAX_RAD[base + 1]
        self.k_lo, self.k_hi = spec.JOINT_MIN_RAD[base + 2], spec.JOINT_MAX_RAD[base + 2]
        self.ul2 = self.upper ** 2 + self.lower ** 2
        self.two_ul = 2.0 * self.upper * self.lower
        # Hip-to-foot distance spans [d(knee_max), d(-gamma)] on our branch: d^2 = U^2 + L^2 +
        # 2UL cos(gamma + knee).
        self.d_max = self.upper + self.lower
        k_fold = min(self.k_hi, math.pi - self.gamma)
        self.d_min = math.sqrt(self.ul2 + self.two_ul * math.cos(self.gamma + k_fold))

    def solve(self, x: float, y: float, z: float) -> tuple[float, float, float, bool]:
        """Joint angles (rotator, abductor, knee) in rad for a foot target in the body frame (mm).

        Returns ``clamped=True`` when the target lay outside the workspace or the joint limits and
        the angles reach the nearest point we could find instead (never NaN for finite input).
        """
        clamped = False
        u = self.sx * (x - self.hip_x)          # along the leg's own 'forward'
        w = self.sy * (y - self.hip_y)          # outward from the J1 axis
        ab = math.atan2(w, -z)                  # FK: w = rho sin(ab), z = -rho cos(ab)
        if ab < self.ab_lo or ab > self.ab_hi:
            # The same plane with the foot above the J1 axis (rotator beyond 90 degrees).
            alt = ab - math.pi if ab > 0.0 else ab + math.pi
            if self.ab_lo <= alt <= self.ab_hi:
                ab = alt
            else:
                # Out of the abductor's range: the limit whose plane passes nearer the target.
                off_lo = abs(w * math.cos(self.ab_lo) + z * math.sin(self.ab_lo))
                off_hi = abs(w * math.cos(self.ab_hi) + z * math.sin(self.ab_hi))
                ab = self.ab_lo if off_lo <= off_hi else self.ab_hi
                clamped = True
        # In-plane depth below the J1 axis: the target projected onto the leg plane.
        depth = w * math.sin(ab) - z * math.cos(ab)
        d = math.hypot(u, depth)
        if d > self.d_max or d < self.d_min:
            if d < 1e-9:  # on the J1 axis: no direction, so reach straight down
                u, depth, d = 0.0, 1.0, 1.0
            scale = (self.d_max if d > self.d_max else self.d_min) / d
            u, depth, d = u * scale, depth * scale, d * scale
            clamped = True
        c = (d * d - self.ul2) / self.two_ul
        c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)  # rounding at the workspace edge
        fold = math.acos(c)
        beta = math.atan2(u, depth)              # target direction from straight down
        # Knee branches: folded (knee = fold - gamma, the usual one) first, then extended.
        for phi in (fold, -fold):
            knee = phi - self.gamma
            if knee > self.k_hi or knee < self.k_lo:
                continue
            rot = self._rotator(beta, phi)
            if self.r_lo <= rot <= self.r_hi:
                return rot, ab, knee, clamped
        phi = fold
        knee = phi - self.gamma
        if knee > self.k_hi:
            knee, phi = self.k_hi, self.gamma + self.k_hi
        rot = self._rotator(beta, phi)
        rot = self.r_lo if rot < self.r_lo else (self.r_hi if rot > self.r_hi else rot)
        return rot, ab, knee, True

    def _rotator(self, beta: float, phi: float) -> float:
        """Rotator angle putting the foot at direction ``beta`` for relative link angle ``phi``."""
        rot = beta - math.atan2(self.lower * math.sin(phi), self.upper + self.lower * math.cos(phi))
        if rot > math.pi:
            rot -= _TWO_PI
        elif rot < -math.pi:
            rot += _TWO_PI
        return rot


_LEG_IK = tuple(_LegIK(i) for i in range(4))


def leg_ik_one(leg: int | str, foot_mm) -> tuple[tuple[float, float, float], bool]:
    """Inverse kinematics of one leg: ((rotator, abductor, knee) rad, clamped) for a foot target.

    ``leg`` is an index or name from :data:`ers7.spec.LEGS`; ``foot_mm`` is the pad centre
    (x, y, z) in the body frame, mm.  An unreachable target (or one needing angles outside the
    :mod:`ers7.spec` limits) is clamped to the workspace and reported with ``clamped=True``.
    Raises ``ValueError`` for an unknown leg or a non-finite / wrongly shaped target.

    >>> angles, clamped = leg_ik_one("lf", (145.54, 80.66, -89.61))
    >>> [round(a, 2) for a in angles], clamped
    ([0.1, 0.2, 0.8], False)
    """
    if isinstance(leg, str):
        if leg not in spec.LEGS:
            raise ValueError(f"unknown leg {leg!r}; valid legs: {', '.join(spec.LEGS)}")
        leg = spec.LEGS.index(leg)
    if not (isinstance(leg, int) and 0 <= leg < 4):
        raise ValueError(f"leg index must be 0..3, got {leg!r}")
    p = np.asarray(foot_mm, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"expected a finite (x, y, z) foot target in mm, got {foot_mm!r}")
    rot, ab, knee, clamped = _LEG_IK[leg].solve(float(p[0]), float(p[1]), float(p[2]))
    return (rot, ab, knee), clamped


def leg_ik_into(targets_mm, out: list) -> int:
    """Fast path of :func:`leg_ik` for the 8 ms motion loop: plain floats, no validation.

    ``targets_mm`` is a flat sequence of 12 floats (x, y, z per leg, :data:`ers7.spec.LEGS`
    order); writes 12 angles into ``out[0:12]`` and returns how many legs were clamped.  The
    caller guarantees finite input (the gait engine builds its targets from validated values).
    """
    n = 0
    for i, ik in enumerate(_LEG_IK):
        j = 3 * i
        r, a, k, c = ik.solve(targets_mm[j], targets_mm[j + 1], targets_mm[j + 2])
        out[j] = r
        out[j + 1] = a
        out[j + 2] = k
        n += c
    return n


def leg_ik(foot_targets_mm) -> tuple[np.ndarray, int]:
    """Inverse of :func:`foot_positions_mm`: 12 leg angles (rad, JOINT_NAMES order) and a count.

    ``foot_targets_mm`` is a (4, 3) array of pad centres in the body frame (legs in
    :data:`ers7.spec.LEGS` order).  Inside the workspace ``foot_positions_mm(leg_ik(p)[0]) == p``;
    a target out of reach or beyond a joint limit is clamped (angles stay inside the
    :mod:`ers7.spec` limits) and counted in the returned number of clamped legs.  Never NaN.
    Raises ``ValueError`` when the input is not 4x3 finite numbers.

    >>> import numpy as np
    >>> q, n = leg_ik(foot_positions_mm(np.tile([0.3, 0.2, 0.9], 4)))
    >>> bool(np.allclose(q, np.tile([0.3, 0.2, 0.9], 4))), n
    (True, 0)
    """
    p = np.asarray(foot_targets_mm, dtype=float)
    if p.shape != (4, 3) or not np.all(np.isfinite(p)):
        raise ValueError(f"expected a (4, 3) array of finite foot targets in mm, got {foot_targets_mm!r}")
    out = [0.0] * 12
    n = leg_ik_into(p.ravel().tolist(), out)
    return np.array(out), n


# --- head kinematics (shared: the simulator moves the head, the runtime points its camera) ---

def head_pose(tilt1_rad: float, pan_rad: float, tilt2_rad: float):
    """Head frame in the body frame: (origin_mm, (x_axis, y_axis, z_axis)) as 3-tuples.

    Origin on the tilt2 (nod) axis; x along the camera axis.  Conventions (ours, matching the
    joint limits): tilt1 negative lowers the neck forward and down about the body's y axis at
    ``spec.NECK_TILT1_AXIS_MM``; pan turns about the neck's own axis (coincident with tilt1);
    the neck is ``spec.NECK_LENGTH_MM`` long, straight up at zero tilt; tilt2 positive raises
    the nose.

    >>> o, (x, y, z) = head_pose(0.0, 0.0, 0.0)
    >>> [round(v, 1) for v in o], [round(v, 3) for v in x]
    ([67.5, 0.0, 99.5], [1.0, 0.0, 0.0])
    """
    # A = Ry_nosedown(-tilt1) * Rz(pan);  head = A * Ry_nosedown(-tilt2)
    c1, s1 = math.cos(-tilt1_rad), math.sin(-tilt1_rad)
    cp, sp = math.cos(pan_rad), math.sin(pan_rad)
    c2, s2 = math.cos(-tilt2_rad), math.sin(-tilt2_rad)
    # Ry_nd(t) = [[c,0,s],[0,1,0],[-s,0,c]]; Rz(p) = [[cp,-sp,0],[sp,cp,0],[0,0,1]]
    A = ((c1 * cp, -c1 * sp, s1), (sp, cp, 0.0), (-s1 * cp, s1 * sp, c1))
    # columns of Ry_nd(t2): x=(c2,0,-s2), y=(0,1,0), z=(s2,0,c2)
    def col(v):
        return (A[0][0] * v[0] + A[0][1] * v[1] + A[0][2] * v[2],
                A[1][0] * v[0] + A[1][1] * v[1] + A[1][2] * v[2],
                A[2][0] * v[0] + A[2][1] * v[1] + A[2][2] * v[2])
    x_ax = col((c2, 0.0, -s2))
    y_ax = col((0.0, 1.0, 0.0))
    z_ax = col((s2, 0.0, c2))
    L = spec.NECK_LENGTH_MM
    t1x, t1y, t1z = spec.NECK_TILT1_AXIS_MM
    o = (t1x + A[0][2] * L, t1y + A[1][2] * L, t1z + A[2][2] * L)
    return o, (x_ax, y_ax, z_ax)


def head_point(pose, p_head) -> tuple[float, float, float]:
    """A head-frame point (mm) in the body frame, given :func:`head_pose`'s result."""
    o, (x, y, z) = pose
    return (o[0] + x[0] * p_head[0] + y[0] * p_head[1] + z[0] * p_head[2],
            o[1] + x[1] * p_head[0] + y[1] * p_head[1] + z[1] * p_head[2],
            o[2] + x[2] * p_head[0] + y[2] * p_head[1] + z[2] * p_head[2])
