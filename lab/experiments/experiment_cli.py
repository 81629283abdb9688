"""What ``ers7 learn EXPERIMENT.toml`` / ``--resume RUN_DIR`` does the same for every experiment
kind: refuse the plain learner's flags, then pick the experiment, its run folder, the back end
and the progress bars."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError

__all__ = ["experiment_run", "open_run_folder"]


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
    return exp, run_dir, backend, not args.no_progress  # a bar on a terminal, status lines elsewhere


def open_run_folder(run_dir: str | Path, exp: Any, *, kind: str, resume: bool,
                    open_run: Callable[[Path], Any]) -> Path:
    """The run folder of experiment ``exp`` (of ``kind``), made and given its ``experiment.json``
    on a fresh start; on ``resume`` it must hold this very experiment (``open_run`` reads its
    one).  Raises :class:`ConfigError` when a fresh start finds a run there, a resume finds none
    or another one, or the folder cannot be made."""
    import json

    from ers7.files import atomic_write
    from lab.experiments.layered.schema import EXPERIMENT_FORMAT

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
        atomic_write(meta, json.dumps({"format": EXPERIMENT_FORMAT, "kind": kind, "id": exp.experiment_id(),
                                       "source": exp.source, "experiment": exp.to_json()}, indent=2))
    return run_dir
