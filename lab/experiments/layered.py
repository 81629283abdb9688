"""Layered learning as data (seed 000 §2.2): L1 learns a walk, L2 learns ball acquisition on that
walk, then the seed's evaluation; one command, one resumable run folder.

An experiment file (``experiments/chin-pinch.toml``, ``kind = "layered"``) declares each layer by
the seed's five fields -- ``F`` features, ``O`` outputs, ``T`` training examples, ``M`` learning
method, ``h`` the learned hypothesis -- as text, beside the settings that run it: L1's task,
optimiser and budget, one L1 run per gait (``[layers.L1.gaits.a]``, or ``from_gait = "l1_a"`` to
take a shipped gait as h1 instead of learning it), L2's task, optimiser, space and iterations, and
the ``[evaluation]``: the initial and the best learned policy, ``repeats`` evaluations of
``trials`` trials each with Welch's t-test; Fig 4, one ``trials``-trial evaluation of each
iteration's base policy (on ``curve_gaits``); the policy learned on ``transfer_from`` tried on
``transfer_to`` (Table 4).

The run folder::

    experiment.json              the experiment as resolved, its id and run seed
    l1/<gait>/                   a learner run folder (``ers7 learn``) per learned gait
    gaits/l1_<gait>.toml         h1 of that run: its incumbent as a gait file
    l2/<gait>/                   a learner run folder per gait: L2 on h1
    eval/<gait>/evaluations.jsonl  evaluation cells on that gait (the learner's record format)
    stages.json                  stages that finished (a cache: deleting it costs re-checks only)
    report/                      tables, Fig 4 and summary (:mod:`lab.experiments.chinpinch_report`)

**Seeds.** Each gait's L1 run, L2 run and evaluation take a seed derived from the run seed, the
stage and the gait's key (:func:`derived_seed`), unless the gait's table gives its L1 ``seed``.

**Resume.** Every stage is resumable on its own: the learner's run folders resume as
``ers7 learn --resume`` does, and an evaluation is cut into cells of ``chunk_trials`` trials (one
scenario each, one record in ``evaluations.jsonl``, appended and flushed as it finishes), so a
``kill -9`` anywhere loses only the cells in flight. A cell is identified by (group, chunk): the
group names what it evaluates (:data:`GROUP_CURVE` + iteration, :data:`GROUP_INITIAL` + repeat,
:data:`GROUP_LEARNED` + repeat, :data:`GROUP_TRANSFER` + repeat) and its trial seed is
``trial_seed(evaluation seed, group, chunk, 0)``; a record whose policy or seed is not the one
planned is quarantined and the cell runs again.

**Best learned policy** (``best = "curve"``): on a gait with a Fig 4 curve, the base policy of the
iteration ≥ 1 with the highest curve rate (the earliest of equals); elsewhere, and with
``best = "final"``, the final base policy π (seed 000's h2, "the final learned acquisition policy").

>>> derived_seed(7, "l2", "a") == derived_seed(7, "l2", "a") != derived_seed(7, "l2", "b")
True
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import sys
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ers7.errors import ConfigError
from ers7.files import atomic_write
from ers7.validation import read_toml
from learner.cli import register_experiment_kind
from learner.config import RunConfig
from learner.evaluate import Evaluation, make_evaluator
from learner.folder import RunFolder
from learner.records import EvaluationLog, read_evaluations
from learner.report import write_reports
from learner.run import run_learning
from learner.stats import mean_ci, welch_t_test, wilson_interval
from learner.tasks import TaskSpec, trial_seed
from runtime.motion import FIG7_INITIAL

__all__ = ["Layer", "GaitSource", "EvaluationPlan", "Experiment", "load_experiment", "open_run",
           "run_experiment", "collect_results", "base_policies", "pick_best", "derived_seed", "EXPERIMENT_FORMAT"]

EXPERIMENT_FORMAT = "ers7.experiment"
KIND = "layered"
GROUP_CURVE, GROUP_INITIAL, GROUP_LEARNED, GROUP_TRANSFER = 100, 1000, 2000, 3000
_STAGES = {"l1": 1, "l2": 2, "eval": 3}
_DESCRIPTIVE = ("F", "O", "T", "M", "h")
_TOP_KEYS = {"kind", "name", "description", "seed", "layers", "evaluation"}
_L1_KEYS = set(_DESCRIPTIVE) | {"task", "optimiser", "budget_evaluations", "trials_per_policy", "initial_gait",
                                "gaits"}
_L2_KEYS = set(_DESCRIPTIVE) | {"task", "optimiser", "space", "iterations"}
_GAIT_KEYS = {"seed", "from_gait"}
_EVAL_KEYS = {"trials", "chunk_trials", "repeats", "curve_gaits", "best", "transfer_from", "transfer_to"}


def derived_seed(run_seed: int, stage: str, gait: str) -> int:
    """The seed of one stage (``l1``, ``l2``, ``eval``) on one gait, from the run seed (0 … 2³¹−1)."""
    words = np.random.SeedSequence([int(run_seed), _STAGES[stage], *gait.encode()]).generate_state(1)
    return int(words[0]) >> 1


def _where(source: str, key: str, value: Any) -> str:
    return f"{source}: {key} = {value!r}"


def _check_keys(table: Mapping[str, Any], allowed: set[str], source: str, prefix: str) -> None:
    for k, v in table.items():
        if k not in allowed:
            raise ConfigError(f"{_where(source, prefix + k, v)}: unknown key; valid: {', '.join(sorted(allowed))}")


def _table(data: Mapping[str, Any], key: str, source: str, prefix: str) -> dict[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, Mapping):
        raise ConfigError(f"{_where(source, prefix + key, v)}: must be a table")
    return dict(v)


def _int(data: Mapping[str, Any], key: str, default: int, lo: int, source: str, prefix: str) -> int:
    v = data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(f"{_where(source, prefix + key, v)}: must be an integer ≥ {lo}")
    return v


def _text(data: Mapping[str, Any], source: str, prefix: str) -> dict[str, str]:
    out = {}
    for k in _DESCRIPTIVE:
        v = data.get(k, "")
        if not isinstance(v, str):
            raise ConfigError(f"{_where(source, prefix + k, v)}: must be text (seed 000 §2.2's {k})")
        out[k] = v
    return out


@dataclass(frozen=True)
class Layer:
    """One learned layer: the seed's F, O, T, M, h (text, in ``text``) and the learner run that
    makes it (task, optimiser, space overrides, trials per policy, budget in evaluations)."""

    name: str
    text: Mapping[str, str]
    task: Mapping[str, Any]
    optimiser: Mapping[str, Any]
    space: Mapping[str, Any]
    trials_per_policy: int
    budget_evaluations: int

    def run_config(self, seed: int, source: str, **task_params: Any) -> RunConfig:
        """The learner's configuration of this layer's run with ``seed`` (task params added).
        Raises :class:`ConfigError` naming the file and layer."""
        task = dict(self.task, **task_params)
        try:
            return RunConfig.from_mapping({
                "seed": seed, "budget_evaluations": self.budget_evaluations,
                "trials_per_policy": self.trials_per_policy, "description": f"layer {self.name}: {self.text['h']}",
                "task": task, "optimiser": dict(self.optimiser), "space": dict(self.space)})
        except ConfigError as e:
            raise ConfigError(f"{source}: [layers.{self.name}] {e}") from e


@dataclass(frozen=True)
class GaitSource:
    """Where gait ``key``'s h1 comes from: an L1 run (``from_gait`` empty; ``seed`` None derives
    it from the run seed) or a gait file (``from_gait``: a shipped name or an absolute path)."""

    key: str
    from_gait: str = ""
    seed: int | None = None


@dataclass(frozen=True)
class EvaluationPlan:
    """Seed 000's evaluation (module docstring): trials per evaluation, trials per cell, repeats
    for the t-test, the gaits with a Fig 4 curve, the best-policy rule and the transfer."""

    trials: int = 100
    chunk_trials: int = 10
    repeats: int = 5
    curve_gaits: tuple[str, ...] = ()
    best: str = "curve"
    transfer_from: str = ""
    transfer_to: tuple[str, ...] = ()

    @property
    def chunks(self) -> int:
        return self.trials // self.chunk_trials


@dataclass(frozen=True)
class Experiment:
    """A layered experiment (module docstring). Build with :func:`load_experiment` or
    :meth:`from_mapping`; :meth:`to_json` is what ``experiment.json`` keeps."""

    name: str
    description: str
    seed: int
    gaits: tuple[GaitSource, ...]
    l1: Layer
    l2: Layer
    iterations: int
    evaluation: EvaluationPlan
    initial_gait: str
    source: str = "<experiment>"

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "<experiment>",
                     base_dir: Path | None = None) -> Experiment:
        """Validate a parsed experiment file; every error names ``source``, the key and the value."""
        from runtime.motion import GAITS_DIR

        _check_keys(data, _TOP_KEYS, source, "")
        if data.get("kind") != KIND:
            raise ConfigError(f"{_where(source, 'kind', data.get('kind'))}: must be {KIND!r}")
        seed = _int(data, "seed", 0, 0, source, "")
        for k in ("name", "description"):
            if not isinstance(data.get(k, ""), str):
                raise ConfigError(f"{_where(source, k, data[k])}: must be text")
        layers = _table(data, "layers", source, "")
        _check_keys(layers, {"L1", "L2"}, source, "layers.")
        if set(layers) != {"L1", "L2"}:
            raise ConfigError(f"{source}: [layers] = {sorted(layers)!r}: needs [layers.L1] and [layers.L2]")
        raw1, raw2 = _table(layers, "L1", source, "layers."), _table(layers, "L2", source, "layers.")
        _check_keys(raw1, _L1_KEYS, source, "layers.L1.")
        _check_keys(raw2, _L2_KEYS, source, "layers.L2.")

        def gait_file(name: str, key: str) -> str:
            if not isinstance(name, str) or not name:
                raise ConfigError(f"{_where(source, key, name)}: must name a gait (shipped name or .toml path)")
            p = Path(name)
            if not p.suffix:
                if not (GAITS_DIR / f"{name}.toml").is_file():
                    shipped = ", ".join(sorted(q.stem for q in GAITS_DIR.glob("*.toml")))
                    raise ConfigError(f"{_where(source, key, name)}: not a shipped gait; shipped: {shipped}")
                return name
            if not p.is_absolute() and base_dir is not None:
                p = base_dir / p
            if not p.is_file():
                raise ConfigError(f"{_where(source, key, name)}: no such gait file ({p})")
            return str(p.resolve())

        initial_gait = gait_file(raw1.get("initial_gait", FIG7_INITIAL), "layers.L1.initial_gait")
        raw_gaits = _table(raw1, "gaits", source, "layers.L1.")
        if not raw_gaits:
            raise ConfigError(f"{source}: [layers.L1.gaits] is empty: name at least one gait, e.g. [layers.L1.gaits.a]")
        gaits = []
        for key, g in raw_gaits.items():
            pre = f"layers.L1.gaits.{key}."
            if not key.isidentifier():
                raise ConfigError(f"{_where(source, 'layers.L1.gaits', key)}: a gait key must be an identifier")
            if not isinstance(g, Mapping):
                raise ConfigError(f"{_where(source, pre[:-1], g)}: must be a table")
            _check_keys(g, _GAIT_KEYS, source, pre)
            fg = gait_file(g["from_gait"], pre + "from_gait") if "from_gait" in g else ""
            gseed = _int(g, "seed", 0, 0, source, pre) if "seed" in g else None
            if fg and gseed is not None:
                raise ConfigError(f"{_where(source, pre + 'seed', gseed)}: a gait taken from_gait is not learned")
            gaits.append(GaitSource(key, fg, gseed))
        keys = [g.key for g in gaits]

        def layer(name: str, raw: dict, budget: int, trials: int) -> Layer:
            pre = f"layers.{name}."
            task, opt = _table(raw, "task", source, pre), _table(raw, "optimiser", source, pre)
            if "name" not in task or "name" not in opt:
                raise ConfigError(f"{source}: [{pre}task] and [{pre}optimiser] each need a name")
            return Layer(name, _text(raw, source, pre), task, opt, _table(raw, "space", source, pre), trials, budget)

        l1 = layer("L1", raw1, _int(raw1, "budget_evaluations", 350, 1, source, "layers.L1."),
                   _int(raw1, "trials_per_policy", 1, 1, source, "layers.L1."))
        iterations = _int(raw2, "iterations", 8, 1, source, "layers.L2.")
        if iterations >= GROUP_INITIAL - GROUP_CURVE:
            raise ConfigError(f"{_where(source, 'layers.L2.iterations', iterations)}: must be < 900")
        opt2 = _table(raw2, "optimiser", source, "layers.L2.")
        if opt2.get("name") != "policy_gradient" or opt2.get("include_base") is not True:
            raise ConfigError(
                f"{_where(source, 'layers.L2.optimiser', opt2)}: Fig 4 evaluates each iteration's base policy, "
                f"so L2 must be policy_gradient with include_base = true (seed 000: the base is one of the t)")
        t = _int(opt2, "t", 15, 2, source, "layers.L2.optimiser.")
        l2 = layer("L2", raw2, iterations * t, 1)
        if "gait" in l2.task:
            raise ConfigError(f"{_where(source, 'layers.L2.task.gait', l2.task['gait'])}: L2 walks on each gait's "
                              f"h1 (seed 000 T2: 'the learned walk (h1) is used'); set gaits in [layers.L1.gaits]")

        ev = _table(data, "evaluation", source, "")
        _check_keys(ev, _EVAL_KEYS, source, "evaluation.")
        trials = _int(ev, "trials", 100, 1, source, "evaluation.")
        chunk = _int(ev, "chunk_trials", min(10, trials), 1, source, "evaluation.")
        if trials % chunk:
            raise ConfigError(f"{_where(source, 'evaluation.chunk_trials', chunk)}: must divide evaluation.trials "
                              f"= {trials}")
        repeats = _int(ev, "repeats", 5, 2, source, "evaluation.")
        if repeats >= GROUP_LEARNED - GROUP_INITIAL:
            raise ConfigError(f"{_where(source, 'evaluation.repeats', repeats)}: must be < 1000")

        def gait_list(key: str, default: list[str]) -> tuple[str, ...]:
            v = ev.get(key, default)
            if not isinstance(v, list) or any(g not in keys for g in v):
                raise ConfigError(f"{_where(source, 'evaluation.' + key, v)}: must list gaits of "
                                  f"[layers.L1.gaits] ({', '.join(keys)})")
            return tuple(v)

        best = ev.get("best", "curve")
        if best not in ("curve", "final"):
            raise ConfigError(f"{_where(source, 'evaluation.best', best)}: valid: curve, final")
        tf = ev.get("transfer_from", "")
        if tf and tf not in keys:
            raise ConfigError(f"{_where(source, 'evaluation.transfer_from', tf)}: not a gait of [layers.L1.gaits] "
                              f"({', '.join(keys)})")
        tt = gait_list("transfer_to", [k for k in keys if k != tf] if tf else [])
        if tt and not tf:
            raise ConfigError(f"{_where(source, 'evaluation.transfer_to', list(tt))}: needs evaluation.transfer_from")
        if tf in tt:
            raise ConfigError(f"{_where(source, 'evaluation.transfer_to', list(tt))}: lists transfer_from itself")
        plan = EvaluationPlan(trials, chunk, repeats, gait_list("curve_gaits", keys[:1]), best, tf, tt)
        exp = cls(str(data.get("name", "layered")), str(data.get("description", "")), seed, tuple(gaits), l1, l2,
                  iterations, plan, initial_gait, source)
        # Fail now, not hours in: both layers' learner configurations must be valid.
        exp.l1_config(gaits[0])
        exp.l2_config(gaits[0], FIG7_INITIAL)
        return exp

    # --- the learner runs ------------------------------------------------------------------------
    def l1_config(self, gait: GaitSource) -> RunConfig:
        """The L1 run of ``gait``: its task from :attr:`initial_gait` (the gait file's policy)."""
        from lab.experiments.tasks import gait_policy
        from runtime.motion import load_gait

        seed = gait.seed if gait.seed is not None else derived_seed(self.seed, "l1", gait.key)
        space = dict(self.l1.space)
        space.setdefault("initial", gait_policy(load_gait(_gait_path(self.initial_gait))))
        return dataclasses.replace(self.l1, space=space).run_config(seed, self.source)

    def l2_config(self, gait: GaitSource, h1: str) -> RunConfig:
        """The L2 run of ``gait`` walking on ``h1`` (a shipped name or a gait file path)."""
        return self.l2.run_config(derived_seed(self.seed, "l2", gait.key), self.source, gait=h1)

    def eval_task(self, h1: str) -> TaskSpec:
        """The task of one evaluation cell on gait ``h1``: L2's task with ``chunk_trials`` trials."""
        params = {k: v for k, v in self.l2.task.items() if k != "name"}
        params.update(trials=self.evaluation.chunk_trials, gait=h1)
        return TaskSpec(str(self.l2.task["name"]), params)

    def initial_policy(self) -> dict[str, float]:
        """L2's initial policy (the space with this experiment's overrides)."""
        space = self.l2_config(self.gaits[0], FIG7_INITIAL).resolved_space()
        return space.to_dict(space.initial)

    # --- identity --------------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """The experiment as data, with gait paths resolved; :meth:`from_mapping` reads it back."""
        l1 = {**self.l1.text, "task": dict(self.l1.task), "optimiser": dict(self.l1.optimiser),
              "budget_evaluations": self.l1.budget_evaluations, "trials_per_policy": self.l1.trials_per_policy,
              "initial_gait": self.initial_gait,
              "gaits": {g.key: ({"from_gait": g.from_gait} if g.from_gait else {})
                        | ({"seed": g.seed} if g.seed is not None else {}) for g in self.gaits}}
        if self.l1.space:
            l1["space"] = dict(self.l1.space)
        l2 = {**self.l2.text, "task": dict(self.l2.task), "optimiser": dict(self.l2.optimiser),
              "space": dict(self.l2.space), "iterations": self.iterations}
        e = self.evaluation
        ev = {"trials": e.trials, "chunk_trials": e.chunk_trials, "repeats": e.repeats,
              "curve_gaits": list(e.curve_gaits), "best": e.best, "transfer_to": list(e.transfer_to)}
        if e.transfer_from:
            ev["transfer_from"] = e.transfer_from
        return {"kind": KIND, "name": self.name, "description": self.description, "seed": self.seed,
                "layers": {"L1": l1, "L2": l2}, "evaluation": ev}

    def experiment_id(self) -> str:
        """A digest of :meth:`to_json`."""
        blob = json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def with_seed(self, seed: int) -> Experiment:
        """This experiment with another run seed."""
        return Experiment.from_mapping({**self.to_json(), "seed": seed}, self.source)


def _gait_path(name: str) -> Path:
    from runtime.motion import GAITS_DIR

    p = Path(name)
    return GAITS_DIR / f"{name}.toml" if not p.suffix else p


def load_experiment(path: str | Path) -> Experiment:
    """Read a layered experiment file; raises :class:`ConfigError` naming the file, key and value."""
    path = Path(path)
    data = read_toml(path, "experiment")
    return Experiment.from_mapping(data, str(path), path.parent)


def open_run(run_dir: str | Path) -> Experiment:
    """The experiment of the layered run in ``run_dir`` (its ``experiment.json``)."""
    path = Path(run_dir) / "experiment.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        data, exp_id = doc["experiment"], doc["id"]
        if doc.get("format") != EXPERIMENT_FORMAT:
            raise KeyError("format")
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"{path}: not a readable layered run ({e})") from e
    exp = Experiment.from_mapping(data, str(path))
    if exp.experiment_id() != exp_id:
        raise ConfigError(f"{path}: id = {exp_id!r} does not match its experiment ({exp.experiment_id()}): edited?")
    return exp


