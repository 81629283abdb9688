"""Genetic algorithm as in seed 003: a population of t policies, speciation with explicit fitness
sharing, Gaussian mutation and multi-point crossover.

The seed names the operators but not their details; ours, stated here:

* **Initial population:** t perturbations of π (+ε, 0, −ε per dimension), like the other three.
* **Speciation** into a fixed number of species: distances are Euclidean in units of ε; the
  best member founds species 0, then the member farthest from every founder founds the next,
  until ``species`` founders; every member joins its nearest founder (ties: lowest index).
* **Explicit fitness sharing** (Goldberg & Richardson 1987): a member's shared fitness is its
  shifted score divided by its species' size, so each species' total equals its mean score and a
  large species gains nothing from being large. Scores are shifted to be positive:
  f − min f + δ, δ = 1 % of the score range (or 1 if all are equal), because sharing divides.
* **Selection:** the first parent by roulette on shared fitness over the population, the second
  by roulette on shifted score within the first parent's species (mating within species).
* **Crossover:** ``crossover_points`` distinct cut points; genes alternate between the parents
  segment by segment, starting from a random parent.
* **Mutation:** each gene, with probability ρ (``mutation_rate``), moves by ε·clip(z, −3, 3)/3,
  z ~ N(0, 1): a Gaussian cut off at three standard deviations and scaled to [−ε, +ε].
* **Elitism:** the ``elite`` best members pass unchanged into the next generation and are
  evaluated again (scores are noisy, so an old score is not reused).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ers7.validation import check_integer, check_number

from .errors import ConfigError
from .optimiser import Optimiser, perturb

__all__ = [
    "GeneticAlgorithm",
    "GeneticOptions",
    "speciate",
    "shared_fitness",
    "mutate",
    "crossover",
]


@dataclass(frozen=True)
class GeneticOptions:
    """Population ``t`` (≥ 2), ``species`` (1…t), ``mutation_rate`` ρ in [0, 1],
    ``crossover_points`` (≥ 1), ``elite`` (0…t−1) members kept per generation."""

    t: int = 15
    species: int = 3
    mutation_rate: float = 0.3
    crossover_points: int = 2
    elite: int = 1

    def __post_init__(self) -> None:
        for key in ("t", "species", "crossover_points", "elite"):  # types first: true is not 1
            check_integer("optimiser", key, getattr(self, key))
        check_number("optimiser", "mutation_rate", self.mutation_rate)
        if self.t < 2:
            raise ConfigError(f"optimiser.t = {self.t!r}: must be an integer ≥ 2")
        if not isinstance(self.species, int) or not 1 <= self.species <= self.t:
            raise ConfigError(f"optimiser.species = {self.species!r}: must be in 1…t")
        if not 0.0 <= float(self.mutation_rate) <= 1.0:
            raise ConfigError(f"optimiser.mutation_rate = {self.mutation_rate!r}: must be in [0, 1]")
        if not isinstance(self.crossover_points, int) or self.crossover_points < 1:
            raise ConfigError(
                f"optimiser.crossover_points = {self.crossover_points!r}: must be an integer ≥ 1"
            )
        if not isinstance(self.elite, int) or not 0 <= self.elite < self.t:
            raise ConfigError(f"optimiser.elite = {self.elite!r}: must be in 0…t−1")


def speciate(x: np.ndarray, scores: np.ndarray, epsilon: np.ndarray, species: int) -> np.ndarray:
    """Species label (0…species−1) of each row of ``x``, by farthest-founder clustering in
    ε units (see module docstring). Fewer labels are used when fewer distinct points exist."""
    z = x / epsilon
    founders = [int(np.argmax(scores))]
    d = np.linalg.norm(z - z[founders[0]], axis=1)
    while len(founders) < species:
        far = int(np.argmax(d))
        if d[far] == 0.0:
            break
        founders.append(far)
        d = np.minimum(d, np.linalg.norm(z - z[far], axis=1))
    dist = np.stack([np.linalg.norm(z - z[f], axis=1) for f in founders], axis=1)
    return np.argmin(dist, axis=1)


def _shifted(scores: np.ndarray) -> np.ndarray:
    span = float(scores.max() - scores.min())
    delta = 0.01 * span if span > 0 else 1.0
    return scores - scores.min() + delta


def shared_fitness(scores: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Explicit fitness sharing: shifted score / size of the member's species."""
    sizes = np.bincount(labels)[labels]
    return _shifted(scores) / sizes


