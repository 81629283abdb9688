"""The ball filter carries the ball through the robot's own motion (odometry) between sightings."""

import math

import numpy as np
import pytest

from ers7.errors import ConfigError
from runtime.world_model import BallFilter, BallFilterParams


def _seen_still_ball(x_mm=600.0, y_mm=0.0, frames=30, dt_s=1 / 30):
    f = BallFilter()
    for k in range(frames):
        f.update(k * dt_s, x_mm, y_mm)
    return f, frames * dt_s


def test_walking_forward_blind_brings_a_still_ball_closer_by_the_distance_walked():
    f, t = _seen_still_ball()
    for k in range(50):  # 50 x 8 ms at 150 mm/s, ball out of view
        f.move(t + (k + 1) * 0.008, 1.2, 0.0, 0.0)
    s = f.state
    assert s.x_mm == pytest.approx(600.0 - 60.0, abs=1.0)
    assert s.y_mm == pytest.approx(0.0, abs=1e-6)


def test_without_odometry_a_blind_ball_stays_where_it_was_last_seen():
    f, t = _seen_still_ball()
    f.predict(t + 0.4)
    assert f.state.x_mm == pytest.approx(600.0, abs=1.0)


def test_turning_left_moves_the_ball_to_the_right_by_the_turn():
    f, t = _seen_still_ball(500.0, 0.0)
    f.move(t + 0.008, 0.0, 0.0, math.radians(30.0))
    assert math.degrees(f.state.bearing_rad) == pytest.approx(-30.0, abs=0.01)
    assert f.state.distance_mm == pytest.approx(500.0, abs=0.5)


def test_odometry_widens_the_position_uncertainty():
    f, t = _seen_still_ball()
    p0 = f.P[0, 0]
    f.move(t, 10.0, 0.0, 0.0)
    assert f.P[0, 0] > p0


def test_move_before_any_sighting_is_a_no_op():
    f = BallFilter()
    f.move(0.1, 5.0, 0.0, 0.1)
    assert f.t_s is None and not f.state.valid and np.all(f.x == 0)


def test_odometry_noise_must_be_positive():
    with pytest.raises(ConfigError, match="odometry_noise_frac = -1"):
        BallFilterParams(odometry_noise_frac=-1.0)


# --- the plain-float algebra -------------------------------------------------------------------

def _numpy_filter_step(op, x, P, args, params):
    """The filter's equations as matrices (numpy; the last bits are BLAS's)."""
    if op == "predict":
        dt, = args
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        G = np.array([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
        return F @ x, F @ P @ F.T + params.accel_noise_mm_s2 ** 2 * (G @ G.T)
    if op == "move":
        dx, dy, th = args
        c, s = math.cos(th), math.sin(th)
        T = np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, c, s], [0, 0, -s, c]])
        q = (params.odometry_noise_frac * math.hypot(dx, dy)) ** 2
        return T @ (x - [dx, dy, 0, 0]), T @ P @ T.T + np.diag([q, q, 0, 0])
    xm, ym = args
    sd = params.meas_noise_mm + params.meas_noise_frac * math.hypot(xm, ym)
    H = np.zeros((2, 4))
    H[0, 0] = H[1, 1] = 1.0
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + np.eye(2) * sd * sd)
    return x + K @ (np.array([xm, ym]) - H @ x), (np.eye(4) - K @ H) @ P


@pytest.mark.parametrize("op", ["predict", "move", "update"])
def test_the_written_out_algebra_is_the_matrix_filter(op):
    rng = np.random.default_rng(7)
    for _ in range(300):
        A = rng.normal(size=(4, 4))
        P0, x0 = A @ A.T * 10.0 ** rng.integers(0, 5), rng.uniform(-1000, 1000, 4)
        f = BallFilter()
        f._x, f._P, f.t_s, f.last_seen_s = tuple(x0.tolist()), tuple(P0.ravel().tolist()), 0.0, 0.0
        if op == "predict":
            args = (float(rng.uniform(0.001, 0.1)),)
            f.predict(args[0])
        elif op == "move":
            args = tuple(float(v) for v in rng.uniform([-3, -3, -0.5], [3, 3, 0.5]))
            f.move(0.0, *args)
        else:
            args = (float(rng.uniform(100, 2000)), float(rng.uniform(-500, 500)))
            f.update(0.0, *args)
        x, P = _numpy_filter_step(op, x0, P0, args, f.params)
        np.testing.assert_allclose(f.x, x, rtol=1e-12, atol=1e-12 * np.abs(x).max())
        np.testing.assert_allclose(f.P, P, rtol=1e-12, atol=1e-12 * np.abs(P).max())


def _trajectory_digest():
    import hashlib
    import random

    rng, f, t, h = random.Random(3), BallFilter(), 0.0, hashlib.sha256()
    f.update(0.0, 800.0, 0.0)
    for k in range(4000):
        t += 0.008
        f.move(t, rng.uniform(0, 2), rng.uniform(-0.3, 0.3), rng.uniform(-0.01, 0.01))
        if k % 4 == 1:
            f.update(t, rng.uniform(100, 2000), rng.uniform(-500, 500))
        h.update(np.concatenate([f.x, f.P.ravel()]).tobytes())
    return h.hexdigest()


def test_the_filters_bits_are_pinned():
    # plain IEEE doubles in a fixed order, no BLAS: the same on every CPU (numpy's 4 x 4 products
    # are not: OpenBLAS's Haswell and generic kernels disagree in their last bits).  A change of
    # the filter's arithmetic changes this digest: say why where you update it
    assert _trajectory_digest()[:16] == "85df9d110cd618f6"


def _bits(f: BallFilter) -> bytes:
    s = f.state
    return np.concatenate([f.x, f.P.ravel(), [s.x_mm, s.y_mm, s.vx_mm_s, s.vy_mm_s]]).tobytes() + repr(
        (f.updates, s.valid, type(s.x_mm))).encode()


def test_integer_times_and_steps_give_the_float_bits_and_signatures():
    from runtime import ball_filter_kernel  # noqa: PLC0415

    a, b = BallFilter(), BallFilter()
    a.update(0, 800, 10)
    a.move(1, 2, 0, 0)
    a.predict(2)
    b.update(0.0, 800.0, 10.0)
    b.move(1.0, 2.0, 0.0, 0.0)
    b.predict(2.0)
    assert _bits(a) == _bits(b)
    for k in (ball_filter_kernel.move, ball_filter_kernel.predict, ball_filter_kernel.update):
        # compiled, one signature each: no second compile inside a buffer
        assert len(getattr(k, "signatures", [()])) == 1, k.signatures
