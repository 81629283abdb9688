"""The onboard camera model: pinhole intrinsics, the head's kinematics and the camera's pose in
the robot frame estimated from measured joint angles.

Robot frame (mm): origin on the carpet under the body centre, x along the robot's heading, y to
its left, z up (the frame percepts are reported in).  Camera frame: x along the optical axis, y
left, z up; image pixels (u right, v down), pixel centres at integer + 0.5.

This is the *robot's own* model (vision must not import fieldsim).  The head kinematics repeat
``fieldsim.body.head_pose`` on purpose -- the onboard software has its own copy of the robot's
geometry, as on the real ERS-7 -- and ``tests/vision/test_recognise.py`` proves the two agree.

>>> cam = CameraIntrinsics()
>>> round(cam.fx_px, 1), round(cam.fy_px, 1)
(191.9, 192.2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ers7 import compiled as _compiled
from ers7 import kinematics, spec
from ers7.kinematics import head_pose

_TILT1 = spec.joint_index("neck_tilt1")


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole model of the 208x160 working image (Sony's 56.9 x 45.2 degree field of view)."""

    width_px: int = spec.CAMERA_WIDTH_PX
    height_px: int = spec.CAMERA_HEIGHT_PX
    fov_h_rad: float = spec.CAMERA_FOV_H_RAD
    fov_v_rad: float = spec.CAMERA_FOV_V_RAD

    def __post_init__(self) -> None:
        if not (isinstance(self.width_px, int) and isinstance(self.height_px, int)
                and self.width_px > 0 and self.height_px > 0):
            raise ValueError(f"image size must be positive integers, got {self.width_px!r} x "
                             f"{self.height_px!r}")
        for name in ("fov_h_rad", "fov_v_rad"):
            v = getattr(self, name)
            if not 0 < v < math.pi:
                raise ValueError(f"camera {name} must be in (0, pi), got {v!r}")

    @property
    def fx_px(self) -> float:
        return (self.width_px / 2) / math.tan(self.fov_h_rad / 2)

    @property
    def fy_px(self) -> float:
        return (self.height_px / 2) / math.tan(self.fov_v_rad / 2)

    @property
    def cx_px(self) -> float:
        return self.width_px / 2

    @property
    def cy_px(self) -> float:
        return self.height_px / 2

    def ray_cam(self, u_px: float, v_px: float) -> tuple[float, float, float]:
        """Camera-frame direction through image point (u, v), scaled so its x (depth) is 1."""
        return (1.0, (self.cx_px - u_px) / self.fx_px, (self.cy_px - v_px) / self.fy_px)

    def direction_grid(self) -> np.ndarray:
        """(H*W, 3) float32 camera-frame directions of every pixel centre (depth component 1)."""
        u = np.arange(self.width_px, dtype=np.float64) + 0.5
        v = np.arange(self.height_px, dtype=np.float64) + 0.5
        uu, vv = np.meshgrid(u, v)
        d = np.empty((self.height_px * self.width_px, 3), dtype=np.float32)
        d[:, 0] = 1.0
        d[:, 1] = ((self.cx_px - uu) / self.fx_px).ravel()
        d[:, 2] = ((self.cy_px - vv) / self.fy_px).ravel()
        return d




def camera_in_body(joints_rad) -> tuple[np.ndarray, np.ndarray]:
    """Camera position (3,) and rotation (3x3, columns = camera x, y, z axes) in the body frame."""
    q = joints_rad
    o, (x, y, z) = head_pose(float(q[_TILT1]), float(q[_TILT1 + 1]), float(q[_TILT1 + 2]))
    fx, fz = spec.CAMERA_FROM_TILT2_MM
    p = np.array([o[i] + x[i] * fx + z[i] * fz for i in range(3)])
    return p, np.array([x, y, z]).T


