"""The gait engine's foot targets and leg IK: the four feet's places on their loci, in the body
frame pitched by the posture's heights, then :func:`ers7.kinematics_kernel.leg_ik_into`, in one
call a motion frame (four frames a command buffer).

One source, compiled unless ``ERS7_COMPILED=0``, when the same functions run as Python, with the
same bits: the same IEEE operations in the same order, no fastmath, the C library's
``sin``/``cos``.  The posture, strokes and leg phases come in as tuples of floats and the
targets stay local floats (plain Python indexes a tuple ~5x faster than a numpy array, and
numba reads either as fast).  What could raise in Python (the body's pitch from the posture's
heights, the air phase's inverse) the engine computes, and passes in.  The engine's workload
digests, compiled and not, are pinned in ``tests/test_scalar_models.py``.
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import kinematics
from ers7.compiled import jit, warm_once
from ers7.kinematics_kernel import ik_constants, leg_ik_into


@jit
def _foot(post, stroke, lift, phase, leg_phase, sin_p, cos_p, hc, inv_air, kick_leg, fo_x, fo_y, fo_z, i):
    """Leg ``i``'s foot target (x, y, z) mm in the pitched body frame (:func:`targets_and_ik`)."""
    gf = post[12]
    cx, cy = post[2 + 2 * i], post[3 + 2 * i]
    sx, sy = stroke[2 * i], stroke[2 * i + 1]
    ph = phase + leg_phase[i]
    if ph >= 1.0:
        ph -= 1.0
    if ph < gf:  # on the ground: back along the stroke
        k = 0.5 - ph / gf
        z = 0.0
    else:  # in the air: forward on a half-sine of the locus height
        a = math.pi * (ph - gf) * inv_air
        k = -0.5 * math.cos(a)
        z = lift * post[10 if i < 2 else 11] * math.sin(a)
    x = cx + k * sx
    y = cy + k * sy
    if i == kick_leg:
        x += fo_x
        y += fo_y
        z += fo_z
    dz = z - hc
    return x * cos_p - dz * sin_p, y, x * sin_p + dz * cos_p


@jit
def targets_and_ik(post, stroke, lift, phase, leg_phase, sin_p, cos_p, hc, inv_air, kick_leg, fo_x, fo_y, fo_z,
                   angles, ik, two_pi):
    """The four foot targets from ``post`` the smoothed posture (13: front and rear hip heights,
    (cx, cy) x 4 locus centres, front and rear lift mm, ground fraction), ``stroke`` (8: (sx, sy)
    x 4 mm), ``lift`` its scale, ``phase`` the trot phase and ``leg_phase`` (4) each leg's offset;
    ``sin_p``, ``cos_p`` the body pitch, ``hc`` the hips' mean height mm, ``inv_air``
    1 / (1 - ground fraction); the kicking leg (-1: none) and its foot offset (mm).  Their IK into
    ``angles[0:12]`` (rad); returns how many legs the IK clamped."""
    x0, y0, z0 = _foot(post, stroke, lift, phase, leg_phase, sin_p, cos_p, hc, inv_air, kick_leg, fo_x, fo_y, fo_z, 0)
    x1, y1, z1 = _foot(post, stroke, lift, phase, leg_phase, sin_p, cos_p, hc, inv_air, kick_leg, fo_x, fo_y, fo_z, 1)
    x2, y2, z2 = _foot(post, stroke, lift, phase, leg_phase, sin_p, cos_p, hc, inv_air, kick_leg, fo_x, fo_y, fo_z, 2)
    x3, y3, z3 = _foot(post, stroke, lift, phase, leg_phase, sin_p, cos_p, hc, inv_air, kick_leg, fo_x, fo_y, fo_z, 3)
    return leg_ik_into((x0, y0, z0, x1, y1, z1, x2, y2, z2, x3, y3, z3), angles, ik, two_pi)


#: the IK constants and 2 pi, as :func:`targets_and_ik` reads them
IK, TWO_PI = ik_constants(), kinematics._TWO_PI


@warm_once(targets_and_ik)
def warm() -> dict:
    """Compile (or load) the kernel with the engine's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    post = (-110.0, -110.0, 60.0, 70.0, 60.0, -70.0, -60.0, 70.0, -60.0, -70.0, 20.0, 20.0, 0.5)
    targets_and_ik(post, (0.0,) * 8, 1.0, 0.25, (0.0, 0.5, 0.5, 0.0), 0.0, 1.0, -110.0, 2.0, -1,
                   0.0, 0.0, 0.0, np.zeros(15), IK, TWO_PI)
