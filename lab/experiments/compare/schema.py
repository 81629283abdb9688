"""Comparisons as data: learning methods on one robot task, several runs each, then every run's
policies scored again (seeds 001, 002, 003 on the robot).

A comparison file (``experiments/gait-compare.toml``, ``kind = "compare"``) names one learner
task (``[task]``, optional ``[space]`` overrides or ``initial_gait`` for a gait12 task), the
methods (``[methods.LABEL]``: each an optimiser's table, ``name`` and options), how many
``runs`` each makes with the same ``budget_evaluations`` and ``trials_per_policy``, and the
``[evaluation]``: each run's incumbent re-scored after the iteration where ``every_evaluations``
more evaluations are spent (and at the run's end), and the initial policy once, each with
``cells`` trials of the task (``[evaluation.task]`` overrides the task's options for them: an
acquisition trial of 10 catches, say).  The run is :mod:`lab.experiments.compare.run`, what it
measured :mod:`lab.experiments.compare.results`.

**Seeds.** Run ``k`` of method ``m`` learns with :func:`derived_seed` (run seed, ``m``, ``k``);
its evaluation cells, and the initial policy's, take seeds derived the same way under "eval".

>>> derived_seed(7, "policy_gradient", 0) != derived_seed(7, "policy_gradient", 1)
True
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ers7.errors import ConfigError
from ers7.validation import read_toml
# the file-reading helpers every experiment schema shares (errors naming file, key and value)
from lab.experiments.layered.schema import EXPERIMENT_FORMAT, _gait_path, _int, _table, _where
from learner.config import RunConfig
from learner.tasks import TaskSpec

__all__ = ["Comparison", "Method", "EvaluationPlan", "load_comparison", "open_comparison", "derived_seed", "KIND",
           "GROUP_INITIAL"]

KIND = "compare"
GROUP_INITIAL = 0  # the initial policy's cells; a run's checkpoint after iteration i is group i + 1
_TOP_KEYS = {"kind", "name", "description", "seed", "runs", "budget_evaluations", "trials_per_policy",
             "initial_gait", "task", "space", "methods", "evaluation", "seed_paper"}
_EVAL_KEYS = {"cells", "every_evaluations", "task", "initial"}


def derived_seed(run_seed: int, method: str, run: int | str) -> int:
    """The seed of run ``run`` of ``method`` (or of its evaluation: ``method`` "eval/LABEL"), 0 … 2³¹−1."""
    words = np.random.SeedSequence([int(run_seed), *method.encode(), 0, *str(run).encode()]).generate_state(1)
    return int(words[0]) >> 1


def _keeps_log(task: Mapping[str, Any]) -> bool:
    """Whether the task keeps a trial log (the robot tasks do; the abstract ones have no robot time)."""
    return TaskSpec(str(task["name"])).accepts("trial_log")


@dataclass(frozen=True)
class Method:
    """One learning method: its ``label`` (the table's key) and its optimiser table."""

    label: str
    optimiser: Mapping[str, Any]


@dataclass(frozen=True)
class EvaluationPlan:
    """Each run's incumbent re-scored every ``every_evaluations`` (0: only at the end) with
    ``cells`` trials of the task (its options overridden by ``task``), and the initial policy
    once when ``initial``."""

    cells: int = 10
    every_evaluations: int = 0
    task: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    initial: bool = True


@dataclass(frozen=True)
class Comparison:
    """A comparison (module docstring). Build with :func:`load_comparison` or
    :meth:`from_mapping`; :meth:`to_json` is what ``experiment.json`` keeps."""

    name: str
    description: str
    seed: int
    runs: int
    budget_evaluations: int
    trials_per_policy: int
    task: Mapping[str, Any]
    space: Mapping[str, Any]
    methods: tuple[Method, ...]
    evaluation: EvaluationPlan
    initial_gait: str = ""
    seed_paper: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    source: str = "<comparison>"

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "<comparison>") -> Comparison:
        """Validate a parsed comparison file; every error names ``source``, the key and the value."""
        from runtime.motion import GAITS_DIR

        for k, v in data.items():
            if k not in _TOP_KEYS:
                raise ConfigError(f"{_where(source, k, v)}: unknown key; valid: {', '.join(sorted(_TOP_KEYS))}")
        if data.get("kind") != KIND:
            raise ConfigError(f"{_where(source, 'kind', data.get('kind'))}: must be {KIND!r}")
        for k in ("name", "description", "initial_gait"):
            if not isinstance(data.get(k, ""), str):
                raise ConfigError(f"{_where(source, k, data[k])}: must be text")
        initial_gait = str(data.get("initial_gait", ""))
        if initial_gait and not _gait_path(initial_gait).is_file():
            shipped = ", ".join(sorted(q.stem for q in GAITS_DIR.glob("*.toml")))
            raise ConfigError(f"{_where(source, 'initial_gait', initial_gait)}: no such gait; shipped: {shipped}")
        task = _table(data, "task", source)
        if "name" not in task:
            raise ConfigError(f"{source}: [task] needs a name")
        raw_methods = _table(data, "methods", source)
        if not raw_methods:
            raise ConfigError(f"{source}: [methods] is empty: name at least one, e.g. [methods.policy_gradient]")
        methods = []
        for label, opt in raw_methods.items():
            if not isinstance(opt, Mapping) or "name" not in opt:
                raise ConfigError(f"{_where(source, 'methods.' + label, opt)}: must be an optimiser table with a name")
            if not label.replace("-", "_").isidentifier():
                raise ConfigError(f"{_where(source, 'methods', label)}: a method label must be an identifier")
            methods.append(Method(label, dict(opt)))
        ev = _table(data, "evaluation", source)
        for k, v in ev.items():
            if k not in _EVAL_KEYS:
                raise ConfigError(f"{_where(source, 'evaluation.' + k, v)}: unknown key; "
                                  f"valid: {', '.join(sorted(_EVAL_KEYS))}")
        initial = ev.get("initial", True)
        if not isinstance(initial, bool):
            raise ConfigError(f"{_where(source, 'evaluation.initial', initial)}: must be true or false")
        plan = EvaluationPlan(_int(ev, "cells", 10, 1, source, "evaluation."),
                              _int(ev, "every_evaluations", 0, 0, source, "evaluation."),
                              _table(ev, "task", source, "evaluation."), initial)
        if "name" in plan.task:
            raise ConfigError(f"{_where(source, 'evaluation.task.name', plan.task['name'])}: the evaluation scores "
                              f"the learning task ({task['name']!r}); [evaluation.task] only overrides its options")
        seed_paper = _table(data, "seed_paper", source)
        comp = cls(str(data.get("name", KIND)), str(data.get("description", "")), _int(data, "seed", 0, 0, source),
                   _int(data, "runs", 2, 1, source), _int(data, "budget_evaluations", 350, 1, source),
                   _int(data, "trials_per_policy", 1, 1, source), task, _table(data, "space", source),
                   tuple(methods), plan, initial_gait, seed_paper, source)
        # Fail now, not hours in: every method's learner configuration must be valid.
        for m in comp.methods:
            comp.run_config(m, 0)
        comp.eval_task("")
        return comp

    # --- the learner runs ------------------------------------------------------------------------
    def space_table(self) -> dict[str, Any]:
        """The ``[space]`` overrides, with ``initial_gait``'s policy as the initial one when given."""
        space = dict(self.space)
        if self.initial_gait:
            from lab.experiments.tasks import gait_policy
            from runtime.motion import load_gait

            policy = gait_policy(load_gait(_gait_path(self.initial_gait)))
            names = self._task_space_names()
            # seed 004's spaces hold the trot without its skew (the task holds that): the gait's other values
            space.setdefault("initial", {k: v for k, v in policy.items() if k in names})
        return space

    def _task_space_names(self) -> set[str]:
        """The parameter names of the learning task's space (the task built once, then closed)."""
        task = TaskSpec(str(self.task["name"]), {k: v for k, v in self.task.items() if k != "name"}).build()
        try:
            return set(task.space.names)
        finally:
            close = getattr(task, "close", None)
            if close is not None:
                close()

    def run_config(self, method: Method, run: int, trial_log: str = "") -> RunConfig:
        """The learner's configuration of run ``run`` of ``method``, its trials' costs and ground
        truth appended to ``trial_log`` (empty: none; the path is not part of the comparison's
        identity, and a resumed run takes the path it is given)."""
        task = dict(self.task, **({"trial_log": trial_log} if trial_log and _keeps_log(self.task) else {}))
        try:
            return RunConfig.from_mapping({
                "seed": derived_seed(self.seed, method.label, run), "budget_evaluations": self.budget_evaluations,
                "trials_per_policy": self.trials_per_policy, "description": f"{self.name}: {method.label} run {run}",
                "task": task, "optimiser": dict(method.optimiser), "space": self.space_table()})
        except ConfigError as e:
            raise ConfigError(f"{self.source}: [methods.{method.label}] {e}") from e

    def eval_task(self, trial_log: str) -> TaskSpec:
        """The task of one evaluation cell: the learning task with ``[evaluation.task]``'s options,
        appending its trials' ground truth to ``trial_log`` (empty: none)."""
        params = {k: v for k, v in self.task.items() if k != "name"}
        params.update(self.evaluation.task)
        if trial_log and _keeps_log(self.task):
            params["trial_log"] = trial_log
        try:
            return TaskSpec(str(self.task["name"]), params)
        except ConfigError as e:
            raise ConfigError(f"{self.source}: [evaluation.task] {e}") from e

    def initial_policy(self) -> dict[str, float]:
        space = self.run_config(self.methods[0], 0).resolved_space()
        return space.to_dict(space.initial)

    def run_keys(self) -> list[tuple[Method, int]]:
        """Every (method, run) in the order they run: run 0 of each method, then run 1, ..."""
        return [(m, k) for k in range(self.runs) for m in self.methods]

    # --- identity --------------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        e = self.evaluation
        out = {"kind": KIND, "name": self.name, "description": self.description, "seed": self.seed,
               "runs": self.runs, "budget_evaluations": self.budget_evaluations,
               "trials_per_policy": self.trials_per_policy, "task": dict(self.task), "space": dict(self.space),
               "methods": {m.label: dict(m.optimiser) for m in self.methods},
               "evaluation": {"cells": e.cells, "every_evaluations": e.every_evaluations, "task": dict(e.task),
                              "initial": e.initial}}
        if self.initial_gait:
            out["initial_gait"] = self.initial_gait
        if self.seed_paper:
            out["seed_paper"] = dict(self.seed_paper)
        return out

    def experiment_id(self) -> str:
        blob = json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def with_seed(self, seed: int) -> Comparison:
        return dataclasses.replace(self, seed=_int({"seed": seed}, "seed", 0, 0, self.source, "--seed "))


def load_comparison(path: str | Path) -> Comparison:
    """Read a comparison file; raises :class:`ConfigError` naming the file, key and value."""
    path = Path(path)
    return Comparison.from_mapping(read_toml(path, "experiment"), str(path))


def open_comparison(run_dir: str | Path) -> Comparison:
    """The comparison of the run in ``run_dir`` (its ``experiment.json``)."""
    path = Path(run_dir) / "experiment.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        data, exp_id = doc["experiment"], doc["id"]
        if doc.get("format") != EXPERIMENT_FORMAT or doc.get("kind") != KIND:
            raise KeyError("format or kind")
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"{path}: not a readable comparison run ({e})") from e
    comp = Comparison.from_mapping(data, str(path))
    if comp.experiment_id() != exp_id:
        raise ConfigError(f"{path}: id = {exp_id!r} does not match its experiment ({comp.experiment_id()}): edited?")
    return comp
