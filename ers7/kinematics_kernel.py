"""The legs' and the head's kinematics as kernels: :mod:`ers7.kinematics`' arithmetic, its one source.

The body model's step (:mod:`fieldsim.body_kernel`), the runtime's leg odometry
(:mod:`runtime.odometry_kernel`), the gait engine and the camera poses all run the legs' forward
and inverse kinematics, the least-squares ground plane through the feet, or the head's pose, on
every 8 ms sample; :mod:`ers7.kinematics`' plain-float functions call these too.  Compiled by
:func:`ers7.compiled.jit`, or plain Python under ``ERS7_COMPILED=0``, with the same bits
(:mod:`fieldsim.body_kernel`'s docstring says how: the same operations in the same order, the C
library's ``sin``/``cos``/``sqrt``/``atan2``, and CPython's own ``x ** 2`` and ``math.hypot``).
Inputs are read once into local ``float`` s (numba types them the same; as Python, the arithmetic
is then on Python floats, several times faster than on numpy scalars), and the kernels' vectors
and scratch tables are lists uncompiled (:func:`vector`, :func:`scratch`, below).
``tests/ers7/test_kinematics_kernel.py`` holds them to the recorded results of the plain-float
functions they replaced.  Importing this module imports numba unless ``ERS7_COMPILED=0``.
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import compiled, spec
from ers7.compiled import jit

#: Per leg (:data:`ers7.spec.LEGS` order): hip x, hip y (mm), fore/aft and left/right mirror
#: signs, the lower leg's pad vector (forward, down, mm) at knee = 0
FK_LEGS = tuple((spec.HIP_X_MM * sx, spec.HIP_Y_MM * sy, sx, sy, float(pad[0]), float(pad[1]))
                for sx, sy, pad in zip((1.0, 1.0, -1.0, -1.0), (1.0, -1.0, 1.0, -1.0),
                                       (spec.FRONT_LOWER_LEG_MM, spec.FRONT_LOWER_LEG_MM,
                                        spec.HIND_LOWER_LEG_MM, spec.HIND_LOWER_LEG_MM)))
TWO_PI = 2.0 * math.pi

#: :func:`constants`' layout: per leg :data:`FK_LEGS`' six floats, 24 in all, then the upper leg
#: (mm) at ``UPPER`` and 2.0 (the exponent of ``x ** 2``, unknown to the compiler) at ``TWO``;
#: the body kernel's constants begin with the same 25 floats
UPPER, TWO = 24, 25


def constants() -> np.ndarray:
    """The legs' geometry as :func:`feet_into` reads it (passed in at run time, never frozen into
    cached machine code, so a changed ``spec`` cannot meet a stale cache)."""
    return np.array([v for leg in FK_LEGS for v in leg] + [spec.UPPER_LEG_MM, 2.0])


# --- the kernels' vectors and tables, as each way of running them reads them fastest ------------
# Compiled, numpy arrays; under ERS7_COMPILED=0 Python lists of Python floats, which the
# interpreter indexes and computes with several times faster than an array's numpy scalars.  A
# kernel reads and writes them as v[i] and t[i][j], which mean the same values either way.

def vector(a: np.ndarray):
    """A float vector a kernel reads (constants, parameters, state): the array itself compiled,
    its list uncompiled."""
    return a if compiled.ENABLED else a.tolist()


def rows(pts):
    """Points (n, 3) or any table of floats a kernel reads as ``t[i][j]``: a C-ordered float64
    array compiled; uncompiled, ``pts`` itself (any sequence of sequences)."""
    return np.ascontiguousarray(pts, dtype=np.float64) if compiled.ENABLED else pts


def as_lists(t) -> list:
    """A table a kernel filled (:func:`scratch`) as a list of lists of Python floats."""
    return t.tolist() if isinstance(t, np.ndarray) else t


def indices(n: int):
    """0 .. n - 1 as a kernel's index vector (int64 array compiled, a list uncompiled)."""
    return np.arange(n) if compiled.ENABLED else list(range(n))


def _scratch(n, m):
    return np.empty((n, m))


def _scratch_vector(n):
    return np.empty(n)


def _scratch_ints(n):
    return np.empty(n, dtype=np.int64)


def _scratch_bools(n):
    return np.zeros(n, dtype=np.bool_)


#: a kernel's scratch tables and vectors: (n, m) floats, n floats, n integers, n booleans (False)
scratch = jit(_scratch) if compiled.ENABLED else (lambda n, m: [[0.0] * m for _ in range(n)])
scratch_vector = jit(_scratch_vector) if compiled.ENABLED else (lambda n: [0.0] * n)
scratch_ints = jit(_scratch_ints) if compiled.ENABLED else (lambda n: [0] * n)
scratch_bools = jit(_scratch_bools) if compiled.ENABLED else (lambda n: [False] * n)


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


