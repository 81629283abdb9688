"""Policy gradient as in seeds 002 §III and 003 (Fig 8), with the seed 001 variant.

Each iteration asks t perturbations R_i of π, each dimension +ε, 0 or −ε uniformly. For every
dimension n the scores are averaged over the three groups S₊, S₀, S₋ (grouped by the sign drawn,
even where clamping to the bounds shortened the step). A_n = 0 when Avg₀ > Avg₊ and Avg₀ > Avg₋
(strictly), otherwise A_n = Avg₊ − Avg₋. A is normalised and scaled by η and added to π.

**Empty-group rule** (the seeds do not say): if S₊ or S₋ is empty there is no two-sided estimate,
so A_n = 0 (the dimension does not move this iteration); if only S₀ is empty, "Avg₀ beats both"
cannot hold, so A_n = Avg₊ − Avg₋. If every A_n is 0, π stays where it is.

**Step units** (departure, option ``step``): the seeds add η·A/|A| to π in raw parameter units;
with mixed units (cm and s) that moves a 0.7 s parameter by up to η = 2 s. By default
(``step="epsilon"``) we take the step in units of ε: π_n += η·ε_n·A_n/|A|. ``step="raw"`` is the
seeds' formula as printed.

**Seed 001 variant** (``include_base=True``): the base policy π is one of the t policies
(candidate 0) and t − 1 are perturbed; π sits in S₀ of every dimension.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ers7.validation import check_integer, check_number

from .errors import ConfigError
from .optimiser import Optimiser, perturb

__all__ = ["PolicyGradient", "PolicyGradientOptions", "adjustment"]


@dataclass(frozen=True)
class PolicyGradientOptions:
    """``t`` policies per iteration (≥ 2), step size ``eta`` (> 0), ``include_base`` (seed 001:
    π is one of the t), ``step`` "epsilon" (default, ours) or "raw" (the seeds' formula)."""

    t: int = 15
    eta: float = 2.0
    include_base: bool = False
    step: str = "epsilon"

    def __post_init__(self) -> None:
        check_integer("optimiser", "t", self.t)  # types first: true is not 1, "1" is not a number
        check_number("optimiser", "eta", self.eta)
        if self.t < 2:
            raise ConfigError(f"optimiser.t = {self.t!r}: must be an integer ≥ 2")
        if not float(self.eta) > 0:
            raise ConfigError(f"optimiser.eta = {self.eta!r}: must be > 0")
        if self.step not in ("epsilon", "raw"):
            raise ConfigError(f"optimiser.step = {self.step!r}: must be 'epsilon' or 'raw'")


def adjustment(signs: np.ndarray, scores: np.ndarray) -> np.ndarray:
    """The seeds' adjustment vector A (before normalisation) from a t×N sign array in {−1,0,1}
    and t scores, with the empty-group rule stated in the module docstring."""
    signs = np.asarray(signs)
    scores = np.asarray(scores, dtype=float)
    a = np.zeros(signs.shape[1])
    for n in range(signs.shape[1]):
        plus, zero, minus = (scores[signs[:, n] == s] for s in (1, 0, -1))
        if plus.size == 0 or minus.size == 0:
            continue
        avg_p, avg_m = plus.mean(), minus.mean()
        if zero.size and zero.mean() > avg_p and zero.mean() > avg_m:
            continue
        a[n] = avg_p - avg_m
    return a


class PolicyGradient(Optimiser):
    """Seeds 002/003 policy gradient (see module docstring for the exact rules).

    >>> import numpy as np
    >>> from learner.space import get_space
    >>> pg = PolicyGradient(get_space("abstract12"), np.random.default_rng(1), PolicyGradientOptions(t=8, eta=1.0))
    >>> len(pg.ask())
    8
    """

    name = "policy_gradient"
    Options = PolicyGradientOptions

    def __init__(self, space, rng, options) -> None:
        super().__init__(space, rng, options)
        self.pi = space.initial.copy()
        self._signs: np.ndarray | None = None
        self.last_adjustment: np.ndarray = np.zeros(space.dim)

    def _propose(self) -> np.ndarray:
        t = self.options.t
        k = t - 1 if self.options.include_base else t
        signs, x = perturb(self.rng, self.pi, self.space.epsilon, k)
        if self.options.include_base:
            signs = np.vstack([np.zeros((1, self.space.dim), dtype=signs.dtype), signs])
            x = np.vstack([self.pi, x])
        self._signs = signs
        return x

    def _update(self, x: np.ndarray, y: np.ndarray) -> None:
        assert self._signs is not None
        a = adjustment(self._signs, y)
        self._signs = None
        norm = float(np.linalg.norm(a))
        if norm == 0.0:
            self.last_adjustment = np.zeros_like(a)
            return
        step = a / norm * float(self.options.eta)
        if self.options.step == "epsilon":
            step = step * self.space.epsilon
        self.last_adjustment = step
        self.pi = self.space.clamp(self.pi + step)

    def incumbent(self) -> dict[str, float]:
        return self.space.to_dict(self.pi)

    def _state(self) -> dict[str, Any]:
        return {
            "pi": self.pi.tolist(),
            "signs": None if self._signs is None else self._signs.tolist(),
            "last_adjustment": self.last_adjustment.tolist(),
        }

    def _load_state(self, own: Mapping[str, Any]) -> None:
        self.pi = np.array(own["pi"], dtype=float)
        self._signs = None if own["signs"] is None else np.array(own["signs"], dtype=np.int64)
        self.last_adjustment = np.array(own["last_adjustment"], dtype=float)
