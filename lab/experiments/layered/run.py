"""Running a layered experiment: L1 learns a walk, L2 learns ball acquisition on that walk, then
the seed's evaluation; one command, one resumable run folder.

The run folder::

    experiment.json              the experiment as resolved, its id and run seed
    l1/<gait>/                   a learner run folder (``ers7 learn``) per learned gait
    gaits/l1_<gait>.toml         h1 of that run: its incumbent as a gait file
    l2/<gait>/                   a learner run folder per gait: L2 on h1
    eval/<gait>/evaluations.jsonl  evaluation cells on that gait (the learner's record format)
    stages.json                  stages that finished (a cache: deleting it costs re-checks only)
    report/                      the reproduction report: tables, Fig 4 and summary
                                 (:mod:`lab.experiments.chinpinch_report`)

**Resume.** Every stage is resumable on its own: the learner's run folders resume as
``ers7 learn --resume`` does, and an evaluation is cut into cells of ``chunk_trials`` trials (one
scenario each, one record in ``evaluations.jsonl``, appended and flushed as it finishes), so a
``kill -9`` anywhere loses only the cells in flight (:mod:`lab.experiments.cells`). A cell's
group names what it evaluates (``GROUP_CURVE`` + iteration, ``GROUP_INITIAL`` + repeat,
``GROUP_LEARNED`` + repeat, ``GROUP_TRANSFER`` + repeat); its trial seed is
``trial_seed(evaluation seed, group, chunk, 0)``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lab.experiments.cells import Cells
from lab.experiments.experiment_cli import experiment_run, open_run_folder
from lab.experiments.layered.results import base_policies, collect_results, pick_best, rate
from lab.experiments.layered.schema import (GROUP_CURVE, GROUP_INITIAL, GROUP_LEARNED,
                                            GROUP_TRANSFER, KIND, Experiment, GaitSource, derived_seed,
                                            load_experiment, open_run)
from lab.experiments.layered.stages import Stages
from learner.cli import register_experiment_kind
from learner.config import RunConfig
from learner.folder import RunFolder
from learner.report import write_reports
from learner.run import run_learning

__all__ = ["run_experiment"]


def _stderr(msg: str) -> None:
    print(f"ers7 learn: {msg}", file=sys.stderr)


def _h1(exp: Experiment, run_dir: Path, gait: GaitSource) -> str:
    """Gait ``gait``'s h1 as the task's ``gait`` value (a shipped name or an absolute path)."""
    return gait.from_gait or str((run_dir / "gaits" / f"l1_{gait.key}.toml").resolve())


def _cells(exp: Experiment, run_dir: Path, gait: str, h1: str, **kw: Any) -> Cells:
    """The evaluation cells of one gait: ``eval/<gait>/evaluations.jsonl``, L2's task on ``h1``."""
    return Cells(run_dir / "eval" / gait, derived_seed(exp.seed, "eval", gait), exp.eval_task(h1),
                 exp.evaluation.chunks, **kw)


def run_experiment(exp: Experiment, run_dir: str | Path, *, backend: str = "inline", robots: int = 1,
                   resume: bool = False, progress: bool = True,
                   log: Callable[[str], None] = _stderr) -> dict[str, Any]:
    """Run (or with ``resume`` continue) the layered experiment into ``run_dir``: every L1 run,
    every L2 run, then the evaluation; returns :func:`collect_results`. Raises
    :class:`ConfigError` when ``run_dir`` holds a run and ``resume`` is False, or another run."""
    from learner.progress import progress_bar

    from lab.experiments.tasks import export_gait_file

    run_dir = open_run_folder(run_dir, exp, kind=KIND, resume=resume, open_run=open_run)
    stages = Stages(run_dir)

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
    bar = progress_bar(total, "evaluation", "cell", enabled=progress, per_update=True, prefix="ers7 learn: ")
    try:
        initial = exp.initial_policy()
        best: dict[str, dict[str, float]] = {}
        for g in exp.gaits:
            cells = _cells(exp, run_dir, g.key, _h1(exp, run_dir, g), backend=backend, robots=robots, bar=bar,
                           log=log)
            try:
                bar.update(cells.recorded())
                pis = base_policies(run_dir / "l2" / g.key)
                rates = []
                if g.key in ev.curve_gaits:
                    for i, pi in enumerate(pis):
                        rates.append(rate(cells.run(GROUP_CURVE + i, pi)))
                best[g.key] = pick_best(pis, rates, ev.best)[1]
                for r in range(ev.repeats):
                    cells.run(GROUP_INITIAL + r, initial)
                for r in range(ev.repeats):
                    cells.run(GROUP_LEARNED + r, best[g.key])
            finally:
                cells.close()
        for key in ev.transfer_to:
            g = next(x for x in exp.gaits if x.key == key)
            cells = _cells(exp, run_dir, key, _h1(exp, run_dir, g), backend=backend, robots=robots, bar=bar, log=log)
            try:
                for r in range(ev.repeats):
                    cells.run(GROUP_TRANSFER + r, best[ev.transfer_from])
            finally:
                cells.close()
    finally:
        bar.close()
    stages.mark("evaluation", {"cells": total})
    return collect_results(run_dir)


# --- ``ers7 learn EXPERIMENT`` -------------------------------------------------------------------


def _learn_layered(args: Any, experiment: Path | None, resume: Path | None) -> int:
    """``ers7 learn EXPERIMENT.toml`` / ``--resume RUN_DIR`` for a layered experiment."""
    from lab.experiments.chinpinch_report import write_report

    exp, run_dir, backend, progress = experiment_run(args, experiment, resume, what="a layered experiment",
                                                   load=load_experiment, open_run=open_run)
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
