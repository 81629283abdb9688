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


def test_a_scenario_names_the_robots_own_colour_table_and_the_robot_sees_with_it(tmp_path):
    """[vision] colour_table is the robot side's calibration: read, written back, checked, used."""
    import dataclasses

    import numpy as np

    from ers7.errors import ConfigError
    from lab.sim.kinds.acquire import seeing_percepts
    from lab.sim.scenario import load_scenario, scenario_from_tables
    from lab.paths import SCENARIOS_DIR
    from vision.colour_table import ColourTable, default_table

    shipped = default_table()
    blind = ColourTable(shipped.classes, shipped.display_rgb, np.zeros_like(shipped.table))  # sees nothing
    blind.save(tmp_path / "blind.ctab")
    sc = dataclasses.replace(load_scenario(SCENARIOS_DIR / "acquire.toml"), colour_table=str(tmp_path / "blind.ctab"))
    again = scenario_from_tables(sc.to_tables())
    assert again.colour_table == sc.colour_table and again.colour_table_path == tmp_path / "blind.ctab"

    class Ring:  # the percepts only keep the ring until frames come
        pass
    p = seeing_percepts(Ring(), 0, colour_table=sc.colour_table_path)
    assert not p.perception.recogniser.table.table.any()
    assert seeing_percepts(Ring(), 0).perception.recogniser.table.table.any()
    (tmp_path / "bad.ctab").write_bytes(b"nonsense")
    bad = tmp_path / "s.toml"  # relative to the scenario's own folder
    bad.write_text((SCENARIOS_DIR / "acquire.toml").read_text() + '\n[vision]\ncolour_table = "bad.ctab"\n')
    with pytest.raises(ConfigError, match="colour_table"):
        load_scenario(bad)