# --- the run -------------------------------------------------------------------------------------


def _stderr(msg: str) -> None:
    print(f"ers7 learn: {msg}", file=sys.stderr)


class _Stages:
    """``stages.json``: what finished, written atomically after each stage."""

    def __init__(self, run_dir: Path) -> None:
        self.path = run_dir / "stages.json"
        try:
            self.done = json.loads(self.path.read_text(encoding="utf-8")) if self.path.exists() else {}
            if not isinstance(self.done, dict):
                raise ValueError("not an object")
        except (OSError, ValueError) as e:
            raise ConfigError(f"{self.path}: unreadable ({e}); delete it and resume (stages are re-checked)") from e

    def mark(self, name: str, info: Mapping[str, Any]) -> None:
        self.done[name] = dict(info)
        atomic_write(self.path, json.dumps(self.done, indent=2, sort_keys=True))


def _h1(exp: Experiment, run_dir: Path, gait: GaitSource) -> str:
    """Gait ``gait``'s h1 as the task's ``gait`` value (a shipped name or an absolute path)."""
    return gait.from_gait or str((run_dir / "gaits" / f"l1_{gait.key}.toml").resolve())


def base_policies(l2_dir: Path) -> list[dict[str, float]]:
    """π₀ … π_n of a finished (or partial) L2 run: candidate 0 of each told iteration (the base,
    with ``include_base``) and the run's incumbent after the last."""
    folder = RunFolder.open(l2_dir)
    policy, _ = folder.policy("incumbent")
    told = folder.iterations
    base = {ev.iteration: dict(ev.policy) for ev in folder.evaluations if ev.candidate == 0 and ev.iteration < told}
    if sorted(base) != list(range(told)):
        raise ConfigError(f"{l2_dir}: base policies of iterations {sorted(set(range(told)) - set(base))} missing")
    return [base[i] for i in range(told)] + [dict(policy)]


