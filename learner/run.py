"""A learning run: configuration, the run folder, atomic checkpoints and resume.

The run folder holds ``config.json`` (the resolved configuration and policy space),
``evaluations.jsonl`` (one line per policy evaluation, written as each finishes),
``checkpoint.json`` and ``checkpoint.prev.json`` (the optimiser's whole state after each
iteration), ``curve.png`` (learning curve with 95 % bands) and ``summary.md``.

**Resume.** After a crash at any moment (``kill -9``, a battery change), :func:`run_learning` with
``resume=True`` loads the newest valid checkpoint, re-asks that iteration's batch (the optimiser
state includes its generator, so the batch is the same) and reuses every evaluation already in
``evaluations.jsonl`` for it, so no finished evaluation is lost. Damaged lines are quarantined,
not cut (:mod:`learner.records`); every record of a told iteration is checked against the
checkpoint's ledger, and a told evaluation no good record holds is evaluated again.

**Checkpoints** are JSON written to an exclusive temporary file, flushed, fsynced and renamed over
the old one (atomic on POSIX); the previous one is kept as ``checkpoint.prev.json``. Each carries
a format tag, the run's id (a digest of its configuration), the ledger of told evaluations
(``told``: each iteration's policies and scores) and a SHA-256 digest of its content; a corrupt or
foreign checkpoint is refused with a message and the previous good one is used.

**Budget.** A run never exceeds ``budget_evaluations``: it stops before a batch that would.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ers7.files import atomic_write
from ers7.validation import read_toml

from .errors import CheckpointError, ConfigError
from .evaluate import Evaluation, make_evaluator
from .optimiser import Optimiser, make_optimiser, optimiser_class, restore_optimiser
from .records import QUARANTINE_NAME, EvaluationLog, Entry, read_evaluations
from .space import PolicySpace
from .tasks import TaskSpec

__all__ = ["RunConfig", "RunResult", "load_config", "run_learning", "read_evaluations"]

CHECKPOINT_FORMAT = "ers7.learner.checkpoint"
RUN_FORMAT = "ers7.learner.run"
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
        cls = optimiser_class(self.optimiser)
        from .optimiser import build_options

        build_options(cls.Options, self.optimiser, self.optimiser_options)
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
    """Outcome of :func:`run_learning`: counts, the best observed policy and score, and the
    optimiser's incumbent."""

    run_dir: Path
    evaluations: int
    iterations: int
    best_policy: Mapping[str, float]
    best_score: float
    incumbent: Mapping[str, float]


# --- files -------------------------------------------------------------------------------------

# Every name the run writes; each must be a regular file when present (a folder there is refused).
_RUN_FILES = ("config.json", "evaluations.jsonl", QUARANTINE_NAME, "checkpoint.json", "checkpoint.prev.json",
              "curve.png", "summary.md")


def _check_folder(run_dir: Path) -> None:
    """Refuse a run folder whose file names are taken by something that is not a file."""
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError(f"run folder {run_dir} is not a folder")
    for name in _RUN_FILES:
        p = run_dir / name
        if (p.exists() or p.is_symlink()) and not p.is_file():
            kind = "a folder" if p.is_dir() else "not a regular file"
            raise ConfigError(f"{p} is {kind}; move it away and run again")


def _atomic_write(path: Path, text: str) -> None:
    try:
        atomic_write(path, text)
    except OSError as e:
        raise ConfigError(f"{path}: cannot write ({e.strerror})") from e


