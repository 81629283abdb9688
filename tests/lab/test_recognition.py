"""Seed 004 Table 3 (issue 28 item 5): the counting on cases worked by hand, the ledger on a real
run (truth taken on the body's side, never reaching the robot), two seeded runs equal, the
files and ``--resume``."""

from __future__ import annotations

import dataclasses
import json

import pytest

from ers7.errors import ConfigError
from lab.bench.recognition import (FrameRecord, GaitArm, RecognitionConfig, RecognitionLedger, bench_recognition,
                                   frame_outcomes, group_counts, markdown, measure_run, ratios, recognition_scenario,
                                   summarise, tally)
from lab.sim.scenario import BallPlacement, RobotPlacement
from lab.sim.session import Session
from runtime.motion import FIG7_INITIAL

WALK = "supervise/gait/walk"
NONE = {"ball": 0, "beacon_yellow_left": 0, "beacon_sky_blue_right": 0, "goal_yellow": 0}


def frame(state=WALK, reported=(), **px) -> FrameRecord:
    return FrameRecord(0, 0.0, state, {**NONE, **px}, frozenset(reported))


def test_one_frame_by_hand():
    # ball in view and reported: tp; a beacon reported with none of it in the image: fp; a
    # beacon in view not reported: fn; a sliver of goal: neither; the rest: tn
    got = frame_outcomes({"ball": 120, "beacon_yellow_left": 0, "beacon_sky_blue_right": 400, "goal_yellow": 12,
                          "goal_sky_blue": 0}, {"ball", "beacon_yellow_left"}, min_visible_px=30)
    assert got == {"ball": "tp", "beacon_yellow_left": "fp", "beacon_sky_blue_right": "fn", "goal_yellow": "partial",
                   "goal_sky_blue": "tn"}
    assert frame_outcomes({"ball": 29}, {"ball"}, 30) == {"ball": "partial_reported"}
    assert frame_outcomes({"ball": 30}, {"ball"}, 30) == {"ball": "tp"}


def test_a_name_the_truth_does_not_know_is_refused():
    with pytest.raises(ConfigError, match="beacon_pink_pink"):
        frame_outcomes({"ball": 0}, {"beacon_pink_pink"})
    with pytest.raises(ConfigError, match="must be >= 0"):
        frame_outcomes({"ball": -1}, ())


def test_ratios_of_four_frames_by_hand():
    frames = [
        frame(reported={"ball", "beacon_yellow_left"}, ball=200, beacon_yellow_left=300),  # 2 tp, 2 tn
        frame(reported={"beacon_sky_blue_right"}, ball=200, beacon_yellow_left=300),       # 2 fn, 1 fp, 1 tn
        frame(reported={"ball"}, ball=50),                                                  # 1 tp, 3 tn
        frame(state="supervise/gait/find", reported={"goal_yellow"}),                       # not walking: 1 fp, 3 tn
    ]
    walking = tally((f for f in frames if f.walking), 30)
    assert walking["frames"] == 3
    g = group_counts(walking["objects"])
    assert g["ball"] == {"tp": 2, "fn": 1, "fp": 0, "tn": 0, "partial": 0, "partial_reported": 0}
    assert g["beacons"]["tp"] == 1 and g["beacons"]["fn"] == 1 and g["beacons"]["fp"] == 1
    assert g["beacons"]["tn"] == 3  # sky-blue-right out of view twice, yellow-left once
    r = ratios(g["overall"], walking["frames"])
    # 3 tp of 5 in view; 1 fp of 1 + 6 out of view; 1 of 4 reports false; 1 fp in 3 frames
    assert r == {"tp_ratio": pytest.approx(3 / 5), "fp_ratio": pytest.approx(1 / 7),
                 "false_share_of_reports": pytest.approx(1 / 4), "fp_per_frame": pytest.approx(1 / 3)}
    every = group_counts(tally(frames, 30)["objects"])
    assert every["goals"]["fp"] == 1 and every["overall"]["tn"] == 9


