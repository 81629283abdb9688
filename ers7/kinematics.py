"""ERS-7 leg kinematics in the body frame (mm, rad; x forward, y left, z up, origin body centre).

The model is a planar two-link leg (upper leg, then the rUNSWift knee-to-pad vector) swung by the
rotator J1 in the leg's sagittal plane, with the abductor J2 tilting that plane outward about the
body x axis.  Modelling conventions (ours; the sources do not give one common convention):

* Front legs: positive rotator swings the foot forward (+x); positive knee folds the lower leg
  back and up.  Hind legs are the mirror image in x: positive rotator swings the foot backward,
  positive knee folds the lower leg forward.  This matches the mirrored Tekkotsu/rUNSWift J1
  limits, front (-115, 130) and hind (-130, 115) degrees.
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
    th = rotator_rad - knee_rad
    u = u_knee + pad_forward_mm * np.cos(th) + pad_down_mm * np.sin(th)
    z = z_knee + pad_forward_mm * np.sin(th) - pad_down_mm * np.cos(th)
    return u, z


def foot_positions_mm(leg_angles_rad) -> np.ndarray:
    """Foot pad centres in the body frame for 12 leg angles in :data:`ers7.spec.JOINT_NAMES` order.

    Returns a (4, 3) array, legs in :data:`ers7.spec.LEGS` order.  Raises ``ValueError`` when the
    input does not hold 12 finite angles.
    """
    q = np.asarray(leg_angles_rad, dtype=float)
    if q.shape != (12,) or not np.all(np.isfinite(q)):
        raise ValueError(f"expected 12 finite leg angles in rad, got {q!r}")
    q = q.reshape(4, 3)
    u, z = leg_plane_foot_mm(q[:, 0], q[:, 2], PAD_VECTORS_MM[:, 0], PAD_VECTORS_MM[:, 1])
    ab = q[:, 1]
    out = np.empty((4, 3))
    out[:, 0] = HIP_POSITIONS_MM[:, 0] + LEG_X_SIGN * u
    out[:, 1] = HIP_POSITIONS_MM[:, 1] + LEG_Y_SIGN * (-z * np.sin(ab))
    out[:, 2] = z * np.cos(ab)
    return out


def ground_plane(feet_mm: np.ndarray) -> tuple[float, float, float]:
    """Least-squares plane ``z = c + a*x + b*y`` through the feet; returns (c, a, b).

    Used by the empty-world model, where all four feet stand on flat ground.
    """
    A = np.column_stack([np.ones(len(feet_mm)), feet_mm[:, 0], feet_mm[:, 1]])
    (c, a, b), *_ = np.linalg.lstsq(A, feet_mm[:, 2], rcond=None)
    return float(c), float(a), float(b)


def up_vector_in_body(a: float, b: float) -> np.ndarray:
    """Unit 'up' (the ground normal) in the body frame for a ground plane with slopes a, b."""
    n = np.array([-a, -b, 1.0])
    return n / math.sqrt(float(n @ n))
