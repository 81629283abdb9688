"""Seed 004's objective (the stable-gait kind), the stable-gait learning task and its short
experiments: the weights, the normalisation, untimed traversals, the scenario's tables, the robot's
F against its own traversals, head motion reaching the robot, and ground truth beside."""

from __future__ import annotations

import pytest

import lab.cli
from ers7.errors import ConfigError
from lab.experiments.compare import load_comparison
from lab.experiments.compare.results import collect
from lab.experiments.tasks import StableGaitTask
from lab.paths import SCENARIOS_DIR
from lab.sim.kinds.stable_gait import G_M_S2, SEED004_WEIGHTS, StabilityObjective
from lab.sim.run import run_scenario
from lab.sim.scenario import load_scenario

from tests.conftest import ROOT

TRAVERSAL = {"time_s": 8.0, "course_mm": 1600.0, "accel_std_m_s2": 0.2 * G_M_S2, "m_d": 0.05, "m_theta": 0.01,
             "truth_speed_mm_s": 160.0}


def test_the_seed_weightings_and_the_sum_to_one_constraint():
    assert StabilityObjective.of("p1").weights == (0.4, 0.1, 0.4, 0.1)
    assert StabilityObjective.of("p2").weights == SEED004_WEIGHTS["p2"] == (0.3, 0.3, 0.2, 0.2)
    with pytest.raises(ConfigError, match="sum to 1.1"):
        StabilityObjective(0.4, 0.2, 0.4, 0.1)
    with pytest.raises(ConfigError, match="w_a"):
        StabilityObjective(0.5, -0.1, 0.5, 0.1)
    with pytest.raises(ConfigError, match="p3"):
        StabilityObjective.of("p3")
    with pytest.raises(ConfigError, match="need four"):
        StabilityObjective.of([0.5, 0.5])


def test_each_component_is_its_measure_over_its_whole_range():
    o = StabilityObjective.of("p2")
    m = o.components(TRAVERSAL, timeout_s=40.0)
    assert m == pytest.approx({"m_t": 0.2, "m_a": 0.1, "m_d": 0.05, "m_theta": 0.01})
    assert o.value(m) == pytest.approx(1 - (0.3 * 0.2 + 0.3 * 0.1 + 0.2 * 0.05 + 0.2 * 0.01))
    # the stopwatch's time: the course at the true speed (10 s)
    assert o.components(TRAVERSAL, 40.0, truth=True)["m_t"] == pytest.approx(0.25)
    # clipped to [0, 1]; a measure not taken is the worst
    worst = o.components({**TRAVERSAL, "time_s": 90.0, "m_d": None}, 40.0)
    assert worst["m_t"] == 1.0 and worst["m_d"] == 1.0


def test_an_untimed_traversal_scores_zero_in_the_mean():
    o = StabilityObjective.of("p1")
    one, comps = o.score([TRAVERSAL], 1, 40.0)
    three, comps3 = o.score([TRAVERSAL], 3, 40.0)
    assert three == pytest.approx(one / 3)
    assert comps3["m_t"] == pytest.approx((0.2 + 2.0) / 3)


def test_the_scenario_reads_its_objective_and_round_trips():
    sc = load_scenario(SCENARIOS_DIR / "stable-gait.toml")
    assert sc.kind == "stable-gait" and sc.settings.objective.weights == SEED004_WEIGHTS["p2"]
    assert not sc.settings.gait_trial.config.head_motion.moves
    tables = sc.kind_spec.to_tables(sc.settings)
    assert tables["objective"]["w_t"] == 0.3 and "head_tilt_limit_deg" not in tables["gait_trial"]


def test_a_bad_objective_table_names_the_file_and_value(tmp_path):
    text = (SCENARIOS_DIR / "stable-gait.toml").read_text(encoding="utf-8").replace("w_t = 0.3", "w_t = 0.5")
    p = tmp_path / "sg.toml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=r"sg\.toml.*objective.*sum to 1\.2"):
        load_scenario(p)


def test_the_robot_scores_f_from_its_own_traversals_with_the_stopwatch_beside():
    sc = load_scenario(SCENARIOS_DIR / "stable-gait.toml")
    r = run_scenario(sc, bus_url="local:sgtest1", seed=3)
    rs = r["results"]
    assert len(rs) == 3
    assert r["objective"] == pytest.approx(sum(x["objective"] for x in rs) / 3)
    assert 0.5 < r["objective"] < 1.0 and 0.5 < r["objective_truth"] < 1.0
    for x in rs:
        assert x["components"]["m_t"] == pytest.approx(x["time_s"] / 40.0)
    # same accelerometer and image: only the time differs from ground truth's
    assert r["components_truth"]["m_a"] == r["components"]["m_a"]
    assert "F = " in sc.kind_spec.headline(r)


def test_the_task_learns_head_motion_only_in_the_15_d_space_and_it_reaches_the_robot():
    steady, head = StableGaitTask(traversals=1), StableGaitTask(head=True, traversals=1, weights="p1")
    assert steady.space.name == "stable_gait11" and head.space.name == "stable_gait15"
    assert steady.space.dim == 11 and head.space.dim == 15
    pol = head.space.to_dict(head.space.initial)
    assert steady.gait(pol).skew_multiplier == 0.35  # held: seed 004's space has none
    moved = head.report(pol, 5)
    still = head.report({**pol, "head_tilt_limit_deg": 0.0, "head_pan_limit_deg": 0.0}, 5)
    # sweeping the head moves the beacon about the image: the robot's own M_d grows
    assert moved["components"]["m_d"] > 1.5 * still["components"]["m_d"]
    with pytest.raises(ConfigError, match="weights"):
        StableGaitTask(weights=[0.5, 0.5, 0.5, 0.5])
    with pytest.raises(ConfigError, match="skew_multiplier"):
        StableGaitTask(skew_multiplier=9.0)


