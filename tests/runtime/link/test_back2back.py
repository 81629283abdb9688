"""Back to back: the body node and the runtime link on one bus, run on ``virtual`` and on ``vcan0``.

One test class holds the suite; ``TestVirtual`` runs it on python-can's in-process bus and
``TestVcan`` (marker ``vcan``) on real SocketCAN, natively or inside the test VM
(``scripts/vcan_suite.sh``).
"""

from __future__ import annotations

import os
import threading
import time

import can
import numpy as np
import pytest

from ers7 import spec
from ers7.contract import HEARTBEAT_BODY_ID, JOINT_COMMAND_ID, NODE_LINK_LOST, NODE_RUNNING, SENSORS_ID, default_codec
from ers7.contract.bus import open_bus
from ers7.contract.e2e import crc
from ers7.errors import ConfigError
from lab.bench.bus import HoldPosture
from lab.sim.run import lockstep_buffer, run_scenario
from fieldsim.field import check_physics_dt
from fieldsim.node import VirtualERS7
from fieldsim.world import EmptyWorld
from runtime.link import Link
from runtime.posture import Keyframe, PostureController, PostureScript

from tests.conftest import ROOT

POSTURE = ROOT / "scenarios" / "posture.toml"
CODEC = default_codec()


def short_script():
    stand = [0.0] * spec.JOINT_COUNT
    stand[spec.joint_index("neck_pan")] = 0.5
    return PostureScript([Keyframe("look", tuple(stand), move_s=0.4, hold_s=0.2)])


def resealed(fid, data, changes):
    """``data`` with bytes changed (``{offset: value}``) and its end-to-end CRC made right again."""
    raw = bytearray(data)
    for k, v in changes.items():
        raw[k] = v
    raw[-2:] = crc(fid, bytes(raw[:-2])).to_bytes(2, "little")
    return bytes(raw)


