"""100 kill -9s, at random lines of every phase of a run — resume, asking, evaluating, writing a
record, fsync, telling, writing the checkpoint, the report its caller writes (as ``ers7 learn``
does) — each followed by a resume; every run
ends with exactly the evaluations and optimiser state of an uninterrupted run, no finished
evaluation is computed twice beyond the one in flight at each kill, and no kill looks like damage.

The run is a forked copy of this process (no interpreter start-up per kill, so 100 kills take a
few seconds); a trace function counts the lines executed in the run's own code by phase and
sends SIGKILL to itself at the chosen one.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

import learner.evaluate
from learner.records import QUARANTINE_NAME, read_evaluations
from learner.config import RunConfig
from learner.report import write_reports
from learner.run import run_learning
from learner.tasks import TaskSpec

KILLS = 100
LEARNER = Path(learner.evaluate.__file__).parent
FILES = {str(LEARNER / n) for n in ("run.py", "folder.py", "config.py", "records.py", "evaluate.py",
                                    "policy_gradient.py", "optimiser.py", "report.py")}
FILES.add(str(Path(__import__("ers7.files").files.__file__)))
PHASE_OF_FUNCTION = {
    "write_checkpoint": "checkpoint", "write_file": "checkpoint", "atomic_write": "checkpoint",
    "fsync_dir": "checkpoint",
    "append": "record", "record": "record", "sync": "record",
    "evaluate": "evaluate", "_run": "evaluate", "run_trials": "evaluate",
    "load_checkpoint": "resume", "_read_checkpoint": "resume", "_read_told": "resume", "read_config": "resume",
    "scan_evaluations": "resume", "parse_record": "resume", "_reconcile": "resume", "_match_batch": "resume",
    "__init__": "resume", "_move": "resume", "_open": "resume", "_refill": "resume", "check_folder": "resume",
    "run_learning": "loop",
}
PHASES = ("resume", "loop", "optimiser", "evaluate", "record", "checkpoint", "report")


def _phase(code) -> str:
    name = PHASE_OF_FUNCTION.get(code.co_name)
    if name is not None:
        return name
    if code.co_filename.endswith("report.py"):
        return "report"
    return "optimiser" if code.co_filename.endswith(("policy_gradient.py", "optimiser.py")) else "loop"


def _config() -> RunConfig:
    return RunConfig(TaskSpec("abstract", {"function": 3, "noise": 0.3}), "policy_gradient", {"t": 5},
                     budget_evaluations=40, seed=11)


def _child(run_dir: Path, phase: str | None, n: int, counts_fd: int, computed_fd: int) -> None:
    """In the forked child: run (or resume) with a tracer that kills at line ``n`` of ``phase``."""
    counts = dict.fromkeys(PHASES, 0)

    def local(frame, event, arg):
        if event == "line":
            p = _phase(frame.f_code)
            counts[p] += 1
            if p == phase and counts[p] == n:
                os.kill(os.getpid(), signal.SIGKILL)
        return local

    def tracer(frame, event, arg):
        return local if frame.f_code.co_filename in FILES else None

    real = learner.evaluate.run_trials

    def counted(task, policy, seeds):
        out = real(task, policy, seeds)
        os.write(computed_fd, b".")  # unbuffered: a kill right after still counts it
        return out

    learner.evaluate.run_trials = counted
    sys.settrace(tracer)
    config = _config()
    write_reports(config, run_learning(config, run_dir, resume=(run_dir / "config.json").exists(), progress=False,
                                       log=lambda m: None))
    sys.settrace(None)
    os.write(counts_fd, json.dumps(counts).encode())


def _fork_run(run_dir: Path, phase: str | None, n: int, computed: Path) -> tuple[int, dict | None]:
    """Run once in a forked child; returns (signal that ended it or 0, line counts if it finished)."""
    r, w = os.pipe()
    cfd = os.open(computed, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
    pid = os.fork()
    if pid == 0:  # the child: never return into pytest
        code = 1
        try:
            os.close(r)
            _child(run_dir, phase, n, w, cfd)
            code = 0
        except BaseException:  # noqa: BLE001 -- report and leave
            import traceback
            traceback.print_exc()
        finally:
            os._exit(code)
    os.close(w)
    os.close(cfd)
    with os.fdopen(r, "rb") as f:
        data = f.read()
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        return os.WTERMSIG(status), None
    assert os.WEXITSTATUS(status) == 0, "the run failed (traceback above)"
    return 0, json.loads(data)


def _final(run_dir: Path):
    ckpt = json.loads((run_dir / "checkpoint.json").read_text())
    evs = sorted(read_evaluations(run_dir / "evaluations.jsonl"), key=lambda e: (e.iteration, e.candidate))
    return ckpt["optimiser"], ckpt["told"], evs


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_random_kills_in_every_phase_lose_nothing(tmp_path):
    # the uninterrupted run, in this process: it also warms what each child would otherwise
    # import or load (matplotlib and its fonts)
    run_learning(_config(), tmp_path / "ref", progress=False, log=lambda m: None)
    reference = _final(tmp_path / "ref")
    assert len(reference[2]) == 40
    sig, lines = _fork_run(tmp_path / "counted", None, 0, tmp_path / "counted.computed")
    assert sig == 0 and all(lines[p] > 0 for p in PHASES), lines
    assert _final(tmp_path / "counted") == reference

    rng = np.random.default_rng(2026)
    kills = dict.fromkeys(PHASES, 0)
    folders = 0
    while sum(kills.values()) < KILLS:
        folders += 1
        d, computed = tmp_path / f"run{folders}", tmp_path / f"run{folders}.computed"
        killed_here = 0
        while True:
            phase = PHASES[sum(kills.values()) % len(PHASES)]
            # a line early enough in this phase that the attempt is likely to reach it
            n = int(rng.integers(1, max(2, lines[phase] // 3)))
            sig, _ = _fork_run(d, phase, n, computed)
            if sig == 0:
                break
            assert sig == signal.SIGKILL
            kills[phase] += 1
            killed_here += 1
        assert _final(d) == reference, f"folder {folders} after {killed_here} kills differs"
        assert not (d / QUARANTINE_NAME).exists(), "a kill left a line that looks damaged"
        # each kill loses at most the evaluation in flight; nothing finished is computed again
        assert computed.stat().st_size <= 40 + killed_here, (computed.stat().st_size, killed_here)
        assert (d / "curve.png").exists() and (d / "summary.md").exists()
    assert all(kills[p] >= KILLS // len(PHASES) for p in PHASES), kills
