"""Policy spaces: named parameters with a unit, bounds and the perturbation size ε, and the
registry of named spaces.

A policy is a ``dict`` mapping parameter name to value (in the parameter's unit); optimisers work
on vectors in the space's parameter order and convert at the edge.

The learner knows no robot: its registry holds only its own spaces (``abstract12``, the seed 003
abstract functions' inputs, :data:`learner.abstract.ABSTRACT_12D`). Code above registers more
with :func:`register_space` when it is imported -- the robot's gait and acquisition spaces in
``lab.experiments.spaces``, which the robot tasks import, so every worker process that builds a robot
task has them too -- and :func:`get_space` looks a space up by name.

>>> s = PolicySpace("demo", (Param("speed_mm_s", "mm/s", 0.0, 300.0, 20.0, 200.0),
...                          Param("gain", "1", 0.0, 1.0, 0.5, 0.7)))
>>> s.to_dict(s.clamp(s.initial + 10 * s.epsilon))["gain"]
1.0
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .errors import ConfigError, UnknownNameError

__all__ = ["Param", "PolicySpace", "register_space", "get_space", "space_names"]


def _finite(name: str, what: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name}.{what} = {value!r}: not a number") from e
    if not math.isfinite(v):
        raise ConfigError(f"{name}.{what} = {value!r}: must be finite")
    return v


@dataclass(frozen=True)
class Param:
    """One policy parameter: ``name`` (with its unit in it where it has one), ``unit`` (text),
    ``lower``/``upper`` bounds and ``initial`` value in that unit, and ``epsilon`` (> 0), the
    largest change an optimiser makes to it in one perturbation.

    Raises :class:`ConfigError` naming the field and value when bounds are empty, ε ≤ 0 or the
    initial value lies outside the bounds.
    """

    name: str
    unit: str
    lower: float
    upper: float
    epsilon: float
    initial: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ConfigError(f"parameter name {self.name!r}: must be an identifier")
        for what in ("lower", "upper", "epsilon", "initial"):
            object.__setattr__(self, what, _finite(self.name, what, getattr(self, what)))
        if not self.lower < self.upper:
            raise ConfigError(
                f"{self.name}.bounds = [{self.lower!r}, {self.upper!r}]: lower must be < upper"
            )
        if not self.epsilon > 0:
            raise ConfigError(f"{self.name}.epsilon = {self.epsilon!r}: must be > 0")
        if not self.lower <= self.initial <= self.upper:
            raise ConfigError(
                f"{self.name}.bounds = [{self.lower!r}, {self.upper!r}] exclude the start policy "
                f"value {self.initial!r}"
            )

    def to_json(self) -> dict[str, Any]:
        """This parameter as a JSON-ready dict."""
        return {
            "name": self.name,
            "unit": self.unit,
            "lower": self.lower,
            "upper": self.upper,
            "epsilon": self.epsilon,
            "initial": self.initial,
        }


@dataclass(frozen=True)
class PolicySpace:
    """An ordered, named set of :class:`Param`; converts between policy dicts and vectors and
    clamps proposals to the bounds.

    Raises :class:`ConfigError` on an empty space or duplicate names.
    """

    name: str
    params: tuple[Param, ...]
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", tuple(self.params))
        if not self.params:
            raise ConfigError(f"policy space {self.name!r}: has no parameters")
        names = [p.name for p in self.params]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ConfigError(f"policy space {self.name!r}: duplicate parameter names {dupes}")

    @property
    def dim(self) -> int:
        """Number of parameters N."""
        return len(self.params)

    @cached_property
    def names(self) -> tuple[str, ...]:
        """Parameter names in vector order."""
        return tuple(p.name for p in self.params)

    def _array(self, what: str) -> np.ndarray:
        a = np.array([getattr(p, what) for p in self.params], dtype=float)
        a.flags.writeable = False
        return a

    @cached_property
    def lower(self) -> np.ndarray:
        """Lower bounds, read-only vector."""
        return self._array("lower")

    @cached_property
    def upper(self) -> np.ndarray:
        """Upper bounds, read-only vector."""
        return self._array("upper")

    @cached_property
    def epsilon(self) -> np.ndarray:
        """Per-parameter ε, read-only vector."""
        return self._array("epsilon")

    @cached_property
    def initial(self) -> np.ndarray:
        """Start policy, read-only vector."""
        return self._array("initial")

    def clamp(self, x: np.ndarray) -> np.ndarray:
        """Return ``x`` (one vector or a k×N array) clipped to the bounds (a new array)."""
        return np.clip(np.asarray(x, dtype=float), self.lower, self.upper)

    def contains(self, x: np.ndarray) -> bool:
        """True when every component of vector ``x`` lies within the bounds."""
        x = np.asarray(x, dtype=float)
        return bool(np.all(x >= self.lower) and np.all(x <= self.upper))

    def to_dict(self, x: np.ndarray) -> dict[str, float]:
        """Vector → policy dict ``{name: value}``; raises ``ValueError`` on a wrong length."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dim,):
            raise ConfigError(f"policy vector shape {x.shape}: expected ({self.dim},)")
        return {n: float(v) for n, v in zip(self.names, x)}

    def to_vector(self, policy: Mapping[str, float]) -> np.ndarray:
        """Policy dict → vector; raises :class:`ConfigError` naming missing or unknown keys."""
        unknown = sorted(set(policy) - set(self.names))
        if unknown:
            raise ConfigError(
                f"policy has unknown parameters {unknown} for space {self.name!r}; "
                f"valid: {', '.join(self.names)}"
            )
        missing = [n for n in self.names if n not in policy]
        if missing:
            raise ConfigError(f"policy lacks parameters {missing} of space {self.name!r}")
        return np.array([float(policy[n]) for n in self.names], dtype=float)

    def with_overrides(
        self,
        initial: Mapping[str, float] | None = None,
        epsilon: Mapping[str, float] | None = None,
        bounds: Mapping[str, Sequence[float]] | None = None,
    ) -> PolicySpace:
        """A copy with some parameters' start value, ε or ``[lower, upper]`` replaced.

        Raises :class:`ConfigError` naming the key and value (``space.epsilon.x = -1``) for an
        unknown parameter, a non-positive ε, or bounds that exclude the start policy.
        """
        initial, epsilon, bounds = dict(initial or {}), dict(epsilon or {}), dict(bounds or {})
        for section, table in (("initial", initial), ("epsilon", epsilon), ("bounds", bounds)):
            for key in table:
                if key not in self.names:
                    raise ConfigError(
                        f"space.{section}.{key} = {table[key]!r}: unknown parameter; "
                        f"valid: {', '.join(self.names)}"
                    )
        params = []
        for p in self.params:
            lo, hi = p.lower, p.upper
            if p.name in bounds:
                b = bounds[p.name]
                if not isinstance(b, Sequence) or isinstance(b, str) or len(b) != 2:
                    raise ConfigError(f"space.bounds.{p.name} = {b!r}: expected [lower, upper]")
                lo, hi = b
            try:
                params.append(
                    Param(
                        p.name,
                        p.unit,
                        lo,
                        hi,
                        epsilon.get(p.name, p.epsilon),
                        initial.get(p.name, p.initial),
                    )
                )
            except ConfigError as e:
                # Re-raise with the config path so the user finds the offending key.
                raise ConfigError(f"space: {e}") from e
        return PolicySpace(self.name, tuple(params), self.description)

    def to_json(self) -> dict[str, Any]:
        """This space as a JSON-ready dict (round-trips through :meth:`from_json`)."""
        return {"name": self.name, "params": [p.to_json() for p in self.params]}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> PolicySpace:
        """Inverse of :meth:`to_json`; raises :class:`ConfigError` on malformed data."""
        try:
            return cls(str(data["name"]), tuple(Param(**p) for p in data["params"]))
        except (KeyError, TypeError) as e:
            raise ConfigError(f"malformed policy space JSON: {e}") from e


