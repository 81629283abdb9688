"""Policy spaces: named parameters with a unit, bounds and the perturbation size ε.

A policy is a ``dict`` mapping parameter name to value (in the parameter's unit); optimisers work
on vectors in the space's parameter order and convert at the edge. The seeds' spaces ship here:

* :data:`GAIT_12D` — seed 002 Fig 7 (fast trot, half-elliptical loci),
* :data:`ACQUISITION_4D` — seed 001 Table I (ball acquisition, chest IR),
* :data:`ACQUISITION_5D` — seed 000 Tables 2/3 (chin pinch, adds ``turn_cutoff``),
* :data:`STABLE_GAIT_15D` — seed 004 §3.1 (stable gait with compensatory head motion).

Departures from the papers: the seeds give no bounds, so every bound here is ours (chosen wide
enough to contain every learned value the seeds report); seed 002 gives its lengths and the skew
multiplier in cm, we store mm (values ×10) because the project's gait layer is in mm, and
``gait12`` has exactly the gait engine's units, bounds and ε.

>>> s = ACQUISITION_4D
>>> s.to_dict(s.clamp(s.initial + 10 * s.epsilon))["slowdown_factor"]
1.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .errors import ConfigError, UnknownNameError

__all__ = [
    "Param",
    "PolicySpace",
    "GAIT_12D",
    "ACQUISITION_4D",
    "ACQUISITION_5D",
    "STABLE_GAIT_15D",
    "SPACES",
    "get_space",
]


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


def _space(name: str, description: str, rows: Sequence[tuple]) -> PolicySpace:
    return PolicySpace(name, tuple(Param(*r) for r in rows), description)


#: Seed 002 Fig 7: initial values and ε; the cm values (lengths, heights and the skew multiplier)
#: ×10 in mm, the times and the fraction as printed.  Units, bounds and ε are the gait engine's
#: (``runtime.motion.PARAM_BOUNDS``: bounds ours), so a policy is a gait as it stands; a test in
#: ``tests/lab`` checks they agree (the learner does not import the robot).
GAIT_12D = _space(
    "gait12",
    "Fast trot, 12 parameters (seed 002 Fig 7; lengths in mm, skew in mm/deg, time in s)",
    [
        # name, unit, lower, upper, epsilon, initial
        ("front_locus_height_mm", "mm", 0.0, 80.0, 3.5, 42.0),
        ("front_locus_x_mm", "mm", -30.0, 60.0, 3.5, 28.0),
        ("front_locus_y_mm", "mm", -20.0, 100.0, 3.5, 49.0),
        ("rear_locus_height_mm", "mm", 0.0, 90.0, 3.5, 56.0),
        ("rear_locus_x_mm", "mm", -30.0, 60.0, 3.5, 0.0),
        ("rear_locus_y_mm", "mm", -90.0, 30.0, 3.5, -28.0),
        ("locus_length_mm", "mm", 0.0, 120.0, 3.5, 48.93),
        # mm of sideways stroke per degree of requested heading: Fig 7's 0.035 cm (ε 0.175 cm) ×10
        ("locus_skew_multiplier", "mm/deg", -3.5, 3.5, 1.75, 0.35),
        ("front_body_height_mm", "mm", 40.0, 145.0, 3.5, 77.0),
        ("rear_body_height_mm", "mm", 40.0, 148.0, 3.5, 112.0),
        ("locus_time_s", "s", 0.2, 2.0, 0.016, 0.704),
        ("ground_fraction", "fraction", 0.1, 0.9, 0.05, 0.5),
    ],
)

#: Seed 001 Table I and §V: t = 8, η = 1, start policy 200, 0.7, 15, 110.
ACQUISITION_4D = _space(
    "acquisition4",
    "Ball acquisition with the chest IR, 4 parameters (seed 001 Table I)",
    [
        ("slowdown_dist_mm", "mm", 0.0, 1000.0, 20.0, 200.0),
        ("slowdown_factor", "1", 0.0, 1.0, 0.5, 0.7),
        ("capture_angle_deg", "deg", 0.0, 90.0, 5.0, 15.0),
        ("capture_dist_mm", "mm", 0.0, 400.0, 20.0, 110.0),
    ],
)

#: Seed 000 Tables 2 and 3: t = 8, η = 2, start policy 200, 0.8, 15, 110, 90.
ACQUISITION_5D = _space(
    "acquisition5",
    "Chin pinch with the head-tilt sensor, 5 parameters (seed 000 Tables 2-3)",
    [
        ("slowdown_dist_mm", "mm", 0.0, 1000.0, 10.0, 200.0),
        ("slowdown_factor", "1", 0.0, 1.0, 0.1, 0.8),
        ("capture_angle_deg", "deg", 0.0, 90.0, 5.0, 15.0),
        ("capture_dist_mm", "mm", 0.0, 400.0, 10.0, 110.0),
        ("turn_cutoff_deg", "deg", 0.0, 180.0, 10.0, 90.0),
    ],
)

#: Seed 004 §3.1: the 12-D gait without the skew multiplier plus four head parameters. Seed 004
#: states neither ε nor units for its Table 2 (its values are on another scale), so the eleven leg
#: parameters reuse seed 002's start values, units and ε; the head start values, ε and increment
#: bounds are ours; the ±10° limits are the paper's.
STABLE_GAIT_15D = _space(
    "stable_gait15",
    "Stable gait with compensatory head motion, 15 parameters (seed 004 §3.1)",
    [p for p in ((q.name, q.unit, q.lower, q.upper, q.epsilon, q.initial) for q in GAIT_12D.params)
     if p[0] != "locus_skew_multiplier"]
    + [
        ("head_tilt_limit_deg", "deg", -10.0, 10.0, 1.0, 5.0),
        ("head_tilt_increment_deg", "deg/step", 0.0, 5.0, 0.25, 1.0),
        ("head_pan_limit_deg", "deg", -10.0, 10.0, 1.0, 5.0),
        ("head_pan_increment_deg", "deg/step", 0.0, 5.0, 0.25, 1.0),
    ],
)

SPACES: dict[str, PolicySpace] = {
    s.name: s for s in (GAIT_12D, ACQUISITION_4D, ACQUISITION_5D, STABLE_GAIT_15D)
}


def get_space(name: str) -> PolicySpace:
    """The shipped space called ``name``; raises :class:`UnknownNameError` listing valid names."""
    try:
        return SPACES[name]
    except KeyError:
        raise UnknownNameError("policy space", name, SPACES) from None
