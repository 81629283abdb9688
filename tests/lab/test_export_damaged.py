"""``ers7 export`` of damaged recordings (issue 33 item 2): a cut, truncated, garbled, reordered or
emptied log, truth, frames or meta file is either refused with one line (exit 2) or exported as
far as it can be vouched for, with the rest named under ``warnings``; never a traceback, never a
half-written MCAP."""

from __future__ import annotations

import json
import random
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from lab.media.export import main
from lab.media.observers import media_observers
from lab.media.recording import frames_path, meta_path, truth_path
from lab.sim.run import run_scenario

from tests.conftest import ROOT

SCENARIO = ROOT / "scenarios" / "acquire-one.toml"
TICKS = 160  # 1.3 s of robot time: 40 buffers, frames, truth and bus all present


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    log = tmp_path_factory.mktemp("rec") / "run.log"
    run_scenario(SCENARIO, bus_url="virtual:export_damaged", max_ticks=TICKS, observers=media_observers(record=log))
    return log


def _files(log: Path) -> dict[str, Path]:
    return {"log": log, "truth": truth_path(log), "frames": frames_path(log), "meta": meta_path(log)}


def _damage(data: bytes, op: str, at: float, seed: int) -> bytes:
    rng = random.Random(seed)
    k = int(len(data) * at)
    if op == "cut":
        return data[:k]
    if op == "garble":
        n = rng.randint(1, 64)
        return data[:k] + bytes(rng.randrange(256) for _ in range(n)) + data[k + n:]
    if op == "reorder":  # two lines swapped (for a binary file: two chunks)
        parts = data.split(b"\n")
        if len(parts) > 3:
            i, j = sorted(rng.sample(range(len(parts) - 1), 2))
            parts[i], parts[j] = parts[j], parts[i]
        return b"\n".join(parts)
    return b""  # empty


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["log", "truth", "frames", "meta"]),
       op=st.sampled_from(["cut", "garble", "reorder", "empty"]),
       at=st.floats(0.0, 1.0), seed=st.integers(0, 2**31))
def test_a_damaged_recording_is_refused_in_one_line_or_exported_with_warnings(recorded, capsys, which, op, at, seed):
    work = Path(tempfile.mkdtemp())
    try:
        log = work / "run.log"
        for name, src in _files(recorded).items():
            shutil.copy(src, _files(log)[name])
        target = _files(log)[which]
        before = target.read_bytes()
        after = _damage(before, op, at, seed)
        target.write_bytes(after)
        out = work / "out" / "run.mcap"
        capsys.readouterr()
        rc = main([str(log), "--mcap", str(out), "--json"])
        captured = capsys.readouterr()
        assert rc in (0, 2), (which, op, rc, captured.err)
        if rc == 2:
            lines = captured.err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("ers7 export: error: "), captured.err
            assert not out.exists()
        else:
            report = json.loads(captured.out.strip().splitlines()[-1])
            with open(out, "rb") as f:
                assert make_reader(f).get_summary() is not None  # a whole MCAP
            if after != before and which != "meta":
                assert report["warnings"], (which, op, at)
        assert not [p for p in out.parent.glob(".*.tmp")] if out.parent.exists() else True
    finally:
        shutil.rmtree(work, ignore_errors=True)
