"""Every scenario's controller declares what the lab wires: its perception (None when blind)
and its state path, with nothing attached to it after construction."""

from __future__ import annotations

import pytest

from ers7.contract.frame_ring import FrameRing
from lab.sim.assembly import make_controller
from lab.sim.scenario import load_scenario
from runtime.perception import Perception

from tests.conftest import ROOT

SCENARIOS = sorted(p.name for p in (ROOT / "scenarios").glob("*.toml"))


@pytest.mark.parametrize("name", SCENARIOS)
def test_a_controller_declares_its_perception_and_state_path(name):
    sc = load_scenario(ROOT / "scenarios" / name)
    sees = sc.world.camera
    with FrameRing.create(n_slots=4) as ring:
        c = make_controller(sc, ring=ring if sees else None)
        assert isinstance(c.state_path, str) and c.state_path
        assert isinstance(c.report_dict(), dict)
        if sees:
            assert isinstance(c.perception, Perception) and c.perception.ring is ring
            assert c.perception is c.percepts.perception
        else:
            assert c.perception is None
