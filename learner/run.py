"""A learning run: the loop of ask, evaluate, tell and checkpoint, and its resume.

:func:`run_learning` writes the run folder (:mod:`learner.folder`): ``config.json``,
``evaluations.jsonl`` (one line per policy evaluation, written as each finishes) and the
checkpoints after each iteration. It writes no report: its caller does, from the returned
:class:`~learner.config.RunResult` (``ers7 learn`` with :func:`learner.report.write_reports`).

**Resume.** After a crash at any moment (``kill -9``, a battery change), :func:`run_learning` with
``resume=True`` loads the newest valid checkpoint, re-asks that iteration's batch (the optimiser
state includes its generator, so the batch is the same) and reuses every evaluation already in
``evaluations.jsonl`` for it, so no finished evaluation is lost. Damaged lines are quarantined,
not cut (:mod:`learner.records`); every record of a told iteration is checked against the
checkpoint's ledger, and a told evaluation no good record holds is evaluated again.

**Budget.** A run never exceeds ``budget_evaluations``: it stops before a batch that would.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from .config import RunConfig, RunResult
from .errors import ConfigError
from .evaluate import Evaluation, make_evaluator
from .folder import (Told, changed_fields, check_folder, load_checkpoint, log_to_stderr, started_config, verify_run_folder,
                     write_checkpoint, write_config)
from .optimiser import make_optimiser, optimiser_class
from .records import EvaluationLog, Entry

__all__ = ["run_learning", "replay_incumbents", "optimiser_options"]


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


def optimiser_options(config: RunConfig) -> dict:
    """The options a run's optimiser is made with: the config's, and for an optimiser that plans
    for a budget (nevergrad's) the run's budget unless the config sets one."""
    options = dict(config.optimiser_options)
    if "budget" in {f.name for f in dataclasses.fields(optimiser_class(config.optimiser).Options)}:
        options.setdefault("budget", config.budget_evaluations)
    return options


def replay_incumbents(run_dir: str | Path, log: Callable[[str], None] = log_to_stderr) -> list[dict[str, float]]:
    """π₀ … π_n of a run: the policy its optimiser recommended (``incumbent``) before the first
    iteration and after each told one, by replaying the checkpoint's ledger into a fresh optimiser
    made as the run made its own (same seed, so the same batches).  Runs nothing.  Raises
    :class:`ConfigError` when the run has no ledger, or a replayed batch is not the one told (the
    optimiser's code changed since the run)."""
    from .folder import RunFolder

    folder = RunFolder.open(run_dir, log=log)
    config = folder.run_config()
    ck = folder.checkpoint
    if ck is None:
        return [dict(folder.space.to_dict(folder.space.initial))]
    if ck.told is None:
        raise ConfigError(f"{run_dir}: its checkpoint predates the ledger of told evaluations; cannot replay")
    opt = make_optimiser(config.optimiser, folder.space, np.random.default_rng(config.seed), optimiser_options(config))
    out = [dict(opt.incumbent())]
    for it in range(ck.iteration):
        told = ck.told.get(it)
        batch = opt.ask()
        if told is None or len(told) != len(batch) or any(
                not np.allclose(folder.space.to_vector(b), folder.space.to_vector(t["policy"]), rtol=0, atol=1e-9)
                for b, t in zip(batch, told)):
            raise ConfigError(f"{run_dir}: iteration {it} replays to another batch than the one told "
                              f"(has the optimiser's code changed since the run?)")
        opt.tell(batch, [t["score"] for t in told])
        out.append(dict(opt.incumbent()))
    return out


def run_learning(
    config: RunConfig,
    run_dir: str | Path,
    *,
    backend: str = "inline",
    robots: int = 1,
    resume: bool = False,
    progress: bool = True,
    log: Callable[[str], None] = log_to_stderr,
) -> RunResult:
    """Run (or with ``resume`` continue) a learning run into ``run_dir``; returns its
    :class:`RunResult`, from which the caller writes the reports
    (:func:`learner.report.write_reports`).

    Raises :class:`ConfigError` when ``run_dir`` already holds a run and ``resume`` is False, or
    holds another run's config; :class:`CheckpointError` when no checkpoint there is usable.
    """
    run_dir = Path(run_dir)
    run_id = config.run_id()
    space = config.resolved_space()
    cfg_path = run_dir / "config.json"
    check_folder(run_dir)
    if resume:
        if not cfg_path.exists():
            raise ConfigError(f"--resume {run_dir}: no config.json there")
        # the run's identity is fixed when it starts: a budget extended since (extend_budget)
        # changes the config's digest but not the run its checkpoints belong to; an edited
        # config.json, or a configuration other than the stored one, is refused before anything is written
        doc, _ = verify_run_folder(run_dir)
        if config.to_json() != doc["config"]:
            raise ConfigError(f"--resume {run_dir}: the configuration given differs from the run's: "
                              f"{changed_fields(config.to_json(), doc['config'], 'the run has')}")
        run_id, started = doc["run_id"], started_config(doc)
    elif cfg_path.exists():
        raise ConfigError(f"run folder {run_dir} already holds a run; use --resume {run_dir}")
    else:
        started = config.to_json()
    options = optimiser_options(config)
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
        write_config(run_dir, run_id, config, space)

    loaded = load_checkpoint(run_dir, run_id, log) if resume else None
    if loaded is None:
        iteration, told = 0, {}
        opt = make_optimiser(config.optimiser, space, np.random.default_rng(config.seed), options)
        write_checkpoint(run_dir, run_id, iteration, opt, told, started)
    else:
        iteration, opt, told = loaded.iteration, loaded.optimiser, loaded.told
        log(f"resumed at iteration {iteration} ({opt.evaluations} evaluations)")
        if told is None:
            log("the checkpoint predates the ledger of told evaluations: records of earlier iterations "
                "are not checked and a missing one is not re-evaluated")
            told = {}
    jsonl = run_dir / "evaluations.jsonl"

    from learner.progress import progress_bar

    # The bar's ETA reads the wall clock; that is display only and never reaches a result.  Off a
    # terminal it is one status line an iteration (learner.progress.StatusLines).
    bar = progress_bar(config.budget_evaluations, f"{run_dir.name} ({config.optimiser}, {config.task.name})",
                       "eval", initial=opt.evaluations, enabled=progress, prefix="ers7 learn: ")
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
                write_checkpoint(run_dir, run_id, iteration, opt, told, started)
                current = float(np.mean(scores))
                best = opt.best()
                bar.set_postfix(iter=iteration, best=f"{best[1]:.4g}" if best else "-", current=f"{current:.4g}")
        finally:
            bar.close()

    best = opt.best()
    if best is None:
        raise ConfigError(f"budget_evaluations = {config.budget_evaluations}: smaller than one batch")
    return RunResult(run_dir, opt.evaluations, iteration, best[0], best[1], opt.incumbent(), space,
                     tuple(e.ev for e in evlog.entries))
