"""A learning run: configuration, the run folder, atomic checkpoints and resume.

The run folder holds ``config.json`` (the resolved configuration and policy space),
``evaluations.jsonl`` (one line per policy evaluation, written as each finishes),
``checkpoint.json`` and ``checkpoint.prev.json`` (the optimiser's whole state after each
iteration), ``curve.png`` (learning curve with 95 % bands) and ``summary.md``.

**Resume.** After a crash at any moment (``kill -9``, a battery change), :func:`run_learning` with
``resume=True`` loads the newest valid checkpoint, re-asks that iteration's batch (the optimiser
state includes its generator, so the batch is the same) and reuses every evaluation already in
``evaluations.jsonl`` for it, so no finished evaluation is lost. A truncated last line is cut.

**Checkpoints** are JSON written to a temporary file, flushed, fsynced and renamed over the old
one (atomic on POSIX); the previous one is kept as ``checkpoint.prev.json``. Each carries a
format tag, the run's id (a digest of its configuration) and a SHA-256 digest of its content; a
corrupt or foreign checkpoint is refused with a message and the previous good one is used.

**Budget.** A run never exceeds ``budget_evaluations``: it stops before a batch that would.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CheckpointError, ConfigError
from .evaluate import Evaluation, make_evaluator
from .optimiser import Optimiser, make_optimiser, optimiser_class, restore_optimiser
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
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise ConfigError(f"config {path}: {e.strerror}") from e
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config {path}: not valid TOML: {e}") from e
    return RunConfig.from_mapping(data)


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


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    # fsync the directory so the rename itself survives a power cut.
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _digest(payload: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _write_checkpoint(run_dir: Path, run_id: str, iteration: int, opt: Optimiser) -> None:
    payload = {"format": CHECKPOINT_FORMAT, "version": 1, "run_id": run_id, "iteration": iteration,
               "optimiser": opt.state()}
    doc = {**payload, "sha256": _digest(payload)}
    cur = run_dir / "checkpoint.json"
    if cur.exists():
        os.replace(cur, run_dir / "checkpoint.prev.json")
    _atomic_write(cur, json.dumps(doc))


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
    return doc


def _load_checkpoint(run_dir: Path, run_id: str, log: Callable[[str], None]) -> tuple[int, Optimiser] | None:
    found = False
    errors = []
    for name in ("checkpoint.json", "checkpoint.prev.json"):
        path = run_dir / name
        if not path.exists():
            continue
        found = True
        try:
            doc = _read_checkpoint(path, run_id)
            opt = restore_optimiser(doc["optimiser"])
        except (CheckpointError, ConfigError) as e:
            log(f"refused {e}")
            errors.append(str(e))
            continue
        if errors:
            log(f"using the previous good checkpoint {name} (iteration {doc['iteration']})")
        return int(doc["iteration"]), opt
    if found:
        raise CheckpointError("no usable checkpoint in " + str(run_dir) + ": " + "; ".join(errors))
    return None


def read_evaluations(path: Path, *, repair: bool = False) -> list[Evaluation]:
    """All complete records of an ``evaluations.jsonl``. A damaged tail (a line cut by a crash)
    is dropped, and with ``repair`` cut from the file."""
    if not path.exists():
        return []
    out: list[Evaluation] = []
    good_bytes = 0
    with open(path, "rb") as f:
        for raw in f:
            if not raw.endswith(b"\n"):
                break
            try:
                out.append(Evaluation.from_json(json.loads(raw)))
            except (ValueError, KeyError, TypeError):
                break
            good_bytes += len(raw)
    if repair and good_bytes != path.stat().st_size:
        with open(path, "r+b") as f:
            f.truncate(good_bytes)
    return out


# --- the run ------------------------------------------------------------------------------------


def _stderr(msg: str) -> None:
    print(f"ers7 learn: {msg}", file=sys.stderr)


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
    if resume:
        if not cfg_path.exists():
            raise ConfigError(f"--resume {run_dir}: no config.json there")
    elif cfg_path.exists():
        raise ConfigError(f"run folder {run_dir} already holds a run; use --resume {run_dir}")
    run_dir.mkdir(parents=True, exist_ok=True)
    if not resume:
        _atomic_write(cfg_path, json.dumps(
            {"format": RUN_FORMAT, "run_id": run_id, "config": config.to_json(), "space": space.to_json()},
            indent=2))

    loaded = _load_checkpoint(run_dir, run_id, log) if resume else None
    if loaded is None:
        iteration = 0
        options = dict(config.optimiser_options)
        # nevergrad plans for a budget: default it to the run's, unless the config sets one.
        if "budget" in {f.name for f in dataclasses.fields(optimiser_class(config.optimiser).Options)}:
            options.setdefault("budget", config.budget_evaluations)
        opt = make_optimiser(config.optimiser, space, np.random.default_rng(config.seed), options)
        _write_checkpoint(run_dir, run_id, iteration, opt)
    else:
        iteration, opt = loaded
        log(f"resumed at iteration {iteration} ({opt.evaluations} evaluations)")
    jsonl = run_dir / "evaluations.jsonl"
    cache: dict[int, dict[int, Evaluation]] = {}
    for ev in read_evaluations(jsonl, repair=True):
        if ev.iteration >= iteration:
            cache.setdefault(ev.iteration, {})[ev.candidate] = ev

    from tqdm import tqdm

    # The bar's ETA reads the wall clock; that is display only and never reaches a result.
    bar = tqdm(total=config.budget_evaluations, initial=opt.evaluations, unit="eval",
               disable=not progress, file=sys.stderr, dynamic_ncols=True)
    current = math.nan
    with make_evaluator(backend, config.task, trials=config.trials_per_policy, run_seed=config.seed,
                        robots=robots) as evaluator, open(jsonl, "a", encoding="utf-8") as out:

        def record(ev: Evaluation) -> None:
            out.write(json.dumps(ev.to_json()) + "\n")
            out.flush()
            bar.update(1)

        try:
            while True:
                batch = opt.ask()
                if opt.evaluations + len(batch) > config.budget_evaluations:
                    break
                done = cache.pop(iteration, {})
                bar.update(sum(1 for c in done if c < len(batch)))
                evs = evaluator.evaluate(batch, iteration, done=done, on_result=record)
                scores = [e.score for e in evs]
                opt.tell(batch, scores)
                out.flush()
                os.fsync(out.fileno())
                iteration += 1
                _write_checkpoint(run_dir, run_id, iteration, opt)
                current = float(np.mean(scores))
                best = opt.best()
                bar.set_postfix(iter=iteration, best=f"{best[1]:.4g}" if best else "-", current=f"{current:.4g}")
        finally:
            bar.close()

    evaluations = read_evaluations(jsonl)
    best = opt.best()
    if best is None:
        raise ConfigError(f"budget_evaluations = {config.budget_evaluations}: smaller than one batch")
    result = RunResult(run_dir, opt.evaluations, iteration, best[0], best[1], opt.incumbent())
    from .report import write_curve, write_summary

    write_curve(run_dir / "curve.png", evaluations, title=f"{config.optimiser} on {config.task.name}")
    write_summary(run_dir / "summary.md", config, space, result, evaluations)
    return result