def _digest(payload: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


# What the optimiser was told, by iteration: [{"policy": {...}, "score": s}, ...] per candidate.
Told = dict[int, list[dict[str, Any]]]


def _write_checkpoint(run_dir: Path, run_id: str, iteration: int, opt: Optimiser, told: Told) -> None:
    payload = {"format": CHECKPOINT_FORMAT, "version": 2, "run_id": run_id, "iteration": iteration,
               "optimiser": opt.state(), "told": {str(k): v for k, v in sorted(told.items())}}
    doc = {**payload, "sha256": _digest(payload)}
    cur = run_dir / "checkpoint.json"
    if cur.exists():
        os.replace(cur, run_dir / "checkpoint.prev.json")
    _atomic_write(cur, json.dumps(doc))


def _read_told(doc: Mapping[str, Any], name: str) -> Told | None:
    """The checkpoint's ledger of told batches; None for a version-1 checkpoint (none kept)."""
    raw = doc.get("told")
    if raw is None:
        return None
    try:
        told = {int(k): [{"policy": {str(p): float(x) for p, x in c["policy"].items()}, "score": float(c["score"])}
                         for c in v] for k, v in raw.items()}
    except (AttributeError, KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{name}: malformed ledger of told evaluations ({e})") from e
    return told


def _read_checkpoint(path: Path, run_id: str) -> dict[str, Any]:
    """Parse and verify one checkpoint; raises :class:`CheckpointError` saying why not."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise CheckpointError(f"{path.name}: cannot read ({e.strerror})") from e
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CheckpointError(f"{path.name}: corrupt (not JSON: {e})") from e
    if not isinstance(doc, dict) or doc.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path.name}: not an ers7 learner checkpoint")
    digest = doc.pop("sha256", None)
    if digest != _digest(doc):
        raise CheckpointError(f"{path.name}: corrupt (content digest mismatch)")
    if doc.get("run_id") != run_id:
        raise CheckpointError(f"{path.name}: foreign (run {doc.get('run_id')!r}, this run is {run_id!r})")
    it = doc.get("iteration")
    if isinstance(it, bool) or not isinstance(it, int) or it < 0:
        raise CheckpointError(f"{path.name}: iteration = {it!r} is not an integer ≥ 0")
    return doc


def _load_checkpoint(run_dir: Path, run_id: str,
                     log: Callable[[str], None]) -> tuple[int, Optimiser, Told | None] | None:
    found = False
    errors = []
    for name in ("checkpoint.json", "checkpoint.prev.json"):
        path = run_dir / name
        if not path.exists():
            continue
        found = True
        try:
            doc = _read_checkpoint(path, run_id)
            told = _read_told(doc, name)
            opt = restore_optimiser(doc["optimiser"])
        except (CheckpointError, ConfigError) as e:
            log(f"refused {e}")
            errors.append(str(e))
            continue
        if errors:
            log(f"using the previous good checkpoint {name} (iteration {doc['iteration']})")
        return int(doc["iteration"]), opt, told
    if found:
        raise CheckpointError("no usable checkpoint in " + str(run_dir) + ": " + "; ".join(errors))
    return None


def _stored_run(run_dir: Path) -> dict[str, Any]:
    """``config.json`` of the run in ``run_dir``; raises :class:`ConfigError` naming the file."""
    path = run_dir / "config.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ConfigError(f"{path}: not a readable run ({e})") from e
    if not isinstance(doc, dict) or doc.get("format") != RUN_FORMAT or not isinstance(doc.get("config"), dict):
        raise ConfigError(f"{path}: not a run's config.json (format {RUN_FORMAT!r} expected)")
    return doc


def extend_budget(run_dir: str | Path, budget: int, log: Callable[[str], None] | None = None) -> tuple[int, int]:
    """Set the run in ``run_dir`` to ``budget`` policy evaluations before it is resumed; returns
    (old, new).  The run keeps its identity and its evaluations; ``config.json`` records each
    change in ``budget_history``.  Refused (:class:`ConfigError`, naming the value) below the
    evaluations already made, and for an optimiser that planned its search for the old budget
    (nevergrad's ``budget`` option): that needs a new run."""
    run_dir = Path(run_dir)
    doc = _stored_run(run_dir)
    config = RunConfig.from_mapping(doc["config"])
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ConfigError(f"--budget {budget!r}: must be an integer >= 1")
    old = config.budget_evaluations
    if budget == old:
        return old, budget
    loaded = _load_checkpoint(run_dir, doc.get("run_id", config.run_id()), log or _stderr)
    done = loaded[1].evaluations if loaded is not None else 0
    if budget < done:
        raise ConfigError(f"--budget {budget}: the run in {run_dir} has already made {done} evaluations; "
                          f"give at least {done}")
    planned = "budget" in {f.name for f in dataclasses.fields(optimiser_class(config.optimiser).Options)}
    if planned:
        raise ConfigError(f"--budget {budget}: optimiser {config.optimiser!r} planned its search for "
                          f"{config.optimiser_options.get('budget', old)} evaluations (its budget option); "
                          f"a different budget needs a new run")
    doc["config"] = dict(doc["config"], budget_evaluations=budget)
    doc["budget_history"] = [*doc.get("budget_history", [old]), budget]
    _atomic_write(run_dir / "config.json", json.dumps(doc, indent=2))
    return old, budget


def _reconcile(evlog: EvaluationLog, told: Told, seeds: Callable[[int, int], tuple[int, ...]],
               trials: int) -> tuple[dict[int, dict[int, list[Entry]]], list[tuple[int, int]]]:
    """Check every good record against the run: its trial seeds must be this run's, and a record
    of an iteration the optimiser was already told must carry the very policy and score it was
    told. Quarantines the rest (and duplicates), and returns (records of the iterations still to
    tell, by iteration and candidate; the told evaluations no record holds)."""
    bad: dict[Entry, str] = {}
    kept: dict[tuple[int, int], Entry] = {}
    pending: dict[int, dict[int, list[Entry]]] = {}
    for e in evlog.entries:
        ev = e.ev
        if len(ev.trial_seeds) != trials or ev.trial_seeds != seeds(ev.iteration, ev.candidate):
            bad[e] = (f"trial seeds {list(ev.trial_seeds)} are not this run's for iteration {ev.iteration} "
                      f"candidate {ev.candidate}")
            continue
        key = (ev.iteration, ev.candidate)
        if ev.iteration in told:
            batch = told[ev.iteration]
            if ev.candidate >= len(batch) or dict(ev.policy) != batch[ev.candidate]["policy"] \
                    or ev.score != batch[ev.candidate]["score"]:
                bad[e] = "policy or score differs from what the optimiser was told (edited?)"
            elif key in kept:
                bad[e] = f"duplicate of line {kept[key].line}"
            else:
                kept[key] = e
            continue
        pending.setdefault(ev.iteration, {}).setdefault(ev.candidate, []).append(e)
    evlog.quarantine(bad)
    missing = [(i, c) for i, batch in sorted(told.items()) for c in range(len(batch))
               if (i, c) not in kept]
    return pending, missing


def _match_batch(evlog: EvaluationLog, entries: Mapping[int, list[Entry]],
                 batch: list[Mapping[str, float]]) -> dict[int, Evaluation]:
    """The records of this iteration that hold the asked policy (one per candidate); the others
    are quarantined, so no candidate is left with two records."""
    done: dict[int, Evaluation] = {}
    bad: dict[Entry, str] = {}
    for c, es in entries.items():
        for e in es:
            if c >= len(batch) or dict(e.ev.policy) != dict(batch[c]):
                bad[e] = f"policy is not the one the optimiser asked for iteration {e.ev.iteration} candidate {c}"
            elif c in done:
                bad[e] = "duplicate of an earlier record of this candidate"
            else:
                done[c] = e.ev
    evlog.quarantine(bad)
    return done


# --- the run ------------------------------------------------------------------------------------


def _stderr(msg: str) -> None:
    print(f"ers7 learn: {msg}", file=sys.stderr)


def _refill(evaluator, evlog: EvaluationLog, told: Told, missing: list[tuple[int, int]],
            log: Callable[[str], None]) -> None:
    """Re-evaluate the told evaluations that no good record holds (cut, damaged or edited), with
    their own policy and trial seeds, so the folder again holds every one."""
    by_iter: dict[int, set[int]] = {}
    for i, c in missing:
        by_iter.setdefault(i, set()).add(c)
    log(f"re-evaluating {len(missing)} told evaluation(s) that no good record holds: "
        + ", ".join(f"iteration {i} candidate {c}" for i, c in missing))
    for i, cands in sorted(by_iter.items()):
        batch = [b["policy"] for b in told[i]]
        # the candidates that have a record are not run again: the evaluator reuses a placeholder
        done = {c: Evaluation(i, c, batch[c], (), (), told[i][c]["score"]) for c in range(len(batch)) if c not in cands}
        for ev in evaluator.evaluate(batch, i, done=done, on_result=evlog.append):
            if ev.candidate in cands and ev.score != told[i][ev.candidate]["score"]:
                log(f"iteration {i} candidate {ev.candidate} re-evaluated to {ev.score!r}, but the optimiser was "
                    f"told {told[i][ev.candidate]['score']!r}: the task is not deterministic")
    evlog.sync()


def run_learning(
    config: RunConfig,
    run_dir: str | Path,
    *,
    backend: str = "inline",
    robots: int = 1,
    resume: bool = False,
    progress: bool = True,
    log: Callable[[str], None] = _stderr,
) -> RunResult:
    """Run (or with ``resume`` continue) a learning run into ``run_dir``.

    Raises :class:`ConfigError` when ``run_dir`` already holds a run and ``resume`` is False, or
    holds another run's config; :class:`CheckpointError` when no checkpoint there is usable.
    """
    run_dir = Path(run_dir)
    run_id = config.run_id()
    space = config.resolved_space()
    cfg_path = run_dir / "config.json"
    _check_folder(run_dir)
    if resume:
        if not cfg_path.exists():
            raise ConfigError(f"--resume {run_dir}: no config.json there")
        # the run's identity is fixed when it starts: a budget extended since (extend_budget)
        # changes the config's digest but not the run its checkpoints belong to
        run_id = _stored_run(run_dir).get("run_id", run_id)
    elif cfg_path.exists():
        raise ConfigError(f"run folder {run_dir} already holds a run; use --resume {run_dir}")
    options = dict(config.optimiser_options)
    # nevergrad plans for a budget: default it to the run's, unless the config sets one.
    if "budget" in {f.name for f in dataclasses.fields(optimiser_class(config.optimiser).Options)}:
        options.setdefault("budget", config.budget_evaluations)
    if not resume:
        # a budget smaller than the optimiser's first batch runs nothing: say so before a folder is
        # made (a throwaway optimiser with the run's seed asks it; the run's own is built below)
        first = len(make_optimiser(config.optimiser, space, np.random.default_rng(config.seed), options).ask())
        if config.budget_evaluations < first:
            raise ConfigError(f"budget_evaluations = {config.budget_evaluations}: smaller than one batch of "
                              f"{config.optimiser} ({first} evaluations)")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"run folder {run_dir}: cannot create ({e.strerror})") from e
    if not resume:
        _atomic_write(cfg_path, json.dumps(
            {"format": RUN_FORMAT, "run_id": run_id, "config": config.to_json(), "space": space.to_json()},
            indent=2))

    loaded = _load_checkpoint(run_dir, run_id, log) if resume else None
    if loaded is None:
        iteration, told = 0, {}
        opt = make_optimiser(config.optimiser, space, np.random.default_rng(config.seed), options)
        _write_checkpoint(run_dir, run_id, iteration, opt, told)
    else:
        iteration, opt, told = loaded
        log(f"resumed at iteration {iteration} ({opt.evaluations} evaluations)")
        if told is None:
            log("the checkpoint predates the ledger of told evaluations: records of earlier iterations "
                "are not checked and a missing one is not re-evaluated")
            told = {}
    jsonl = run_dir / "evaluations.jsonl"

    from tqdm import tqdm

    # The bar's ETA reads the wall clock; that is display only and never reaches a result.
    bar = tqdm(total=config.budget_evaluations, initial=opt.evaluations, unit="eval",
               disable=not progress, file=sys.stderr, dynamic_ncols=True)
    current = math.nan
    with make_evaluator(backend, config.task, trials=config.trials_per_policy, run_seed=config.seed,
                        robots=robots) as evaluator, EvaluationLog(jsonl, log=log) as evlog:
        pending, missing = _reconcile(evlog, told, evaluator.seeds, config.trials_per_policy)
        if missing:
            _refill(evaluator, evlog, told, missing, log)

        def record(ev: Evaluation) -> None:
            evlog.append(ev)
            bar.update(1)

        try:
            while True:
                batch = opt.ask()
                if opt.evaluations + len(batch) > config.budget_evaluations:
                    break
                done = _match_batch(evlog, pending.pop(iteration, {}), batch)
                bar.update(len(done))
                evs = evaluator.evaluate(batch, iteration, done=done, on_result=record)
                scores = [e.score for e in evs]
                opt.tell(batch, scores)
                evlog.sync()
                told[iteration] = [{"policy": dict(p), "score": float(x)} for p, x in zip(batch, scores)]
                iteration += 1
                _write_checkpoint(run_dir, run_id, iteration, opt, told)
                current = float(np.mean(scores))
                best = opt.best()
                bar.set_postfix(iter=iteration, best=f"{best[1]:.4g}" if best else "-", current=f"{current:.4g}")
        finally:
            bar.close()

    evaluations = [e.ev for e in evlog.entries]
    best = opt.best()
    if best is None:
        raise ConfigError(f"budget_evaluations = {config.budget_evaluations}: smaller than one batch")
    result = RunResult(run_dir, opt.evaluations, iteration, best[0], best[1], opt.incumbent())
    from .report import write_curve, write_summary

    from .tasks import task_unit

    write_curve(run_dir / "curve.png", evaluations, title=f"{config.optimiser} on {config.task.name}",
                ylabel=task_unit(config.task.name))
    write_summary(run_dir / "summary.md", config, space, result, evaluations)
    return result
