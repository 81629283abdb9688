"""Killing a run mid-way, for the resume tests: start a command, SIGKILL it once a file it writes
has so many lines."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

from tests.conftest import ROOT


def lines(path: Path) -> int:
    """Complete lines in ``path`` (0 before it exists)."""
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def run_until(cmd: list[str], path: Path, count: int, poll_s: float = 0.05) -> None:
    """Start ``cmd`` and SIGKILL it once ``path`` has ``count`` lines (it must not finish first)."""
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while lines(path) < count:
            assert proc.poll() is None, f"finished before the kill: {proc.stderr.read().decode()}"
            assert time.monotonic() < deadline, "no progress"
            time.sleep(poll_s)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