def frame(fid, data, fd=True, extended=False):
    return can.Message(arbitration_id=fid, data=data, is_fd=fd, is_extended_id=extended)


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class BackToBack:
    bus_url: str

    @property
    def poll_s(self) -> float:
        return 0.0 if self.bus_url.startswith("virtual:") else 0.05

    def test_posture_scenario_completes_and_tracks(self):
        r = run_scenario(POSTURE, bus_url=self.bus_url, seed=3)
        assert r["finished"]
        assert r["keyframes_done"] == ["stand", "sit", "sit_look_left", "sit_look_right", "sit", "stand",
                                       "stand_head_down", "stand"]
        assert r["rejected_frames"] == 0 and r["missing_commands"] == 0 and r["late_commands"] == 0
        # lag and speed caps make the servos trail the commands, but never by more than ~5 deg
        assert 0.001 < r["max_tracking_error_rad"] < 0.09
        # the runtime saw every sample the body sent: all but the last buffer's three later frames
        assert r["ticks"] == r["body"]["ticks"] - (spec.FRAMES_PER_BUFFER - 1)

    def test_malformed_frames_are_counted_per_reason_and_dropped(self):
        with open_bus(self.bus_url) as b1, open_bus(self.bus_url) as b2, open_bus(self.bus_url) as evil:
            node = VirtualERS7(b1, np.random.default_rng(0))
            ctl = PostureController(short_script())
            link = Link(b2, ctl)
            good_sensors = CODEC.seal("Sensors", (0, 900, 500, 1500, 0, 0, 9.8, 15, 7, 100, 8400), 7)
            bad = {
                # 24 bytes: a CAN FD length (SocketCAN pads any other up to the next, so 28 would
                # arrive as 32 with a broken CRC), not the contract's 32
                "bad_length": frame(SENSORS_ID, good_sensors[:24]),
                "bad_crc": frame(SENSORS_ID, good_sensors[:2] + bytes([good_sensors[2] ^ 1]) + good_sensors[3:]),
                "unknown_id": frame(0x555, bytes(8)),
                "out_of_range": frame(HEARTBEAT_BODY_ID, resealed(HEARTBEAT_BODY_ID, CODEC.seal(
                    "HeartbeatBody", (0, 1, 0, 0, 0, 0), 3), {4: 9})),  # state 9, CRC right
                "unexpected_sender": frame(JOINT_COMMAND_ID, CODEC.seal("JointCommand", (0,) + (0.0,) * 15, 0)),
                "not_fd": frame(0x010, bytes(8), fd=False),
                "extended_id": frame(0x010, bytes(12), extended=True),
            }
            buffers = 0
            while not ctl.finished:
                if buffers == 5:
                    for m in bad.values():
                        evil.send(m)
                lockstep_buffer(node, link, self.poll_s)
                buffers += 1
            for _ in range(3):
                link.poll(self.poll_s)  # anything still in flight
            assert ctl.finished and node.stats.missing_commands == 0
            got = dict(link.validator.rejected)
            # the runtime hears all but the JointCommand, which it is not meant to receive
            assert got == {k: 1 for k in bad}, got
            # the body heard them too; to it the stray JointCommand is a runtime frame whose
            # counter (0) lies behind the runtime's own: stale, not obeyed
            want = {k: 1 for k in bad if k != "unexpected_sender"} | {"old_counter": 1}
            assert dict(node.validator.rejected) == want
            assert node.stats.late_commands == 0
            # the body's report copies its validator's counts once they change (after a frame)
            lockstep_buffer(node, link, self.poll_s)
            assert node.stats.rejected == want and node.validator.rejections == sum(want.values())

    def test_replayed_frames_are_counted_as_stale_and_change_nothing(self):
        # every frame the runtime sent in the first buffers, sent again later: good CRCs, old counters
        def run(replay: bool):
            with open_bus(self.bus_url) as b1, open_bus(self.bus_url) as b2, \
                    open_bus(self.bus_url) as spy, open_bus(self.bus_url) as evil:
                node = VirtualERS7(b1, np.random.default_rng(0))
                ctl = PostureController(short_script())
                # the two runs are compared bit for bit, so the runtime's wall-clock watchdog
                # (0.5 s; tested with a fake clock below) must not fire in either: in the vcan
                # suite's emulated VM, rejecting the replayed burst once took longer than that
                link = Link(b2, ctl, link_timeout_s=60.0)
                kept, buffers, angles = [], 0, []
                while not ctl.finished:
                    if replay and buffers == 6:
                        for m in kept:
                            evil.send(frame(m.arbitration_id, bytes(m.data)))
                    lockstep_buffer(node, link, self.poll_s)
                    buffers += 1
                    while (m := spy.recv(0.05 if self.poll_s else 0.0)) is not None:
                        if buffers <= 3:
                            kept.append(m)
                    angles.append(node.servos.angle_rad.copy())
                for _ in range(3):
                    link.poll(self.poll_s)
                return node, link, np.array(angles), len(kept)

        node0, link0, clean, _ = run(False)
        node, link, replayed, n = run(True)
        assert n > 20 and np.array_equal(clean, replayed)
        body_rej, robot_rej = dict(node.validator.rejected), dict(link.validator.rejected)
        # to the body, its own frames are unexpected; the runtime's, stale
        assert set(body_rej) <= {"old_counter", "repeated_counter", "unexpected_sender"} and body_rej
        assert set(robot_rej) <= {"old_counter", "repeated_counter", "unexpected_sender"} and robot_rej
        assert sum(body_rej.values()) == sum(robot_rej.values()) == n
        assert node.stats.commands == node0.stats.commands and node.stats.late_commands == 0
        assert link.validator.counters.resets == node.validator.counters.resets == 0
        assert link.validator.counters.frames_lost == node.validator.counters.frames_lost == 0

    def test_link_loss_stops_motion_and_resumes_cleanly(self):
        clock = FakeClock()
        with open_bus(self.bus_url) as b1, open_bus(self.bus_url) as b2, open_bus(self.bus_url) as spy:
            node = VirtualERS7(b1, np.random.default_rng(1))
            ctl = PostureController(short_script())
            link = Link(b2, ctl, link_timeout_s=0.5, clock=clock)
            for _ in range(5):
                lockstep_buffer(node, link, self.poll_s)
                clock.t += spec.BUFFER_S
            while spy.recv(0.05 if self.poll_s else 0.0) is not None:
                pass
            # the body goes silent for longer than the timeout
            clock.t += 0.6
            link.poll(self.poll_s)
            assert link.state == NODE_LINK_LOST and link.stats.link_losses == 1 and ctl.link_lost
            seen = []
            while (m := spy.recv(0.05 if self.poll_s else 0.0)) is not None:
                seen.append(m.arbitration_id)
            assert JOINT_COMMAND_ID not in seen  # no motion commanded while the link is down
            # the body returns where its servos are; the first command buffer holds that posture
            node.publish_buffer()
            for _ in range(50):  # the Sync and its batch of samples
                if link.last_done_tick == node.buffer_tick:
                    break
                link.poll(self.poll_s)
            assert link.state == NODE_RUNNING and link.stats.link_restores == 1 and not ctl.link_lost
            node.wait_buffer_done()
            first = None
            while (m := spy.recv(0.05 if self.poll_s else 0.0)) is not None:
                if m.arbitration_id == JOINT_COMMAND_ID and first is None:
                    first = np.array(CODEC.decode_values(JOINT_COMMAND_ID, bytes(m.data))[1:16])
            assert first is not None and np.allclose(first, node.servos.angle_rad, atol=0.01)
            node.advance_buffer()
            while not ctl.finished:
                lockstep_buffer(node, link, self.poll_s)
            assert node.stats.missing_commands == 0

    def test_out_of_limit_command_sets_the_fault_bit_the_runtime_sees(self):
        class Greedy:
            finished = False
            faults = []

            def update(self, inp):
                self.faults.append(inp.joints.fault_bits)
                cmd = np.zeros(spec.JOINT_COUNT)
                cmd[spec.joint_index("neck_tilt1")] = 0.5  # tilt1 may not go above 0
                return np.tile(cmd, (spec.FRAMES_PER_BUFFER, 1))

            def on_link_lost(self):
                pass

            def on_link_restored(self):
                pass

        with open_bus(self.bus_url) as b1, open_bus(self.bus_url) as b2:
            node = VirtualERS7(b1, np.random.default_rng(2))
            ctl = Greedy()
            link = Link(b2, ctl)
            for _ in range(3):
                lockstep_buffer(node, link, self.poll_s)
            # double-buffered: the first commands play from frame 4; the sample that shows the clamp
            # (frame 5) reaches the runtime with the buffer at frame 8
            assert ctl.faults[0] == ctl.faults[1] == 0 and ctl.faults[2] == 1 << spec.joint_index("neck_tilt1")
            assert node.servos.angle_rad[spec.joint_index("neck_tilt1")] <= 0.0

    @pytest.mark.parametrize("lead", [1, 0])
    def test_a_command_buffer_plays_frame_by_frame_one_buffer_after_its_sync(self, lead):
        pan = spec.joint_index("neck_pan")

        class Ramp:
            """Commands neck pan = 1 mrad x frame number; records what each buffer was asked."""
            finished = False
            asked = []

            def update(self, inp):
                self.asked.append((inp.tick, tuple(inp.frame_ticks), len(inp.samples)))
                rows = np.zeros((spec.FRAMES_PER_BUFFER, spec.JOINT_COUNT))
                rows[:, pan] = [0.001 * k for k in inp.frame_ticks]
                return rows

            def on_link_lost(self):
                pass

            def on_link_restored(self):
                pass

        with open_bus(self.bus_url) as b1, open_bus(self.bus_url) as b2:
            node = VirtualERS7(b1, np.random.default_rng(5), command_lead_buffers=lead)
            ctl = Ramp()
            link = Link(b2, ctl)
            for _ in range(4):
                lockstep_buffer(node, link, self.poll_s)
            # Sync(t) asks for the buffer `lead` buffers on; the first batch is one sample, later four
            assert ctl.asked == [(4 * b, tuple(range(4 * (b + lead), 4 * (b + lead) + 4)), 1 if b == 0 else 4)
                                 for b in range(4)]
            # frame by frame: the setpoint in force is the last played frame's own command (frame 15)
            assert node.tick == 16
            assert node.servos.setpoint_rad[pan] == pytest.approx(0.001 * 15, abs=1e-4)
            # with double buffering the first buffer plays the initial pose, with no command
            assert node.stats.commands == 16 - 4 * lead and node.stats.missing_commands == 0

    def test_a_silent_runtime_in_lockstep_is_counted_per_frame_and_the_body_goes_on(self):
        with open_bus(self.bus_url) as b1:
            node = VirtualERS7(b1, np.random.default_rng(3), lockstep_timeout_s=0.05)
            node.run(max_ticks=12)
            assert node.stats.ticks == 12 and node.stats.buffers == 3
            # every buffer timed out; every frame after the startup buffer played without a command
            assert node.stats.lockstep_timeouts == 3 and node.stats.missing_commands == 8

    def test_a_real_time_body_behind_its_deadline_still_hears_the_runtime(self):
        class SlowWorld(EmptyWorld):
            def step(self, dt_s, servos):  # a body that needs 12 ms of wall time per 8 ms tick
                super().step(dt_s, servos)
                time.sleep(0.012 / self.steps_per_tick)

        with open_bus(self.bus_url) as b1, open_bus(self.bus_url) as b2:
            world = SlowWorld()
            world.steps_per_tick = check_physics_dt(world.physics_dt_s)
            node = VirtualERS7(b1, np.random.default_rng(4), world, clock="realtime")
            link = Link(b2, PostureController(short_script()))
            done = threading.Event()
            t = threading.Thread(target=lambda: link.run(max_wall_s=10.0, stop=done.is_set))
            t.start()
            try:
                node.run(max_ticks=40)  # 0.32 s of sim time: the 0.6 s script is not finished
            finally:
                done.set()
                t.join(timeout=10)
            st = node.stats
            assert st.overruns >= 30  # behind on (nearly) every tick
            # and still it took the runtime's commands, late or not
            assert st.commands + st.late_commands >= 30, (st.commands, st.late_commands)
            # and each answered buffer, late ones too, is timed from its own Sync
            assert len(st.command_latency_ms) >= 8 and st.latency_summary()["command_latency_ms_mean"] > 0

    def test_a_real_time_body_hears_a_runtime_restarted_mid_run(self):
        # the restarted runtime's counters begin again, so without the body's supervision every
        # frame it sent read as a replay (old_counter) and the body was never commanded again
        with open_bus(self.bus_url) as b1:
            node = VirtualERS7(b1, np.random.default_rng(6), clock="realtime", runtime_timeout_s=0.3)
            seen = {}

            def runtime_twice():
                for n, wall_s in enumerate((1.2, 10.0)):
                    with open_bus(self.bus_url) as b2:
                        Link(b2, HoldPosture()).run(max_wall_s=wall_s, stop=lambda: node.stats.ticks >= 375)
                    if n == 0:
                        time.sleep(0.8)  # silent for longer than runtime_timeout_s
                        seen["commands_before_restart"] = node.stats.commands + node.stats.late_commands
                        seen["losses_before_restart"] = node.stats.runtime_losses

            t = threading.Thread(target=runtime_twice)
            t.start()
            try:
                node.run(max_ticks=375)  # 3 s
            finally:
                t.join(timeout=15)
            st = node.stats
            assert seen["losses_before_restart"] == 1 and st.runtime_losses == 1
            # the second runtime ran ≈ 1 s (≈ 125 frames), sending fewer frames of each ID than the
            # first: without the forgetting none of its frames was heard (they read as old). Late
            # commands count: in the vcan suite's VM the body overruns nearly every frame
            obeyed = st.commands + st.late_commands - seen["commands_before_restart"]
            assert obeyed >= 30, (st.commands, st.late_commands, seen, st.rejected)
            assert st.rejected.get("old_counter", 0) + st.rejected.get("counter_jump", 0) <= 5, st.rejected


def test_a_lockstep_timeout_must_be_positive():
    with open_bus("virtual:timeout-check") as b1:
        with pytest.raises(ConfigError, match=r"VirtualERS7.lockstep_timeout_s = 0: must be a finite number > 0"):
            VirtualERS7(b1, np.random.default_rng(0), lockstep_timeout_s=0)


class TestVirtual(BackToBack):
    @pytest.fixture(autouse=True)
    def _bus(self, channel_name):
        self.bus_url = f"virtual:{channel_name}"


@pytest.mark.vcan
class TestVcan(BackToBack):
    bus_url = "socketcan:vcan0"

    @pytest.fixture(autouse=True)
    def _need_vcan(self):
        if not os.path.exists("/sys/class/net/vcan0"):
            pytest.skip("no vcan0 here: run scripts/vcan_suite.sh (it boots a VM when the kernel lacks vcan)")
