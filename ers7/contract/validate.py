"""Validation of received frames: every frame is checked, bad ones are counted and dropped.

A frame is accepted only if it is a CAN FD data frame with a standard ID that the contract
knows, its payload has the contract's length, its end-to-end CRC is right, every decoded value
lies in its signal's [minimum, maximum], its message is one this node expects from a peer (a
node never accepts a frame whose contract sender is itself or a node it does not listen to), and
its end-to-end counter is one the receiver expects (:mod:`ers7.contract.e2e`: the next one, or
one after a genuine loss).  Rejections are counted per reason and logged at most once per reason
per second; they never raise.  A node that finds a good frame inconsistent with the protocol's
state (a peer's "done" before it ever ran) counts it through :meth:`FrameValidator.reject`.
A burst of frames from the in-process bus (:meth:`FrameValidator.check_burst`) is checked by the
same rules, together, and taken only when it is the plain case; otherwise frame by frame.

>>> from ers7.contract import default_codec, RUNTIME_NODE
>>> v = FrameValidator(default_codec(), RUNTIME_NODE)
>>> import can
>>> v.check(can.Message(arbitration_id=0x123, data=b"", is_fd=True, is_extended_id=False)) is None
True
>>> dict(v.rejected)
{'unknown_id': 1}
"""

from __future__ import annotations

import logging
import time
from binascii import crc_hqx
from collections import Counter

from ers7.contract import BODY_NODE, CAMERA_NODE, RUNTIME_NODE
from ers7.contract.e2e import E2E_REASONS, CounterCheck
from ers7.errors import SignalRangeError

#: Which senders each node listens to.
PEERS = {
    RUNTIME_NODE: (BODY_NODE, CAMERA_NODE),
    BODY_NODE: (RUNTIME_NODE,),
    CAMERA_NODE: (BODY_NODE,),
}

REJECT_REASONS = ("error_frame", "remote_frame", "extended_id", "not_fd", "unknown_id",
                  "bad_length", E2E_REASONS[0], "out_of_range", "unexpected_sender", *E2E_REASONS[1:],
                  "unexpected_state")

_log = logging.getLogger("ers7.link")


