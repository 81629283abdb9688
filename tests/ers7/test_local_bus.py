"""``local:NAME``, the fast in-process bus: it must behave like python-can's ``virtual`` for all we use.

The semantic tests run on both back ends side by side (send/recv, timeouts, CAN FD frames,
several receivers, no self-receive unless asked, independent copies, filters, closed buses,
a receiver blocked in another thread); the back-to-back suite of ``tests/test_back2back.py``
runs again on ``local``; and a whole seeing scenario gives the same report on both.
"""

from __future__ import annotations

import threading
import time

import can
import pytest

from ers7.contract import bus as bus_mod
from ers7.contract.bus import is_in_process, open_bus, parse_bus_url
from ers7.errors import BusUrlError
from lab.sim.run import run_scenario

from tests.conftest import ROOT
from tests.runtime.link.test_back2back import BackToBack

BACKENDS = ("virtual", "local")


def fd_frame(fid=0x20, data=bytes(range(48)), ts=1.25):
    return can.Message(arbitration_id=fid, data=data, is_fd=True, is_extended_id=False, timestamp=ts,
                       bitrate_switch=True)


@pytest.fixture(params=BACKENDS)
def url(request, channel_name):
    return f"{request.param}:{channel_name}"


def test_url_forms():
    assert parse_bus_url("local:ers7") == bus_mod.BusUrl("local", "ers7")
    assert is_in_process("local:x") and is_in_process("virtual:x") and not is_in_process("socketcan:vcan0")
    with pytest.raises(BusUrlError, match="local:NAME"):
        parse_bus_url("local:")
    with open_bus("local:urlcheck") as b:
        assert isinstance(b, bus_mod.LocalBus) and isinstance(b, can.BusABC)
        assert b.protocol == can.CanProtocol.CAN_FD


def test_send_reaches_the_other_connections_as_independent_fd_copies(url):
    with open_bus(url) as a, open_bus(url) as b, open_bus(url) as c:
        sent = fd_frame()
        a.send(sent)
        sent.data[0] = 0xFF  # the sender reusing its buffer must not change what was delivered
        got_b, got_c = b.recv(0.0), c.recv(0.0)
        for m in (got_b, got_c):
            assert m.arbitration_id == 0x20 and m.is_fd and not m.is_extended_id and m.bitrate_switch
            assert bytes(m.data) == bytes(range(48)) and m.dlc == 48
            assert m.timestamp == 1.25  # sim time kept (virtual: preserve_timestamps)
            assert m.is_rx and m.channel == parse_bus_url(url).channel
        assert got_b is not got_c and got_b.data is not got_c.data
        got_b.data[1] = 0xEE
        assert got_c.data[1] == 1
        assert a.recv(0.0) is None  # no self-receive by default
        assert b.recv(0.0) is None and c.recv(0.0) is None


def test_order_is_kept_per_receiver(url):
    with open_bus(url) as a, open_bus(url) as b:
        for k in range(50):
            a.send(fd_frame(fid=0x10 + k % 3, data=bytes([k]) * 12, ts=k * 0.008))
        got = [b.recv(0.0) for _ in range(50)]
        assert [m.data[0] for m in got] == list(range(50))
        assert [m.timestamp for m in got] == [k * 0.008 for k in range(50)]
        assert b.recv(0.0) is None


def test_receive_own_messages_when_asked(url):
    with open_bus(url, receive_own_messages=True) as a, open_bus(url) as b:
        a.send(fd_frame())
        own = a.recv(0.0)
        assert own is not None and bytes(own.data) == bytes(range(48)) and not own.is_rx
        assert b.recv(0.0) is not None


def test_recv_timeout_returns_none_after_waiting(url):
    with open_bus(url) as a:
        assert a.recv(0.0) is None
        assert a.recv(0.02) is None  # waits, then gives up (no frame will come)