def mutate(
    rng: np.random.Generator, x: np.ndarray, epsilon: np.ndarray, rate: float
) -> np.ndarray:
    """Each gene of vector ``x`` moves, with probability ``rate``, by ε·clip(z, −3, 3)/3."""
    hit = rng.random(x.shape) < rate
    z = np.clip(rng.standard_normal(x.shape), -3.0, 3.0) / 3.0
    m = x + hit * z * epsilon
    # a draw clipped at 3 sigma moves exactly epsilon, and rounding x + epsilon can land one ulp
    # beyond it: step those back so the move, as stored, stays within epsilon
    return np.where(np.abs(m - x) > epsilon, np.nextafter(m, x), m)


def crossover(rng: np.random.Generator, a: np.ndarray, b: np.ndarray, points: int) -> np.ndarray:
    """Multi-point recombination of parent vectors ``a`` and ``b`` (seed 003 Fig 7)."""
    n = a.shape[0]
    k = min(points, n - 1)
    cuts = np.sort(rng.choice(np.arange(1, n), size=k, replace=False)) if k > 0 else np.array([])
    segment = np.zeros(n, dtype=int)
    for c in cuts:
        segment[int(c):] += 1
    first_from_a = bool(rng.integers(0, 2))
    from_a = (segment % 2 == 0) == first_from_a
    return np.where(from_a, a, b)


class GeneticAlgorithm(Optimiser):
    """Seed 003 genetic algorithm; ``population`` is the batch being (or last) evaluated."""

    name = "genetic"
    Options = GeneticOptions

    def __init__(self, space, rng, options) -> None:
        super().__init__(space, rng, options)
        self.population: np.ndarray | None = None
        self.scores: np.ndarray | None = None
        self.generation = 0

    def _propose(self) -> np.ndarray:
        if self.population is None:
            _, x = perturb(self.rng, self.space.initial, self.space.epsilon, self.options.t)
            return x
        return self._next_generation()

    def _next_generation(self) -> np.ndarray:
        assert self.population is not None and self.scores is not None
        o, eps = self.options, self.space.epsilon
        x, y = self.population, self.scores
        labels = speciate(x, y, eps, o.species)
        shared = shared_fitness(y, labels)
        shifted = _shifted(y)
        order = np.argsort(-y, kind="stable")
        children = [x[i].copy() for i in order[: o.elite]]
        while len(children) < o.t:
            i = int(self.rng.choice(len(x), p=shared / shared.sum()))
            mates = np.flatnonzero(labels == labels[i])
            w = shifted[mates]
            j = int(mates[self.rng.choice(len(mates), p=w / w.sum())])
            child = crossover(self.rng, x[i], x[j], o.crossover_points)
            children.append(mutate(self.rng, child, eps, o.mutation_rate))
        return np.array(children)

    def _update(self, x: np.ndarray, y: np.ndarray) -> None:
        self.population, self.scores = x.copy(), y.copy()
        self.generation += 1

    def incumbent(self) -> dict[str, float]:
        if self.population is None or self.scores is None:
            return self.space.to_dict(self.space.initial)
        return self.space.to_dict(self.population[int(np.argmax(self.scores))])

    def _state(self) -> dict[str, Any]:
        return {
            "population": None if self.population is None else self.population.tolist(),
            "scores": None if self.scores is None else self.scores.tolist(),
            "generation": self.generation,
        }

    def _load_state(self, own: Mapping[str, Any]) -> None:
        p, s = own["population"], own["scores"]
        self.population = None if p is None else np.array(p, dtype=float)
        self.scores = None if s is None else np.array(s, dtype=float)
        self.generation = int(own["generation"])
