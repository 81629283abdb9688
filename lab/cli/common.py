"""What every ``ers7`` command shares: argparse types that name the bad value, a parser whose error
is one line (exit 2), and how a report is printed."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

# the argparse types live in ers7.validation (the learner's command line shares them); re-exported
from ers7.validation import MAX_COUNT, MAX_ROBOTS, count, finite_nonnegative, positive_count, robots, seconds
from ers7.contract.bus import DEFAULT_BUS_URL, VALID_FORMS
from ers7.files import atomic_write
from lab.sim.progress import report_lines

__all__ = ["MAX_COUNT", "MAX_ROBOTS", "count", "finite_nonnegative", "positive_count", "robots", "seconds",
           "BUS_HELP", "Parser", "emit"]

BUS_HELP = f"bus URL (default {DEFAULT_BUS_URL}); valid forms: {'; '.join(VALID_FORMS)}"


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
