"""The onboard camera model: pinhole intrinsics, the head's kinematics and the camera's pose in
the robot frame estimated from measured joint angles.

Robot frame (mm): origin on the carpet under the body centre, x along the robot's heading, y to
its left, z up (the frame percepts are reported in).  Camera frame: x along the optical axis, y
left, z up; image pixels (u right, v down), pixel centres at integer + 0.5.

This is the *robot's own* model (vision must not import fieldsim).  The head kinematics repeat
``fieldsim.body.head_pose`` on purpose -- the onboard software has its own copy of the robot's
geometry, as on the real ERS-7 -- and ``tests/vision/test_recognise.py`` proves the two agree for
the nominal robot.  The world's robot is built off that drawing by its unit's tolerances
(``fieldsim.tolerances``); this model stays nominal, with no geometric calibration of its own
(``docs/sensing.md``).

>>> cam = CameraIntrinsics()
>>> round(cam.fx_px, 1), round(cam.fy_px, 1)
(191.9, 192.2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7 import kinematics, kinematics_kernel, spec

from . import pose_kernel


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




def _pose_parts(q, ground) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(the camera's position in the body frame (3,), its axes as rows (3, 3), the body's
    attitude rows forward, left, up (3, 3), the body's height mm) of 15 finite joint angles
    ``q`` (a tuple of floats: :func:`_finite`) and ``ground`` as :meth:`CameraPose.from_joints` takes it: one call of
    :func:`vision.pose_kernel.camera_pose_parts`, two when the feet lie in a line (no unique
    plane: numpy's minimum-norm least squares, ``kinematics.ground_plane``, gives the slopes).
    Raises ``ValueError`` for ground points not (4, 3) or feet down not in 0-3."""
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
    parts = (q, pose_kernel.CONSTANTS, feet, ground is None, touching, n)
    ok, height = pose_kernel.camera_pose_parts(*parts, False, 0.0, 0.0, p_body, r_rows, m_rows)
    if not ok:  # the feet lie in a line (q is finite: the callers check it)
        _, a, b = kinematics.ground_plane(feet)
        _, height = pose_kernel.camera_pose_parts(*parts, True, float(a), float(b), p_body, r_rows, m_rows)
    return p_body, r_rows, m_rows, height


def body_basis_from_legs(joints_rad) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Estimate (up, forward, left) unit vectors in the body frame and the body height (mm).

    The ground plane is the least-squares plane through the four feet (forward kinematics of
    the measured leg angles); the lowest foot is taken to touch the carpet.  During a trot two
    feet are lifted 40-60 mm, which tilts and raises this plane: :class:`GroundFeet` with the paw
    switches is the estimate perception uses.  Raises ``ValueError`` for a non-finite angle.
    """
    q = np.zeros(spec.JOINT_COUNT)
    q[: spec.LEG_JOINT_COUNT] = np.asarray(joints_rad, dtype=float)[: spec.LEG_JOINT_COUNT]
    return _basis(_finite(q), None)


def body_basis_from_feet(feet_mm, touching=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(up, forward, left, height mm) from four ground points in the body frame (the plane through
    them); the height is that of the feet in ``touching`` (indices), or of the lowest foot."""
    return _basis((0.0,) * spec.JOINT_COUNT, (feet_mm, tuple(touching or ())))


def _basis(q, ground):
    _, _, m_rows, height = _pose_parts(q, ground)
    fwd, left, up = m_rows.copy()
    return up, fwd, left, float(height)


def _finite(q: np.ndarray) -> tuple[float, ...]:
    """The angles of the float array ``q`` as a tuple of floats (the kernel's argument: plain
    Python indexes it faster than an array), checked finite; raises ``ValueError`` if not."""
    angles = tuple(q.tolist())
    if not all(map(math.isfinite, angles)):  # numpy's all() wrapper cost more than the check
        raise ValueError(f"expected {spec.JOINT_COUNT} finite joint angles, got {q!r}")
    return angles


