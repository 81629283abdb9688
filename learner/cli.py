"""Command-line entry points: ``ers7 learn`` and ``ers7 bench abstract|bbob``.

The top-level ``ers7`` parser calls :func:`add_learn_command` and :func:`add_bench_commands`;
``python -m learner`` builds the same commands on its own parser. Each command's ``func`` takes
the parsed arguments and returns an exit code: 0 success, 2 bad input (the message names it),
1 another failure (e.g. no usable checkpoint).

``learn export RUN_DIR --FORMAT FILE`` writes a run's incumbent (or ``--which best``) in a
registered format: ``--policy out.json`` is the learner's own; code above the learner registers
more with :func:`register_exporter` before the parser is built (``lab.experiments.tasks`` adds ``--gait``).
The run is read as a :class:`~learner.folder.RunFolder`.

``learn`` writes a run's learning summary (``curve.png``, ``summary.md``:
:func:`learner.report.write_reports`) when :func:`~learner.run.run_learning` returns, after a
fresh run and after a resumed one alike.

``learn EXPERIMENT.toml`` (or ``--config``) runs one learner run; an experiment file with a
top-level ``kind`` (e.g. ``kind = "layered"``) is handed to the runner code above the learner
registered for that kind with :func:`register_experiment_kind` (``lab.experiments.layered``), and so is
``--resume RUN_DIR`` of a folder whose ``experiment.json`` names one.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ers7.validation import MAX_ROBOTS, finite_nonnegative
from ers7.errors import ConfigError, Ers7Error
from ers7.files import atomic_write
from ers7.validation import check_output_path, read_toml

from .folder import RunFolder

__all__ = ["add_learn_command", "add_bench_commands", "build_parser", "main", "register_exporter",
           "register_experiment_kind"]

#: export format name -> (writer(out_path, folder, which, comments) -> message, help text)
_EXPORTERS: dict[str, tuple[Callable[..., str], str]] = {}


def register_exporter(name: str, writer: Callable[..., str], help_text: str) -> None:
    """Register ``learn export --NAME FILE``: ``writer(out, folder, which, comments)`` writes the
    ``which`` policy (``"incumbent"`` or ``"best"``: :meth:`RunFolder.policy`) of the run
    ``folder`` (a :class:`~learner.folder.RunFolder`) to ``out``, with the user's ``comments``
    (lines, possibly none), and returns a message. Raises :class:`ConfigError` when the name is
    taken or not an identifier."""
    if not name.isidentifier() or name in _EXPORTERS or name in ("which", "comment"):
        raise ConfigError(f"exporter {name!r}: taken or not an identifier")
    _EXPORTERS[name] = (writer, help_text)


def _write_policy_json(out: Path, folder: RunFolder, which: str, comments: Sequence[str] = ()) -> str:
    policy, score = folder.policy(which)
    out = check_output_path("--policy", out)
    doc = {"run_dir": str(folder.path), "which": which, "evaluations": len(folder.evaluations),
           "iterations": folder.iterations, "score": score, "space": folder.space.to_json(), "policy": policy}
    atomic_write(out, json.dumps(doc, indent=2) + "\n")  # makes the parent folders
    return f"wrote {out} ({which} of {folder.path})"


register_exporter("policy", _write_policy_json, "write the policy and its space as JSON")

#: experiment kind -> runner(args, experiment file or None, resume folder or None) -> exit code
_EXPERIMENT_KINDS: dict[str, Callable[..., int]] = {}


def register_experiment_kind(kind: str, runner: Callable[..., int]) -> None:
    """Register the runner of experiment files with top-level ``kind = KIND``: ``ers7 learn FILE``
    calls ``runner(args, FILE, None)`` and ``--resume RUN_DIR`` (whose ``experiment.json`` names
    the kind) ``runner(args, None, RUN_DIR)``. Raises :class:`ConfigError` when the kind is taken."""
    if kind in _EXPERIMENT_KINDS:
        raise ConfigError(f"experiment kind {kind!r} is already registered")
    _EXPERIMENT_KINDS[kind] = runner


#: how ``ers7 learn NAME`` finds a shipped experiment file, and lists them (set by the command line
#: that ships them: the learner itself knows only paths)
_EXPERIMENT_FINDER: Callable[[str], Path] | None = None
_EXPERIMENT_LISTING: Callable[[], str] | None = None


def set_experiment_finder(find: Callable[[str], Path], listing: Callable[[], str]) -> None:
    """``find(name)`` -> the experiment file of a path or shipped name (raising ``ConfigError``),
    ``listing()`` -> lines for ``learn --list``."""
    global _EXPERIMENT_FINDER, _EXPERIMENT_LISTING
    _EXPERIMENT_FINDER, _EXPERIMENT_LISTING = find, listing


def _experiment_file(given: Path) -> Path:
    return given if _EXPERIMENT_FINDER is None else Path(_EXPERIMENT_FINDER(str(given)))


def _experiment_kind(config: Path | None, resume: Path | None) -> str | None:
    """The ``kind`` of an experiment file or of the run in a resume folder; None for a plain run."""
    if resume is not None:
        meta = resume / "experiment.json"
        if not meta.exists():
            return None
        try:
            kind = json.loads(meta.read_text(encoding="utf-8"))["kind"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ConfigError(f"--resume {resume}: experiment.json is not readable ({e})") from e
    elif config is not None:
        kind = read_toml(config, "config").get("kind")
        if kind is None:
            return None
    else:
        return None
    if kind not in _EXPERIMENT_KINDS:
        where = f"{resume}/experiment.json" if resume is not None else str(config)
        valid = ", ".join(sorted(_EXPERIMENT_KINDS)) or "none registered (run it with `ers7 learn`)"
        raise ConfigError(f"{where}: kind = {kind!r}: unknown experiment kind; valid: {valid}")
    return str(kind)


def _kv(text: str) -> tuple[str, Any]:
    """``key=value`` with the value parsed as JSON when it is JSON (numbers, true, lists)."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=VALUE")
    key, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key.strip(), value


