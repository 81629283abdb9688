"""Algorithm-specific rules: the policy-gradient adjustment and empty-group rule, hill climbing's
move, amoeba's transitions and reset after MAX contractions, the GA's operators."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from learner.amoeba import Amoeba, AmoebaOptions
from learner.errors import ConfigError
from learner.genetic import crossover, mutate, shared_fitness, speciate
from learner.optimiser import make_optimiser
from learner.policy_gradient import PolicyGradient, PolicyGradientOptions, adjustment


def test_adjustment_follows_the_seed_rule_per_dimension():
    signs = np.array([[1, 0, 1], [0, 1, -1], [-1, -1, 0], [1, 0, 1], [0, 1, -1], [-1, -1, 0]])
    scores = np.array([10.0, 4.0, 1.0, 8.0, 6.0, 3.0])
    # dim 0: avg+ = 9, avg0 = 5, avg- = 2 → 9 − 2 = 7.
    # dim 1: avg+ = 5, avg0 = 9, avg- = 2 → avg0 beats both → 0.
    # dim 2: avg+ = 9, avg0 = 2, avg- = 5 → 9 − 5 = 4.
    assert adjustment(signs, scores).tolist() == [7.0, 0.0, 4.0]


def test_adjustment_ties_do_not_zero_the_dimension():
    # avg0 equals avg+ (not strictly greater) → A = avg+ − avg-.
    signs = np.array([[1], [0], [-1]])
    assert adjustment(signs, np.array([5.0, 5.0, 1.0])).tolist() == [4.0]


def test_empty_group_rule():
    scores = np.array([3.0, 1.0, 2.0])
    # S− empty → no two-sided estimate → 0; S+ empty → 0.
    assert adjustment(np.array([[1], [0], [1]]), scores).tolist() == [0.0]
    assert adjustment(np.array([[-1], [0], [-1]]), scores).tolist() == [0.0]
    # S0 empty → "avg0 beats both" cannot hold → avg+ − avg-.
    assert adjustment(np.array([[1], [-1], [1]]), scores).tolist() == [2.5 - 1.0]


def test_step_has_length_eta_in_epsilon_units_and_raw_units(small_space):
    for step in ("epsilon", "raw"):
        sp = small_space.with_overrides(epsilon={"a_mm": 2.0})
        pg = PolicyGradient(sp, np.random.default_rng(0), PolicyGradientOptions(t=30, eta=1.5, step=step))
        batch = pg.ask()
        pg.tell(batch, [sp.to_vector(p)[0] for p in batch])  # score rises with a_mm only
        moved = pg.space.to_vector(pg.incumbent()) - sp.initial
        if step == "epsilon":
            assert np.linalg.norm(moved / sp.epsilon) == pytest.approx(1.5)
        else:
            assert np.linalg.norm(moved) == pytest.approx(1.5)
        assert moved[0] > 0


def test_all_zero_adjustment_leaves_pi_in_place(small_space):
    pg = PolicyGradient(small_space, np.random.default_rng(0), PolicyGradientOptions(t=6))
    batch = pg.ask()
    pg.tell(batch, [1.0] * len(batch))  # flat scores: every A_n = 0 (ties) or avg+ − avg- = 0
    assert pg.space.to_vector(pg.incumbent()).tolist() == small_space.initial.tolist()


def test_seed_001_variant_includes_the_base_policy(small_space):
    pg = make_optimiser("policy_gradient", small_space, np.random.default_rng(0), {"t": 8, "include_base": True})
    batch = pg.ask()
    assert len(batch) == 8 and batch[0] == small_space.to_dict(small_space.initial)
    hc = make_optimiser("hill_climbing", small_space, np.random.default_rng(0), {"t": 8, "include_base": True})
    b = hc.ask()
    hc.tell(b, [5.0] + [1.0] * 7)  # the base wins → π stays
    assert hc.incumbent() == b[0]


def test_hill_climbing_moves_to_the_best_candidate(small_space):
    hc = make_optimiser("hill_climbing", small_space, np.random.default_rng(4), {"t": 5})
    b = hc.ask()
    hc.tell(b, [0.0, 3.0, 9.0, 1.0, 9.0])  # tie → lowest index
    assert hc.incumbent() == b[2]


def test_policy_gradient_options_are_validated():
    with pytest.raises(ConfigError, match=r"optimiser\.eta = -1"):
        PolicyGradientOptions(eta=-1)
    with pytest.raises(ConfigError, match=r"optimiser\.t = 1"):
        PolicyGradientOptions(t=1)
    with pytest.raises(ConfigError, match=r"optimiser\.nope = 3: unknown option for policy_gradient"):
        make_optimiser("policy_gradient", None, np.random.default_rng(0), {"nope": 3})


def _tell_one(opt, score):
    b = opt.ask()
    opt.tell(b, [score] * len(b))
    return len(b)


def test_amoeba_transitions_and_reset_after_max_contractions(small_space):
    am = Amoeba(small_space, np.random.default_rng(0), AmoebaOptions(max_contractions=2))
    n = small_space.dim
    b = am.ask()
    assert len(b) == n + 1
    am.tell(b, [float(i) for i in range(n + 1)])  # vertex n best
    best = small_space.to_vector(b[n])
    # Each failed round: reflection worse than all, contraction worse than all → contract-all.
    for round_ in range(2):
        assert am.phase == "reflect" and _tell_one(am, -100.0) == 1
        assert am.phase == "contract" and _tell_one(am, -100.0) == 1
        assert am.phase == "shrink" and am.n_contractions == round_ + 1
        assert _tell_one(am, -50.0) == n  # N points move toward the best
    assert am.phase == "reflect" and _tell_one(am, -100.0) == 1
    assert _tell_one(am, -100.0) == 1
    # MAX reached: re-initialise as N+1 perturbations of the best vertex.
    assert am.phase == "init" and am.resets == 1 and am.n_contractions == 0
    fresh = np.array([small_space.to_vector(p) for p in am.ask()])
    assert fresh.shape == (n + 1, n)
    assert np.all(np.abs(fresh - best) <= small_space.epsilon + 1e-12)


def test_amoeba_expands_after_a_good_reflection(small_space):
    am = Amoeba(small_space, np.random.default_rng(1), AmoebaOptions())
    b = am.ask()
    am.tell(b, [0.0, 1.0, 2.0, 3.0])
    r = am.ask()
    am.tell(r, [10.0])
    assert am.phase == "expand"
    e = am.ask()
    am.tell(e, [20.0])
    assert am.incumbent() == e[0]


def test_speciation_and_explicit_fitness_sharing():
    x = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1], [10.0, 10.0]])
    scores = np.array([4.0, 3.0, 2.0, 1.0])
    labels = speciate(x, scores, np.ones(2), 2)
    assert labels.tolist() == [0, 0, 0, 1]
    shared = shared_fitness(scores, labels)
    # Species totals equal species mean shifted fitness: the big species is not favoured by size.
    delta = 0.01 * 3.0
    assert shared[labels == 0].sum() == pytest.approx(np.mean(scores[:3] - 1.0 + delta))
    assert shared[3] == pytest.approx(delta)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rate=st.floats(0.0, 1.0), points=st.integers(1, 11))
def test_mutation_is_within_epsilon_and_crossover_takes_genes_from_parents(seed, rate, points):
    rng = np.random.default_rng(seed)
    eps = np.linspace(0.1, 2.0, 12)
    a, b = rng.normal(size=12), rng.normal(size=12) + 10.0
    m = mutate(rng, a, eps, rate)
    assert np.all(np.abs(m - a) <= eps)
    if rate == 0.0:
        assert np.array_equal(m, a)
    c = crossover(rng, a, b, points)
    from_a = c == a
    assert np.all(from_a | (c == b))
    switches = int(np.sum(from_a[1:] != from_a[:-1]))
    assert switches == points