class _Cells:
    """The evaluation cells of one gait: ``eval/<gait>/evaluations.jsonl``, the evaluator when
    one is needed, and a rate per group."""

    def __init__(self, exp: Experiment, run_dir: Path, gait: str, h1: str, *, backend: str, robots: int,
                 bar: Any, log: Callable[[str], None]) -> None:
        self.exp, self.gait, self.h1, self.bar = exp, gait, h1, bar
        self.seed = derived_seed(exp.seed, "eval", gait)
        folder = run_dir / "eval" / gait
        folder.mkdir(parents=True, exist_ok=True)
        self.log = EvaluationLog(folder / "evaluations.jsonl", log=log)
        self._backend, self._robots, self._evaluator = backend, robots, None

    def seeds(self, group: int, chunk: int) -> tuple[int, ...]:
        return (trial_seed(self.seed, group, chunk, 0),)

    def run(self, group: int, policy: Mapping[str, float]) -> list[Evaluation]:
        """Every cell of ``group`` with ``policy``, reusing the good records; returns them by chunk."""
        n = self.exp.evaluation.chunks
        done: dict[int, Evaluation] = {}
        bad = {}
        for e in self.log.entries:
            ev = e.ev
            if ev.iteration != group:
                continue
            if ev.candidate >= n or dict(ev.policy) != dict(policy) or ev.trial_seeds != self.seeds(group, ev.candidate):
                bad[e] = f"not the planned cell (group {group}, chunk {ev.candidate}): policy or seed differs"
            elif ev.candidate in done:
                bad[e] = "duplicate of an earlier record of this cell"
            else:
                done[ev.candidate] = ev
        self.log.quarantine(bad)
        if len(done) == n:
            return [done[c] for c in range(n)]
        if self._evaluator is None:
            self._evaluator = make_evaluator(self._backend, self.exp.eval_task(self.h1), trials=1,
                                             run_seed=self.seed, robots=self._robots)

        def record(ev: Evaluation) -> None:
            self.log.append(ev)
            self.bar.update(1)

        evs = self._evaluator.evaluate([dict(policy)] * n, group, done=done, on_result=record)
        self.log.sync()
        return evs

    def close(self) -> None:
        if self._evaluator is not None:
            self._evaluator.close()
        self.log.close()


