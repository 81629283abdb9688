"""The simulated robot as learning tasks: `ers7 learn --task gait-speed|acquisition`."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ers7.errors import ConfigError
from lab.experiments.tasks import AcquisitionTask, GaitSpeedTask, gait_params
from learner.tasks import TaskSpec

from tests.conftest import ROOT


def test_gait_speed_scores_the_fig7_initial_gait_like_the_walk_scenario_and_repeats_per_seed():
    task = TaskSpec("gait-speed", {"steer": False}).build()
    try:
        p = task.space.to_dict(task.space.initial)
        a, b = task(p, 5), task(p, 5)
        assert a == b and 120.0 < a < 150.0
        fast = dict(p, locus_length_mm=80.0)  # a longer stroke walks faster (issue 3 landscape)
        assert task(fast, 5) > a
    finally:
        task.close()


def test_gait_policies_are_mapped_and_clamped_to_the_gait_engine():
    from runtime.motion import PARAM_BOUNDS

    task = GaitSpeedTask()
    try:
        p = task.space.to_dict(task.space.initial)
    finally:
        task.close()
    gait = gait_params({**p, "locus_time_s": 9.0})
    assert gait.skew_multiplier == 0.35 and gait.front_height_mm == 77.0
    assert gait.locus_time_s == PARAM_BOUNDS["locus_time_s"].hi
    with pytest.raises(ConfigError, match="'front_locus_x_mm'"):
        gait_params({"front_locus_height_mm": 1.0})


def test_acquisition_scores_captures_per_trial_from_the_robot_s_own_sensor():
    task = AcquisitionTask(trials=2)
    try:
        assert task.space.name == "acquisition5"
        s = task(task.space.to_dict(task.space.initial), 5)
        assert s in (0.0, 0.5, 1.0)
        assert AcquisitionTask(trials=1, capture_sensor="chest_ir").space.name == "acquisition4"
    finally:
        task.close()
    with pytest.raises(ConfigError, match="'nose'"):
        AcquisitionTask(capture_sensor="nose")


def test_ers7_learn_runs_on_the_robot(tmp_path):
    run = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "lab.cli", "learn", "--task", "gait-speed", "--task-option", "steer=false",
                        "--optimiser",
                        "hill_climbing", "--optimiser-option", "t=3", "--budget", "3", "--seed", "2", "--run-dir", str(run), "--no-progress"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = (run / "evaluations.jsonl").read_text().splitlines()
    assert len(lines) == 3
    assert all(json.loads(ln)["score"] > 0 for ln in lines)