#: the learner's own spaces, by the import path of the space (loaded on first lookup)
_BUILTIN: dict[str, str] = {"abstract12": "learner.abstract:ABSTRACT_12D"}
_REGISTRY: dict[str, PolicySpace] = {}


def register_space(space: PolicySpace) -> None:
    """Register ``space`` under its name, for :func:`get_space`. Registering an equal space again
    does nothing (a module imported twice); raises :class:`ConfigError` when another space has
    the name."""
    if not isinstance(space, PolicySpace):
        raise ConfigError(f"register_space({space!r}): not a PolicySpace")
    known = _REGISTRY.get(space.name)
    if space.name in _BUILTIN or (known is not None and known != space):
        raise ConfigError(f"policy space {space.name!r} is already registered")
    _REGISTRY[space.name] = space


def space_names() -> list[str]:
    """Registered space names, sorted."""
    return sorted({*_BUILTIN, *_REGISTRY})


def get_space(name: str) -> PolicySpace:
    """The registered space called ``name``; raises :class:`UnknownNameError` listing the
    registered names."""
    if name in _BUILTIN and name not in _REGISTRY:
        module, attr = _BUILTIN[name].split(":")
        _REGISTRY[name] = getattr(importlib.import_module(module), attr)
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownNameError("policy space", name, space_names()) from None
