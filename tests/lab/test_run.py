"""`ers7 run`: determinism, recordings, real time, and the CLI's answers to bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import can
import pytest

from ers7 import spec
from ers7.errors import BusUrlError, ConfigError
from lab.media.observers import media_observers
from lab.sim.run import run_scenario
from lab.sim.scenario import load_scenario

from tests.conftest import ROOT

POSTURE = ROOT / "scenarios" / "posture.toml"

SHORT = """
[scenario]
name = "short"
kind = "posture"
max_robot_time_s = 5.0
[world]
type = "empty"
[poses.look]
neck_pan = 30
[[keyframes]]
pose = "look"
move_s = 0.3
hold_s = 0.2
"""


@pytest.fixture
def short_scenario(tmp_path):
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    return p


def test_same_seed_records_identical_bus_logs_and_another_seed_does_not(tmp_path, channel_name):
    logs = []
    for i, seed in enumerate((7, 7, 8)):
        path = tmp_path / f"run{i}.log"
        r = run_scenario(POSTURE, bus_url=f"virtual:{channel_name}", seed=seed, observers=media_observers(record=path))
        # per 4-frame buffer: Sync, 4 JointState + 4 Sensors, 4 JointCommand, BufferDone
        assert r["finished"] and r["recorded_frames"] >= 14 * (r["ticks"] // spec.FRAMES_PER_BUFFER)
        logs.append(path.read_bytes())
    assert logs[0] == logs[1]
    assert logs[0] != logs[2]  # the servo and sensor noise follow the seed


def test_recorded_log_replays_with_sim_time_stamps_and_decodes(tmp_path, channel_name, short_scenario):
    import cantools

    from ers7.contract import DBC_PATH

    db = cantools.database.load_file(str(DBC_PATH))
    for suffix in (".log", ".asc", ".blf"):
        path = tmp_path / f"rec{suffix}"
        r = run_scenario(short_scenario, bus_url=f"virtual:{channel_name}", seed=1, observers=media_observers(record=path))
        msgs = list(can.LogReader(str(path)))
        assert len(msgs) == r["recorded_frames"], suffix
        syncs = [db.decode_message(m.arbitration_id, m.data) for m in msgs if m.arbitration_id == 0x010]
        # one Sync a command buffer, four frames apart, each naming the buffer after it to fill
        assert [s["tick"] for s in syncs] == list(range(0, 4 * len(syncs), 4))
        assert all(s["fill_tick"] == s["tick"] + 4 for s in syncs)
        # timestamps are sim time: Sync(tick n) is stamped n * 8 ms
        stamps = [m.timestamp for m in msgs if m.arbitration_id == 0x010]
        assert stamps[5] == pytest.approx(0.160, abs=1e-6), suffix
        assert all(m.is_fd for m in msgs), suffix


def test_unknown_record_extension_is_refused(tmp_path, channel_name, short_scenario):
    with pytest.raises(ConfigError, match=r"'\.mp3'.*\.log, \.asc, \.blf"):
        run_scenario(short_scenario, bus_url=f"virtual:{channel_name}", observers=media_observers(record=tmp_path / "x.mp3"))


def test_real_time_run_keeps_to_the_wall_clock_and_counts_lateness(channel_name, short_scenario):
    r = run_scenario(short_scenario, bus_url=f"virtual:{channel_name}", realtime=True)
    assert r["finished"] and r["clock"] == "realtime"
    # a real-time run cannot be faster than the wall clock
    assert r["wall_time_s"] >= 0.95 * r["robot_time_s"]
    for key in ("late_commands", "missing_commands"):
        assert isinstance(r[key], int) and r[key] >= 0
    # every frame after the startup buffer (the initial pose) was commanded or counted missing
    assert r["body"]["commands"] + r["missing_commands"] >= r["body"]["ticks"] - spec.FRAMES_PER_BUFFER


def test_bad_bus_url_lists_the_valid_forms(short_scenario):
    with pytest.raises(BusUrlError, match="virtual:NAME.*socketcan:IFACE"):
        run_scenario(short_scenario, bus_url="tcp:localhost")


@pytest.mark.parametrize("text,needle", [
    ("[scenario]\nkind='posture'\nname='x'\ncolour='red'\n", "\\[scenario\\] colour = 'red': unknown key"),
    ("[scenario]\nkind='dance'\n", "kind = 'dance': must be one of: posture"),
    ("[scenario]\nkind='posture'\n[[keyframes]]\npose='nope'\n", "pose 'nope' is not defined"),
    ("[scenario]\nkind='posture'\n[poses.a]\nleft_ear=3\n[[keyframes]]\npose='a'\n", "unknown joint 'left_ear'"),
    ("[scenario]\nkind='posture'\nmax_robot_time_s=-1\n", "max_robot_time_s = -1"),
    ("[scenario\n", "not valid TOML"),
])
def test_bad_scenarios_are_refused_naming_the_problem(tmp_path, text, needle):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=needle):
        load_scenario(p)


def test_cli_json_is_the_last_line_with_the_required_keys(short_scenario):
    r = subprocess.run([sys.executable, "-m", "lab.cli", "run", str(short_scenario), "--json", "--seed", "2"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("ticks", "max_tracking_error_rad", "rejected_frames", "late_commands"):
        assert key in report
    assert report["ticks"] > 0 and report["seed"] == 2


def test_cli_bad_input_exits_2_with_a_message(short_scenario):
    r = subprocess.run([sys.executable, "-m", "lab.cli", "run", str(short_scenario), "--bus", "serial:x"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert "socketcan:IFACE" in r.stderr and "Traceback" not in r.stderr


def test_ers7_robot_gives_its_link_the_watchdog_it_was_asked_for(monkeypatch, channel_name):
    # `ers7 robot --link-timeout-s` reaches the runtime's Link (no body here: the run ends on
    # max_wall_s)
    from runtime import link as link_mod

    made = []

    class Recording(link_mod.Link):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            made.append(self)

    monkeypatch.setattr(link_mod, "Link", Recording)
    from lab.sim.run import run_robot

    run_robot(bus_url=f"virtual:{channel_name}", scenario=str(ROOT / "scenarios" / "posture.toml"),
              max_wall_s=0.3, link_timeout_s=30.0)
    assert [k.link_timeout_s for k in made] == [30.0]
