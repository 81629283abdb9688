"""The body model's physics step: :class:`fieldsim.body.BodyModel`'s arithmetic, its one source.

One call per physics step (8 ms) runs the whole of :meth:`BodyModel.step` -- the leg forward
kinematics, attitude, support, vertical motion, stance-foot locomotion, traction, balance and
falls, accelerometer and joint loads -- on a float64 state vector.  ``fieldsim/body.py`` holds
the model's description and its modelling assumptions; this module holds its arithmetic only.

Compiled by numba (:func:`ers7.compiled.jit`), or run as plain Python under ``ERS7_COMPILED=0``;
the two give the same bits (issue 10: compiled kernels must leave reports unchanged):

* without ``fastmath`` LLVM neither reassociates nor fuses a multiply and an add, so every
  expression is the IEEE operations Python does, in the same order;
* ``sin``, ``cos``, ``atan2``, ``exp`` and ``sqrt`` are the C library's, as CPython's ``math``
  calls them (Intel SVML is off, so no loop is vectorised onto other maths);
* ``x ** 2`` is written :func:`~ers7.kinematics_kernel.py_square`, CPython's: the C library's
  ``pow(|x|, 2.0)``, which is not ``x * x`` (they differ in ~0.1 % of doubles on glibc).  The
  exponent is read from the constants vector at run time, so LLVM cannot rewrite it;
* ``math.hypot`` is written :func:`~ers7.kinematics_kernel.py_hypot`: compiled, CPython's own
  algorithm (numba's would be the C library's); run as Python, CPython's ``math.hypot`` itself;
* sums add left to right from 0, a minimum keeps the first smallest, the sort is stable.

Run as Python it should not cost much more than the plain-float model it replaced (the vcan
suite's VM runs the whole stack so): every value is read as a Python ``float`` (``float()`` of a
float64 is nothing to numba), and the vectors and scratch tables are lists under
``ERS7_COMPILED=0`` (:func:`ers7.kinematics_kernel.vector`, :func:`~ers7.kinematics_kernel.scratch`),
indexed ``v[i]`` and ``t[i][j]`` as arrays are compiled.

The model's recorded trajectory (``tests/fieldsim/test_body_kernel.py``: the digest of the
plain-Python model this replaced, at ae0fd9a) is reproduced compiled and, in a subprocess, with
``ERS7_COMPILED=0``; ``benchmarks/RESULTS.md`` records the scenario fingerprints.

The first compiled call compiles (a few seconds) and caches the machine code beside this file
(``__pycache__``); later processes load it (:func:`warm` reports which, and how long).
"""

from __future__ import annotations

import math

import numpy as np

from ers7 import compiled, spec
from ers7 import kinematics_kernel as kk
from ers7.compiled import jit, warm_once  # numba's settings for every kernel (SVML off, cached, no fastmath)
from ers7.kinematics_kernel import feet_into as _feet
from ers7.kinematics_kernel import plane_slopes as _plane_slopes
from ers7.kinematics_kernel import py_hypot, py_square  # noqa: F401 -- py_hypot: tests call it here

from . import ers7_shape as shape

# --- layouts ------------------------------------------------------------------------------------
# state vector
A, B, SETTLED, HEIGHT, VZ, VX, VY, WZ, UNSTABLE, FALLEN, FALLEN_S, FALL_SIDE, FALLS = range(13)
PREV = 13        # per foot i: 13 + 3 i = in contact last step (1.0), then its horizontal x, y
BASIS = 25       # up, heading, left: 9 floats
N_STATE = 34
# parameters (BodyParams, in this order)
PARAM_NAMES = ("contact_band_mm", "attitude_band_mm", "mu", "slip_residual_mm", "single_foot_traction",
               "stability_margin_mm", "fall_after_s", "max_tilt_rad", "get_up_after_s", "air_damping_per_s")
