"""Shared fixtures: a unique virtual bus channel per test, and a check that tests close buses."""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import pytest

from ers7 import compiled

ROOT = Path(__file__).resolve().parents[1]

# ERS7_COMPILED=0 (the vcan VM): the kernel tests are not collected, rather than skipped at
# collection -- a module-level skip counts as a skipped test even under ``-m vcan``, and the
# vcan suite fails the build on any skip (scripts/vcan_suite.sh)
collect_ignore = [] if compiled.ENABLED else ["fieldsim/test_body_kernel.py",
                                              "runtime/motion/test_leg_ik_kernel.py",
                                              "runtime/test_particles_kernel.py"]
_counter = itertools.count()


@pytest.fixture
def channel_name() -> str:
    """A virtual bus channel no other test uses (python-can virtual channels are process-wide)."""
    return f"t{os.getpid() % 1000}_{next(_counter)}"


@pytest.fixture(autouse=True)
def _no_leaked_in_process_buses():
    """Fail a test that leaves a python-can virtual or a local bus open (every bus is a context
    manager)."""
    from can.interfaces import virtual

    from ers7.contract import bus as bus_mod

    registries = {"virtual": virtual.channels, "local": bus_mod.local_channels}
    before = {kind: {k: len(v) for k, v in reg.items()} for kind, reg in registries.items()}
    yield
    leaked = {f"{kind}:{k}": len(v) - before[kind].get(k, 0)
              for kind, reg in registries.items() for k, v in reg.items() if len(v) > before[kind].get(k, 0)}
    if leaked:
        pytest.fail(f"test leaked open in-process buses: {leaked}")


@pytest.fixture(scope="session")
def ideal_colour_table(tmp_path_factory) -> str:
    """A colour table calibrated on the ideal robot (error_scale 0), as the shipped one is on the
    fitted world: for tests whose claim is about something other than sensing (a gait's turn, a
    reward's plumbing), run on the ideal robot with the table made for it."""
    from lab.sim.camera_frames import render_labelled_frames
    from vision.calibrate import build_table

    path = tmp_path_factory.mktemp("tables") / "ideal.ctab"
    build_table(render_labelled_frames(600, unit=0, error_scale=0.0, seed=1)).save(path)
    return str(path)


def ideal_robot(scenario, colour_table: str):
    """``scenario`` on the ideal robot (error_scale 0) seeing with ``colour_table``."""
    import dataclasses

    return dataclasses.replace(scenario, colour_table=colour_table,
                               world=dataclasses.replace(scenario.world, error_scale=0.0))
