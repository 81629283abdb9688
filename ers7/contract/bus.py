"""Bus URLs: ``virtual:NAME`` (python-can's in-process bus), ``local:NAME`` (ers7's faster
in-process bus, :class:`LocalBus`), ``socketcan:IFACE`` and ``udp_multicast:GROUP`` (two
processes on one host without vcan, :mod:`ers7.contract.udp_bus`).

>>> parse_bus_url("virtual:ers7")
BusUrl(interface='virtual', channel='ers7')
>>> parse_bus_url("tcp:1.2.3.4")
Traceback (most recent call last):
...
ers7.errors.BusUrlError: bus URL 'tcp:1.2.3.4' is not valid; valid forms: virtual:NAME (in-process, the embedded default), local:NAME (in-process like virtual, without its per-receiver deep copy), socketcan:IFACE (Linux SocketCAN, e.g. socketcan:vcan0), udp_multicast:GROUP (UDP multicast on this host only, e.g. udp_multicast:239.74.163.2)

python-can is imported only when a bus is opened (or :class:`LocalBus` is first named), so
importing this module -- and the CLI, the run loops, the learner -- stays light.
"""

from __future__ import annotations

import re
import threading
from collections import deque
from dataclasses import dataclass
from functools import lru_cache

from ers7.errors import BusUrlError, LinkError

DEFAULT_BUS_URL = "virtual:ers7"
VALID_FORMS = ("virtual:NAME (in-process, the embedded default)",
               "local:NAME (in-process like virtual, without its per-receiver deep copy)",
               "socketcan:IFACE (Linux SocketCAN, e.g. socketcan:vcan0)",
               "udp_multicast:GROUP (UDP multicast on this host only, e.g. udp_multicast:239.74.163.2)")
INTERFACES = ("virtual", "local", "socketcan", "udp_multicast")
#: Interfaces whose delivery is immediate: a frame is in every receiver's queue when send returns.
IN_PROCESS = ("virtual", "local")
_NAME = re.compile(r"^[A-Za-z0-9_.\-]{1,15}$")  # IFNAMSIZ is 16 including the NUL


@dataclass(frozen=True)
class BusUrl:
    interface: str
    channel: str

    def __str__(self) -> str:
        return f"{self.interface}:{self.channel}"


def parse_bus_url(url: str) -> BusUrl:
    """Parse a bus URL; raises :class:`BusUrlError` listing the valid forms."""
    kind, sep, channel = str(url).partition(":")
    if sep and kind in INTERFACES and _NAME.match(channel):
        if kind == "udp_multicast":
            from ers7.contract.udp_bus import check_group

            check_group(channel)
        return BusUrl(kind, channel)
    raise BusUrlError(f"bus URL {url!r} is not valid; valid forms: {', '.join(VALID_FORMS)}")


def is_in_process(url: str | BusUrl) -> bool:
    """True for an in-process bus URL (lockstep needs no receive timeout there).  Raises
    :class:`BusUrlError` for a bad URL."""
    u = url if isinstance(url, BusUrl) else parse_bus_url(url)
    return u.interface in IN_PROCESS


#: Open :class:`LocalBus` connections by channel name (process-wide, like python-can's virtual).
local_channels: dict[str, list] = {}
_local_lock = threading.Lock()


@lru_cache(maxsize=1)
def fd_frame_maker():
    """``make(arbitration_id, data, timestamp)``: a CAN FD :class:`can.Message` with an 11-bit ID,
    in the state ``can.Message(arbitration_id=..., data=..., is_fd=True, is_extended_id=False,
    timestamp=...)`` leaves it, built by setting its slots (~0.35 us instead of ~1.3: the
    constructor's keyword handling is most of a frame's cost on the in-process bus).  ``data``
    is taken as a bytearray (bytes are copied into one, as the constructor does)."""
    import can

    new, Message = can.Message.__new__, can.Message

    def make(arbitration_id: int, data, timestamp: float):
        m = new(Message)
        m.timestamp = timestamp
        m.arbitration_id = arbitration_id
        m.is_extended_id = False
        m.is_remote_frame = False
        m.is_error_frame = False
        m.channel = None
        m.is_fd = True
        m.is_rx = True
        m.bitrate_switch = False
        m.error_state_indicator = False
        m.data = data if isinstance(data, bytearray) else bytearray(data)
        m.dlc = len(m.data)
        return m

    return make