class FrameValidator:
    """Check received frames for one node; see the module docstring for the rules."""

    def __init__(self, codec, node: str, *, log_interval_s: float = 1.0, arrays=(), bursts=()) -> None:
        """``arrays``: frame IDs whose values :meth:`check` returns as a float array
        (:meth:`ers7.contract.codec.RowCodec.receive`: the same values, decoded in one call)
        rather than a tuple.  ``bursts``: frame IDs :meth:`check_burst` takes in a burst (the
        node's handler for them needs nothing of the frame but its values)."""
        if node not in PEERS:
            raise ValueError(f"unknown node {node!r}; valid: {', '.join(PEERS)}")
        self.codec = codec
        self.node = node
        self._accept = {m.frame_id for m in codec.messages
                        if any(s in PEERS[node] for s in m.senders)}
        self._by_id = {m.frame_id: m for m in codec.messages}
        # frame ID -> the function that decodes its data signals
        self._receivers = {m.frame_id: m.rows().receive if m.frame_id in arrays else m.receiver
                           for m in codec.messages}
        self._arrays = frozenset(arrays)
        # a burst message this node hears -> (its frames' shape after the rows, its RowCodec,
        # whether check returns its values as arrays)
        self._burst_rules = {fid: ((self._by_id[fid].length,), self._by_id[fid].rows(), fid in self._arrays)
                             for fid in bursts if fid in self._accept}
        self.counters = CounterCheck()
        self._last = self.counters.last  # the hot path reads the counter state directly
        unprotected = [m.name for m in codec.messages if not m.e2e]
        if unprotected:
            raise ValueError(f"messages without end-to-end counter and CRC: {', '.join(unprotected)}")
        self.rejected: Counter[str] = Counter()
        self.rejections = 0  # every rejection counted, ever: a cheap "has rejected changed?"
        self.accepted = 0
        self._log_interval_s = log_interval_s
        self._last_logged: dict[str, float] = {}

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def _reject(self, reason: str, msg, detail: str) -> None:
        self.rejected[reason] += 1
        self.rejections += 1
        # Rate-limiting a log line is the one place wall time is right: it is about the reader.
        now = time.monotonic()
        if now - self._last_logged.get(reason, -1e9) >= self._log_interval_s:
            self._last_logged[reason] = now
            _log.warning("%s dropped frame 0x%03X (%s): %s [%d so far]", self.node,
                         msg.arbitration_id, reason, detail, self.rejected[reason])

    def check(self, msg) -> tuple[int, tuple[float, ...]] | None:
        """``(frame_id, values in payload order)`` for a good frame, else ``None`` (counted)."""
        if msg.is_error_frame:
            self._reject("error_frame", msg, "CAN error frame")
            return None
        if msg.is_remote_frame:
            self._reject("remote_frame", msg, "remote frames are not part of the contract")
            return None
        if msg.is_extended_id:
            self._reject("extended_id", msg, "the contract uses 11-bit IDs only")
            return None
        if not msg.is_fd:
            self._reject("not_fd", msg, "classic CAN frame; the contract is CAN FD")
            return None
        fid = msg.arbitration_id
        m = self._by_id.get(fid)
        if m is None:
            self._reject("unknown_id", msg, "ID not in the bus contract")
            return None
        data = msg.data
        if len(data) != m.length:
            self._reject("bad_length", msg, f"message {m.name} (0x{fid:03X}): payload of {len(data)} "
                                            f"bytes, the contract says {m.length}")
            return None
        n = m.crc_at
        if crc_hqx(data[:n], m.crc_init) != data[n] | data[n + 1] << 8:
            self._reject("bad_crc", msg, f"message {m.name}: end-to-end CRC does not match its payload")
            return None
        try:
            values = self._receivers[fid](data)
        except SignalRangeError as e:
            self._reject("out_of_range", msg, str(e))
            return None
        if fid not in self._accept:
            self._reject("unexpected_sender", msg, f"{m.name} is not sent to {self.node} by its peers")
            return None
        counter = data[n - 2] | data[n - 1] << 8
        last = self._last.get(fid)
        if last is not None and counter == (last + 1) & 0xFFFF:
            self._last[fid] = counter
        else:
            reason = self.counters.accept(fid, counter)
            if reason is not None:
                self._reject(reason, msg, f"message {m.name}: end-to-end counter {counter}, "
                                          f"the last accepted was {last}")
                return None
        self.accepted += 1
        return fid, values

    def check_burst(self, burst):
        """A burst's frames (:class:`ers7.contract.bus.LocalBus.Burst`) checked together, one
        compiled call a message: a list with, for each of its parts, ``(frame_id, values a row,
        counter of its first row)`` if every frame would pass :meth:`check` as the plain case
        (a message of ``bursts`` this node hears, its length, its CRC, its values in range, and
        end-to-end counters following the last accepted one, frame after frame); else ``None``,
        and nothing is counted: then check each frame alone, which names what is wrong.  The
        values are what :meth:`check` returns for each frame (an array for ``arrays``, else a
        list).  Counts nothing: :meth:`burst_frames` accepts each frame as it is taken."""
        out = []
        seen = set()
        for fid, frames in burst.parts:
            rule = self._burst_rules.get(fid)
            last = self._last.get(fid)
            # a first frame (CounterCheck's rule) or a message twice in one burst: frame by frame
            if rule is None or last is None or fid in seen:
                return None
            shape, rows, as_arrays = rule
            if frames.shape[1:] != shape or frames.dtype.char != "B":
                return None
            values = rows.check_rows(frames, (last + 1) & 0xFFFF)
            if values is None:
                return None
            seen.add(fid)
            out.append((fid, list(values) if as_arrays else values.tolist(), last + 1))
        return out

    def burst_frames(self, burst):
        """A burst's frames as ``(frame_id, values)`` in the order sent, if :meth:`check_burst`
        passes it, else ``None`` (then take its frames one by one through :meth:`check`).  Each
        frame is accepted as it is drawn, as :meth:`check` would have accepted it then: its
        counter the next one (or, if the counters were forgotten since, a first frame, which is
        accepted too)."""
        parts = self.check_burst(burst)
        if parts is None:
            return None
        return self._accepted(burst.order, parts)

    def _accepted(self, order, parts):
        last = self._last
        for p, r in order:
            fid, values, first = parts[p]
            last[fid] = (first + r) & 0xFFFF
            self.accepted += 1
            yield fid, values[r]

    def reject(self, reason: str, msg, detail: str) -> None:
        """Count a frame that passed :meth:`check` but that the node found inconsistent with the
        protocol's state (``reason`` is ``unexpected_state``); it undoes its acceptance."""
        if reason not in REJECT_REASONS:
            raise ValueError(f"rejection reason {reason!r} is not valid; valid: {', '.join(REJECT_REASONS)}")
        self.accepted -= 1
        self._reject(reason, msg, detail)
