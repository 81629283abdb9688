"""A ball the robot walks over is dead-reckoned at rest, not at the velocity the approach made up.

The mechanism (docs/sensing.md, "Seed 001's stance"): percepts that read a ball short by a
fraction growing with distance (a unit's tilt calibration) close more slowly than odometry says
the robot walks, so the constant-velocity filter learns a ball rolling away; once the ball leaves
the image under the chin, carrying that velocity on keeps the belief ~100 mm/s behind the robot.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ers7 import spec
from runtime.perception import Perception, ball_at_lower_edge
from runtime.world_model import BallFilter
from vision.recognise import BallPercept, Percepts

DT_FRAME = 1 / 30
SPEED = 200.0  # mm/s, the slow approach


def _short(d_mm: float) -> float:
    """A percept of a ball ``d_mm`` away reading short by 40 % of the distance beyond 180 mm (what
    the acquire scenario's unit reads while walking, benchmarks/chest_ir_stance/diagnose_*)."""
    return d_mm - 0.4 * max(0.0, d_mm - 180.0)


def _approach(f: BallFilter, start_mm: float = 800.0, end_mm: float = 240.0) -> float:
    """Walk at SPEED toward a still ball, odometry exact, a biased percept each frame."""
    t, d = 0.0, start_mm
    while d > end_mm:
        f.update(t, _short(d), 0.0)
        for _ in range(4):  # odometry in 8 ms steps between frames
            t += DT_FRAME / 4
            f.move(t, SPEED * DT_FRAME / 4, 0.0, 0.0)
            d -= SPEED * DT_FRAME / 4
    return t


def _blind(f: BallFilter, t: float, s: float = 0.4) -> None:
    for k in range(round(s / 0.008)):
        f.move(t + (k + 1) * 0.008, SPEED * 0.008, 0.0, 0.0)


def test_a_distance_bias_makes_up_a_receding_ball_that_dead_reckoning_carries_on():
    f = BallFilter()
    t = _approach(f)
    assert f.state.vx_mm_s > 60.0  # the ball never moved
    x0 = f.state.x_mm
    _blind(f, t)
    assert x0 - f.state.x_mm < 0.7 * SPEED * 0.4  # the belief falls well short of the walk


def test_held_still_the_blind_ball_comes_closer_by_the_distance_walked():
    f = BallFilter()
    t = _approach(f)
    f.hold_still()
    assert (f.state.vx_mm_s, f.state.vy_mm_s) == (0.0, 0.0)
    x0, P0 = f.state.x_mm, f.P
    _blind(f, t)
    assert x0 - f.state.x_mm == pytest.approx(SPEED * 0.4, abs=1e-6)
    assert np.all(np.diag(f.P)[:2] >= np.diag(P0)[:2])  # the position's uncertainty kept, and grows


def test_hold_still_keeps_the_position_and_its_variance_and_drops_the_correlations():
    f = BallFilter()
    _approach(f)
    x, P = f.x, f.P
    f.hold_still()
    assert f.x[:2].tolist() == x[:2].tolist() and f.x[2:].tolist() == [0.0, 0.0]
    assert f.P[:2, :2].tolist() == P[:2, :2].tolist()
    assert np.diag(f.P)[2:].tolist() == np.diag(P)[2:].tolist()
    assert f.P[:2, 2:].tolist() == [[0.0, 0.0], [0.0, 0.0]] and f.P[2, 3] == 0.0


def _percept(v_px: float, r_px: float = 20.0, x_mm: float = 200.0) -> Percepts:
    return Percepts(BallPercept(1.0, x_mm, 0.0, x_mm, 0.0, (104.0, v_px), r_px, int(math.pi * r_px ** 2)))


class _Ring:
    def read(self, seq, slot, t_us):
        return SimpleNamespace(image=None)


def _perception_losing_the_ball(last_v_px: float) -> Perception:
    per = Perception(_Ring())
    script = [_percept(80.0 + 2 * k, x_mm=400.0 - 20 * k) for k in range(10)] + [_percept(last_v_px, x_mm=190.0), Percepts(None)]
    frames = iter(script)
    per.recogniser = SimpleNamespace(process=lambda image, pose: next(frames),
                                     intr=per.recogniser.intr)
    q = np.zeros(spec.JOINT_COUNT)
    for k in range(len(script)):  # the ball seen closing, then gone
        per._process(k, 0, int(k * DT_FRAME * 1e6), q)
    return per


def test_a_ball_lost_through_the_lower_edge_is_held_still():
    h = spec.CAMERA_HEIGHT_PX
    assert ball_at_lower_edge(_percept(h - 10.0, 10.0).ball, h)
    assert not ball_at_lower_edge(_percept(h - 30.0, 10.0).ball, h)
    per = _perception_losing_the_ball(h - 12.0)  # its disc (r 20) runs off the bottom row
    assert per.world.ball.state.vx_mm_s == 0.0


def test_a_ball_lost_elsewhere_keeps_its_velocity():
    per = _perception_losing_the_ball(80.0)  # lost mid-image (occluded, or a missed frame)
    assert per.world.ball.state.vx_mm_s != 0.0
