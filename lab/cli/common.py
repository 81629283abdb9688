"""What every ``ers7`` command shares: argparse types that name the bad value, a parser whose error
is one line (exit 2), and how a report is printed."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ers7.contract.bus import DEFAULT_BUS_URL, VALID_FORMS
from ers7.files import atomic_write
from lab.sim.progress import report_lines

BUS_HELP = f"bus URL (default {DEFAULT_BUS_URL}); valid forms: {'; '.join(VALID_FORMS)}"


def count(text: str) -> int:
    """An argparse type: an integer >= 0 (a seed, a count); the error names the value."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def positive_count(text: str) -> int:
    """An argparse type: an integer >= 1."""
    v = count(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def seconds(text: str) -> float:
    """An argparse type: a finite number of seconds > 0 (``nan`` would wait for ever)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number of seconds > 0")
    return v


def emit(report: dict, as_json: bool, report_file: str | None = None) -> None:
    """The report: one JSON line (``--json``) or readable indented lines; and with ``--report
    FILE`` the JSON, indented, to FILE (atomically)."""
    if report_file is not None:
        atomic_write(Path(report_file), json.dumps(report, sort_keys=True, indent=2) + "\n")
    if as_json:
        print(json.dumps(report, sort_keys=True))
        return
    print("\n".join(report_lines(report)))


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (exit 2), like every other bad input: the usage is in --help."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
