"""What ``ers7 learn EXPERIMENT.toml`` / ``--resume RUN_DIR`` does the same for every experiment
kind: refuse the plain learner's flags, then pick the experiment, its run folder, the back end
and the progress bars."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError

__all__ = ["experiment_run"]


def experiment_run(args: Any, experiment: Path | None, resume: Path | None, *, what: str,
                   load: Callable[[Path], Any], open_run: Callable[[Path], Any]) -> tuple[Any, Path, str, bool]:
    """(experiment, run folder, back end, progress) for ``args``; ``what`` names the kind in
    errors ("a layered experiment"), ``load`` reads a file, ``open_run`` a run folder's
    experiment.  Raises :class:`ConfigError` naming a flag that does not apply."""
    for flag, value in (("--task", args.task), ("--optimiser", args.optimiser), ("--budget", args.budget),
                        ("--trials", args.trials)):
        if value is not None:
            raise ConfigError(f"{flag} {value!r}: does not apply to {what} (edit its TOML)")
    if args.task_option or args.optimiser_option:
        raise ConfigError(f"--task-option/--optimiser-option: do not apply to {what} (edit its TOML)")
    if args.robots < 1:
        raise ConfigError(f"--robots = {args.robots}: must be ≥ 1")
    if resume is not None:
        exp, run_dir = open_run(resume), resume
    else:
        exp = load(experiment)
        if args.seed is not None:
            exp = exp.with_seed(args.seed)
        run_dir = args.run_dir or Path("runs") / f"{exp.name}-{exp.experiment_id()}"
    backend = args.backend or ("process" if args.robots > 1 else "inline")
    return exp, run_dir, backend, not args.no_progress and sys.stderr.isatty()
