"""The ball filter's 4 x 4 algebra, compiled: :class:`runtime.world_model.BallFilter`'s predict,
odometry move and measurement update on its state ``x`` (4,) and row-major covariance ``P`` (16,).

The runtime moves the filter on every 8 ms sample (four a command buffer), where the
interpreted step spends ~12 us in Python's per-operation cost for ~150 float operations.
Here each is one call, bit for bit the interpreted arithmetic by the rules
:mod:`fieldsim.body_kernel` states: the same IEEE operations in the same order (no fastmath: no
reassociation, no fused multiply-adds), zeros of the transition and rotation left out where the
interpreted code leaves them out and added where it adds them (``Q``'s zeros turn a -0.0 into
+0.0 there too).  The cosine, sine and hypot of a step stay the caller's (CPython's ``math``).
``tests/runtime/perception/test_ball_filter.py`` holds the two equal over random trajectories.
"""

from __future__ import annotations

import numpy as np

from ers7.compiled import jit, warm_once


@jit
def _predict(x, P, Q, dt, q):
    """x <- F x, P <- F P F^T + Q, F = I + dt at (0, 2) and (1, 3) (``BallFilter.predict``);
    ``Q`` (16,) is scratch, filled here with ``BallFilter._process_noise``'s values for ``dt``
    and ``q`` = the acceleration noise squared (its zeros are added too, as there)."""
    h = dt * dt / 2
    hh, hd, dd = q * (h * h), q * (h * dt), q * (dt * dt)
    for i in range(16):
        Q[i] = 0.0
    Q[0] = Q[5] = hh
    Q[2] = Q[7] = Q[8] = Q[13] = hd
    Q[10] = Q[15] = dd
    x[0] = x[0] + dt * x[2]
    x[1] = x[1] + dt * x[3]
    a = np.empty(16)
    for j in range(8):  # A = F P: rows 0 and 1 gain dt times rows 2 and 3
        a[j] = P[j] + dt * P[j + 8]
    for j in range(8, 16):
        a[j] = P[j]
    for i in range(0, 16, 4):  # A F^T
        a0, a1, a2, a3 = a[i], a[i + 1], a[i + 2], a[i + 3]
        P[i] = a0 + dt * a2 + Q[i]
        P[i + 1] = a1 + dt * a3 + Q[i + 1]
        P[i + 2] = a2 + Q[i + 2]
        P[i + 3] = a3 + Q[i + 3]


@jit
def move(x, P, Q, dt, q_accel, c, s, dx_mm, dy_mm, q):
    """``BallFilter.move`` after its checks: a predict over ``dt`` s first when ``dt`` > 0 (with
    ``q_accel``, see :func:`_predict`), then the state carried into the frame moved by (dx, dy) mm
    and turned by the angle whose cosine and sine are ``c``, ``s``; ``q`` the odometry noise added
    to the position variances."""
    if dt > 0.0:
        _predict(x, P, Q, dt, q_accel)
    px, py = x[0] - dx_mm, x[1] - dy_mm
    vx, vy = x[2], x[3]
    x[0] = c * px + s * py
    x[1] = -s * px + c * py
    x[2] = c * vx + s * vy
    x[3] = -s * vx + c * vy
    a = np.empty(16)  # A = T P, T = diag(R, R), R = [[c, s], [-s, c]]
    for r in (0, 8):
        for j in range(4):
            u, w = P[r + j], P[r + 4 + j]
            a[r + j] = c * u + s * w
            a[r + 4 + j] = -s * u + c * w
    for i in range(0, 16, 4):  # A T^T
        a0, a1, a2, a3 = a[i], a[i + 1], a[i + 2], a[i + 3]
        P[i] = c * a0 + s * a1
        P[i + 1] = -s * a0 + c * a1
        P[i + 2] = c * a2 + s * a3
        P[i + 3] = -s * a2 + c * a3
    P[0] += q
    P[5] += q


@jit
def predict(x, P, Q, dt, q_accel):
    """``BallFilter.predict`` over ``dt`` > 0 s (``Q`` scratch, see :func:`_predict`)."""
    _predict(x, P, Q, dt, q_accel)


@jit
def update(x, P, x_mm, y_mm, r2):
    """Fuse a percept at (x, y) mm with variance ``r2`` (``BallFilter.update`` after its predict
    and restart); returns False, changing nothing, when the innovation's determinant is 0 (the
    interpreted code's ZeroDivisionError)."""
    s00, s01, s10, s11 = P[0] + r2, P[1], P[4], P[5] + r2
    det = s00 * s11 - s01 * s10
    if det == 0.0:
        return False
    i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
    k = np.empty(8)
    for i in range(4):
        u, w = P[4 * i], P[4 * i + 1]
        k[2 * i] = u * i00 + w * i10
        k[2 * i + 1] = u * i01 + w * i11
    e0, e1 = x_mm - x[0], y_mm - x[1]
    for i in range(4):
        x[i] = x[i] + (k[2 * i] * e0 + k[2 * i + 1] * e1)
    p = P.copy()
    for i in range(4):
        for j in range(4):
            P[4 * i + j] = p[4 * i + j] - (k[2 * i] * p[j] + k[2 * i + 1] * p[4 + j])
    return True


@warm_once(move, predict, update)
def warm() -> dict:
    """Compile (or load) the kernels with the filter's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    x, P, Q = np.zeros(4), np.eye(4).ravel(), np.zeros(16)
    move(x, P, Q, 0.008, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0)
    predict(x, P, Q, 0.008, 1.0)
    update(x, P, 1.0, 1.0, 1.0)
