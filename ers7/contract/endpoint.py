"""One node's end of the bus contract: send a message by its compiled layout, and the heartbeat.

The body node (``fieldsim.node``) and the runtime's link (``runtime.link``) speak the same
contract; what they share is here, written once: a send that never raises (a failed send is
counted in the owner's ``stats.tx_errors`` and logged) and seals every frame with its message's
end-to-end counter and CRC (:mod:`ers7.contract.e2e`), the heartbeat whose counters saturate at
their signal widths, and the joint-angle bounds, read from the compiled DBC rather than typed in.

>>> import numpy as np
>>> lo, hi = joint_bounds_rad("JointCommand")
>>> float(hi[0]), len(lo)
(2.3561, 15)
"""

from __future__ import annotations

import logging
from functools import lru_cache

import numpy as np

from ers7.contract import default_codec
from ers7.contract.bus import fd_frame_maker, local_bus_class

_U16_MAX = 65535
_U32_MAX = 2**32 - 1


@lru_cache(maxsize=None)
def joint_bounds_rad(message: str) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint [minimum, maximum] (rad) of ``message``'s 15 angle signals, from the DBC: the
    values on the signal's grid nearest its bounds that decode inside them, so a value clipped
    to them arrives (``2.3561`` for the DBC's ``2.3562``).

    ``message`` is ``"JointCommand"`` or ``"JointState"``; their first signal is the tick.
    The arrays are read-only (shared).
    """
    m = default_codec().message(message)
    lo, hi = [], []
    for i in range(1, 16):
        # the grid values nearest the bounds whose decoded values lie inside them: 2.3562 rad
        # encodes as 23562 raw, which decodes as 2.3562000000000003 and a receiver refuses, so a
        # sender that clipped to the bound itself had its frame dropped
        s, o = m.scales[i], m.offsets[i]
        r_lo, r_hi = round((m.minimums[i] - o) / s), round((m.maximums[i] - o) / s)
        while r_lo * s + o < m.minimums[i]:
            r_lo += 1
        while r_hi * s + o > m.maximums[i]:
            r_hi -= 1
        lo.append(r_lo * s + o)
        hi.append(r_hi * s + o)
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    lo.flags.writeable = hi.flags.writeable = False
    return lo, hi


class Endpoint:
    """Sends frames for one node over ``bus``; failed sends count in ``stats.tx_errors``.

    ``stats`` is the owner's counter object (it must have ``tx_errors``); failed sends are logged
    to the owner's ``log`` as ``"<who>: send of <message> failed"``.
    """

    def __init__(self, bus, stats, log: logging.Logger, who: str) -> None:
        import can  # here, not at module level: importing the contract needs no CAN driver

        self.bus = bus
        self.stats = stats
        self.codec = default_codec()
        self._can = can
        self._frame = fd_frame_maker()
        # a plain in-process local bus takes the frame's fields without a sender's copy
        self._direct = type(bus) is local_bus_class()
        self._log = log
        self._who = who
        self.heartbeats = 0  # the heartbeat's sequence number: heartbeats sent so far
        self.counters: dict[int, int] = {}  # frame ID -> end-to-end counter of its next frame
        self._rows: dict = {}  # frame ID -> its message's RowCodec (seal_rows's)

    def send(self, m, values, t_s: float) -> None:
        """Encode ``values`` (the data signals) as message ``m`` (a compiled message) with its
        next end-to-end counter and CRC, stamped ``t_s``, and send it.  The counter advances
        whether or not the send succeeds, so a receiver sees a failed send as a lost frame."""
        fid = m.frame_id
        counter = self.counters.get(fid, 0)
        self.counters[fid] = (counter + 1) & 0xFFFF
        try:
            if self._direct:
                self.bus.send_fd(fid, m.sealer(values, counter), t_s)
            else:
                self.bus.send(self._frame(fid, m.sealer(values, counter), t_s))
        except self._can.CanError as e:
            self.stats.tx_errors += 1
            self._log.warning("%s: send of %s failed: %s", self._who, m.name, e)

    def seal_rows(self, m, rows) -> np.ndarray:
        """Seal ``rows`` (frames × data signals) of message ``m`` with its next end-to-end
        counters, one a row (:meth:`ers7.contract.codec.RowCodec.seal_rows`), for
        :meth:`send_sealed`: a buffer's frames of one message in one call. The counters advance
        by the rows whether or not their sends succeed, as :meth:`send`'s do; a row that does not
        encode raises before any counter moves."""
        fid = m.frame_id
        counter = self.counters.get(fid, 0)
        rc = self._rows.get(fid)
        if rc is None:
            rc = self._rows[fid] = m.rows()
        frames = rc.seal_rows(rows, counter)
        self.counters[fid] = (counter + len(frames)) & 0xFFFF
        return frames

    def send_sealed(self, m, frame, t_s: float) -> None:
        """Send one frame of message ``m`` sealed by :meth:`seal_rows` (a ``uint8`` row), stamped
        ``t_s``; a failed send is counted and logged, as :meth:`send`'s."""
        data = frame.tobytes()  # bytes, so each receiver gets its own copy, as from send
        try:
            if self._direct:
                self.bus.send_fd(m.frame_id, data, t_s)
            else:
                self.bus.send(self._frame(m.frame_id, data, t_s))
        except self._can.CanError as e:
            self.stats.tx_errors += 1
            self._log.warning("%s: send of %s failed: %s", self._who, m.name, e)

    def send_burst(self, parts, order, t_s: float) -> None:
        """Send a burst: ``parts`` are ``(message, frames)`` pairs, ``frames`` from
        :meth:`seal_rows` (a row a frame), and ``order`` the ``(part, row)`` of each frame in
        the order they go out, all stamped ``t_s``.  On a plain local bus it is one bus call
        (:meth:`ers7.contract.bus.LocalBus.send_fd_burst`); on any other each frame is sent as
        :meth:`send_sealed` sends it.  A burst the bus refuses is sent again frame by frame, so
        each failed frame is counted and logged as :meth:`send_sealed` counts it."""
        if self._direct:
            try:
                self.bus.send_fd_burst([(m.frame_id, frames) for m, frames in parts], order, t_s)
                return
            except self._can.CanError:
                pass  # the bus refused before any frame went out: count them one by one
        for p, r in order:
            m, frames = parts[p]
            self.send_sealed(m, frames[r], t_s)

    def receiver(self, takes_bursts: bool):
        """The bus's receive call for this node: on a plain local bus, with ``takes_bursts``
        (the node checks a burst's frames together) and the kernels on, ``recv_any``, which
        returns a burst whole; else ``recv``."""
        from ers7 import compiled  # noqa: PLC0415

        if takes_bursts and self._direct and compiled.ENABLED:
            self.bus.take_bursts()
            return self.bus.recv_any
        return self.bus.recv

    def heartbeat(self, m, state: int, validator, lagging: int, t_s: float) -> None:
        """Send heartbeat ``m``: sequence, ``state``, frames accepted and rejected by
        ``validator``, ``lagging`` (the node's own count of late or incomplete ticks) and send
        errors, each saturated at its signal's width."""
        self.send(m, (self.heartbeats, state, min(validator.accepted, _U32_MAX),
                      min(validator.rejected_total, _U16_MAX), min(lagging, _U16_MAX),
                      min(self.stats.tx_errors, _U16_MAX)), t_s)
        self.heartbeats += 1