# constants: per leg (hip x, hip y, x sign, y sign, pad forward, pad down) 24 floats, then upper
# leg, gravity mm/s^2, gravity m/s^2, weight N, COM x, y, z, torso half width, and 2.0 (the
# exponent of x ** 2, unknown to the compiler), then the foot pad's radius
N_CONST = 34
#: index of the foot pad's radius in :func:`constants`: the feet are pad centres, and a pad (a
#: sphere, ``spec.FOOT_DIAMETER_MM``) touches the floor one radius below its centre whatever the tilt
PAD_RADIUS = 33
# the output vector's layout, by name (fieldsim.body.BodyStep's fields, in its order): the feet
# 0-11 (x, y, z a leg), contacts 12-15, height, pitch, roll, velocity (vx, vy), yaw rate, the
# accelerometer (x, y, z), airborne, fallen, COM outside, then the 12 joint loads
OUT_FEET, OUT_CONTACTS, OUT_HEIGHT, OUT_PITCH, OUT_ROLL = 0, 12, 16, 17, 18
OUT_VELOCITY, OUT_YAW_RATE, OUT_ACCEL, OUT_AIRBORNE, OUT_FALLEN, OUT_COM_OUTSIDE = 19, 21, 22, 25, 26, 27
OUT_LOADS = 28
N_OUT = 40


def constants() -> np.ndarray:
    """The ERS-7's geometry and gravity as the kernel reads them (passed in, never frozen into
    the cached machine code, so a changed ``spec`` cannot meet a stale cache)."""
    legs = [v for leg in kk.FK_LEGS for v in leg]
    c = legs + [spec.UPPER_LEG_MM, spec.GRAVITY_MM_S2, spec.GRAVITY_M_S2,
                spec.BODY_MASS_KG * spec.GRAVITY_M_S2, *shape.COM_BODY_MM, shape.TORSO_HALF_WIDTH_MM, 2.0,
                spec.FOOT_DIAMETER_MM / 2]
    assert len(c) == N_CONST
    return np.array(c, dtype=np.float64)


# --- pieces of the step (BodyModel's methods of the same names) ---------------------------------
@jit
def _basis(st, a, b):
    k = 1.0 / math.sqrt(1.0 + a * a + b * b)
    nx, ny, nz = -a * k, -b * k, k
    hx, hy, hz = 1.0 - nx * nx, -nx * ny, -nx * nz
    m = 1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
    hx, hy, hz = hx * m, hy * m, hz * m
    lx, ly, lz = ny * hz - nz * hy, nz * hx - nx * hz, nx * hy - ny * hx
    st[BASIS], st[BASIS + 1], st[BASIS + 2] = nx, ny, nz
    st[BASIS + 3], st[BASIS + 4], st[BASIS + 5] = hx, hy, hz
    st[BASIS + 6], st[BASIS + 7], st[BASIS + 8] = lx, ly, lz


@jit
def _plane3(feet, i, j, k):
    """body._plane3 of feet i, j, k: (ok, a, b)."""
    x0, y0, z0 = float(feet[i][0]), float(feet[i][1]), float(feet[i][2])
    ux, uy, uz = float(feet[j][0]) - x0, float(feet[j][1]) - y0, float(feet[j][2]) - z0
    vx, vy, vz = float(feet[k][0]) - x0, float(feet[k][1]) - y0, float(feet[k][2]) - z0
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    if abs(nz) < 1e-6 * (abs(nx) + abs(ny) + 1e-9) or abs(nz) < 1e-9:
        return False, 0.0, 0.0
    return True, -nx / nz, -ny / nz


@jit
def _outside_distance(px, py, poly, n):
    """body._outside_distance of point (px, py) and the convex polygon poly[:n] (n, 2)."""
    if n == 0:
        return math.inf
    if n == 1:
        return py_hypot(px - float(poly[0][0]), py - float(poly[0][1]))
    n_edges = 1 if n == 2 else n
    if n >= 3:
        area = 0.0
        for e in range(n):
            f = (e + 1) % n
            ax, ay, bx, by = float(poly[e][0]), float(poly[e][1]), float(poly[f][0]), float(poly[f][1])
            area += ax * by - bx * ay
        sign = 1.0 if area >= 0 else -1.0
        inside = True
        for e in range(n):
            f = (e + 1) % n
            ax, ay, bx, by = float(poly[e][0]), float(poly[e][1]), float(poly[f][0]), float(poly[f][1])
            if not sign * ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) >= 0:
                inside = False
                break
        if inside:
            return 0.0
    best = math.inf
    for e in range(n_edges):
        f = (e + 1) % n
        ax, ay, bx, by = float(poly[e][0]), float(poly[e][1]), float(poly[f][0]), float(poly[f][1])
        ex, ey = bx - ax, by - ay
        L2 = ex * ex + ey * ey
        if L2 == 0:
            t = 0.0
        else:
            t = ((px - ax) * ex + (py - ay) * ey) / L2
            t = t if t < 1.0 else 1.0  # min(1.0, t)
            t = t if t > 0.0 else 0.0  # max(0.0, t)
        d = py_hypot(px - ax - t * ex, py - ay - t * ey)
        if d < best:
            best = d
    return best