def _py_hypot(x, y):
    """CPython's ``math.hypot(x, y)`` (``vector_norm`` for two coordinates), for numba, whose
    ``math.hypot`` is the C library's."""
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


#: CPython's ``math.hypot``: compiled, :func:`_py_hypot`; as Python, ``math.hypot`` itself (the
#: reference the compiled one is tested against, and 20x faster there than the algorithm in Python)
py_hypot = jit(_py_hypot) if compiled.ENABLED else math.hypot


# --- kinematics ----------------------------------------------------------------------------------
@jit
def feet_into(q, cst, feet):
    """kinematics.foot_positions_list into feet (4, 3); False for a non-finite angle.  ``cst``:
    :func:`constants`, or any vector that begins as it does."""
    for i in range(12):
        if not math.isfinite(q[i]):
            return False
    upper = float(cst[UPPER])
    for i in range(4):
        hx, hy, sx, sy = float(cst[6 * i]), float(cst[6 * i + 1]), float(cst[6 * i + 2]), float(cst[6 * i + 3])
        pf, pd = float(cst[6 * i + 4]), float(cst[6 * i + 5])
        r, ab, k = float(q[3 * i]), float(q[3 * i + 1]), float(q[3 * i + 2])
        th = r + k
        ct, st = math.cos(th), math.sin(th)
        u = upper * math.sin(r) + pf * ct + pd * st
        z = -upper * math.cos(r) + pf * st - pd * ct
        f = feet[i]
        f[0] = hx + sx * u
        f[1] = hy + sy * (-z * math.sin(ab))
        f[2] = z * math.cos(ab)
    return True


@jit
def plane_slopes(feet, idx, n, two):
    """kinematics.plane_slopes of feet[idx[:n]]: (ok, a, b)."""
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for j in range(n):
        sx += float(feet[idx[j]][0])
    for j in range(n):
        sy += float(feet[idx[j]][1])
    for j in range(n):
        sz += float(feet[idx[j]][2])
    sx, sy, sz = sx / n, sy / n, sz / n
    xx = xy = yy = xz = yz = 0.0
    for j in range(n):
        x, y, z = float(feet[idx[j]][0]), float(feet[idx[j]][1]), float(feet[idx[j]][2])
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
    a, b = float(a), float(b)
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
    tilt1, pan, tilt2 = float(tilt1), float(pan), float(tilt2)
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
#: :func:`ik_constants`' columns: one row per leg
IK_FIELDS = ("hip_x", "hip_y", "sx", "sy", "upper", "lower", "gamma", "d_max", "d_min",
             "r_lo", "r_hi", "ab_lo", "ab_hi", "k_lo", "k_hi", "ul2", "two_ul")


def _ik_row(leg: int) -> tuple[float, ...]:
    """One leg's IK constants in :data:`IK_FIELDS` order.  The lower link is the straight
    knee-to-pad vector, ``gamma`` its angle from the shin; the hip-to-foot distance spans
    [d(knee_max), d(-gamma)] on the folded branch: d^2 = U^2 + L^2 + 2UL cos(gamma + knee)."""
    base = 3 * leg
    hip_x, hip_y, sx, sy, a, b = FK_LEGS[leg]
    upper = spec.UPPER_LEG_MM
    lower = math.hypot(a, b)
    gamma = math.atan2(a, b)
    k_lo, k_hi = spec.JOINT_MIN_RAD[base + 2], spec.JOINT_MAX_RAD[base + 2]
    ul2 = upper ** 2 + lower ** 2
    two_ul = 2.0 * upper * lower
    k_fold = min(k_hi, math.pi - gamma)
    d_min = math.sqrt(ul2 + two_ul * math.cos(gamma + k_fold))
    return (hip_x, hip_y, sx, sy, upper, lower, gamma, upper + lower, d_min,
            spec.JOINT_MIN_RAD[base], spec.JOINT_MAX_RAD[base], spec.JOINT_MIN_RAD[base + 1],
            spec.JOINT_MAX_RAD[base + 1], k_lo, k_hi, ul2, two_ul)


def ik_constants():
    """The four legs' IK constants (4, 17) as :func:`leg_ik_into` reads them, column by column in
    :data:`IK_FIELDS` order (passed in at run time, as :func:`constants`): an array compiled;
    under ``ERS7_COMPILED=0`` a list of rows of Python floats, which the interpreter reads ~3x
    faster (the kernel reads ``ik[leg][column]``, the same values either way)."""
    ik = np.array([_ik_row(leg) for leg in range(4)], dtype=np.float64)
    return ik if compiled.ENABLED else ik.tolist()


