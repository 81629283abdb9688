"""Comparisons (``kind = "compare"``, issue 31): the file's schema and its errors, a run end to end
on the abstract task (checkpoints where planned, a ranking, deterministic), killed with SIGKILL
twice and resumed to the very same results, and the short robot variant through the whole stack
with the experimenter's stopwatch beside the robot's own timing."""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import pytest

import lab.cli
from ers7.errors import ConfigError
from lab.experiments.compare import load_comparison, run_comparison
from lab.experiments.compare.results import collect
from lab.experiments.compare.results import checkpoints
from learner.folder import RunFolder
from learner.run import replay_incumbents
from tests.conftest import ROOT
from tests.killing import run_until

#: two methods, two runs each, on abstract function 0; incumbents re-scored every 8 evaluations
SMALL = """\
kind = "compare"
name = "small"
description = "two methods on abstract function 0"
seed = 5
runs = 2
budget_evaluations = 24

[task]
name = "abstract"
function = 0
noise = 0.1

[methods.policy_gradient]
name = "policy_gradient"
t = 4
eta = 2.0

[methods.hill_climbing]
name = "hill_climbing"
t = 4

[evaluation]
cells = 3
every_evaluations = 8

[seed_paper]
ranking = ["policy_gradient", "hill_climbing"]
"""


