"""Damaged run folders (issue 33 item 2): a cut, garbled, reordered or emptied ``config.json``,
``checkpoint.json`` (and its previous copy) or ``evaluations.jsonl`` is refused by ``--resume``
and ``learn export`` in one line (exit 2), or read as far as it can be vouched for -- damaged
evaluation lines quarantined, a damaged checkpoint replaced by its previous copy -- and the run
goes on (exit 0); never a traceback."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from learner.cli import main
from tests.lab.test_export_damaged import _damage

BASE = ('seed = 3\nbudget_evaluations = 12\n[task]\nname = "abstract"\nfunction = 2\nnoise = 0.1\n'
        '[optimiser]\nname = "hill_climbing"\nt = 4\n')
FILES = ("config.json", "checkpoint.json", "checkpoint.prev.json", "evaluations.jsonl")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    work = tmp_path_factory.mktemp("rf")
    cfg = work / "exp.toml"
    cfg.write_text(BASE)
    run = work / "run"
    assert main(["learn", "--config", str(cfg), "--run-dir", str(run), "--no-progress"]) == 0
    assert all((run / f).exists() for f in FILES)
    return run


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(FILES), op=st.sampled_from(["cut", "garble", "reorder", "empty"]),
       at=st.floats(0.0, 1.0), seed=st.integers(0, 2**31))
def test_a_damaged_run_folder_is_refused_in_one_line_or_read_as_far_as_it_can_be_vouched_for(
        finished, capsys, which, op, at, seed):
    work = Path(tempfile.mkdtemp())
    try:
        run = work / "run"
        shutil.copytree(finished, run)
        target = run / which
        target.write_bytes(_damage(target.read_bytes(), op, at, seed))
        for argv in (["learn", "--resume", str(run), "--budget", "16", "--no-progress"],
                     ["learn", "export", str(run), "--policy", str(work / "policy.json")]):
            capsys.readouterr()
            rc = main(argv)
            out = capsys.readouterr()
            assert "Traceback" not in out.err, out.err
            assert rc in (0, 2), (which, op, argv[1], rc, out.err)
            if rc == 2:
                lines = out.err.strip().splitlines()
                assert len(lines) == 1 and lines[0].startswith("ers7 learn") and str(run) in lines[0], out.err
            elif argv[1] == "export":
                json.loads((work / "policy.json").read_text())  # what it wrote reads back whole
    finally:
        shutil.rmtree(work)
