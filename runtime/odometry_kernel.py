"""Leg odometry's step, compiled: :meth:`runtime.localisation.LegOdometry.step`'s arithmetic.

The runtime runs it on every 8 ms sample (four a command buffer), where the interpreted step
spent ~13 us in Python's per-operation cost for ~100 float operations. It is the interpreted
step bit for bit, by the rules :mod:`fieldsim.body_kernel` states (same operations in the same
order, the C library's maths, CPython's ``x ** 2``, ``sum`` as a loop from 0 left to right);
``tests/runtime/test_odometry_kernel.py`` holds the two equal over random walks of the legs.
"""

from __future__ import annotations

import math

import numpy as np

from ers7.compiled import jit, warm_once
from ers7.kinematics_kernel import TWO, constants, feet_into, ground_axes, plane_slopes

#: the legs' geometry, as the kernels read it
CONSTANTS = constants()


@jit
def feet(q, cst):
    """The four feet (4, 3) mm in the body frame of 12 leg angles (``foot_positions_list``);
    (False, zeros) for a non-finite angle."""
    out = np.zeros((4, 3))
    return feet_into(q, cst, out), out


@jit
def _mean(rows, idx, k, col):
    """``sum(rows[i][col] for i in idx[:k]) / k``: added from 0, left to right, as ``sum`` does."""
    total = 0.0
    for j in range(k):
        total += rows[idx[j], col]
    return total / k


@jit
def step(feet_mm, paws, prev, prev_paws, has_prev, last, cst):
    """One sample: ``feet_mm`` (4, 3) the legs' forward kinematics, ``paws`` four booleans.
    ``prev`` (4, 2), ``prev_paws`` (4,) and ``last`` (3,) are the odometry's state, updated in
    place. Returns (dx mm, dy mm, dtheta rad, coasted): ``ground_feet`` and then
    ``LegOdometry.step`` after its first sample (``has_prev``)."""
    # ground_feet: the feet turned by the attitude of the plane through them
    idx = np.arange(4)
    ok, a, b = plane_slopes(feet_mm, idx, 4, cst[TWO])
    if not ok:
        a, b = 0.0, 0.0
    _, (fx, fy, fz), (lx, ly, lz) = ground_axes(a, b)
    cur = np.empty((4, 2))
    for i in range(4):
        px, py, pz = feet_mm[i, 0], feet_mm[i, 1], feet_mm[i, 2]
        cur[i, 0] = px * fx + py * fy + pz * fz
        cur[i, 1] = px * lx + py * ly + pz * lz
    stance = np.empty(4, np.int64)
    k = 0
    for i in range(4):
        if paws[i] and prev_paws[i]:
            stance[k] = i
            k += 1
    dx, dy, th, coasted = 0.0, 0.0, 0.0, False
    if has_prev:
        if k == 0:  # no foot stayed down: the body carries on as it was moving
            dx, dy, th, coasted = last[0], last[1], last[2], True
        else:
            ax, ay = _mean(prev, stance, k, 0), _mean(prev, stance, k, 1)
            bx, by = _mean(cur, stance, k, 0), _mean(cur, stance, k, 1)
            if k >= 2:
                s = 0.0  # a stance foot was at prev[i] and is at cur[i]
                for j in range(k):
                    i = stance[j]
                    s += (cur[i, 0] - bx) * (prev[i, 1] - ay) - (cur[i, 1] - by) * (prev[i, 0] - ax)
                c = 0.0
                for j in range(k):
                    i = stance[j]
                    c += (cur[i, 0] - bx) * (prev[i, 0] - ax) + (cur[i, 1] - by) * (prev[i, 1] - ay)
                if s != 0.0 or c != 0.0:
                    th = math.atan2(s, c)
            co, si = math.cos(th), math.sin(th)
            dx, dy = ax - (co * bx - si * by), ay - (si * bx + co * by)
            last[0], last[1], last[2] = dx, dy, th
    for i in range(4):
        prev[i, 0] = cur[i, 0]
        prev[i, 1] = cur[i, 1]
        prev_paws[i] = paws[i]
    return dx, dy, th, coasted


@jit
def sample(q, paws, prev, prev_paws, has_prev, last, ground, ground_set, ground_out, cst):
    """One 8 ms sample's leg kinematics in one call: the forward kinematics of ``q[:12]``, then
    ``vision.geometry.GroundFeet.update``'s ground points (its state ``ground`` (4, 3), holding
    points once ``ground_set``: each foot whose paw is down moves there; a copy into
    ``ground_out``), then :func:`step`.  Returns (ok, dx, dy, dtheta, coasted); ok False, and
    nothing changed, for a non-finite angle."""
    feet_mm = np.zeros((4, 3))
    if not feet_into(q, cst, feet_mm):
        return False, 0.0, 0.0, 0.0, False
    for i in range(4):
        if paws[i] or not ground_set:
            for c in range(3):
                ground[i, c] = feet_mm[i, c]
    for i in range(4):
        for c in range(3):
            ground_out[i, c] = ground[i, c]
    dx, dy, th, coasted = step(feet_mm, paws, prev, prev_paws, has_prev, last, cst)
    return True, dx, dy, th, coasted


@warm_once(feet, step, sample)
def warm() -> dict:
    """Compile (or load) both kernels with the runtime's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    _, f = feet(np.zeros(15)[:12], CONSTANTS)
    step(f, (True, True, True, True), np.zeros((4, 2)), np.zeros(4, np.bool_), False, np.zeros(3), CONSTANTS)
    sample(np.zeros(15)[:12], (True, False, True, False), np.zeros((4, 2)), np.zeros(4, np.bool_), False, np.zeros(3),
           np.zeros((4, 3)), False, np.zeros((4, 3)), CONSTANTS)
