"""The landmark-timed gait trial: traversal timing from percepts, the score, seed 004's
stability measures, turning at the ends, and interruptions."""

from __future__ import annotations

import math

import pytest

from behaviors.controllers import GaitTrialController
from behaviors.gait_trial import GaitTrialConfig, _crossing_s
from behaviors.testing import StaticPercepts
from ers7.errors import ConfigError
from runtime.motion import TurnInPlace, Walk
from runtime.world_model import LandmarkObservation

from .fakeworld import FakeWorld
from .helpers import GAIT, Driver

MARKS = {"beacon_a": (-2000.0, 0.0), "beacon_b": (2000.0, 0.0)}
#: the fake world's walking speed: within what GAIT's feet can push (its no-slip speed, 181 mm/s,
#: times the trial's max_speed_ratio 1.5), so that the robot believes its clock
V_MM_S = 250.0


def test_crossing_time_is_interpolated_between_frames():
    assert _crossing_s(1000.0, (1.0, 1100.0), (2.0, 900.0)) == pytest.approx(1.5)
    assert _crossing_s(1000.0, (1.0, 1200.0), (2.0, 1100.0)) is None
    assert _crossing_s(1000.0, (1.0, 900.0), (2.0, 800.0)) is None   # already past


def test_three_traversals_timed_from_vision_score_the_walking_speed():
    w = FakeWorld(robot=(-1500.0, 0.0, 0.0), landmarks=MARKS, max_speed_mm_s=V_MM_S)
    c = GaitTrialController(GAIT, w.percepts, config=GaitTrialConfig())
    w.run(c, 20000)
    assert c.finished
    rs = c.results.results
    assert [r.to for r in rs] == ["beacon_b", "beacon_a", "beacon_b"]
    for r in rs:
        assert r.course_mm == 1500.0
        assert r.speed_mm_s == pytest.approx(V_MM_S, rel=0.03)
        assert r.time_s == pytest.approx(1500.0 / r.speed_mm_s)
    rep = c.report_dict()
    assert rep["speed_mm_s"] == pytest.approx(sum(r.speed_mm_s for r in rs) / 3)
    # Between legs it turned in place to find the other landmark.
    assert sum(t.reason == "turn to the other landmark" for t in c.transitions) == 3


def test_a_slower_gait_scores_lower():
    speeds = []
    for v in (V_MM_S, V_MM_S / 2):
        w = FakeWorld(robot=(-1500.0, 0.0, 0.0), landmarks=MARKS, max_speed_mm_s=v)
        c = GaitTrialController(GAIT, w.percepts)
        w.run(c, 30000)
        speeds.append(c.report_dict()["speed_mm_s"])
    assert speeds[0] == pytest.approx(2 * speeds[1], rel=0.05)


def test_a_leg_started_inside_the_start_line_is_walked_but_not_timed():
    w = FakeWorld(robot=(0.0, 0.0, 0.0), landmarks=MARKS, max_speed_mm_s=V_MM_S)  # 2000 mm from b < 2200 start line
    c = GaitTrialController(GAIT, w.percepts, config=GaitTrialConfig(traversals=1))
    w.run(c, 20000)
    assert c.results.results[0].to == "beacon_a"
    assert c.results.event_counts()["traversal_untimed"] == 1


def test_a_traversal_clocked_faster_than_the_gait_can_walk_is_discarded_and_walked_again():
    # a world that carries the robot at 5x what this gait's feet could push it (a timing error,
    # to the robot): the leg is logged as implausible and walked again, never scored
    from runtime.motion import expected_speed_mm_s

    nominal = expected_speed_mm_s(GAIT)
    w = FakeWorld(robot=(-1500.0, 0.0, 0.0), landmarks=MARKS, max_speed_mm_s=5.0 * nominal)
    c = GaitTrialController(GAIT, w.percepts, config=GaitTrialConfig(traversals=1))
    w.run(c, 20000)
    assert len(c.results.results) == 0 and c.results.event_counts()["traversal_implausible"] >= 2
    # at the ratio's edge the same world is timed: 1.2x the no-slip speed is plausible
    w = FakeWorld(robot=(-1500.0, 0.0, 0.0), landmarks=MARKS, max_speed_mm_s=1.2 * nominal)
    c = GaitTrialController(GAIT, w.percepts, config=GaitTrialConfig(traversals=1))
    w.run(c, 20000)
    assert len(c.results.results) == 1 and "traversal_implausible" not in c.results.event_counts()


