"""The exception tree shared by every ers7 package.

``Ers7Error`` is the root; each kind of failure a caller may want to catch has its own class,
and the ones caused by bad input are also ``ValueError`` (timeouts also ``TimeoutError``).
"""

from __future__ import annotations


class Ers7Error(Exception):
    """Base of every error raised by ers7."""


class ConfigError(Ers7Error, ValueError):
    """A scenario, gait, policy or other configuration value is invalid; the message names it.

    The checks of :mod:`ers7.validation` also set ``key``, ``value`` and ``rule`` (what the value
    must be), so a caller that knows the file can name it (:func:`ers7.validation.located`);
    elsewhere they are None.
    """

    def __init__(self, message: str, *, key: str | None = None, value=None, rule: str | None = None) -> None:
        super().__init__(message)
        self.key, self.value, self.rule = key, value, rule


class BusUrlError(ConfigError):
    """A bus URL is not one of the valid forms."""


class CodecError(Ers7Error, ValueError):
    """A frame cannot be encoded or decoded against the bus contract."""


class UnknownFrameError(CodecError):
    """The frame ID is not in the bus contract."""


class FrameLengthError(CodecError):
    """The frame's payload length differs from the contract's."""


class SignalRangeError(CodecError):
    """A signal value lies outside the contract's [minimum, maximum]."""


class LinkError(Ers7Error):
    """The bus link failed (transport error, or the peer broke the protocol)."""


class LinkTimeout(LinkError, TimeoutError):
    """The peer stayed silent longer than the stated timeout."""