def body_basis_from_legs(joints_rad) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Estimate (up, forward, left) unit vectors in the body frame and the body height (mm).

    The ground plane is the least-squares plane through the four feet (forward kinematics of
    the measured leg angles); the lowest foot is taken to touch the carpet.  During a trot two
    feet are lifted 40-60 mm, which tilts and raises this plane: :class:`GroundFeet` with the paw
    switches is the estimate perception uses.  Runs once per camera frame, so the small vector
    algebra is plain float arithmetic (numpy's per-call cost would be most of it).
    """
    return body_basis_from_feet(kinematics.foot_positions_mm(np.asarray(joints_rad, dtype=float)[:12]))


def body_basis_from_feet(feet_mm, touching=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(up, forward, left, height mm) from four ground points in the body frame (the plane through
    them); the height is that of the feet in ``touching`` (indices), or of the lowest foot."""
    feet = np.asarray(feet_mm, dtype=float)
    up, fwd, left = kinematics.ground_axes(*_plane_slopes(feet))
    ux, uy, uz = up
    pts = feet.tolist() if not touching else [feet[i].tolist() for i in touching]
    height = max(-(px * ux + py * uy + pz * uz) for px, py, pz in pts)
    return np.array(up), np.array(fwd), np.array(left), float(height)


class GroundFeet:
    """Where the carpet is under the robot, from the legs and the paw switches, per 8 ms sample.

    A foot whose paw switch is down is on the carpet now (its forward kinematics); a lifted foot
    is taken to be where it last touched down -- its position when its paw was last down.  A
    trot always has a diagonal pair lifted, 40-60 mm up: a plane through all four feet pitches
    the estimated camera ~1.4 deg up and lifts it ~6 mm on the Fig 7 gaits, which reads every
    ball on the carpet ~35 mm (10 %) too far away; this keeps it to ~0.3 deg and ~1 mm (measured
    against ground truth while walking, ``docs/vision.md``).  Before any paw has touched down it
    falls back to all four feet, as :func:`body_basis_from_legs`.
    """

    def __init__(self) -> None:
        self._feet: np.ndarray | None = None

    def reset(self) -> None:
        self._feet = None

    def state_for_update(self) -> tuple[np.ndarray, bool]:
        """(the ground points (4, 3), whether they hold points yet) for a caller that updates
        them in place as :meth:`update` does (:meth:`runtime.localisation.LegOdometry.sample`,
        compiled); from then on they count as held."""
        if self._feet is None:
            self._feet = np.zeros((4, 3))
            return self._feet, False
        return self._feet, True

    def update(self, joints_rad, paws, feet_mm=None) -> tuple[np.ndarray, tuple[int, ...]]:
        """(the four ground points (4, 3) mm in the body frame, indices of the feet down now).
        ``feet_mm``: the legs' forward kinematics of ``joints_rad`` if the caller has it already
        (:func:`ers7.kinematics.foot_positions_list`), so a sample costs one."""
        fk = np.array(kinematics.foot_positions_list(np.asarray(joints_rad, dtype=float)[:12])
                      if feet_mm is None else feet_mm)
        down = tuple(i for i in range(4) if paws[i])
        if self._feet is None:
            self._feet = fk.copy()
        for i in down:
            self._feet[i] = fk[i]
        return self._feet.copy(), down


def _plane_slopes(feet_mm: np.ndarray) -> tuple[float, float]:
    """Slopes (a, b) of the least-squares plane through the feet; feet in a line (no unique
    plane) fall back to ``kinematics.ground_plane``'s minimum-norm solution."""
    ab = kinematics.plane_slopes(feet_mm.tolist())
    if ab is None:
        _, a, b = kinematics.ground_plane(feet_mm)
        return a, b
    return ab


@dataclass(frozen=True)
class CameraPose:
    """Camera in the robot frame: position (mm) and rotation (columns = camera axes)."""

    position_mm: np.ndarray
    rotation: np.ndarray

    #: compute the plain-float part in :mod:`vision.pose_kernel` (class-wide, unless
    #: ``ERS7_COMPILED=0``; the tests set it to compare the two paths)
    compiled: ClassVar[bool] = _compiled.ENABLED

    @classmethod
    def from_joints(cls, joints_rad, ground=None) -> "CameraPose":
        """The onboard estimate from 15 measured joint angles: the head's joints place the camera
        on the body, and the legs give the body's attitude -- through ``ground``, a
        :meth:`GroundFeet.update` answer, when the paw switches are at hand, else through all
        four feet (:func:`body_basis_from_legs`)."""
        q = np.asarray(joints_rad, dtype=float)
        # plain floats: numpy's all() wrapper cost more than the check (once per camera frame)
        if q.shape != (spec.JOINT_COUNT,) or not all(map(math.isfinite, q.tolist())):
            raise ValueError(f"expected {spec.JOINT_COUNT} finite joint angles, got {q!r}")
        if cls.compiled:
            pose = cls._from_joints_compiled(q, ground)
            if pose is not None:
                return pose
        up, fwd, left, h = body_basis_from_legs(q) if ground is None else body_basis_from_feet(*ground)
        return cls.from_body(camera_in_body(q), (up, fwd, left), h)

    @classmethod
    def _from_joints_compiled(cls, q, ground) -> "CameraPose | None":
        """:meth:`from_joints` with its plain-float part compiled; None when the feet lie in a
        line (the interpreted path then takes numpy's least squares)."""
        k = _pose_kernel()
        touching = np.zeros(4, dtype=np.int64)
        if ground is None:
            feet, n = np.empty((4, 3)), 0
        else:
            feet = np.ascontiguousarray(ground[0], dtype=float)
            if feet.shape != (4, 3):  # the kernel does not check its bounds
                raise ValueError(f"expected the four ground points (4, 3) in mm, got {ground[0]!r}")
            down = ground[1]
            n = len(down)
            if n > 4 or any(not 0 <= i < 4 for i in down):
                raise ValueError(f"expected the indices of the feet down (0-3), got {down!r}")
            touching[:n] = down
        p_body, r_rows, m_rows = np.empty(3), np.empty((3, 3)), np.empty((3, 3))
        ok, height = k.camera_pose_parts(q, k.CONSTANTS, feet, ground is None, touching, n, p_body, r_rows,
                                         m_rows)
        if not ok:
            return None
        # numpy's products, on operands laid out as from_body's (np.array([x, y, z]).T is a view)
        pos = m_rows @ p_body
        pos[2] += height
        return cls(pos, m_rows @ r_rows.T)

    @classmethod
    def from_body(cls, cam_body, basis, height_mm: float) -> "CameraPose":
        """Compose a body-frame camera pose with the body's attitude basis (up, fwd, left)."""
        p_b, R_b = cam_body
        up, fwd, left = (np.asarray(v, dtype=float) for v in basis)
        M = np.array([fwd, left, up])  # body vector -> robot ground frame
        pos = M @ p_b
        pos[2] += height_mm
        return cls(pos, M @ R_b)

    def ray_robot(self, intr: CameraIntrinsics, u_px: float, v_px: float) -> np.ndarray:
        return self.rotation @ np.array(intr.ray_cam(u_px, v_px))

    def project(self, intr: CameraIntrinsics, p_mm) -> tuple[float, float, float]:
        """(u, v, depth_mm) of a robot-frame point; depth <= 0 means behind the camera."""
        d = self.rotation.T @ (np.asarray(p_mm, dtype=float) - self.position_mm)
        if d[0] <= 1e-6:
            return (math.nan, math.nan, float(d[0]))
        return (intr.cx_px - intr.fx_px * d[1] / d[0], intr.cy_px - intr.fy_px * d[2] / d[0],
                float(d[0]))

    def image_up(self) -> tuple[float, float]:
        """Unit image vector (du, dv) pointing to world 'up' at the image centre (roll)."""
        z = self.rotation.T @ np.array([0.0, 0.0, 1.0])  # world up in camera axes
        du, dv = -z[1], -z[2]
        n = math.hypot(du, dv)
        return (0.0, -1.0) if n < 1e-9 else (du / n, dv / n)

    def ground_point(self, intr: CameraIntrinsics, u_px: float, v_px: float,
                     plane_z_mm: float = 0.0) -> np.ndarray | None:
        """Where the ray through (u, v) meets the plane z = plane_z_mm; None above the horizon."""
        d = self.ray_robot(intr, u_px, v_px)
        if d[2] >= -1e-9:
            return None
        t = (plane_z_mm - self.position_mm[2]) / d[2]
        return None if t <= 0 else self.position_mm + t * d


_POSE_KERNEL = None


def _pose_kernel():
    """:mod:`vision.pose_kernel`, imported and warmed on first use (it imports numba; a runtime
    calls this as it starts, not inside its first camera frame: :func:`warm_pose_kernel`)."""
    global _POSE_KERNEL
    if _POSE_KERNEL is None:
        from vision import pose_kernel  # noqa: PLC0415 -- numba only where the kernel runs

        pose_kernel.warm()
        _POSE_KERNEL = pose_kernel
    return _POSE_KERNEL


def warm_pose_kernel() -> dict | None:
    """Load (or compile) the camera pose's kernel now, if :attr:`CameraPose.compiled`; returns its
    first call's ``{"first_call_s", "cached"}``, or None when the interpreted path is in use."""
    if not CameraPose.compiled:
        return None
    return _pose_kernel().warm()
