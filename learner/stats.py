"""Statistics the seeds use: Wilson 95 % intervals for success rates (acquisition), Welch's t-test
(seed 000 compares initial vs learned policies with a t-test), an exact test for two rates,
t-based confidence bands for learning curves, and for seed 004's Table 3 an exact permutation
test over runs and the frame-level two-proportion z-test beside it.

scipy does the work; every argument whose default differs from what we mean, or whose default
could change, is passed explicitly (``equal_var=False`` makes ``ttest_ind`` Welch's test,
``method="wilson"`` overrides ``proportion_ci``'s default Clopper–Pearson, ``ddof=1`` for the
sample standard deviation).

>>> lo, hi = wilson_interval(36, 100)
>>> round(lo, 4), round(hi, 4)
(0.2727, 0.4576)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ["wilson_interval", "welch_t_test", "TTestResult", "two_rates_exact_test", "t_band", "mean_ci",
           "permutation_test", "PermutationResult", "two_proportion_z_test"]


def _confidence(c: float) -> float:
    if not 0.0 < float(c) < 1.0:
        raise ConfigError(f"confidence = {c!r}: must be in (0, 1)")
    return float(c)


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (fractions) for ``successes`` out of ``trials``.

    Raises :class:`ConfigError` unless 0 ≤ successes ≤ trials and trials ≥ 1.
    """
    from scipy.stats import binomtest

    if not (isinstance(trials, (int, np.integer)) and isinstance(successes, (int, np.integer))):
        raise ConfigError(f"successes, trials = {successes!r}, {trials!r}: must be integers")
    if trials < 1 or not 0 <= successes <= trials:
        raise ConfigError(f"successes, trials = {successes!r}, {trials!r}: need 0 ≤ successes ≤ trials ≥ 1")
    ci = binomtest(int(successes), int(trials), p=0.5, alternative="two-sided").proportion_ci(
        confidence_level=_confidence(confidence), method="wilson"
    )
    return float(ci.low), float(ci.high)


@dataclass(frozen=True)
class TTestResult:
    """Welch's test: ``statistic`` t, two-sided ``p_value``, Welch–Satterthwaite ``df``, and the
    difference of means ``mean_a − mean_b``."""

    statistic: float
    p_value: float
    df: float
    mean_difference: float


def welch_t_test(a: Sequence[float], b: Sequence[float]) -> TTestResult:
    """Welch's unequal-variance two-sided t-test of mean(a) = mean(b).

    Raises :class:`ConfigError` when a sample has fewer than 2 values or holds NaN.
    """
    from scipy.stats import ttest_ind

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size < 2 or b.size < 2:
        raise ConfigError(f"welch_t_test: samples of size {a.size} and {b.size}; need ≥ 2 each")
    if np.isnan(a).any() or np.isnan(b).any():
        raise ConfigError("welch_t_test: NaN in a sample")
    r = ttest_ind(a, b, equal_var=False, alternative="two-sided", nan_policy="raise")
    # Welch-Satterthwaite df is scipy's; two constant samples have none (scipy says 1), we say inf
    df = float(r.df) if a.var(ddof=1) + b.var(ddof=1) > 0 else float("inf")
    return TTestResult(float(r.statistic), float(r.pvalue), df, float(a.mean() - b.mean()))


