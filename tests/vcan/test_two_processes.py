"""Real SocketCAN: `ers7 sim` and `ers7 robot` as two processes over vcan0, watched by candump.

Runs where ``vcan0`` exists: natively, or inside the VM that ``scripts/vcan_suite.sh`` boots on
Debian's kernel when this machine's kernel has no CAN.  Under ``CI=true`` the runner fails the
build if this suite did not run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time

import pytest

from ers7.contract import DBC_PATH

from tests.conftest import ROOT
from tests.two_process_checks import (ACQUIRE_ONE, check_acquisition_trial, check_posture_with_injected_frames,
                                       check_realtime_trial, finish_pair, start_pair)

pytestmark = pytest.mark.vcan

POSTURE = ROOT / "scenarios" / "posture.toml"
ERS7 = [sys.executable, "-m", "lab.cli"]


@pytest.fixture(autouse=True)
def _need_vcan():
    if not os.path.exists("/sys/class/net/vcan0"):
        pytest.skip("no vcan0 here: run scripts/vcan_suite.sh")
    for tool in ("candump", "cansend"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} (Debian can-utils) is not installed")


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def test_sim_and_robot_processes_complete_the_posture_scenario_under_candump(tmp_path):
    dump = tmp_path / "candump.log"
    with open(dump, "w") as f:
        candump = subprocess.Popen(["candump", "-L", "vcan0"], stdout=f, stderr=subprocess.PIPE)
    try:
        time.sleep(0.5)
        robot = subprocess.Popen(ERS7 + ["robot", "--bus", "socketcan:vcan0", "--scenario", str(POSTURE),
                                         "--json", "--max-wall-s", "600"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        sim = subprocess.Popen(ERS7 + ["sim", "--bus", "socketcan:vcan0", "--scenario", str(POSTURE),
                                       "--json", "--seed", "4", "--wait-s", "120"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        # a malformed frame from a real peer (a Sensors frame with a 2-byte payload), sent once
        # both processes are up: the body only ticks after it has heard the runtime
        deadline = time.monotonic() + 300
        while dump.read_text().count(" 010##") < 20:
            assert time.monotonic() < deadline, "the body never started ticking"
            assert sim.poll() is None and robot.poll() is None, "a process ended early"
            time.sleep(0.2)
        subprocess.run(["cansend", "vcan0", "040##0.0102"], check=True)
        # forged heartbeats saying "done" (state 4), as `cansend` writes them: right ID and length,
        # no valid end-to-end CRC -- counted, not obeyed (before ers7-3, one ended the run)
        forged = "0000000004" + "00" * 15
        subprocess.run(["cansend", "vcan0", f"701##0{forged}"], check=True)
        subprocess.run(["cansend", "vcan0", f"702##0{forged}"], check=True)
        sim_out, sim_err = sim.communicate(timeout=900)
        robot_out, robot_err = robot.communicate(timeout=120)
    finally:
        time.sleep(0.3)
        candump.terminate()
        candump.wait(timeout=10)
    assert sim.returncode == 0, sim_err
    assert robot.returncode == 0, robot_err
    body, rt = _last_json(sim_out), _last_json(robot_out)
    check_posture_with_injected_frames(body, rt)

    # every captured frame decodes with cantools and the project's DBC
    r = subprocess.run([sys.executable, "-m", "cantools", "decode", str(DBC_PATH)],
                       stdin=open(dump), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = dump.read_text().splitlines()
    # per 32 ms buffer: Sync, 4 JointState + 4 Sensors, 4 JointCommand, BufferDone
    ticks = body["ticks"]
    assert len(lines) >= 14 * (ticks // 4)
    assert "Sync(" in r.stdout and "JointCommand(" in r.stdout and "BufferDone(" in r.stdout
    # cantools prints "<frame> :: <error>" for a frame it cannot decode: only the injected one
    errors = [ln for ln in r.stdout.splitlines() if re.search(r"::\s+\S", ln)]
    assert len(errors) == 1 and "Wrong data size: 2 instead of 32" in errors[0], errors[:3]
    assert "state: done" in r.stdout  # the DBC's value table names the states
    decoded = r.stdout.count("Sync(")
    assert decoded == len([ln for ln in lines if " 010##" in ln])


def test_sim_and_robot_processes_complete_an_acquisition_trial_over_vcan():
    # the seeing robot: camera frames in a named shared-memory ring, announced over vcan0.  The
    # VM emulates its CPU (~10x slower, and the host may be busy): a robot tick that takes over
    # the default 2 s of wall time is the emulator's pause, not a lost command
    sim, robot = start_pair("socketcan:vcan0", ACQUIRE_ONE, ("--seed", "1", "--lockstep-timeout-s", "60"),
                            max_wall_s=1500)
    check_acquisition_trial(*finish_pair(sim, robot, timeout_s=1500))


def test_in_real_time_the_two_processes_complete_an_acquisition_trial_and_report_lateness():
    # `ers7 sim --realtime`: 8 ms wall-clock ticks.  Inside the emulating VM the body cannot keep
    # up (it overruns nearly every tick) and the runtime answers late; the trial must still
    # finish, with the lateness, latency and jitter reported rather than hidden.
    sim, robot = start_pair("socketcan:vcan0", ACQUIRE_ONE, ("--seed", "1", "--realtime"), max_wall_s=900)
    body, rt, _ = finish_pair(sim, robot)
    check_realtime_trial(body, rt)
