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

The plain-float functions here (:func:`foot_positions_list`, :func:`plane_slopes`,
:func:`ground_axes`, the IK, :func:`head_pose`) are checking wrappers of
:mod:`ers7.kinematics_kernel`, the one source of their arithmetic, which the kernels of the body
model, the odometry, the gait and the camera poses call directly.

>>> import numpy as np
>>> feet = foot_positions_mm(np.zeros(12))
>>> [round(float(v), 1) for v in feet[0]]   # left front foot at zero angles
[93.3, 62.5, -141.0]
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import kinematics_kernel as _kk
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


#: Per leg, as plain floats: hip x, hip y, x sign, y sign, pad forward, pad down
_FK_LEGS = _kk.FK_LEGS
_FK_CONSTANTS = _kk.vector(_kk.constants())
_INDICES = _kk.indices(4)  # plane_slopes' rows: all of up to four points


def foot_positions_list(leg_angles_rad) -> list:
    """:func:`foot_positions_mm` as a list of four ``[x, y, z]`` lists of floats (mm).

    :func:`ers7.kinematics_kernel.feet_into`: the same operations in the same order as the
    vectorised :func:`leg_plane_foot_mm`, so the values are identical.  Raises ``ValueError``
    when the input does not hold 12 finite angles.
    """
    q = np.ascontiguousarray(leg_angles_rad, dtype=np.float64)
    feet = _kk.scratch(4, 3)
    if q.shape != (12,) or not _kk.feet_into(q, _FK_CONSTANTS, feet):
        raise ValueError(f"expected 12 finite leg angles in rad, got {q!r}")
    return _kk.as_lists(feet)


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
    SVD, without numpy's solver on a few points (:func:`ers7.kinematics_kernel.plane_slopes`).
    None when the points are (nearly) in a line: det <= 1e-9 (sxx + syy)^2, so the test does not
    depend on the units.
    """
    p = _kk.rows(pts)
    n = len(p)
    ok, a, b = _kk.plane_slopes(p, _INDICES[:n] if n <= 4 else _kk.indices(n), n, 2.0)
    return (a, b) if ok else None


def ground_axes(a: float, b: float) -> tuple[tuple[float, float, float], ...]:
    """(up, forward, left) unit vectors in the body frame for a ground plane with slopes a, b:
    up is the plane's normal, forward the body x axis with its part along up removed, left
    up x forward (:func:`ers7.kinematics_kernel.ground_axes`).  Plain floats: perception runs
    this on every 8 ms sample."""
    return _kk.ground_axes(a, b)


def up_vector_in_body(a: float, b: float) -> np.ndarray:
    """Unit 'up' (the ground normal) in the body frame for a ground plane with slopes a, b."""
    n = np.array([-a, -b, 1.0])
    return n / math.sqrt(float(n @ n))


# --- inverse kinematics -----------------------------------------------------------------------
#
# The exact inverse of ``foot_positions_mm`` (:func:`ers7.kinematics_kernel.leg_ik`, whose
# docstring gives the method).  Per leg: the abductor is the angle of the foot about the body x
# axis seen from the J1 axis; the rest is a planar two-link problem in the leg's sagittal plane,
# the second link being the (straight) knee-to-pad vector of length ``L`` at a fixed angle
# ``gamma`` = atan2(pad_forward, pad_down) from the shin, so the lower link points at ``phi = knee
# + gamma`` from the upper leg.  We take the branch ``phi >= 0`` (knee >= -gamma, the lower leg
# folded the way positive knee folds it), which covers the whole workspace; the other branch
# (knee in [-25 deg, -gamma], at full extension) is used only when the folded one would need a
# rotator beyond its limits.

_TWO_PI = _kk.TWO_PI
_IK = _kk.ik_constants()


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
    rot, ab, knee, clamped = _kk.leg_ik(leg, float(p[0]), float(p[1]), float(p[2]), _IK, _TWO_PI)
    return (rot, ab, knee), bool(clamped)


def leg_ik_into(targets_mm, out: list) -> int:
    """:func:`leg_ik` without validation: :func:`ers7.kinematics_kernel.leg_ik_into`.

    ``targets_mm`` is a flat sequence of 12 floats (x, y, z per leg, :data:`ers7.spec.LEGS`
    order); writes 12 angles into ``out[0:12]`` and returns how many legs were clamped.  The
    caller guarantees finite input (the gait engine builds its targets from validated values).
    """
    angles = np.empty(12)
    n = _kk.leg_ik_into(np.ascontiguousarray(targets_mm, dtype=np.float64), angles, _IK, _TWO_PI)
    out[0:12] = angles.tolist()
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
    o, x_ax, y_ax, z_ax = _kk.head_pose(tilt1_rad, pan_rad, tilt2_rad, spec.NECK_LENGTH_MM, *_TILT1_AXIS_MM)
    return o, (x_ax, y_ax, z_ax)


_TILT1_AXIS_MM = tuple(float(v) for v in spec.NECK_TILT1_AXIS_MM)


def head_point(pose, p_head) -> tuple[float, float, float]:
    """A head-frame point (mm) in the body frame, given :func:`head_pose`'s result."""
    o, (x, y, z) = pose
    return (o[0] + x[0] * p_head[0] + y[0] * p_head[1] + z[0] * p_head[2],
            o[1] + x[1] * p_head[0] + y[1] * p_head[1] + z[1] * p_head[2],
            o[2] + x[2] * p_head[0] + y[2] * p_head[1] + z[2] * p_head[2])
