"""Contract tests run on every registered optimiser (peers skip when their extra is missing)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from learner.errors import ScoreError, UnknownNameError
from learner.optimiser import OPTIMISERS, OURS, PEERS, make_optimiser, restore_optimiser

_NEEDS = {"cma": "cma", "ngopt": "nevergrad", "tbpsa": "nevergrad"}


@pytest.fixture(params=list(OURS) + list(PEERS))
def name(request):
    if request.param in _NEEDS:
        pytest.importorskip(_NEEDS[request.param])
    return request.param


def _run(opt, score, evaluations):
    while opt.evaluations < evaluations:
        batch = opt.ask()
        opt.tell(batch, [score(p) for p in batch])
    return opt


def test_registry_covers_ours_and_peers():
    assert set(OPTIMISERS) == set(OURS) | set(PEERS)
    with pytest.raises(UnknownNameError, match="amoeba, cma, genetic, hill_climbing, ngopt, policy_gradient, tbpsa"):
        make_optimiser("simulated_annealing", None, np.random.default_rng(0))


def test_ask_is_in_bounds_and_repeatable_until_told(name, small_space):
    opt = make_optimiser(name, small_space, np.random.default_rng(3))
    first = opt.ask()
    assert first == opt.ask()
    assert all(small_space.contains(small_space.to_vector(p)) for p in first)


def test_tell_refuses_nan_wrong_length_and_foreign_policies(name, small_space):
    opt = make_optimiser(name, small_space, np.random.default_rng(3))
    batch = opt.ask()
    with pytest.raises(ScoreError, match="not finite"):
        opt.tell(batch, [math.nan] * len(batch))
    with pytest.raises(ScoreError, match="batch of"):
        opt.tell(batch, [0.0] * (len(batch) + 1))
    foreign = [dict(p, a_mm=p["a_mm"] + 1e-9) for p in batch]
    with pytest.raises(ScoreError, match="differ from the asked batch"):
        opt.tell(foreign, [0.0] * len(batch))
    # A refused tell leaves the batch pending: the right tell still works.
    opt.tell(batch, [0.0] * len(batch))
    assert opt.evaluations == len(batch)
    with pytest.raises(ScoreError, match="without a pending"):
        opt.tell(batch, [0.0] * len(batch))


def test_two_seeded_runs_are_exactly_equal(name, small_space, sphere):
    score = sphere(small_space, np.array([4.0, -2.0, 1.0]))
    a = _run(make_optimiser(name, small_space, np.random.default_rng(11)), score, 120)
    b = _run(make_optimiser(name, small_space, np.random.default_rng(11)), score, 120)
    assert a.state() == b.state()
    assert a.best() == b.best()


def test_json_state_round_trip_mid_run_continues_identically(name, small_space, sphere):
    score = sphere(small_space, np.array([4.0, -2.0, 1.0]))
    a = _run(make_optimiser(name, small_space, np.random.default_rng(5)), score, 40)
    a.ask()  # a pending batch must survive the round trip too
    b = restore_optimiser(json.loads(json.dumps(a.state())))
    assert b.state() == a.state()
    _run(a, score, 120)
    _run(b, score, 120)
    assert a.state() == b.state()
    assert a.incumbent() == b.incumbent()


def test_improves_on_a_noise_free_sphere(name, small_space, sphere):
    optimum = np.array([4.0, -2.0, 1.0])
    score = sphere(small_space, optimum)
    opt = _run(make_optimiser(name, small_space, np.random.default_rng(2)), score, 300)
    start = score(small_space.to_dict(small_space.initial))  # −21
    policy, best = opt.best()
    assert best > start / 4, (start, best)
    assert score(policy) == best
