"""The ball filter's 4 x 4 algebra: :class:`runtime.world_model.BallFilter`'s predict, odometry
move and measurement update on its state ``x`` (4 floats) and row-major covariance ``P`` (16).

The runtime moves the filter on every 8 ms sample (four a command buffer): ~150 float operations
a step, one compiled call each (unless ``ERS7_COMPILED=0``, when the same functions run as
Python).  The algebra is written out on tuples of floats, with the transition's and the
rotation's zeros left out in a fixed order, for two reasons: numpy hands even a 4 x 4 product to
OpenBLAS, whose kernel is picked per CPU at run time (its Haswell kernel fuses multiply-adds, its
generic one does not: they disagree in the last bit of 37 % of random 4 x 4 products), so the
filter's bits would depend on the CPU; and tuples in and out are what both numba and plain
Python run fastest (no array to index element by element in Python).  No fastmath: no
reassociation, no fused multiply-adds, so compiled and uncompiled give the same bits; the
process noise's zeros are added where it has them (a -0.0 turns +0.0 there).  The cosine, sine
and hypot of a step stay the caller's (CPython's ``math``).
``tests/runtime/perception/test_ball_filter.py`` pins the bits of a trajectory and checks the
algebra against the matrix filter.
"""

from __future__ import annotations

from ers7.compiled import jit, warm_once


@jit
def predict(x, P, dt, q):
    """(x, P) moved on by ``dt`` > 0 s: x <- F x, P <- F P F^T + Q, F = I + dt at (0, 2) and
    (1, 3), Q = ``q`` G G^T with G = [[h, 0], [0, h], [dt, 0], [0, dt]], h = dt^2 / 2, ``q`` the
    acceleration noise squared."""
    h = dt * dt / 2
    hh, hd, dd = q * (h * h), q * (h * dt), q * (dt * dt)
    x0, x1, x2, x3 = x
    (p0, p1, p2, p3, p4, p5, p6, p7, p8, p9, p10, p11, p12, p13, p14, p15) = P
    # A = F P: rows 0 and 1 gain dt times rows 2 and 3 (rows 2 and 3 are P's)
    a0, a1, a2, a3 = p0 + dt * p8, p1 + dt * p9, p2 + dt * p10, p3 + dt * p11
    a4, a5, a6, a7 = p4 + dt * p12, p5 + dt * p13, p6 + dt * p14, p7 + dt * p15
    # A F^T + Q, row by row, Q's zeros added too
    return (x0 + dt * x2, x1 + dt * x3, x2, x3), (
        a0 + dt * a2 + hh, a1 + dt * a3 + 0.0, a2 + hd, a3 + 0.0,
        a4 + dt * a6 + 0.0, a5 + dt * a7 + hh, a6 + 0.0, a7 + hd,
        p8 + dt * p10 + hd, p9 + dt * p11 + 0.0, p10 + dd, p11 + 0.0,
        p12 + dt * p14 + 0.0, p13 + dt * p15 + hd, p14 + 0.0, p15 + dd)