def _write(tmp_path: Path, text: str, name: str = "cmp.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("compare")
    run = d / "run"
    assert lab.cli.main(["learn", str(_write(d, SMALL)), "--run-dir", str(run)]) == 0
    return run


@pytest.mark.parametrize("edit, needle", [
    (("[evaluation]", "[evaluation]\ncolour = 3"), "evaluation.colour = 3: unknown key"),
    (('kind = "compare"', 'kind = "comparison"'), "kind = 'comparison': must be 'compare'"),
    (("[methods.hill_climbing]\nname = \"hill_climbing\"", "[methods.hill_climbing]\nnome = \"x\""),
     "must be an optimiser table with a name"),
    (("cells = 3", "cells = 0"), "evaluation.cells = 0: must be an integer ≥ 1"),
    (("[evaluation]", "[evaluation.task]\nname = \"abstract\"\n[evaluation]"), "evaluation.task.name = 'abstract'"),
    (("t = 4\neta", "t = -1\neta"), "[methods.policy_gradient]"),
    (("runs = 2", "runs = 2\ninitial_gait = \"no_such_gait\""), "initial_gait = 'no_such_gait': no such gait"),
])
def test_bad_input_names_file_key_and_value(tmp_path, edit, needle):
    old, new = edit
    assert old in SMALL
    with pytest.raises(ConfigError) as e:
        load_comparison(_write(tmp_path, SMALL.replace(old, new)))
    assert needle in str(e.value) and "cmp.toml" in str(e.value)


@pytest.mark.parametrize("name", ["gait-pg", "gait-pg-short", "gait-compare", "gait-compare-short"])
def test_shipped_comparisons_load(name):
    comp = load_comparison(ROOT / "experiments" / f"{name}.toml")
    assert comp.task["name"] == "gait-trial" and comp.initial_gait == "kohl_stone_initial"


def test_the_fast_start_is_gait_pg_from_l1_a():
    fast, base = (load_comparison(ROOT / "experiments" / f"{n}.toml") for n in ("gait-pg-from-l1a", "gait-pg"))
    assert fast.initial_gait == "l1_a" and fast.task == base.task and fast.methods == base.methods
    assert fast.budget_evaluations == base.budget_evaluations and fast.evaluation == base.evaluation


@pytest.mark.parametrize("name", ["acquisition-4p", "acquisition-4p-short"])
def test_the_seed_001_comparisons_use_the_chest_ir_on_a_stance_that_sees_the_floor(name):
    comp = load_comparison(ROOT / "experiments" / f"{name}.toml")
    assert comp.task["capture_sensor"] == "chest_ir" and comp.task["gait"] == "l1_a"
    assert comp.initial_policy() == {"slowdown_dist_mm": 200.0, "slowdown_factor": 0.7, "capture_angle_deg": 15.0,
                                     "capture_dist_mm": 110.0}  # seed 001 Table II, "Initial"
    pg = next(m for m in comp.methods if m.label == "policy_gradient")
    assert pg.optimiser["include_base"] is True and pg.optimiser["eta"] == 1.0  # seed 001 Fig 3, Table I


def test_the_full_experiments_are_the_seeds():
    pg = load_comparison(ROOT / "experiments" / "gait-pg.toml")
    (m,) = pg.methods
    assert (m.optimiser["name"], m.optimiser["t"], m.optimiser["eta"]) == ("policy_gradient", 15, 2.0)
    assert pg.budget_evaluations // 15 == 23 and pg.task["traversals"] == 3  # seed 002: 23 iterations, 3 each
    cmp = load_comparison(ROOT / "experiments" / "gait-compare.toml")
    assert [m.optimiser["name"] for m in cmp.methods] == ["policy_gradient", "hill_climbing", "amoeba", "genetic"]
    assert cmp.runs >= 2 and cmp.budget_evaluations == 350  # seed 003: 350 evaluations, 2 runs each


def test_a_comparison_end_to_end(small_run):
    res = collect(small_run)
    assert set(res["methods"]) == {"policy_gradient", "hill_climbing"}
    for label, m in res["methods"].items():
        assert len(m["runs"]) == 2
        for r in m["runs"]:
            # 4 evaluations an iteration: re-scored after 8, 16 and 24 evaluations
            assert [c["evaluations"] for c in r["checkpoints"]] == [8, 16, 24]
            assert all(c["n"] == 3 for c in r["checkpoints"]) and r["final"]["iteration"] == 6
            # the re-scored policy is the optimiser's incumbent after that iteration
            folder = RunFolder.open(small_run / "runs" / r["name"])
            assert r["final"]["policy"] == dict(folder.policy("incumbent")[0])
        assert m["final"]["n"] == 6 and m["final"]["low"] <= m["final"]["mean"] <= m["final"]["high"]
    assert sorted(res["ranking"]) == ["hill_climbing", "policy_gradient"]
    a, b = res["ranking"]
    assert res["methods"][a]["final"]["mean"] >= res["methods"][b]["final"]["mean"]
    assert res["pairwise"][0]["a"] == a and 0 <= res["pairwise"][0]["p_value"] <= 1
    assert res["initial"]["n"] == 3
    text = (small_run / "report" / "summary.md").read_text(encoding="utf-8")
    assert "The seed's ranking: policy_gradient > hill_climbing" in text
    assert (small_run / "report" / "curves.png").stat().st_size > 10_000


def test_checkpoints_follow_the_evaluations_spent(small_run):
    folder = RunFolder.open(small_run / "runs" / "policy_gradient-0")
    assert checkpoints(folder, 8) == [2, 4, 6]
    assert checkpoints(folder, 0) == [6]
    assert checkpoints(folder, 10) == [3, 5, 6]  # the first iteration at or past 10, 20; and the last
    pis = replay_incumbents(folder.path)
    assert len(pis) == 7 and pis[0] == folder.space.to_dict(folder.space.initial)


def test_two_seeded_comparisons_agree_exactly(small_run, tmp_path):
    run = run_comparison(load_comparison(_write(tmp_path, SMALL)), tmp_path / "again", progress=False)
    got, want = collect(run), collect(small_run)
    for r in (got, want):
        r.pop("costs")
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)


def test_a_second_run_into_the_folder_is_refused(small_run):
    with pytest.raises(ConfigError, match="is not empty; use --resume"):
        run_comparison(load_comparison(small_run.parent / "cmp.toml"), small_run, progress=False)