@jit
def _rotator(beta, phi, upper, lower, two_pi):
    """Rotator angle putting the foot at direction ``beta`` for relative link angle ``phi``."""
    rot = beta - math.atan2(lower * math.sin(phi), upper + lower * math.cos(phi))
    if rot > math.pi:
        rot -= two_pi
    elif rot < -math.pi:
        rot += two_pi
    return rot


@jit
def leg_ik(leg, x, y, z, ik, two_pi):
    """:func:`ers7.kinematics.leg_ik_one`'s solve: (rotator, abductor, knee, clamped) in rad for
    leg ``leg``'s foot target (x, y, z) mm in the body frame.  ``ik``: :func:`ik_constants`;
    ``two_pi``: :data:`TWO_PI`.  Finite targets only.

    The abductor is the angle of the foot about the body x axis seen from the J1 axis; the rest
    is a planar two-link problem in the leg's sagittal plane, the lower link pointing at
    ``phi = knee + gamma`` from the upper leg.  The folded branch (``phi >= 0``) covers the whole
    workspace; the extended one is used only when the folded one needs a rotator beyond its
    limits.  A target out of reach or beyond a joint limit is clamped (``clamped`` True)."""
    c = ik[leg]
    hip_x, hip_y, sx, sy, upper, lower, gamma, d_max, d_min = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8]
    r_lo, r_hi, ab_lo, ab_hi, k_lo, k_hi, ul2, two_ul = c[9], c[10], c[11], c[12], c[13], c[14], c[15], c[16]
    x, y, z = float(x), float(y), float(z)
    clamped = False
    u = sx * (x - hip_x)          # along the leg's own 'forward'
    w = sy * (y - hip_y)          # outward from the J1 axis
    ab = math.atan2(w, -z)        # FK: w = rho sin(ab), z = -rho cos(ab)
    if ab < ab_lo or ab > ab_hi:
        # the same plane with the foot above the J1 axis (rotator beyond 90 degrees)
        alt = ab - math.pi if ab > 0.0 else ab + math.pi
        if ab_lo <= alt <= ab_hi:
            ab = alt
        else:  # out of the abductor's range: the limit whose plane passes nearer the target
            off_lo = abs(w * math.cos(ab_lo) + z * math.sin(ab_lo))
            off_hi = abs(w * math.cos(ab_hi) + z * math.sin(ab_hi))
            ab = ab_lo if off_lo <= off_hi else ab_hi
            clamped = True
    depth = w * math.sin(ab) - z * math.cos(ab)  # in-plane depth below the J1 axis
    d = py_hypot(u, depth)
    if d > d_max or d < d_min:
        if d < 1e-9:  # on the J1 axis: no direction, so reach straight down
            u, depth, d = 0.0, 1.0, 1.0
        scale = (d_max if d > d_max else d_min) / d
        u, depth, d = u * scale, depth * scale, d * scale
        clamped = True
    c = (d * d - ul2) / two_ul
    c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)  # rounding at the workspace edge
    fold = math.acos(c)
    beta = math.atan2(u, depth)  # target direction from straight down
    for branch in range(2):  # folded (knee = fold - gamma) first, then extended
        phi = fold if branch == 0 else -fold
        knee = phi - gamma
        if knee > k_hi or knee < k_lo:
            continue
        rot = _rotator(beta, phi, upper, lower, two_pi)
        if r_lo <= rot <= r_hi:
            return rot, ab, knee, clamped
    phi = fold
    knee = phi - gamma
    if knee > k_hi:
        knee, phi = k_hi, gamma + k_hi
    rot = _rotator(beta, phi, upper, lower, two_pi)
    rot = r_lo if rot < r_lo else (r_hi if rot > r_hi else rot)
    return rot, ab, knee, True


@jit
def leg_ik_into(targets, out, ik, two_pi):
    """:func:`ers7.kinematics.leg_ik_into`: :func:`leg_ik` of each leg's (x, y, z) target in
    ``targets`` (12,) into ``out[0:12]``; returns how many legs were clamped.  ``ik``:
    :func:`ik_constants`; ``two_pi``: :data:`TWO_PI`.  Finite targets only."""
    n = 0
    for leg in range(4):
        rot, ab, knee, clamped = leg_ik(leg, targets[3 * leg], targets[3 * leg + 1], targets[3 * leg + 2], ik,
                                        two_pi)
        out[3 * leg] = rot
        out[3 * leg + 1] = ab
        out[3 * leg + 2] = knee
        if clamped:  # not n += clamped: the count stays a Python int uncompiled
            n += 1
    return n
