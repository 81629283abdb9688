"""Resume: a run killed with SIGKILL at an arbitrary moment continues losing no finished
evaluation and ends exactly where an uninterrupted run ends; corrupt and foreign checkpoints are
refused with a message and the previous good one is used."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from learner.errors import CheckpointError, ConfigError
from learner.config import RunConfig
from learner.records import read_evaluations
from learner.report import write_reports
from learner.run import run_learning
from learner.tasks import TaskSpec

ROOT = Path(__file__).resolve().parents[2]


def _config(seed: int = 4, delay: float = 0.0) -> RunConfig:
    return RunConfig(TaskSpec("abstract", {"function": 1, "noise": 0.2, "trial_delay_s": delay}),
                     "policy_gradient", {"t": 5}, budget_evaluations=60, trials_per_policy=1, seed=seed)


def _final(run_dir: Path):
    ckpt = json.loads((run_dir / "checkpoint.json").read_text())
    evs = sorted(read_evaluations(run_dir / "evaluations.jsonl"), key=lambda e: (e.iteration, e.candidate))
    return ckpt["optimiser"], evs


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref") / "run"
    run_learning(_config(delay=0.01), d, progress=False)
    return _final(d)


def test_kill_minus_nine_then_resume_loses_nothing(tmp_path, reference):
    run_dir = tmp_path / "run"
    cfg = tmp_path / "exp.toml"
    cfg.write_text(
        'seed = 4\nbudget_evaluations = 60\ntrials_per_policy = 1\n'
        '[task]\nname = "abstract"\nfunction = 1\nnoise = 0.2\ntrial_delay_s = 0.01\n'
        '[optimiser]\nname = "policy_gradient"\nt = 5\n'
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "learner", "learn", "--config", str(cfg), "--run-dir", str(run_dir), "--no-progress"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    jsonl = run_dir / "evaluations.jsonl"
    try:
        # Kill mid-iteration (t = 5): once 17 evaluations are on disk, at whatever point it is.
        for _ in range(3000):
            if jsonl.exists() and jsonl.read_bytes().count(b"\n") >= 17:
                break
            if proc.poll() is not None:
                pytest.fail(f"run ended before it could be killed: {proc.stderr.read().decode()}")
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    before = read_evaluations(jsonl)
    assert 17 <= len(before) < 60
    messages: list[str] = []
    result = run_learning(_config(delay=0.01), run_dir, resume=True, progress=False, log=messages.append)
    assert any("resumed at iteration" in m for m in messages)
    state, evs = _final(run_dir)
    # Every evaluation finished before the kill is kept, none is run twice, and the end state is
    # exactly the uninterrupted run's.
    assert [e for e in evs if (e.iteration, e.candidate) in {(b.iteration, b.candidate) for b in before}] == \
        sorted(before, key=lambda e: (e.iteration, e.candidate))
    assert len({(e.iteration, e.candidate) for e in evs}) == len(evs) == 60
    assert (state, evs) == reference
    assert result.evaluations == 60
    # the run writes no report; its caller does (ers7 learn), from the result
    assert not (run_dir / "curve.png").exists() and not (run_dir / "summary.md").exists()
    write_reports(_config(delay=0.01), result)
    for name in ("config.json", "curve.png", "summary.md", "checkpoint.prev.json"):
        assert (run_dir / name).exists(), name


def _interrupted_run(tmp_path: Path) -> Path:
    """A finished run rewound to look crashed: its newest checkpoint is at iteration 12 of 12,
    the previous at 11 — so a resume from either must reproduce the same end."""
    d = tmp_path / "run"
    run_learning(_config(), d, progress=False)
    return d


def test_corrupt_checkpoint_is_refused_and_the_previous_used(tmp_path):
    d = _interrupted_run(tmp_path)
    good = _final(d)
    (d / "checkpoint.json").write_text('{"format": "ers7.learner.checkpoint", "trunc')
    messages: list[str] = []
    run_learning(_config(), d, resume=True, progress=False, log=messages.append)
    assert any("refused checkpoint.json: corrupt" in m for m in messages), messages
    assert any("using the previous good checkpoint checkpoint.prev.json" in m for m in messages), messages
    assert _final(d) == good


def test_tampered_checkpoint_fails_its_digest(tmp_path):
    d = _interrupted_run(tmp_path)
    good = _final(d)
    doc = json.loads((d / "checkpoint.json").read_text())
    doc["iteration"] = 3
    (d / "checkpoint.json").write_text(json.dumps(doc))
    messages: list[str] = []
    run_learning(_config(), d, resume=True, progress=False, log=messages.append)
    assert any("digest mismatch" in m for m in messages), messages
    # the edited iteration was not believed: the run resumed from the previous good checkpoint
    # and ended exactly where it had, with no evaluation run twice
    assert any("using the previous good checkpoint checkpoint.prev.json" in m for m in messages), messages
    assert _final(d) == good
    state, evs = _final(d)
    assert len({(e.iteration, e.candidate) for e in evs}) == len(evs) == 60


def test_foreign_checkpoint_is_refused(tmp_path):
    d = _interrupted_run(tmp_path)
    good = _final(d)
    other = tmp_path / "other"
    run_learning(_config(seed=5), other, progress=False)
    shutil.copy(other / "checkpoint.json", d / "checkpoint.json")
    messages: list[str] = []
    run_learning(_config(), d, resume=True, progress=False, log=messages.append)
    assert any("refused checkpoint.json: foreign" in m for m in messages), messages
    assert _final(d) == good


def test_no_usable_checkpoint_is_an_error(tmp_path):
    d = _interrupted_run(tmp_path)
    for name in ("checkpoint.json", "checkpoint.prev.json"):
        (d / name).write_text("garbage")
    with pytest.raises(CheckpointError, match="no usable checkpoint"):
        run_learning(_config(), d, resume=True, progress=False, log=lambda m: None)


def test_truncated_last_line_is_cut_and_refilled(tmp_path):
    d = _interrupted_run(tmp_path)
    good = _final(d)
    # Rewind: drop the newest checkpoint and cut the last record in half, as a crash would.
    os.replace(d / "checkpoint.prev.json", d / "checkpoint.json")
    data = (d / "evaluations.jsonl").read_bytes()
    cut = data[: data.rstrip(b"\n").rfind(b"\n") + 1] + b'{"iteration": 11, "cand'
    (d / "evaluations.jsonl").write_bytes(cut)
    run_learning(_config(), d, resume=True, progress=False, log=lambda m: None)
    assert _final(d) == good


def test_new_run_refuses_an_existing_folder_and_resume_needs_one(tmp_path):
    d = _interrupted_run(tmp_path)
    with pytest.raises(ConfigError, match="already holds a run"):
        run_learning(_config(), d, progress=False)
    with pytest.raises(ConfigError, match="no config.json"):
        run_learning(_config(), tmp_path / "empty", resume=True, progress=False)
