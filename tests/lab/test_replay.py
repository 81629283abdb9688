"""`ers7 replay`: the runtime run against a recorded log says exactly what it said before."""

from __future__ import annotations

import json
import subprocess
import sys

import can
import pytest

from ers7.errors import ConfigError
from lab.media.observers import media_observers
from lab.sim.run import run_scenario
from lab.media.replay import replay

from tests.conftest import ROOT
from .test_run import SHORT


@pytest.fixture
def recorded(tmp_path, channel_name):
    sc = tmp_path / "short.toml"
    sc.write_text(SHORT)
    log = tmp_path / "run.log"
    run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=4, observers=media_observers(record=log))
    return log


def test_a_lockstep_recording_replays_exactly(recorded):
    r = replay(recorded)
    syncs = sum(1 for m in can.LogReader(str(recorded)) if m.arbitration_id == 0x010)
    # each Sync is answered with a buffer: four JointCommands and a BufferDone
    assert r["reproduced"] and r["recorded_runtime_frames"] == r["replayed_runtime_frames"] >= 5 * syncs - 5
    assert syncs > 15
    assert "first_mismatch" not in r


def test_a_changed_body_frame_is_found_as_the_first_mismatch(recorded, tmp_path):
    msgs = list(can.LogReader(str(recorded)))
    # the posture script follows sim time, as the Sync states it: shift one Sync's by a frame
    idx = [i for i, m in enumerate(msgs) if m.arbitration_id == 0x010][3]  # tick 12, mid-move
    data = bytearray(msgs[idx].data)
    t_us = int.from_bytes(data[4:12], "little")
    data[4:12] = (t_us + 8000).to_bytes(8, "little")
    msgs[idx].data = data
    tampered = tmp_path / "tampered.log"
    with can.Logger(str(tampered)) as w:
        for m in msgs:
            w(m)
    r = replay(tampered, scenario=json.loads((recorded.parent / "run.log.meta.json").read_text())["scenario"])
    assert not r["reproduced"]
    # the controller's answer to that tick is the first thing that differs
    assert r["first_mismatch"]["recorded"].startswith("JointCommand")


def test_replay_without_a_scenario_is_refused(tmp_path, recorded):
    bare = tmp_path / "bare.log"
    bare.write_bytes(recorded.read_bytes())
    with pytest.raises(ConfigError, match="pass --scenario"):
        replay(bare)


def test_cli_replay_exit_code(recorded):
    r = subprocess.run([sys.executable, "-m", "lab.cli", "replay", str(recorded), "--json"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["reproduced"] is True


def test_a_seeing_robot_s_run_replays_exactly_from_its_recorded_camera_frames(tmp_path, channel_name):
    log = tmp_path / "seeing.log"
    r = run_scenario(ROOT / "scenarios" / "acquire-one.toml", bus_url=f"virtual:{channel_name}", seed=2, observers=media_observers(record=log))
    assert r["recorded_camera_frames"] == r["camera"]["frames"] > 50
    rep = replay(log)
    assert rep["reproduced"] and rep["replayed_runtime_frames"] == rep["recorded_runtime_frames"] > 700
    (tmp_path / "seeing.log.frames.npz").unlink()
    with pytest.raises(ConfigError, match="frames.npz"):
        replay(log)
