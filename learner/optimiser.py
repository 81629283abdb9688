"""The ask/tell optimiser contract, its JSON state, and the lazy registry of optimisers.

Every optimiser **maximises** a score. ``ask()`` returns the batch of policies to evaluate next
(calling it again before ``tell`` returns the same batch, so a resumed run re-asks safely);
``tell(policies, scores)`` takes that batch back with one finite score per policy, in order.
``state()`` is the optimiser's whole state as a JSON-ready dict, including its
``numpy.random.Generator``; :func:`restore_optimiser` rebuilds an identical optimiser from it.

Subclasses fill four small hooks: ``_propose`` (the next batch as a k×N array), ``_update``
(learn from a told batch), ``_state``/``_load_state`` (their own fields) and ``incumbent`` (the
policy they currently recommend).

>>> import numpy as np
>>> from learner.space import get_space
>>> opt = make_optimiser("hill_climbing", get_space("abstract12"), np.random.default_rng(0), {"t": 8})
>>> batch = opt.ask(); len(batch)
8
>>> opt.tell(batch, [float(i) for i in range(8)]); opt.evaluations
8
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from .errors import ConfigError, ScoreError, UnknownNameError
from .space import PolicySpace

__all__ = [
    "Optimiser",
    "OPTIMISERS",
    "OURS",
    "PEERS",
    "make_optimiser",
    "restore_optimiser",
    "optimiser_class",
    "generator_state",
    "generator_from_state",
    "perturb",
]

STATE_FORMAT = "ers7.learner.optimiser"

# Lazy registry: importing ``learner`` never imports pycma or nevergrad.
OPTIMISERS: dict[str, str] = {
    "policy_gradient": "learner.policy_gradient:PolicyGradient",
    "hill_climbing": "learner.hill_climbing:HillClimbing",
    "amoeba": "learner.amoeba:Amoeba",
    "genetic": "learner.genetic:GeneticAlgorithm",
    "cma": "learner.peers:CMAES",
    "ngopt": "learner.peers:NevergradNGOpt",
    "tbpsa": "learner.peers:NevergradTBPSA",
}
OURS = ("policy_gradient", "hill_climbing", "amoeba", "genetic")
PEERS = ("cma", "ngopt", "tbpsa")


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    """The generator's bit-generator state as JSON-ready data (Python ints are exact in JSON)."""
    return rng.bit_generator.state


def generator_from_state(state: Mapping[str, Any]) -> np.random.Generator:
    """Rebuild a ``Generator`` from :func:`generator_state`; raises :class:`ConfigError` if unknown."""
    name = state.get("bit_generator")
    cls = getattr(np.random, str(name), None)
    if cls is None or not isinstance(cls, type) or not issubclass(cls, np.random.BitGenerator):
        raise ConfigError(f"rng.bit_generator = {name!r}: not a numpy bit generator")
    bg = cls()
    bg.state = dict(state)
    return np.random.Generator(bg)