@lru_cache(maxsize=None)
def _local_bus_class():
    import can
    from can.bus import LOG as _CAN_LOG, BusABC, CanProtocol

    def _recv_logged() -> bool:
        return _CAN_LOG.isEnabledFor(BusABC.RECV_LOGGING_LEVEL)

    new_message, Message = can.Message.__new__, can.Message
    make_fd_frame = fd_frame_maker()

    class Burst:
        """A burst of frames one node sent at once, queued whole for a receiver that takes bursts
        (:meth:`LocalBus.take_bursts`): ``parts``, ``(arbitration_id, frames)`` pairs with the
        receiver's own ``uint8`` rows; ``order``, the ``(part, row)`` of each frame as sent;
        the timestamp, channel and ``is_rx`` its frames carry."""

        __slots__ = ("parts", "order", "timestamp", "channel", "is_rx")

        def __init__(self, parts, order, timestamp, channel, is_rx) -> None:
            self.parts, self.order, self.timestamp, self.channel, self.is_rx = parts, order, timestamp, channel, is_rx

        def messages(self) -> list:
            """The burst's frames, in order, each the :class:`can.Message` ``send_fd`` delivers."""
            return _frames(self.parts, self.order, self.timestamp, self.channel, self.is_rx)

    def _frames(parts, order, timestamp, channel, is_rx) -> list:
        """A burst's frames in ``order``, each as a receiver of ``send_fd`` gets it."""
        out = []
        for p, r in order:
            fid, rows = parts[p]
            rx = make_fd_frame(fid, rows[r], timestamp)
            rx.channel = channel
            rx.is_rx = is_rx
            out.append(rx)
        return out

    class LocalBus(BusABC):
        """An in-process CAN FD bus with python-can ``virtual``'s semantics, at a fraction of its cost.

        Every connection to a channel receives each frame another connection sends (its own too
        with ``receive_own_messages``), in order, as its own :class:`can.Message`: data copied,
        ``is_rx`` set, ``channel`` the channel name, the timestamp as sent (``virtual`` with
        ``preserve_timestamps=True``: sim time in a lockstep run).  ``virtual`` deep-copies each
        frame per receiver through ``copy.deepcopy`` and a ``queue.Queue``; this builds the
        receiver's copy directly and queues it on a ``deque``.  Timeouts and filtering are the
        base class's; queues are unbounded, as ``virtual``'s default.  Sending or receiving on
        a closed bus raises :class:`can.CanOperationError`; ``shutdown()`` is idempotent.

        >>> with LocalBus("doc") as a, LocalBus("doc") as b:
        ...     a.send(can.Message(arbitration_id=0x10, data=b"\\x01", is_fd=True, is_extended_id=False))
        ...     m = b.recv(0.0)
        ...     (hex(m.arbitration_id), bytes(m.data), m.is_rx, a.recv(0.0))
        ('0x10', b'\\x01', True, None)
        """

        def __init__(self, channel: str, receive_own_messages: bool = False, **kwargs) -> None:
            super().__init__(channel=channel, **kwargs)
            self.channel_id = channel
            self.channel_info = f"ers7 local bus channel {channel}"
            self.receive_own_messages = bool(receive_own_messages)
            self._can_protocol = CanProtocol.CAN_FD
            self._queue = deque()
            self._takes_bursts = False  # see take_bursts
            self._lock = threading.Lock()
            self._arrived = threading.Condition(self._lock)
            self._waiting = 0  # receivers blocked in recv (under _arrived's lock)
            self._open = True
            with _local_lock:
                self._peers = local_channels.setdefault(channel, [])
                self._peers.append(self)

        def _check_if_open(self) -> None:
            if not self._open:
                raise can.CanOperationError("Cannot operate on a closed bus")

        def send(self, msg, timeout: float | None = None) -> None:
            self._check_if_open()
            for peer in tuple(self._peers):
                if peer is self and not self.receive_own_messages:
                    continue
                # the receiver's own copy, slot by slot (what can.Message(...) with every field
                # sets, at a quarter of its cost)
                rx = new_message(Message)
                rx.timestamp = msg.timestamp
                rx.arbitration_id = msg.arbitration_id
                rx.is_extended_id = msg.is_extended_id
                rx.is_remote_frame = msg.is_remote_frame
                rx.is_error_frame = msg.is_error_frame
                rx.channel = self.channel_id
                rx.dlc = msg.dlc
                rx.data = bytearray() if msg.is_remote_frame else bytearray(msg.data)
                rx.is_fd = msg.is_fd
                rx.is_rx = peer is not self
                rx.bitrate_switch = msg.bitrate_switch
                rx.error_state_indicator = msg.error_state_indicator
                peer._enqueue(rx)

        def send_fd(self, arbitration_id: int, data: bytes, timestamp: float) -> None:
            """``send(fd_frame_maker()(arbitration_id, data, timestamp))`` without building the
            sender's frame: each receiver's copy is that frame, made for it (the endpoints' path
            when their bus is a plain LocalBus; a wrapper around the bus gets ``send``)."""
            self._check_if_open()
            for peer in tuple(self._peers):
                if peer is self and not self.receive_own_messages:
                    continue
                rx = make_fd_frame(arbitration_id, data, timestamp)
                rx.channel = self.channel_id
                rx.is_rx = peer is not self
                peer._enqueue(rx)

        def send_fd_burst(self, parts, order, timestamp: float) -> None:
            """Send a node's burst of sealed frames, all stamped ``timestamp``: ``parts`` are
            ``(arbitration_id, frames)`` pairs, ``frames`` a ``uint8`` array a row a frame (what
            :meth:`ers7.contract.endpoint.Endpoint.seal_rows` returns), and ``order`` the
            ``(part, row)`` of each frame in the order they go out.  A receiver that takes
            bursts (:meth:`take_bursts`) queues it as one :class:`Burst` with its own copy of
            the rows; every other receiver queues each frame as :meth:`send_fd` would have
            (together, under one lock, with one wake-up).  The receivers are the channel's
            connections when the call starts.  ``order`` is kept as given: a tuple the sender
            does not change."""
            self._check_if_open()
            own = self.receive_own_messages
            for peer in tuple(self._peers):
                if peer is self and not own:
                    continue
                rx_flag, channel = peer is not self, self.channel_id
                if peer._takes_bursts:
                    entries = (Burst(tuple([(fid, rows.copy()) for fid, rows in parts]), order, timestamp,
                                     channel, rx_flag),)
                else:
                    entries = _frames(parts, order, timestamp, channel, rx_flag)
                with peer._lock:
                    peer._queue.extend(entries)
                    if peer._waiting:
                        peer._arrived.notify()

        def take_bursts(self) -> None:
            """From now on, queue each burst sent to this connection as one :class:`Burst`
            (:meth:`recv_any` returns it whole; :meth:`recv` still returns its frames one by
            one).  For a receiver that checks a burst's frames together
            (:meth:`ers7.contract.validate.FrameValidator.check_burst`)."""
            self._takes_bursts = True

        def recv_any(self, timeout: float | None = None):
            """:meth:`recv`, except that a queued :class:`Burst` is returned whole."""
            q = self._queue
            if q and self._open and self._filters is None and not _recv_logged():
                return q.popleft()
            return self.recv(timeout)

        def _unpacked(self, item):
            """A popped queue entry as a frame: a burst's first frame, its others queued first."""
            if type(item) is not Burst:
                return item
            frames = item.messages()
            self._queue.extendleft(reversed(frames[1:]))
            return frames[0]

        def _enqueue(self, rx) -> None:
            """Queue a received frame, waking a receiver only if one is blocked in ``recv``."""
            with self._lock:  # the condition's own lock (its Python-level __enter__ skipped)
                self._queue.append(rx)
                if self._waiting:  # Condition.notify costs ~0.7 us; in lockstep nobody waits
                    self._arrived.notify()

        def recv(self, timeout: float | None = None):
            # the lockstep path: a frame already queued, no filters and receive logging off is
            # what the base class would return, without its loop, clock and log call (~4 us a frame)
            q = self._queue
            if q and self._open and self._filters is None and not _recv_logged():
                return self._unpacked(q.popleft())
            if not q and self._open and timeout is not None and timeout <= 0:
                # and a drain's last, empty poll: the base class would ask _recv_internal once
                # and return None (it logs only frames), after its clock calls (~2 us; 8 a buffer)
                return None
            return super().recv(timeout)

        def _recv_internal(self, timeout: float | None):
            self._check_if_open()
            q = self._queue
            if q:  # the lockstep path: what is already there needs no lock (one reader per bus)
                return self._unpacked(q.popleft()), False
            if timeout is not None and timeout <= 0:
                return None, False
            with self._arrived:
                self._waiting += 1  # under the lock: a sender appending now sees it and notifies
                try:
                    if not self._arrived.wait_for(lambda: q or not self._open, timeout):
                        return None, False
                finally:
                    self._waiting -= 1
            self._check_if_open()
            return self._unpacked(q.popleft()), False

        def shutdown(self) -> None:
            super().shutdown()
            if not self._open:
                return
            self._open = False
            with self._arrived:
                self._arrived.notify_all()  # a receiver blocked in another thread wakes and raises
            with _local_lock:
                self._peers.remove(self)
                if not self._peers:
                    del local_channels[self.channel_id]

    LocalBus.Burst = Burst
    return LocalBus


