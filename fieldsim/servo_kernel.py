"""The servo bank's per-step arithmetic: :class:`fieldsim.servo.ServoBank`'s command, step,
load-to-speed and reading loops over the 15 joints, their one source.

Compiled, each method is one call where the numpy bank it replaced made ~15 numpy calls a
physics step on 15-element arrays; under ``ERS7_COMPILED=0`` the same loops run as Python, with
the same bits.  They are the numpy arithmetic they replaced, element by element: subtraction,
multiplication and division are IEEE operations either way, and ``clip`` is numpy's
``min(max(x, lo), hi)`` with its rule that a NaN ``x`` passes through (``_NPY_MAX``/``_NPY_MIN``
in numpy's ``clip.cpp``: ``a`` if ``a`` is NaN, else ``a > b ? a : b``).
``tests/fieldsim/test_servo.py`` checks each against the numpy expressions on random inputs,
NaNs, infinities and signed zeros included, and a whole bank's run against the numpy bank's
recorded digest, compiled and uncompiled.  Compiled once a machine and cached beside this file,
like :mod:`fieldsim.body_kernel`.
"""

from __future__ import annotations

import numpy as np

from ers7.compiled import jit, warm_once  # numba's settings for every kernel (SVML off, cached, no fastmath)


@jit
def clip(x, lo, hi):
    """numpy's ``clip`` of one float: NaN ``x`` passes through (``x != x``: NaN, without a call
    to ``math.isnan``, which costs the interpreter more than the rest)."""
    m = x if (x > lo or x != x) else lo
    return m if (m < hi or m != m) else hi


@jit
def command(setpoint, min_rad, max_rad, clipped, fault):
    """Clamp setpoints to the limits into ``clipped``; ``fault`` marks the changed ones.
    Returns how many changed."""
    n = 0
    for i in range(setpoint.size):
        sp = float(setpoint[i])
        c = clip(sp, float(min_rad[i]), float(max_rad[i]))
        clipped[i] = c
        f = c != sp
        fault[i] = f
        if f:  # not n += f: uncompiled, a numpy bool would make n a numpy integer
            n += 1
    return n


@jit
def step(goal, angle, speed_up, speed_down, block_lo, block_hi, blocking, alpha, dt_s,
         new_angle, velocity, saturated):
    """One servo step (``ServoBank.step`` after the tracking disturbance): the first-order
    response towards ``goal``, capped by the top speeds and, when ``blocking``, the blocks."""
    for i in range(goal.size):
        a = float(angle[i])  # a Python float uncompiled: the arithmetic below on floats, not numpy scalars
        want = (float(goal[i]) - a) * alpha
        move = clip(want, float(speed_down[i]) * -dt_s, float(speed_up[i]) * dt_s)
        new = a + move
        if blocking:
            blocked = clip(new, float(block_lo[i]), float(block_hi[i]))
            saturated[i] = (move != want) | (blocked != new)
        else:  # clipping to +-inf is the identity, and a NaN in new is already one in move != want
            blocked = new
            saturated[i] = move != want
        velocity[i] = (blocked - a) / dt_s
        new_angle[i] = blocked


@jit
def set_load(torque_nm, n, v, inv, w0, speed_up, speed_down, load_nm):
    """Top speeds from the loads (``ServoBank.set_load``'s loop): the first ``n`` torques,
    supply ratio ``v``, ``inv`` = 1 / stall torque; the torques, zero past ``n``, into ``load_nm``."""
    for i in range(w0.size):
        t_nm = float(torque_nm[i]) if i < n else 0.0
        load_nm[i] = t_nm
        t = t_nm * inv
        # moving up the motor must overcome -t (when t < 0); moving down, +t
        f_up = v + t if t < 0.0 else v
        f_dn = v - t if t > 0.0 else v
        f_up = 1.0 if f_up > 1.0 else (f_up if f_up > 0.0 else 0.0)
        f_dn = 1.0 if f_dn > 1.0 else (f_dn if f_dn > 0.0 else 0.0)
        w = float(w0[i])
        speed_up[i] = w * f_up
        speed_down[i] = w * f_dn


@jit
def read_state(angle, noisy, noise, lo, hi, fault, saturated, row):
    """What a frame's ``JointState`` carries (``ServoBank.read_state``): into ``row[1:16]`` the
    angles, plus ``noise`` if ``noisy``, clipped to [lo, hi]; into ``row[16]`` and ``row[17]``
    the fault and saturation masks packed as bit fields (bit i = joint i)."""
    fault_bits = 0
    saturated_bits = 0
    for i in range(angle.size):
        # without noise the angle itself (adding 0.0 would turn a -0.0 into +0.0)
        a = float(angle[i])
        row[1 + i] = clip(a + float(noise[i]) if noisy else a, float(lo[i]), float(hi[i]))
        if fault[i]:
            fault_bits += 1 << i
        if saturated[i]:
            saturated_bits += 1 << i
    row[1 + angle.size] = fault_bits
    row[2 + angle.size] = saturated_bits


@warm_once(command, step, set_load, read_state)
def warm() -> dict:
    """Compile (or load) the kernels with the bank's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    z, b = np.zeros(15), np.zeros(15, dtype=np.bool_)
    command(z, z - 1.0, z + 1.0, np.zeros(15), b.copy())
    step(z, z, z + 1.0, z + 1.0, z - np.inf, z + np.inf, False, 0.5, 0.008, np.zeros(15), np.zeros(15),
         b.copy())
    set_load(z, 12, 1.0, 1.0, z + 1.0, np.zeros(15), np.zeros(15), np.zeros(15))
    read_state(z, True, z, z - 1.0, z + 1.0, b.copy(), b.copy(), np.zeros(18))