def _run_until_fast(cmd, path, count):
    run_until(cmd, path, count, poll_s=0.02)  # the abstract task's trials are short: look often


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_killed_twice_and_resumed_gives_the_uninterrupted_results(small_run, tmp_path):
    # a trial delay, so that the kills land inside a learner run and inside an evaluation
    slow = SMALL.replace("noise = 0.1", "noise = 0.1\ntrial_delay_s = 0.02")
    ref = run_comparison(load_comparison(_write(tmp_path, slow, "ref.toml")), tmp_path / "ref", progress=False)
    exp = _write(tmp_path, slow)
    run = tmp_path / "run"
    _run_until_fast([sys.executable, "-m", "lab.cli", "learn", str(exp), "--run-dir", str(run)],
               run / "runs" / "hill_climbing-0" / "evaluations.jsonl", 5)
    _run_until_fast([sys.executable, "-m", "lab.cli", "learn", "--resume", str(run)],
               run / "eval" / "hill_climbing-0" / "evaluations.jsonl", 4)
    assert lab.cli.main(["learn", "--resume", str(run), "--robots", "2", "--backend", "process"]) == 0
    got, want = collect(run), collect(ref)
    for r in (got, want):
        r.pop("costs")
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)


def test_the_short_robot_variant_times_itself_beside_the_stopwatch(tmp_path, capsys):
    run = tmp_path / "gps"
    assert lab.cli.main(["learn", str(ROOT / "experiments" / "gait-pg-short.toml"), "--run-dir", str(run)]) == 0
    res = collect(run)
    ini = res["initial"]
    (r,) = res["methods"]["policy_gradient"]["runs"]
    assert [c["evaluations"] for c in r["checkpoints"]] == [4, 8]
    for s in (ini, *r["checkpoints"]):
        # the robot clocks by vision over a course it believes is start_dist - finish_dist long;
        # the experimenter's tape and stopwatch measure the same interval on ground truth
        assert s["n"] == 2 and 50 < s["mean"] < 400
        assert 0.8 < s["truth"]["mean"] / s["mean"] < 1.25
    c = res["costs"]
    assert c["trials"] == 8 + 2 * 3 and c["robot_time_s"] > 8 * 10  # every trial's robot time counted
    assert lab.cli.main(["report", str(run)]) == 0
    out = capsys.readouterr().out
    assert "summary:" in out and (run / "report" / "volume.png").exists()
    text = (run / "report" / "summary.md").read_text(encoding="utf-8")
    assert "ground truth" in text and "## The learned parameters" in text


def test_the_short_seed_001_variant_counts_beside_ground_truth(tmp_path):
    run = tmp_path / "a4"
    assert lab.cli.main(["learn", str(ROOT / "experiments" / "acquisition-4p-short.toml"), "--run-dir", str(run)]) == 0
    res = collect(run)
    assert set(res["methods"]) == {"policy_gradient", "hill_climbing"} and res["initial"] is None
    for label, m in res["methods"].items():
        f = m["final"]
        # 2 cells of 2 trials: the robot's own count and the world's, each with its Wilson interval
        for key in ("count", "count_truth"):
            c = f[key]
            assert c["trials"] == 4 and 0 <= c["captures"] <= 4
            assert c["wilson95"][0] <= c["rate"] <= c["wilson95"][1]
        assert f["mean"] == pytest.approx(f["count"]["rate"])  # the score is the robot's own count
    text = (run / "report" / "summary.md").read_text(encoding="utf-8")
    assert "robot's count (Wilson 95 %)" in text and "ground truth's count (Wilson 95 %)" in text


def test_a_copied_partial_run_resumes_where_it_was_copied_to(small_run, tmp_path):
    # the long runs are committed part-done and resumed from the copy on another machine
    import shutil

    part = tmp_path / "part"
    shutil.copytree(small_run, part)
    stages = json.loads((part / "stages.json").read_text(encoding="utf-8"))
    for k in ("eval/hill_climbing-1", "runs/hill_climbing-1"):
        stages.pop(k)
    (part / "stages.json").write_text(json.dumps(stages), encoding="utf-8")
    shutil.rmtree(part / "eval" / "hill_climbing-1")
    log = part / "runs" / "hill_climbing-1" / "evaluations.jsonl"
    log.write_text("".join(log.read_text(encoding="utf-8").splitlines(keepends=True)[:-5]), encoding="utf-8")
    moved = tmp_path / "moved"
    shutil.move(part, moved)
    assert lab.cli.main(["learn", "--resume", str(moved), "--no-progress"]) == 0
    got, want = collect(moved), collect(small_run)
    for r in (got, want):
        r.pop("costs")
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)