def run_experiment(exp: Experiment, run_dir: str | Path, *, backend: str = "inline", robots: int = 1,
                   resume: bool = False, progress: bool = True,
                   log: Callable[[str], None] = _stderr) -> dict[str, Any]:
    """Run (or with ``resume`` continue) the layered experiment into ``run_dir``: every L1 run,
    every L2 run, then the evaluation; returns :func:`collect_results`. Raises
    :class:`ConfigError` when ``run_dir`` holds a run and ``resume`` is False, or another run."""
    from tqdm import tqdm

    from lab.experiments.tasks import export_gait_file

    run_dir = Path(run_dir)
    meta = run_dir / "experiment.json"
    if resume:
        if not meta.exists():
            raise ConfigError(f"--resume {run_dir}: no experiment.json there")
        if open_run(run_dir).experiment_id() != exp.experiment_id():
            raise ConfigError(f"--resume {run_dir}: holds another experiment")
    elif run_dir.exists() and any(run_dir.iterdir()):
        raise ConfigError(f"run folder {run_dir} is not empty; use --resume {run_dir} to continue its run")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"run folder {run_dir}: cannot create ({e.strerror})") from e
    if not resume:
        atomic_write(meta, json.dumps({"format": EXPERIMENT_FORMAT, "kind": KIND, "id": exp.experiment_id(),
                                       "source": exp.source, "experiment": exp.to_json()}, indent=2))
    stages = _Stages(run_dir)

    def learn(name: str, config: RunConfig, sub: Path) -> None:
        if name in stages.done:
            return
        log(f"{name}: {config.task.name} with {config.optimiser}, budget {config.budget_evaluations} "
            f"evaluations, seed {config.seed} -> {sub}")
        r = run_learning(config, sub, backend=backend, robots=robots, resume=(sub / "config.json").exists(),
                         progress=progress, log=log)
        write_reports(config, r)
        info = {"run_dir": str(sub.relative_to(run_dir)), "evaluations": r.evaluations, "iterations": r.iterations,
                "best_score": r.best_score}
        if name.startswith("l1/"):
            gait = run_dir / "gaits" / f"l1_{name[3:]}.toml"
            export_gait_file(gait, RunFolder.open(sub, log=log), "incumbent",
                             [f"h1 of layered run {run_dir} (gait {name[3:]})"])
            info["gait_file"] = str(gait.relative_to(run_dir))
        stages.mark(name, info)

    (run_dir / "gaits").mkdir(exist_ok=True)
    for g in exp.gaits:
        if not g.from_gait:
            learn(f"l1/{g.key}", exp.l1_config(g), run_dir / "l1" / g.key)
    for g in exp.gaits:
        learn(f"l2/{g.key}", exp.l2_config(g, _h1(exp, run_dir, g)), run_dir / "l2" / g.key)

    ev = exp.evaluation
    total = sum(ev.chunks * (2 * ev.repeats + (exp.iterations + 1 if g.key in ev.curve_gaits else 0))
                for g in exp.gaits) + ev.chunks * ev.repeats * len(ev.transfer_to)
    bar = tqdm(total=total, unit="cell", desc="evaluation", disable=not progress, file=sys.stderr,
               dynamic_ncols=True)
    try:
        initial = exp.initial_policy()
        best: dict[str, dict[str, float]] = {}
        for g in exp.gaits:
            cells = _Cells(exp, run_dir, g.key, _h1(exp, run_dir, g), backend=backend, robots=robots, bar=bar,
                           log=log)
            try:
                bar.update(sum(1 for _ in cells.log.entries))
                pis = base_policies(run_dir / "l2" / g.key)
                rates = []
                if g.key in ev.curve_gaits:
                    for i, pi in enumerate(pis):
                        rates.append(_rate(cells.run(GROUP_CURVE + i, pi)))
                best[g.key] = pick_best(pis, rates, ev.best)[1]
                for r in range(ev.repeats):
                    cells.run(GROUP_INITIAL + r, initial)
                for r in range(ev.repeats):
                    cells.run(GROUP_LEARNED + r, best[g.key])
            finally:
                cells.close()
        for key in ev.transfer_to:
            g = next(x for x in exp.gaits if x.key == key)
            cells = _Cells(exp, run_dir, key, _h1(exp, run_dir, g), backend=backend, robots=robots, bar=bar, log=log)
            try:
                for r in range(ev.repeats):
                    cells.run(GROUP_TRANSFER + r, best[ev.transfer_from])
            finally:
                cells.close()
    finally:
        bar.close()
    stages.mark("evaluation", {"cells": total})
    return collect_results(run_dir)


