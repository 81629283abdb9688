"""The one fit of the sensing errors (lab.experiments.sensing_fit): cells, resume, the choice."""

import json

import pytest

from ers7.errors import ConfigError
from lab.experiments import sensing_fit as sf


def test_choose_takes_the_grid_value_nearest_the_figure_and_the_gentler_on_a_tie():
    by = {0.0: {"rate": 0.75}, 1.0: {"rate": 0.5}, 2.0: {"rate": 0.25}, 3.0: {"rate": 0.125}}
    assert sf.choose(by, 0.375) == 1.0  # 0.125 from 0.375 at both 1 and 2: the smaller scale
    assert sf.choose(by, 0.3) == 2.0
    assert sf.choose(by, 0.90) == 0.0


def test_a_cell_refuses_a_bad_value_and_its_key_ignores_the_label():
    pol = sf.policy_items({"capture_dist_mm": 110.0})
    with pytest.raises(ConfigError, match="error_scale"):
        sf.Cell("x", "l1_a", pol, 1, error_scale=-1.0)
    with pytest.raises(ConfigError, match="capture_sensor"):
        sf.Cell("x", "l1_a", pol, 1, capture_sensor="nose")
    assert sf.Cell("a", "l1_a", pol, 1).key == sf.Cell("b", "l1_a", pol, 1).key
    assert sf.Cell("a", "l1_a", pol, 1).key != sf.Cell("a", "l1_a", pol, 2).key


def test_rates_pool_cells_by_label_with_wilson_intervals():
    cells = [{"cell": {"label": "g"}, "trials": 12, "captures": c, "captures_truth": c,
              "robot_time_s": 10.0, "wall_time_s": 1.0} for c in (3, 6)]
    r = sf.rates(cells)["g"]
    assert (r["trials"], r["captures"], r["rate"], r["per_seed"]) == (24, 9, 0.375, [3, 6])
    assert r["wilson95"][0] < 0.375 < r["wilson95"][1]


def test_finished_cells_are_read_back_not_run_again(tmp_path, monkeypatch):
    ran = []

    def fake(cell):
        ran.append(cell.key)
        return {"cell": {**sf.dataclasses.asdict(cell)}, "trials": cell.trials, "captures": cell.seed % 2,
                "captures_truth": 0, "outcomes": {}, "robot_time_s": 1.0, "wall_time_s": 0.1}

    monkeypatch.setattr(sf, "run_cell", fake)
    cells = sf.fit_cells(grid=(0.0, 1.0), trials=1, seeds=(1, 2))
    first = sf.run_cells(cells, tmp_path, robots=1, progress=False)
    assert len(ran) == 4 and len(list((tmp_path / "cells").glob("*.json"))) == 4
    again = sf.run_cells(cells, tmp_path, robots=1, progress=False)
    assert len(ran) == 4 and again == json.loads(json.dumps(first))
    sf.run_cells(cells, tmp_path, robots=1, progress=False, resume=False)
    assert len(ran) == 8


def test_a_real_cell_runs_the_whole_stack_and_is_deterministic(tmp_path):
    cell = sf.fit_cells(grid=(1.0,), trials=1, seeds=(3,))[0]
    a, b = sf.run_cell(cell), sf.run_cell(cell)
    assert a["trials"] == 1 and a["robot_time_s"] > 0
    assert {k: a[k] for k in ("captures", "outcomes", "robot_time_s")} == \
        {k: b[k] for k in ("captures", "outcomes", "robot_time_s")}


def test_a_prediction_holds_when_its_interval_meets_the_seeds_range(tmp_path, monkeypatch):
    assert sf.overlaps((0.1, 0.2), (0.14, 0.26)) and not sf.overlaps((0.3, 0.5), (0.14, 0.26))

    def fake(cell):  # l1_a captures 2 of 12, l1_b 11 of 12, l1_c 4 of 12
        k = {"l1_a": 2, "l1_b": 11, "l1_c": 4}[cell.gait]
        return {"cell": sf.dataclasses.asdict(cell), "trials": 12, "captures": k, "captures_truth": k,
                "outcomes": {}, "robot_time_s": 1.0, "wall_time_s": 0.1}

    monkeypatch.setattr(sf, "run_cell", fake)
    rec = sf.predict(tmp_path, 1.25, seeds=(1,), robots=1, progress=False)
    assert [rec["gaits"][g]["held"] for g in ("l1_a", "l1_b", "l1_c")] == [True, False, True]
    assert "| `l1_b` | 11 / 12 |" in sf.predict_table(rec)
    assert all(c["cell"]["error_scale"] == 1.25 for c in map(sf.json.loads, map(
        lambda p: p.read_text(), (tmp_path / "cells").glob("*.json"))))
