"""Layered experiments (``lab.experiments.layered``, ``ers7 learn EXPERIMENT.toml``, ``ers7 report``): the shipped
files load, bad input is named, a tiny experiment runs end to end through the whole robot stack,
its report has its keys, and a run killed with SIGKILL twice and resumed (the last part on a pool
of two robots) ends with the very results of the uninterrupted run."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import lab.cli
from ers7.errors import ConfigError
from lab.experiments.chinpinch_report import REPORT_KEYS, _pct, read_before
from lab.experiments.layered import collect_results, derived_seed, load_experiment
from learner.records import read_evaluations
from tests.conftest import ROOT
from tests.killing import run_until

#: a tiny experiment: L1 learned on gait a (one iteration of 2 one-traversal policies), b is a
#: shipped gait, L2 one iteration of 2 one-trial policies, 1-trial evaluations, transfer a -> b
TINY = """\
kind = "layered"
name = "tiny"
seed = 3
[layers.L1]
F = "gait parameters"
O = "a gait"
T = "one steered traversal"
M = "policy gradient, t = 2, one iteration"
h = "h1"
budget_evaluations = 2
[layers.L1.task]
name = "gait-speed"
steer = true
traversals = 1
[layers.L1.optimiser]
name = "policy_gradient"
t = 2
eta = 2.0
[layers.L1.gaits.a]
[layers.L1.gaits.b]
from_gait = "kohl_stone_learned"
[layers.L2]
F = "ball angle and distance"
O = "lower the head or not"
T = "one trial per policy"
M = "policy gradient, t = 2, include_base"
h = "h2"
iterations = 1
[layers.L2.task]
name = "acquisition"
capture_sensor = "head_tilt"
trials = 1
[layers.L2.optimiser]
name = "policy_gradient"
t = 2
eta = 2.0
include_base = true
[evaluation]
trials = 1
chunk_trials = 1
repeats = 2
curve_gaits = ["a"]
transfer_from = "a"
transfer_to = ["b"]
"""


def _write(folder: Path, text: str, name: str = "exp.toml") -> Path:
    p = folder / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The tiny experiment, uninterrupted and inline: (run folder, stdout of ers7 learn)."""
    folder = tmp_path_factory.mktemp("layered")
    exp = _write(folder, TINY)
    out = subprocess.run([sys.executable, "-m", "lab.cli", "learn", str(exp), "--run-dir", str(folder / "run")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return folder / "run", out.stdout


# --- configuration ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["chin-pinch.toml", "chin-pinch-short.toml"])
def test_shipped_experiments_load(name):
    exp = load_experiment(ROOT / "experiments" / name)
    assert {"F", "O", "T", "M", "h"} <= set(exp.l1.text) and all(exp.l2.text.values())
    assert exp.l2.optimiser["include_base"] is True and exp.l2.optimiser["t"] == 8
    assert exp.l2.task["trials"] == 12 and exp.l2.task["capture_sensor"] == "head_tilt"
    space = exp.l2_config(exp.gaits[0], "kohl_stone_learned").resolved_space()
    assert space.to_dict(space.epsilon) == {"slowdown_dist_mm": 10.0, "slowdown_factor": 0.1,
                                            "capture_angle_deg": 5.0, "capture_dist_mm": 10.0,
                                            "turn_cutoff_deg": 10.0}  # seed 000 Table 2
    assert exp.initial_policy() == {"slowdown_dist_mm": 200.0, "slowdown_factor": 0.8, "capture_angle_deg": 15.0,
                                    "capture_dist_mm": 110.0, "turn_cutoff_deg": 90.0}


def test_the_full_experiment_is_seed_000s():
    exp = load_experiment(ROOT / "experiments" / "chin-pinch.toml")
    assert [g.key for g in exp.gaits] == ["a", "b", "c"] and not any(g.from_gait for g in exp.gaits)
    cfg = exp.l1_config(exp.gaits[0])
    assert cfg.task.params == {"steer": True, "traversals": 3} and cfg.budget_evaluations <= 350
    assert cfg.optimiser_options == {"t": 15, "eta": 2.0}
    assert exp.iterations == 8 and exp.l2.budget_evaluations == 64
    ev = exp.evaluation
    assert (ev.trials, ev.repeats, ev.transfer_from, ev.transfer_to) == (100, 5, "a", ("b", "c"))
    seeds = {exp.l1_config(g).seed for g in exp.gaits} | {exp.l2_config(g, "x").seed for g in exp.gaits}
    assert len(seeds) == 6  # every run its own seed, all from the run seed


@pytest.mark.parametrize("edit, needle", [
    (("seed = 3", "seed = 3\ncolour = 1"), "colour = 1: unknown key"),
    (("include_base = true", "include_base = false"), "include_base = true"),
    (("chunk_trials = 1", "chunk_trials = 3"), "evaluation.chunk_trials = 3: must divide"),
    (('from_gait = "kohl_stone_learned"', 'from_gait = "no_such_gait"'),
     "layers.L1.gaits.b.from_gait = 'no_such_gait': not a shipped gait"),
    (('capture_sensor = "head_tilt"', 'capture_sensor = "head_tilt"\ngait = "x"'), "layers.L2.task.gait = 'x'"),
    (('transfer_to = ["b"]', 'transfer_to = ["z"]'), "evaluation.transfer_to = ['z']"),
    (("t = 2\neta = 2.0\ninclude_base", "t = 1\neta = 2.0\ninclude_base"), "layers.L2.optimiser.t = 1"),
    (("traversals = 1", "traversals = 0"), "[layers.L1] task.traversals = 0"),
])
def test_bad_input_names_file_key_and_value(tmp_path, capsys, edit, needle):
    path = _write(tmp_path, TINY.replace(*edit))
    with pytest.raises(ConfigError) as e:
        load_experiment(path)
    assert str(path) in str(e.value) and needle in str(e.value)
    assert lab.cli.main(["learn", str(path), "--run-dir", str(tmp_path / "r")]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_learner_flags_do_not_apply_to_a_layered_experiment(tmp_path, capsys):
    path = _write(tmp_path, TINY)
    assert lab.cli.main(["learn", str(path), "--budget", "3", "--run-dir", str(tmp_path / "r")]) == 2
    assert "--budget 3: does not apply" in capsys.readouterr().err


def test_seeds_derive_from_the_run_seed():
    assert derived_seed(3, "l1", "a") == derived_seed(3, "l1", "a")
    assert len({derived_seed(s, st, g) for s in (0, 1) for st in ("l1", "l2", "eval") for g in "ab"}) == 12


# --- the whole path ---------------------------------------------------------------------------


def test_tiny_experiment_end_to_end(tiny_run):
    run, stdout = tiny_run
    assert "gait a: capture rate before" in stdout and "gait b: capture rate before" in stdout
    assert f"curve: {run / 'report' / 'fig4_a.png'}" in stdout
    assert f"summary: {run / 'report' / 'summary.md'}" in stdout
    for p in ("experiment.json", "stages.json", "gaits/l1_a.toml", "l1/a/checkpoint.json", "l2/a/checkpoint.json",
              "l2/b/checkpoint.json", "eval/a/evaluations.jsonl", "eval/b/evaluations.jsonl",
              "l1/a/curve.png", "l1/a/summary.md", "l2/b/curve.png", "l2/b/summary.md"):  # each run's reports
        assert (run / p).is_file(), p
    assert not (run / "l1" / "b").exists()  # b is a shipped gait: no L1 run
    l2a = json.loads((run / "l2" / "a" / "config.json").read_text())["config"]
    assert l2a["task"]["gait"] == str((run / "gaits" / "l1_a.toml").resolve())  # L2 walks on h1
    r = collect_results(run)
    assert r["finished"]
    a, b = r["gaits"]["a"], r["gaits"]["b"]
    assert [c["iteration"] for c in a["curve"]] == [0, 1] and b["curve"] is None
    assert a["initial"]["trials"] == 2 and a["learned"]["repeats_done"] == 2
    assert r["transfer"]["to"]["b"]["transferred"]["policy"] == a["best"]["policy"]
    cells = read_evaluations(run / "eval" / "a" / "evaluations.jsonl")
    assert len(cells) == 2 + 2 + 2  # curve (2 base policies), initial and learned x 2 repeats, 1 trial each


def test_report_writes_its_keys(tiny_run, capsys):
    run, _ = tiny_run
    assert lab.cli.main(["report", str(run)]) == 0
    out = capsys.readouterr().out
    assert "tables:" in out and "figure 4 (gait a):" in out
    doc = json.loads((run / "report" / "summary.json").read_text())
    assert set(REPORT_KEYS) <= set(doc)
    assert set(doc["results"]["gaits"]) == {"a", "b"}
    for key in ("h1", "l2", "curve", "best", "initial", "learned", "t_test"):
        assert key in doc["results"]["gaits"]["a"]
    assert set(doc["paths"]) >= {"tables", "summary", "json", "figures", "curve"}
    assert any("slowdown_factor" in k for k in doc["findings"])
    tables = (run / "report" / "tables.md").read_text()
    for heading in ("## Layers", "## Table 3", "Seed 000 (its Table 3)", "Welch's two-sample t-test", "## Table 4",
                    "## Figure 4", "## The seed's findings"):
        assert heading in tables
    assert (run / "report" / "fig4_a.png").stat().st_size > 1000


def test_report_sets_an_earlier_run_beside_this_one(tiny_run, tmp_path, capsys):
    run, _ = tiny_run
    assert lab.cli.main(["report", str(run)]) == 0
    old = json.loads((run / "report" / "summary.json").read_text())
    old["results"]["gaits"]["a"]["initial"]["rate"] = 0.7  # an earlier run that captured 70 %
    (tmp_path / "summary.json").write_text(json.dumps(old))
    assert lab.cli.main(["report", str(run), "--before", str(tmp_path / "summary.json")]) == 0
    tables = (run / "report" / "tables.md").read_text()
    now = _pct(json.loads((run / "report" / "summary.json").read_text())["results"]["gaits"]["a"]["initial"]["rate"])
    assert "## Before and after" in tables and f"| A | 70% → {now} |" in tables
    with pytest.raises(ConfigError, match="--before"):
        read_before(tmp_path / "missing.json")


def test_report_of_a_folder_without_a_layered_run_exits_2(tmp_path, capsys):
    assert lab.cli.main(["report", str(tmp_path)]) == 2
    assert "experiment.json" in capsys.readouterr().err


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_killed_twice_and_resumed_gives_the_uninterrupted_results(tiny_run, tmp_path):
    ref, _ = tiny_run
    exp = _write(tmp_path, TINY)
    run = tmp_path / "run"
    # first kill inside L2 on gait a, then inside the evaluation on gait a
    run_until([sys.executable, "-m", "lab.cli", "learn", str(exp), "--run-dir", str(run)],
               run / "l2" / "a" / "evaluations.jsonl", 1)
    run_until([sys.executable, "-m", "lab.cli", "learn", "--resume", str(run)],
               run / "eval" / "a" / "evaluations.jsonl", 3)
    assert lab.cli.main(["learn", "--resume", str(run), "--robots", "2", "--backend", "process"]) == 0
    got, want = collect_results(run), collect_results(ref)
    for r in (got, want):
        r.pop("run_dir")
        for g in r["gaits"].values():
            for key in ("h1",):
                g.pop(key)
    assert json.loads(json.dumps(got)) == json.loads(json.dumps(want))
    for part in ("l1/a", "l2/a", "l2/b", "eval/a", "eval/b"):
        a = {(e.iteration, e.candidate): (e.policy, e.trial_seeds, e.score)
             for e in read_evaluations(run / part / "evaluations.jsonl")}
        b = {(e.iteration, e.candidate): (e.policy, e.trial_seeds, e.score)
             for e in read_evaluations(ref / part / "evaluations.jsonl")}
        assert a == b, part


def _gait(n_learned):
    curve = [{"iteration": i, "rate": r, "wilson95": [r - 0.05, r + 0.05], "trials": 100, "captures": int(100 * r)}
             for i, r in enumerate((0.3, 0.5, 0.8, 0.6))]
    ev = lambda rates: {"rates": rates, "captures": int(100 * sum(rates)), "trials": 100 * len(rates),  # noqa: E731
                        "mean_ci95": [min(rates) - 0.02, max(rates) + 0.02] if len(rates) >= 2 else [None, None]}
    return {"curve": curve, "best": {"iteration": 2}, "initial": ev([0.6, 0.62, 0.64, 0.6, 0.62]),
            "learned": ev([0.74, 0.72][:n_learned])}


@pytest.mark.parametrize("n_learned, how", [(1, "pooled Wilson 95 %"), (2, "pooled Wilson 95 %")])
def test_fig4_marks_the_chosen_best_its_re_measure_and_the_seeds_numbers(tmp_path, n_learned, how):
    from lab.experiments.chinpinch_report import _figure

    labels = _figure(tmp_path / "f.png", "a", _gait(n_learned))
    assert (tmp_path / "f.png").stat().st_size > 1000
    assert "chosen as best: iteration 2, 80 % on the curve" in labels
    assert any(lb.startswith("best learned, re-measured") and how in lb for lb in labels)
    assert any(lb.startswith("initial: 62 %") and "t 95 %" in lb for lb in labels)  # five repeats: a t interval
    assert "seed 000: initial 26 %" in labels and "seed 000: best learned 77 %" in labels