def _rate(evs: list[Evaluation]) -> float:
    return float(sum(e.score for e in evs) / len(evs))


def pick_best(pis: list[dict[str, float]], rates: list[float], rule: str) -> tuple[int, dict[str, float]]:
    """(iteration, policy) of the best learned policy: the highest curve rate among iterations ≥ 1
    (the earliest of equals) when ``rule`` is "curve" and there is a curve, else the final π."""
    if rule == "curve" and len(rates) == len(pis) and len(pis) > 1:
        i = max(range(1, len(pis)), key=lambda k: (rates[k], -k))
        return i, pis[i]
    return len(pis) - 1, pis[-1]


# --- results -------------------------------------------------------------------------------------


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _summary(evs_by_repeat: list[list[Evaluation]], chunk: int) -> dict[str, Any]:
    """Rates of one policy's repeated evaluations: per repeat, pooled, Wilson and t intervals."""
    rates = [_rate(evs) for evs in evs_by_repeat]
    caps = sum(round(e.score * chunk) for evs in evs_by_repeat for e in evs)
    n = sum(len(evs) * chunk for evs in evs_by_repeat)
    m, lo, hi = mean_ci(rates) if rates else (math.nan, math.nan, math.nan)
    return {"rates": rates, "captures": caps, "trials": n, "rate": caps / n if n else None,
            "wilson95": list(wilson_interval(caps, n)) if n else None,
            "mean_ci95": [_finite(lo), _finite(hi)] if rates else None}