@jit
def _gaps(feet, a, b, gaps):
    """Each foot's gap above the plane, and the smallest (min: the first smallest)."""
    c = 0.0
    for i in range(4):
        g = float(feet[i][2]) - a * float(feet[i][0]) - b * float(feet[i][1])
        gaps[i] = g
        if i == 0 or g < c:
            c = g
    return c


@jit
def _attitude(st, pp, cst, feet, gaps):
    """BodyModel._attitude (with _attitude_feet and _fit_attitude): fits st[A], st[B]; returns c."""
    c = _gaps(feet, st[A], st[B], gaps)
    cand = kk.scratch_ints(4)
    n = 0
    for i in range(4):
        if gaps[i] - c <= pp[1]:
            cand[n] = i
            n += 1
    if n < 3:
        order = kk.scratch_ints(4)  # stable sort of range(4) by gap (insertion)
        for i in range(4):
            j = i
            while j > 0 and gaps[order[j - 1]] > gaps[i]:
                order[j] = order[j - 1]
                j -= 1
            order[j] = i
        if n == 1:
            cand[0], cand[1] = order[0], order[1]
            n = 2
        if n == 2:
            seg = kk.scratch(2, 2)
            seg[0][0], seg[0][1] = feet[cand[0]][0], feet[cand[0]][1]
            seg[1][0], seg[1][1] = feet[cand[1]][0], feet[cand[1]][1]
            if _outside_distance(cst[28], cst[29], seg, 2) > pp[5]:
                cand[0], cand[1], cand[2] = order[0], order[1], order[2]
                n = 3
    if n >= 2:
        if n >= 3:
            if n == 3:
                ok, a, b = _plane3(feet, cand[0], cand[1], cand[2])
            else:
                ok, a, b = _plane_slopes(feet, cand, n, cst[32])
            if ok:
                st[A], st[B] = a, b
        else:
            i, j = cand[0], cand[1]
            x1, y1, z1 = float(feet[i][0]), float(feet[i][1]), float(feet[i][2])
            x2, y2, z2 = float(feet[j][0]), float(feet[j][1]), float(feet[j][2])
            dx, dy, dz = x2 - x1, y2 - y1, z2 - z1
            d2 = dx * dx + dy * dy
            if d2 > 900.0:  # feet closer than 30 mm say nothing about attitude
                lam = (dz - (st[A] * dx + st[B] * dy)) / d2
                st[A] += lam * dx
                st[B] += lam * dy
        c = _gaps(feet, st[A], st[B], gaps)
    return c


@jit
def _rigid_fit(cur, prev, n):
    """BodyModel._rigid_fit of n (x, y) rows: (dx, dy, dtheta, rms residual)."""
    cxc = 0.0
    cyc = 0.0
    cxp = 0.0
    cyp = 0.0
    for j in range(n):
        cxc += float(cur[j][0])
    for j in range(n):
        cyc += float(cur[j][1])
    for j in range(n):
        cxp += float(prev[j][0])
    for j in range(n):
        cyp += float(prev[j][1])
    cxc, cyc, cxp, cyp = cxc / n, cyc / n, cxp / n, cyp / n
    if n == 1:
        return cxp - cxc, cyp - cyc, 0.0, 0.0
    s_dot = s_cross = 0.0
    for j in range(n):
        ux, uy = float(cur[j][0]) - cxc, float(cur[j][1]) - cyc
        vx, vy = float(prev[j][0]) - cxp, float(prev[j][1]) - cyp
        s_dot += ux * vx + uy * vy
        s_cross += ux * vy - uy * vx
    th = math.atan2(s_cross, s_dot)
    cth, sth = math.cos(th), math.sin(th)
    dx = cxp - (cth * cxc - sth * cyc)
    dy = cyp - (sth * cxc + cth * cyc)
    r2 = 0.0
    for j in range(n):
        ux, uy, vx, vy = float(cur[j][0]), float(cur[j][1]), float(prev[j][0]), float(prev[j][1])
        ex = cth * ux - sth * uy + dx - vx
        ey = sth * ux + cth * uy + dy - vy
        r2 += ex * ex + ey * ey
    return dx, dy, th, math.sqrt(r2 / n)