def _walk_with_measures(accel_z, offset_px, slope_deg):
    p = StaticPercepts()
    # 312 mm/s of landmark closing is 1.7x GAIT's no-slip speed: this test is about the measures,
    # so its bound on a plausible clock is set above that
    c = GaitTrialController(GAIT, p, config=GaitTrialConfig(traversals=1, max_speed_ratio=2.0))
    d = Driver(c)
    dist = 2500.0
    k = 0
    while not c.finished and k < 5000:
        if k % 4 == 0:
            p.set_landmark(LandmarkObservation("beacon_b", d.t_s, dist, 0.0, offset_px, slope_deg))
            if c.state_path.endswith("walk"):
                dist -= 10.0
        d.step(accel_m_s2=(0.0, 0.0, accel_z(k)))
        k += 1
    return c


def test_stability_measures_per_traversal_from_accelerometer_and_landmark_image():
    c = _walk_with_measures(lambda k: 9.81 + (1.0 if k % 2 else -1.0), (3.0, 4.0), 80.0)
    r = c.results.results[0]
    assert r.accel_std_xyz_m_s2 == pytest.approx((0.0, 0.0, 1.0), abs=1e-9)
    assert r.accel_std_m_s2 == pytest.approx(1.0 / 3.0)
    assert r.centroid_offset_px == pytest.approx(5.0)
    assert r.m_d == pytest.approx(5.0 / math.hypot(104.0, 80.0))
    assert r.slope_error_deg == pytest.approx(10.0) and r.m_theta == pytest.approx(10.0 / 90.0)
    assert r.frames == pytest.approx(150, abs=1)             # 1500 mm at 10 mm per frame
    # 10 mm per 4-tick frame = 312.5 mm/s
    assert r.speed_mm_s == pytest.approx(10.0 / 0.032)
    steady = _walk_with_measures(lambda k: 9.81, (0.0, 0.0), 90.0).results.results[0]
    assert steady.accel_std_m_s2 == pytest.approx(0.0, abs=1e-9)
    assert steady.centroid_offset_px == 0.0
    assert steady.slope_error_deg == 0.0


def test_walk_heads_for_the_landmark_and_find_turns_toward_it():
    p = StaticPercepts()
    c = GaitTrialController(GAIT, p)
    d = Driver(c)
    p.set_landmark(LandmarkObservation("beacon_b", 0.0, 3000.0, math.radians(-40.0)))
    d.buffers(3)
    assert c.state_path == "supervise/gait/find"
    assert isinstance(c.motion.leg_request, TurnInPlace) and c.motion.leg_request.rate_rad_s < 0
    p.set_landmark(LandmarkObservation("beacon_b", d.t_s, 3000.0, math.radians(5.0)))
    d.buffers(2)
    assert c.state_path == "supervise/gait/walk"
    assert c.motion.leg_request == Walk(1.0, 5.0)


def test_no_landmark_at_all_stops_the_trial_explicitly():
    c = GaitTrialController(GAIT, StaticPercepts(), config=GaitTrialConfig(find_timeout_s=1.0))
    d = Driver(c)
    d.step(200)
    assert c.finished and c.report_dict()["stopped"] and c.report_dict()["traversals"] == 0
    assert any("no landmark found in 1.0 s" in t.reason for t in c.transitions)
    assert c.results.event_counts() == {"trial_stopped": 1}


def test_a_fall_discards_the_traversal_in_progress():
    w = FakeWorld(robot=(-1500.0, 0.0, 0.0), landmarks=MARKS, max_speed_mm_s=V_MM_S)
    c = GaitTrialController(GAIT, w.percepts, config=GaitTrialConfig(traversals=1))
    w.run(c, 700)    # past the start line
    w.accel = (0.0, 9.81, 0.0)
    w.run(c, 200)
    w.accel = (0.0, 0.0, 9.81)
    w.run(c, 20000)
    assert c.results.event_counts()["traversal_discarded"] == 1
    assert c.supervisor.fall_count == 1 and len(c.results.results) == 1


def test_gait_config_validation():
    with pytest.raises(ConfigError, match="start_dist_mm = 500.0: must exceed finish_dist_mm"):
        GaitTrialConfig(start_dist_mm=500.0)
    with pytest.raises(ConfigError, match=r"GaitTrialConfig\.traversals = 0: must be an integer >= 1"):
        GaitTrialConfig(traversals=0)
    with pytest.raises(ConfigError, match="both 'x'"):
        GaitTrialConfig(landmark_a="x", landmark_b="x")
