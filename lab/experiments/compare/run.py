"""Running a comparison: every method's runs through the whole stack, each run's policies scored
again as it finishes; one command, one resumable run folder.

The run folder::

    experiment.json              the comparison as resolved, its id and run seed
    runs/<method>-<k>/           a learner run folder (``ers7 learn``) per run, with trials.jsonl:
                                 each trial's robot time, wall time and ground truth
    gaits/<method>-<k>.toml      a gait12 run's final incumbent as a gait file
    eval/initial/                the initial policy's cells (group 0)
    eval/<method>-<k>/           that run's checkpoints' cells (group = iterations done)
                                 (:mod:`lab.experiments.cells`), with trials.jsonl
    stages.json                  stages that finished, each with its wall time
    report/                      the tables, figures and summary (:mod:`lab.experiments.compare.report`)

**Order.** The initial policy's cells first, then run 0 of every method, each learned and then
evaluated, then run 1 of every method, ...: a partial run already compares every method.

**Resume.** Every stage is resumable on its own (a learner run as ``ers7 learn --resume``, cells as
:mod:`lab.experiments.cells`), so a ``kill -9`` anywhere loses only the evaluations in flight.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lab.experiments.cells import Cells
from lab.experiments.experiment_cli import experiment_run, open_run_folder
from lab.experiments.compare.schema import (GROUP_INITIAL, KIND, Comparison, derived_seed, load_comparison,
                                            open_comparison)
from lab.experiments.layered.stages import Stages
from lab.experiments.compare.results import checkpoints, run_name
from learner.cli import register_experiment_kind
from learner.folder import RunFolder
from learner.report import write_reports
from learner.run import replay_incumbents, run_learning

__all__ = ["run_comparison"]


def _stderr(msg: str) -> None:
    print(f"ers7 learn: {msg}", file=sys.stderr)


def run_comparison(comp: Comparison, run_dir: str | Path, *, backend: str = "inline", robots: int = 1,
                   resume: bool = False, progress: bool = True,
                   log: Callable[[str], None] = _stderr) -> Path:
    """Run (or with ``resume`` continue) the comparison into ``run_dir`` (module docstring);
    returns the folder.  Raises :class:`ConfigError` when ``run_dir`` holds a run and ``resume``
    is False, or another run."""
    from learner.progress import progress_bar
    from lab.experiments.tasks import export_gait_file

    run_dir = open_run_folder(run_dir, comp, kind=KIND, resume=resume, open_run=open_comparison)
    stages = Stages(run_dir)
    ev = comp.evaluation

    def mark(name: str, t0: float, info: dict[str, Any]) -> None:
        # wall time is bookkeeping for the summary only; a resumed stage adds its sessions up
        wall = float(stages.done.get(name, {}).get("wall_s_sessions", 0.0)) + (time.perf_counter() - t0)
        stages.mark(name, {**info, "wall_s_sessions": round(wall, 1)})

    def evaluate(name: str, folder: Path, seed: int, groups: list[tuple[int, dict[str, float]]]) -> None:
        if f"eval/{name}" in stages.done:
            return
        t0 = time.perf_counter()
        cells = Cells(folder, seed, comp.eval_task(str((folder / "trials.jsonl").resolve())), ev.cells,
                      backend=backend, robots=robots, log=log)
        bar = progress_bar(ev.cells * len(groups), f"eval {name}", "cell",
                           initial=min(cells.recorded(), ev.cells * len(groups)), enabled=progress,
                           per_update=True, prefix="ers7 learn: ")
        cells.bar = bar
        try:
            for group, policy in groups:
                cells.run(group, policy)
        finally:
            bar.close()
            cells.close()
        mark(f"eval/{name}", t0, {"groups": [g for g, _ in groups], "cells": ev.cells * len(groups)})

    if ev.initial:
        evaluate("initial", run_dir / "eval" / "initial", derived_seed(comp.seed, "eval/initial", 0),
                 [(GROUP_INITIAL, comp.initial_policy())])
    for method, k in comp.run_keys():
        name = run_name(method, k)
        sub = run_dir / "runs" / name
        if f"runs/{name}" not in stages.done:
            t0 = time.perf_counter()
            config = comp.run_config(method, k, trial_log=str((sub / "trials.jsonl").resolve()))
            log(f"{name}: {config.task.name} with {config.optimiser}, budget {config.budget_evaluations} "
                f"evaluations, seed {config.seed} -> {sub}")
            r = run_learning(config, sub, backend=backend, robots=robots, resume=(sub / "config.json").exists(),
                             progress=progress, log=log)
            write_reports(config, r)
            info = {"evaluations": r.evaluations, "iterations": r.iterations, "best_score": r.best_score}
            folder = RunFolder.open(sub, log=log)
            if folder.space.name == "gait12":
                gait = run_dir / "gaits" / f"{name}.toml"
                gait.parent.mkdir(exist_ok=True)
                export_gait_file(gait, folder, "incumbent", [f"final incumbent of comparison run {run_dir} ({name})"])
            mark(f"runs/{name}", t0, info)
        folder = RunFolder.open(sub, log=log)
        pis = replay_incumbents(sub, log=log)
        evaluate(name, run_dir / "eval" / name, derived_seed(comp.seed, f"eval/{method.label}", k),
                 [(i, pis[i]) for i in checkpoints(folder, ev.every_evaluations)])
    return run_dir


# --- ``ers7 learn EXPERIMENT`` -------------------------------------------------------------------


def _learn_compare(args: Any, experiment: Path | None, resume: Path | None) -> int:
    """``ers7 learn COMPARISON.toml`` / ``--resume RUN_DIR`` for a comparison."""
    from lab.experiments.compare.report import write_report
    from lab.experiments.compare.results import collect

    comp, run_dir, backend, progress = experiment_run(args, experiment, resume, what="a comparison",
                                                   load=load_comparison, open_run=open_comparison)
    run_comparison(comp, run_dir, backend=backend, robots=args.robots, resume=resume is not None, progress=progress)
    results = collect(run_dir)
    paths = write_report(run_dir, results)
    print(f"run folder: {run_dir}")
    for label, m in results["methods"].items():
        f = m["final"]
        if f:
            print(f"{label}: final incumbents {f['mean']:.4g} (95 % CI {f['low']:.4g} … {f['high']:.4g}) "
                  f"over {f['n']} cells of {len(m['runs'])} run(s)")
    print(f"summary: {paths['summary']}")
    return 0


register_experiment_kind(KIND, _learn_compare)
