"""Walk scenarios: the field and the gait engine in the loop over the bus, timed at two lines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7.errors import ConfigError
from lab.media.observers import media_observers
from lab.sim.run import run_scenario
from lab.sim.scenario import load_scenario
from fieldsim.drivers import TraversalDriver, TraversalTiming
from fieldsim.field_world import FieldWorld

from tests.conftest import ROOT

SHORT_WALK = """
[scenario]
name = "short-walk"
kind = "walk"
max_robot_time_s = 60.0
[world]
type = "field"
robot = {{ x_mm = -1500.0, y_mm = 0.0, heading_deg = 0.0 }}
[walk]
gait = "{gait}"
stand_s = 0.5
[timing]
start_line_x_mm = -1200.0
finish_line_x_mm = -600.0
traversals = 2
run_up_mm = 150.0
"""


def write(tmp_path, gait="kohl_stone_initial", text=SHORT_WALK):
    p = tmp_path / "walk.toml"
    p.write_text(text.format(gait=gait))
    return p


def test_walk_scenario_reports_landmark_timed_speed(tmp_path, channel_name):
    r = run_scenario(write(tmp_path), bus_url=f"virtual:{channel_name}", seed=1)
    assert r["finished"] and r["falls"] == 0
    assert r["traversal_outcomes"] == ["done", "done"]
    assert len(r["traversal_speeds_mm_s"]) == 2
    # a trot walks forward; the no-slip bound of this gait is 139 mm/s
    assert 60.0 < r["speed_mm_s"] < 139.0
    assert r["distance_mm"] > 2 * 600.0
    assert r["rejected_frames"] == 0 and r["missing_commands"] == 0


def test_same_seed_same_trajectory_and_bus_log(tmp_path, channel_name):
    logs, speeds = [], []
    for i in range(2):
        path = tmp_path / f"w{i}.log"
        r = run_scenario(write(tmp_path), bus_url=f"virtual:{channel_name}", seed=5, observers=media_observers(record=path))
        logs.append(path.read_bytes())
        speeds.append((r["traversal_speeds_mm_s"], r["distance_mm"], r["robot_time_s"]))
    assert logs[0] == logs[1] and speeds[0] == speeds[1]


def test_gait_override_from_the_command_line_changes_the_walk(tmp_path, channel_name):
    a = run_scenario(write(tmp_path), bus_url=f"virtual:{channel_name}", seed=2)
    b = run_scenario(write(tmp_path), bus_url=f"virtual:{channel_name}", seed=2,
                     gait=ROOT / "runtime" / "motion" / "gaits" / "kohl_stone_learned.toml")
    assert a["speed_mm_s"] != b["speed_mm_s"]


def test_bad_gait_is_refused_with_its_name(tmp_path):
    bad = tmp_path / "bad_gait.toml"
    bad.write_text("[gait]\nlocus_time_s = 0.7\n")
    with pytest.raises(ConfigError, match="missing"):
        run_scenario(write(tmp_path), gait=bad)
    with pytest.raises(ConfigError, match="does_not_exist"):
        load_scenario(write(tmp_path, gait="does_not_exist"))


def test_walk_needs_the_field_and_known_timing_keys(tmp_path):
    text = SHORT_WALK.replace('type = "field"\nrobot = {{ x_mm = -1500.0, y_mm = 0.0, heading_deg = 0.0 }}',
                              'type = "empty"')
    with pytest.raises(ConfigError, match="needs \\[world\\] type = \"field\""):
        load_scenario(write(tmp_path, text=text))
    with pytest.raises(ConfigError, match="\\[timing\\] finish_x = 3: unknown key"):
        load_scenario(write(tmp_path, text=SHORT_WALK + "finish_x = 3\n"))


class _FakeWorld:
    """A world whose robot moves at a set speed along x; enough to test the stopwatch."""

    def __init__(self, speed_mm_s):
        self.speed = speed_mm_s
        self.x = self.y = 0.0
        self.falls = 0
        self.fallen = False
        self.placed = []

    def place_robot(self, x, y, heading):
        self.x, self.y = x, y
        self.placed.append((x, y, heading))

    def move(self, dt):
        self.x += self.speed * dt

    def ground_truth(self):
        return {"robot": {"x_mm": self.x, "y_mm": self.y}, "falls": self.falls, "fallen": self.fallen}


def _walk_to_the_end(d, w, tick: int = 0) -> None:
    while not d.finished:
        w.move(0.008)
        d.after_tick(w, tick)
        tick += 1


def test_traversal_timing_interpolates_line_crossings_exactly():
    w = _FakeWorld(speed_mm_s=137.0)
    d = TraversalDriver(w, np.random.default_rng(0), TraversalTiming(start_line_x_mm=0.0, finish_line_x_mm=1000.0,
                        traversals=3, run_up_mm=55.0))
    _walk_to_the_end(d, w)
    rep = d.report()
    assert rep["traversal_speeds_mm_s"] == pytest.approx([137.0] * 3, abs=0.01)
    assert len(w.placed) == 3 and all(p[0] == -55.0 for p in w.placed)
    assert all(abs(math.degrees(p[2])) < 5 for p in w.placed)


def test_a_fall_fails_the_traversal_and_the_robot_is_carried_back_after_getting_up():
    w = _FakeWorld(speed_mm_s=200.0)
    d = TraversalDriver(w, np.random.default_rng(0), TraversalTiming(start_line_x_mm=0.0, finish_line_x_mm=1000.0,
                        traversals=1, run_up_mm=10.0))
    for tick in range(100):
        w.move(0.008)
        if tick == 50:
            w.falls, w.fallen = 1, True
        if tick == 80:
            w.fallen = False
        d.after_tick(w, tick)
    assert d.done[0].outcome == "fell" and len(w.placed) == 2
    while not d.finished:
        w.move(0.008)
        tick += 1
        d.after_tick(w, tick)
    assert [t.outcome for t in d.done] == ["fell", "done"]


def test_start_line_must_precede_the_finish():
    with pytest.raises(ConfigError, match="at least 500 mm"):
        TraversalDriver(FieldWorld(), np.random.default_rng(0), TraversalTiming(start_line_x_mm=0.0, finish_line_x_mm=100.0))


def test_more_than_six_traversals_are_all_timed_by_default():
    # max_attempts used to default to 6 whatever `traversals` was, so traversals = 50 ended at 6
    w = _FakeWorld(speed_mm_s=400.0)
    d = TraversalDriver(w, np.random.default_rng(0), TraversalTiming(start_line_x_mm=0.0, finish_line_x_mm=1000.0,
                        traversals=8, run_up_mm=10.0))
    _walk_to_the_end(d, w)
    assert [t.outcome for t in d.done] == ["done"] * 8 and d.max_attempts == 16


def test_max_attempts_below_traversals_is_refused_naming_both():
    with pytest.raises(ConfigError, match="max_attempts = 4 must be at least traversals = 5"):
        TraversalDriver(FieldWorld(), np.random.default_rng(0), TraversalTiming(start_line_x_mm=0.0, finish_line_x_mm=1000.0,
                        traversals=5, max_attempts=4))