def test_a_blocked_receiver_wakes_on_send_from_another_thread(url):
    with open_bus(url) as a, open_bus(url) as b:
        got = []
        t = threading.Thread(target=lambda: got.append(b.recv(5.0)))
        t.start()
        a.send(fd_frame(fid=0x30))
        t.join(5.0)
        assert not t.is_alive() and got and got[0].arbitration_id == 0x30


def test_a_receiver_already_waiting_is_woken_at_once(channel_name):
    # the local bus notifies only receivers that wait: one that is waiting when the frame is
    # sent must wake then, not at the end of its timeout
    with open_bus(f"local:{channel_name}") as a, open_bus(f"local:{channel_name}") as b:
        got = []
        t = threading.Thread(target=lambda: got.append((b.recv(10.0), time.monotonic())))
        t.start()
        deadline = time.monotonic() + 5.0
        while b._waiting == 0 and time.monotonic() < deadline:
            time.sleep(0.001)
        assert b._waiting == 1, "the receiver never blocked"
        sent = time.monotonic()
        a.send(fd_frame(fid=0x31))
        t.join(10.0)
        (msg, woke), = got
        assert msg.arbitration_id == 0x31 and woke - sent < 2.0
        assert b._waiting == 0


def test_filters_are_applied_by_the_base_class(url):
    with open_bus(url) as a, open_bus(url) as b:
        b.set_filters([{"can_id": 0x40, "can_mask": 0x7FF, "extended": False}])
        a.send(fd_frame(fid=0x20))
        a.send(fd_frame(fid=0x40))
        m = b.recv(0.05)
        assert m is not None and m.arbitration_id == 0x40
        assert b.recv(0.0) is None


def test_classic_error_and_remote_frames_pass_unchanged(url):
    with open_bus(url) as a, open_bus(url) as b:
        a.send(can.Message(arbitration_id=0x10, data=bytes(8), is_fd=False, is_extended_id=False))
        a.send(can.Message(arbitration_id=0x1ABCDE, data=bytes(4), is_fd=True, is_extended_id=True))
        a.send(can.Message(arbitration_id=0x10, is_remote_frame=True, dlc=2, is_extended_id=False))
        a.send(can.Message(is_error_frame=True))
        m1, m2, m3, m4 = (b.recv(0.0) for _ in range(4))
        assert not m1.is_fd and m1.dlc == 8
        assert m2.is_extended_id and m2.arbitration_id == 0x1ABCDE and m2.is_fd
        assert m3.is_remote_frame and m3.dlc == 2 and bytes(m3.data) == b""
        assert m4.is_error_frame


def test_a_closed_bus_raises_and_leaves_the_channel(url):
    a = open_bus(url)
    b = open_bus(url)
    b.shutdown()
    b.shutdown()  # idempotent
    a.send(fd_frame())  # nobody else listens: fine
    with pytest.raises(can.CanOperationError):
        b.send(fd_frame())
    with pytest.raises(can.CanOperationError):
        b.recv(0.0)
    a.shutdown()
    if url.startswith("local:"):
        assert parse_bus_url(url).channel not in bus_mod.local_channels


def test_channels_are_separate(channel_name):
    with open_bus(f"local:{channel_name}a") as a, open_bus(f"local:{channel_name}b") as b:
        a.send(fd_frame())
        assert b.recv(0.0) is None


class TestLocal(BackToBack):
    """The back-to-back suite (body node and runtime link, lockstep) on the local bus."""

    @pytest.fixture(autouse=True)
    def _bus(self, channel_name):
        self.bus_url = f"local:{channel_name}"


def test_a_seeing_scenario_reports_the_same_on_local_and_virtual(channel_name, tmp_path):
    """Same seed, same scenario: the bus back end changes nothing but the speed."""
    src = (ROOT / "scenarios" / "acquire.toml").read_text()
    sc = tmp_path / "acquire.toml"
    sc.write_text(src.replace("trials = 12", "trials = 1"))
    reports = []
    for kind in BACKENDS:
        r = run_scenario(sc, bus_url=f"{kind}:{channel_name}", seed=2, max_ticks=600)
        for k in ("bus", "wall_time_s", "realtime_factor"):
            r.pop(k)
        reports.append(r)
    assert reports[0]["camera"]["frames"] > 100
    assert reports[0] == reports[1]


