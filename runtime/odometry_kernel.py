"""Leg odometry's arithmetic: :class:`runtime.localisation.LegOdometry`'s step, and one 8 ms
sample's leg kinematics in one call (the forward kinematics, the ground under the feet, the step).

The runtime runs it on every 8 ms sample (four a command buffer): ~100 float operations, one
compiled call, or with ``ERS7_COMPILED=0`` the same functions run as Python, with the same bits
(no fastmath, the C library's maths, ``sum`` as a loop from 0.0 left to right; the kinematics of
:mod:`ers7.kinematics_kernel`).  The odometry's state goes in and comes out as tuples of floats
rather than arrays updated in place: plain Python reads a tuple several times faster than a
numpy array, element by element, and numba reads either as fast.  ``tests/test_scalar_models.py``
pins the digests of random walks of the legs, compiled and not.
"""

from __future__ import annotations

import math

import numpy as np

from ers7.compiled import jit, warm_once
from ers7.kinematics_kernel import TWO, constants, feet_into, ground_axes, plane_slopes
from vision.pose_kernel import hold_ground

#: the legs' geometry, as the kernels read it
CONSTANTS = tuple(constants().tolist())  # a tuple: plain Python indexes it ~3x faster than an array
_ALL_FEET = (0, 1, 2, 3)


@jit
def feet(q, cst):
    """The four feet (4, 3) mm in the body frame of 12 leg angles; (False, zeros) for a
    non-finite angle."""
    out = np.zeros((4, 3))
    return feet_into(q, cst, out), out


@jit
def _ground_xy(feet_mm, cst):
    """The feet's (forward, left) mm in the ground-aligned body frame, (x, y) x 4: the body frame
    turned by the attitude of the plane through the feet (level when they lie in a line)."""
    ok, a, b = plane_slopes(feet_mm, _ALL_FEET, 4, cst[TWO])
    if not ok:
        a, b = 0.0, 0.0
    # float(): a no-op compiled; run as Python, plain floats rather than numpy's slower scalars
    _, (fx, fy, fz), (lx, ly, lz) = ground_axes(float(a), float(b))
    x0, y0, z0 = float(feet_mm[0, 0]), float(feet_mm[0, 1]), float(feet_mm[0, 2])
    x1, y1, z1 = float(feet_mm[1, 0]), float(feet_mm[1, 1]), float(feet_mm[1, 2])
    x2, y2, z2 = float(feet_mm[2, 0]), float(feet_mm[2, 1]), float(feet_mm[2, 2])
    x3, y3, z3 = float(feet_mm[3, 0]), float(feet_mm[3, 1]), float(feet_mm[3, 2])
    return (x0 * fx + y0 * fy + z0 * fz, x0 * lx + y0 * ly + z0 * lz,
            x1 * fx + y1 * fy + z1 * fz, x1 * lx + y1 * ly + z1 * lz,
            x2 * fx + y2 * fy + z2 * fz, x2 * lx + y2 * ly + z2 * lz,
            x3 * fx + y3 * fy + z3 * fz, x3 * lx + y3 * ly + z3 * lz)


@jit
def step(feet_mm, paws, prev, prev_paws, has_prev, last, cst):
    """One sample: ``feet_mm`` (4, 3) the legs' forward kinematics, ``paws`` four booleans;
    ``prev`` the previous ground feet ((x, y) x 4 mm), ``prev_paws`` its paws and ``last`` the
    last motion, read after the first sample (``has_prev``).  Returns (dx mm, dy mm, dtheta rad,
    coasted, ground feet, paws, last motion): the motion in the previous sample's robot frame
    that carries the feet down in both samples back to where they were (least squares; one foot
    gives translation only), or the last motion when none stayed down (coasted)."""
    cur = _ground_xy(feet_mm, cst)
    if not has_prev:
        return 0.0, 0.0, 0.0, False, cur, paws, last
    k = 0
    ax = ay = bx = by = 0.0  # the stance feet's centroids: sums from 0.0, in the feet's order
    for i in range(4):
        if paws[i] and prev_paws[i]:
            k += 1
            ax += prev[2 * i]
    if k == 0:  # no foot stayed down: the body carries on as it was moving
        return last[0], last[1], last[2], True, cur, paws, last
    for i in range(4):
        if paws[i] and prev_paws[i]:
            ay += prev[2 * i + 1]
    for i in range(4):
        if paws[i] and prev_paws[i]:
            bx += cur[2 * i]
    for i in range(4):
        if paws[i] and prev_paws[i]:
            by += cur[2 * i + 1]
    ax, ay, bx, by = ax / k, ay / k, bx / k, by / k
    th = 0.0
    if k >= 2:
        s = 0.0  # a stance foot was at prev[i] and is at cur[i]
        for i in range(4):
            if paws[i] and prev_paws[i]:
                s += (cur[2 * i] - bx) * (prev[2 * i + 1] - ay) - (cur[2 * i + 1] - by) * (prev[2 * i] - ax)
        c = 0.0
        for i in range(4):
            if paws[i] and prev_paws[i]:
                c += (cur[2 * i] - bx) * (prev[2 * i] - ax) + (cur[2 * i + 1] - by) * (prev[2 * i + 1] - ay)
        if s != 0.0 or c != 0.0:
            th = math.atan2(s, c)
    co, si = math.cos(th), math.sin(th)
    dx, dy = ax - (co * bx - si * by), ay - (si * bx + co * by)
    return dx, dy, th, False, cur, paws, (dx, dy, th)


@jit
def sample(q, paws, prev, prev_paws, has_prev, last, ground, ground_set, cst):
    """One 8 ms sample's leg kinematics in one call: the forward kinematics of ``q[:12]``, then
    :func:`vision.pose_kernel.hold_ground` on the ground points ``ground`` (4, 3) in place (held
    once ``ground_set``), then :func:`step`.  Returns (ok, and :func:`step`'s answer); not ok,
    and nothing changed, for a non-finite angle."""
    feet_mm = np.zeros((4, 3))
    if not feet_into(q, cst, feet_mm):
        return False, (0.0, 0.0, 0.0, False, prev, prev_paws, last)
    hold_ground(feet_mm, paws, ground, ground_set)
    return True, step(feet_mm, paws, prev, prev_paws, has_prev, last, cst)


#: the state before a first sample: the ground feet, paws and last motion
NO_FEET, NO_PAWS, NO_MOTION = (0.0,) * 8, (False,) * 4, (0.0,) * 3


@warm_once(feet, step, sample)
def warm() -> dict:
    """Compile (or load) the kernels with the runtime's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    _, f = feet(np.zeros(15)[:12], CONSTANTS)
    step(f, (True, True, True, True), NO_FEET, NO_PAWS, False, NO_MOTION, CONSTANTS)
    sample(np.zeros(15)[:12], (True, False, True, False), NO_FEET, NO_PAWS, False, NO_MOTION,
           np.zeros((4, 3)), False, CONSTANTS)
