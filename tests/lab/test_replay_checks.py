"""A replay that notices: meta.json vouches for the log, the frames file and itself, so a cut,
empty or edited log, an edited frame or a changed seed is reported as not reproduced with the
first difference; a bad meta or frames file is a clear error, and the replay's shared-memory ring
is released on every path."""

from __future__ import annotations

import itertools
import json
import shutil
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest

import ers7.contract.frame_ring as frame_ring
from ers7.contract import RUNTIME_NODE, default_codec
from ers7.errors import ConfigError
from lab.media.replay import replay
from lab.media.observers import media_observers
from lab.sim.run import run_scenario

from tests.conftest import ROOT
from .test_run import SHORT

_n = itertools.count()
ACQUIRE = ROOT / "scenarios" / "acquire-one.toml"


@pytest.fixture(scope="module")
def posture(tmp_path_factory):
    d = tmp_path_factory.mktemp("posture")
    sc = d / "short.toml"
    sc.write_text(SHORT)
    run_scenario(sc, bus_url=f"virtual:rc_posture{next(_n)}", seed=4, observers=media_observers(record=d / "run.log"))
    return d


@pytest.fixture(scope="module")
def seeing(tmp_path_factory):
    d = tmp_path_factory.mktemp("seeing")
    run_scenario(ACQUIRE, bus_url=f"virtual:rc_seeing{next(_n)}", seed=2, observers=media_observers(record=d / "run.log"))
    return d


def _copy(src: Path, dst: Path) -> Path:
    for p in src.iterdir():
        if p.name.startswith("run.log"):
            shutil.copy(p, dst / p.name)
    return dst / "run.log"


@pytest.fixture
def rings(monkeypatch):
    """Every frame ring created during the test, to check each was released."""
    made = []
    real = frame_ring.FrameRing.create.__func__

    def create(cls, *a, **kw):
        ring = real(cls, *a, **kw)
        made.append(ring)
        return ring

    monkeypatch.setattr(frame_ring.FrameRing, "create", classmethod(create))
    return made


def test_an_intact_recording_is_verified_and_reproduced(posture, tmp_path):
    log = _copy(posture, tmp_path)
    meta = json.loads((tmp_path / "run.log.meta.json").read_text())
    assert meta["log"]["frames"] == len(list(can.LogReader(str(log)))) > 0
    r = replay(log)
    assert r["reproduced"] and r["verified"] and r["differences"] == []