@jit
def _planar_velocity(st, pp, cst, horiz, contacts, airborne, vz_prev, dt_s, mu):
    """BodyModel._planar_velocity (with _friction_cap): (vx, vy, yaw rate)."""
    vx0, vy0, wz0 = st[VX], st[VY], st[WZ]
    cur = kk.scratch(4, 2)
    prev = kk.scratch(4, 2)
    n = 0
    for i in range(4):
        if contacts[i] and st[PREV + 3 * i] != 0.0:
            cur[n][0], cur[n][1] = horiz[i][0], horiz[i][1]
            prev[n][0], prev[n][1] = st[PREV + 3 * i + 1], st[PREV + 3 * i + 2]
            n += 1
    if airborne or n == 0:
        damp = math.exp(-pp[9] * dt_s)
        return vx0 * damp, vy0 * damp, wz0 * damp
    dx, dy, dth, resid = _rigid_fit(cur, prev, n)
    if n == 1:
        traction = pp[4]
        dth = 0.0
    else:
        traction = 1.0 / (1.0 + py_square(resid * pp[2] / (pp[3] * mu), cst[32]))
    inv = traction / dt_s
    keep = 1.0 - traction
    ddx = dx * inv + keep * vx0 - vx0
    ddy = dy * inv + keep * vy0 - vy0
    dw = dth * inv + keep * wz0 - wz0
    # the feet's friction (BodyModel._friction_cap)
    g_mm = cst[25]
    load_g = 1.0 + (st[VZ] - vz_prev) / (dt_s * g_mm)
    load_g = load_g if load_g > 0.0 else 0.0  # max(0.0, load_g)
    amax = mu * g_mm * load_g * dt_s
    dv = py_hypot(ddx, ddy)
    if dv > amax:
        ddx, ddy = ddx * amax / dv, ddy * amax / dv
    wmax = amax / 100.0
    dw = wmax if dw > wmax else (-wmax if dw < -wmax else dw)
    return vx0 + ddx, vy0 + ddy, wz0 + dw


@jit
def _fall(st, side, out):
    st[FALLEN] = 1.0
    st[FALLS] += 1.0
    st[FALLEN_S] = 0.0
    st[FALL_SIDE] = 1.0 if side >= 0 else -1.0
    st[VX] = st[VY] = st[WZ] = st[VZ] = 0.0
    st[UNSTABLE] = 0.0
    for j in range(12):
        out[OUT_LOADS + j] = 0.0


@jit
def _lying(st, pp, cst, dt_s, out):
    """BodyModel._lying: the robot on its side."""
    st[FALLEN_S] += dt_s
    if st[FALLEN_S] >= pp[8]:
        # scripted get-up: it stands back on its feet where it lies
        st[FALLEN] = 0.0
        st[SETTLED] = 0.0
        for i in range(4):
            st[PREV + 3 * i] = 0.0
    g = cst[26]
    lying_on = st[FALL_SIDE]
    roll = -lying_on * math.pi / 2
    for i in range(4):
        out[OUT_CONTACTS + i] = 0.0
    out[OUT_HEIGHT], out[OUT_PITCH], out[OUT_ROLL] = cst[31], 0.0, roll
    out[OUT_VELOCITY] = out[OUT_VELOCITY + 1] = out[OUT_YAW_RATE] = 0.0
    out[OUT_ACCEL], out[OUT_ACCEL + 1], out[OUT_ACCEL + 2] = 0.0, -lying_on * g, 0.0
    out[OUT_AIRBORNE], out[OUT_FALLEN], out[OUT_COM_OUTSIDE] = 0.0, 1.0, 0.0


