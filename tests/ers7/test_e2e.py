"""End-to-end protection (DBC ers7-3): the CRC is AUTOSAR's CRC-16, the counter rule is the documented one,
the DBC names states and cycle times, and recordings say who sent what."""

from __future__ import annotations

import can
import cantools
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ers7.contract import (DBC_PATH, HEARTBEAT_BODY_ID, JOINT_STATE_ID, NODE_DONE, RUNTIME_NODE, BODY_NODE,
                           default_codec)
from ers7.contract.e2e import COUNTER_MOD, MAX_DELTA, CounterCheck, crc
from ers7.contract.validate import FrameValidator

from tests.ers7.test_codec import physical_values

CODEC = default_codec()
DB = cantools.database.load_file(str(DBC_PATH))


def crc16_ccitt_false_bitwise(data: bytes) -> int:
    """Reference CRC-16/CCITT-FALSE, bit by bit (poly 0x1021, init 0xFFFF, no reflection, no xorout)."""
    value = 0xFFFF
    for byte in data:
        value ^= byte << 8
        for _ in range(8):
            value = ((value << 1) ^ 0x1021) & 0xFFFF if value & 0x8000 else (value << 1) & 0xFFFF
    return value


def test_the_crc_is_crc16_ccitt_false_over_the_id_and_the_payload():
    assert crc16_ccitt_false_bitwise(b"123456789") == 0x29B1  # the catalogue's check value
    assert crc(0x030, b"123456789") == crc16_ccitt_false_bitwise(b"\x30\x00123456789")


@pytest.mark.parametrize("name", [m.name for m in DB.messages])
@settings(max_examples=40, deadline=None)
@given(data=st.data(), counter=st.integers(0, 0xFFFF))
def test_a_sealed_frame_is_what_cantools_encodes_with_that_counter_and_the_reference_crc(name, data, counter):
    m = DB.get_message_by_name(name)
    values = data.draw(physical_values(m))
    c = CODEC.message(name)
    ordered = [values[s] for s in c.signal_names[:-2]]
    sealed = CODEC.seal(name, ordered, counter)
    body = m.encode({**values, "e2e_counter": counter, "e2e_crc": 0}, strict=True)[:-2]
    ref = crc16_ccitt_false_bitwise(m.frame_id.to_bytes(2, "little") + body)
    assert sealed == m.encode({**values, "e2e_counter": counter, "e2e_crc": ref}, strict=True)


def test_the_counter_rule_first_frame_wrap_gap_repeat_old_jump_and_reset():
    c = CounterCheck()
    assert c.accept(7, 65534) is None  # a first frame: any counter
    assert c.accept(7, 1) is None and c.frames_lost == 2  # wrap 65534 -> (65535, 0 lost) -> 1
    assert c.accept(7, 1) == "repeated_counter"
    assert c.accept(7, 0) == "old_counter"
    assert c.accept(7, (1 + MAX_DELTA + 1) % COUNTER_MOD) == "counter_jump"
    assert c.accept(7, 1 + MAX_DELTA) is None and c.frames_lost == 2 + MAX_DELTA - 1  # a gap after a real loss
    assert c.last[7] == 1 + MAX_DELTA  # rejected frames never moved it
    c.forget()
    assert c.accept(7, 5) is None and c.resets == 1  # a restarted sender, after the peer was declared lost


def _frame(fid, data):
    return can.Message(arbitration_id=fid, data=data, is_fd=True, is_extended_id=False)