def add_learn_command(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``learn`` to an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "learn",
        help="run an optimiser on a registered task, writing a resumable run folder",
        description="Run any optimiser on any registered task. Writes config.json, evaluations.jsonl, "
        "checkpoints, curve.png and summary.md into the run folder; --resume continues after a crash.",
    )
    p.add_argument("action", nargs="?", metavar="EXPERIMENT|export",
                   help="an experiment TOML (as --config; e.g. experiments/chin-pinch.toml), or "
                        "export RUN_DIR --FORMAT FILE: write a run's incumbent policy (formats below)")
    p.add_argument("export_dir", nargs="?", type=Path, metavar="RUN_DIR", help="the run to export")
    p.add_argument("--config", type=Path, help="TOML experiment config (see experiments/)")
    p.add_argument("--task", help="task name (overrides the config's)")
    p.add_argument("--optimiser", "--optimizer", dest="optimiser", help="optimiser name (overrides the config's)")
    p.add_argument("--task-option", type=_kv, action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--optimiser-option", type=_kv, action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--budget", type=int, help="policy evaluations (budget_evaluations)")
    p.add_argument("--seed", type=int, help="run seed")
    p.add_argument("--trials", type=int, help="trials per policy evaluation")
    p.add_argument("--run-dir", type=Path, help="run folder (default runs/<optimiser>-<task>-<run id>)")
    p.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue the run in RUN_DIR")
    p.add_argument("--robots", type=int, default=1, help="simulated robots evaluating in parallel")
    p.add_argument("--backend", choices=("inline", "process", "ray"),
                   help="evaluator back end (default: inline for 1 robot, process for more)")
    p.add_argument("--no-progress", action="store_true", help="no progress: no bar on a terminal, no status lines elsewhere")
    p.add_argument("--list", action="store_true", help="list optimisers and tasks, then exit")
    for name, (_, help_text) in _EXPORTERS.items():
        p.add_argument(f"--{name}", type=Path, metavar="FILE", dest=f"export_{name}",
                       help=f"with export: {help_text}")
    p.add_argument("--which", choices=("incumbent", "best"), default="incumbent",
                   help="with export: the optimiser's incumbent (default) or the best observed policy")
    p.add_argument("--comment", action="append", default=[], metavar="TEXT",
                   help="with export: a line for the exported file's header (repeatable)")
    p.set_defaults(func=_learn)
    return p