def perturb(
    rng: np.random.Generator, base: np.ndarray, epsilon: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """``count`` random perturbations of ``base``: each dimension +ε, 0 or −ε with probability
    1/3 each (seeds 002/003). Returns (signs as a count×N int array in {−1, 0, 1}, policies)."""
    signs = rng.integers(-1, 2, size=(count, base.shape[0]))
    return signs, base + signs * epsilon


class Optimiser(ABC):
    """Base of every optimiser: owns the pending batch, validation of ``tell``, the best policy
    seen, the evaluation count and the JSON state envelope.

    ``options`` is a frozen dataclass instance of the subclass's ``Options``; build optimisers
    with :func:`make_optimiser`, which validates option names and values.
    """

    name: ClassVar[str]
    Options: ClassVar[type]

    def __init__(self, space: PolicySpace, rng: np.random.Generator, options: Any) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng = {rng!r}: expected a numpy.random.Generator")
        self.space = space
        self.rng = rng
        self.options = options
        self.evaluations = 0
        self.iterations = 0
        self._pending: np.ndarray | None = None
        self._best_x: np.ndarray | None = None
        self._best_score = -math.inf

    # --- the contract --------------------------------------------------------------------------

    def ask(self) -> list[dict[str, float]]:
        """The next batch of policies (dicts) to evaluate; the same batch until it is told."""
        if self._pending is None:
            x = self.space.clamp(self._propose())
            x = np.atleast_2d(x)
            if x.shape[0] == 0:
                raise ConfigError(f"{self.name}: proposed an empty batch")
            self._pending = x
        return [self.space.to_dict(row) for row in self._pending]

    def tell(self, policies: Sequence[Mapping[str, float]], scores: Sequence[float]) -> None:
        """Give back the asked batch with one score per policy (higher is better).

        Raises :class:`ScoreError` when nothing was asked, the batch differs from the asked one,
        the lengths differ, or a score is NaN or infinite.
        """
        if self._pending is None:
            raise ScoreError(f"{self.name}: tell() without a pending ask()")
        if len(policies) != len(self._pending) or len(scores) != len(self._pending):
            raise ScoreError(
                f"{self.name}: told {len(policies)} policies and {len(scores)} scores for a batch of "
                f"{len(self._pending)}"
            )
        x = np.array([self.space.to_vector(p) for p in policies], dtype=float)
        if not np.array_equal(x, self._pending):
            raise ScoreError(f"{self.name}: told policies differ from the asked batch")
        y = np.empty(len(scores))
        for i, s in enumerate(scores):
            try:
                y[i] = float(s)
            except (TypeError, ValueError) as e:
                raise ScoreError(f"{self.name}: score[{i}] = {s!r} is not a number") from e
            if not math.isfinite(y[i]):
                raise ScoreError(f"{self.name}: score[{i}] = {s!r} is not finite (NaN refused)")
        self._pending = None
        i_best = int(np.argmax(y))
        if y[i_best] > self._best_score:
            self._best_score = float(y[i_best])
            self._best_x = x[i_best].copy()
        self.evaluations += len(y)
        self.iterations += 1
        self._update(x, y)

    def best(self) -> tuple[dict[str, float], float] | None:
        """The highest-scoring policy told so far and its (noisy) score, or None before any tell."""
        if self._best_x is None:
            return None
        return self.space.to_dict(self._best_x), self._best_score

    @abstractmethod
    def incumbent(self) -> dict[str, float]:
        """The policy the optimiser currently recommends (π for policy gradient)."""

    @property
    def batch_size(self) -> int:
        """Size of the next batch (asks it if need be, which does not change results)."""
        self.ask()
        assert self._pending is not None
        return len(self._pending)

    # --- state ----------------------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """The whole state as JSON-ready data; :func:`restore_optimiser` inverts it."""
        return {
            "format": STATE_FORMAT,
            "version": 1,
            "optimiser": self.name,
            "space": self.space.to_json(),
            "options": dataclasses.asdict(self.options),
            "rng": generator_state(self.rng),
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "pending": None if self._pending is None else self._pending.tolist(),
            "best_x": None if self._best_x is None else self._best_x.tolist(),
            "best_score": None if self._best_x is None else self._best_score,
            "own": self._state(),
        }

    def _load_base(self, state: Mapping[str, Any]) -> None:
        self.evaluations = int(state["evaluations"])
        self.iterations = int(state["iterations"])
        p = state["pending"]
        self._pending = None if p is None else np.array(p, dtype=float)
        if state["best_x"] is not None:
            self._best_x = np.array(state["best_x"], dtype=float)
            self._best_score = float(state["best_score"])
        self._load_state(state["own"])

    # --- hooks ------------------------------------------------------------------------------------

    @abstractmethod
    def _propose(self) -> np.ndarray:
        """The next batch as a k×N array (clamped by the base)."""

    @abstractmethod
    def _update(self, x: np.ndarray, y: np.ndarray) -> None:
        """Learn from a told batch: policies ``x`` (k×N) and finite scores ``y`` (k)."""

    @abstractmethod
    def _state(self) -> dict[str, Any]:
        """The subclass's own fields as JSON-ready data."""

    @abstractmethod
    def _load_state(self, own: Mapping[str, Any]) -> None:
        """Inverse of :meth:`_state`."""


def optimiser_class(name: str) -> type[Optimiser]:
    """The class registered as ``name`` (imported on demand).

    Raises :class:`UnknownNameError` listing the valid names, or :class:`ConfigError` when the
    optimiser needs an optional package that is not installed (naming the extra to install).
    """
    try:
        path = OPTIMISERS[name]
    except KeyError:
        raise UnknownNameError("optimiser", name, OPTIMISERS) from None
    module, attr = path.split(":")
    return getattr(importlib.import_module(module), attr)


def build_options(cls: type, name: str, options: Mapping[str, Any] | None) -> Any:
    """Instantiate the options dataclass ``cls``; unknown keys are refused naming key and value."""
    options = dict(options or {})
    fields = {f.name for f in dataclasses.fields(cls)}
    for key, value in options.items():
        if key not in fields:
            raise ConfigError(
                f"optimiser.{key} = {value!r}: unknown option for {name}; "
                f"valid: {', '.join(sorted(fields))}"
            )
    return cls(**options)


def make_optimiser(
    name: str,
    space: PolicySpace,
    rng: np.random.Generator,
    options: Mapping[str, Any] | None = None,
) -> Optimiser:
    """A fresh optimiser ``name`` on ``space`` starting from ``space.initial``.

    Raises :class:`UnknownNameError` for an unknown name and :class:`ConfigError` for an
    unknown or invalid option.
    """
    cls = optimiser_class(name)
    return cls(space, rng, build_options(cls.Options, name, options))


def restore_optimiser(state: Mapping[str, Any]) -> Optimiser:
    """Rebuild the optimiser saved by :meth:`Optimiser.state`.

    Raises :class:`ConfigError` when ``state`` is not an optimiser state.
    """
    if not isinstance(state, Mapping) or state.get("format") != STATE_FORMAT:
        raise ConfigError("not an ers7 learner optimiser state (format tag missing)")
    try:
        cls = optimiser_class(state["optimiser"])
        space = PolicySpace.from_json(state["space"])
        opt = cls(
            space,
            generator_from_state(state["rng"]),
            build_options(cls.Options, cls.name, state["options"]),
        )
        opt._load_base(state)
    except (KeyError, TypeError, IndexError) as e:
        raise ConfigError(f"malformed optimiser state: {e!r}") from e
    return opt