def test_the_fast_frame_is_the_constructors_frame_slot_for_slot():
    import can

    from ers7.contract.bus import fd_frame_maker

    make = fd_frame_maker()
    for data in (b"", b"\x01\x02", bytearray(range(48))):
        a = make(0x30, data, 2.5)
        b = can.Message(arbitration_id=0x30, data=data, is_fd=True, is_extended_id=False, timestamp=2.5)
        assert {s: getattr(a, s) for s in can.Message.__slots__ if s != "__weakref__"} == \
               {s: getattr(b, s) for s in can.Message.__slots__ if s != "__weakref__"}
        assert isinstance(a.data, bytearray)


@pytest.mark.parametrize("remote", [False, True])
def test_a_received_copy_has_every_field_virtual_gives(channel_name, remote):
    import can

    sent = can.Message(arbitration_id=0x123, data=b"\x05\x06" if not remote else None, is_fd=not remote,
                       is_extended_id=remote, is_remote_frame=remote, dlc=2, timestamp=7.25,
                       bitrate_switch=not remote, error_state_indicator=False)
    got = {}
    for kind in ("local", "virtual"):
        with open_bus(f"{kind}:{channel_name}") as a, open_bus(f"{kind}:{channel_name}") as b:
            a.send(sent)
            m = b.recv(1.0)
            got[kind] = {s: getattr(m, s) for s in can.Message.__slots__ if s not in ("__weakref__", "channel")}
    assert got["local"] == got["virtual"]


@pytest.mark.parametrize("own", [False, True])
def test_send_fd_delivers_what_send_of_the_fast_frame_delivers(channel_name, own):
    import can

    from ers7.contract.bus import fd_frame_maker

    slots = [s for s in can.Message.__slots__ if s != "__weakref__"]
    got = {}
    for how in ("send", "send_fd"):
        with open_bus(f"local:{channel_name}", receive_own_messages=own) as a, \
                open_bus(f"local:{channel_name}") as b:
            for data in (b"", b"\x01\x02", bytes(range(64))):
                if how == "send":
                    a.send(fd_frame_maker()(0x42, data, 3.5))
                else:
                    a.send_fd(0x42, data, 3.5)
            mine = [a.recv(0.0) for _ in range(3)] if own else [a.recv(0.0)]
            theirs = [b.recv(0.0) for _ in range(3)]
            assert b.recv(0.0) is None and (a.recv(0.0) is None)
            got[how] = [[getattr(m, s) for s in slots] if m is not None else None for m in mine + theirs]
    assert got["send"] == got["send_fd"]


def test_an_endpoint_sends_directly_only_on_a_plain_local_bus(channel_name):
    import logging
    from types import SimpleNamespace

    from ers7.contract.endpoint import Endpoint
    from fieldsim.faults import FaultyBus

    import numpy as np

    from fieldsim.faults import BusFaults

    with open_bus(f"local:{channel_name}") as a:
        assert Endpoint(a, SimpleNamespace(tx_errors=0), logging.getLogger("t"), "t")._direct
        # a wrapper (faults here; a recorder alike) sees every frame through its own send
        wrapped = FaultyBus(a, BusFaults(), np.random.default_rng(0))
        assert not Endpoint(wrapped, SimpleNamespace(tx_errors=0), logging.getLogger("t"), "t")._direct
    with open_bus(f"virtual:{channel_name}") as v:
        assert not Endpoint(v, SimpleNamespace(tx_errors=0), logging.getLogger("t"), "t")._direct


