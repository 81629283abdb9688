"""``ers7 replay`` of damaged recordings (issue 33 item 2): a cut, garbled, reordered or emptied
bus log or meta file is refused with one line (exit 2), or replayed as far as it reads and its
first difference named (exit 1); a clean copy still replays the same (exit 0); never a traceback."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lab.cli import main
from lab.media.observers import media_observers
from lab.media.recording import meta_path
from lab.sim.run import run_scenario

from tests.conftest import ROOT
from tests.lab.test_export_damaged import _damage

SCENARIO = ROOT / "scenarios" / "posture.toml"
TICKS = 200


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    log = tmp_path_factory.mktemp("rec") / "run.log"
    run_scenario(SCENARIO, bus_url="virtual:replay_damaged", max_ticks=TICKS, observers=media_observers(record=log))
    return log


def _copy(recorded: Path, work: Path) -> Path:
    log = work / "run.log"
    shutil.copy(recorded, log)
    shutil.copy(meta_path(recorded), meta_path(log))
    return log


def test_the_clean_recording_replays_the_same(recorded, capsys):
    work = Path(tempfile.mkdtemp())
    try:
        assert main(["replay", str(_copy(recorded, work))]) == 0
    finally:
        shutil.rmtree(work)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["log", "meta"]), op=st.sampled_from(["cut", "garble", "reorder", "empty"]),
       at=st.floats(0.0, 1.0), seed=st.integers(0, 2**31))
def test_a_damaged_recording_is_refused_in_one_line_or_its_difference_named(recorded, capsys, which, op, at, seed):
    work = Path(tempfile.mkdtemp())
    try:
        log = _copy(recorded, work)
        target = log if which == "log" else meta_path(log)
        target.write_bytes(_damage(target.read_bytes(), op, at, seed))
        capsys.readouterr()
        rc = main(["replay", str(log)])
        out = capsys.readouterr()
        assert "Traceback" not in out.err and "Traceback" not in out.out
        assert rc in (0, 1, 2), (which, op, rc, out.err)
        if rc == 2:
            lines = out.err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("ers7: error: "), out.err
        elif rc == 1:
            assert "first_difference:" in out.out, out.out[-2000:]
    finally:
        shutil.rmtree(work)
