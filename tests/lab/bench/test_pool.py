"""``ers7 bench pool``: every back end returns the inline robot's scores; bad arguments are refused."""

from __future__ import annotations

import pytest

from ers7.errors import ConfigError
from lab.bench.pool import batch, bench_pool


def test_a_pool_of_robots_scores_exactly_as_one_robot():
    r = bench_pool(evaluations=2, trials=1, robots=2, ray="no")
    inline, process = r["runs"]
    assert (inline["backend"], process["backend"]) == ("inline", "process")
    assert len(inline["scores"]) == 4 and process["same_scores_as_inline"]
    assert inline["efficiency"] == 1.0 and process["efficiency"] > 0


def test_the_batch_moves_capture_dist_around_the_seed_000_initial_policy():
    assert [p["capture_dist_mm"] for p in batch(4)] == [100.0, 105.0, 110.0, 115.0]


@pytest.mark.parametrize("kw,match", [({"robots": 1}, "robots = 1"), ({"evaluations": 0}, "evaluations = 0"),
                                      ({"trials": True}, "trials = True"), ({"ray": "maybe"}, "ray = 'maybe'")])
def test_bad_pool_arguments_are_refused_by_name(kw, match):
    with pytest.raises(ConfigError, match=match):
        bench_pool(**kw)
