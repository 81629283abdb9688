"""The camera's field pose and image motion: :func:`fieldsim.camera_pose.camera_pose_in_field`
and :func:`fieldsim.camera_pose.blur_from_poses` as one call each, their one source.

Both are some hundred float operations (the head's kinematics, the body's attitude and heading,
two poses' relative motion), run twice a camera frame.  Compiled by numba, or plain Python under
``ERS7_COMPILED=0``, with the same bits (the head's kinematics are
:func:`ers7.kinematics_kernel.head_pose`, the C library's ``sin``/``cos``, no fastmath).  Every
input is read once into a local ``float`` (numba types it the same; as Python, later arithmetic
is on Python floats, not numpy scalars, which is ~3x faster and returns Python floats).
``tests/fieldsim/test_camera_pose_kernel.py`` holds both to the plain-float functions' recorded
digest.
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import kinematics_kernel as kk
from ers7 import spec
from ers7.compiled import jit, warm_once

#: :data:`CONSTANTS`' layout: the neck's length, the tilt1 axis (x, y, z), the camera's offset
#: from tilt2 (forward, up), in mm
NECK, AXIS, CAMERA = 0, 1, 4
CONSTANTS = np.concatenate([[spec.NECK_LENGTH_MM], np.asarray(spec.NECK_TILT1_AXIS_MM, float),
                            np.asarray(spec.CAMERA_FROM_TILT2_MM, float)])


@jit
def pose_in_field(robot_x, robot_y, heading, up, fwd, left, height, tilt1, pan, tilt2, cst, p_out, r_out):
    """``camera_pose_in_field`` into ``p_out`` (3) and ``r_out`` (3 x 3): the robot at
    (``robot_x``, ``robot_y``) mm facing ``heading`` rad, its body attitude (``up``, ``fwd``,
    ``left``, body-frame unit vectors) and ``height`` mm, the head angles (rad)."""
    o, x, y, z = kk.head_pose(tilt1, pan, tilt2, float(cst[NECK]), float(cst[AXIS]), float(cst[AXIS + 1]),
                              float(cst[AXIS + 2]))
    cf, cz = float(cst[CAMERA]), float(cst[CAMERA + 1])
    # head_point(pose, (forward, 0, up)): the origin plus the axes' multiples, left to right
    cam0 = o[0] + x[0] * cf + y[0] * 0.0 + z[0] * cz
    cam1 = o[1] + x[1] * cf + y[1] * 0.0 + z[1] * cz
    cam2 = o[2] + x[2] * cf + y[2] * 0.0 + z[2] * cz
    c, s = math.cos(heading), math.sin(heading)
    f0, f1, f2 = float(fwd[0]), float(fwd[1]), float(fwd[2])
    l0, l1, l2 = float(left[0]), float(left[1]), float(left[2])
    # H M, M = rows (fwd, left, up): body -> robot ground frame; H turns by the heading
    hm = ((c * f0 - s * l0, c * f1 - s * l1, c * f2 - s * l2),
          (s * f0 + c * l0, s * f1 + c * l1, s * f2 + c * l2),
          (float(up[0]), float(up[1]), float(up[2])))
    for i in range(3):
        r = hm[i]
        p_out[i] = r[0] * cam0 + r[1] * cam1 + r[2] * cam2
        r_out[i, 0] = r[0] * x[0] + r[1] * x[1] + r[2] * x[2]
        r_out[i, 1] = r[0] * y[0] + r[1] * y[1] + r[2] * y[2]
        r_out[i, 2] = r[0] * z[0] + r[1] * z[1] + r[2] * z[2]
    p_out[0] += robot_x
    p_out[1] += robot_y
    p_out[2] += height


@jit(ieee_division=True)
def image_motion(cur_p, cur_r, prev_p, prev_r, fx, fy, k):
    """``blur_from_poses`` for two poses (positions, rotations) and ``k`` = exposure / dt:
    (du, dv) px."""
    # a point 1 m along the current optical axis, seen from the earlier pose
    d0 = (float(cur_p[0]) + 1000.0 * float(cur_r[0, 0])) - float(prev_p[0])
    d1 = (float(cur_p[1]) + 1000.0 * float(cur_r[1, 0])) - float(prev_p[1])
    d2 = (float(cur_p[2]) + 1000.0 * float(cur_r[2, 0])) - float(prev_p[2])
    l0 = (float(prev_r[0, 0]) * d0 + float(prev_r[1, 0]) * d1) + float(prev_r[2, 0]) * d2
    l1 = (float(prev_r[0, 1]) * d0 + float(prev_r[1, 1]) * d1) + float(prev_r[2, 1]) * d2
    l2 = (float(prev_r[0, 2]) * d0 + float(prev_r[1, 2]) * d1) + float(prev_r[2, 2]) * d2
    if l0 <= 1.0:
        return 0.0, 0.0
    u_prev = -fx * l1 / l0  # l0 > 1: no division by zero, so plain Python needs no IEEE rule
    v_prev = -fy * l2 / l0
    return -u_prev * k, -v_prev * k


@warm_once(pose_in_field, image_motion)
def warm() -> dict:
    """Compile (or load) the kernels with the camera's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call (see :func:`fieldsim.body_kernel.warm`)."""
    p, r = np.zeros(3), np.eye(3)
    unit = (1.0, 0.0, 0.0)
    pose_in_field(0.0, 0.0, 0.0, unit, unit, unit, 100.0, 0.0, 0.0, 0.0, CONSTANTS, p, r)
    image_motion(p, r, p, r, 1.0, 1.0, 1.0)
