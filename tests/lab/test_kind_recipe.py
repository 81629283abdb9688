"""docs/scenarios.md's recipe "a new kind is one module", run as written: the module in the docs
registers a kind, and a scenario file of that kind runs through the whole stack."""

from __future__ import annotations

import dataclasses
import importlib.util
import re

import pytest

from ers7.errors import ConfigError
from lab.sim import kinds
from lab.sim.run import run_scenario
from lab.sim.scenario import load_scenario, scenario_from_tables

from tests.conftest import ROOT

SCENARIO = """[scenario]
kind = "walk-for"
max_robot_time_s = 20.0

[world]
type = "field"
robot = { x_mm = -1000.0, y_mm = 0.0, heading_deg = 0.0 }

[walk_for]
walk_s = 2.0
"""


def _recipe() -> str:
    text = (ROOT / "docs" / "scenarios.md").read_text()
    section = text.split("## A new kind is one module", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.fixture
def walk_for(tmp_path, monkeypatch):
    monkeypatch.setattr(kinds, "_REGISTRY", dict(kinds._REGISTRY))  # the registration ends with the test
    path = tmp_path / "walk_for_kind.py"
    path.write_text(_recipe())
    spec = importlib.util.spec_from_file_location("walk_for_kind", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_docs_kind_registers_and_runs_a_scenario_file_through_the_stack(walk_for, tmp_path, channel_name):
    assert kinds.get_kind("walk-for") is walk_for.KIND
    assert "walk-for" in kinds.kind_names()
    p = tmp_path / "walk-for.toml"
    p.write_text(SCENARIO)
    sc = load_scenario(p)
    r = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=1)
    assert r["kind"] == "walk-for" and r["finished"]
    assert 2.4 <= r["robot_time_s"] <= 2.7  # stand 0.5 s, walk 2 s: the driver ended it
    assert r["distance_mm"] > 150.0  # the Fig 7 initial gait walks ~130 mm/s
    shorter = run_scenario(dataclasses.replace(sc, settings=walk_for.WalkForSettings(walk_for.WalkFor(walk_s=1.0))),
                           bus_url=f"virtual:{channel_name}b", seed=1)
    assert shorter["distance_mm"] < r["distance_mm"]
    assert walk_for.KIND.headline(r) == f"walk-for: {r['distance_mm']} mm"
    assert scenario_from_tables(sc.to_tables(), p) == sc


def test_the_docs_kind_refuses_bad_values_like_every_kind(walk_for, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(SCENARIO.replace("walk_s = 2.0", "walk_s = -1.0"))
    with pytest.raises(ConfigError, match=r"bad.toml: \[walk_for\] walk_s = -1.0: must be a finite number in \(0"):
        load_scenario(p)
    p.write_text(SCENARIO.replace("walk_s = 2.0", "walk_z = 2.0"))
    with pytest.raises(ConfigError, match="walk_z"):
        load_scenario(p)
    with pytest.raises(ConfigError, match="already registered"):
        kinds.register_kind(type(walk_for.KIND)())


def test_an_unknown_kind_names_every_registered_one(walk_for, tmp_path):
    p = tmp_path / "x.toml"
    p.write_text(SCENARIO.replace('"walk-for"', '"walk-fast"'))
    with pytest.raises(ConfigError, match=r"kind = 'walk-fast': must be one of: posture, walk, acquire, gait-trial, "
                                          r"steer-walk, stable-gait, walk-for"):
        load_scenario(p)