@jit
def move(x, P, dt, q_accel, c, s, dx_mm, dy_mm, q):
    """``BallFilter.move`` after its checks: a :func:`predict` over ``dt`` s first when ``dt`` > 0
    (``q_accel`` its ``q``), then the state carried into the frame moved by (dx, dy) mm and turned
    by the angle whose cosine and sine are ``c``, ``s``; ``q`` the odometry noise added to the
    position variances.  Returns the new (x, P)."""
    if dt > 0.0:
        x, P = predict(x, P, dt, q_accel)
    x0, x1, vx, vy = x
    px, py = x0 - dx_mm, x1 - dy_mm
    (p0, p1, p2, p3, p4, p5, p6, p7, p8, p9, p10, p11, p12, p13, p14, p15) = P
    # A = T P, T = diag(R, R), R = [[c, s], [-s, c]]: each block row of T mixes two rows of P
    a0, a1, a2, a3 = c * p0 + s * p4, c * p1 + s * p5, c * p2 + s * p6, c * p3 + s * p7
    a4, a5, a6, a7 = -s * p0 + c * p4, -s * p1 + c * p5, -s * p2 + c * p6, -s * p3 + c * p7
    a8, a9, a10, a11 = c * p8 + s * p12, c * p9 + s * p13, c * p10 + s * p14, c * p11 + s * p15
    a12, a13, a14, a15 = -s * p8 + c * p12, -s * p9 + c * p13, -s * p10 + c * p14, -s * p11 + c * p15
    # A T^T, then the odometry's noise on the position variances
    return (c * px + s * py, -s * px + c * py, c * vx + s * vy, -s * vx + c * vy), (
        (c * a0 + s * a1) + q, -s * a0 + c * a1, c * a2 + s * a3, -s * a2 + c * a3,
        c * a4 + s * a5, (-s * a4 + c * a5) + q, c * a6 + s * a7, -s * a6 + c * a7,
        c * a8 + s * a9, -s * a8 + c * a9, c * a10 + s * a11, -s * a10 + c * a11,
        c * a12 + s * a13, -s * a12 + c * a13, c * a14 + s * a15, -s * a14 + c * a15)


@jit
def update(x, P, x_mm, y_mm, r2):
    """Fuse a percept at (x, y) mm with variance ``r2`` (``BallFilter.update`` after its predict
    and restart): returns (ok, x, P); not ok, and (x, P) unchanged, when the innovation's
    determinant is 0."""
    (p0, p1, p2, p3, p4, p5, p6, p7, p8, p9, p10, p11, p12, p13, p14, p15) = P
    # the measurement is (x, y): H = [I 0], S = P[:2, :2] + r2 I, K = P[:, :2] S^-1
    s00, s01, s10, s11 = p0 + r2, p1, p4, p5 + r2
    det = s00 * s11 - s01 * s10
    if det == 0.0:
        return False, x, P
    i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
    k0, k1 = p0 * i00 + p1 * i10, p0 * i01 + p1 * i11
    k2, k3 = p4 * i00 + p5 * i10, p4 * i01 + p5 * i11
    k4, k5 = p8 * i00 + p9 * i10, p8 * i01 + p9 * i11
    k6, k7 = p12 * i00 + p13 * i10, p12 * i01 + p13 * i11
    x0, x1, x2, x3 = x
    e0, e1 = x_mm - x0, y_mm - x1
    # P <- (I - K H) P: row i loses K's row i times P's first two rows
    return True, (x0 + (k0 * e0 + k1 * e1), x1 + (k2 * e0 + k3 * e1), x2 + (k4 * e0 + k5 * e1),
                  x3 + (k6 * e0 + k7 * e1)), (
        p0 - (k0 * p0 + k1 * p4), p1 - (k0 * p1 + k1 * p5), p2 - (k0 * p2 + k1 * p6), p3 - (k0 * p3 + k1 * p7),
        p4 - (k2 * p0 + k3 * p4), p5 - (k2 * p1 + k3 * p5), p6 - (k2 * p2 + k3 * p6), p7 - (k2 * p3 + k3 * p7),
        p8 - (k4 * p0 + k5 * p4), p9 - (k4 * p1 + k5 * p5), p10 - (k4 * p2 + k5 * p6), p11 - (k4 * p3 + k5 * p7),
        p12 - (k6 * p0 + k7 * p4), p13 - (k6 * p1 + k7 * p5), p14 - (k6 * p2 + k7 * p6),
        p15 - (k6 * p3 + k7 * p7))


@warm_once(move, predict, update)
def warm() -> dict:
    """Compile (or load) the kernels with the filter's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    x, P = (0.0,) * 4, (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    move(x, P, 0.008, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0)
    predict(x, P, 0.008, 1.0)
    update(x, P, 1.0, 1.0, 1.0)
