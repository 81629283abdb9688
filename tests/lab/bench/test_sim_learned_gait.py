"""The gait the simulated robot learned for itself (runtime/motion/gaits/sim_learned_pg.toml)."""

from __future__ import annotations

from lab.bench.landscape import evaluate
from runtime.motion import GAITS_DIR, GaitParams, load_gait


def test_the_self_learned_gait_walks_about_twice_as_fast_as_the_fig7_start_and_stays_up():
    learned = evaluate(load_gait(GAITS_DIR / "sim_learned_pg.toml"), seed=4, traversals=1)
    initial = evaluate(GaitParams.kohl_stone_initial(), seed=4, traversals=1)
    assert learned.falls == 0
    # recorded when it was learned: 282-290 mm/s against 135; a model change that undoes most
    # of that gain should be noticed
    assert learned.speed_mm_s > 1.8 * initial.speed_mm_s
    assert 250.0 < learned.speed_mm_s < 330.0
