"""Trend tests of the locomotion landscape (issue 3 item 5), on short landmark-timed traversals.

Short lines (600 mm apart) and one to three traversals keep this suite fast; the benchmark
(``lab.bench.landscape.bench_landscape``) measures the same things with 1.5 m and more seeds.
"""

from __future__ import annotations

import numpy as np
import pytest

from lab.bench.landscape import evaluate, random_gaits, sweep, traverse
from runtime.motion.gait import GaitParams

SHORT = {"spacing_mm": 600.0}
INITIAL = GaitParams.kohl_stone_initial()
LEARNED = GaitParams.kohl_stone_learned()


@pytest.fixture(scope="module")
def initial_speed_mm_s() -> float:
    return evaluate(INITIAL, seed=1, traversals=3, **SHORT).speed_mm_s


def test_fig7_initial_gait_walks_at_a_plausible_speed(initial_speed_mm_s):
    assert 130.0 <= initial_speed_mm_s <= 250.0


def test_fig7_learned_gait_is_at_least_15_percent_faster(initial_speed_mm_s):
    learned = evaluate(LEARNED, seed=1, traversals=3, **SHORT)
    assert learned.falls == 0
    assert learned.speed_mm_s >= 1.15 * initial_speed_mm_s


def test_traversals_are_deterministic_given_the_seed_and_vary_between_seeds():
    a = traverse(INITIAL, seed=5, **SHORT)
    assert traverse(INITIAL, seed=5, **SHORT) == a
    speeds = [traverse(INITIAL, seed=s, **SHORT).speed_mm_s for s in range(4)]
    assert np.std(speeds) > 0.0
    assert np.std(speeds) / np.mean(speeds) < 0.05   # a few per cent at most


def _interior(s: dict) -> bool:
    sp = s["speed_mm_s"]
    best = max(sp[1:-1])
    return best > sp[0] and best > sp[-1]


def test_ground_fraction_has_an_interior_optimum():
    s = sweep(INITIAL, "ground_fraction", (0.15, 0.4, 0.85), seed=2, **SHORT)
    assert _interior(s), s


def test_locus_length_has_an_interior_optimum():
    # the loaded servos cannot sweep a long stroke's far-out stance feet at the speed it asks
    s = sweep(INITIAL, "locus_length_mm", (10.0, 80.0, 120.0), seed=2, **SHORT)
    assert _interior(s), s


def test_random_gaits_from_the_policy_bounds_mostly_walk_badly_or_fall(initial_speed_mm_s):
    gaits = random_gaits(10, np.random.default_rng(3))
    bad = 0
    for i, g in enumerate(gaits):
        t = traverse(g, seed=100 + i, **SHORT)
        bad += t.falls > 0 or t.speed_mm_s < 0.5 * initial_speed_mm_s
    assert bad >= 6
