"""``udp_multicast:GROUP``: CAN FD frames as UDP multicast datagrams that never leave this host.

For two processes (``ers7 sim`` and ``ers7 robot``) on a machine whose kernel has no vcan --
macOS, most containers, a laptop without root.  Each frame is one datagram in python-can's
``udp_multicast`` format (a msgpack map of the :class:`can.Message` fields), so python-can's own
tools watch a live run::

    python -m can.viewer -i udp_multicast -c 239.74.163.2

Kept to the host, by three settings a test checks: datagrams are sent with a multicast TTL of 0
(the kernel never forwards them to a network) out of the loopback interface, and the receiving
socket joins the group on loopback only, bound to the group's address, and on Linux with
``IP_MULTICAST_ALL`` off (so it hears only the group it joined, not every group some other
socket on the host joined on that port).

Departures from python-can's ``udp_multicast`` back end, each for a reason:

* sending and receiving use two sockets: the sending socket's own port tells this connection's
  frames apart when the multicast loop brings them back (python-can's back end cannot, and
  refuses ``receive_own_messages``); own frames are dropped unless asked for;
* a received frame keeps its sender's timestamp (sim time in a lockstep run), as ``virtual``
  with ``preserve_timestamps`` does, so recorded logs are deterministic;
* a datagram that is not a CAN frame (anything another program sends to the port) is counted in
  :attr:`HostUdpBus.malformed_datagrams` and dropped; python-can's back end raises.
"""

from __future__ import annotations

import ipaddress
import select
import socket
import struct
import sys
import time
from functools import lru_cache

from ers7.errors import BusUrlError

#: python-can's ``udp_multicast`` default port, so ``can.viewer -i udp_multicast`` finds it
DEFAULT_PORT = 43113
LOOPBACK = "127.0.0.1"
_IP_MULTICAST_ALL = getattr(socket, "IP_MULTICAST_ALL", 49)  # Linux; not exported before 3.12
_MAX_DATAGRAM = 65535


def check_group(group: str) -> str:
    """``group`` if it is an IPv4 multicast address (224.0.0.0/4); raises :class:`BusUrlError`."""
    try:
        ok = ipaddress.IPv4Address(group).is_multicast
    except ValueError:
        ok = False
    if not ok:
        raise BusUrlError(f"udp_multicast group {group!r} is not an IPv4 multicast address "
                          f"(224.0.0.0 - 239.255.255.255; 239.x.y.z is for local use, e.g. 239.74.163.2)")
    return group


@lru_cache(maxsize=None)
def host_udp_bus_class():
    """:class:`HostUdpBus`, built on first use, so that checking a URL imports no python-can."""
    import can
    from can.bus import BusABC, CanProtocol
    from can.interfaces.udp_multicast.utils import pack_message, unpack_message

    class HostUdpBus(BusABC):
        """A python-can bus over UDP multicast ``group``:``port``, on this host only (module docstring).

        Raises :class:`BusUrlError` for a group that is not IPv4 multicast and ``OSError`` when the
        sockets cannot be opened.
        """

        def __init__(self, channel: str, port: int = DEFAULT_PORT, receive_own_messages: bool = False,
                     **kwargs) -> None:
            self.group = check_group(str(channel))
            self.port = int(port)
            super().__init__(channel=self.group, **kwargs)
            self.channel_info = f"UDP multicast {self.group}:{self.port}, this host only"
            self.receive_own_messages = bool(receive_own_messages)
            self._can_protocol = CanProtocol.CAN_FD
            self.malformed_datagrams = 0  # datagrams on the port that were not a CAN frame: dropped
            group_b, lo_b = socket.inet_aton(self.group), socket.inet_aton(LOOPBACK)
            self._rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                self._rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                if hasattr(socket, "SO_REUSEPORT"):
                    self._rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
                if sys.platform.startswith("linux"):
                    self._rx.setsockopt(socket.IPPROTO_IP, _IP_MULTICAST_ALL, 0)
                self._rx.bind((self.group, self.port))
                self._rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, group_b + lo_b)
                self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, struct.pack("@I", 0))
                self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, lo_b)
                self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
                self._tx.bind((LOOPBACK, 0))
            except OSError:
                self._rx.close()
                self._tx.close()
                raise
            self._own = self._tx.getsockname()  # where this connection's frames come from
            self._open = True

        def _check_if_open(self) -> None:
            if not self._open:
                raise can.CanOperationError("Cannot operate on a closed bus")

        def send(self, msg: can.Message, timeout: float | None = None) -> None:
            self._check_if_open()
            try:
                self._tx.sendto(pack_message(msg), (self.group, self.port))
            except OSError as e:
                raise can.CanOperationError(f"udp_multicast send failed: {e}") from e

        def _recv_internal(self, timeout: float | None):
            self._check_if_open()
            deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
            while True:
                left = None if deadline is None else max(0.0, deadline - time.monotonic())
                ready, _, _ = select.select([self._rx], [], [], left)
                if not ready:
                    return None, False
                data, sender = self._rx.recvfrom(_MAX_DATAGRAM)
                own = sender == self._own
                if own and not self.receive_own_messages:
                    continue
                try:
                    msg = unpack_message(data, check=True)
                except Exception:  # noqa: BLE001 -- msgpack and Message raise many kinds; none may end the loop
                    self.malformed_datagrams += 1
                    continue
                msg.is_rx = not own
                msg.channel = self.group
                return msg, False

        def fileno(self) -> int:
            return self._rx.fileno()

        def shutdown(self) -> None:
            super().shutdown()
            if not self._open:
                return
            self._open = False
            self._rx.close()
            self._tx.close()

    return HostUdpBus


def __getattr__(name: str):
    if name == "HostUdpBus":
        return host_udp_bus_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
