"""Hill climbing as in seed 003 Fig 4: the best of t perturbations of π becomes π.

Each perturbation draws +ε, 0 or −ε per dimension, as for policy gradient. With
``include_base=True`` (the seed 001 framing, where hill climbing "is identical to the policy
gradient algorithm except for the way the new base policy is chosen") π itself is candidate 0,
so π only moves when a neighbour out-scores it. Ties go to the lowest candidate index.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ers7.validation import check_bool, check_integer

from .errors import ConfigError
from .optimiser import Optimiser, perturb

__all__ = ["HillClimbing", "HillClimbingOptions"]


@dataclass(frozen=True)
class HillClimbingOptions:
    """``t`` policies per iteration (≥ 1); ``include_base``: π is one of the t (seed 001)."""

    t: int = 15
    include_base: bool = False

    def __post_init__(self) -> None:
        check_integer("optimiser", "t", self.t)  # types first: true is not 1
        check_bool("optimiser", "include_base", self.include_base)
        if self.t < (2 if self.include_base else 1):
            raise ConfigError(f"optimiser.t = {self.t!r}: must be an integer ≥ 1 (≥ 2 with base)")


class HillClimbing(Optimiser):
    """Seed 003 hill climbing; ``pi`` is the current base policy (a vector)."""

    name = "hill_climbing"
    Options = HillClimbingOptions

    def __init__(self, space, rng, options) -> None:
        super().__init__(space, rng, options)
        self.pi = space.initial.copy()

    def _propose(self) -> np.ndarray:
        k = self.options.t - 1 if self.options.include_base else self.options.t
        _, x = perturb(self.rng, self.pi, self.space.epsilon, k)
        if self.options.include_base:
            x = np.vstack([self.pi, x])
        return x

    def _update(self, x: np.ndarray, y: np.ndarray) -> None:
        self.pi = x[int(np.argmax(y))].copy()

    def incumbent(self) -> dict[str, float]:
        return self.space.to_dict(self.pi)

    def _state(self) -> dict[str, Any]:
        return {"pi": self.pi.tolist()}

    def _load_state(self, own: Mapping[str, Any]) -> None:
        self.pi = np.array(own["pi"], dtype=float)
