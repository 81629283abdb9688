"""Bus logs from one node's point of view: each frame marked Tx or Rx, the channel's name kept.

A recording hears the bus through a connection of its own, so python-can marks every frame it
writes as received.  :class:`NodeLogWriter` marks each frame from the recording node's point of
view instead: Tx for a message whose contract sender is that node, Rx for everything else (the
peers' frames, and frames the contract does not know).  ``ers7 run --record`` records as the
runtime, the onboard software, as a robot's own log would.

Channels: a ``.log`` (candump format) names its channel, and gets the bus's channel name
(``ers7`` for ``virtual:ers7``, ``vcan0``).  ``.asc`` and ``.blf`` number their channels; python-can
would take the digits out of the name (``ers7`` became channel 7).  They get channel 1 (0 in
python-can's numbering), and the name is in the meta file's ``bus``; :func:`read_log` puts it back.

>>> from ers7.contract import RUNTIME_NODE
>>> sender_is(RUNTIME_NODE)(0x020), sender_is(RUNTIME_NODE)(0x030), sender_is(RUNTIME_NODE)(0x555)
(True, False, False)
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path

from ers7.contract import default_codec
from ers7.contract.bus import parse_bus_url

NUMBERED_SUFFIXES = (".asc", ".blf")  # formats whose channels are numbers, not names


def sender_is(node: str) -> Callable[[int], bool]:
    """``f(frame_id)``: True if ``node`` is the contract sender of that message."""
    own = frozenset(m.frame_id for m in default_codec().messages if node in m.senders)
    return own.__contains__


class NodeLogWriter:
    """A python-can writer (``can.Logger``) that records each frame as ``node`` saw it.

    ``channel`` is the bus's channel name; a numbered format (``numbered``) gets channel 0
    instead (written as 1).  A context manager; ``stop()`` closes the file.
    """

    def __init__(self, writer, node: str, channel: str, *, numbered: bool) -> None:
        self.writer = writer
        self.node = node
        self._own = sender_is(node)
        self._channel = 0 if numbered else channel

    def __call__(self, msg) -> None:
        # the recording connection's own copy of the frame: changing it touches nobody else's
        msg.is_rx = not self._own(msg.arbitration_id)
        msg.channel = self._channel
        self.writer(msg)

    def stop(self) -> None:
        self.writer.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def open_node_writer(path: str | Path, bus_url: str, node: str) -> NodeLogWriter:
    """A :class:`NodeLogWriter` for ``path`` (python-can's writer by extension) on ``bus_url``."""
    import can

    p = Path(path)
    return NodeLogWriter(can.Logger(str(p)), node, parse_bus_url(bus_url).channel,
                         numbered=p.suffix in NUMBERED_SUFFIXES)


def read_log(path: str | Path) -> Iterator:
    """The frames of a recording, with the channel's name restored for ``.asc``/``.blf`` from
    ``PATH.meta.json``'s ``bus`` (when there is one)."""
    import can

    p = Path(path)
    name = None
    meta = Path(str(p) + ".meta.json")
    if p.suffix in NUMBERED_SUFFIXES and meta.exists():
        bus = json.loads(meta.read_text()).get("bus")
        name = parse_bus_url(bus).channel if bus else None
    with can.LogReader(str(p)) as reader:
        for msg in reader:
            if name is not None:
                msg.channel = name
            yield msg
