"""Peers behind the same ask/tell interface: CMA-ES (pycma, with its noise handler) and
nevergrad's NGOpt and TBPSA with the function declared noisy. Optional extra ``peers``.

All three search in ε units around the start policy, z = (x − x₀)/ε, so their step sizes mean
the same as ours (pycma σ₀ and nevergrad's default σ = 1 are one ε). They minimise, so they are
told −score.

**State as JSON by replay.** Neither library's internals are JSON. The state records the
generator's state at construction and every told batch; restoring rebuilds the library object
from that generator state and replays the batches, checking that each re-asked batch equals the
recorded one and that the generator ends where it was saved (so a non-deterministic library is
caught, not silently resumed). Replay is cheap at the budgets used here (≤ a few thousand).

**Randomness.** pycma draws through its ``randn`` option, which we point at our Generator
(pycma's ``NoiseHandler.indices`` still calls ``np.random.rand`` but its result cannot matter,
because we pass an integer number of re-evaluations). nevergrad takes a legacy
``RandomState``, seeded with one integer drawn from our Generator.

**CMA noise handling** (pycma's ``NoiseHandler``, ask/tell form, ε = 0: re-evaluations are of the
same point): each generation is one batch of λ·k policies (each candidate k times, median
aggregated, k adapted by the handler), then one batch re-evaluating the handler's chosen
candidates; the handler then measures the rank change and scales σ.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ers7.validation import check_bool, check_integer, check_number

from .errors import ConfigError, LearnerError
from .optimiser import Optimiser, generator_from_state, generator_state

__all__ = ["CMAES", "CMAOptions", "NevergradNGOpt", "NevergradTBPSA", "NevergradOptions"]


def _require(module: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise ConfigError(
            f"optimiser needs the optional package {module!r}: pip install 'ers7[peers]'"
        ) from e


class _ReplayOptimiser(Optimiser):
    """Base of the peers: JSON state by replaying told batches (see module docstring)."""

    def __init__(self, space, rng, options) -> None:
        super().__init__(space, rng, options)
        self._initial_rng = generator_state(rng)
        self._history: list[tuple[list, list]] = []
        self._build()

    def _z(self, x: np.ndarray) -> np.ndarray:
        return (x - self.space.initial) / self.space.epsilon

    def _x(self, z: np.ndarray) -> np.ndarray:
        return self.space.initial + np.asarray(z, dtype=float) * self.space.epsilon

    def _zbounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._z(self.space.lower), self._z(self.space.upper)

    def _update(self, x: np.ndarray, y: np.ndarray) -> None:
        self._history.append((x.tolist(), y.tolist()))
        self._learn(x, y)

    def _state(self) -> dict[str, Any]:
        return {"initial_rng": self._initial_rng, "history": self._history}

    def _load_state(self, own: Mapping[str, Any]) -> None:
        # The constructor saw the saved (current) generator state before ``_build`` drew from it.
        saved_rng = self._initial_rng
        pending = self._pending
        self._initial_rng = own["initial_rng"]
        self.rng = generator_from_state(self._initial_rng)
        self._history = []
        self._build()
        for xs, ys in own["history"]:
            x = self.space.clamp(np.atleast_2d(self._propose()))
            if not np.array_equal(x, np.array(xs, dtype=float)):
                raise LearnerError(f"{self.name}: replay diverged (library not deterministic)")
            self._history.append((xs, ys))
            self._learn(x, np.array(ys, dtype=float))
        if pending is not None:
            x = self.space.clamp(np.atleast_2d(self._propose()))
            if not np.array_equal(x, pending):
                raise LearnerError(f"{self.name}: replay diverged on the pending batch")
        if generator_state(self.rng) != saved_rng:
            raise LearnerError(f"{self.name}: replay ended with a different generator state")

    def _build(self) -> None:
        raise NotImplementedError

    def _learn(self, x: np.ndarray, y: np.ndarray) -> None:
        raise NotImplementedError


@dataclass(frozen=True)
class CMAOptions:
    """``sigma0`` in ε units (> 0), ``popsize`` (0 = pycma's default 4 + 3 ln N), and
    ``noise_handling`` (pycma ``NoiseHandler``) on or off, with ``max_evals`` its largest k."""

    sigma0: float = 1.0
    popsize: int = 0
    noise_handling: bool = True
    max_evals: int = 10

    def __post_init__(self) -> None:
        check_number("optimiser", "sigma0", self.sigma0)  # types first: true is not 1
        check_integer("optimiser", "popsize", self.popsize)
        check_integer("optimiser", "max_evals", self.max_evals)
        check_bool("optimiser", "noise_handling", self.noise_handling)
        if not self.sigma0 > 0:
            raise ConfigError(f"optimiser.sigma0 = {self.sigma0!r}: must be > 0")
        if not isinstance(self.popsize, int) or self.popsize < 0:
            raise ConfigError(f"optimiser.popsize = {self.popsize!r}: must be an integer ≥ 0")
        if not isinstance(self.max_evals, int) or self.max_evals < 1:
            raise ConfigError(f"optimiser.max_evals = {self.max_evals!r}: must be an integer ≥ 1")


class CMAES(_ReplayOptimiser):
    """pycma's CMA-ES with its noise handler, as ask/tell batches."""

    name = "cma"
    Options = CMAOptions

    def _build(self) -> None:
        cma = _require("cma")
        rng = self.rng
        lo, hi = self._zbounds()
        opts = {
            "randn": lambda *shape: rng.standard_normal(shape),
            "bounds": [lo.tolist(), hi.tolist()],
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "seed": float("nan"),
        }
        if self.options.popsize:
            opts["popsize"] = self.options.popsize
        self.es = cma.CMAEvolutionStrategy(np.zeros(self.space.dim), self.options.sigma0, opts)
        self.nh = None
        if self.options.noise_handling:
            reevals = max(1, int(2 + self.es.popsize / 20))
            self.nh = cma.NoiseHandler(
                self.space.dim, maxevals=[1, 1, self.options.max_evals], reevals=reevals, epsilon=0
            )
        self._stage = "sample"
        self._X: list[np.ndarray] = []
        self._fit: list[float] = []
        self._k = 1
        self._best_mean = np.zeros(self.space.dim)

    def _propose(self) -> np.ndarray:
        if self._stage == "sample":
            self._X = self.es.ask()
            self._k = 1 if self.nh is None else max(1, int(self.nh.evaluations))
            z = np.repeat(np.array(self._X), self._k, axis=0)
        else:
            assert self.nh is not None
            z = np.repeat(np.array(self._X)[self.nh.idx], self._k, axis=0)
        return self._x(z)

    def _learn(self, x: np.ndarray, y: np.ndarray) -> None:
        loss = -y
        if self._stage == "sample":
            self._fit = [float(np.median(loss[i * self._k:(i + 1) * self._k])) for i in range(len(self._X))]
            if self.nh is None:
                self.es.tell(self._X, self._fit)
                return
            self.nh.fit = list(self._fit)
            self.nh.fitre = list(self._fit)
            self.nh.idx = self.nh.indices(self._fit)
            self._stage = "reeval"
            return
        assert self.nh is not None
        for j, i in enumerate(self.nh.idx):
            self.nh.fitre[i] = float(np.median(loss[j * self._k:(j + 1) * self._k]))
        self.nh.evaluations_just_done = len(loss)
        self.nh.update_measure()
        factor = self.nh.treat()
        self.es.tell(self._X, self._fit)
        self.es.sigma *= factor
        self._stage = "sample"

    def incumbent(self) -> dict[str, float]:
        return self.space.to_dict(self.space.clamp(self._x(self.es.mean)))


@dataclass(frozen=True)
class NevergradOptions:
    """``budget`` the optimiser plans for (nevergrad needs it up front), ``batch`` policies per
    ask (nevergrad's ``num_workers``)."""

    budget: int = 1000
    batch: int = 1

    def __post_init__(self) -> None:
        check_integer("optimiser", "budget", self.budget)  # types first: true is not 1
        check_integer("optimiser", "batch", self.batch)
        if self.budget < 1:
            raise ConfigError(f"optimiser.budget = {self.budget!r}: must be an integer ≥ 1")
        if not isinstance(self.batch, int) or self.batch < 1:
            raise ConfigError(f"optimiser.batch = {self.batch!r}: must be an integer ≥ 1")


class _Nevergrad(_ReplayOptimiser):
    algorithm: str
    Options = NevergradOptions

    def _build(self) -> None:
        ng = _require("nevergrad")
        lo, hi = self._zbounds()
        param = ng.p.Array(init=np.zeros(self.space.dim), lower=lo, upper=hi)
        param.random_state = np.random.RandomState(int(self.rng.integers(0, 2**32)))
        # Declares the objective noisy, so NGOpt picks (and TBPSA tunes for) a noisy optimiser.
        param.function.deterministic = False
        self.ng = ng.optimizers.registry[self.algorithm](
            parametrization=param, budget=self.options.budget, num_workers=self.options.batch
        )
        self._cands: list = []

    def _propose(self) -> np.ndarray:
        self._cands = [self.ng.ask() for _ in range(self.options.batch)]
        return self._x(np.array([c.value for c in self._cands]))

    def _learn(self, x: np.ndarray, y: np.ndarray) -> None:
        for c, v in zip(self._cands, y):
            self.ng.tell(c, float(-v))
        self._cands = []

    def incumbent(self) -> dict[str, float]:
        if not self._history:
            return self.space.to_dict(self.space.initial)
        rec = self.ng.recommend()
        return self.space.to_dict(self.space.clamp(self._x(rec.value)))


class NevergradNGOpt(_Nevergrad):
    """nevergrad NGOpt (its algorithm selector) on a function declared noisy."""

    name = "ngopt"
    algorithm = "NGOpt"


class NevergradTBPSA(_Nevergrad):
    """nevergrad TBPSA (test-based population-size adaptation, for noisy functions)."""

    name = "tbpsa"
    algorithm = "TBPSA"
