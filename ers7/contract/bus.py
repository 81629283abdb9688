"""Bus URLs: ``virtual:NAME`` (python-can's in-process bus) and ``socketcan:IFACE``.

>>> parse_bus_url("virtual:ers7")
BusUrl(interface='virtual', channel='ers7')
>>> parse_bus_url("tcp:1.2.3.4")
Traceback (most recent call last):
...
ers7.errors.BusUrlError: bus URL 'tcp:1.2.3.4' is not valid; valid forms: virtual:NAME (in-process, the embedded default), socketcan:IFACE (Linux SocketCAN, e.g. socketcan:vcan0)
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ers7.errors import BusUrlError, LinkError

DEFAULT_BUS_URL = "virtual:ers7"
VALID_FORMS = ("virtual:NAME (in-process, the embedded default)",
               "socketcan:IFACE (Linux SocketCAN, e.g. socketcan:vcan0)")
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
    if sep and kind in ("virtual", "socketcan") and _NAME.match(channel):
        return BusUrl(kind, channel)
    raise BusUrlError(f"bus URL {url!r} is not valid; valid forms: {', '.join(VALID_FORMS)}")


def open_bus(url: str | BusUrl, *, receive_own_messages: bool = False):
    """Open a CAN FD python-can bus for a URL; the caller closes it (it is a context manager).

    Raises :class:`BusUrlError` for a bad URL and :class:`LinkError` when the interface cannot
    be opened (for example ``socketcan:vcan0`` on a kernel without CAN).
    """
    import can

    u = url if isinstance(url, BusUrl) else parse_bus_url(url)
    extra = {}
    if u.interface == "virtual":
        # keep the sender's timestamp (sim time) so recorded logs are deterministic
        extra["preserve_timestamps"] = True
    try:
        return can.Bus(interface=u.interface, channel=u.channel, fd=True,
                       receive_own_messages=receive_own_messages, **extra)
    except (OSError, can.CanError) as e:
        raise LinkError(f"cannot open bus {u}: {e}") from e