def _ttest(a: list[float], b: list[float]) -> dict[str, Any] | None:
    if len(a) < 2 or len(b) < 2:
        return None
    with warnings.catch_warnings():  # identical samples: no variance, p undefined (None below)
        warnings.simplefilter("ignore", RuntimeWarning)
        r = welch_t_test(a, b)
    return {"test": "Welch two-sample t-test, two-sided", "statistic": _finite(r.statistic),
            "p_value": _finite(r.p_value), "df": _finite(r.df), "mean_difference": _finite(r.mean_difference),
            "n_a": len(a), "n_b": len(b)}


def collect_results(run_dir: str | Path) -> dict[str, Any]:
    """Everything the layered run in ``run_dir`` has measured so far, read from its folder (runs
    nothing): per gait its h1, L2 run, Fig 4 curve, initial and learned evaluations and t-test,
    and the transfer; a part not yet run is None. Raises :class:`ConfigError` for a folder that
    holds no layered run."""
    run_dir = Path(run_dir)
    exp = open_run(run_dir)
    stages = _Stages(run_dir).done
    ev = exp.evaluation
    n = ev.chunks

    def groups(gait: str) -> dict[int, dict[int, Evaluation]]:
        path = run_dir / "eval" / gait / "evaluations.jsonl"
        out: dict[int, dict[int, Evaluation]] = {}
        if path.exists():
            seed = derived_seed(exp.seed, "eval", gait)
            for e in read_evaluations(path):
                if e.trial_seeds == (trial_seed(seed, e.iteration, e.candidate, 0),) and e.candidate < n:
                    out.setdefault(e.iteration, {}).setdefault(e.candidate, e)
        return out

    def complete(gs: dict[int, dict[int, Evaluation]], gid: int, policy: Mapping[str, float] | None):
        cells = gs.get(gid, {})
        if len(cells) < n or (policy is not None and any(dict(c.policy) != dict(policy) for c in cells.values())):
            return None
        return [cells[c] for c in range(n)]

    def repeated(gs, base: int, policy) -> dict[str, Any] | None:
        reps = [complete(gs, base + r, policy) for r in range(ev.repeats)]
        done = [r for r in reps if r is not None]
        if not done:
            return None
        out = _summary(done, ev.chunk_trials)
        out["policy"] = dict(policy) if policy is not None else dict(done[0][0].policy)
        out["repeats_done"] = len(done)
        return out

    initial = exp.initial_policy()
    result: dict[str, Any] = {"format": "ers7.layered.results", "run_dir": str(run_dir), "name": exp.name,
                              "experiment_id": exp.experiment_id(), "seed": exp.seed,
                              "evaluation": {"trials": ev.trials, "chunk_trials": ev.chunk_trials,
                                             "repeats": ev.repeats, "best": ev.best,
                                             "transfer_from": ev.transfer_from},
                              "layers": {k: dict(getattr(exp, k.lower()).text) for k in ("L1", "L2")},
                              "initial_policy": initial, "gaits": {}, "transfer": None,
                              "finished": "evaluation" in stages}
    best: dict[str, dict[str, float]] = {}
    for g in exp.gaits:
        l1 = stages.get(f"l1/{g.key}")
        l2 = stages.get(f"l2/{g.key}")
        gr: dict[str, Any] = {"h1": g.from_gait or (l1 or {}).get("gait_file"),
                              "h1_source": "shipped gait" if g.from_gait else "L1 run",
                              "l1": l1, "l2": l2, "curve": None, "best": None, "initial": None, "learned": None,
                              "t_test": None}
        result["gaits"][g.key] = gr
        if l2 is None:
            continue
        pis = base_policies(run_dir / "l2" / g.key)
        gr["l2"] = {**l2, "final_policy": pis[-1]}
        gs = groups(g.key)
        rates: list[float] = []
        if g.key in ev.curve_gaits:
            curve = []
            for i, pi in enumerate(pis):
                cells = complete(gs, GROUP_CURVE + i, pi)
                if cells is None:
                    break
                s = _summary([cells], ev.chunk_trials)
                curve.append({"iteration": i, "policy": pi, "captures": s["captures"], "trials": s["trials"],
                              "rate": s["rate"], "wilson95": s["wilson95"]})
                rates.append(s["rate"])
            gr["curve"] = curve
            if len(curve) < len(pis):
                continue  # the best is not known until the curve is whole
        i, pol = pick_best(pis, rates, ev.best)
        best[g.key] = pol
        gr["best"] = {"iteration": i, "policy": pol, "rule": ev.best if rates else "final"}
        gr["initial"] = repeated(gs, GROUP_INITIAL, initial)
        gr["learned"] = repeated(gs, GROUP_LEARNED, pol)
        if gr["initial"] and gr["learned"]:
            gr["t_test"] = _ttest(gr["learned"]["rates"], gr["initial"]["rates"])
    if ev.transfer_from and ev.transfer_from in best:
        tr: dict[str, Any] = {"from": ev.transfer_from, "policy": best[ev.transfer_from], "to": {}}
        for key in ev.transfer_to:
            s = repeated(groups(key), GROUP_TRANSFER, best[ev.transfer_from])
            native = result["gaits"][key]["learned"]
            tr["to"][key] = {"transferred": s, "native": native,
                             "t_test": _ttest(s["rates"], native["rates"]) if s and native else None}
        result["transfer"] = tr
    return result


