"""The benchmark commands at toy sizes: they run, write their files, and print JSON last.
(Speed and quality numbers come from the full benchmarks, never from these tests.)"""

from __future__ import annotations

import json

import numpy as np
import pytest

from learner.abstract import ABSTRACT_12D, abstract_functions
from learner.bench_abstract import run_once
from learner.cli import main


def test_abstract_functions_are_fixed_and_normalised():
    fs = abstract_functions()
    assert len(fs) == 10
    f = fs[0]
    assert f.normalised(np.zeros(12)) == 0.0
    assert f.f_max >= float(f(np.zeros(12)))
    a = abstract_functions.__wrapped__()  # a fresh build gives the same functions
    assert all(float(x(np.full(12, 0.3))) == float(y(np.full(12, 0.3))) for x, y in zip(a, fs))


def test_runs_are_deterministic_and_within_budget():
    v1, seen1 = run_once("amoeba", 2, 0.1, 0, 100)
    v2, seen2 = run_once("amoeba", 2, 0.1, 0, 100)
    assert v1 == v2 and np.array_equal(seen1, seen2)
    assert len(seen1) <= 100 and all(ABSTRACT_12D.contains(x) for x in seen1)


def test_bench_abstract_json(tmp_path, capsys):
    rc = main(["bench", "abstract", "--seeds", "2", "--functions", "1", "--noise", "0", "0.3",
               "--budget", "45", "--volume-seeds", "1", "--out", str(tmp_path), "--json"])
    assert rc == 0
    out = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(out[-1])
    assert summary["noise_levels"] == [0.0, 0.3] and set(summary["mean"]) == {
        "policy_gradient", "hill_climbing", "amoeba", "genetic"}
    for name in ("abstract_fig11.png", "abstract_table.md", "abstract_fig10_volume.png", "abstract_volume.md"):
        assert (tmp_path / name).stat().st_size > 0


def test_bench_bbob_json(tmp_path, capsys):
    pytest.importorskip("cocoex")
    rc = main(["bench", "bbob", "--dims", "2", "--functions", "101", "--seeds", "1", "--budget", "60",
               "--optimisers", "policy_gradient", "amoeba", "--out", str(tmp_path), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(summary["mean_rank"]["2"]) == {"policy_gradient", "amoeba"}
    assert (tmp_path / "bbob_table.md").exists() and (tmp_path / "bbob_ranks.png").exists()


def test_bench_bad_arguments_exit_2(tmp_path, capsys):
    assert main(["bench", "abstract", "--seeds", "0", "--out", str(tmp_path), "--json"]) == 2
    assert "need seeds ≥ 1" in capsys.readouterr().err
