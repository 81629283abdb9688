"""One node's end of the bus contract: send a message by its compiled layout, and the heartbeat.

The body node (``fieldsim.node``) and the runtime's link (``runtime.link``) speak the same
contract; what they share is here, written once: a send that never raises (a failed send is
counted in the owner's ``stats.tx_errors`` and logged) and seals every frame with its message's
end-to-end counter and CRC (:mod:`ers7.contract.e2e`), the heartbeat whose counters saturate at
their signal widths, and the joint-angle bounds, read from the compiled DBC rather than typed in.

>>> import numpy as np
>>> lo, hi = joint_bounds_rad("JointCommand")
>>> float(hi[0]), len(lo)
(2.3562, 15)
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
    """Per-joint [minimum, maximum] (rad) of ``message``'s 15 angle signals, from the DBC.

    ``message`` is ``"JointCommand"`` or ``"JointState"``; their first signal is the tick.
    The arrays are read-only (shared).
    """
    m = default_codec().message(message)
    lo = np.array(m.minimums[1:16], dtype=float)
    hi = np.array(m.maximums[1:16], dtype=float)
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

    def heartbeat(self, m, state: int, validator, lagging: int, t_s: float) -> None:
        """Send heartbeat ``m``: sequence, ``state``, frames accepted and rejected by
        ``validator``, ``lagging`` (the node's own count of late or incomplete ticks) and send
        errors, each saturated at its signal's width."""
        self.send(m, (self.heartbeats, state, min(validator.accepted, _U32_MAX),
                      min(validator.rejected_total, _U16_MAX), min(lagging, _U16_MAX),
                      min(self.stats.tx_errors, _U16_MAX)), t_s)
        self.heartbeats += 1
