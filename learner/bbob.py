"""COCO's ``bbob-noisy`` functions (PyPI ``coco-experiment``, module ``cocoex``) as tasks.

Scores are −f (we maximise). The policy space is COCO's domain [−5, 5]^d with start 0 and ε = 0.5
(a tenth of the half-width, the relative size of the seeds' ε). **Departure:** COCO draws the
noise from its own generator inside the C library, seeded per problem, not from our trial seed;
so a ``bbob-noisy`` run is repeatable only with the inline back end (same evaluation order), and
the cross-back-end equality guarantee does not hold for this task.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .errors import ConfigError
from .space import Param, PolicySpace

__all__ = ["BbobNoisyTask", "bbob_space", "FUNCTIONS", "DIMENSIONS"]

FUNCTIONS = tuple(range(101, 131))
DIMENSIONS = (2, 3, 5, 10, 20, 40)


def _cocoex():
    try:
        import cocoex
    except ImportError as e:
        raise ConfigError("task bbob-noisy needs the optional package cocoex: pip install 'ers7[coco]'") from e
    return cocoex


def bbob_space(dimension: int) -> PolicySpace:
    """[−5, 5]^d, start 0, ε = 0.5, parameters x00…"""
    return PolicySpace(
        f"bbob{dimension}",
        tuple(Param(f"x{j:02d}", "1", -5.0, 5.0, 0.5, 0.0) for j in range(dimension)),
        f"COCO bbob domain in {dimension}-D",
    )


class BbobNoisyTask:
    """Task ``bbob-noisy``: function 101…130, ``dimension`` in COCO's set, ``instance`` ≥ 1.

    Raises :class:`ConfigError` on values outside those sets or when cocoex is missing.
    """

    def __init__(self, function: int = 101, dimension: int = 5, instance: int = 1) -> None:
        if function not in FUNCTIONS:
            raise ConfigError(f"task.function = {function!r}: must be in 101…130")
        if dimension not in DIMENSIONS:
            raise ConfigError(f"task.dimension = {dimension!r}: must be one of {DIMENSIONS}")
        if not isinstance(instance, int) or instance < 1:
            raise ConfigError(f"task.instance = {instance!r}: must be an integer ≥ 1")
        cocoex = _cocoex()
        self._suite = cocoex.Suite("bbob-noisy", "", f"dimensions:{dimension} instance_indices:{instance}")
        self.problem = self._suite.get_problem_by_function_dimension_instance(function, dimension, instance)
        self.space = bbob_space(dimension)

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        """−f(x); ``seed`` is unused (see the module docstring)."""
        return -float(self.problem(self.space.to_vector(policy)))

    def close(self) -> None:
        """Free the COCO problem (idempotent)."""
        if self.problem is not None:
            self.problem.free()
            self.problem = None
