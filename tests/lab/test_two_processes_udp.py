"""`ers7 sim` and `ers7 robot` as two processes over ``udp_multicast:`` -- the vcan0 suite's runs,
on a machine without vcan (issue 12 item 7)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import can

from ers7.contract.bus import open_bus

from tests.conftest import ROOT

ERS7 = [sys.executable, "-m", "lab.cli"]


def _group(n: int) -> str:
    return f"udp_multicast:239.75.{os.getpid() % 250}.{n}"


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def _start(bus: str, scenario: str, *sim_args: str):
    robot = subprocess.Popen(ERS7 + ["robot", "--bus", bus, "--scenario", scenario, "--json", "--max-wall-s", "600"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    sim = subprocess.Popen(ERS7 + ["sim", "--bus", bus, "--scenario", scenario, "--json", "--wait-s", "120",
                                   *sim_args],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    return sim, robot


def test_the_posture_scenario_in_two_processes_counts_a_malformed_frame_and_completes():
    bus = _group(1)
    with open_bus(bus) as spy:
        sim, robot = _start(bus, "scenarios/posture.toml", "--seed", "4")
        # once the body ticks, a Sensors frame with a 2-byte payload from a third process
        deadline = time.monotonic() + 120
        syncs = 0
        while syncs < 20:
            assert time.monotonic() < deadline and sim.poll() is None, "the body never started ticking"
            m = spy.recv(0.5)
            syncs += m is not None and m.arbitration_id == 0x010
        spy.send(can.Message(arbitration_id=0x040, data=b"\x01\x02", is_fd=True, is_extended_id=False))
        sim_out, sim_err = sim.communicate(timeout=600)
        robot_out, robot_err = robot.communicate(timeout=120)
    assert sim.returncode == 0, sim_err
    assert robot.returncode == 0, robot_err
    body, rt = _last_json(sim_out), _last_json(robot_out)
    assert rt["finished"] and body["runtime_done"]
    assert rt["keyframes_done"][-1] == "stand" and len(rt["keyframes_done"]) == 8
    assert body["missing_commands"] == 0 and body["late_commands"] == 0
    assert rt["rejected_by_reason"] == {"bad_length": 1}
    assert body["rejected_by_reason"] == {"bad_length": 1}
    assert rt["max_tracking_error_rad"] < 0.09


def test_an_acquisition_trial_in_two_processes_reads_every_camera_frame():
    sim, robot = _start(_group(2), "scenarios/acquire-one.toml", "--seed", "1", "--lockstep-timeout-s", "30")
    sim_out, sim_err = sim.communicate(timeout=600)
    robot_out, robot_err = robot.communicate(timeout=120)
    assert sim.returncode == 0, sim_err
    assert robot.returncode == 0, robot_err
    body, rt = _last_json(sim_out), _last_json(robot_out)
    assert rt["finished"] and rt["trials"] == 1 and body["runtime_done"]
    assert body["missing_commands"] == 0 and body["lockstep_timeouts"] == 0
    assert body["camera_frames"] - 1 <= rt["perception"]["frames_processed"] <= body["camera_frames"]
    assert body["camera_frames"] > 50 and rt["perception"]["frames_dropped"] == 0


def test_in_real_time_the_two_processes_complete_an_acquisition_trial_and_report_lateness():
    sim, robot = _start(_group(3), "scenarios/acquire-one.toml", "--seed", "1", "--realtime")
    sim_out, sim_err = sim.communicate(timeout=600)
    robot_out, robot_err = robot.communicate(timeout=120)
    assert sim.returncode == 0, sim_err
    assert robot.returncode == 0, robot_err
    body, rt = _last_json(sim_out), _last_json(robot_out)
    assert body["clock"] == "realtime" and body["runtime_done"]
    assert rt["finished"] and rt["trials"] == 1 and sum(rt["outcomes"].values()) == 1
    assert body["commands"] + body["late_commands"] >= 0.5 * body["ticks"], body
    for key in ("command_latency_ms_mean", "command_latency_ms_p99", "command_jitter_ms_sd"):
        assert body[key] >= 0.0, key
    assert rt["perception"]["frames_processed"] > 50
    assert body["wall_time_s"] >= 0.95 * body["robot_time_s"]  # never ahead of the wall clock
