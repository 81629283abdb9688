"""A run folder is tamper-evident on resume (issue 33 item 1): ``ers7 learn --resume`` recomputes the
configuration's digest, compares it with the run id and the checkpoint, and refuses an edited
``config.json`` with exit 2 naming the field, touching nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from learner.cli import main

BASE = ('seed = 3\nbudget_evaluations = 20\n[task]\nname = "abstract"\nfunction = 2\nnoise = 0.1\n'
        '[optimiser]\nname = "hill_climbing"\nt = 5\n')


def _run(tmp_path: Path, budget: int = 20) -> Path:
    cfg = tmp_path / "exp.toml"
    cfg.write_text(BASE.replace("budget_evaluations = 20", f"budget_evaluations = {budget}"))
    run_dir = tmp_path / "run"
    assert main(["learn", "--config", str(cfg), "--run-dir", str(run_dir), "--no-progress"]) == 0
    return run_dir


def _snapshot(run_dir: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(run_dir.iterdir()) if p.name != "config.json"}


def _edit(run_dir: Path, change) -> None:
    path = run_dir / "config.json"
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc, indent=2))


def _set(*keys_value):
    *keys, value = keys_value

    def change(doc):
        d = doc
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
    return change


@pytest.mark.parametrize("change, named", [
    (_set("config", "seed", 5), ["seed = 5", "started with 3"]),
    (_set("config", "optimiser", "name", "policy_gradient"), ['optimiser.name = "policy_gradient"',
                                                              'started with "hill_climbing"']),
    (_set("config", "optimiser", "t", 7), ["optimiser.t = 7", "started with 5"]),
    (_set("config", "task", "noise", 0.0), ["task.noise = 0.0", "started with 0.1"]),
    (_set("config", "budget_evaluations", 40), ["budget_evaluations = 40", "started with 10"]),
    (_set("run_id", "0123456789abcdef"), ['run_id = "0123456789abcdef"']),
])
def test_an_edited_config_is_refused_naming_the_field_and_nothing_is_touched(tmp_path, capsys, change, named):
    run_dir = _run(tmp_path, budget=10)
    before = _snapshot(run_dir)
    _edit(run_dir, change)
    capsys.readouterr()
    assert main(["learn", "--resume", str(run_dir), "--budget", "20", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "edited since the run started" in err and all(n in err for n in named), err
    assert _snapshot(run_dir) == before
    assert main(["learn", "--resume", str(run_dir), "--no-progress"]) == 2  # without --budget too
    assert _snapshot(run_dir) == before


def test_inverted_bounds_in_the_stored_space_are_refused(tmp_path, capsys):
    run_dir = _run(tmp_path, budget=10)
    before = _snapshot(run_dir)

    def invert(doc):
        p = doc["space"]["params"][3]
        p["lower"], p["upper"] = p["upper"], p["lower"]
    _edit(run_dir, invert)
    capsys.readouterr()
    assert main(["learn", "--resume", str(run_dir), "--budget", "20", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "space.params.3.lower = 1.0" in err and "space.params.3.upper = -1.0" in err, err
    assert _snapshot(run_dir) == before


def test_an_untouched_run_resumes_and_extends(tmp_path, capsys):
    run_dir = _run(tmp_path, budget=10)
    assert main(["learn", "--resume", str(run_dir), "--budget", "20", "--no-progress"]) == 0
    # and once extended, the budget history is the run's: a further resume is accepted
    assert main(["learn", "--resume", str(run_dir), "--no-progress"]) == 0


def test_a_checkpoint_without_the_starting_configuration_still_refuses_an_edit(tmp_path, capsys):
    # a version-2 checkpoint (before issue 33) keeps no copy of the configuration: the refusal
    # names the digest and the run id instead of the field
    run_dir = _run(tmp_path, budget=10)
    for name in ("checkpoint.json", "checkpoint.prev.json"):
        path = run_dir / name
        if path.exists():
            from learner.folder import _digest
            doc = json.loads(path.read_text())
            doc.pop("sha256")
            doc.pop("config")
            doc["version"] = 2
            path.write_text(json.dumps({**doc, "sha256": _digest(doc)}))
    _edit(run_dir, _set("config", "seed", 5))
    capsys.readouterr()
    assert main(["learn", "--resume", str(run_dir), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "edited since the run started" in err and "not to the run id" in err, err


def test_a_config_edited_with_a_matching_run_id_is_refused_by_its_checkpoint(tmp_path, capsys):
    from learner.config import RunConfig
    run_dir = _run(tmp_path, budget=10)
    before = _snapshot(run_dir)

    def forge(doc):
        doc["config"]["seed"] = 5
        doc["run_id"] = RunConfig.from_mapping(doc["config"]).run_id()  # self-consistent, but not the run's
    _edit(run_dir, forge)
    capsys.readouterr()
    assert main(["learn", "--resume", str(run_dir), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "seed = 5 (the run started with 3)" in err and "its checkpoints belong to run" in err, err
    assert _snapshot(run_dir) == before