def test_a_flipped_bit_anywhere_is_a_bad_crc_and_stale_frames_never_move_the_counter():
    v = FrameValidator(CODEC, RUNTIME_NODE)
    good = [CODEC.seal("JointState", (k,) + (0.0,) * 15 + (0, 0), k) for k in range(10)]
    for k in range(5):
        assert v.check(_frame(JOINT_STATE_ID, good[k])) is not None
    for i in range(len(good[5]) * 8):
        bad = bytearray(good[5])
        bad[i // 8] ^= 1 << (i % 8)
        assert v.check(_frame(JOINT_STATE_ID, bytes(bad))) is None
    assert dict(v.rejected) == {"bad_crc": len(good[5]) * 8}
    for k in (0, 3, 4):  # replays of accepted frames
        assert v.check(_frame(JOINT_STATE_ID, good[k])) is None
    assert v.rejected["old_counter"] == 2 and v.rejected["repeated_counter"] == 1
    assert v.check(_frame(JOINT_STATE_ID, good[6])) is not None  # frame 5 lost: still heard
    assert v.counters.frames_lost == 1


def test_a_peers_done_counts_only_after_it_has_run():
    from fieldsim.node import VirtualERS7
    from runtime.link import Link

    class Idle:
        finished = False

        def update(self, inp):
            return None

        def on_link_lost(self):
            pass

        def on_link_restored(self):
            pass

    from ers7.contract.bus import open_bus

    with open_bus("virtual:e2e-done") as b1, open_bus("virtual:e2e-done") as b2, \
            open_bus("virtual:e2e-done") as evil:
        link = Link(b2, Idle())
        node = VirtualERS7(b1, np.random.default_rng(0))
        # a "done" with a good CRC, before the body ever ran, and one before the runtime answered a buffer
        evil.send(_frame(HEARTBEAT_BODY_ID, CODEC.seal("HeartbeatBody", (0, NODE_DONE, 0, 0, 0, 0), 0)))
        evil.send(_frame(0x702, CODEC.seal("HeartbeatRuntime", (0, NODE_DONE, 0, 0, 0, 0), 0)))
        link.drain()
        node.drain()
        # (each also hears the other forged heartbeat, which is not its peer's message)
        assert not link.body_done and link.validator.rejected == {"unexpected_state": 1, "unexpected_sender": 1}
        assert not node.peer_done and node.validator.rejected == {"unexpected_state": 1, "unexpected_sender": 1}


def test_the_dbc_names_the_states_and_gives_cycle_times():
    hb = DB.get_message_by_name("HeartbeatBody")
    data = CODEC.seal("HeartbeatBody", (3, 1, 10, 0, 0, 0), 3)
    assert hb.decode(data, decode_choices=True)["state"] == "running"
    assert DB.decode_message(0x702, CODEC.seal("HeartbeatRuntime", (0, NODE_DONE, 0, 0, 0, 0), 0))["state"] == "done"
    assert {n: str(v) for n, v in hb.get_signal_by_name("state").choices.items()} == {
        0: "starting", 1: "running", 2: "link_lost", 3: "fault", 4: "done"}
    cycle = {m.name: m.cycle_time for m in DB.messages}
    assert cycle["Sync"] == 32 and cycle["BufferDone"] == 32
    assert cycle["JointState"] == cycle["Sensors"] == cycle["JointCommand"] == 8
    assert cycle["FrameReady"] == 33 and cycle["HeartbeatBody"] == 1024
    assert DB.version == "ers7-3"


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_a_recording_marks_direction_as_the_runtime_saw_it_and_keeps_the_channel(tmp_path, suffix, channel_name):
    from lab.media.buslog import read_log
    from lab.media.observers import media_observers
    from lab.sim.run import run_scenario
    from tests.conftest import ROOT

    log = tmp_path / f"run{suffix}"
    run_scenario(ROOT / "scenarios" / "posture.toml", bus_url=f"virtual:{channel_name}", seed=0,
                 max_ticks=40, observers=media_observers(record=log))
    msgs = list(read_log(log))
    runtime_ids = {m.frame_id for m in CODEC.messages if RUNTIME_NODE in m.senders}
    assert msgs and all(m.is_rx == (m.arbitration_id not in runtime_ids) for m in msgs)
    assert {m.arbitration_id for m in msgs if not m.is_rx} >= {0x020, 0x028}
    assert {m.channel for m in msgs} == {channel_name}
