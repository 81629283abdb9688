"""The task registry: what ``ers7 learn`` can learn.

A **task** is any object with a ``space`` (:class:`~learner.space.PolicySpace`) that, called with a
policy dict and a trial seed (int), returns that trial's score (float, higher is better); it may
have a ``close()``. It must draw all trial randomness from the seed, so every evaluator back end
gives the same numbers. A task is built by a **factory** called with the task's parameters
(keyword arguments from the ``[task]`` table of an experiment config).

The learner's own tasks (abstract functions, COCO) are built in below. Tasks from above -- the
simulated robot's, in ``lab.experiments.tasks`` -- are registered by the code that wires them, with
:func:`register_task`, before the learner runs; the learner never names them. A factory is
recorded by its import path, so process-pool and Ray workers import it themselves.

>>> spec = TaskSpec("abstract", {"function": 3, "noise": 0.1})
>>> task = spec.build()
>>> round(task(task.space.to_dict(task.space.initial), seed=7), 3)
-0.271
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .errors import ConfigError, UnknownNameError
from .space import PolicySpace

__all__ = ["Task", "TaskSpec", "register_task", "task_names", "task_description", "trial_seed"]


class Task(Protocol):
    """The task contract: a policy space and ``task(policy, seed) -> score``."""

    space: PolicySpace

    def __call__(self, policy: Mapping[str, float], seed: int) -> float: ...


_BUILTIN: dict[str, tuple[str, str]] = {
    "abstract": (
        "learner.abstract:AbstractTask",
        "Seed 003 abstract simulation: one of ten 12-input functions (function=0..9) with noise",
    ),
    "bbob-noisy": (
        "learner.bbob:BbobNoisyTask",
        "COCO bbob-noisy function (function=101..130, dimension, instance); needs the coco extra",
    ),
}
_REGISTRY: dict[str, tuple[str, str]] = dict(_BUILTIN)
#: what each task's score measures, for the axes of curves (``"score"`` when a task does not say)
_UNITS: dict[str, str] = {}


def register_task(name: str, factory: str | Callable[..., Any], description: str = "",
                  unit: str = "score") -> None:
    """Register ``factory`` (a ``"module:attr"`` path or an importable callable) as task ``name``;
    ``unit`` names what its score measures (a curve's y axis, e.g. ``"speed (mm/s)"``).

    Raises :class:`ConfigError` when the name is taken or the callable has no import path.
    """
    if name in _REGISTRY:
        raise ConfigError(f"task {name!r} is already registered")
    if not isinstance(factory, str):
        module, qual = getattr(factory, "__module__", None), getattr(factory, "__qualname__", "")
        if not module or "<" in qual:
            raise ConfigError(f"task factory {factory!r}: must be importable (module-level)")
        factory = f"{module}:{qual}"
    _REGISTRY[name] = (factory, description)
    _UNITS[name] = str(unit)


def task_names() -> list[str]:
    """Registered task names, sorted."""
    return sorted(_REGISTRY)


def task_unit(name: str) -> str:
    """What task ``name``'s score measures (``"score"`` when it was registered without a unit)."""
    return _UNITS.get(name, "score")


def task_description(name: str) -> str:
    """One-line description of task ``name``."""
    return _REGISTRY[name][1]


def _resolve(path: str) -> Callable[..., Any]:
    module, attr = path.split(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


@dataclass(frozen=True)
class TaskSpec:
    """A task by name and parameters; picklable, so worker processes build their own copy.

    ``factory`` is filled from the registry on construction; raises :class:`UnknownNameError`
    listing the registered tasks when ``name`` is not one of them.
    """

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)
    factory: str = ""

    def __post_init__(self) -> None:
        if not self.factory:
            if self.name not in _REGISTRY:
                raise UnknownNameError("task", self.name, _REGISTRY)
            object.__setattr__(self, "factory", _REGISTRY[self.name][0])
        object.__setattr__(self, "params", dict(self.params))

    def accepts(self, key: str) -> bool:
        """Whether the task's factory takes parameter ``key`` (an optional one, such as a robot
        task's ``trial_log``)."""
        try:
            sig = inspect.signature(_resolve(self.factory))
        except (TypeError, ValueError):
            return False
        return key in sig.parameters or any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())

    def build(self) -> Task:
        """Construct the task; unknown parameters are refused naming key and value."""
        factory = _resolve(self.factory)
        try:
            sig = inspect.signature(factory)
        except (TypeError, ValueError):  # some callables have no signature; let them check
            sig = None
        if sig is not None and not any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
            for key, value in self.params.items():
                if key not in sig.parameters:
                    valid = ", ".join(k for k in sig.parameters if k != "self")
                    raise ConfigError(
                        f"task.{key} = {value!r}: unknown parameter of task {self.name!r}; valid: {valid}"
                    )
        return factory(**self.params)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready form (name, params, factory)."""
        return {"name": self.name, "params": dict(self.params), "factory": self.factory}


def trial_seed(run_seed: int, iteration: int, candidate: int, trial: int) -> int:
    """The seed of one trial, derived from (run seed, iteration, candidate, trial) by
    ``numpy.random.SeedSequence``, so it does not depend on which robot runs the trial."""
    for name, v in (("run_seed", run_seed), ("iteration", iteration), ("candidate", candidate), ("trial", trial)):
        if not isinstance(v, (int, np.integer)) or v < 0:
            raise ConfigError(f"{name} = {v!r}: must be an integer ≥ 0")
    words = np.random.SeedSequence([int(run_seed), int(iteration), int(candidate), int(trial)]).generate_state(2)
    return int(words[0]) << 32 | int(words[1])
