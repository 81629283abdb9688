"""The gait engine's foot targets and leg IK, compiled: :meth:`runtime.motion.engine.MotionEngine._build_targets`
then :func:`ers7.kinematics.leg_ik_into`, in one call a motion frame.

Interpreted, the four feet's places on their loci and the IK cost ~10 us of Python a frame,
four frames a command buffer.  Here they are one call, bit for bit the interpreted arithmetic
by the rules :mod:`fieldsim.body_kernel` states (the same IEEE operations in the same order, no
fastmath, the C library's ``sin``/``cos``, the IK of :mod:`ers7.kinematics_kernel`).  What could
raise in Python (the body's pitch from the posture's heights, the air phase's inverse) the
engine still computes, and passes in.  ``tests/runtime/motion/test_leg_ik_kernel.py`` holds the
engine's targets equal, compiled and interpreted, over whole walks, turns and kicks.
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import kinematics
from ers7.compiled import jit, warm_once
from ers7.kinematics_kernel import ik_constants, leg_ik_into


@jit
def targets_and_ik(post, stroke, lift, phase, leg_phase, sin_p, cos_p, hc, inv_air, kick_leg, fo_x, fo_y, fo_z,
                   targets, angles, ik, two_pi):
    """The four foot targets (``MotionEngine._build_targets``: ``post`` the smoothed posture (13,),
    ``stroke`` (8,), ``lift`` its scale, ``phase`` the trot phase; ``sin_p``, ``cos_p`` the body
    pitch, ``hc`` the hips' mean height, ``inv_air`` 1 / (1 - ground fraction); the kicking leg
    and its foot offset) into ``targets`` (12,), then their IK into ``angles[0:12]``; returns how
    many legs the IK clamped."""
    gf = post[12]
    for i in range(4):
        cx, cy = post[2 + 2 * i], post[3 + 2 * i]
        sx, sy = stroke[2 * i], stroke[2 * i + 1]
        ph = phase + leg_phase[i]
        if ph >= 1.0:
            ph -= 1.0
        if ph < gf:
            k = 0.5 - ph / gf
            z = 0.0
        else:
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
        j = 3 * i
        targets[j] = x * cos_p - dz * sin_p
        targets[j + 1] = y
        targets[j + 2] = x * sin_p + dz * cos_p
    return leg_ik_into(targets, angles, ik, two_pi)


#: the IK constants and 2 pi, as :func:`targets_and_ik` reads them
IK, TWO_PI = ik_constants(), kinematics._TWO_PI


@warm_once(targets_and_ik)
def warm() -> dict:
    """Compile (or load) the kernel with the engine's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    post = np.array([-110.0, -110.0, 60.0, 70.0, 60.0, -70.0, -60.0, 70.0, -60.0, -70.0, 20.0, 20.0, 0.5])
    targets_and_ik(post, np.zeros(8), 1.0, 0.25, np.array([0.0, 0.5, 0.5, 0.0]), 0.0, 1.0, -110.0, 2.0, -1,
                   0.0, 0.0, 0.0, np.zeros(12), np.zeros(15), IK, TWO_PI)
