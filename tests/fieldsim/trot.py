"""A small trot generator for the field tests: half-elliptical loci, diagonal pairs, numeric IK.

Test scaffolding only (the gait engine proper lives in ``runtime/motion``, which fieldsim tests
must not depend on while it is being written).  Forward kinematics is ``ers7.kinematics``; the
inverse is ``ers7.kinematics.leg_ik_one``, so the two cannot disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7 import kinematics, spec


@dataclass(frozen=True)
class Trot:
    """Trot parameters (mm, s).  Foot targets are in the body frame, abductors at zero."""

    locus_length_mm: float = 50.0
    front_lift_mm: float = 20.0
    rear_lift_mm: float = 20.0
    front_height_mm: float = 120.0  # front feet this far below the body origin
    rear_height_mm: float = 130.0
    front_x_mm: float = 20.0  # locus centre forward of the shoulder
    rear_x_mm: float = -10.0  # locus centre relative to the hip (negative: behind it)
    period_s: float = 0.64
    ground_fraction: float = 0.5
    turn_mm: float = 0.0  # + turns left: left feet stride less, right feet more

    def no_slip_speed_mm_s(self) -> float:
        return self.locus_length_mm / (self.period_s * self.ground_fraction)


def _ik_leg(leg: int, x_mm: float, z_mm: float) -> tuple[float, float]:
    """(rotator, knee) in rad putting the foot at body-frame (x, hip y, z) with the shared IK.

    Raises ``ValueError`` when the target is out of reach within the joint limits.
    """
    (r, ab, k), clamped = kinematics.leg_ik_one(leg, (x_mm, kinematics.HIP_POSITIONS_MM[leg, 1], z_mm))
    if clamped or abs(ab) > 1e-9:
        raise ValueError(f"leg {leg}: no in-limit IK for (x, z) = ({x_mm}, {z_mm}) mm")
    return r, k


def foot_targets_mm(t: Trot, phase: float):
    """(x, z) body-frame targets of the four feet at cycle phase [0, 1)."""
    out = []
    for leg in range(4):
        front = leg < 2
        ph = (phase + (0.0 if leg in (0, 3) else 0.5)) % 1.0
        half = t.locus_length_mm / 2 + (-t.turn_mm if kinematics.LEG_Y_SIGN[leg] > 0 else t.turn_mm) / 2
        f = t.ground_fraction
        if ph < f:
            dx, lift = half - 2 * half * ph / f, 0.0
        else:
            s = (ph - f) / (1 - f)
            dx, lift = -half * math.cos(math.pi * s), math.sin(math.pi * s)
        hip_x = kinematics.HIP_POSITIONS_MM[leg, 0]
        cx = hip_x + (t.front_x_mm if front else t.rear_x_mm)
        z0 = -(t.front_height_mm if front else t.rear_height_mm)
        hl = t.front_lift_mm if front else t.rear_lift_mm
        out.append((cx + dx, z0 + hl * lift))
    return out


def leg_angles(t: Trot, phase: float) -> np.ndarray:
    """12 leg angles (rad) for the trot at ``phase``."""
    q = np.zeros(12)
    for leg, (x, z) in enumerate(foot_targets_mm(t, phase)):
        r, k = _ik_leg(leg, x, z)
        q[3 * leg] = r
        q[3 * leg + 2] = k
    return q


def cycle_table(t: Trot, tick_s: float = spec.TICK_S) -> np.ndarray:
    """Leg angles for each tick of one cycle: shape (ticks per cycle, 12)."""
    n = max(2, round(t.period_s / tick_s))
    return np.array([leg_angles(t, i / n) for i in range(n)])


def stand_angles(t: Trot = Trot()) -> np.ndarray:
    """All four feet at their locus centres on the ground: a standing posture."""
    q = np.zeros(12)
    for leg in range(4):
        front = leg < 2
        hip_x = kinematics.HIP_POSITIONS_MM[leg, 0]
        x = hip_x + (t.front_x_mm if front else t.rear_x_mm)
        z = -(t.front_height_mm if front else t.rear_height_mm)
        r, k = _ik_leg(leg, x, z)
        q[3 * leg], q[3 * leg + 2] = r, k
    return q
