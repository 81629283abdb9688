"""Acquisition and gait trials through the whole stack: camera, vision, behaviour, gait, body."""

from __future__ import annotations

import pytest

from ers7.errors import ConfigError
from lab.sim.run import run_scenario
from lab.sim.scenario import load_scenario

from tests.conftest import ROOT


def shortened(tmp_path, name, **replace):
    text = (ROOT / "scenarios" / name).read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / name
    p.write_text(text)
    return p


def test_acquisition_trials_report_every_trial_with_a_reason(tmp_path, channel_name):
    sc = shortened(tmp_path, "acquire.toml", **{"trials = 12": "trials = 3"})
    a = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=3)
    b = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=3)
    assert a["finished"] and a["trials"] == 3
    assert sum(a["outcomes"].values()) == 3 and a["captures"] == a["outcomes"]["captured"]
    assert set(a["outcomes"]) >= {"captured", "knocked_by_head", "bumped_by_body", "missed", "lost_ball",
                                  "timeout", "fell"}
    assert a["perception"]["frames_processed"] > 100 and a["perception"]["ball_seen"] > 0
    for key in ("robot_time_s", "wall_time_s"):
        assert a[key] > 0
    # the same seed gives the same trials
    assert a["outcomes"] == b["outcomes"] and a["robot_time_s"] == b["robot_time_s"]


def test_gait_trial_times_traversals_from_vision_with_stability_measures(tmp_path, channel_name):
    sc = shortened(tmp_path, "gait-trial.toml", **{"traversals = 3": "traversals = 1"})
    r = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=1)
    assert r["traversals"] == 1
    # perceived course / time: a trot of the learned gait (no-slip bound 181 mm/s)
    assert 80.0 < r["speed_mm_s"] < 200.0
    for key in ("accel_std_m_s2", "centroid_offset_px", "slope_error_deg", "m_d", "m_theta"):
        assert r[key] is not None and r[key] >= 0.0, key


def test_the_seed_000_learned_policy_pinches_a_ball_straight_ahead_at_full_speed(tmp_path, channel_name):
    # capture begun at 155 mm without slowing down: the chin lands beyond the ball's centre while
    # the robot walks on, and drags it back into the pocket (the pinch), rather than knocking it
    learned = ("policy = { slowdown_dist_mm = 193.0, slowdown_factor = 1.0, capture_angle_deg = 32.0, "
               "capture_dist_mm = 155.0, turn_cutoff_deg = 80.0 }")
    sc = shortened(tmp_path, "acquire-one.toml", **{"ball = { x_mm = -100.0, y_mm = 0.0 }": "ball = { x_mm = 0.0, y_mm = 0.0 }"})
    text = sc.read_text()
    sc.write_text(text[:text.index("policy = {")] + learned + "\n")
    r = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=0)
    assert r["policy"]["capture_dist_mm"] == 155.0 and r["trials"] == 1
    assert r["outcomes"]["captured"] == 1 and r["outcomes_truth"] == {"captured": 1}


def test_a_chest_ir_run_from_a_low_stance_warns_that_the_sensor_cannot_tell(tmp_path, channel_name):
    # the Fig 7 learned gait stands 75 mm high in front: the chest IR's ray meets the floor nearer
    # than the 110 mm "ball" threshold, so the seeds' chest-IR rule reads near with or without a ball
    sc = shortened(tmp_path, "acquire-one.toml", **{"trials = 1": 'trials = 1\ncapture_sensor = "chest_ir"'})
    r = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=0)
    assert r["capture_sensor"] == "chest_ir" and r["trials"] == 1
    assert r["chest_ir_blind_checks"] == 1
    assert len(r["warnings"]) == 1 and "no evidence" in r["warnings"][0]
    blind = [x for x in r["results"] if "the chest IR cannot tell" in x["detail"]]
    assert len(blind) == 1


def test_trials_need_the_camera(tmp_path):
    sc = shortened(tmp_path, "acquire.toml", **{"camera = true": "camera = false"})
    with pytest.raises(ConfigError, match="camera = true"):
        load_scenario(sc)


def test_a_bad_policy_is_refused_naming_the_parameter(tmp_path):
    sc = shortened(tmp_path, "acquire.toml", **{"slowdown_factor = 0.8": "slowdown_factor = 1.8"})
    with pytest.raises(ConfigError, match="slowdown_factor"):
        load_scenario(sc)


def test_faults_a_flat_battery_and_a_bus_silence_lose_no_finished_trial(tmp_path, channel_name):
    sc = shortened(tmp_path, "acquire.toml", **{
        "trials = 12": "trials = 3",
        'camera = true                      # the robot finds the ball by vision':
            'camera = true\nbattery_s = 25.0',
    })
    sc.write_text(sc.read_text() + "\n[faults]\ncamera_loss_rate = 0.1\ncamera_corrupt_rate = 0.05\n"
                  "drop_rate = 0.005\nsilences = [[8.0, 0.8]]\n")
    r = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=3)
    assert r["finished"] and r["trials"] == 3 and len(r["results"]) == 3
    f = r["faults"]
    assert f["camera_frames_lost"] > 0 and f["camera_frames_corrupted"] > 0 and f["silence_ticks"] == 100
    # damaged frames never reach vision: the ring's checksum drops every one that is read (a few
    # are never read: their FrameReady was lost on the bus)
    assert 0 < r["camera"]["ring"]["dropped"]["bad_checksum"] <= f["camera_frames_corrupted"]
    assert r["perception"]["errors"] == 0
    assert r["link_losses"] >= 1 and r["link_restores"] == r["link_losses"]
    # the battery ran flat, the robot stopped, the experimenter swapped it, the robot went on
    assert r["battery_swaps"] >= 1 and r["supervision"]["battery_changes"] >= 1
