"""Supervision: falls, battery change and resume, link loss -- none loses a finished result."""

from __future__ import annotations

import json
import math

import pytest

from behaviors.acquisition_policy import AcquisitionPolicy5
from behaviors.results import Event, ResultLog
from behaviors.supervisor import (BatteryWatch, FallDetector, StuckDetector, SupervisionConfig,
                                  lost_for_s)
from behaviors.testing import lying_accel_m_s2
from ers7.errors import ConfigError

from .fakeworld import FakeWorld
from .helpers import acquisition

LEARNED = AcquisitionPolicy5.seed000_learned_gait_a()


def test_fall_detector_needs_a_sustained_tilt_and_ignores_trot_impacts():
    f = FallDetector(SupervisionConfig(fall_confirm_s=0.25))
    for k in range(100):   # a 20 m/s^2 sideways jolt every 10th tick while walking
        f.update(k * 0.008, (0.0, 20.0 if k % 10 == 0 else 0.0, 9.81), (True, False, False, True))
    assert not f.fallen
    for k in range(100, 160):
        f.update(k * 0.008, lying_accel_m_s2(), (False,) * 4)
    assert f.fallen and f.tilt_deg > 80.0 and "no paw contact" in f.why()
    assert not f.upright
    for k in range(160, 260):
        f.update(k * 0.008, (0.0, 0.0, 9.81), (True,) * 4)
    assert f.upright and not f.fallen


def test_battery_watch_and_stuck_detector_and_lost_time():
    b = BatteryWatch(SupervisionConfig(battery_low_pct=3.0, battery_resume_pct=90.0))
    b.update(2.5)
    assert b.low and not b.swapped
    b.update(100.0)
    assert b.swapped and not b.low
    s = StuckDetector(window_s=1.0, progress_mm=40.0)
    assert not any(s.update(k * 0.1, True, 500.0 - 100.0 * k * 0.1) for k in range(30))
    assert [s.update(3.0 + k * 0.1, True, 200.0) for k in range(12)][-1]
    assert not s.update(5.0, False, 200.0)
    assert lost_for_s(10.0, None, 4.0) == 6.0 and lost_for_s(10.0, 9.5, 4.0) == 0.5


def test_config_validation_names_the_bad_value():
    with pytest.raises(ConfigError, match=r"SupervisionConfig\.fall_confirm_s = -1: must be a finite number > 0"):
        SupervisionConfig(fall_confirm_s=-1)
    with pytest.raises(ConfigError, match=r"fall_tilt_deg = 90\.0: must be a finite number < 90"):
        SupervisionConfig(fall_tilt_deg=90.0)
    with pytest.raises(ConfigError, match="battery_low_pct = 95.0: must be below battery_resume_pct"):
        SupervisionConfig(battery_low_pct=95.0)
    with pytest.raises(ConfigError, match=r"StuckDetector\.progress_mm = 0\.0: must be a finite number > 0"):
        StuckDetector(window_s=1.0, progress_mm=0.0)


def test_battery_low_stops_reports_battery_change_and_resumes_after_the_swap_keeping_results():
    w = FakeWorld(body_mm=100.0)
    c, _, _ = acquisition(LEARNED, w.percepts, trials=3)
    w.run(c, 30000, until=lambda: len(c.results.results) == 1)
    first = c.results.results[0]
    w.run(c, 3000, until=lambda: "/approach" in c.state_path)   # into the next trial
    w.battery_pct = 2.0
    w.run(c, 5)
    assert c.state_path == "supervise/battery_change"
    assert c.motion.leg_request.__class__.__name__ == "Stand"
    w.run(c, 500)                     # it waits as long as it takes
    assert c.state_path == "supervise/battery_change" and not c.finished
    assert c.results.results == (first,)
    kinds = [e.kind for e in c.results.events]
    assert "battery_change" in kinds and "trial_interrupted" in kinds
    w.battery_pct = 100.0             # the swap
    w.run(c, 30000)
    rs = c.results.results
    assert c.finished and rs[0] == first and [r.index for r in rs] == [0, 1, 2]
    assert c.report_dict()["supervision"]["battery_changes"] == 1
    exported = json.loads(c.results_json())
    assert [r["index"] for r in exported["results"]] == [0, 1, 2]
    assert exported["results"][0]["outcome"] == first.outcome


def test_a_lost_link_stands_the_robot_drops_the_open_trial_and_resumes():
    w = FakeWorld(body_mm=100.0)
    c, _, _ = acquisition(LEARNED, w.percepts, trials=2)
    w.run(c, 30000, until=lambda: len(c.results.results) == 1)
    # trial 2 under way: its approach has begun (100 ticks after trial 1 the robot is still
    # turning round, between trials, with nothing open to drop)
    w.run(c, 30000, until=lambda: "approach" in c.state_path)
    first = c.results.results[0]
    c.on_link_lost()
    assert c.motion.leg_request.__class__.__name__ == "Stand"
    c.on_link_restored()
    w.run(c, 4)  # one command buffer: one decision
    assert c.state_path == "supervise/link_lost"
    # the open trial is dropped, not scored: no result for it, and an event that says so
    dropped = [e for e in c.results.events if e.kind == "trial_interrupted"]
    assert len(dropped) == 1 and "dropped (link_lost)" in dropped[0].detail, c.results.events
    assert len(c.results.results) == 1 and c.results.results[0] == first
    w.run(c, 30000)
    assert c.finished and len(c.results.results) == 2
    # ... and it ran again from the start, after the link came back
    assert c.results.results[0] == first
    assert c.results.results[1].index == 1 and c.results.results[1].start_s >= dropped[0].t_s
    assert c.report_dict()["supervision"]["link_losses"] == 1


def test_the_result_log_is_append_only_and_refuses_non_records():
    log = ResultLog()
    log.append(Event(0.0, "fall"))
    with pytest.raises(ValueError, match="not a result record"):
        log.append({"outcome": "captured"})
    assert isinstance(log.results, tuple) and isinstance(log.events, tuple)
    assert not hasattr(log, "remove") and not hasattr(log, "clear")
    assert json.loads(log.to_json()) == {"results": [], "events": [
        {"t_s": 0.0, "kind": "fall", "detail": ""}]}


def test_a_robot_that_stays_down_reports_needs_help_once():
    w = FakeWorld()
    c, _, _ = acquisition(LEARNED, w.percepts)
    w.run(c, 10)
    w.accel = lying_accel_m_s2()
    w.run(c, int(16.0 / 0.008))
    assert c.results.event_counts().get("needs_help") == 1
    assert math.isclose(c.results.results[0].end_s, c.results.events[0].t_s)