# --- ``ers7 learn EXPERIMENT`` -------------------------------------------------------------------


def _learn_layered(args: Any, experiment: Path | None, resume: Path | None) -> int:
    """``ers7 learn EXPERIMENT.toml`` / ``--resume RUN_DIR`` for a layered experiment."""
    from lab.experiments.chinpinch_report import write_report

    for flag, value in (("--task", args.task), ("--optimiser", args.optimiser), ("--budget", args.budget),
                        ("--trials", args.trials)):
        if value is not None:
            raise ConfigError(f"{flag} {value!r}: does not apply to a layered experiment (edit its TOML)")
    if args.task_option or args.optimiser_option:
        raise ConfigError("--task-option/--optimiser-option: do not apply to a layered experiment (edit its TOML)")
    if args.robots < 1:
        raise ConfigError(f"--robots = {args.robots}: must be ≥ 1")
    if resume is not None:
        exp, run_dir = open_run(resume), resume
    else:
        exp = load_experiment(experiment)
        if args.seed is not None:
            exp = exp.with_seed(args.seed)
        run_dir = args.run_dir or Path("runs") / f"{exp.name}-{exp.experiment_id()}"
    backend = args.backend or ("process" if args.robots > 1 else "inline")
    progress = not args.no_progress and sys.stderr.isatty()
    results = run_experiment(exp, run_dir, backend=backend, robots=args.robots, resume=resume is not None,
                             progress=progress)
    paths = write_report(run_dir, results)
    print(f"run folder: {run_dir}")
    for key, g in results["gaits"].items():
        ini, lrn, t = g["initial"], g["learned"], g["t_test"]
        if not (ini and lrn):
            continue
        p = f", Welch t-test p = {t['p_value']:.3g}" if t and t["p_value"] is not None else ""
        print(f"gait {key}: capture rate before {ini['rate']:.0%} ({ini['captures']}/{ini['trials']}), "
              f"after {lrn['rate']:.0%} ({lrn['captures']}/{lrn['trials']}){p}")
    print(f"curve: {paths['curve']}")
    print(f"summary: {paths['summary']}")
    return 0


register_experiment_kind(KIND, _learn_layered)
