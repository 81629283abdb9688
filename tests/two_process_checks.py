"""What a two-process run (`ers7 sim` + `ers7 robot`) must show, on any bus that joins two
processes: real SocketCAN (tests/vcan, in the VM) and UDP multicast (tests/lab)."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.conftest import ROOT

ERS7 = [sys.executable, "-m", "lab.cli"]
ACQUIRE_ONE = str(ROOT / "scenarios" / "acquire-one.toml")


def last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def start_pair(bus: str, scenario: str, sim_args=(), robot_args=(), max_wall_s: float = 600):
    """Start the runtime, then the body, on ``bus``; returns (sim, robot) processes."""
    robot = subprocess.Popen(ERS7 + ["robot", "--bus", bus, "--scenario", scenario, "--json",
                                     "--max-wall-s", str(max_wall_s), *robot_args],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    sim = subprocess.Popen(ERS7 + ["sim", "--bus", bus, "--scenario", scenario, "--json", "--wait-s", "120",
                                   *sim_args],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    return sim, robot


def finish_pair(sim, robot, timeout_s: float = 900) -> tuple[dict, dict, str]:
    """Wait for both; both must exit 0.  Returns (body report, runtime report, body stderr)."""
    sim_out, sim_err = sim.communicate(timeout=timeout_s)
    robot_out, robot_err = robot.communicate(timeout=120)
    assert sim.returncode == 0, sim_err
    assert robot.returncode == 0, robot_err
    return last_json(sim_out), last_json(robot_out), sim_err


def check_posture_with_injected_frames(body: dict, rt: dict) -> None:
    """The posture scenario, with a malformed Sensors frame and two forged "done" heartbeats
    (right ID and length, no valid CRC) injected by a third party: counted, not obeyed."""
    assert rt["finished"] and body["runtime_done"]
    assert rt["keyframes_done"][-1] == "stand" and len(rt["keyframes_done"]) == 8
    assert body["missing_commands"] == 0 and body["late_commands"] == 0
    # the CRC is checked before the sender, so both forged heartbeats are bad CRCs to both nodes
    assert rt["rejected_by_reason"] == {"bad_length": 1, "bad_crc": 2}
    assert body["rejected_by_reason"] == {"bad_length": 1, "bad_crc": 2}
    assert rt["ended_by"] == "self" and body["ended_by"] == "peer" and body["finished"]
    assert rt["max_tracking_error_rad"] < 0.09


def check_acquisition_trial(body: dict, rt: dict, sim_err: str = "") -> None:
    """One lockstep acquisition trial, camera frames through the named ring."""
    assert rt["finished"] and rt["trials"] == 1 and body["runtime_done"]
    assert body["missing_commands"] == 0 and body["lockstep_timeouts"] == 0, (body, sim_err[-2000:])
    # every announced frame was read from the named ring, but for one the body may still have
    # announced on the tick after the robot said it was done
    assert body["camera_frames"] - 1 <= rt["perception"]["frames_processed"] <= body["camera_frames"]
    assert body["camera_frames"] > 50 and rt["perception"]["frames_dropped"] == 0


def check_realtime_trial(body: dict, rt: dict) -> None:
    """One acquisition trial on the wall clock: finished, with lateness reported, not hidden."""
    assert body["clock"] == "realtime" and body["runtime_done"]
    assert rt["finished"] and rt["trials"] == 1 and sum(rt["outcomes"].values()) == 1
    # the body heard the runtime on most ticks, on time or late
    assert body["commands"] + body["late_commands"] >= 0.5 * body["ticks"], body
    for key in ("command_latency_ms_mean", "command_latency_ms_p99", "command_jitter_ms_sd"):
        assert body[key] >= 0.0, key
    assert isinstance(body["overruns"], int) and isinstance(rt["perception"]["frames_dropped"], int)
    assert rt["perception"]["frames_processed"] > 50
    assert body["wall_time_s"] >= 0.95 * body["robot_time_s"]  # never ahead of the wall clock
