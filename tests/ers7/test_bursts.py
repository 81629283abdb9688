"""A burst's frames checked together (``FrameValidator.check_burst``, the codec's ``check_rows``)
are taken exactly as each frame checked alone would be: the same values, the same counters, and
on anything but the plain case nothing counted, so the frame-by-frame path names what is wrong.
"""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled
from ers7.contract import (BODY_NODE, BUFFER_DONE_ID, JOINT_COMMAND_ID, JOINT_STATE_ID, RUNTIME_NODE,
                           SENSORS_ID, default_codec)
from ers7.contract.bus import fd_frame_maker, local_bus_class, open_bus
from ers7.contract.validate import FrameValidator

CODEC = default_codec()
#: the nodes take bursts only compiled (:meth:`ers7.contract.endpoint.Endpoint.receiver`); uncompiled
#: they take frames, and a run with bursts would compare frames with frames
needs_kernels = pytest.mark.skipif(not compiled.ENABLED, reason="the nodes take bursts only compiled")


def _valid_rows(m, rng, k):
    """``k`` random rows of values on the signals' grid, inside their ranges."""
    rc = m.rows()
    lo = np.array(m.minimums[:rc.n])
    hi = np.array(m.maximums[:rc.n])
    scale, off = np.array(m.scales[:rc.n]), np.array(m.offsets[:rc.n])
    raw = np.floor(rng.uniform((lo - off) / scale, (hi - off) / scale, (k, rc.n)))
    return np.clip(raw * scale + off, lo, hi)


def _burst(parts, order):
    Burst = local_bus_class().Burst
    return Burst(tuple((m.frame_id, f.copy()) for m, f in parts), tuple(order), 1.0, "t", True)


def _validators(node, arrays, bursts):
    """Two validators that have heard one frame of each burst message (so the counters run)."""
    return [FrameValidator(CODEC, node, arrays=arrays, bursts=bursts) for _ in range(2)]


def _seal(m, rows, counter0):
    return np.array(m.rows().seal_rows(rows, counter0))


@pytest.mark.parametrize("name", ["JointState", "Sensors", "JointCommand", "BufferDone", "HeartbeatBody"])
def test_check_rows_decodes_what_receive_decodes(name):
    m = CODEC.message(name)
    rng = np.random.default_rng(3)
    for counter0 in (0, 7, 65534):
        rows = _valid_rows(m, rng, 4)
        frames = _seal(m, rows, counter0)
        got = m.rows().check_rows(frames, counter0)
        want = [m.rows().receive(bytearray(f.tobytes())) for f in frames]
        assert got is not None and np.array_equal(got, np.array(want))
        assert m.rows().check_rows(frames, counter0 + 1) is None  # the counters are checked


def test_a_plain_burst_is_taken_as_its_frames_one_by_one():
    js, se = CODEC.message("JointState"), CODEC.message("Sensors")
    rng = np.random.default_rng(5)
    make = fd_frame_maker()
    fast, slow = _validators(RUNTIME_NODE, (JOINT_STATE_ID,), (JOINT_STATE_ID, SENSORS_ID))
    for v in (fast, slow):  # a first frame of each: its counter is the one the burst follows
        for m, c in ((js, 10), (se, 65535)):
            assert v.check(make(m.frame_id, _seal(m, _valid_rows(m, rng, 1), c)[0].tobytes(), 0.0))
    parts = [(js, _seal(js, _valid_rows(js, rng, 4), 11)), (se, _seal(se, _valid_rows(se, rng, 4), 0))]
    order = [(p, k) for k in range(4) for p in (0, 1)]
    burst = _burst(parts, order)
    frames = fast.burst_frames(burst)
    assert frames is not None and fast.accepted == 2  # nothing counted until a frame is taken
    one_by_one = [slow.check(m) for m in burst.messages()]
    taken = list(frames)
    assert len(taken) == len(one_by_one) == 8
    for (cfid, cvalues), (fid, values) in zip(taken, one_by_one):
        assert cfid == fid
        assert (np.array_equal(cvalues, values) if fid == JOINT_STATE_ID else cvalues == list(values))
    assert fast.accepted == slow.accepted == 10 and fast.counters.last == slow.counters.last


def _body_burst(rng, js_counter, se_counter, spoil=None):
    js, se = CODEC.message("JointState"), CODEC.message("Sensors")
    a, b = _seal(js, _valid_rows(js, rng, 4), js_counter), _seal(se, _valid_rows(se, rng, 4), se_counter)
    if spoil is not None:
        spoil(a, b)
    return _burst([(js, a), (se, b)], [(p, k) for k in range(4) for p in (0, 1)])


