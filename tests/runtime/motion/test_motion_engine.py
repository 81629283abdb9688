"""The motion engine: requests, smooth transitions, head rate limits, scripts, determinism."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ers7 import spec
from ers7.kinematics import foot_positions_mm, ground_plane, leg_ik
from runtime.motion import (Capture, GaitParams, HeadPosture, Kick, MotionEngine, Stand,
                            TurnInPlace, Walk, foot_targets_mm)
from runtime.motion.scripts import CAPTURE_POSE_RAD

DT = spec.TICK_S
LO, HI = np.array(spec.JOINT_MIN_RAD), np.array(spec.JOINT_MAX_RAD)
TILT1, PAN, TILT2 = 12, 13, 14

# (tick, request): a tour of every request with transitions in mid-stride.
SCRIPT = [(0, Walk()), (10, HeadPosture(-0.4, 0.6, 0.1)), (90, Walk(0.5, 40.0)),
          (160, TurnInPlace(1.5)), (240, Stand()), (300, Capture()), (340, Walk(0.3)),
          (400, Kick("left")), (420, Walk()), (520, Kick("right")), (620, TurnInPlace(-2.0)),
          (700, HeadPosture(0.0, -1.0, 0.3, speed_fraction=0.5)), (760, Walk(-1.0, -20.0))]


def _run(gait, script=SCRIPT, ticks=820):
    engine = MotionEngine(gait)
    pending = dict(script)
    out = []
    for k in range(ticks):
        if k in pending:
            engine.request(pending[k])
        out.append(engine.step(k * DT))
    return engine, np.array(out)


@pytest.fixture(scope="module", params=["initial", "learned"])
def tour(request):
    gait = getattr(GaitParams, f"kohl_stone_{request.param}")()
    return _run(gait)


def test_every_target_is_finite_and_within_joint_limits(tour):
    _, q = tour
    assert q.shape == (820, 15)
    assert np.all(np.isfinite(q)) and np.all(q >= LO - 1e-12) and np.all(q <= HI + 1e-12)


def test_same_requests_same_targets_bit_for_bit(tour):
    engine, q = tour
    _, again = _run(engine.gait)
    assert np.array_equal(q, again)


def test_transitions_are_smooth_feet_and_head(tour):
    _, q = tour
    feet = np.array([foot_positions_mm(row[:12]) for row in q])
    # Swing feet move up to ~0.5 m/s (about 4 mm a tick); no request may make a foot jump.
    assert np.abs(np.diff(feet, axis=0)).max() < 6.0
    head_step = np.abs(np.diff(q[:, 12:], axis=0))
    assert np.all(head_step <= np.array(spec.JOINT_MAX_SPEED_RAD_S[12:]) * DT + 1e-12)


def test_steady_walk_follows_the_reference_locus():
    gait = GaitParams.kohl_stone_learned()
    engine = MotionEngine(gait)
    engine.request(Walk(1.0, 10.0))
    for k in range(200):
        q = engine.step(k * DT)
    ref, _ = leg_ik(np.array(foot_targets_mm(gait, engine.status.cycle_phase, 1.0, 10.0)))
    np.testing.assert_allclose(q[:12], ref, atol=1e-12)


def test_stand_settles_to_a_still_pose_with_all_feet_on_one_plane():
    # REFERENCE's rUNSWift stance heights: reachable, so no IK clamp bends the plane.
    gait = replace(GaitParams.kohl_stone_initial(), front_height_mm=100.0, rear_height_mm=132.0)
    engine = MotionEngine(gait)
    engine.request(Walk())
    for k in range(100):
        engine.step(k * DT)
    engine.request(Stand())
    for k in range(100, 200):
        q = engine.step(k * DT)
    assert np.array_equal(q, engine.step(200 * DT))
    assert engine.status.leg_mode == "stand" and engine.status.ik_clamped_legs == 0
    c, a, b = ground_plane(foot_positions_mm(q[:12]))
    feet = foot_positions_mm(q[:12])
    np.testing.assert_allclose(feet[:, 2], c + a * feet[:, 0] + b * feet[:, 1], atol=1e-9)
    # Nose down: the ground rises toward the front in the body frame, slope tan(pitch).
    assert a == pytest.approx((132.0 - 100.0) / 130.0 / math.sqrt(1 - (32 / 130) ** 2))
    assert c == pytest.approx(-116.0 / math.sqrt(1 - (32 / 130) ** 2))


def test_head_posture_is_rate_limited_then_reached():
    engine = MotionEngine(GaitParams.kohl_stone_initial())
    engine.step(0.0)
    engine.request(HeadPosture(tilt1_rad=-1.0, pan_rad=1.2, tilt2_rad=0.5, speed_fraction=0.5))
    q = engine.step(DT)
    assert q[TILT1] == pytest.approx(-0.5 * 3.185 * DT)
    assert q[PAN] == pytest.approx(0.5 * 10.057 * DT)
    assert not engine.status.head_settled
    for k in range(2, 200):
        q = engine.step(k * DT)
    np.testing.assert_allclose(q[12:], (-1.0, 1.2, 0.5))
    assert engine.status.head_settled


def test_capture_lowers_the_chin_to_the_chest_while_the_legs_keep_walking():
    engine = MotionEngine(GaitParams.kohl_stone_learned())
    engine.request(Walk())
    engine.request(Capture())
    tilt1 = [engine.step(k * DT)[TILT1] for k in range(100)]
    assert engine.status.head_mode == "capture" and engine.status.leg_mode == "walk"
    assert engine.status.head_settled
    np.testing.assert_allclose(engine.step(100 * DT)[12:], CAPTURE_POSE_RAD)
    assert np.all(np.diff(tilt1) <= 1e-12)                     # the neck only goes down


@pytest.mark.parametrize("direction, sign, kicking_leg", [("left", 1.0, 1), ("right", -1.0, 0)])
def test_kick_sweeps_head_and_front_leg_then_serves_requests_made_meanwhile(direction, sign, kicking_leg):
    engine = MotionEngine(GaitParams.kohl_stone_initial())
    engine.request(Capture())
    for k in range(60):
        stand_q = engine.step(k * DT)
    engine.request(Kick(direction))
    engine.request(Walk())                       # made during the kick: served after it
    qs = []
    for k in range(60, 160):
        qs.append(engine.step(k * DT))
        if k == 61:
            assert engine.status.kick_active and engine.status.leg_mode == "kick"
    qs = np.array(qs)
    assert (sign * qs[:, PAN]).max() > 1.0       # the head swept toward the kick side
    leg = slice(3 * kicking_leg, 3 * kicking_leg + 3)
    other = slice(3 * (1 - kicking_leg), 3 * (1 - kicking_leg) + 3)
    assert np.abs(qs[:40, leg] - stand_q[leg]).max() > 0.05
    assert np.abs(qs[:40, other] - stand_q[other]).max() < 1e-9   # the other front leg stood
    assert not engine.status.kick_active and engine.status.leg_mode == "walk"


def test_turn_in_place_stance_feet_sweep_against_the_turn():
    gait = GaitParams.kohl_stone_initial()
    engine = MotionEngine(gait)
    engine.request(TurnInPlace(1.0))             # left, counter-clockwise
    feet = []
    for k in range(300):
        q = engine.step(k * DT)
        feet.append((engine.status.cycle_phase, foot_positions_mm(q[:12])))
    # lf is in stance for phase in [0, 0.5): it must move clockwise about the body centre.
    stance = [f[0] for ph, f in feet[200:] if 0.05 < ph < 0.45]
    d = stance[-1] - stance[0]
    cross = stance[0][0] * d[1] - stance[0][1] * d[0]
    assert cross < 0


def test_bad_time_and_bad_requests_are_refused_naming_the_value():
    engine = MotionEngine(GaitParams.kohl_stone_initial())
    engine.step(1.0)
    with pytest.raises(ValueError, match="backward: 0.5 s after 1.0 s"):
        engine.step(0.5)
    with pytest.raises(ValueError, match="finite"):
        engine.step(math.nan)
    with pytest.raises(ValueError, match="not a motion request"):
        engine.request("walk")
    with pytest.raises(ValueError, match="speed_fraction = 2.0"):
        Walk(speed_fraction=2.0)
    with pytest.raises(ValueError, match="tilt1_rad = 0.5"):
        HeadPosture(tilt1_rad=0.5)
    with pytest.raises(ValueError, match="'up'"):
        Kick("up")
    with pytest.raises(ValueError, match="rate_rad_s = 9.0"):
        TurnInPlace(9.0)
    with pytest.raises(ValueError, match="GaitParams"):
        MotionEngine({"locus_time_s": 0.7})


def test_gait_change_mid_walk_does_not_jump():
    engine = MotionEngine(GaitParams.kohl_stone_initial())
    engine.request(Walk())
    feet = []
    for k in range(250):
        if k == 100:
            engine.set_gait(GaitParams.kohl_stone_learned())
        feet.append(foot_positions_mm(engine.step(k * DT)[:12]))
    assert np.abs(np.diff(np.array(feet), axis=0)).max() < 6.0
    assert engine.gait == GaitParams.kohl_stone_learned()


# --- the walk's own odometry and the skew for a yaw rate -------------------------------------

def _walk(engine, req, seconds=2.0):
    engine.request(req)
    t = 0.0 if engine.status.time_s == 0.0 else engine.status.time_s
    for _ in range(int(seconds / 0.008)):
        t += 0.008
        engine.step(t)


def test_straight_walk_odometry_is_the_no_slip_speed_and_no_turn():
    from runtime.motion import GaitParams, MotionEngine, expected_speed_mm_s

    g = GaitParams.kohl_stone_learned()
    e = MotionEngine(g)
    assert e.odometry == (0.0, 0.0, 0.0)  # standing
    _walk(e, Walk(speed_fraction=0.5))
    vx, vy, w = e.odometry
    assert vx == pytest.approx(0.5 * expected_speed_mm_s(g)) and vy == pytest.approx(0.0, abs=1e-9)
    assert w == pytest.approx(0.0, abs=1e-12)


def test_turn_in_place_odometry_is_the_requested_rate_about_the_body_centre():
    from runtime.motion import GaitParams, MotionEngine, TurnInPlace

    e = MotionEngine(GaitParams.kohl_stone_learned())
    _walk(e, TurnInPlace(0.8))
    vx, vy, w = e.odometry
    assert w == pytest.approx(0.8) and math.hypot(vx, vy) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("yaw_rate", [-0.6, -0.1, 0.05, 0.3])
def test_turn_deg_for_a_yaw_rate_walks_at_that_rate(yaw_rate):
    from runtime.motion import GaitParams, MotionEngine

    e = MotionEngine(GaitParams.kohl_stone_learned())
    _walk(e, Walk(speed_fraction=1.0, turn_deg=e.turn_deg_for(yaw_rate)))
    assert e.odometry[2] == pytest.approx(yaw_rate, rel=1e-6)


def test_turn_deg_for_is_clipped_by_the_skew_cap():
    from runtime.motion import GaitParams, MotionEngine

    e = MotionEngine(GaitParams.kohl_stone_learned())
    hard = e.turn_deg_for(50.0)
    assert 0.0 < hard <= 90.0 and e.turn_deg_for(-50.0) == pytest.approx(-hard)
