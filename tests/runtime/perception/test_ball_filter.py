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
