"""Shared fixtures: a unique virtual bus channel per test, and a check that tests close buses."""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_counter = itertools.count()


@pytest.fixture
def channel_name() -> str:
    """A virtual bus channel no other test uses (python-can virtual channels are process-wide)."""
    return f"t{os.getpid() % 1000}_{next(_counter)}"


@pytest.fixture(autouse=True)
def _no_leaked_virtual_buses():
    """Fail a test that leaves a python-can virtual bus open (every bus is a context manager)."""
    from can.interfaces import virtual

    before = {k: len(v) for k, v in virtual.channels.items()}
    yield
    leaked = {k: len(v) - before.get(k, 0) for k, v in virtual.channels.items()
              if len(v) > before.get(k, 0)}
    if leaked:
        pytest.fail(f"test leaked open virtual buses: {leaked}")