def _learn(args: argparse.Namespace) -> int:
    from .config import RunConfig, load_config
    from .folder import extend_budget
    from .optimiser import OPTIMISERS
    from .report import write_reports
    from .run import run_learning
    from .tasks import task_description, task_names

    formats = [n for n in _EXPORTERS if getattr(args, f"export_{n}", None) is not None]
    if getattr(args, "action", None) == "export":
        return _export(args, formats)
    if formats:
        print(f"ers7 learn: --{formats[0]} goes with `learn export RUN_DIR`", file=sys.stderr)
        return 2
    action = getattr(args, "action", None)
    if action is not None:
        if args.export_dir is not None:
            print(f"ers7 learn: {action} {args.export_dir}: expected one experiment file (or export RUN_DIR)",
                  file=sys.stderr)
            return 2
        if args.config is not None:
            print(f"ers7 learn: {action} and --config {args.config}: give the experiment once", file=sys.stderr)
            return 2
        args.config = Path(action)
    try:
        if args.config is not None:
            args.config = _experiment_file(args.config)
        kind = _experiment_kind(args.config, args.resume)
        if kind is not None:
            return int(_EXPERIMENT_KINDS[kind](args, None if args.resume is not None else args.config, args.resume))
    except ConfigError as e:
        print(f"ers7 learn: {e}", file=sys.stderr)
        return 2
    except Ers7Error as e:
        print(f"ers7 learn: {e}", file=sys.stderr)
        return 1
    if args.list:
        print("optimisers: " + ", ".join(sorted(OPTIMISERS)))
        for name in task_names():
            print(f"task {name}: {task_description(name)}")
        if _EXPERIMENT_LISTING is not None:
            print(_EXPERIMENT_LISTING())
        return 0
    try:
        if not 1 <= args.robots <= MAX_ROBOTS:  # a huge pool meets a C int in multiprocessing first
            raise ConfigError(f"--robots = {args.robots}: must be 1 … {MAX_ROBOTS}")
        if args.resume is not None:
            for flag, value in (("--seed", args.seed), ("--trials", args.trials)):
                if value is not None:
                    raise ConfigError(f"--resume {args.resume} with {flag} {value}: a run keeps the {flag[2:]} "
                                      f"it started with; start a new run to change it")
            if args.budget is not None:
                old, new = extend_budget(args.resume, args.budget)
                if old != new:
                    print(f"ers7 learn: {args.resume}: budget {old} -> {new} evaluations", file=sys.stderr)
            cfg_file = args.resume / "config.json"
            try:
                data = json.loads(cfg_file.read_text(encoding="utf-8"))["config"]
            except (OSError, ValueError, KeyError) as e:
                raise ConfigError(f"--resume {args.resume}: no readable config.json ({e})") from e
            config, run_dir = RunConfig.from_mapping(data), args.resume
        else:
            data = load_config(args.config).to_json() if args.config else {}
            task = dict(data.get("task") or {})
            opt = dict(data.get("optimiser") or {})
            if args.task:
                if args.task != task.get("name"):
                    task = {}
                task["name"] = args.task
            if args.optimiser:
                if args.optimiser != opt.get("name"):
                    opt = {}
                opt["name"] = args.optimiser
            task.update(dict(args.task_option))
            opt.update(dict(args.optimiser_option))
            if "name" not in task or "name" not in opt:
                raise ConfigError("give --config, or --task and --optimiser (see --list)")
            data["task"], data["optimiser"] = task, opt
            for key, arg in (("budget_evaluations", args.budget), ("seed", args.seed), ("trials_per_policy", args.trials)):
                if arg is not None:
                    data[key] = arg
            config = RunConfig.from_mapping(data)
            run_dir = args.run_dir or Path("runs") / f"{config.optimiser}-{config.task.name}-{config.run_id()}"
        if args.run_dir is not None:
            check_output_path("--run-dir", args.run_dir, folder=True)
        backend = args.backend or ("process" if args.robots > 1 else "inline")
        result = run_learning(config, run_dir, backend=backend, robots=args.robots,
                              resume=args.resume is not None,
                              progress=not args.no_progress)  # a bar on a terminal, status lines elsewhere
        write_reports(config, result)
    except ConfigError as e:
        print(f"ers7 learn: {e}", file=sys.stderr)
        return 2
    except Ers7Error as e:
        print(f"ers7 learn: {e}", file=sys.stderr)
        return 1
    print(f"run folder: {result.run_dir}")
    print(f"evaluations: {result.evaluations}  iterations: {result.iterations}  best score: {result.best_score:.6g}")
    return 0