def _burst(np):
    """A burst as the body sends one: two messages' rows, interleaved."""
    a = np.arange(2 * 48, dtype=np.uint8).reshape(2, 48)
    b = (np.arange(2 * 32, dtype=np.uint8) + 100).reshape(2, 32)
    return [(0x30, a), (0x40, b)], ((0, 0), (1, 0), (0, 1), (1, 1))


@pytest.mark.parametrize("own", [False, True])
def test_send_fd_burst_delivers_what_send_fd_delivers_frame_by_frame(channel_name, own):
    import can
    import numpy as np

    slots = [s for s in can.Message.__slots__ if s != "__weakref__"]
    parts, order = _burst(np)
    got = {}
    for how in ("send_fd", "send_fd_burst"):
        with open_bus(f"local:{channel_name}", receive_own_messages=own) as a, \
                open_bus(f"local:{channel_name}") as b, open_bus(f"local:{channel_name}") as c:
            c.take_bursts()  # a receiver that takes bursts still gets its frames from recv
            if how == "send_fd":
                for p, r in order:
                    a.send_fd(parts[p][0], parts[p][1][r].tobytes(), 4.75)
            else:
                a.send_fd_burst(parts, order, 4.75)
            a.send_fd(0x10, b"\x01\x02", 5.0)  # a frame after the burst comes after its frames
            frames = {name: [] for name in ("a", "b", "c")}
            for name, bus in (("a", a), ("b", b), ("c", c)):
                while (m := bus.recv(0.0)) is not None:
                    frames[name].append([getattr(m, s) for s in slots])
            got[how] = frames
    assert got["send_fd"] == got["send_fd_burst"]
    assert len(got["send_fd_burst"]["b"]) == 5 and len(got["send_fd_burst"]["a"]) == (5 if own else 0)


def test_a_receiver_that_takes_bursts_gets_the_burst_whole_with_its_own_rows(channel_name):
    import numpy as np

    parts, order = _burst(np)
    with open_bus(f"local:{channel_name}") as a, open_bus(f"local:{channel_name}") as b:
        b.take_bursts()
        a.send_fd_burst(parts, order, 2.5)
        a.send_fd(0x10, b"\x07", 3.0)
        burst = b.recv_any(0.0)
        assert type(burst) is b.Burst and burst.order == order and burst.timestamp == 2.5
        assert [(fid, rows.tolist()) for fid, rows in burst.parts] == [(f, r.tolist()) for f, r in parts]
        parts[0][1][0, 0] = 99  # the sender's rows are not the receiver's
        assert burst.parts[0][1][0, 0] == 0
        frames = burst.messages()
        assert [(m.arbitration_id, bytes(m.data)) for m in frames] == \
               [(0x30, bytes(range(48))), (0x40, bytes(range(100, 132))), (0x30, bytes(range(48, 96))),
                (0x40, bytes(range(132, 164)))]
        assert all(m.is_rx and m.is_fd and not m.is_extended_id and m.timestamp == 2.5 for m in frames)
        nxt = b.recv_any(0.0)
        assert nxt.arbitration_id == 0x10 and b.recv_any(0.0) is None


def test_a_burst_on_a_closed_bus_counts_each_frame_as_send_sealed_does(channel_name, caplog):
    import logging
    from types import SimpleNamespace

    import numpy as np

    from ers7.contract import default_codec
    from ers7.contract.endpoint import Endpoint

    m = default_codec().message("JointCommand")
    a = open_bus(f"local:{channel_name}")
    stats = SimpleNamespace(tx_errors=0)
    ep = Endpoint(a, stats, logging.getLogger("t"), "t")
    frames = ep.seal_rows(m, np.zeros((3, 16)))
    a.shutdown()
    with caplog.at_level(logging.WARNING, logger="t"):
        ep.send_burst([(m, frames)], [(0, 0), (0, 1), (0, 2)], 0.0)
    assert stats.tx_errors == 3 and caplog.text.count("send of JointCommand failed") == 3
