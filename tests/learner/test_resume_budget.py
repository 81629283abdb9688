"""``ers7 learn --resume RUN --budget N`` extends a run's budget or refuses it with a message
(issue 12 item 5): it never exits 0 at the old budget."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from learner.cli import main
from learner.records import read_evaluations

BASE = ('seed = 3\nbudget_evaluations = 20\n[task]\nname = "abstract"\nfunction = 2\nnoise = 0.1\n'
        '[optimiser]\nname = "hill_climbing"\nt = 5\n')


def _run(tmp_path: Path, text: str = BASE) -> Path:
    tmp_path.mkdir(parents=True, exist_ok=True)
    cfg = tmp_path / "exp.toml"
    cfg.write_text(text)
    run_dir = tmp_path / "run"
    assert main(["learn", "--config", str(cfg), "--run-dir", str(run_dir), "--no-progress"]) == 0
    return run_dir


def _evaluations(run_dir: Path) -> list:
    return read_evaluations(run_dir / "evaluations.jsonl")


def test_a_larger_budget_continues_the_run_and_keeps_what_it_had(tmp_path, capsys):
    run_dir = _run(tmp_path)
    before = _evaluations(run_dir)
    assert len(before) == 20
    assert main(["learn", "--resume", str(run_dir), "--budget", "40", "--no-progress"]) == 0
    out, err = capsys.readouterr()
    assert "evaluations: 40" in out and "budget 20 -> 40 evaluations" in err
    after = _evaluations(run_dir)
    assert len(after) == 40 and after[:20] == before
    doc = json.loads((run_dir / "config.json").read_text())
    assert doc["config"]["budget_evaluations"] == 40 and doc["budget_history"] == [20, 40]


def test_extending_gives_the_run_one_uninterrupted_run_would_have(tmp_path):
    # 20 then 40 evaluations, resumed once, against a run that had 40 from the start
    extended = _run(tmp_path / "a")
    assert main(["learn", "--resume", str(extended), "--budget", "40", "--no-progress"]) == 0
    whole = _run(tmp_path / "b", BASE.replace("budget_evaluations = 20", "budget_evaluations = 40"))
    key = lambda e: (e.iteration, e.candidate, e.policy, e.score)  # noqa: E731
    assert [key(e) for e in _evaluations(extended)] == [key(e) for e in _evaluations(whole)]


def test_a_budget_below_what_was_done_is_refused_naming_it(tmp_path, capsys):
    run_dir = _run(tmp_path)
    assert main(["learn", "--resume", str(run_dir), "--budget", "10", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--budget 10" in err and "already made 20 evaluations" in err
    assert json.loads((run_dir / "config.json").read_text())["config"]["budget_evaluations"] == 20


@pytest.mark.parametrize("flag, value", [("--seed", "5"), ("--trials", "3")])
def test_what_a_run_cannot_change_on_resume_is_refused(tmp_path, capsys, flag, value):
    run_dir = _run(tmp_path)
    assert main(["learn", "--resume", str(run_dir), flag, value, "--no-progress"]) == 2
    assert f"with {flag} {value}" in capsys.readouterr().err


def test_the_same_budget_resumes_as_before(tmp_path, capsys):
    run_dir = _run(tmp_path)
    assert main(["learn", "--resume", str(run_dir), "--budget", "20", "--no-progress"]) == 0
    assert "budget" not in capsys.readouterr().err.replace("budget_evaluations", "")
    assert len(_evaluations(run_dir)) == 20


def test_a_budget_below_one_batch_is_refused_before_a_run_folder_is_made(tmp_path, capsys):
    run_dir = tmp_path / "run"
    assert main(["learn", "--task", "abstract", "--optimiser", "policy_gradient", "--budget", "4",
                 "--run-dir", str(run_dir), "--no-progress"]) == 2
    assert "smaller than one batch of policy_gradient (15 evaluations)" in capsys.readouterr().err
    assert not run_dir.exists()