class GroundFeet:
    """Where the carpet is under the robot, from the legs and the paw switches, per 8 ms sample.

    A foot whose paw switch is down is on the carpet now (its forward kinematics); a lifted foot
    is taken to be where it last touched down -- its position when its paw was last down.  A
    trot always has a diagonal pair lifted, 40-60 mm up: a plane through all four feet pitches
    the estimated camera ~1.4 deg up and lifts it ~6 mm on the Fig 7 gaits, which reads every
    ball on the carpet ~35 mm (10 %) too far away; this keeps it to ~0.3 deg and ~1 mm (measured
    against ground truth while walking, ``docs/vision.md``).  Before any paw has touched down it
    falls back to all four feet, as :func:`body_basis_from_legs`.  The update is
    :func:`vision.pose_kernel.hold_ground`, which the leg odometry's sample runs too.
    """

    def __init__(self) -> None:
        self._feet: np.ndarray | None = None

    def reset(self) -> None:
        self._feet = None

    def state_for_update(self) -> tuple[np.ndarray, bool]:
        """(the ground points (4, 3), whether they hold points yet) for a caller that updates
        them in place as :meth:`update` does (:meth:`runtime.localisation.LegOdometry.sample`);
        from then on they count as held."""
        if self._feet is None:
            self._feet = np.zeros((4, 3))
            return self._feet, False
        return self._feet, True

    def update(self, joints_rad, paws, feet_mm=None) -> tuple[np.ndarray, tuple[int, ...]]:
        """(the four ground points (4, 3) mm in the body frame, indices of the feet down now).
        ``feet_mm``: the legs' forward kinematics (4, 3) of ``joints_rad`` if the caller has it
        already, so a sample costs one.  Raises ``ValueError`` for a non-finite angle or feet
        not (4, 3), changing nothing."""
        if feet_mm is None:
            q = np.ascontiguousarray(joints_rad, dtype=float)
            fk = np.zeros((4, 3))
            if q.ndim != 1 or q.shape[0] < spec.LEG_JOINT_COUNT or not kinematics_kernel.feet_into(
                    q, pose_kernel.CONSTANTS, fk):  # the kernel does not check its bounds
                raise ValueError(f"expected 12 finite leg angles in rad, got {joints_rad!r}")
        else:
            fk = np.ascontiguousarray(feet_mm, dtype=float)
            if fk.shape != (4, 3):
                raise ValueError(f"expected the four feet (4, 3) in mm, got {feet_mm!r}")
        p = (bool(paws[0]), bool(paws[1]), bool(paws[2]), bool(paws[3]))
        ground, held = self.state_for_update()
        pose_kernel.hold_ground(fk, p, ground, held)
        return ground.copy(), tuple(i for i in range(4) if p[i])


@dataclass(frozen=True)
class CameraPose:
    """Camera in the robot frame: position (mm) and rotation (columns = camera axes)."""

    position_mm: np.ndarray
    rotation: np.ndarray

    @classmethod
    def from_joints(cls, joints_rad, ground=None) -> "CameraPose":
        """The onboard estimate from 15 measured joint angles: the head's joints place the camera
        on the body, and the legs give the body's attitude -- through ``ground``, a
        :meth:`GroundFeet.update` answer, when the paw switches are at hand, else through all
        four feet (:func:`body_basis_from_legs`).  Raises ``ValueError`` for angles that are not
        15 finite numbers, or a bad ``ground``."""
        q = np.asarray(joints_rad, dtype=float)
        if q.shape != (spec.JOINT_COUNT,):
            raise ValueError(f"expected {spec.JOINT_COUNT} finite joint angles, got {q!r}")
        p_body, r_rows, m_rows, height = _pose_parts(_finite(q), ground)
        # numpy's products, M = the attitude rows, the camera's axes its columns (R = r_rows.T)
        pos = m_rows @ p_body
        pos[2] += height
        return cls(pos, m_rows @ r_rows.T)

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
