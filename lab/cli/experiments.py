"""``ers7 learn`` (the learner's command, with the robot's tasks and the layered experiments
wired in) and ``ers7 report`` (a layered run's tables and Fig 4)."""

from __future__ import annotations

from pathlib import Path

import learner.cli as learner_cli
import lab.experiments.layered  # noqa: F401  (registers layered experiments with ``ers7 learn``)
import lab.experiments.tasks  # noqa: F401  (registers the robot learning tasks with the learner)
from lab.paths import resolve_experiment


def cmd_report(a) -> int:
    from lab.experiments.chinpinch_report import write_report
    from lab.experiments.layered import collect_results

    paths = write_report(a.run_dir, collect_results(a.run_dir))
    print(f"tables: {paths['tables']}")
    for key, fig in paths["figures"].items():
        print(f"figure 4 (gait {key}): {fig}")
    print(f"summary: {paths['summary']}")
    print(f"json: {paths['json']}")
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

    p = sub.add_parser("report", help="a layered run's tables (seed 000 Tables 3, 4, the t-test) and Fig 4 "
                                      "into RUN_DIR/report/")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a folder made by ers7 learn EXPERIMENT.toml")
    p.set_defaults(func=cmd_report)