def _run(tp_fn_fp_tn, arm, seed):
    tp, fn, fp, tn = tp_fn_fp_tn
    objects = {"ball": {"tp": tp, "fn": fn, "fp": fp, "tn": tn, "partial": 0, "partial_reported": 0}}
    t = {"frames": tp + fn + fp + tn, "objects": objects}
    return {"arm": arm, "seed": seed, "counts": {"walking": t, "all": t}}


def test_summary_means_runs_and_tests_over_runs():
    arms = (GaitArm("fast", "l1_a"), GaitArm("stable", FIG7_INITIAL))
    fast = [_run((3, 7, 5, 95), "fast", s) for s in range(1, 5)]       # tp 0.3, fp 0.05 each run
    stable = [_run((5, 5, 2, 98), "stable", s) for s in range(1, 5)]   # tp 0.5, fp 0.02 each run
    s = summarise(fast + stable, arms)
    assert s["arms"]["fast"]["ball"]["tp_ratio"]["mean"] == 0.3
    assert s["arms"]["stable"]["overall"]["fp_ratio"]["mean"] == 0.02
    c = s["comparison"]["overall"]
    # every fast run below every stable run: the most extreme of the 70 splits, both tails
    assert c["tp_ratio"]["permutation_p"] == pytest.approx(2 / 70, abs=1e-4)
    assert c["tp_ratio"]["permutation_splits"] == 70
    assert c["tp_ratio"]["ratio_b_over_a"] == pytest.approx(5 / 3, abs=1e-3)
    assert c["fp_ratio"]["frame_z_p"] < 0.05


@pytest.fixture(scope="module")
def ball_ahead():
    """A short fixed start with the ball 500 mm ahead of the robot: in view in the first frames."""
    sc = recognition_scenario(FIG7_INITIAL, 2.0)
    exp = dataclasses.replace(sc.settings.experimenter, random_start=False)
    world = dataclasses.replace(sc.world, robot=RobotPlacement(-500.0, -600.0, 45.0),
                                ball=BallPlacement(-500.0 + 354.0, -600.0 + 354.0))
    return dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, experimenter=exp), world=world)


def test_the_ledger_counts_a_ball_in_view_as_seen(ball_ahead):
    r = measure_run(GaitArm("stable", FIG7_INITIAL), 3, 2.0, scenario=ball_ahead, keep_frames=True)
    frames = r["frames"]
    assert r["frames_without_truth"] == 0
    assert len(frames) == r["frames_recognised"] >= 55  # 2 s at 30 Hz
    assert set(r["stability"]) == {"accel_std_m_s2", "m_d", "m_theta"}
    assert [f.seq for f in frames] == sorted(f.seq for f in frames)
    seen = [f for f in frames if f.visible_px["ball"] >= 30]
    assert seen, "the ball 500 mm ahead is in view at the start"
    counts = group_counts(r["counts"]["all"]["objects"])
    assert counts["ball"]["tp"] >= 1
    assert counts["ball"]["tp"] + counts["ball"]["fn"] == len(seen)
    assert sum(sum(c.values()) for c in r["counts"]["all"]["objects"].values()) == 7 * len(frames)


def _robot_side(report: dict) -> dict:
    wall = {"wall_time_s", "realtime_factor", "recognition_frames", "body"}
    return {k: v for k, v in report.items() if k not in wall}


def test_the_truth_never_reaches_the_robot(ball_ahead):
    # the same run with and without the ledger: the robot does the same, bus and camera alike
    reports = []
    for observers in ((), (RecognitionLedger(),)):
        with Session(ball_ahead, bus_url="local:rectruth", seed=5, observers=observers) as s:
            reports.append(_robot_side(s.run()))
    assert reports[0] == reports[1]