@pytest.mark.parametrize("name", ["stable-gait-p1", "stable-gait-p2", "stable-gait-head-p1", "stable-gait-head-p2"])
def test_the_full_experiments_are_the_seeds(name):
    comp = load_comparison(ROOT / "experiments" / f"{name}.toml")
    (m,) = comp.methods
    head = "head" in name
    assert comp.task["name"] == "stable-gait" and comp.task["head"] is head
    assert comp.task["weights"] == name[-2:] and comp.task["traversals"] == 3
    assert (m.optimiser["name"], m.optimiser["t"], m.optimiser["eta"]) == ("policy_gradient", 19 if head else 15, 2.0)
    # the slow hand-set start: Fig 7's initial gait (the space's own initial values)
    ini = comp.initial_policy()
    assert ini["locus_length_mm"] == 48.93 and ini["locus_time_s"] == 0.704


def test_the_short_head_variant_learns_the_head_parameters_too(tmp_path):
    run = tmp_path / "sghs"
    assert lab.cli.main(["learn", str(ROOT / "experiments" / "stable-gait-head-short.toml"), "--run-dir", str(run)]) == 0
    res = collect(run)
    (r,) = res["methods"]["policy_gradient"]["runs"]
    assert set(r["final"]["policy"]) >= {"head_tilt_limit_deg", "head_pan_increment_deg"}
    assert 0.5 < r["final"]["mean"] < 1.0 and "stability" in r["final"]


def test_the_short_variant_runs_and_reports_f_beside_ground_truth(tmp_path):
    run = tmp_path / "sgs"
    assert lab.cli.main(["learn", str(ROOT / "experiments" / "stable-gait-short.toml"), "--run-dir", str(run)]) == 0
    res = collect(run)
    (r,) = res["methods"]["policy_gradient"]["runs"]
    assert [c["evaluations"] for c in r["checkpoints"]] == [4, 8]
    for s in (res["initial"], *r["checkpoints"]):
        assert s["n"] == 2 and 0.5 < s["mean"] < 1.0
        assert abs(s["truth"]["mean"] - s["mean"]) < 0.05  # F with the stopwatch's time
        st = s["stability"]  # seed 004's components, and the speeds by both clocks
        assert set(st["components"]) == {"m_t", "m_a", "m_d", "m_theta"}
        assert 0.0 < st["components"]["m_t"]["mean"] < 1.0 and 50.0 < st["speed_stopwatch_mm_s"]["mean"] < 400.0
    tc = r["training_components"]
    assert tc["iteration"] == [0.0, 1.0] and all(0.0 < v < 1.0 for v in tc["m_a"])
    assert lab.cli.main(["report", str(run)]) == 0
    text = (run / "report" / "summary.md").read_text(encoding="utf-8")
    assert "## Seed 004 Table 1" in text and "| seed 004, p2 |" in text
    assert (run / "report" / "stability.png").stat().st_size > 10_000
    # seed 004's Tables 1 and 2 across runs (here the one), and a run given as the wrong arm refused
    from lab.experiments import stable_tables

    assert stable_tables.main(["--p2", str(run), "--out", str(tmp_path / "t")]) == 0
    tables = (tmp_path / "t" / "tables.md").read_text(encoding="utf-8")
    assert "| ours, p2 |" in tables and "| stable, p2 | 259 |" in tables
    assert stable_tables.main(["--p1", str(run), "--out", str(tmp_path / "t")]) == 2
    # the learned legs export as a gait file --gait takes, the skew the task held
    from learner.folder import RunFolder
    from runtime.motion import load_gait

    out = tmp_path / "stable.toml"
    assert lab.cli.main(["learn", "export", str(run / "runs" / "policy_gradient-0"), "--gait", str(out)]) == 0
    g, (pol, _) = load_gait(out), RunFolder.open(run / "runs" / "policy_gradient-0").policy("incumbent")
    assert g.skew_multiplier == 0.35 and g.locus_length_mm == pytest.approx(pol["locus_length_mm"])
    assert "stable_gait11" in out.read_text(encoding="utf-8")


def test_the_fast_start_variant_starts_from_the_fast_gait_with_its_own_skew():
    from runtime.motion import GAITS_DIR, load_gait

    fast, base = (load_comparison(ROOT / "experiments" / f"{n}.toml") for n in ("stable-gait-p2-from-fast", "stable-gait-p2"))
    g = load_gait(GAITS_DIR / "gait_trial_pg.toml")
    ini = fast.initial_policy()
    assert ini["locus_length_mm"] == g.locus_length_mm and ini["locus_time_s"] == g.locus_time_s
    assert "locus_skew_multiplier" not in ini and fast.task["skew_multiplier"] == g.skew_multiplier
    assert fast.methods == base.methods and fast.budget_evaluations == base.budget_evaluations
    assert {k: v for k, v in fast.task.items() if k != "skew_multiplier"} == base.task