def local_bus_class():
    """The :class:`LocalBus` class (built on first use: importing this module loads no python-can)."""
    return _local_bus_class()


def __getattr__(name: str):
    if name == "LocalBus":  # built on first use, so that importing this module loads no python-can
        return _local_bus_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def open_bus(url: str | BusUrl, *, receive_own_messages: bool = False):
    """Open a CAN FD python-can bus for a URL; the caller closes it (it is a context manager).

    Raises :class:`BusUrlError` for a bad URL and :class:`LinkError` when the interface cannot
    be opened (for example ``socketcan:vcan0`` on a kernel without CAN).
    """
    u = url if isinstance(url, BusUrl) else parse_bus_url(url)
    if u.interface == "local":
        return _local_bus_class()(u.channel, receive_own_messages=receive_own_messages)
    import can

    if u.interface == "udp_multicast":
        from ers7.contract.udp_bus import host_udp_bus_class

        try:
            return host_udp_bus_class()(u.channel, receive_own_messages=receive_own_messages)
        except OSError as e:
            raise LinkError(f"cannot open bus {u}: {e}") from e

    extra = {}
    if u.interface == "virtual":
        # keep the sender's timestamp (sim time) so recorded logs are deterministic
        extra["preserve_timestamps"] = True
    try:
        return can.Bus(interface=u.interface, channel=u.channel, fd=True,
                       receive_own_messages=receive_own_messages, **extra)
    except (OSError, can.CanError) as e:
        raise LinkError(f"cannot open bus {u}: {e}") from e