def _export(args: argparse.Namespace, formats: list[str]) -> int:
    try:
        if args.export_dir is None:
            raise ConfigError("learn export needs RUN_DIR")
        if not formats:
            raise ConfigError("learn export needs a format: " + ", ".join(f"--{n} FILE" for n in _EXPORTERS))
        for name in formats:
            check_output_path(f"--{name}", getattr(args, f"export_{name}"))
        folder = RunFolder.open(args.export_dir,
                                log=lambda msg: print(f"ers7 learn export: {msg}", file=sys.stderr))
        for name in formats:
            print(_EXPORTERS[name][0](getattr(args, f"export_{name}"), folder, args.which, list(args.comment)))
    except ConfigError as e:
        print(f"ers7 learn export: {e}", file=sys.stderr)
        return 2
    except Ers7Error as e:
        print(f"ers7 learn export: {e}", file=sys.stderr)
        return 1
    return 0


def add_bench_commands(bench_subparsers: Any) -> None:
    """Add ``abstract`` and ``bbob`` under ``ers7 bench``; each takes ``--json`` (one JSON object
    as the last line of stdout)."""
    a = bench_subparsers.add_parser("abstract", help="seed 003 abstract benchmark (Fig 11) and search volume (Fig 10)")
    a.add_argument("--seeds", type=int, default=10, help="runs per function and noise level (≥ 1)")
    a.add_argument("--budget", type=int, default=350, help="policy evaluations per run")
    a.add_argument("--noise", type=finite_nonnegative, nargs="+", default=None, help="noise levels (default 0 … 0.4)")
    a.add_argument("--functions", type=int, default=10, help="how many of the ten functions")
    a.add_argument("--volume-seeds", type=int, default=2, help="runs per algorithm for the search-volume figure (0: skip)")
    a.add_argument("--out", type=Path, default=Path("benchmarks/learner"), help="output folder")
    a.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    a.set_defaults(func=_bench_abstract)
    b = bench_subparsers.add_parser("bbob", help="COCO bbob-noisy: our four optimisers vs CMA-ES and nevergrad")
    b.add_argument("--dims", type=int, nargs="+", default=[5, 10])
    b.add_argument("--budget", type=int, default=1000, help="evaluations per run (≤ 1000 in RESULTS.md)")
    b.add_argument("--seeds", type=int, default=3)
    b.add_argument("--functions", type=int, nargs="+", default=None, help="bbob-noisy ids (default all 101…130)")
    b.add_argument("--optimisers", nargs="+", default=None, help="default: ours and the peers that are installed")
    b.add_argument("--out", type=Path, default=Path("benchmarks/learner"))
    b.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    b.set_defaults(func=_bench_bbob)


def _bench_abstract(args: argparse.Namespace) -> int:
    from .bench_abstract import run_abstract_benchmark

    try:
        check_output_path("--out", args.out, folder=True)
        summary = run_abstract_benchmark(
            seeds=args.seeds, budget=args.budget, noise_levels=args.noise, n_functions=args.functions,
            volume_seeds=args.volume_seeds, out_dir=args.out, progress=not args.json)
    except ConfigError as e:
        print(f"ers7 bench abstract: {e}", file=sys.stderr)
        return 2
    print(summary["table_markdown"])
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "table_markdown"}))
    return 0


def _bench_bbob(args: argparse.Namespace) -> int:
    from .bench_bbob import run_bbob_benchmark

    try:
        check_output_path("--out", args.out, folder=True)
        summary = run_bbob_benchmark(
            dims=args.dims, budget=args.budget, seeds=args.seeds, functions=args.functions,
            optimisers=args.optimisers, out_dir=args.out, progress=not args.json)
    except ConfigError as e:
        print(f"ers7 bench bbob: {e}", file=sys.stderr)
        return 2
    print(summary["table_markdown"])
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "table_markdown"}))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """A stand-alone parser with ``learn`` and ``bench {abstract,bbob}`` (for ``python -m learner``)."""
    parser = argparse.ArgumentParser(prog="python -m learner", description="ers7 learner")
    sub = parser.add_subparsers(dest="command", required=True)
    add_learn_command(sub)
    bench = sub.add_parser("bench", help="learner benchmarks")
    add_bench_commands(bench.add_subparsers(dest="bench", required=True))
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen command; returns its exit code."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))
