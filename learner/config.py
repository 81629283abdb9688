"""A learning run's values: what to run (:class:`RunConfig`, read from an experiment file by
:func:`load_config`) and what came out (:class:`RunResult`, returned by
:func:`learner.run.run_learning`).

A run's identity is its configuration: :meth:`RunConfig.run_id` is a digest of
:meth:`RunConfig.to_json`, the form ``config.json`` stores (:mod:`learner.folder`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ers7.validation import read_toml

from .errors import ConfigError
from .evaluate import Evaluation
from .optimiser import build_options, optimiser_class
from .space import PolicySpace
from .tasks import TaskSpec

__all__ = ["RunConfig", "RunResult", "load_config"]

_TOP_KEYS = ("seed", "budget_evaluations", "trials_per_policy", "task", "optimiser", "space", "description")
_SPACE_KEYS = ("initial", "epsilon", "bounds")


@dataclass(frozen=True)
class RunConfig:
    """What to learn and how: ``task`` (name and parameters), ``optimiser`` name and
    ``optimiser_options``, ``space`` overrides (``initial``/``epsilon``/``bounds`` tables),
    ``budget_evaluations`` (≥ 1), ``trials_per_policy`` (≥ 1) and the run ``seed`` (≥ 0).

    Validates on construction: unknown names list the valid ones, bad values raise
    :class:`ConfigError` naming key and value.
    """

    task: TaskSpec
    optimiser: str
    optimiser_options: Mapping[str, Any] = field(default_factory=dict)
    space: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    budget_evaluations: int = 350
    trials_per_policy: int = 1
    seed: int = 0
    description: str = ""

    def __post_init__(self) -> None:
        for key, lo in (("budget_evaluations", 1), ("trials_per_policy", 1), ("seed", 0)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ConfigError(f"{key} = {v!r}: must be an integer ≥ {lo}")
        for key in self.space:
            if key not in _SPACE_KEYS:
                raise ConfigError(f"space.{key} = {self.space[key]!r}: unknown key; valid: {', '.join(_SPACE_KEYS)}")
        object.__setattr__(self, "optimiser_options", dict(self.optimiser_options))
        object.__setattr__(self, "space", {k: dict(v) for k, v in self.space.items()})
        # Fail now, not after the first robot trial: name, options and space must all be valid.
        build_options(optimiser_class(self.optimiser).Options, self.optimiser, self.optimiser_options)
        self.resolved_space()

    def resolved_space(self) -> PolicySpace:
        """The task's space with this config's overrides applied (builds the task once)."""
        task = self.task.build()
        try:
            return task.space.with_overrides(**self.space)
        finally:
            close = getattr(task, "close", None)
            if close is not None:
                close()

    def to_json(self) -> dict[str, Any]:
        """JSON-ready form; :meth:`from_mapping` inverts it."""
        return {
            "seed": self.seed,
            "budget_evaluations": self.budget_evaluations,
            "trials_per_policy": self.trials_per_policy,
            "description": self.description,
            "task": {"name": self.task.name, **self.task.params},
            "optimiser": {"name": self.optimiser, **self.optimiser_options},
            "space": self.space,
        }

    def run_id(self) -> str:
        """A digest of the configuration: checkpoints of other runs carry another id."""
        blob = json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> RunConfig:
        """Build from a TOML/JSON table; unknown keys are refused naming key and value."""
        for key in data:
            if key not in _TOP_KEYS:
                raise ConfigError(f"config key {key!r} = {data[key]!r}: unknown; valid: {', '.join(_TOP_KEYS)}")
        task = dict(data.get("task") or {})
        opt = dict(data.get("optimiser") or {})
        if "name" not in task:
            raise ConfigError("config: [task] needs a name")
        if "name" not in opt:
            raise ConfigError("config: [optimiser] needs a name")
        tname, oname = task.pop("name"), opt.pop("name")
        kw = {k: data[k] for k in ("seed", "budget_evaluations", "trials_per_policy", "description") if k in data}
        return cls(TaskSpec(str(tname), task), str(oname), opt, dict(data.get("space") or {}), **kw)


def load_config(path: str | Path) -> RunConfig:
    """Read a TOML experiment config (see ``experiments/``); raises :class:`ConfigError`."""
    data = read_toml(path, "config")
    try:
        return RunConfig.from_mapping(data)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from e


@dataclass(frozen=True)
class RunResult:
    """Outcome of :func:`~learner.run.run_learning`: the run folder, counts, the best observed
    policy and score, the optimiser's incumbent, the space searched and ``records``, the run's
    evaluations as ``evaluations.jsonl`` holds them when the run returns (what the reports of
    :func:`learner.report.write_reports` draw)."""

    run_dir: Path
    evaluations: int
    iterations: int
    best_policy: Mapping[str, float]
    best_score: float
    incumbent: Mapping[str, float]
    space: PolicySpace
    records: tuple[Evaluation, ...]
