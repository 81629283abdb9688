"""``ers7 learn`` (the learner's command, with the robot's tasks and the layered experiments
wired in) and ``ers7 report`` (a layered run's tables and Fig 4)."""

from __future__ import annotations

from pathlib import Path

import learner.cli as learner_cli
import lab.experiments.compare  # noqa: F401  (registers comparisons with ``ers7 learn``)
import lab.experiments.layered  # noqa: F401  (registers layered experiments with ``ers7 learn``)
import lab.experiments.tasks  # noqa: F401  (registers the robot learning tasks with the learner)
from lab.paths import resolve_experiment
from lab.cli.common import count, finite_nonnegative, positive_count, robots


def _run_kind(run_dir: Path) -> str | None:
    """The ``kind`` its ``experiment.json`` names, or None without one; raises ``ConfigError`` for
    one that does not read."""
    import json

    from ers7.errors import ConfigError

    exp = Path(run_dir) / "experiment.json"
    if not exp.is_file():
        return None
    try:
        doc = json.loads(exp.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ConfigError(f"{exp}: unreadable ({e}); it names the experiment the run folder holds") from None
    return doc.get("kind") if isinstance(doc, dict) else None


def cmd_report(a) -> int:
    from ers7.errors import ConfigError
    from lab.experiments.chinpinch_report import read_before, write_report
    from lab.experiments.layered import collect_results

    kind = _run_kind(a.run_dir)
    if kind is None and (Path(a.run_dir) / "config.json").is_file():
        # a single `ers7 learn --task ...` run: its summary and curve are written as it runs
        raise ConfigError(f"{a.run_dir}: a single learning run (config.json, no experiment.json); ers7 report "
                          f"reports the runs of an experiment file, layered or compare -- this run's own "
                          f"summary is {Path(a.run_dir) / 'summary.md'} and its curve curve.png")
    if kind not in (None, "compare", "layered"):
        raise ConfigError(f"{a.run_dir}: an experiment of kind {kind!r}; ers7 report reports layered and compare runs")
    if kind == "compare":
        from lab.experiments.compare.report import write_report as write_comparison
        from lab.experiments.compare.results import collect

        if a.before is not None:
            raise ConfigError(f"--before {a.before}: applies to a layered run; {a.run_dir} is a comparison")
        paths = write_comparison(a.run_dir, collect(a.run_dir))
        for key in ("curves", "volume", "stability", "summary", "json"):
            if key in paths:
                print(f"{key}: {paths[key]}")
        return 0
    before = None if a.before is None else (f"`{a.before}`", read_before(a.before))
    paths = write_report(a.run_dir, collect_results(a.run_dir), before=before)
    print(f"tables: {paths['tables']}")
    for key, fig in paths["figures"].items():
        print(f"figure 4 (gait {key}): {fig}")
    print(f"summary: {paths['summary']}")
    print(f"json: {paths['json']}")
    return 0


def _floats(text: str) -> tuple[float, ...]:
    from ers7.errors import ConfigError

    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"--grid {text!r}: must be numbers separated by commas (e.g. 0,0.5,1)") from None


def cmd_fit_sensing(a) -> int:
    from ers7.files import atomic_write
    from ers7.validation import check_output_path
    from lab.experiments.sensing_fit import fit_error_scale, fit_plot, fit_table, predict, predict_table

    check_output_path("OUT_DIR", a.out_dir, folder=True)
    seeds = tuple(range(1, a.seeds + 1))
    if a.predict is not None:
        rec = predict(a.out_dir, a.predict, trials=a.trials, seeds=seeds, unit=a.unit, robots=a.robots,
                      resume=not a.fresh)
        table = predict_table(rec)
        atomic_write(Path(a.out_dir) / "predictions.md", table.encode())
        print(table)
        return 0

    rec = fit_error_scale(a.out_dir, grid=_floats(a.grid), trials=a.trials, seeds=seeds,
                          gait=a.gait, unit=a.unit, robots=a.robots, resume=not a.fresh)
    table = fit_table(rec)
    atomic_write(Path(a.out_dir) / "fit.md", table.encode())
    png = fit_plot(rec, Path(a.out_dir) / "fit.png")
    print(table)
    print(f"chosen error_scale {rec['chosen_error_scale']:g}; record: {Path(a.out_dir) / 'fit.json'}"
          + (f"; figure: {png}" if png else ""))
    return 0


def _experiment_list_text() -> str:
    from lab.paths import EXPERIMENTS_DIR, describe

    return "\n".join(f"experiment {n}: {d}" for n, d in describe(EXPERIMENTS_DIR))


def add_experiment_commands(sub, bench) -> None:
    """``learn`` and ``report`` on the ``ers7`` parser's subcommands, the learner's benchmarks on
    ``bench``'s."""
    learner_cli.add_learn_command(sub)
    learner_cli.set_experiment_finder(resolve_experiment, _experiment_list_text)
    learner_cli.add_bench_commands(bench)

    p = sub.add_parser("report", help="a layered run's tables (seed 000 Tables 3, 4, the t-test) and Fig 4, or a "
                                      "comparison's tables, curves and search volume, into RUN_DIR/report/")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                   help="a folder made by ers7 learn EXPERIMENT.toml, layered or compare (a single --task run "
                        "writes its own summary.md as it runs)")
    p.add_argument("--before", metavar="REPORT", default=None,
                   help="an earlier run's report/summary.json (or its run folder): its rates and policies "
                        "beside this run's, in a before-and-after section")
    p.set_defaults(func=cmd_report)

    from fieldsim.unit import DEFAULT_UNIT
    from lab.experiments.sensing_fit import FIT_GAIT, FIT_GRID

    p = sub.add_parser("fit-sensing", help="the one fit of the sensing errors: seed 000's initial policy on its "
                                           "hand-tuned gait over a grid of error scales, against its 36 %% "
                                           "(docs/sensing.md)")
    p.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="where the cells, fit.json, fit.md and fit.png go")
    p.add_argument("--grid", default=",".join(f"{s:g}" for s in FIT_GRID), help="error scales, comma separated")
    p.add_argument("--trials", type=positive_count, default=12, help="trials per cell (default 12)")
    p.add_argument("--seeds", type=positive_count, default=8, help="cells per scale, trial seeds 1..N (default 8: 96 trials)")
    p.add_argument("--gait", default=FIT_GAIT)
    p.add_argument("--unit", type=count, default=DEFAULT_UNIT, help="which robot of the pool")
    p.add_argument("--robots", type=robots, default=2, help="processes (default 2)")
    p.add_argument("--fresh", action="store_true", help="ignore finished cells in OUT_DIR (default: resume)")
    p.add_argument("--predict", type=finite_nonnegative, metavar="SCALE", default=None,
                   help="instead of fitting: the initial policy on the L1 gaits at this (the fitted) scale, "
                        "against seed 000's 14-26 %%")
    p.set_defaults(func=cmd_fit_sensing)
