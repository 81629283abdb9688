"""Search volume: exact where qhull is cheap, the radial estimator checked against exact values."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from learner.errors import ConfigError
from learner.volume import hull_volume


def test_exact_cube_and_units_of_epsilon():
    cube = np.array(list(itertools.product([0.0, 2.0], repeat=3)))
    v = hull_volume(cube)
    assert (v.method, v.stderr) == ("exact", 0.0) and v.volume == pytest.approx(8.0)
    assert hull_volume(cube, epsilon=np.array([2.0, 2.0, 2.0])).volume == pytest.approx(1.0)


def test_degenerate_sets_have_zero_volume():
    flat = np.c_[np.random.default_rng(0).normal(size=(50, 11)), np.zeros(50)]
    assert hull_volume(flat, rng=np.random.default_rng(0)).method == "degenerate"
    assert hull_volume(np.zeros((5, 12))).volume == 0.0


@pytest.mark.parametrize(
    "name, points, exact",
    [
        ("cross-polytope 12-D", np.vstack([np.eye(12), -np.eye(12)]), 2**12 / math.factorial(12)),
        ("Gaussian cloud 6-D", np.random.default_rng(3).normal(size=(80, 6)), None),
        ("policy-gradient lattice 12-D", np.random.default_rng(4).integers(-1, 2, (30, 12)).astype(float), None),
    ],
)
def test_radial_estimator_agrees_with_exact_volumes(name, points, exact):
    if exact is None:
        exact = hull_volume(points, method="exact").volume
    est = hull_volume(points, method="radial", directions=400, rng=np.random.default_rng(1))
    assert est.method == "radial" and est.stderr > 0
    # Unbiased estimator: within 4 standard errors, and its standard error below 15 % here.
    assert abs(est.volume - exact) < 4 * est.stderr, (name, est, exact)
    assert est.stderr < 0.15 * exact


def test_radial_is_deterministic_given_the_generator():
    p = np.random.default_rng(5).normal(size=(40, 12))
    a = hull_volume(p, rng=np.random.default_rng(9), directions=50)
    b = hull_volume(p, rng=np.random.default_rng(9), directions=50)
    assert a == b and a.method == "radial"


def test_bad_arguments():
    with pytest.raises(ConfigError, match="method = 'qhull'"):
        hull_volume(np.eye(3), method="qhull")
    with pytest.raises(ConfigError, match="needs rng"):
        hull_volume(np.random.default_rng(0).normal(size=(40, 12)))
