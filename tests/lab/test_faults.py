"""Bus faults: what each fault does is counted, the robot recovers, and runs stay reproducible."""

from __future__ import annotations

import pytest

from ers7.errors import ConfigError
from lab.sim.run import run_scenario
from lab.sim.scenario import load_scenario

BASE = """
[scenario]
name = "faulty"
kind = "posture"
max_robot_time_s = 20.0
[world]
type = "empty"
[poses.a]
neck_pan = 40
[poses.b]
neck_pan = -40
[[keyframes]]
pose = "a"
move_s = 1.0
hold_s = 0.5
[[keyframes]]
pose = "b"
move_s = 1.0
hold_s = 0.5
"""


def scenario(tmp_path, faults: str):
    p = tmp_path / "faulty.toml"
    p.write_text(BASE + "[faults]\n" + faults)
    return p


def test_a_bus_silence_is_seen_as_link_loss_and_the_robot_recovers(tmp_path, channel_name):
    r = run_scenario(scenario(tmp_path, "silences = [[1.0, 0.7]]\n"), bus_url=f"virtual:{channel_name}")
    assert r["finished"] and r["keyframes_done"] == ["a", "b"]
    assert r["faults"]["silence_ticks"] == 88  # 0.7 s of 8 ms ticks
    assert r["link_losses"] == 1 and r["link_restores"] == 1
    # during the silence the body got no commands; after it, commands flowed again
    assert r["missing_commands"] == 88


def test_dropped_and_corrupted_frames_are_counted_and_the_run_completes(tmp_path, channel_name):
    r = run_scenario(scenario(tmp_path, "drop_rate = 0.03\ncorrupt_rate = 0.03\n"),
                     bus_url=f"virtual:{channel_name}", seed=2)
    f = r["faults"]
    assert r["finished"]
    assert f["dropped_sent"] > 0 and f["dropped_received"] > 0 and f["corrupted"] > 0
    # corrupted frames cut short are rejected by the runtime's validation, per reason
    assert r["rejected_by_reason"].get("bad_length", 0) > 0
    assert r["rejected_frames"] <= f["corrupted"]
    assert r["missing_commands"] > 0


def test_latency_delays_frames_and_the_body_counts_late_commands(tmp_path, channel_name):
    # every body frame arrives 5 frames late, more than a command buffer: the runtime answers
    # buffers the body has already played
    r = run_scenario(scenario(tmp_path, "latency_ticks = 5\n"), bus_url=f"virtual:{channel_name}")
    assert r["faults"]["delayed"] > 0
    assert r["late_commands"] > 0 and r["body"]["late_buffers"] > 0 and r["finished"]


def test_double_buffering_absorbs_a_delay_shorter_than_a_buffer(tmp_path, channel_name):
    # OPEN-R's reason for double buffering: a command computed a frame late still plays on time
    r = run_scenario(scenario(tmp_path, "latency_ticks = 1\n"), bus_url=f"virtual:{channel_name}")
    assert r["faults"]["delayed"] > 0
    assert r["late_commands"] == 0 and r["missing_commands"] == 0 and r["finished"]


def test_faulty_runs_are_reproducible(tmp_path, channel_name):
    text = "drop_rate = 0.05\ncorrupt_rate = 0.05\njitter_ticks = 2\nsilences = [[0.5, 0.2]]\n"
    a = run_scenario(scenario(tmp_path, text), bus_url=f"virtual:{channel_name}", seed=9)
    b = run_scenario(scenario(tmp_path, text), bus_url=f"virtual:{channel_name}", seed=9)
    for key in ("faults", "missing_commands", "late_commands", "rejected_by_reason", "max_tracking_error_rad"):
        assert a[key] == b[key], key


@pytest.mark.parametrize("text,needle", [
    ("drop_rate = 1.5\n", "\\[faults\\] drop_rate = 1.5: must be a finite number in \\[0, 1\\]"),
    ("latency_ticks = -2\n", "latency_ticks = -2"),
    ("silences = [[1.0]]\n", "must be \\[start_s, duration_s\\]"),
    ("lightning = true\n", "lightning = True: unknown key"),
])
def test_bad_fault_settings_are_refused(tmp_path, text, needle):
    with pytest.raises(ConfigError, match=needle):
        load_scenario(scenario(tmp_path, text))