def test_a_log_cut_at_half_is_not_reproduced(posture, tmp_path):
    log = _copy(posture, tmp_path)
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[: len(lines) // 2]))
    r = replay(log)
    assert not r["reproduced"]
    assert r["first_difference"] == f"the log holds {len(lines) // 2} frames, meta.json says {len(lines)} (cut)"


def test_an_empty_log_is_not_reproduced_with_or_without_meta(posture, tmp_path):
    log = _copy(posture, tmp_path)
    log.write_text("")
    r = replay(log)
    assert not r["reproduced"] and "holds 0 frames" in r["first_difference"]
    (tmp_path / "run.log.meta.json").unlink()
    r = replay(log, scenario=json.loads((posture / "run.log.meta.json").read_text())["scenario"])
    assert not r["reproduced"] and not r["verified"]
    assert r["first_difference"] == "the log holds no runtime frames: nothing was compared"


def test_an_edited_body_frame_is_found_even_when_the_runtime_ignores_it(posture, tmp_path):
    log = _copy(posture, tmp_path)
    msgs = list(can.LogReader(str(log)))
    # a body frame's timestamp: the runtime never reads it, so only the log's digest can tell
    idx = [i for i, m in enumerate(msgs) if m.arbitration_id == 0x010][3]
    msgs[idx].timestamp += 1.0
    with can.Logger(str(log)) as w:
        for m in msgs:
            w(m)
    r = replay(log)
    assert not r["reproduced"] and "first_mismatch" not in r
    assert r["differences"] == [f"frames 0–{len(msgs) - 1} of the log differ from the recording "
                                f"(first differing block of 256)"]


def test_an_edited_runtime_frame_names_the_block_and_the_first_mismatch(posture, tmp_path):
    log = _copy(posture, tmp_path)
    lines = log.read_text().splitlines(keepends=True)
    k = [i for i, line in enumerate(lines) if " 020##" in line][9]
    lines[k] = lines[k].replace("FEFF", "FDFF", 1)
    log.write_text("".join(lines))
    codec = default_codec()
    runtime_before = sum(1 for m in list(can.LogReader(str(log)))[:k]
                         if codec.knows(m.arbitration_id) and RUNTIME_NODE in codec.message(m.arbitration_id).senders)
    r = replay(log)
    assert not r["reproduced"]
    assert r["first_difference"].startswith("frames 0–")
    assert r["first_mismatch"]["recorded"].startswith("JointCommand")
    assert r["first_mismatch"]["index"] == runtime_before
    assert r["differences"][-1] == f"runtime frame {runtime_before} differs from the recorded one"


def test_a_changed_seed_in_meta_is_not_reproduced(posture, tmp_path):
    log = _copy(posture, tmp_path)
    mp = tmp_path / "run.log.meta.json"
    meta = json.loads(mp.read_text())
    meta["seed"] = 5
    mp.write_text(json.dumps(meta))
    r = replay(log)
    assert not r["reproduced"]
    assert r["first_difference"] == "run.log.meta.json was edited (its digest does not match its content)"


@pytest.mark.parametrize("text, why", [("{not json", "not JSON"), ('[1, 2]', "not a meta object"),
                                       ('{"seed": "x"}', "seed = 'x'"), ('{"log": 3}', "log = 3")])
def test_a_bad_meta_file_is_a_clear_error(posture, tmp_path, text, why):
    log = _copy(posture, tmp_path)
    (tmp_path / "run.log.meta.json").write_text(text)
    with pytest.raises(ConfigError, match=why):
        replay(log)


def test_the_cli_exits_2_on_a_bad_meta_and_1_on_a_cut_log(posture, tmp_path):
    log = _copy(posture, tmp_path)
    mp = tmp_path / "run.log.meta.json"
    good = mp.read_text()
    mp.write_text("{not json")
    r = subprocess.run([sys.executable, "-m", "lab.cli", "replay", str(log), "--json"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "meta.json: not JSON" in r.stderr
    mp.write_text(good)
    log.write_text(log.read_text()[:-200])
    r = subprocess.run([sys.executable, "-m", "lab.cli", "replay", str(log), "--json"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["reproduced"] is False


def test_a_seeing_run_is_verified_and_its_ring_released(seeing, tmp_path, rings):
    log = _copy(seeing, tmp_path)
    r = replay(log)
    assert r["reproduced"] and r["verified"]
    assert rings and all(ring._closed for ring in rings)


def test_a_cut_frames_file_is_a_clear_error_and_the_ring_is_released(seeing, tmp_path, rings):
    log = _copy(seeing, tmp_path)
    fp = tmp_path / "run.log.frames.npz"
    fp.write_bytes(fp.read_bytes()[: fp.stat().st_size // 2])
    with pytest.raises(ConfigError, match="run.log.frames.npz: not a readable frames file"):
        replay(log)
    assert all(ring._closed for ring in rings)


def test_edited_camera_frames_are_reported_and_the_ring_released(seeing, tmp_path, rings):
    log = _copy(seeing, tmp_path)
    fp = tmp_path / "run.log.frames.npz"
    with np.load(fp) as data:
        arrays = {k: data[k].copy() for k in data.files}
    arrays["images"][10, 80, 100] ^= 0x40
    np.savez_compressed(fp, **arrays)
    r = replay(log)
    assert not r["reproduced"]
    assert r["first_difference"] == "run.log.frames.npz differs from the one recorded (digest)"
    assert rings and all(ring._closed for ring in rings)
    # frames out of order fail inside the replay, after the ring exists: it is still released
    arrays["seq"][5] = arrays["seq"][4]
    np.savez_compressed(fp, **arrays)
    n = len(rings)
    with pytest.raises(ConfigError, match="not consecutive"):
        replay(log)
    assert len(rings) == n + 1 and all(ring._closed for ring in rings)
