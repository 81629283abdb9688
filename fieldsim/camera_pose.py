"""Where the head camera is: its pose in the field frame, and how far the image moves between two.

The pose composes the robot's field pose (pymunk), its body attitude and height (the body model)
and the *measured* head angles, so the camera and the runtime agree on where it looks.
:func:`blur_from_poses` turns two poses a time apart into the image motion over an exposure,
which the renderer smears the frame along.

>>> import numpy as np
>>> up, fwd, left = np.eye(3)[2], np.eye(3)[0], np.eye(3)[1]
>>> pose = camera_pose_in_field((0.0, 0.0), 0.0, (up, fwd, left), 100.0, (0.0, 0.0, 0.0))
>>> pose.position_mm.shape, pose.rotation.shape
((3,), (3, 3))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7 import compiled as _compiled
from ers7 import spec

from . import chipmunk as cp
from .body import head_point, head_pose

#: compute poses and image motion in :mod:`fieldsim.camera_pose_kernel` (the same arithmetic)
#: unless ``ERS7_COMPILED=0``; the tests set it to compare the two
POSE_COMPILED: bool = _compiled.ENABLED
_KERNEL = None


def _kernel():
    """:mod:`fieldsim.camera_pose_kernel`, imported and warmed on first use (it imports numba)."""
    global _KERNEL
    if _KERNEL is None:
        from . import camera_pose_kernel  # noqa: PLC0415 -- numba only where the kernel runs

        camera_pose_kernel.warm()
        _KERNEL = camera_pose_kernel
    return _KERNEL


def warm_kernel() -> dict:
    """Load (or compile) the kernel now; its first call's ``{"first_call_s", "cached"}``."""
    return _kernel().warm()


@dataclass(frozen=True)
class CameraPoseField:
    """The camera in the field frame: position (mm) and rotation (columns = camera x, y, z)."""

    position_mm: np.ndarray
    rotation: np.ndarray


def camera_pose_in_field(robot_xy_mm, heading_rad: float, basis, height_mm: float,
                         head_rad) -> CameraPoseField:
    """Compose the camera's field pose from the robot's field pose, its body attitude (the body
    model's ``basis`` = up, forward, left in the body frame, and height) and the head angles
    (tilt1, pan, tilt2 -- the *measured* ones, so camera and runtime agree)."""
    if POSE_COMPILED:  # the same arithmetic as below, compiled (fieldsim.camera_pose_kernel)
        k = _kernel()
        up, fwd, left = basis
        p, R = np.empty(3), np.empty((3, 3))
        k.pose_in_field(float(robot_xy_mm[0]), float(robot_xy_mm[1]), float(heading_rad), up, fwd, left,
                        float(height_mm), float(head_rad[0]), float(head_rad[1]), float(head_rad[2]), k.CONSTANTS,
                        p, R)
        return CameraPoseField(p, R)
    # plain floats: numpy's per-call cost was most of this (18.8 -> 12.5 us a pose), and numpy
    # hands 3 x 3 products to OpenBLAS, whose last bits depend on the CPU (docs/vision.md,
    # "Across machines")
    pose = head_pose(float(head_rad[0]), float(head_rad[1]), float(head_rad[2]))
    cam = head_point(pose, (spec.CAMERA_FROM_TILT2_MM[0], 0.0, spec.CAMERA_FROM_TILT2_MM[1]))
    up, fwd, left = (v.tolist() if isinstance(v, np.ndarray) else tuple(float(x) for x in v) for v in basis)
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    # H M, M = rows (fwd, left, up): body -> robot ground frame; H turns by the heading
    hm = (tuple(c * f - s * l for f, l in zip(fwd, left)), tuple(s * f + c * l for f, l in zip(fwd, left)), up)
    p = [r[0] * cam[0] + r[1] * cam[1] + r[2] * cam[2] for r in hm]
    p[0] += robot_xy_mm[0]
    p[1] += robot_xy_mm[1]
    p[2] += height_mm
    axes = pose[1]  # the head's x, y, z axes in the body frame: the rotation's columns
    R = [[r[0] * a[0] + r[1] * a[1] + r[2] * a[2] for a in axes] for r in hm]
    return CameraPoseField(np.array(p), np.array(R))


def camera_pose_of_world(world, joints_rad) -> CameraPoseField:
    """The camera pose of a :class:`~fieldsim.field_world.FieldWorld` with measured joints."""
    up, fwd, left = world.body.basis
    X, Y = cp.position(world.robot)
    q = np.asarray(joints_rad, dtype=float)
    return camera_pose_in_field((X, Y), cp.angle(world.robot), (up, fwd, left),
                                world.body.height_mm, q[12:15])


def blur_from_poses(prev: CameraPoseField | None, cur: CameraPoseField, dt_s: float,
                    exposure_s: float, width_px: int = spec.CAMERA_WIDTH_PX,
                    height_px: int = spec.CAMERA_HEIGHT_PX) -> tuple[float, float]:
    """Image motion (du, dv) in pixels over an exposure of ``exposure_s``, from two camera poses
    ``dt_s`` apart (s).

    Measured at the image centre: where the world direction now seen at the centre appeared
    in the earlier frame.  Returns (0, 0) without an earlier pose.
    """
    if prev is None or dt_s <= 0:
        return (0.0, 0.0)
    fx = (width_px / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
    fy = (height_px / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
    if POSE_COMPILED:  # the same arithmetic as below, compiled (fieldsim.camera_pose_kernel)
        f64 = np.float64
        return _kernel().image_motion(np.ascontiguousarray(cur.position_mm, f64), np.ascontiguousarray(cur.rotation, f64),
                                      np.ascontiguousarray(prev.position_mm, f64),
                                      np.ascontiguousarray(prev.rotation, f64), fx, fy, exposure_s / dt_s)
    # a point 1 m along the current optical axis, seen from the earlier pose (plain floats in a
    # fixed order: numpy's @ goes to the CPU's BLAS kernel, docs/vision.md "Across machines")
    (c0, c1, c2), (q0, q1, q2) = (float(v) for v in cur.position_mm), (float(v) for v in prev.position_mm)
    axis = [row[0] for row in np.asarray(cur.rotation, dtype=float).tolist()]
    d0, d1, d2 = (c0 + 1000.0 * axis[0]) - q0, (c1 + 1000.0 * axis[1]) - q1, (c2 + 1000.0 * axis[2]) - q2
    R = np.asarray(prev.rotation, dtype=float).tolist()
    loc = [(R[0][j] * d0 + R[1][j] * d1) + R[2][j] * d2 for j in range(3)]
    if loc[0] <= 1.0:
        return (0.0, 0.0)
    u_prev = -fx * loc[1] / loc[0]
    v_prev = -fy * loc[2] / loc[0]
    k = exposure_s / dt_s
    # content at the centre now was at (u_prev, v_prev): it moved by minus that
    return (-u_prev * k, -v_prev * k)
