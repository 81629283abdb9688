"""One way of checking configuration values: a number, finite, inside its bounds, named in the error.

Every value object checks itself on construction with :func:`check_number` (one value) or
:func:`check_fields` (several fields of a dataclass with the same bounds).  A bad value raises
:class:`~ers7.errors.ConfigError` (also a ``ValueError``) naming ``Owner.field = value`` and the
bound it broke; ``bool`` is refused where a number is asked for (``True`` is not 1 s).

>>> check_number("BallFilterParams", "lost_after_s", 2.0, lo=0.0, lo_open=True)
2.0
>>> check_number("BallFilterParams", "lost_after_s", float("nan"), lo=0.0, lo_open=True)
Traceback (most recent call last):
...
ers7.errors.ConfigError: BallFilterParams.lost_after_s = nan: must be a finite number > 0
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from ers7.errors import ConfigError

__all__ = ["check_number", "check_fields", "check_integer"]


def _bounds_text(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    has_lo, has_hi = lo > -math.inf, hi < math.inf
    if has_lo and has_hi:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if has_lo:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if has_hi:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return ""


def check_number(owner: str, name: str, value, *, lo: float = -math.inf, hi: float = math.inf,
                 lo_open: bool = False, hi_open: bool = False) -> float:
    """``value`` as a float if it is a finite real number within the bounds; raises ``ConfigError``."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    if ok:
        v = float(value)
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        bounds = _bounds_text(lo, hi, lo_open, hi_open)
        raise ConfigError(f"{owner}.{name} = {value!r}: must be a finite number{' ' + bounds if bounds else ''}")
    return float(value)


def check_integer(owner: str, name: str, value, *, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` if it is an ``int`` (not a ``bool``) within ``[lo, hi]``; raises ``ConfigError``."""
    ok = isinstance(value, int) and not isinstance(value, bool)
    if ok and lo is not None:
        ok = value >= lo
    if ok and hi is not None:
        ok = value <= hi
    if not ok:
        bounds = " ".join(b for b in (f">= {lo}" if lo is not None else "", f"<= {hi}" if hi is not None else "") if b)
        raise ConfigError(f"{owner}.{name} = {value!r}: must be an integer{' ' + bounds if bounds else ''}")
    return value


def check_fields(obj, names: Iterable[str], **bounds) -> None:
    """:func:`check_number` on each named attribute of ``obj``, owner ``type(obj).__name__``.

    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Hold:
    ...     force_n: float = 0.3
    ...     def __post_init__(self):
    ...         check_fields(self, ("force_n",), lo=0.0, lo_open=True)
    >>> Hold(force_n=-1.0)
    Traceback (most recent call last):
    ...
    ers7.errors.ConfigError: Hold.force_n = -1.0: must be a finite number > 0
    """
    owner = type(obj).__name__
    for name in names:
        check_number(owner, name, getattr(obj, name), **bounds)
