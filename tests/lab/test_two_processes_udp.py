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
        # in real time, as a live robot runs: a lock-stepped run sends as fast as two busy cores
        # allow, and a passive UDP listener (which nothing waits for) then loses datagrams when
        # the host is loaded -- CI lost 7 of 340 Syncs so while an experiment ran beside it
        sim, robot = start_pair(bus, "scenarios/posture.toml", ("--seed", "4", "--realtime"))
        body, rt, _ = finish_pair(sim, robot, timeout_s=600)
        time.sleep(0.5)
    finally:
        logger.send_signal(signal.SIGINT)  # the logger's own clean stop: it closes (flushes) its log
        logger.wait(timeout=30)
    assert rt["finished"] and body["runtime_done"]
    frames = list(can.LogReader(str(log)))
    syncs = [m for m in frames if m.arbitration_id == SYNC_ID]
    assert len(syncs) == body["buffers"], (len(syncs), body["buffers"])  # every buffer's Sync


def test_python_cans_viewer_shows_a_live_run_on_a_terminal():
    # the docs' `python -m can.viewer -i udp_multicast -c GROUP`, on a pseudo-terminal: its screen
    # lists the run's frames by ID, and `q` quits it cleanly
    import fcntl
    import signal
    import struct
    import subprocess
    import sys
    import termios
    import threading

    bus = _group(5)
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 50, 200, 0, 0))  # rows, columns
    viewer = subprocess.Popen([sys.executable, "-m", "can.viewer", "-i", "udp_multicast", "-c", bus.split(":")[1]],
                              stdin=slave, stdout=slave, stderr=slave, env={**os.environ, "TERM": "xterm"},
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    os.close(slave)
    screen = bytearray()

    def drain():  # a terminal that is not read fills up and blocks the viewer
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the viewer exited: the pty is closed
                return
            if not chunk:
                return
            screen.extend(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 60
        while b"Count" not in screen:  # the header is drawn once its bus has joined the group
            assert time.monotonic() < deadline and viewer.poll() is None, bytes(screen[-2000:])
            time.sleep(0.1)
        sim, robot = start_pair(bus, "scenarios/posture.toml", ("--seed", "4"))
        body, rt, _ = finish_pair(sim, robot, timeout_s=600)
        assert rt["finished"] and body["runtime_done"]
        deadline = time.monotonic() + 30
        while b"0x010" not in screen:  # the Sync frame's row
            assert time.monotonic() < deadline, bytes(screen[-2000:])
            time.sleep(0.1)
        os.write(master, b"q")
        assert viewer.wait(timeout=30) == 0
    finally:
        if viewer.poll() is None:
            viewer.kill()
            viewer.wait()
        reader.join(timeout=5)
        os.close(master)
    for frame_id in (b"0x010", b"0x040"):  # Sync (sim) and a body Sensors frame, as the viewer prints IDs
        assert frame_id in screen, frame_id
