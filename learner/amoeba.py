"""Amoeba (downhill simplex, Nelder–Mead) as in seed 003 Fig 6, maximising, as ask/tell.

The simplex starts as N+1 random perturbations of π (each dimension +ε, 0 or −ε). Each step
reflects the worst vertex w through the centroid c of the others: r = c + α(c − w).

* r beats the best vertex → also try the expansion e = c + γ(r − c); the better of e, r
  replaces w ("reflect and expand").
* r is worse than the second-worst → contract: k = c + β(w' − c), where w' is w, or r if r beat
  w (Press's ``amotry``). If k is still worse than the second-worst, contract all vertices
  toward the best (σ = 1/2) while fewer than ``max_contractions`` contract-alls happened since
  the last reset; otherwise re-initialise the simplex as N+1 perturbations of the best vertex
  and reset the count (Fig 6's "or reset").
* otherwise r replaces w.

Every vertex is clamped to the bounds. The seeds give no α, γ, β or MAX; we use the textbook
1, 2, 1/2 and MAX = 3. A batch is a single point except at (re)initialisation (N+1 points) and
contract-all (N points).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ers7.validation import check_integer, check_number

from .errors import ConfigError
from .optimiser import Optimiser, perturb

__all__ = ["Amoeba", "AmoebaOptions"]

_PHASES = ("init", "reflect", "expand", "contract", "shrink")


@dataclass(frozen=True)
class AmoebaOptions:
    """Reflection ``alpha`` (> 0), expansion ``gamma`` (> 1), contraction ``beta`` and shrink
    ``sigma`` in (0, 1), and ``max_contractions`` (≥ 0) contract-alls before a reset."""

    alpha: float = 1.0
    gamma: float = 2.0
    beta: float = 0.5
    sigma: float = 0.5
    max_contractions: int = 3

    def __post_init__(self) -> None:
        for key in ("alpha", "gamma", "beta", "sigma"):  # types first: true is not 1, "1" is not a number
            check_number("optimiser", key, getattr(self, key))
        check_integer("optimiser", "max_contractions", self.max_contractions)
        if not self.alpha > 0:
            raise ConfigError(f"optimiser.alpha = {self.alpha!r}: must be > 0")
        if not self.gamma > 1:
            raise ConfigError(f"optimiser.gamma = {self.gamma!r}: must be > 1")
        for key in ("beta", "sigma"):
            v = getattr(self, key)
            if not 0 < v < 1:
                raise ConfigError(f"optimiser.{key} = {v!r}: must be in (0, 1)")
        if not isinstance(self.max_contractions, int) or self.max_contractions < 0:
            raise ConfigError(
                f"optimiser.max_contractions = {self.max_contractions!r}: must be an integer ≥ 0"
            )


class Amoeba(Optimiser):
    """Seed 003 amoeba; ``phase`` names what the pending batch is for, ``resets`` counts
    re-initialisations (for tests and reports)."""

    name = "amoeba"
    Options = AmoebaOptions

    def __init__(self, space, rng, options) -> None:
        super().__init__(space, rng, options)
        self.phase = "init"
        self.center = space.initial.copy()
        self.simplex: np.ndarray | None = None
        self.scores: np.ndarray | None = None
        self.n_contractions = 0
        self.resets = 0
        self._reflected: np.ndarray | None = None
        self._reflected_score = 0.0

    # Ordering helpers; ties broken by vertex index so results are deterministic.
    def _order(self) -> np.ndarray:
        assert self.scores is not None
        return np.argsort(-self.scores, kind="stable")

    def _centroid_without_worst(self) -> tuple[np.ndarray, int]:
        assert self.simplex is not None
        order = self._order()
        worst = int(order[-1])
        others = np.delete(self.simplex, worst, axis=0)
        return others.mean(axis=0), worst

    def _second_worst_score(self) -> float:
        assert self.scores is not None
        return float(self.scores[self._order()[-2]])

    def _propose(self) -> np.ndarray:
        o = self.options
        if self.phase == "init":
            _, x = perturb(self.rng, self.center, self.space.epsilon, self.space.dim + 1)
            return x
        assert self.simplex is not None
        c, worst = self._centroid_without_worst()
        if self.phase == "reflect":
            return (c + o.alpha * (c - self.simplex[worst]))[None, :]
        if self.phase == "expand":
            assert self._reflected is not None
            return (c + o.gamma * (self._reflected - c))[None, :]
        if self.phase == "contract":
            return (c + o.beta * (self.simplex[worst] - c))[None, :]
        best = int(self._order()[0])
        rest = np.delete(np.arange(len(self.simplex)), best)
        return self.simplex[best] + o.sigma * (self.simplex[rest] - self.simplex[best])

    def _update(self, x: np.ndarray, y: np.ndarray) -> None:
        if self.phase == "init":
            self.simplex, self.scores = x.copy(), y.copy()
            self.phase = "reflect"
            return
        assert self.simplex is not None and self.scores is not None
        order = self._order()
        best, worst = int(order[0]), int(order[-1])
        if self.phase == "reflect":
            score = float(y[0])
            if score > self.scores[best]:
                self._reflected, self._reflected_score = x[0].copy(), score
                self.phase = "expand"
            elif score < self._second_worst_score():
                if score > self.scores[worst]:
                    self._replace(worst, x[0], score)
                self.phase = "contract"
            else:
                self._replace(worst, x[0], score)
        elif self.phase == "expand":
            assert self._reflected is not None
            if float(y[0]) > self._reflected_score:
                self._replace(worst, x[0], float(y[0]))
            else:
                self._replace(worst, self._reflected, self._reflected_score)
            self._reflected = None
            self.phase = "reflect"
        elif self.phase == "contract":
            score = float(y[0])
            second = self._second_worst_score()
            if score > self.scores[worst]:
                self._replace(worst, x[0], score)
            if score < second:
                if self.n_contractions < self.options.max_contractions:
                    self.n_contractions += 1
                    self.phase = "shrink"
                else:
                    self.center = self.simplex[int(self._order()[0])].copy()
                    self.n_contractions = 0
                    self.resets += 1
                    self.phase = "init"
            else:
                self.phase = "reflect"
        else:  # shrink
            rest = np.delete(np.arange(len(self.simplex)), best)
            self.simplex[rest] = x
            self.scores[rest] = y
            self.phase = "reflect"

    def _replace(self, i: int, x: np.ndarray, score: float) -> None:
        assert self.simplex is not None and self.scores is not None
        self.simplex[i] = x
        self.scores[i] = score

    def incumbent(self) -> dict[str, float]:
        if self.simplex is None:
            return self.space.to_dict(self.center)
        return self.space.to_dict(self.simplex[int(self._order()[0])])

    def _state(self) -> dict[str, Any]:
        return {
            "phase": self.phase,
            "center": self.center.tolist(),
            "simplex": None if self.simplex is None else self.simplex.tolist(),
            "scores": None if self.scores is None else self.scores.tolist(),
            "n_contractions": self.n_contractions,
            "resets": self.resets,
            "reflected": None if self._reflected is None else self._reflected.tolist(),
            "reflected_score": self._reflected_score,
        }

    def _load_state(self, own: Mapping[str, Any]) -> None:
        if own["phase"] not in _PHASES:
            raise ConfigError(f"amoeba state phase = {own['phase']!r}: not one of {_PHASES}")
        self.phase = own["phase"]
        self.center = np.array(own["center"], dtype=float)
        self.simplex = None if own["simplex"] is None else np.array(own["simplex"], dtype=float)
        self.scores = None if own["scores"] is None else np.array(own["scores"], dtype=float)
        self.n_contractions = int(own["n_contractions"])
        self.resets = int(own["resets"])
        r = own["reflected"]
        self._reflected = None if r is None else np.array(r, dtype=float)
        self._reflected_score = float(own["reflected_score"])
