"""Validation of received frames: every frame is checked, bad ones are counted and dropped.

A frame is accepted only if it is a CAN FD data frame with a standard ID that the contract
knows, its payload has the contract's length, every decoded value lies in its signal's
[minimum, maximum], and its message is one this node expects from a peer (a node never accepts
a frame whose contract sender is itself or a node it does not listen to).  Rejections are
counted per reason and logged at most once per reason per second; they never raise.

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
from collections import Counter

from ers7.contract import BODY_NODE, CAMERA_NODE, RUNTIME_NODE
from ers7.errors import FrameLengthError, SignalRangeError, UnknownFrameError

#: Which senders each node listens to.
PEERS = {
    RUNTIME_NODE: (BODY_NODE, CAMERA_NODE),
    BODY_NODE: (RUNTIME_NODE,),
    CAMERA_NODE: (BODY_NODE,),
}

REJECT_REASONS = ("error_frame", "remote_frame", "extended_id", "not_fd", "unknown_id",
                  "bad_length", "out_of_range", "unexpected_sender")

_log = logging.getLogger("ers7.link")


class FrameValidator:
    """Check received frames for one node; see the module docstring for the rules."""

    def __init__(self, codec, node: str, *, log_interval_s: float = 1.0) -> None:
        if node not in PEERS:
            raise ValueError(f"unknown node {node!r}; valid: {', '.join(PEERS)}")
        self.codec = codec
        self.node = node
        self._accept = {m.frame_id for m in codec.messages
                        if any(s in PEERS[node] for s in m.senders)}
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self._log_interval_s = log_interval_s
        self._last_logged: dict[str, float] = {}

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def _reject(self, reason: str, msg, detail: str) -> None:
        self.rejected[reason] += 1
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
        try:
            values = self.codec.decode_values(fid, msg.data, check_ranges=True)
        except UnknownFrameError:
            self._reject("unknown_id", msg, "ID not in the bus contract")
            return None
        except FrameLengthError as e:
            self._reject("bad_length", msg, str(e))
            return None
        except SignalRangeError as e:
            self._reject("out_of_range", msg, str(e))
            return None
        if fid not in self._accept:
            self._reject("unexpected_sender", msg,
                         f"{self.codec.message(fid).name} is not sent to {self.node} by its peers")
            return None
        self.accepted += 1
        return fid, values
