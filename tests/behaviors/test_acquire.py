"""The Fig 3 acquisition trial: each approach branch, the capture sensors, the kick side, the
180 degree turn, and every outcome reason (in a tiny kinematic fake world)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from behaviors.acquire import OUTCOMES, AcquisitionConfig, field_centre_side
from behaviors.acquisition_policy import AcquisitionPolicy4, AcquisitionPolicy5
from ers7 import spec
from ers7.errors import ConfigError
from runtime.motion import Capture, Kick, TurnInPlace, Walk
from runtime.motion.scripts import CAPTURE_POSE_RAD
from runtime.percept_source import Pose2D

from .fakeworld import FakeWorld
from .helpers import acquisition

D = math.radians
TILT1 = 12


def _ball_at(p, d, t, distance_mm, bearing_deg, n=1):
    """The ball seen at (distance, bearing) in ``n`` consecutive decisions (command buffers)."""
    for _ in range(n):
        p.set_ball(distance_mm, D(bearing_deg), t_s=d.t_s)
        d.buffers()


# --- approach branches ----------------------------------------------------------------------

@pytest.mark.parametrize("distance_mm,bearing_deg,state,want", [
    (1000.0, 0.0, "approach/walk", Walk(1.0, 0.0)),              # far, ahead: full speed
    (1000.0, 100.0, "approach/turn", "turn_left"),               # beyond turn_cutoff 90: turn
    (1000.0, -120.0, "approach/turn", "turn_right"),
    (150.0, 17.0, "approach/slow", ("pursuit", 0.8)),             # inside slowdown_dist 200
    (100.0, 10.0, "capture", Capture()),                          # < 110 mm and < 15 deg
])
def test_each_approach_branch_of_fig3(distance_mm, bearing_deg, state, want):
    c, p, d = acquisition()
    _ball_at(p, d, c, distance_mm, bearing_deg, n=2)
    assert c.state_path == f"supervise/acquire/{state}"
    legs = c.motion.leg_request
    if want == "turn_left":
        assert isinstance(legs, TurnInPlace) and legs.rate_rad_s > 0
    elif want == "turn_right":
        assert isinstance(legs, TurnInPlace) and legs.rate_rad_s < 0
    elif isinstance(want, Walk):
        assert isinstance(legs, Walk)
        assert (legs.speed_fraction, legs.turn_deg) == pytest.approx((want.speed_fraction, want.turn_deg))
    elif isinstance(want, tuple):  # the arc through the ball: yaw rate 2 v sin(bearing) / distance
        assert isinstance(legs, Walk)
        e = c.motion.engine
        w = 2 * e.nominal_speed_mm_s(want[1]) * math.sin(D(bearing_deg)) / (distance_mm + spec.NECK_TILT1_AXIS_MM[0])
        assert legs.turn_deg > bearing_deg  # this close, the arc turns harder than the bearing
        assert (legs.speed_fraction, legs.turn_deg) == pytest.approx((want[1], e.turn_deg_for(w)))
    else:
        assert c.motion.head_request == want


def test_within_capture_dist_but_outside_capture_angle_keeps_approaching_slowly():
    c, p, d = acquisition()
    _ball_at(p, d, c, 100.0, 20.0, n=3)   # close, but 20 deg > capture_angle 15 deg
    assert c.state_path == "supervise/acquire/approach/slow"


def test_turn_cutoff_is_the_policys_in_5d_and_fixed_in_4d():
    c5, p5, d5 = acquisition(AcquisitionPolicy5(200.0, 0.8, 15.0, 110.0, 40.0))
    _ball_at(p5, d5, c5, 800.0, 60.0, n=2)
    assert c5.state_path.endswith("approach/turn")
    c4, p4, d4 = acquisition(AcquisitionPolicy4.seed001_initial())
    _ball_at(p4, d4, c4, 800.0, 60.0, n=2)
    assert c4.state_path.endswith("approach/walk")          # fixed cutoff 90 deg
    _ball_at(p4, d4, c4, 800.0, 100.0, n=2)
    assert c4.state_path.endswith("approach/turn")
    _ball_at(p4, d4, c4, 150.0, 5.0, n=2)
    assert c4.motion.leg_request.speed_fraction == pytest.approx(0.7)  # seed 001 initial factor


def test_search_scans_the_head_then_turns_in_place_in_a_seeded_direction():
    signs = set()
    for seed in range(6):
        c, p, d = acquisition(seed=seed, scan_s=1.0)
        d.step(5)
        assert c.state_path == "supervise/acquire/search/scan"
        assert c.motion.head_request.pan_rad != 0.0
        d.step(130)
        assert c.state_path == "supervise/acquire/search/turn"
        signs.add(math.copysign(1.0, c.motion.leg_request.rate_rad_s))
    assert signs == {1.0, -1.0}


# --- capture sensors, kick, turn -------------------------------------------------------------

def _to_capture(c, p, d):
    _ball_at(p, d, c, 100.0, 0.0, n=2)
    assert c.state_path == "supervise/acquire/capture"


def _finish_capture(c, p, d, **kw):
    for _ in range(300):
        p.set_ball(100.0, 0.0, t_s=d.t_s)
        d.step(**kw)
        if not c.state_path.endswith("capture"):
            break
    return c.results.results


@pytest.mark.parametrize("sensor,kw,captured", [
    ("head_tilt", {"joint_override": {TILT1: D(-50.0)}}, True),   # blocked 25 deg short
    ("head_tilt", {"joint_override": {TILT1: CAPTURE_POSE_RAD[0]}}, False),
    ("chest_ir", {"chest_ir_mm": 100.0}, True),
    ("chest_ir", {"chest_ir_mm": 135.0}, False),
    ("chest_ir", {"chest_ir_mm": None}, False),                     # nothing in range
])
def test_capture_is_decided_by_the_selected_sensor(sensor, kw, captured):
    c, p, d = acquisition(capture_sensor=sensor)
    _to_capture(c, p, d)
    res = _finish_capture(c, p, d, **kw)
    if captured:
        assert res[-1].outcome == "captured" and res[-1].sensor == sensor
        assert c.state_path == "supervise/acquire/kick"
    else:
        assert not res and c.state_path == "supervise/acquire/look"
        d.step(100)
        assert c.results.results[-1].outcome in ("missed", "knocked_by_head")
    detail = (c.results.results[-1].detail)
    assert ("head tilt1" if sensor == "head_tilt" else "chest IR") in detail


def test_head_tilt_sensor_ignores_the_chest_and_chest_sensor_ignores_the_tilt():
    c, p, d = acquisition(capture_sensor="chest_ir")
    _to_capture(c, p, d)
    res = _finish_capture(c, p, d, joint_override={TILT1: D(-50.0)}, chest_ir_mm=140.0)
    assert not res


@pytest.mark.parametrize("pose,side", [(Pose2D(0.0, -1000.0, 0.0), "left"),
                                       (Pose2D(0.0, 1000.0, 0.0), "right"),
                                       (Pose2D(2000.0, 0.0, math.pi / 2), "left"),
                                       (Pose2D(2000.0, 0.0, -math.pi / 2), "right")])
def test_kick_goes_to_the_side_the_field_centre_lies_on(pose, side):
    assert field_centre_side(pose) == side
    c, p, d = acquisition()
    p.set_pose(pose)
    _to_capture(c, p, d)
    _finish_capture(c, p, d, joint_override={TILT1: D(-50.0)})
    assert c.results.results[-1].kick == side
    assert c.motion.last_kick == Kick(side)


def test_without_a_pose_estimate_the_default_kick_side_is_used_and_reported():
    c, p, d = acquisition(default_kick="right")
    _to_capture(c, p, d)
    _finish_capture(c, p, d, joint_override={TILT1: D(-50.0)})
    assert c.motion.last_kick == Kick("right")
    assert c.results.event_counts() == {"kick_side_unknown": 1}


def test_after_every_trial_the_robot_turns_about_180_degrees_in_place():
    c, p, d = acquisition(turn_around_rate_rad_s=1.5)
    _to_capture(c, p, d)
    _finish_capture(c, p, d, joint_override={TILT1: CAPTURE_POSE_RAD[0]})
    d.step(100)   # look, then record
    assert c.state_path == "supervise/acquire/turn_around"
    assert c.motion.leg_request == TurnInPlace(1.5)
    start = next(r.t_s for r in reversed(c.transitions) if r.to_path.endswith("turn_around"))
    p.lose_ball()
    d.step(400)
    end = next(r.t_s for r in c.transitions if r.from_path.endswith("turn_around"))
    # 180 deg at 1.5 rad/s, to the 32 ms command buffer (the behaviour decides once a buffer)
    assert end - start == pytest.approx(math.pi / 1.5, abs=spec.BUFFER_S + 1e-9)
    assert c.results.results[0].index == 0 and len(c.results.results) == 1


# --- outcome reasons in the fake world -------------------------------------------------------

def _world_run(policy, world, trials=1, max_ticks=20000, seed=0, **cfg):
    c, _, _ = acquisition(policy, world.percepts, seed=seed, trials=trials, **cfg)
    c.behavior.truth_hook = world.truth_hook
    world.run(c, max_ticks)
    return c


LEARNED = AcquisitionPolicy5.seed000_learned_gait_a()   # capture_dist 155 mm


@pytest.mark.parametrize("policy,world_kw,cfg,robot,truth", [
    (LEARNED, {"body_mm": 100.0}, {}, "captured", "captured"),
    (AcquisitionPolicy5.seed000_initial(), {}, {}, "bumped_by_body", "bumped_by_body"),
    (AcquisitionPolicy5(200.0, 0.8, 15.0, 240.0, 90.0), {"body_mm": 100.0}, {},
     "knocked_by_head", "knocked_by_head"),
    (AcquisitionPolicy5(500.0, 0.8, 15.0, 400.0, 90.0), {"body_mm": 100.0}, {},
     "missed", "missed"),
    (LEARNED, {"ball": (3000.0, 0.0)}, {"trial_timeout_s": 3.0}, "timeout", "timeout"),
    (LEARNED, {"max_speed_mm_s": 0.0}, {}, "stuck", "stuck"),
])
def test_outcome_reasons_robot_label_and_ground_truth(policy, world_kw, cfg, robot, truth):
    w = FakeWorld(**world_kw)
    c = _world_run(policy, w, **cfg)
    r = c.results.results[0]
    assert (r.outcome, r.truth) == (robot, truth), r.detail
    assert c.finished and c.report_dict()["outcomes"][robot] == 1


def test_a_ball_never_seen_ends_the_trial_as_lost_ball():
    w = FakeWorld()
    w.percepts.blind = True
    c = _world_run(LEARNED, w, lost_ball_limit_s=5.0)
    r = c.results.results[0]
    # to the 32 ms command buffer: the behaviour decides once a buffer
    assert r.outcome == "lost_ball" and r.end_s - r.start_s == pytest.approx(5.0, abs=spec.BUFFER_S + 1e-9)


def test_a_fall_during_a_trial_is_recorded_as_fell_and_trials_go_on_after_getting_up():
    w = FakeWorld(body_mm=100.0)
    c, _, _ = acquisition(LEARNED, w.percepts, trials=2)
    w.run(c, 200)                          # walking at the ball
    w.accel = (0.0, 9.81, 0.0)             # on its side
    w.run(c, 100)
    assert c.state_path == "supervise/fallen"
    assert c.results.results[0].outcome == "fell"
    w.accel = (0.0, 0.0, 9.81)
    w.run(c, 20000)
    assert [r.outcome for r in c.results.results] == ["fell", "captured"]
    assert c.supervisor.fall_count == 1 and c.finished


def test_score_is_captures_over_trials_and_every_outcome_is_counted():
    w = FakeWorld(body_mm=100.0)
    c = _world_run(LEARNED, w, trials=4)
    rep = c.report_dict()
    assert rep["trials"] == 4 and set(rep["outcomes"]) == set(OUTCOMES)
    assert rep["score"] == rep["captures"] / 4
    assert rep["captures"] >= 1 and sum(rep["outcomes"].values()) == 4
    assert rep["kicks"]["left"] + rep["kicks"]["right"] == rep["captures"]


# --- validation -------------------------------------------------------------------------

@pytest.mark.parametrize("space_name,cls", [("acquisition4", AcquisitionPolicy4), ("acquisition5", AcquisitionPolicy5)])
def test_every_corner_of_the_learners_space_is_a_policy_the_robot_accepts(space_name, cls):
    # a learning run refused a policy at the space's bound (capture_angle_deg = 0) after 3 minutes
    import itertools

    import lab.experiments.spaces  # noqa: F401  (registers the robot's spaces with the learner)
    from learner.space import get_space

    space = get_space(space_name)
    for corner in itertools.product(*((p.lower, p.upper) for p in space.params)):
        cls(**space.to_dict(np.array(corner)))


def test_policies_and_config_validate_naming_the_bad_value():
    with pytest.raises(ConfigError, match=r"AcquisitionPolicy4\.slowdown_factor = 1\.5: must be a finite number in \[0, 1\]"):
        AcquisitionPolicy4(200.0, 1.5, 15.0, 110.0)
    with pytest.raises(ConfigError, match=r"AcquisitionPolicy5\.turn_cutoff_deg = -1\.0: must be a finite number in \[0, 180\]"):
        AcquisitionPolicy5(200.0, 0.8, 15.0, 110.0, -1.0)
    with pytest.raises(ConfigError, match="capture_dist_mm = nan: must be a finite number"):
        AcquisitionPolicy5(200.0, 0.8, 15.0, float("nan"), 90.0)
    with pytest.raises(ConfigError, match="capture_sensor = 'nose'; valid: head_tilt, chest_ir"):
        AcquisitionConfig(capture_sensor="nose")
    with pytest.raises(ConfigError, match=r"AcquisitionConfig\.trials = 0: must be an integer >= 1"):
        AcquisitionConfig(trials=0)
    with pytest.raises(ConfigError, match=r"AcquisitionConfig\.scan_tilt1_deg = 5\.0: must be a finite number in \[-75, 0\]"):
        AcquisitionConfig(scan_tilt1_deg=5.0)
    p = AcquisitionPolicy5.seed000_initial()
    assert AcquisitionPolicy5.from_dict(p.to_dict()) == p
    with pytest.raises(ConfigError, match="expected"):
        AcquisitionPolicy4.from_dict(p.to_dict())


@pytest.mark.parametrize("label", ["not_held", "held_but_missed"])
def test_ground_truth_may_say_the_capture_sensor_was_wrong(label):
    # the lab's ground-truth labeller says so when a noisy chest IR reads a capture that is not held
    w = FakeWorld(body_mm=100.0)
    c, _, _ = acquisition(LEARNED, w.percepts, trials=1)
    c.behavior.truth_hook = lambda i, o: label
    w.run(c, 20000)
    assert c.finished and [r.truth for r in c.results.results] == [label]
    assert c.report_dict()["outcomes_truth"] == {label: 1}
    # the world's count: a hold the robot missed is a capture, a "capture" not held is none
    assert c.report_dict()["captures_truth"] == (1 if label == "held_but_missed" else 0)


def test_ground_truth_agreeing_with_every_miss_counts_zero_captures_not_none():
    w = FakeWorld(body_mm=100.0)
    c, _, _ = acquisition(LEARNED, w.percepts, trials=1)
    c.behavior.truth_hook = lambda i, o: None  # the world agrees with the robot's non-capture
    w.run(c, 20000)
    r = c.report_dict()
    assert r["trials"] == 1 and r["captures_truth"] == 0 and r["outcomes_truth"] is None
    # without a hook there is no world to ask
    c2, _, _ = acquisition(LEARNED, FakeWorld(body_mm=100.0).percepts, trials=1)
    assert c2.report_dict()["captures_truth"] is None


def test_a_ground_truth_hook_returning_an_unknown_label_is_refused():
    w = FakeWorld(body_mm=100.0)
    c, _, _ = acquisition(LEARNED, w.percepts)
    c.behavior.truth_hook = lambda i, o: "teleported"
    with pytest.raises(ValueError, match="'teleported'; valid: captured"):
        w.run(c, 20000)


def test_the_chest_ir_floor_estimate_grows_as_the_front_rises():
    import dataclasses

    import numpy as np

    from behaviors.chest_ir import chest_ir_floor_mm
    from runtime.motion import GaitParams, MotionEngine

    low = np.array(MotionEngine(GaitParams.kohl_stone_learned()).step(0.0))[:12]
    floor_low = chest_ir_floor_mm(low)
    assert 60.0 < floor_low < 110.0  # under the 110 mm capture threshold: the sensor cannot tell
    high = MotionEngine(dataclasses.replace(GaitParams.kohl_stone_learned(), front_height_mm=105.0)).step(0.0)
    assert chest_ir_floor_mm(np.array(high)[:12]) > floor_low + 20.0