@pytest.mark.parametrize("case", ["bad_crc", "counter_gap", "first_frames", "out_of_range", "not_a_burst_message"])
def test_anything_but_the_plain_case_counts_nothing_and_is_left_to_the_frames(case):
    rng = np.random.default_rng(9)
    v = FrameValidator(CODEC, RUNTIME_NODE, arrays=(JOINT_STATE_ID,),
                       bursts=(JOINT_STATE_ID,) if case == "not_a_burst_message" else (JOINT_STATE_ID, SENSORS_ID))
    if case != "first_frames":
        v.counters.last.update({JOINT_STATE_ID: 0, SENSORS_ID: 0})

    def spoil(a, b):
        if case == "bad_crc":
            b[2, 5] ^= 0x40
        elif case == "counter_gap":
            pass  # the burst's counters start at 2, the last accepted is 0
        elif case == "out_of_range":
            a[1, 0:4] = 0  # a tick of 0 is fine; the angles' raw 0x7FFF is beyond 2.3562 rad
            a[1, 4:6] = (0xFF, 0x7F)
            from ers7.contract.e2e import crc_init  # a CRC that matches, so only the range is wrong
            from binascii import crc_hqx
            n = a.shape[1] - 2
            c = crc_hqx(a[1, :n].tobytes(), crc_init(JOINT_STATE_ID))
            a[1, n], a[1, n + 1] = c & 0xFF, c >> 8

    burst = _body_burst(rng, 2 if case == "counter_gap" else 1, 2 if case == "counter_gap" else 1, spoil)
    before = (v.accepted, dict(v.counters.last), dict(v.rejected))
    assert v.check_burst(burst) is None and v.burst_frames(burst) is None
    assert (v.accepted, dict(v.counters.last), dict(v.rejected)) == before


def test_a_spoilt_burst_is_counted_as_its_frames_would_be(channel_name):
    """The link fed a burst with a bad frame and a link fed its frames one by one end the same."""
    from lab.bench.bus import HoldPosture
    from runtime.link import Link

    rng = np.random.default_rng(11)
    links = []
    with open_bus(f"local:{channel_name}") as a, open_bus(f"local:{channel_name}") as b:
        for use_burst in (True, False):
            link = Link(b, HoldPosture())
            link.validator.counters.last.update({JOINT_STATE_ID: 0, SENSORS_ID: 0})
            burst = _body_burst(np.random.default_rng(11), 1, 1, lambda a_, b_: b_.__setitem__((1, 3), b_[1, 3] ^ 1))
            if use_burst:
                link.handle_burst(burst)
            else:
                for m in burst.messages():
                    link.handle(m)
            links.append(link)
    fast, slow = links
    assert dict(fast.validator.rejected) == dict(slow.validator.rejected) == {"bad_crc": 1}
    assert fast.validator.accepted == slow.validator.accepted == 7
    assert sorted(fast._joints) == sorted(slow._joints) and sorted(fast._sensors) == sorted(slow._sensors)
    assert fast.stats.rejected == slow.stats.rejected


@needs_kernels
def test_a_lockstep_run_takes_bursts_and_gives_what_frames_give(channel_name):
    """The same lockstep buffers with the body and runtime taking bursts, and with both taking
    frames (the receivers' recv): the same commands played, counters and counts."""
    from fieldsim.node import VirtualERS7
    from lab.bench.bus import HoldPosture
    from lab.sim.run import lockstep_buffer
    from runtime.link import Link

    out = []
    for bursts in (True, False):
        with open_bus(f"local:{channel_name}b{bursts}") as b1, open_bus(f"local:{channel_name}b{bursts}") as b2:
            node = VirtualERS7(b1, np.random.default_rng(0))
            link = Link(b2, HoldPosture())
            if not bursts:  # plain frames: the receivers read with recv, which unpacks any burst
                node._recv, link._recv = b1.recv, b2.recv
                b1._takes_bursts = b2._takes_bursts = False
            for _ in range(30):
                lockstep_buffer(node, link, 0.0)
            out.append((node.servos.angle_rad.tolist(), node.stats.commands, node.stats.missing_commands,
                        node.validator.accepted, link.validator.accepted, dict(node.validator.counters.last),
                        dict(link.validator.counters.last), link.stats.buffers))
    assert out[0] == out[1] and out[0][1] > 0 and out[0][2] == 0
