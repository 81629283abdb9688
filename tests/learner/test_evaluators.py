"""Evaluators: trial seeds from (run seed, iteration, candidate, trial); inline, process pool and
Ray give identical results; finished evaluations are reused; back-end names are checked."""

from __future__ import annotations

import numpy as np
import pytest

from learner.errors import ConfigError, UnknownNameError
from learner.evaluate import BACKENDS, Evaluation, make_evaluator
from learner.optimiser import make_optimiser
from learner.tasks import TaskSpec, trial_seed

SPEC = TaskSpec("abstract", {"function": 4, "noise": 0.5})


def test_trial_seeds_are_deterministic_and_distinct():
    seeds = {trial_seed(7, i, c, j) for i in range(3) for c in range(15) for j in range(3)}
    assert len(seeds) == 3 * 15 * 3
    assert trial_seed(7, 2, 3, 1) == trial_seed(7, 2, 3, 1) != trial_seed(8, 2, 3, 1)
    with pytest.raises(ConfigError, match="candidate = -1"):
        trial_seed(7, 0, -1, 0)


def _learn(backend: str, robots: int) -> tuple[list[Evaluation], dict]:
    """Three policy-gradient iterations with 2 trials per policy on the chosen back end."""
    task = SPEC.build()
    opt = make_optimiser("policy_gradient", task.space, np.random.default_rng(3), {"t": 6})
    seen: list[Evaluation] = []
    with make_evaluator(backend, SPEC, trials=2, run_seed=11, robots=robots) as ev:
        for it in range(3):
            batch = opt.ask()
            evs = ev.evaluate(batch, it)
            seen += evs
            opt.tell(batch, [e.score for e in evs])
    return seen, opt.state()


@pytest.fixture(scope="module")
def inline_result():
    return _learn("inline", 1)


def test_process_pool_matches_inline(inline_result):
    assert _learn("process", 2) == inline_result


def test_ray_matches_inline(inline_result):
    pytest.importorskip("ray")
    assert _learn("ray", 2) == inline_result


def test_candidate_order_and_reuse_of_finished_evaluations():
    task = SPEC.build()
    pols = [task.space.to_dict(np.full(12, v)) for v in (0.1, -0.2, 0.3)]
    fake = Evaluation(5, 1, pols[1], (1,), (42.0,), 42.0)
    reported = []
    with make_evaluator("inline", SPEC, trials=1, run_seed=1) as ev:
        out = ev.evaluate(pols, 5, done={1: fake}, on_result=reported.append)
    assert [e.candidate for e in out] == [0, 1, 2]
    assert out[1] is fake and [e.candidate for e in reported] == [0, 2]
    # A "finished" evaluation of another policy is not reused.
    other = Evaluation(5, 2, pols[0], (1,), (42.0,), 42.0)
    with make_evaluator("inline", SPEC, trials=1, run_seed=1) as ev:
        assert ev.evaluate(pols, 5, done={2: other})[2].score != 42.0


def test_unknown_backend_and_bad_counts():
    assert set(BACKENDS) == {"inline", "process", "ray"}
    with pytest.raises(UnknownNameError, match="valid backends: inline, process, ray"):
        make_evaluator("cluster", SPEC)
    with pytest.raises(ConfigError, match="trials = 0"):
        make_evaluator("inline", SPEC, trials=0)


def test_close_is_idempotent():
    ev = make_evaluator("inline", SPEC)
    ev.close()
    ev.close()
    with pytest.raises(Exception, match="closed"):
        ev.evaluate([SPEC.build().space.to_dict(np.zeros(12))], 0)