@jit
def step(q, dt_s, mu, st, pp, cst, out):
    """One body step (BodyModel.step) on state ``st``; writes ``out``.  Returns 1 when an angle
    is not finite (nothing changed), else 0."""
    feet = kk.scratch(4, 3)
    if not _feet(q, cst, feet):
        return 1
    for i in range(4):
        at = OUT_FEET + 3 * i
        out[at], out[at + 1], out[at + 2] = float(feet[i][0]), float(feet[i][1]), float(feet[i][2])
    if st[FALLEN] != 0.0:
        for j in range(12):
            out[OUT_LOADS + j] = 0.0
        _lying(st, pp, cst, dt_s, out)
        return 0
    if st[SETTLED] == 0.0:  # BodyModel._settle
        idx = kk.scratch_ints(4)
        for i in range(4):
            idx[i] = i
        ok, a, b = _plane_slopes(feet, idx, 4, cst[32])
        st[A], st[B] = (a, b) if ok else (0.0, 0.0)
        c = 0.0
        for i in range(4):
            g = float(feet[i][2]) - st[A] * float(feet[i][0]) - st[B] * float(feet[i][1])
            if i == 0 or g < c:
                c = g
        # the origin's distance from the plane of the lowest pad centres, plus a pad radius
        st[HEIGHT] = -c / math.sqrt(1 + py_square(st[A], cst[32]) + py_square(st[B], cst[32])) + cst[PAD_RADIUS]
        st[SETTLED] = 1.0
    gaps = kk.scratch_vector(4)
    c = _attitude(st, pp, cst, feet, gaps)
    vz_prev = st[VZ]
    # BodyModel._vertical
    a, b = st[A], st[B]
    h_kin = -c / math.sqrt(1.0 + a * a + b * b) + cst[PAD_RADIUS]  # pads touch one radius below their centres
    band = pp[0]
    g_mm = cst[25]
    h_free = st[HEIGHT] + vz_prev * dt_s - 0.5 * g_mm * dt_s * dt_s
    contacts = kk.scratch_bools(4)
    if h_free > h_kin:
        airborne = True
        h = h_free
        st[VZ] = vz_prev - g_mm * dt_s
    else:
        airborne = False
        h = h_kin
        st[VZ] = (h_kin - st[HEIGHT]) / dt_s
        for i in range(4):
            contacts[i] = gaps[i] - c <= band
    st[HEIGHT] = h

    _basis(st, st[A], st[B])
    nx, ny, nz = st[BASIS], st[BASIS + 1], st[BASIS + 2]
    fx, fy, fz = st[BASIS + 3], st[BASIS + 4], st[BASIS + 5]
    lx, ly, lz = st[BASIS + 6], st[BASIS + 7], st[BASIS + 8]
    horiz = kk.scratch(4, 2)
    for i in range(4):
        x, y, z = float(feet[i][0]), float(feet[i][1]), float(feet[i][2])
        horiz[i][0] = x * fx + y * fy + z * fz
        horiz[i][1] = x * lx + y * ly + z * lz

    vx0, vy0 = st[VX], st[VY]
    tx, ty, tw = _planar_velocity(st, pp, cst, horiz, contacts, airborne, vz_prev, dt_s, mu)
    st[VX], st[VY], st[WZ] = tx, ty, tw
    for i in range(4):
        st[PREV + 3 * i] = 1.0 if contacts[i] else 0.0
        st[PREV + 3 * i + 1], st[PREV + 3 * i + 2] = float(horiz[i][0]), float(horiz[i][1])

    # BodyModel._joint_loads
    n_c = 0
    for i in range(4):
        if contacts[i]:  # not n_c += contacts[i]: uncompiled, a numpy bool makes a numpy integer
            n_c += 1
    for j in range(12):
        out[OUT_LOADS + j] = 0.0
    if n_c > 0:
        f = cst[27] / n_c * 1e-3  # N per mm of lever -> N m
        L1 = cst[24]
        for i in range(4):
            if not contacts[i]:
                continue
            sx, sy, pf, pd = cst[6 * i + 2], cst[6 * i + 3], cst[6 * i + 4], cst[6 * i + 5]
            r, ab, k = float(q[3 * i]), float(q[3 * i + 1]), float(q[3 * i + 2])
            sr, cr = math.sin(r), math.cos(r)
            s_t, c_t = math.sin(r + k), math.cos(r + k)
            sa, ca = math.sin(ab), math.cos(ab)
            z = -L1 * cr + pf * s_t - pd * c_t
            du_k = -pf * s_t + pd * c_t
            dz_k = pf * c_t + pd * s_t
            du_r, dz_r = du_k + L1 * cr, dz_k + L1 * sr
            out[OUT_LOADS + 3 * i] = f * (nx * sx * du_r - ny * sy * dz_r * sa + nz * dz_r * ca)
            out[OUT_LOADS + 3 * i + 1] = f * (-ny * sy * z * ca - nz * z * sa)
            out[OUT_LOADS + 3 * i + 2] = f * (nx * sx * du_k - ny * sy * dz_k * sa + nz * dz_k * ca)

    pitch = math.atan2(-nx, nz)  # nose-down positive: up tilts back in the body frame
    roll = math.atan2(ny, nz)  # right side down positive

    # BodyModel._balance
    cx, cy, cz = cst[28], cst[29], cst[30]
    com_x = cx * fx + cy * fy + cz * fz
    com_y = cx * lx + cy * ly + cz * lz
    support = kk.scratch(4, 2)
    n_s = 0
    for i in (0, 2, 3, 1):  # body._CCW
        if contacts[i]:
            support[n_s][0], support[n_s][1] = horiz[i][0], horiz[i][1]
            n_s += 1
    outside = 0.0 if airborne else _outside_distance(com_x, com_y, support, n_s)
    if outside > pp[5]:
        st[UNSTABLE] += dt_s
    else:
        st[UNSTABLE] = 0.0
    tilt = abs(pitch) if not abs(roll) > abs(pitch) else abs(roll)
    if st[UNSTABLE] > pp[6] or tilt > pp[7]:
        if n_s:
            s_y = 0.0
            for j in range(n_s):
                s_y += support[j][1]
            side = com_y - s_y / n_s
        else:
            side = roll
        _fall(st, side, out)
        _lying(st, pp, cst, 0.0, out)
        return 0

    # BodyModel._accelerometer
    ax = (tx - vx0) / dt_s
    ay = (ty - vy0) / dt_s
    az = (st[VZ] - vz_prev) / dt_s + g_mm
    for i in range(4):
        out[OUT_CONTACTS + i] = 1.0 if contacts[i] else 0.0
    out[OUT_HEIGHT], out[OUT_PITCH], out[OUT_ROLL] = h, pitch, roll
    out[OUT_VELOCITY], out[OUT_VELOCITY + 1], out[OUT_YAW_RATE] = tx, ty, tw
    out[OUT_ACCEL] = (ax * fx + ay * lx + az * nx) * 1e-3
    out[OUT_ACCEL + 1] = (ax * fy + ay * ly + az * ny) * 1e-3
    out[OUT_ACCEL + 2] = (ax * fz + ay * lz + az * nz) * 1e-3
    out[OUT_AIRBORNE], out[OUT_FALLEN], out[OUT_COM_OUTSIDE] = 1.0 if airborne else 0.0, 0.0, outside
    return 0


def new_state() -> np.ndarray:
    """A state vector after ``BodyModel.reset`` (level ground, not settled, no falls)."""
    st = np.zeros(N_STATE)
    st[FALL_SIDE] = 1.0
    _basis(st, 0.0, 0.0)
    return st


#: the state, parameters, constants and output as :func:`step` takes them (lists of Python floats
#: under ``ERS7_COMPILED=0``, which the interpreter reads several times faster than arrays)
vector = kk.vector


def floats(v) -> list:
    """:func:`vector` ``v`` as a list of Python floats (a copy compiled; uncompiled, ``v`` itself)."""
    return v.tolist() if compiled.ENABLED else v


@warm_once(step)
def warm() -> dict:
    """Compile (or load from the cache) and run the kernel, once a process; returns ``{"first_call_s",
    "cached"}`` of that first call -- the seconds it took and whether the machine code came from
    the cache.  Every :class:`~fieldsim.body.BodyModel` calls it, and the benchmarks call it
    before their timed runs and report it."""
    # any valid parameters: the call is there to compile (or load) and run the code once
    step(np.zeros(12), 0.008, 0.5, new_state(), np.full(len(PARAM_NAMES), 0.5), constants(), np.zeros(N_OUT))
