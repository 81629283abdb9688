"""The camera pose's plain-float part: :meth:`vision.geometry.CameraPose.from_joints` up to its
two matrix products, and the ground under the feet (:class:`vision.geometry.GroundFeet`).

Once a camera frame, the onboard camera pose runs the head's kinematics and the body's attitude
from the feet (the legs' forward kinematics when no ground estimate is given, the least-squares
plane and its axes, the height over the feet that touch the carpet) -- some 200 float
operations, one call, compiled unless ``ERS7_COMPILED=0``, when the same function runs as
Python with the same bits: the same operations in the same order, the C library's
``sin``/``cos``/``sqrt``, and the kinematics (:mod:`ers7.kinematics_kernel`) the body model and
the odometry share.  The two products that compose the pose (``M @ p`` and ``M @ R``) stay
numpy's, in :meth:`~vision.geometry.CameraPose.from_joints`, whose operands' layout is part of
the pose's bits.  ``tests/test_scalar_models.py`` pins the digest of poses over random joints.
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import kinematics_kernel as kk
from ers7 import spec
from ers7.compiled import jit, warm_once

#: :func:`constants`' layout after the legs' (:func:`ers7.kinematics_kernel.constants`): the
#: neck's length, the tilt1 axis (x, y, z), the camera's offset from tilt2 (forward, up), the
#: foot pad's radius, in mm
NECK, AXIS, CAMERA, PAD_RADIUS = 26, 27, 30, 32


def constants() -> np.ndarray:
    """The geometry the kernel reads, passed in at run time (never frozen into cached code)."""
    return np.concatenate([kk.constants(), [spec.NECK_LENGTH_MM], np.asarray(spec.NECK_TILT1_AXIS_MM, float),
                           np.asarray(spec.CAMERA_FROM_TILT2_MM, float), [spec.FOOT_DIAMETER_MM / 2]])


#: a tuple: plain Python indexes it ~3x faster than an array, and numba as fast
CONSTANTS = tuple(constants().tolist())
_ALL_FEET = (0, 1, 2, 3)


@jit
def camera_pose_parts(q, cst, feet, from_legs, touching, n_touching, slopes_given, a, b, p_body, r_rows, m_rows):
    """The pose's parts from 15 joint angles ``q``: the camera's position in the body frame into
    ``p_body`` (3), its axes (the head's x, y, z) as the rows of ``r_rows`` (3 x 3), the body's
    attitude rows (forward, left, up) into ``m_rows`` (3 x 3); returns (ok, height mm).
    ``from_legs``: the feet are the legs' forward kinematics of ``q`` (written into ``feet``,
    4 x 3), else ``feet`` are the ground points given, and the height is over the floor under
    ``touching[:n_touching]`` (all four when 0): the feet are pad centres, a pad radius above it.  The ground plane's slopes are the least squares
    through the feet, or (``slopes_given``) ``a``, ``b``.  Not ok when the feet lie in a line (no
    unique plane: the caller then gives numpy's minimum-norm slopes) or an angle is not finite."""
    for i in range(15):
        if not math.isfinite(q[i]):
            return False, 0.0
    if from_legs:
        kk.feet_into(q, cst, feet)
    if not slopes_given:
        ok, a, b = kk.plane_slopes(feet, _ALL_FEET, 4, cst[kk.TWO])
        if not ok:
            return False, 0.0
    (ux, uy, uz), (fx, fy, fz), (lx, ly, lz) = kk.ground_axes(a, b)
    height = 0.0
    n = n_touching if n_touching > 0 else 4
    for j in range(n):
        i = touching[j] if n_touching > 0 else j
        h = -((feet[i, 0] * ux + feet[i, 1] * uy) + feet[i, 2] * uz)
        if j == 0 or h > height:  # Python's max: the first of equals
            height = h
    m_rows[0, 0], m_rows[0, 1], m_rows[0, 2] = fx, fy, fz
    m_rows[1, 0], m_rows[1, 1], m_rows[1, 2] = lx, ly, lz
    m_rows[2, 0], m_rows[2, 1], m_rows[2, 2] = ux, uy, uz
    # the head's axes, as rows
    o, x, y, z = kk.head_pose(q[12], q[13], q[14], cst[NECK], cst[AXIS], cst[AXIS + 1], cst[AXIS + 2])
    for j in range(3):
        r_rows[0, j], r_rows[1, j], r_rows[2, j] = x[j], y[j], z[j]
    o0, o1, o2 = o
    cam_f, cam_z = cst[CAMERA], cst[CAMERA + 1]
    p_body[0] = o0 + r_rows[0, 0] * cam_f + r_rows[2, 0] * cam_z
    p_body[1] = o1 + r_rows[0, 1] * cam_f + r_rows[2, 1] * cam_z
    p_body[2] = o2 + r_rows[0, 2] * cam_f + r_rows[2, 2] * cam_z
    return True, height + cst[PAD_RADIUS]


@jit
def hold_ground(feet_mm, paws, ground, held):
    """:class:`vision.geometry.GroundFeet`'s update of its ground points ``ground`` (4, 3) mm in
    place from the legs' forward kinematics ``feet_mm`` (4, 3) and four paw booleans: each foot
    whose paw is down is on the carpet there now, a lifted one stays where it last touched down;
    every foot is taken as it is until the points are ``held``."""
    for i in range(4):
        if paws[i] or not held:
            ground[i] = feet_mm[i]


@warm_once(camera_pose_parts, hold_ground)
def warm() -> dict:
    """Compile (or load) the kernel with perception's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call (see :func:`fieldsim.body_kernel.warm`)."""
    for from_legs in (True, False):
        camera_pose_parts((0.0,) * 15, CONSTANTS, np.ones((4, 3)), from_legs, np.zeros(4, np.int64), 0, from_legs,
                          0.0, 0.0, np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3)))
    hold_ground(np.zeros((4, 3)), (True, False, True, False), np.zeros((4, 3)), False)
