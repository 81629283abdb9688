"""`ers7 sim` and `ers7 robot` halves on one bus: the camera ring is found by name across them.

Here the two halves run as two threads on the in-process bus (the vcan suite runs them as two
processes over vcan0); everything they share is the bus and the named shared-memory ring.
"""

from __future__ import annotations

import threading

from lab.sim.run import run_body, run_robot

from tests.conftest import ROOT

ONE = ROOT / "scenarios" / "acquire-one.toml"


def _both(bus_url: str, realtime: bool) -> tuple[dict, dict]:
    out = {}
    robot = threading.Thread(target=lambda: out.setdefault(
        "robot", run_robot(bus_url=bus_url, scenario=ONE, max_wall_s=300)))
    robot.start()
    body = run_body(bus_url=bus_url, scenario=ONE, seed=1, realtime=realtime, max_ticks=None, wait_s=30)
    robot.join(timeout=60)
    return body, out["robot"]


def test_the_two_halves_complete_an_acquisition_trial_in_lockstep(channel_name):
    body, robot = _both(f"virtual:{channel_name}", realtime=False)
    assert robot["finished"] and robot["trials"] == 1 and body["runtime_done"]
    assert body["missing_commands"] == 0 and body["late_commands"] == 0
    # every camera frame the runtime heard announced was read from the named ring; the body may
    # announce one more while it plays the last buffer, after the runtime's final decision
    per = robot["perception"]
    assert per["frames_processed"] == per["frames_announced"] > 50 and per["frames_dropped"] == 0
    assert body["camera_frames"] - 1 <= per["frames_announced"] <= body["camera_frames"]


def test_in_real_time_late_commands_and_jitter_are_reported(channel_name):
    body, robot = _both(f"virtual:{channel_name}", realtime=True)
    assert robot["finished"] and robot["trials"] == 1
    for key in ("command_latency_ms_mean", "command_latency_ms_p99", "command_jitter_ms_sd"):
        assert body[key] >= 0.0, key
    assert body["command_latency_ms_max"] >= body["command_latency_ms_mean"]
    assert isinstance(body["late_commands"], int) and isinstance(body["overruns"], int)
    # a real-time run keeps to the wall clock
    assert body["wall_time_s"] >= 0.95 * body["robot_time_s"]
