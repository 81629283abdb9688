"""`learn export RUN_DIR --policy FILE` on the learner alone (no robot)."""

from __future__ import annotations

import json

import pytest

from learner.cli import load_run_policy, main, register_exporter
from learner.errors import ConfigError


def test_policy_export_writes_the_incumbent_or_the_best(tmp_path):
    run = tmp_path / "run"
    assert main(["learn", "--task", "abstract", "--optimiser", "policy_gradient", "--optimiser-option", "t=4",
                 "--budget", "8", "--seed", "3", "--run-dir", str(run), "--no-progress"]) == 0
    out = tmp_path / "p.json"
    assert main(["learn", "export", str(run), "--policy", str(out)]) == 0
    doc = json.loads(out.read_text())
    policy, info = load_run_policy(run)
    assert doc["policy"] == policy and doc["iterations"] == info["iterations"] == 2
    assert doc["evaluations"] == 8 and doc["space"]["name"] == info["space"]["name"]
    best, info = load_run_policy(run, "best")
    assert info["score"] is not None and best != policy
    with pytest.raises(ConfigError, match="--which 'worst'"):
        load_run_policy(run, "worst")


def test_exporter_names_are_checked():
    with pytest.raises(ConfigError, match="'policy'"):
        register_exporter("policy", lambda *a: "", "again")
    with pytest.raises(ConfigError, match="'no-dash'"):
        register_exporter("no-dash", lambda *a: "", "bad")
