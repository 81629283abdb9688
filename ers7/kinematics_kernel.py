"""Compiled twins of :mod:`ers7.kinematics`' plain-float functions, for the kernels to share.

The body model's step (:mod:`fieldsim.body_kernel`) and the runtime's leg odometry
(:mod:`runtime.odometry_kernel`) both run the legs' forward kinematics and the least-squares
ground plane through the feet on every 8 ms sample.  The functions here are those of
:mod:`ers7.kinematics`, bit for bit (:mod:`fieldsim.body_kernel`'s docstring says how: the same
operations in the same order, the C library's ``sin``/``cos``/``sqrt``/``atan2``, and CPython's
own ``x ** 2`` and ``math.hypot``), compiled by :func:`ers7.compiled.jit`.  Importing this module
imports numba: only a kernel module imports it.
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import kinematics, spec
from ers7.compiled import jit

#: :func:`constants`' layout: per leg (hip x, hip y, x sign, y sign, pad forward, pad down), 24
#: floats, then the upper leg (mm) at ``UPPER`` and 2.0 (the exponent of ``x ** 2``, unknown to
#: the compiler) at ``TWO``; the body kernel's constants begin with the same 25 floats
UPPER, TWO = 24, 25


def constants() -> np.ndarray:
    """The legs' geometry as :func:`feet_into` reads it (passed in at run time, never frozen into
    cached machine code, so a changed ``spec`` cannot meet a stale cache)."""
    return np.array([v for leg in kinematics._FK_LEGS for v in leg] + [spec.UPPER_LEG_MM, 2.0])


# --- CPython's float maths ----------------------------------------------------------------------
@jit
def py_square(x, two):
    """CPython's ``x ** 2`` for a finite float (``float_pow``: the C library's ``pow`` of |x|);
    ``two`` is 2.0, passed in at run time."""
    return math.pow(abs(x), two)


@jit
def _two_prod(x, y):
    """x * y and its exact rounding error (Dekker's split; exact barring underflow)."""
    z = x * y
    c = 134217729.0  # 2**27 + 1
    t = c * x
    xh = t - (t - x)
    xl = x - xh
    t = c * y
    yh = t - (t - y)
    yl = y - yh
    zz = ((xh * yh - z) + xh * yl + xl * yh) + xl * yl
    return z, zz


@jit
def py_hypot(x, y):
    """CPython's ``math.hypot(x, y)`` (``vector_norm`` for two coordinates)."""
    ax, ay = abs(x), abs(y)
    if math.isnan(x) or math.isnan(y):
        if math.isinf(x) or math.isinf(y):
            return math.inf
        return math.nan
    mx = ax if ax > ay else ay
    if math.isinf(mx):
        return mx
    if mx == 0.0:
        return mx
    _, max_e = math.frexp(mx)
    if max_e < -1023:  # pragma: no cover -- subnormal coordinates
        return 2.2250738585072014e-308 * py_hypot(x / 2.2250738585072014e-308, y / 2.2250738585072014e-308)
    scale = math.ldexp(1.0, -max_e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for v in (ax, ay):
        v *= scale
        hi, lo = _two_prod(v, v)
        s = csum + hi            # dl_fast_sum(csum, hi)
        s_lo = hi - (s - csum)
        csum = s
        frac1 += lo
        frac2 += s_lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_prod(-h, h)
    s = csum + hi
    s_lo = hi - (s - csum)
    csum = s
    frac1 += lo
    frac2 += s_lo
    v = csum - 1.0 + (frac1 + frac2)
    h += v / (2.0 * h)
    return h / scale


# --- kinematics ----------------------------------------------------------------------------------
@jit
def feet_into(q, cst, feet):
    """kinematics.foot_positions_list into feet (4, 3); False for a non-finite angle.  ``cst``:
    :func:`constants`, or any vector that begins as it does."""
    for i in range(12):
        if not math.isfinite(q[i]):
            return False
    upper = cst[UPPER]
    for i in range(4):
        hx, hy, sx, sy, pf, pd = cst[6 * i], cst[6 * i + 1], cst[6 * i + 2], cst[6 * i + 3], cst[6 * i + 4], cst[6 * i + 5]
        r, ab, k = q[3 * i], q[3 * i + 1], q[3 * i + 2]
        th = r + k
        ct, st = math.cos(th), math.sin(th)
        u = upper * math.sin(r) + pf * ct + pd * st
        z = -upper * math.cos(r) + pf * st - pd * ct
        feet[i, 0] = hx + sx * u
        feet[i, 1] = hy + sy * (-z * math.sin(ab))
        feet[i, 2] = z * math.cos(ab)
    return True


@jit
def plane_slopes(feet, idx, n, two):
    """kinematics.plane_slopes of feet[idx[:n]]: (ok, a, b)."""
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for j in range(n):
        sx += feet[idx[j], 0]
    for j in range(n):
        sy += feet[idx[j], 1]
    for j in range(n):
        sz += feet[idx[j], 2]
    sx, sy, sz = sx / n, sy / n, sz / n
    xx = xy = yy = xz = yz = 0.0
    for j in range(n):
        x, y, z = feet[idx[j], 0], feet[idx[j], 1], feet[idx[j], 2]
        dx, dy, dz = x - sx, y - sy, z - sz
        xx += dx * dx
        xy += dx * dy
        yy += dy * dy
        xz += dx * dz
        yz += dy * dz
    det = xx * yy - xy * xy
    if not det > 1e-9 * py_square(xx + yy, two):
        return False, 0.0, 0.0
    return True, (xz * yy - yz * xy) / det, (yz * xx - xz * xy) / det


@jit
def ground_axes(a, b):
    """kinematics.ground_axes(a, b): ((up), (forward), (left)) unit vectors in the body frame."""
    n = math.sqrt(a * a + b * b + 1.0)
    ux, uy, uz = -a / n, -b / n, 1.0 / n
    fx, fy, fz = 1.0 - ux * ux, -ux * uy, -ux * uz
    m = math.sqrt(fx * fx + fy * fy + fz * fz)
    fx, fy, fz = fx / m, fy / m, fz / m
    return (ux, uy, uz), (fx, fy, fz), (uy * fz - uz * fy, uz * fx - ux * fz, ux * fy - uy * fx)


@jit
def head_pose(tilt1, pan, tilt2, neck, axis_x, axis_y, axis_z):
    """kinematics.head_pose: the head's origin and its x, y and z axes in the body frame, as
    ((ox, oy, oz), (x...), (y...), (z...)), for the neck's length and the tilt1 axis (mm)."""
    c1, s1 = math.cos(-tilt1), math.sin(-tilt1)
    cp, sp = math.cos(pan), math.sin(pan)
    c2, s2 = math.cos(-tilt2), math.sin(-tilt2)
    a00, a01, a02 = c1 * cp, -c1 * sp, s1
    a10, a11, a12 = sp, cp, 0.0
    a20, a21, a22 = -s1 * cp, s1 * sp, c1
    # A's products with (c2, 0, -s2), (0, 1, 0) and (s2, 0, c2), left to right as there
    x = (a00 * c2 + a01 * 0.0 + a02 * -s2, a10 * c2 + a11 * 0.0 + a12 * -s2, a20 * c2 + a21 * 0.0 + a22 * -s2)
    y = (a00 * 0.0 + a01 * 1.0 + a02 * 0.0, a10 * 0.0 + a11 * 1.0 + a12 * 0.0, a20 * 0.0 + a21 * 1.0 + a22 * 0.0)
    z = (a00 * s2 + a01 * 0.0 + a02 * c2, a10 * s2 + a11 * 0.0 + a12 * c2, a20 * s2 + a21 * 0.0 + a22 * c2)
    return (axis_x + a02 * neck, axis_y + a12 * neck, axis_z + a22 * neck), x, y, z


# --- the legs' inverse kinematics ---------------------------------------------------------------
#: :func:`ik_constants`' columns: one row per leg, the attributes of ``kinematics._LegIK``
IK_FIELDS = ("hip_x", "hip_y", "sx", "sy", "upper", "lower", "gamma", "d_max", "d_min",
             "r_lo", "r_hi", "ab_lo", "ab_hi", "k_lo", "k_hi", "ul2", "two_ul")


def ik_constants() -> np.ndarray:
    """The four legs' IK constants (4, 17) as :func:`leg_ik_into` reads them: ``kinematics._LEG_IK``'s
    values, column by column in :data:`IK_FIELDS` order (passed in at run time, as :func:`constants`)."""
    return np.array([[float(getattr(ik, f)) for f in IK_FIELDS] for ik in kinematics._LEG_IK])


@jit
def _rotator(beta, phi, upper, lower, two_pi):
    rot = beta - math.atan2(lower * math.sin(phi), upper + lower * math.cos(phi))
    if rot > math.pi:
        rot -= two_pi
    elif rot < -math.pi:
        rot += two_pi
    return rot


@jit
def leg_ik_into(targets, out, ik, two_pi):
    """:func:`ers7.kinematics.leg_ik_into`: ``_LegIK.solve`` of each leg's (x, y, z) target in
    ``targets`` (12,) into ``out[0:12]``; returns how many legs were clamped.  ``ik``:
    :func:`ik_constants`; ``two_pi``: ``kinematics._TWO_PI``.  Finite targets only, as there."""
    n = 0
    for leg in range(4):
        (hip_x, hip_y, sx, sy, upper, lower, gamma, d_max, d_min, r_lo, r_hi, ab_lo, ab_hi, k_lo, k_hi, ul2,
         two_ul) = (ik[leg, 0], ik[leg, 1], ik[leg, 2], ik[leg, 3], ik[leg, 4], ik[leg, 5], ik[leg, 6],
                    ik[leg, 7], ik[leg, 8], ik[leg, 9], ik[leg, 10], ik[leg, 11], ik[leg, 12], ik[leg, 13],
                    ik[leg, 14], ik[leg, 15], ik[leg, 16])
        x, y, z = targets[3 * leg], targets[3 * leg + 1], targets[3 * leg + 2]
        clamped = False
        u = sx * (x - hip_x)
        w = sy * (y - hip_y)
        ab = math.atan2(w, -z)
        if ab < ab_lo or ab > ab_hi:
            alt = ab - math.pi if ab > 0.0 else ab + math.pi
            if ab_lo <= alt <= ab_hi:
                ab = alt
            else:
                off_lo = abs(w * math.cos(ab_lo) + z * math.sin(ab_lo))
                off_hi = abs(w * math.cos(ab_hi) + z * math.sin(ab_hi))
                ab = ab_lo if off_lo <= off_hi else ab_hi
                clamped = True
        depth = w * math.sin(ab) - z * math.cos(ab)
        d = py_hypot(u, depth)
        if d > d_max or d < d_min:
            if d < 1e-9:
                u, depth, d = 0.0, 1.0, 1.0
            scale = (d_max if d > d_max else d_min) / d
            u, depth, d = u * scale, depth * scale, d * scale
            clamped = True
        c = (d * d - ul2) / two_ul
        c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)
        fold = math.acos(c)
        beta = math.atan2(u, depth)
        done = False
        rot, knee = 0.0, 0.0
        for branch in range(2):  # folded (knee = fold - gamma) first, then extended
            phi = fold if branch == 0 else -fold
            knee = phi - gamma
            if knee > k_hi or knee < k_lo:
                continue
            rot = _rotator(beta, phi, upper, lower, two_pi)
            if r_lo <= rot <= r_hi:
                done = True
                break
        if not done:
            phi = fold
            knee = phi - gamma
            if knee > k_hi:
                knee, phi = k_hi, gamma + k_hi
            rot = _rotator(beta, phi, upper, lower, two_pi)
            rot = r_lo if rot < r_lo else (r_hi if rot > r_hi else rot)
            clamped = True
        out[3 * leg] = rot
        out[3 * leg + 1] = ab
        out[3 * leg + 2] = knee
        n += clamped
    return n
