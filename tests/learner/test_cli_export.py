"""`learn export RUN_DIR --policy FILE` on the learner alone (no robot)."""

from __future__ import annotations

import json

import pytest

from learner.cli import main, register_exporter
from learner.errors import ConfigError
from learner.folder import RunFolder


def test_policy_export_writes_the_incumbent_or_the_best(tmp_path):
    run = tmp_path / "run"
    assert main(["learn", "--task", "abstract", "--optimiser", "policy_gradient", "--optimiser-option", "t=4",
                 "--budget", "8", "--seed", "3", "--run-dir", str(run), "--no-progress"]) == 0
    out = tmp_path / "p.json"
    assert main(["learn", "export", str(run), "--policy", str(out)]) == 0
    doc = json.loads(out.read_text())
    folder = RunFolder.open(run)
    policy, score = folder.policy()
    assert doc["policy"] == policy and doc["iterations"] == folder.iterations == 2 and score is None
    assert doc["evaluations"] == len(folder.evaluations) == 8 and doc["space"]["name"] == folder.space.name
    assert doc["space"] == json.loads((run / "config.json").read_text())["space"]
    best, score = folder.policy("best")
    assert score is not None and best != policy
    assert score == max(e.score for e in folder.evaluations)
    with pytest.raises(ConfigError, match="--which 'worst'"):
        folder.policy("worst")


def test_a_run_folder_that_is_not_one_is_refused_naming_the_file(tmp_path):
    with pytest.raises(ConfigError, match=r"none/config\.json: no readable run"):
        RunFolder.open(tmp_path / "none")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "config.json").write_text('{"format": "something else"}')
    with pytest.raises(ConfigError, match=r"bad/config\.json: not a run's config\.json"):
        RunFolder.open(tmp_path / "bad")
    (tmp_path / "bad" / "config.json").write_text('{"format": "ers7.learner.run", "config": {}}')
    with pytest.raises(ConfigError, match=r"bad/config\.json: no readable run \('run_id'\)"):
        RunFolder.open(tmp_path / "bad")


def test_exporter_names_are_checked():
    with pytest.raises(ConfigError, match="'policy'"):
        register_exporter("policy", lambda *a: "", "again")
    with pytest.raises(ConfigError, match="'no-dash'"):
        register_exporter("no-dash", lambda *a: "", "bad")


def test_policy_export_refuses_a_folder_or_a_loop_in_one_line_and_writes_nothing(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["learn", "--task", "abstract", "--optimiser", "hill_climbing", "--optimiser-option", "t=2",
                 "--budget", "2", "--run-dir", str(run), "--no-progress"]) == 0
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    for bad, needle in ((tmp_path, "is a folder"), (tmp_path / "loop", "loop")):
        capsys.readouterr()
        assert main(["learn", "export", str(run), "--policy", str(bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "--policy" in err and needle in err, err
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary file left behind
