"""``ers7 report`` says which runs it reports: a single ``--task`` run, or an experiment of an
unknown kind, is refused in one line naming what it is."""

from __future__ import annotations

import json

from lab.cli import main


def test_a_single_learning_run_is_named_and_pointed_at_its_own_summary(tmp_path, capsys):
    run = tmp_path / "single"
    assert main(["learn", "--task", "abstract", "--optimiser", "hill_climbing", "--optimiser-option", "t=2",
                 "--budget", "2", "--run-dir", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err.strip()
    assert "a single learning run" in err and "layered or compare" in err and "summary.md" in err
    assert len(err.splitlines()) == 1


def test_an_experiment_of_another_kind_is_refused(tmp_path, capsys):
    (tmp_path / "experiment.json").write_text(json.dumps({"kind": "sweep"}), encoding="utf-8")
    assert main(["report", str(tmp_path)]) == 2
    assert "kind 'sweep'" in capsys.readouterr().err
