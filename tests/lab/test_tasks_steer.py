"""The steerable L1 gait task (issue 11 item 2): speed in mm/s from an off-axis start, steered by
the robot's own walk requests; a gait that cannot turn scores low.  And the ball turning check."""

from __future__ import annotations

import pytest

from ers7.errors import ConfigError
from lab.sim.run import run_scenario
from lab.sim.scenario import load_scenario
from lab.experiments.tasks import GaitSpeedTask
from learner.tasks import TaskSpec

from tests.conftest import ROOT, ideal_robot

SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="module")
def task():
    t = TaskSpec("gait-speed", {"traversals": 2}).build()
    yield t
    t.close()


def test_steering_is_the_default_and_scores_the_fig7_gait_in_mm_s_repeatably(task):
    assert task.steer
    p = task.space.to_dict(task.space.initial)
    r = task.report(p, 3)
    assert r["kind"] == "steer-walk" and r["traversal_outcomes"] == ["done", "done"]
    # put down 45 deg off, left and right in turn; it turns back within the course
    assert sorted(abs(t["offset_deg"]) for t in r["traversals_detail"]) == [45.0, 45.0]
    assert {t["offset_deg"] > 0 for t in r["traversals_detail"]} == {True, False}
    assert all(t["turned_s"] is not None and t["turned_s"] < 8.0 for t in r["traversals_detail"])
    a = task(p, 3)
    assert a == task(p, 3) and 100.0 < a < 140.0   # a little under its 135 mm/s straight speed


@pytest.mark.parametrize("name", ["l1_a", "l1_b", "l1_c"])
def test_the_shipped_l1_gaits_beat_the_fig7_initial_gait_by_15_percent_steered(task, name):
    from lab.experiments.tasks import gait_policy
    from runtime.motion import GAITS_DIR, load_gait

    initial = task(task.space.to_dict(task.space.initial), 11)
    l1 = task(gait_policy(load_gait(GAITS_DIR / f"{name}.toml")), 11)
    assert l1 >= 1.15 * initial


def test_a_gait_that_cannot_turn_scores_zero_steered_but_not_straight(task):
    p = dict(task.space.to_dict(task.space.initial), locus_skew_multiplier=0.0)
    assert task(p, 3) == 0.0
    straight = GaitSpeedTask(steer=False)
    try:
        assert straight(p, 3) > 120.0   # the pure-speed task cannot tell
    finally:
        straight.close()
    wrong_way = dict(p, locus_skew_multiplier=-1.4)   # Fig 7's 0.35 - ε: turns away from the target
    assert task(wrong_way, 3) == 0.0


@pytest.mark.parametrize("kw, needle", [
    ({"steer": "yes"}, "task.steer = 'yes'"),
    ({"traversals": 0}, "task.traversals = 0"),
    ({"heading_offset_deg": 120.0}, "heading_offset_deg = 120.0"),
    ({"gate_half_width_mm": -1.0}, "gate_half_width_mm = -1.0"),
    ({"target": ""}, "target = ''"),
])
def test_bad_options_are_refused_naming_the_value(kw, needle):
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        GaitSpeedTask(**kw)


def test_steer_walk_scenarios_validate_their_tables(tmp_path):
    text = (SCENARIOS / "steer.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[steer_timing]", "[approach]\nreach_mm = 200.0\n\n[steer_timing]"))
    with pytest.raises(ConfigError, match="exactly one of"):
        load_scenario(bad)
    bad.write_text(text.replace("stand_s = 0.5", "stand_s = 0.5\nwobble = 1"))
    with pytest.raises(ConfigError, match="\\[steer\\] wobble = 1: unknown key"):
        load_scenario(bad)
    bad.write_text(text.replace("camera = true", "camera = false"))
    with pytest.raises(ConfigError, match="camera = true"):
        load_scenario(bad)


@pytest.mark.parametrize("gait, facing", [("kohl_stone_initial", True), ("kohl_stone_learned", True),
                                          ("sim_learned_pg", False), ("l1_a", True), ("l1_b", True),
                                          ("l1_c", True)])
def test_turning_check_walks_at_a_ball_45_deg_off_axis(gait, facing, ideal_colour_table):
    # the gait's turn, on the ideal robot: on the fitted world unit 1's bearing bias (about -3 deg)
    # and its worse vision bring kohl_stone_initial in at 32 deg, past facing_deg, after 15.5 s
    sc = ideal_robot(load_scenario(SCENARIOS / "steer-ball.toml"), ideal_colour_table)
    r = run_scenario(sc, bus_url=f"local:ball{gait[-7:]}", seed=1, gait=gait)
    assert r["start_bearing_deg"] == pytest.approx(45.0, abs=0.1)
    assert r["arrived_facing"] is facing
    if facing:
        assert r["heading_change_deg"] > 30.0 and r["reached_s"] < 12.0
