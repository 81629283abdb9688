"""Where the head camera is: its pose in the field frame, and how far the image moves between two.

The pose composes the robot's field pose (pymunk), its body attitude and height (the body model)
and the head's angles on the robot as built (:mod:`fieldsim.tolerances`: its true neck, camera
offset and camera mount; the runtime estimates the same pose on the nominal ones).
:func:`blur_from_poses` turns two poses a time apart into the image motion over an exposure,
which the renderer smears the frame along.  The arithmetic of both is
:mod:`fieldsim.camera_pose_kernel`'s (compiled, or plain Python under ``ERS7_COMPILED=0``).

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

from ers7 import spec

from . import camera_pose_kernel as _k
from . import chipmunk as cp


def warm_kernel() -> dict:
    """Load (or compile) the kernel now; its first call's ``{"first_call_s", "cached"}``."""
    return _k.warm()


@dataclass(frozen=True)
class CameraPoseField:
    """The camera in the field frame: position (mm) and rotation (columns = camera x, y, z)."""

    position_mm: np.ndarray
    rotation: np.ndarray


def camera_pose_in_field(robot_xy_mm, heading_rad: float, basis, height_mm: float,
                         head_rad, constants=None, mount=None) -> CameraPoseField:
    """Compose the camera's field pose from the robot's field pose, its body attitude (the body
    model's ``basis`` = up, forward, left in the body frame, and height) and the head's true
    angles (tilt1, pan, tilt2).  ``constants``: the robot's true neck and camera offset
    (:meth:`fieldsim.tolerances.BodyTolerances.head_constants`; None: nominal); ``mount``: the
    camera's axes in the head frame (3 x 3, :meth:`~fieldsim.tolerances.BodyTolerances.camera_mount`;
    None: along the head's)."""
    up, fwd, left = basis
    p, R = np.empty(3), np.empty((3, 3))
    _k.pose_in_field(float(robot_xy_mm[0]), float(robot_xy_mm[1]), float(heading_rad), up, fwd, left,
                     float(height_mm), float(head_rad[0]), float(head_rad[1]), float(head_rad[2]),
                     _k.CONSTANTS if constants is None else constants, p, R)
    return CameraPoseField(p, R if mount is None else R @ mount)


def camera_pose_of_world(world, joints_rad) -> CameraPoseField:
    """The camera pose of a :class:`~fieldsim.field_world.FieldWorld` whose head joints stand at
    ``joints_rad`` (15; the true angles: :class:`fieldsim.node.VirtualERS7` passes the readings
    less the sensors' offsets), on the world's robot as built (``world.tolerances``)."""
    up, fwd, left = world.body.basis
    X, Y = cp.position(world.robot)
    q = np.asarray(joints_rad, dtype=float)
    return camera_pose_in_field((X, Y), cp.angle(world.robot), (up, fwd, left),
                                world.body.height_mm, q[spec.HEAD], world.head_constants, world.camera_mount)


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
    f64 = np.float64
    return _k.image_motion(np.ascontiguousarray(cur.position_mm, f64), np.ascontiguousarray(cur.rotation, f64),
                           np.ascontiguousarray(prev.position_mm, f64), np.ascontiguousarray(prev.rotation, f64),
                           fx, fy, exposure_s / dt_s)
