"""`ers7 sim` and `ers7 robot` as two processes over ``udp_multicast:`` -- the vcan0 suite's runs,
on a machine without vcan (issue 12 item 7)."""

from __future__ import annotations

import os
import time

import can

from ers7.contract.bus import open_bus

from tests.two_process_checks import (ACQUIRE_ONE, check_acquisition_trial, check_posture_with_injected_frames,
                                       check_realtime_trial, finish_pair, start_pair)


def _group(n: int) -> str:
    return f"udp_multicast:239.75.{os.getpid() % 250}.{n}"


def test_the_posture_scenario_in_two_processes_counts_a_malformed_frame_and_completes():
    bus = _group(1)
    with open_bus(bus) as spy:
        sim, robot = start_pair(bus, "scenarios/posture.toml", ("--seed", "4"))
        # once the body ticks, a Sensors frame with a 2-byte payload from a third process
        deadline = time.monotonic() + 120
        syncs = 0
        while syncs < 20:
            assert time.monotonic() < deadline and sim.poll() is None, "the body never started ticking"
            m = spy.recv(0.5)
            syncs += m is not None and m.arbitration_id == 0x010
        spy.send(can.Message(arbitration_id=0x040, data=b"\x01\x02", is_fd=True, is_extended_id=False))
        # forged heartbeats saying "done" (state 4): right ID and length, no valid end-to-end CRC
        forged = bytes.fromhex("0000000004" + "00" * 15)
        for fid in (0x701, 0x702):
            spy.send(can.Message(arbitration_id=fid, data=forged, is_fd=True, is_extended_id=False))
        body, rt, _ = finish_pair(sim, robot, timeout_s=600)
    check_posture_with_injected_frames(body, rt)


def test_an_acquisition_trial_in_two_processes_reads_every_camera_frame():
    sim, robot = start_pair(_group(2), ACQUIRE_ONE, ("--seed", "1", "--lockstep-timeout-s", "30"))
    check_acquisition_trial(*finish_pair(sim, robot, timeout_s=600))


def test_in_real_time_the_two_processes_complete_an_acquisition_trial_and_report_lateness():
    sim, robot = start_pair(_group(3), ACQUIRE_ONE, ("--seed", "1", "--realtime"))
    body, rt, _ = finish_pair(sim, robot, timeout_s=600)
    check_realtime_trial(body, rt)


def test_python_cans_own_logger_watches_a_live_run(tmp_path):
    # the python-can tools (can.logger here; can.viewer is the same bus, on a terminal) read a live
    # udp_multicast run: frames in python-can's own format, on its default port
    import signal
    import subprocess
    import sys

    from ers7.contract import SYNC_ID

    bus = _group(4)
    log = tmp_path / "live.log"
    logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "udp_multicast", "-c", bus.split(":")[1],
                               "--fd", "-f", str(log)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              # a job started in the background inherits SIGINT ignored: give the
                              # logger back its Ctrl-C, the clean stop that flushes its log
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        time.sleep(2.0)  # the logger joins the group
        sim, robot = start_pair(bus, "scenarios/posture.toml", ("--seed", "4"))
        body, rt, _ = finish_pair(sim, robot, timeout_s=600)
        time.sleep(0.5)
    finally:
        logger.send_signal(signal.SIGINT)  # the logger's own clean stop: it closes (flushes) its log
        logger.wait(timeout=30)
    assert rt["finished"] and body["runtime_done"]
    frames = list(can.LogReader(str(log)))
    syncs = [m for m in frames if m.arbitration_id == SYNC_ID]
    assert len(syncs) == body["buffers"], (len(syncs), body["buffers"])  # every buffer's Sync
