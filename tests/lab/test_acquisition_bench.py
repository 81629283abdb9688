"""ers7 bench acquisition and the trace under it: one 12-trial cell end to end, resumed, refused."""

from __future__ import annotations

import json

import pytest

from ers7.errors import ConfigError
from lab.bench.acquisition_trace import failure_kind, summarise, trace_acquisition
from lab.bench.acquisition import BASE_POLICY, bench_acquisition, cell_policies

ONE = {"capture_dist_mm": (140.0,)}


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("acq")
    return out, bench_acquisition(gaits=("kohl_stone_learned",), trials=12, robots=1, out=out, sweeps=ONE,
                                  grid={}, progress=False)


def test_a_cell_counts_every_trial_and_explains_every_failure(bench):
    out, summary = bench
    (cell,) = summary["cells"]
    assert cell["trials"] == 12 and cell["policy"] == dict(BASE_POLICY, capture_dist_mm=140.0)
    assert sum(cell["kinds"].values()) == 12 and sum(cell["outcomes"].values()) == 12
    assert cell["rate"] == round(cell["captures"] / 12, 3)
    assert cell["wilson95"][0] <= cell["rate"] <= cell["wilson95"][1]
    for name in ("summary.json", "sweeps.md", "sweeps.png", "cells.jsonl"):
        assert (out / name).stat().st_size > 0
    assert "| kohl_stone_learned | 140 |" in (out / "sweeps.md").read_text()


def test_a_second_run_reuses_the_finished_cells(bench):
    out, summary = bench
    again = bench_acquisition(gaits=("kohl_stone_learned",), trials=12, robots=1, out=out, sweeps=ONE, grid={},
                              progress=False)
    assert again["cells"] == summary["cells"]
    assert len((out / "cells.jsonl").read_text().splitlines()) == 1


def test_a_cut_last_line_is_run_again_not_a_crash(bench, tmp_path):
    out, summary = bench
    (tmp_path / "cells.jsonl").write_text((out / "cells.jsonl").read_text()[:-40])
    again = bench_acquisition(gaits=("kohl_stone_learned",), trials=12, robots=1, out=tmp_path, sweeps=ONE,
                              grid={}, progress=False)
    assert again["cells"][0]["captures"] == summary["cells"][0]["captures"]  # seeded: the same answer


def test_the_trace_joins_capture_starts_contacts_and_outcomes():
    pol = dict(BASE_POLICY, capture_dist_mm=140.0)
    a = trace_acquisition(pol, gait="kohl_stone_learned", trials=2, seed=7)
    assert [t["trial"] for t in a] == [0, 1]
    for t in a:
        if t["capture"] is not None:
            c = t["capture"]
            assert c["perceived_dist_mm"] < 140.0 and c["true_dist_mm"] > 0
            assert all(e["time_s"] >= c["time_s"] - 1e-9 for e in t["contacts_after_capture"])
        kind = failure_kind(t)
        assert (kind == "captured") == (t["outcome"] == "captured" and t["truth"] != "not_held"
                                        or t["truth"] == "held_but_missed")
    assert summarise(a)["trials"] == 2
    assert json.dumps(a) == json.dumps(trace_acquisition(pol, gait="kohl_stone_learned", trials=2, seed=7))


def test_cells_cover_every_sweep_value_once():
    cells = cell_policies({"capture_dist_mm": (110.0, 140.0), "slowdown_factor": (0.8, 1.0)}, {})
    keys = {tuple(sorted(p.items())) for _, p in cells}
    assert len(cells) == len(keys) == 3  # the base policy (110, 0.8) appears once


@pytest.mark.parametrize("kw,match", [
    ({"trials": 5}, "trials = 5: must be a positive multiple of 12"),
    ({"gaits": ("no_such_gait",)}, "gait 'no_such_gait' is not a shipped gait"),
    ({"robots": 0}, "robots = 0"),
])
def test_bad_arguments_are_refused_before_any_work(kw, match, tmp_path):
    args = dict(gaits=("kohl_stone_learned",), trials=12, robots=1, out=tmp_path, sweeps=ONE, grid={},
                progress=False)
    args.update(kw)
    with pytest.raises(ConfigError, match=match):
        bench_acquisition(**args)


@pytest.mark.parametrize("argv,message", [
    (["--only", "capture_dist_mm,speed"], "--only 'capture_dist_mm,speed': speed is not a policy parameter"),
    (["--gaits", "nope", "--no-grid"], "gait 'nope' is not a shipped gait"),
    (["--trials", "13"], "trials = 13: must be a positive multiple of 12"),
])
def test_the_command_refuses_bad_flags_with_exit_2(argv, message, tmp_path, capsys):
    from lab.cli import main

    assert main(["bench", "acquisition", "--out", str(tmp_path), *argv]) == 2
    assert message in capsys.readouterr().err
