"""The run folder: its files, its atomic checkpoints, and :class:`RunFolder`, a finished or
interrupted run opened for reading.

A run folder holds ``config.json`` (format ``ers7.learner.run``: the run's id, the resolved
configuration and policy space, and ``budget_history`` once :func:`extend_budget` changed the
budget), ``evaluations.jsonl`` (one record per policy evaluation, :mod:`learner.records`),
``checkpoint.json`` and ``checkpoint.prev.json`` (the optimiser's whole state after each
iteration), and the reports ``curve.png`` and ``summary.md`` (:mod:`learner.report`).

**Checkpoints** are JSON written to an exclusive temporary file, flushed, fsynced and renamed over
the old one (atomic on POSIX); the previous one is kept as ``checkpoint.prev.json``. Each carries
a format tag, the run's id (a digest of its configuration), the ledger of told evaluations
(``told``: each iteration's policies and scores) and a SHA-256 digest of its content; a corrupt or
foreign checkpoint is refused with a message and the previous good one is used.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ers7.files import atomic_write

from .config import RunConfig
from .errors import CheckpointError, ConfigError
from .evaluate import Evaluation
from .optimiser import Optimiser, optimiser_class, restore_optimiser
from .records import QUARANTINE_NAME, read_evaluations
from .space import PolicySpace

__all__ = ["RunFolder", "Checkpoint", "Told", "extend_budget", "verify_run_folder", "started_config", "CHECKPOINT_FORMAT", "RUN_FORMAT"]

CHECKPOINT_FORMAT = "ers7.learner.checkpoint"
RUN_FORMAT = "ers7.learner.run"

# Every name the run writes; each must be a regular file when present (a folder there is refused).
RUN_FILES = ("config.json", "evaluations.jsonl", QUARANTINE_NAME, "checkpoint.json", "checkpoint.prev.json",
             "curve.png", "summary.md")

# What the optimiser was told, by iteration: [{"policy": {...}, "score": s}, ...] per candidate.
Told = dict[int, list[dict[str, Any]]]


def check_folder(run_dir: Path) -> None:
    """Refuse a run folder whose file names are taken by something that is not a file."""
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError(f"run folder {run_dir} is not a folder")
    for name in RUN_FILES:
        p = run_dir / name
        if (p.exists() or p.is_symlink()) and not p.is_file():
            kind = "a folder" if p.is_dir() else "not a regular file"
            raise ConfigError(f"{p} is {kind}; move it away and run again")


def write_file(path: Path, text: str) -> None:
    """Write ``path`` atomically; raises :class:`ConfigError` naming it when that fails."""
    try:
        atomic_write(path, text)
    except OSError as e:
        raise ConfigError(f"{path}: cannot write ({e.strerror})") from e


def _digest(payload: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def write_config(run_dir: Path, run_id: str, config: RunConfig, space: PolicySpace) -> None:
    """Write a new run's ``config.json``."""
    write_file(run_dir / "config.json", json.dumps(
        {"format": RUN_FORMAT, "run_id": run_id, "config": config.to_json(), "space": space.to_json()}, indent=2))


def read_config(run_dir: Path) -> dict[str, Any]:
    """``config.json`` of the run in ``run_dir``; raises :class:`ConfigError` naming the file."""
    path = run_dir / "config.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ConfigError(f"{path}: no readable run ({e})") from e
    if not isinstance(doc, dict) or doc.get("format") != RUN_FORMAT or not isinstance(doc.get("config"), dict):
        raise ConfigError(f"{path}: not a run's config.json (format {RUN_FORMAT!r} expected)")
    return doc


def write_checkpoint(run_dir: Path, run_id: str, iteration: int, opt: Optimiser, told: Told,
                     started: Mapping[str, Any] | None = None) -> None:
    """Write the checkpoint after ``iteration`` iterations, keeping the last as ``checkpoint.prev.json``.
    ``started``: the configuration the run started with (:func:`started_config`), kept so that a
    resume can name the field an edited ``config.json`` changed (version 3)."""
    payload = {"format": CHECKPOINT_FORMAT, "version": 2 if started is None else 3, "run_id": run_id,
               "iteration": iteration, "optimiser": opt.state(), "told": {str(k): v for k, v in sorted(told.items())}}
    if started is not None:
        payload["config"] = dict(started)
    doc = {**payload, "sha256": _digest(payload)}
    cur = run_dir / "checkpoint.json"
    if cur.exists():
        os.replace(cur, run_dir / "checkpoint.prev.json")
    write_file(cur, json.dumps(doc))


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


def _read_checkpoint(path: Path, run_id: str | None) -> dict[str, Any]:
    """Parse and verify one checkpoint (of run ``run_id``; None: of any run); raises
    :class:`CheckpointError` saying why not."""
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
    if run_id is not None and doc.get("run_id") != run_id:
        raise CheckpointError(f"{path.name}: foreign (run {doc.get('run_id')!r}, this run is {run_id!r})")
    it = doc.get("iteration")
    if isinstance(it, bool) or not isinstance(it, int) or it < 0:
        raise CheckpointError(f"{path.name}: iteration = {it!r} is not an integer ≥ 0")
    return doc


