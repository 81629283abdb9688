"""Statistics against values computed by hand or from their textbook formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from learner.errors import ConfigError
from learner.stats import (mean_ci, permutation_test, t_band, two_proportion_z_test, two_rates_exact_test, welch_t_test,
                           wilson_interval)


def test_wilson_matches_the_closed_form():
    k, n, z = 36, 100, 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(centre - half, abs=1e-12) and hi == pytest.approx(centre + half, abs=1e-12)
    # Wilson stays inside [0, 1] at the extremes, where the normal interval does not.
    assert wilson_interval(0, 12)[0] == pytest.approx(0.0, abs=1e-12) and wilson_interval(12, 12)[1] == pytest.approx(1.0)
    with pytest.raises(ConfigError, match="13, 12"):
        wilson_interval(13, 12)


def test_welch_matches_the_formula_not_the_pooled_test():
    a, b = [1.0, 2.0, 3.0, 4.0], [2.0, 4.0, 6.0, 8.0, 10.0]
    va, vb = np.var(a, ddof=1) / 4, np.var(b, ddof=1) / 5
    t = (np.mean(a) - np.mean(b)) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / 3 + vb**2 / 4)
    from scipy.stats import t as student_t

    r = welch_t_test(a, b)
    assert r.statistic == pytest.approx(t) and r.df == pytest.approx(df)
    assert r.p_value == pytest.approx(2 * student_t.sf(abs(t), df))
    with pytest.raises(ConfigError, match="need ≥ 2"):
        welch_t_test([1.0], b)


def test_exact_test_for_two_rates():
    # Hypergeometric by hand for a small table: 3/4 vs 0/4 → two-sided p = 2 * C(4,3)C(4,0)/C(8,3) = 8/56.
    assert two_rates_exact_test(3, 4, 0, 4) == pytest.approx(8 / 56)
    assert two_rates_exact_test(5, 10, 5, 10) == pytest.approx(1.0)
    # Seed 001's 36 % → 64 % over 100 trials each is clearly significant.
    assert two_rates_exact_test(36, 100, 64, 100) < 0.001


def test_t_band_and_mean_ci():
    runs = np.array([[1.0, 2.0], [3.0, 2.0], [5.0, 2.0]])
    mean, lo, hi = t_band(runs)
    from scipy.stats import t as student_t

    half = student_t.ppf(0.975, 2) * 2.0 / math.sqrt(3)
    assert mean.tolist() == [3.0, 2.0]
    assert lo[0] == pytest.approx(3.0 - half) and hi[0] == pytest.approx(3.0 + half)
    assert lo[1] == hi[1] == 2.0
    m, l1, h1 = mean_ci([1.0, 3.0, 5.0])
    assert (m, l1, h1) == pytest.approx((3.0, 3.0 - half, 3.0 + half))
    assert all(math.isnan(v) for v in mean_ci([1.0])[1:])
    with pytest.raises(ConfigError, match="confidence = 1.5"):
        t_band(runs, confidence=1.5)


def test_permutation_test_matches_scipys_exact_enumeration():
    from scipy.stats import permutation_test as scipy_permutation_test

    a, b = [0.31, 0.35, 0.28, 0.40], [0.44, 0.47, 0.39, 0.52]
    mine = permutation_test(a, b)
    ref = scipy_permutation_test((a, b), lambda x, y: np.mean(x) - np.mean(y), permutation_type="independent",
                                 n_resamples=10**6, alternative="two-sided")
    assert mine.splits == 70
    assert mine.p_value == pytest.approx(ref.pvalue, abs=1e-12)
    assert mine.mean_difference == pytest.approx(np.mean(a) - np.mean(b))
    # identical groups: every split is at least as extreme
    assert permutation_test([1.0, 1.0], [1.0, 1.0]).p_value == 1.0
    with pytest.raises(ConfigError, match="NaN"):
        permutation_test([1.0, float("nan")], [2.0])
    with pytest.raises(ConfigError, match="splits"):
        permutation_test(list(range(15)), list(range(15)))


def test_two_proportion_z_matches_the_formula():
    # 33/100 vs 46/100: pooled p 0.395, se sqrt(0.395 * 0.605 * 0.02) = 0.069135, z = -1.8804
    z, p = two_proportion_z_test(33, 100, 46, 100)
    assert z == pytest.approx(-0.13 / math.sqrt(0.395 * 0.605 * 0.02), rel=1e-9)
    assert p == pytest.approx(math.erfc(abs(z) / math.sqrt(2)), rel=1e-9)
    assert two_proportion_z_test(0, 10, 0, 20) == (0.0, 1.0)
    with pytest.raises(ConfigError):
        two_proportion_z_test(3, 2, 1, 2)