def two_rates_exact_test(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided p-value of Fisher's exact test that two success rates k1/n1 and k2/n2 are equal
    (conditional on the total successes; exact at any sample size, unlike a z-test).

    Raises :class:`ConfigError` unless 0 ≤ k ≤ n for both and n ≥ 1.
    """
    from scipy.stats import fisher_exact

    for k, n in ((k1, n1), (k2, n2)):
        if n < 1 or not 0 <= k <= n:
            raise ConfigError(f"k, n = {k!r}, {n!r}: need 0 ≤ k ≤ n ≥ 1")
    _, p = fisher_exact([[k1, n1 - k1], [k2, n2 - k2]], alternative="two-sided")
    return float(p)


@dataclass(frozen=True)
class PermutationResult:
    """An exact permutation test: the difference of means ``mean_a − mean_b``, its two-sided
    ``p_value`` and the number of ``splits`` it was judged against (the smallest p it can give
    is 2 / splits for equal groups: 2/70 = 0.029 for four runs against four)."""

    mean_difference: float
    p_value: float
    splits: int


#: the most splits :func:`permutation_test` enumerates (C(16, 8) = 12 870 is well inside)
MAX_PERMUTATION_SPLITS = 200_000


def permutation_test(a: Sequence[float], b: Sequence[float]) -> PermutationResult:
    """Exact two-sided permutation test of mean(a) = mean(b): every split of the pooled values
    into groups of len(a) and len(b) is enumerated, and p is the share of splits whose
    |difference of means| is at least the observed one (ties within 1e-12 count as at least).
    Assumes only that the values are exchangeable under the null -- the right test when each
    value is one run and there are few runs.

    >>> r = permutation_test([1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0])
    >>> r.splits, round(r.p_value, 4), r.mean_difference
    (70, 0.0286, -4.0)

    Raises :class:`ConfigError` for an empty group, NaN, or more than
    :data:`MAX_PERMUTATION_SPLITS` splits.
    """
    from itertools import combinations
    from math import comb

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size < 1 or b.size < 1:
        raise ConfigError(f"permutation_test: groups of size {a.size} and {b.size}; need >= 1 each")
    if np.isnan(a).any() or np.isnan(b).any():
        raise ConfigError("permutation_test: NaN in a group")
    n, k = a.size + b.size, a.size
    splits = comb(n, k)
    if splits > MAX_PERMUTATION_SPLITS:
        raise ConfigError(f"permutation_test: {splits} splits of {n} values; at most {MAX_PERMUTATION_SPLITS}")
    pooled = np.concatenate([a, b])
    total = float(pooled.sum())
    observed = abs(float(a.mean() - b.mean()))
    hits = 0
    for idx in combinations(range(n), k):
        sa = float(pooled[list(idx)].sum())
        d = abs(sa / k - (total - sa) / (n - k))
        hits += d >= observed - 1e-12
    return PermutationResult(float(a.mean() - b.mean()), hits / splits, splits)


def two_proportion_z_test(k1: int, n1: int, k2: int, n2: int) -> tuple[float, float]:
    """(z, two-sided p) of the pooled two-proportion z-test that k1/n1 = k2/n2 (z > 0: the first
    rate is higher).  It treats every trial as independent; p = 1 when both rates are 0 or 1.
    Raises :class:`ConfigError` unless 0 ≤ k ≤ n and n ≥ 1 for both."""
    from scipy.stats import norm

    for k, n in ((k1, n1), (k2, n2)):
        if n < 1 or not 0 <= k <= n:
            raise ConfigError(f"k, n = {k!r}, {n!r}: need 0 ≤ k ≤ n ≥ 1")
    p = (k1 + k2) / (n1 + n2)
    se = float(np.sqrt(p * (1 - p) * (1 / n1 + 1 / n2)))
    if se == 0.0:
        return 0.0, 1.0
    z = (k1 / n1 - k2 / n2) / se
    return float(z), float(2 * norm.sf(abs(z)))


def mean_ci(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): t-based interval of the mean; low = high = NaN for fewer than 2 values."""
    from scipy.stats import t as student_t

    v = np.asarray(values, dtype=float)
    m = float(v.mean())
    if v.size < 2:
        return m, float("nan"), float("nan")
    half = float(student_t.ppf(0.5 + _confidence(confidence) / 2, df=v.size - 1)) * float(
        np.std(v, ddof=1)
    ) / np.sqrt(v.size)
    return m, float(m - half), float(m + half)


def t_band(samples: np.ndarray, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and t-based band of a learning curve: ``samples`` is runs × points; returns arrays
    (mean, low, high) over runs per point (NaN band where fewer than 2 runs)."""
    from scipy.stats import t as student_t

    s = np.atleast_2d(np.asarray(samples, dtype=float))
    n = s.shape[0]
    mean = s.mean(axis=0)
    if n < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan.copy()
    half = student_t.ppf(0.5 + _confidence(confidence) / 2, df=n - 1) * s.std(axis=0, ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half