@dataclass(frozen=True)
class Checkpoint:
    """A run's newest usable checkpoint: the ``iteration`` to ask next, the restored
    ``optimiser`` and the ledger of ``told`` evaluations (None for a version-1 checkpoint)."""

    iteration: int
    optimiser: Optimiser
    told: Told | None


def load_checkpoint(run_dir: Path, run_id: str, log: Callable[[str], None]) -> Checkpoint | None:
    """The newest usable checkpoint of run ``run_id`` in ``run_dir`` (``checkpoint.json``, else
    ``checkpoint.prev.json``, each refusal told to ``log``); None when there is none yet. Raises
    :class:`CheckpointError` naming each file's fault when there are some and none is usable."""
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
        return Checkpoint(int(doc["iteration"]), opt, told)
    if found:
        raise CheckpointError("no usable checkpoint in " + str(run_dir) + ": " + "; ".join(errors))
    return None


def log_to_stderr(msg: str) -> None:
    """The default ``log`` of a run: one ``ers7 learn:`` line on stderr."""
    print(f"ers7 learn: {msg}", file=sys.stderr)


def started_config(doc: Mapping[str, Any]) -> dict[str, Any]:
    """The configuration a run started with, from its ``config.json`` document: the stored one with
    the budget it started with (``budget_history[0]``; :func:`extend_budget` changes only that)."""
    config = dict(doc["config"])
    history = doc.get("budget_history")
    if isinstance(history, list) and history:
        config["budget_evaluations"] = history[0]
    return config


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a.b": leaf, "c.0": leaf}`` for nested mappings and lists (the field names a refused
    resume reports)."""
    if isinstance(value, (Mapping, list)):
        out: dict[str, Any] = {}
        items = value.items() if isinstance(value, Mapping) else enumerate(value)
        for k, v in items:
            out.update(_flat(v, f"{prefix}{k}."))
        return out if out else {prefix[:-1]: value}
    return {prefix[:-1]: value}


def changed_fields(stored: Mapping[str, Any], started: Mapping[str, Any], then: str = "the run started with") -> str:
    """``"seed = 5 (the run started with 0); ..."`` for each field that differs."""
    now, was = _flat(stored), _flat(started)
    parts = [f"{k} = {json.dumps(now.get(k, '(missing)'))} ({then} "
             f"{json.dumps(was.get(k, '(missing)'))})" for k in sorted(set(now) | set(was)) if now.get(k) != was.get(k)]
    return "; ".join(parts)


def _checkpoint_identities(run_dir: Path) -> list[tuple[str, Mapping[str, Any] | None]]:
    """(run id, started configuration or None before version 3) of each checkpoint whose content
    digest holds, newest first (a damaged one is refused later, by :func:`load_checkpoint`)."""
    out = []
    for name in ("checkpoint.json", "checkpoint.prev.json"):
        try:
            doc = _read_checkpoint(run_dir / name, None)
        except CheckpointError:
            continue
        if isinstance(doc.get("run_id"), str):
            config = doc.get("config")
            out.append((doc["run_id"], config if isinstance(config, Mapping) else None))
    return out


def verify_run_folder(run_dir: str | Path) -> tuple[dict[str, Any], RunConfig]:
    """Open the run in ``run_dir`` for a resume, refusing one whose ``config.json`` was edited since
    it started: (its document, its validated configuration).

    The run id is the digest of the configuration the run started with
    (:meth:`RunConfig.run_id`).  The configuration stored now (with its starting budget,
    :func:`started_config`) must digest to ``config.json``'s run id, that id must be a checkpoint's
    (when there is a sound one), the budget must be the last of ``budget_history``, and the stored
    policy space must be the configuration's.  Raises :class:`ConfigError` (exit 2) naming each
    changed field, from the checkpoint's copy of the starting configuration (version 3
    checkpoints), else naming the run id and the digest.  A foreign checkpoint beside a sound one
    is left to :func:`load_checkpoint` (refused, the sound one used).  Reads only: a refused resume
    touches nothing."""
    run_dir = Path(run_dir)
    doc = read_config(run_dir)
    path = run_dir / "config.json"
    started = started_config(doc)
    try:
        config = RunConfig.from_mapping(started)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e} (edited since the run started?)") from e
    stored_id, digest = doc.get("run_id"), config.run_id()
    checkpoints = _checkpoint_identities(run_dir)
    copy = {run_id: cfg for run_id, cfg in reversed(checkpoints)}  # the newest of each id wins
    what = ""
    if digest != stored_id:
        if copy.get(stored_id) is not None:
            what = changed_fields(started, copy[stored_id])
        elif digest in copy:
            what = f"run_id = {json.dumps(stored_id)} (its configuration's digest and checkpoint say {json.dumps(digest)})"
        what = what or f"its configuration digests to {digest}, not to the run id {stored_id}"
    elif checkpoints and stored_id not in copy and checkpoints[0][1] is not None:
        # config and run id edited together: the checkpoints still say what the run started with
        what = changed_fields(started, checkpoints[0][1]) + f" (its checkpoints belong to run {checkpoints[0][0]})"
    if what:
        raise ConfigError(f"{path} was edited since the run started: {what}; restore it, or start a new run")
    history = doc.get("budget_history")
    if isinstance(history, list) and history and doc["config"].get("budget_evaluations") != history[-1]:
        raise ConfigError(f"{path} was edited since the run started: budget_evaluations = "
                          f"{json.dumps(doc['config'].get('budget_evaluations'))} (its budget_history ends at "
                          f"{json.dumps(history[-1])}); change a budget with --budget, or restore it")
    space = config.resolved_space().to_json()
    if doc.get("space") != space:
        what = changed_fields({"space": doc.get("space")}, {"space": space}, "the configuration resolves it to") or "space"
        raise ConfigError(f"{path} was edited since the run started: {what}; restore it, or start a new run")
    return doc, config


def extend_budget(run_dir: str | Path, budget: int, log: Callable[[str], None] | None = None) -> tuple[int, int]:
    """Set the run in ``run_dir`` to ``budget`` policy evaluations before it is resumed; returns
    (old, new).  The run keeps its identity and its evaluations; ``config.json`` records each
    change in ``budget_history``.  Refused (:class:`ConfigError`, naming the value) below the
    evaluations already made, and for an optimiser that planned its search for the old budget
    (nevergrad's ``budget`` option): that needs a new run."""
    run_dir = Path(run_dir)
    doc, started = verify_run_folder(run_dir)
    config = dataclasses.replace(started, budget_evaluations=doc["config"].get("budget_evaluations",
                                                                                started.budget_evaluations))
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ConfigError(f"--budget {budget!r}: must be an integer >= 1")
    old = config.budget_evaluations
    if budget == old:
        return old, budget
    loaded = load_checkpoint(run_dir, doc.get("run_id", config.run_id()), log or log_to_stderr)
    done = loaded.optimiser.evaluations if loaded is not None else 0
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
    write_file(run_dir / "config.json", json.dumps(doc, indent=2))
    return old, budget


@dataclass(frozen=True)
class RunFolder:
    """A run folder opened for reading (by :meth:`open`): its ``path``, its ``run_id`` (fixed when
    the run started), ``config`` (``config.json``'s configuration as stored, the form
    :meth:`RunConfig.to_json` gives; :meth:`run_config` validates it), the resolved ``space``, its
    newest usable ``checkpoint`` (None before the first) and its ``evaluations`` in file order.

    >>> RunFolder.open("no-such-run")
    Traceback (most recent call last):
    ...
    ers7.errors.ConfigError: no-such-run/config.json: no readable run (...)
    """

    path: Path
    run_id: str
    config: Mapping[str, Any]
    space: PolicySpace
    checkpoint: Checkpoint | None
    evaluations: tuple[Evaluation, ...]

    @classmethod
    def open(cls, path: str | Path, *, log: Callable[[str], None] = log_to_stderr) -> RunFolder:
        """Read the run in ``path``; a refused checkpoint is told to ``log``. Raises
        :class:`ConfigError` naming the file for an unreadable ``config.json`` or a damaged line
        of ``evaluations.jsonl``, :class:`CheckpointError` when no checkpoint there is usable."""
        path = Path(path)
        doc = read_config(path)
        try:
            run_id, space = str(doc["run_id"]), PolicySpace.from_json(doc["space"])
        except (KeyError, TypeError, ConfigError) as e:
            raise ConfigError(f"{path / 'config.json'}: no readable run ({e})") from e
        return cls(path, run_id, doc["config"], space, load_checkpoint(path, run_id, log),
                   tuple(read_evaluations(path / "evaluations.jsonl")))

    @property
    def iterations(self) -> int:
        """Iterations told to the optimiser so far (0 before the first checkpoint)."""
        return 0 if self.checkpoint is None else self.checkpoint.iteration

    def run_config(self) -> RunConfig:
        """The stored configuration, validated (its task must be registered: this builds it)."""
        return RunConfig.from_mapping(self.config)

    def policy(self, which: str = "incumbent") -> tuple[dict[str, float], float | None]:
        """The ``incumbent`` (what the optimiser recommends: π for policy gradient) or ``best``
        (highest observed score) policy, and its score (None for the incumbent). Raises
        :class:`ConfigError` for a bad ``which`` or a run with nothing to give yet."""
        if which not in ("incumbent", "best"):
            raise ConfigError(f"--which {which!r}: valid: incumbent, best")
        if self.checkpoint is None:
            raise ConfigError(f"{self.path}: no checkpoint yet")
        if which == "incumbent":
            return dict(self.checkpoint.optimiser.incumbent()), None
        best = self.checkpoint.optimiser.best()
        if best is None:
            raise ConfigError(f"{self.path}: nothing evaluated yet, so no best policy")
        return dict(best[0]), best[1]
