"""Seed 003's abstract simulation: ten 12-input functions mixing constant, linear, trigonometric
and sigmoid parts, scored with additive Gaussian noise of a chosen size.

The seed says only "an arbitrarily chosen mix of constant, linear, trigonometric, and sigmoidal
components"; ours, fixed by ``family_seed`` so every run sees the same ten functions:

    f(x) = c + Σ_j a_j x_j + Σ_j b_j sin(2π ω_j x_j + φ_j) + Σ_k d_k σ(s_k (w_k·x − m_k))

on x ∈ [−1, 1]¹² (start 0, ε = 0.05). Every function has a constant; each of the linear,
trigonometric and sigmoid parts is present with probability 3/4 (at least two present) and
touches a random subset of the inputs. Noise: a trial scores f(x) + ν·s·z, z ~ N(0, 1), where
ν is the noise level and s the function's standard deviation over the domain (so ν is noise
relative to the function's spread). ``f_max`` is the best value found by multi-start L-BFGS-B.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from .errors import ConfigError
from .space import Param, PolicySpace

__all__ = ["ABSTRACT_12D", "AbstractFunction", "abstract_functions", "AbstractTask", "N_FUNCTIONS"]

N_FUNCTIONS = 10
FAMILY_SEED = 2004

ABSTRACT_12D = PolicySpace(
    "abstract12",
    tuple(Param(f"x{j:02d}", "1", -1.0, 1.0, 0.05, 0.0) for j in range(12)),
    "Seed 003 abstract simulation inputs",
)


@dataclass(frozen=True, eq=False)
class AbstractFunction:
    """One noise-free function of 12 inputs (arrays of shape (12,) each, sigmoid arrays (m, 12))."""

    index: int
    constant: float
    linear: np.ndarray
    trig_amplitude: np.ndarray
    trig_frequency: np.ndarray
    trig_phase: np.ndarray
    sigmoid_amplitude: np.ndarray
    sigmoid_slope: np.ndarray
    sigmoid_weights: np.ndarray
    sigmoid_offset: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray | float:
        """Value at ``x`` (shape (12,) → float, or (k, 12) → (k,) array)."""
        x = np.asarray(x, dtype=float)
        one = x.ndim == 1
        x = np.atleast_2d(x)
        v = self.constant + x @ self.linear
        v = v + np.sin(2 * np.pi * self.trig_frequency * x + self.trig_phase) @ self.trig_amplitude
        u = self.sigmoid_slope * (x @ self.sigmoid_weights.T - self.sigmoid_offset)
        v = v + (1.0 / (1.0 + np.exp(-u))) @ self.sigmoid_amplitude
        return float(v[0]) if one else v

    @cached_property
    def scale(self) -> float:
        """Standard deviation of f over 4096 uniform points of the domain (fixed sample)."""
        pts = np.random.default_rng(FAMILY_SEED + 1000 + self.index).uniform(-1, 1, (4096, 12))
        return float(np.std(self(pts), ddof=1))

    @cached_property
    def f_max(self) -> float:
        """Best value found by 16-start L-BFGS-B within the bounds (deterministic starts)."""
        from scipy.optimize import minimize

        rng = np.random.default_rng(FAMILY_SEED + 2000 + self.index)
        best = float(self(np.zeros(12)))
        for start in np.vstack([np.zeros(12), rng.uniform(-1, 1, (15, 12))]):
            r = minimize(lambda z: -self(z), start, method="L-BFGS-B", bounds=[(-1.0, 1.0)] * 12)
            best = max(best, -float(r.fun))
        return best

    def normalised(self, x: np.ndarray) -> float:
        """(f(x) − f(0)) / (f_max − f(0)): 0 at the start policy, 1 at the best known point."""
        f0 = float(self(np.zeros(12)))
        return (float(self(x)) - f0) / (self.f_max - f0)


def _subset(rng: np.random.Generator) -> np.ndarray:
    """A random half (in expectation) of the 12 inputs, as a 0/1 mask."""
    return rng.random(12) < 0.5


@lru_cache(maxsize=4)
def abstract_functions(family_seed: int = FAMILY_SEED) -> tuple[AbstractFunction, ...]:
    """The ten functions of the family ``family_seed`` (the default is the benchmark's); cached,
    because ``f_max`` and ``scale`` are costly and the functions never change."""
    rng = np.random.default_rng(family_seed)
    out = []
    for i in range(N_FUNCTIONS):
        present = rng.random(3) < 0.75
        while present.sum() < 2:
            present[rng.integers(0, 3)] = True
        linear = rng.uniform(-1, 1, 12) * _subset(rng) * present[0]
        trig_a = rng.uniform(0.2, 1.0, 12) * _subset(rng) * present[1]
        trig_w = rng.uniform(0.3, 1.5, 12)
        trig_p = rng.uniform(0, 2 * np.pi, 12)
        m = 3
        sig_a = rng.uniform(-2, 2, m) * present[2]
        sig_s = rng.uniform(2, 8, m)
        sig_w = rng.normal(size=(m, 12)) * (rng.random((m, 12)) < 0.5)
        sig_w /= np.maximum(np.linalg.norm(sig_w, axis=1, keepdims=True), 1e-12)
        sig_o = rng.uniform(-0.5, 0.5, m)
        out.append(
            AbstractFunction(
                i, float(rng.uniform(-1, 1)), linear, trig_a, trig_w, trig_p, sig_a, sig_s, sig_w, sig_o
            )
        )
    return tuple(out)


class AbstractTask:
    """Task ``abstract``: one of the ten functions with noise level ``noise`` (≥ 0, relative to
    the function's spread); ``trial_delay_s`` (≥ 0) makes each trial sleep that long, to stand in
    for a robot in resume tests and demos (it never changes a score).

    Raises :class:`ConfigError` on a function index outside 0…9 or a negative noise or delay.
    """

    def __init__(self, function: int = 0, noise: float = 0.0, trial_delay_s: float = 0.0) -> None:
        if not isinstance(function, int) or not 0 <= function < N_FUNCTIONS:
            raise ConfigError(f"task.function = {function!r}: must be an integer in 0…{N_FUNCTIONS - 1}")
        if not float(noise) >= 0:
            raise ConfigError(f"task.noise = {noise!r}: must be ≥ 0")
        if not float(trial_delay_s) >= 0:
            raise ConfigError(f"task.trial_delay_s = {trial_delay_s!r}: must be ≥ 0")
        self.space = ABSTRACT_12D
        self.function = abstract_functions()[function]
        self.noise = float(noise)
        self.trial_delay_s = float(trial_delay_s)
        self._sigma = self.noise * self.function.scale

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        """One noisy trial of ``policy`` with the trial's ``seed``."""
        if self.trial_delay_s:
            import time

            time.sleep(self.trial_delay_s)
        x = self.space.to_vector(policy)
        z = np.random.default_rng(seed).standard_normal() if self._sigma else 0.0
        return float(self.function(x)) + self._sigma * z
