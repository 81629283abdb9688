"""``udp_multicast:GROUP``: CAN FD over UDP multicast, on this host only (issue 12 item 7)."""

from __future__ import annotations

import itertools
import os
import socket
import struct

import can
import pytest

from ers7.contract.bus import is_in_process, open_bus, parse_bus_url
from ers7.contract.udp_bus import DEFAULT_PORT, LOOPBACK
from ers7.errors import BusUrlError

from tests.runtime.link.test_back2back import BackToBack

_groups = itertools.count(1)


@pytest.fixture
def group() -> str:
    """A multicast group no other test of this process uses (239.0.0.0/8 is for local use)."""
    n = next(_groups)
    return f"239.74.{os.getpid() % 250}.{n % 250 + 1}"


def fd_frame(fid=0x10, data=b"\x01\x02", t_s=0.0):
    return can.Message(arbitration_id=fid, data=data, is_fd=True, is_extended_id=False, timestamp=t_s)


@pytest.mark.parametrize("url", ["udp_multicast:10.0.0.1", "udp_multicast:vcan0", "udp_multicast:240.0.0.1"])
def test_a_group_that_is_not_ipv4_multicast_is_refused_by_name(url):
    with pytest.raises(BusUrlError, match=url.split(":")[1].replace(".", r"\.")):
        parse_bus_url(url)


def test_it_is_a_two_process_bus_not_an_in_process_one(group):
    assert not is_in_process(f"udp_multicast:{group}")


def test_the_sockets_keep_to_this_host(group):
    with open_bus(f"udp_multicast:{group}") as b:
        ttl = struct.unpack("@I", b._tx.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 4))[0]
        iface = socket.inet_ntoa(b._tx.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, 4))
        assert ttl == 0 and iface == LOOPBACK
        assert b._tx.getsockname()[0] == LOOPBACK
        assert b._rx.getsockname() == (group, DEFAULT_PORT)


def test_frames_reach_the_other_connection_with_the_senders_time_and_not_their_own(group):
    url = f"udp_multicast:{group}"
    with open_bus(url) as a, open_bus(url) as b:
        a.send(fd_frame(t_s=1.25))
        m = b.recv(2.0)
        assert (m.arbitration_id, bytes(m.data), m.timestamp, m.is_rx, m.channel) == (0x10, b"\x01\x02", 1.25, True, group)
        assert a.recv(0.2) is None  # its own frame came back on the multicast loop, and was dropped


def test_own_frames_when_asked_for(group):
    with open_bus(f"udp_multicast:{group}", receive_own_messages=True) as a:
        a.send(fd_frame())
        m = a.recv(2.0)
        assert m is not None and not m.is_rx


def test_other_groups_are_not_heard(group):
    other = group.rsplit(".", 1)[0] + ".251"
    with open_bus(f"udp_multicast:{group}") as a, open_bus(f"udp_multicast:{other}") as b:
        a.send(fd_frame())
        assert b.recv(0.3) is None


def test_a_datagram_that_is_no_can_frame_is_counted_and_dropped(group):
    with open_bus(f"udp_multicast:{group}") as a, open_bus(f"udp_multicast:{group}") as b:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, struct.pack("@I", 0))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(LOOPBACK))
        s.sendto(b"\xc1 not msgpack", (group, DEFAULT_PORT))
        s.sendto(b"\x81\xa3foo\x01", (group, DEFAULT_PORT))  # msgpack, but not a CAN frame
        s.close()
        a.send(fd_frame(data=b"\x07"))
        m = b.recv(2.0)
        assert bytes(m.data) == b"\x07" and b.malformed_datagrams == 2


def test_a_closed_bus_refuses_and_shuts_down_once(group):
    b = open_bus(f"udp_multicast:{group}")
    b.shutdown()
    b.shutdown()
    with pytest.raises(can.CanOperationError):
        b.send(fd_frame())


class TestUdpMulticast(BackToBack):
    """The back-to-back suite (body node and runtime link, lockstep) over UDP multicast."""

    @pytest.fixture(autouse=True)
    def _bus(self, group):
        self.bus_url = f"udp_multicast:{group}"
