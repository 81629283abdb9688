"""``ers7 report`` of a damaged comparison folder (issue 33 item 2): a cut, garbled, reordered or
emptied ``experiment.json``, ``stages.json``, run or evaluation log is refused in one line (exit
2) or reported as far as it reads (exit 0, the summary written whole); never a traceback."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lab.cli
from tests.lab.test_compare import SMALL, _write
from tests.lab.test_export_damaged import _damage

FILES = ("experiment.json", "stages.json", "runs/policy_gradient-0/evaluations.jsonl",
         "runs/policy_gradient-0/checkpoint.json", "runs/hill_climbing-1/config.json",
         "eval/policy_gradient-0/evaluations.jsonl", "eval/initial/evaluations.jsonl")


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    d = tmp_path_factory.mktemp("cmp_damaged")
    run = d / "run"
    assert lab.cli.main(["learn", str(_write(d, SMALL)), "--run-dir", str(run)]) == 0
    assert all((run / f).exists() for f in FILES)
    return run


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(FILES), op=st.sampled_from(["cut", "garble", "reorder", "empty"]),
       at=st.floats(0.0, 1.0), seed=st.integers(0, 2**31))
def test_a_damaged_comparison_is_refused_in_one_line_or_reported_as_far_as_it_reads(small, capsys, which, op, at, seed):
    work = Path(tempfile.mkdtemp())
    try:
        run = work / "run"
        shutil.copytree(small, run)
        shutil.rmtree(run / "report", ignore_errors=True)
        target = run / which
        target.write_bytes(_damage(target.read_bytes(), op, at, seed))
        capsys.readouterr()
        rc = lab.cli.main(["report", str(run)])
        out = capsys.readouterr()
        assert "Traceback" not in out.err
        assert rc in (0, 2), (which, op, rc, out.err)
        if rc == 2:
            lines = out.err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("ers7: error: "), out.err
            assert "layered run" not in lines[0] or which != "experiment.json", lines[0]  # what it is, not a guess
        else:
            text = (run / "report" / "summary.md").read_text(encoding="utf-8")
            assert text.startswith("# small") and "Regenerate:" in text
    finally:
        shutil.rmtree(work)