def test_two_seeded_runs_agree_exactly():
    arm = GaitArm("fast", "l1_a")
    a = measure_run(arm, 2, 3.0, keep_frames=True)
    b = measure_run(arm, 2, 3.0, keep_frames=True)
    assert a["frames"] == b["frames"]
    assert a["counts"] == b["counts"]
    assert a["traversals"] == b["traversals"] and a["stability"] == b["stability"]


def test_files_resume_and_a_changed_configuration(tmp_path):
    cfg = RecognitionConfig(runs=1, robot_time_s=2.0)
    r = bench_recognition(cfg, out=tmp_path, progress=False, command="ers7 bench recognition --test")
    runs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert runs == ["fast-seed1.json", "stable-seed1.json"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["command"] == "ers7 bench recognition --test"
    assert summary["robot_time_s"] == pytest.approx(4.0, abs=0.05) and summary["wall_time_s"] > 0
    table = (tmp_path / "table3.md").read_text()
    assert "| fast (l1_a) | 0.33 |" in table and "| stable (kohl_stone_initial) | 0.46 |" in table
    assert table == markdown(r)
    again = bench_recognition(cfg, out=tmp_path, resume=True, progress=False)
    assert again["runs_resumed"] == 2 and again["robot_time_s_this_call"] == 0
    assert again["summary"] == r["summary"]
    pooled = bench_recognition(cfg, robots=2, progress=False)  # two processes: the same numbers
    assert pooled["summary"] == r["summary"]
    with pytest.raises(ConfigError, match="differs in min_visible_px"):
        bench_recognition(dataclasses.replace(cfg, min_visible_px=10), out=tmp_path, resume=True, progress=False)


def test_bad_configurations_are_refused():
    with pytest.raises(ConfigError, match="label"):
        GaitArm("fast gait", "l1_a")
    with pytest.raises(ConfigError, match="twice"):
        RecognitionConfig(arms=(GaitArm("a", "l1_a"), GaitArm("a", FIG7_INITIAL)))
    with pytest.raises(ConfigError, match="runs"):
        RecognitionConfig(runs=0)
    with pytest.raises(ConfigError, match="resume needs"):
        bench_recognition(RecognitionConfig(runs=1, robot_time_s=1.0), resume=True, progress=False)
    with pytest.raises(ConfigError, match="no_such_gait"):
        bench_recognition(RecognitionConfig(arms=(GaitArm("x", "no_such_gait"),), runs=1, robot_time_s=1.0),
                          progress=False)


def test_the_camera_roll_is_the_image_horizontal_out_of_the_field_plane():
    import math

    import numpy as np

    from fieldsim.camera_pose import CameraPoseField
    from lab.bench.recognition import camera_motion

    level = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # columns: optical axis, u, v
    a = math.radians(7.0)
    # rolled about the optical axis (field x): u and v turn in the y-z plane
    rolled = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])
    assert camera_motion(CameraPoseField(np.zeros(3), level), (0.0, 0.0)) == (0.0, 0.0)
    roll, smear = camera_motion(CameraPoseField(np.zeros(3), rolled), (3.0, 4.0))
    assert roll == pytest.approx(7.0) and smear == 5.0


def test_a_fast_gait_shakes_the_frames_more_than_a_steady_one():
    # seed 004's premise, in the camera's truth: the fast L1 gait against Fig 7's slow initial one,
    # the same seed and start; issue 32 item 6 (more rotated and more blurred frames)
    fast, steady = (measure_run(GaitArm(k, g), 4, 8.0)["camera_motion"]["walking"]
                    for k, g in (("fast", "l1_a"), ("stable", FIG7_INITIAL)))
    assert fast["frames"] > 50 and steady["frames"] > 50
    assert fast["roll_sd_deg"] > 3 * steady["roll_sd_deg"]
    assert fast["blur_mean_px"] > 2 * steady["blur_mean_px"]
    assert fast["blurred_share"] > steady["blurred_share"]
