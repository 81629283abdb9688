"""Argparse types that name the bad value, shared by every command line (``ers7``, ``python -m
learner``): counts and seeds, robots, seconds and finite numbers.  Each raises
``argparse.ArgumentTypeError``, which the parsers print as one line and exit 2 on.

>>> count("7"), robots("2"), seconds("0.5"), finite_nonnegative("0")
(7, 2, 0.5, 0.0)
"""

from __future__ import annotations

import argparse
import math

#: the largest count or seed a flag takes: a 64-bit signed integer (numpy, C and the bus all stop there)
MAX_COUNT = 2**63 - 1
#: the most simulated robots (processes) a flag asks for: far past any host's cores, short of the
#: limits a huge number meets first (a C int in multiprocessing, the file descriptors of a pool)
MAX_ROBOTS = 256


def count(text: str) -> int:
    """An integer 0 … 2**63 − 1 (a seed, a count)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    if v > MAX_COUNT:
        raise argparse.ArgumentTypeError(f"{text!r} is too large (at most 2**63 - 1)")
    return v


def positive_count(text: str) -> int:
    """An integer 1 … 2**63 − 1."""
    v = count(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def robots(text: str) -> int:
    """How many simulated robots (processes), 1 … :data:`MAX_ROBOTS`."""
    v = positive_count(text)
    if v > MAX_ROBOTS:
        raise argparse.ArgumentTypeError(f"{text!r}: at most {MAX_ROBOTS} robots")
    return v


def _finite(text: str, what: str, positive: bool) -> float:
    """A finite number, > 0 (``positive``) or >= 0; ``what`` names it in the message."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a {what}") from None
    if not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite {what} {'>' if positive else '>='} 0")
    return v


def seconds(text: str) -> float:
    """A finite number of seconds > 0 (``nan`` would wait for ever)."""
    return _finite(text, "number of seconds", positive=True)


def finite_nonnegative(text: str) -> float:
    """A finite number >= 0 (a noise level, a scale)."""
    return _finite(text, "number", positive=False)
