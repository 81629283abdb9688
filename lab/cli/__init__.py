"""The ``ers7`` command line.

    ers7 run SCENARIO [--bus URL] [--seed N] [--realtime] [--record FILE] [--json]   (a file or a shipped name)
    ers7 run --list                              (the shipped scenarios)
    ers7 sim --bus URL [--scenario S] [--realtime] [--seed N] [--json]
    ers7 robot --bus URL [--scenario S] [--json]
    ers7 bus dbc
    ers7 bench bus [--json]
    ers7 learn ... / ers7 bench abstract|bbob   (see docs/learner.md)
    ers7 learn experiments/chin-pinch.toml [--robots N]   (a layered experiment, lab/experiments/layered.py)
    ers7 report RUN_DIR                         (its tables and Fig 4 into RUN_DIR/report/)
    ers7 export RUN.log --mcap run.mcap         (a recorded run for Foxglove, docs/export.md)

Exit codes: 0 success, 1 the job ran but failed (e.g. timeout), 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
from pathlib import Path

import learner.cli as learner_cli
import lab.experiments.layered  # noqa: F401  (registers layered experiments with ``ers7 learn``)
import lab.experiments.tasks  # noqa: F401  (registers the robot learning tasks with the learner)
from ers7.contract import DBC_PATH
from ers7.contract.bus import DEFAULT_BUS_URL, VALID_FORMS
from ers7.errors import ConfigError, Ers7Error
from ers7.files import atomic_write
from ers7.validation import check_output_path
from lab.bench.bus import bench_bus
from lab.bench.landing import bench_landing
from lab.bench.landscape import bench_landscape
from lab.bench.machine import machine
from lab.bench.motion import bench_motion
from lab.bench.pool import bench_pool
from lab.bench.pose import add_bench_command as add_pose_bench
from lab.bench.trial import bench_trial
from lab.bench.vision import make_vision_sampler
from lab.media.export import add_export_command
from lab.paths import SCENARIOS_DIR, resolve_experiment, resolve_scenario, scenario_list_text
from lab.process import one_core_per_robot
from lab.sim.progress import on_terminal, report_lines
from lab.media.replay import replay
from lab.sim.run import exit_status, run_body, run_robot, run_scenario
from runtime.link import LINK_TIMEOUT_S
from vision.bench import add_bench_command as add_vision_bench
from vision.cli import add_vision_command

#: The shipped posture scenario: what ``ers7 sim`` and ``ers7 robot`` run when given none.
DEFAULT_SCENARIO = str(SCENARIOS_DIR / "posture.toml")
BUS_HELP = f"bus URL (default {DEFAULT_BUS_URL}); valid forms: {'; '.join(VALID_FORMS)}"


def _count(text: str) -> int:
    """An argparse type: an integer >= 0 (a seed, a count); the error names the value."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def _positive_count(text: str) -> int:
    """An argparse type: an integer >= 1."""
    v = _count(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def _seconds(text: str) -> float:
    """An argparse type: a finite number of seconds > 0 (``nan`` would wait for ever)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number of seconds > 0")
    return v


def _emit(report: dict, as_json: bool, report_file: str | None = None) -> None:
    """The report: one JSON line (``--json``) or readable indented lines; and with ``--report
    FILE`` the JSON, indented, to FILE (atomically)."""
    if report_file is not None:
        atomic_write(Path(report_file), json.dumps(report, sort_keys=True, indent=2) + "\n")
    if as_json:
        print(json.dumps(report, sort_keys=True))
        return
    print("\n".join(report_lines(report)))


def cmd_run(a) -> int:
    if a.list:
        print(scenario_list_text())
        return 0
    if a.scenario is None:
        raise ConfigError("ers7 run needs a scenario: a TOML file or a shipped name (ers7 run --list)")
    a.scenario = resolve_scenario(a.scenario)
    # outputs are checked before the run, not found unwritable after minutes of it
    for flag in ("record", "video", "snapshot", "report"):
        if getattr(a, flag) is not None:
            check_output_path(f"--{flag}", getattr(a, flag))
    report = run_scenario(a.scenario, bus_url=a.bus, seed=a.seed, realtime=a.realtime, record=a.record,
                          gait=a.gait, video=a.video, snapshot=a.snapshot, progress=on_terminal())
    _emit(report, a.json, a.report)
    return 0 if report.get("finished", True) else 1


def cmd_sim(a) -> int:
    if a.report is not None:
        check_output_path("--report", a.report)
    a.scenario = resolve_scenario(a.scenario)
    report = run_body(bus_url=a.bus, scenario=a.scenario, seed=a.seed, realtime=a.realtime,
                      max_ticks=a.ticks, wait_s=a.wait_s,
                      lockstep_timeout_s=a.lockstep_timeout_s)
    _emit(report, a.json, a.report)
    return exit_status(report)  # 3: the runtime ended the run before its time


def cmd_robot(a) -> int:
    if a.report is not None:
        check_output_path("--report", a.report)
    a.scenario = resolve_scenario(a.scenario)
    report = run_robot(bus_url=a.bus, scenario=a.scenario, max_wall_s=a.max_wall_s, gait=a.gait,
                       link_timeout_s=a.link_timeout_s)
    _emit(report, a.json, a.report)
    return exit_status(report)  # 3: the body ended the run before the runtime's job was done


def cmd_replay(a) -> int:
    if a.report is not None:
        check_output_path("--report", a.report)
    report = replay(a.log, scenario=a.scenario, gait=a.gait)
    _emit(report, a.json, a.report)
    return 0 if report["reproduced"] else 1


def cmd_bus_dbc(a) -> int:
    print(DBC_PATH)
    return 0


def cmd_bench_bus(a) -> int:
    report = bench_bus(ticks=a.ticks, vcan=a.vcan, repeat=a.repeat)
    _emit(report, a.json)
    return 0


def cmd_bench_motion(a) -> int:
    _emit(bench_motion(ticks=a.ticks), a.json)
    return 0


def cmd_bench_trial(a) -> int:
    _emit(bench_trial(trials=a.trials, seed=a.seed, profile=not a.no_profile, repeat=a.repeat), a.json)
    return 0


def _seed_list(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise SystemExit(f"ers7 bench landing: --seeds {text!r} must be integers separated by commas") from None
    if not seeds:
        raise SystemExit(f"ers7 bench landing: --seeds {text!r} names no seed")
    return seeds


def cmd_bench_acquisition(a) -> int:
    from lab.bench.acquisition import SWEEPS, bench_acquisition

    check_output_path("--out", a.out, folder=True)

    sweeps = dict(SWEEPS)
    if a.only:
        names = [n.strip() for n in a.only.split(",") if n.strip()]
        bad = [n for n in names if n not in SWEEPS]
        if bad:
            raise ConfigError(f"--only {a.only!r}: {', '.join(bad)} is not a policy parameter; "
                              f"valid: {', '.join(SWEEPS)}")
        sweeps = {n: SWEEPS[n] for n in names}
    trials, grid = a.trials, ({} if a.no_grid or a.only else None)
    if a.quick:
        sweeps, grid, trials = {"capture_dist_mm": (100.0, 180.0)}, {}, 12
    gaits = tuple(g.strip() for g in a.gaits.split(",") if g.strip())
    r = bench_acquisition(gaits=gaits, trials=trials, robots=a.robots, out=a.out, oracle=a.oracle,
                          sweeps=sweeps, grid=grid, progress=not a.json)
    if a.json:
        _emit({k: v for k, v in r.items()}, True)
        return 0
    from lab.bench.acquisition import markdown

    print(markdown(r, sweeps), end="")
    print(f"written: {a.out / 'summary.json'}, {a.out / 'sweeps.md'}, {a.out / 'sweeps.png'}; "
          f"wall {r['wall_time_s']} s")
    return 0


def cmd_bench_landing(a) -> int:
    trials, seeds = (4, (1,)) if a.quick else (a.trials, _seed_list(a.seeds))
    r = bench_landing(trials=trials, seeds=seeds, capture_sensor=a.sensor, gait=a.gait, robots=a.robots,
                      progress=not a.json)
    if a.json:
        _emit(r, True)
        return 0
    print(f"gait {r['gait']}, capture sensor {r['capture_sensor']}, {r['trials_per_seed']} trials x "
          f"seeds {', '.join(map(str, r['seeds']))}")
    print(f"{'policy':<24} {'per seed':<18} {'captures':>10} {'rate':>6}  {'Wilson 95 %':<13} {'truth':>6}")
    for label, p in r["policies"].items():
        per = " / ".join(map(str, p["per_seed"]))
        lo, hi = p["wilson95"]
        print(f"{label:<24} {per:<18} {p['captures']:>4}/{p['trials']:<5} {p['rate']:>6.0%}  "
              f"{lo:.0%}-{hi:.0%}{'':<5} {p['captures_truth']:>6}")
    print(f"expected: {r['expected']}")
    for w in r["warnings"]:
        print(f"warning: {w}")
    print(f"wall_time_s: {r['wall_time_s']}")
    return 0


def cmd_bench_pool(a) -> int:
    r = bench_pool(evaluations=a.evaluations, trials=a.trials, robots=a.robots, seed=a.seed, ray=a.ray)
    if a.json:
        _emit(r, True)
        return 0
    print(f"{r['evaluations']} acquisition evaluations x {r['trials_per_evaluation']} trials")
    print(f"{'backend':<8} {'robots':>6} {'startup s':>10} {'1st batch s':>12} {'wall s':>8} {'efficiency':>10}"
          "  same scores")
    for run in r["runs"]:
        print(f"{run['backend']:<8} {run['robots']:>6} {run['startup_s']:>10} {run['first_batch_s']:>12} "
              f"{run['wall_s']:>8} {run['efficiency']:>10}  {run['same_scores_as_inline']}")
    return 0


def cmd_bench_landscape(a) -> int:
    check_output_path("--png", a.png)
    _emit(bench_landscape(seed=a.seed, seeds=a.seeds, random_n=a.random, png_path=a.png, quick=a.quick), a.json)
    return 0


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


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (exit 2), like every other bad input: the usage is in --help."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="ers7", description="Simulated Sony Aibo ERS-7: body, bus, runtime, learning")
    ap.add_argument("-v", "--verbose", action="store_true", help="log link and body warnings")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run a scenario with body and runtime in this process")
    p.add_argument("scenario", nargs="?",
                   help="scenario TOML file or shipped name, e.g. scenarios/posture.toml or posture")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")
    p.add_argument("--bus", default=DEFAULT_BUS_URL, help=BUS_HELP)
    p.add_argument("--seed", type=_count, default=0, help="seed of every random generator (default 0)")
    p.add_argument("--realtime", action="store_true", help="tick on the wall clock instead of lockstep")
    p.add_argument("--record", metavar="FILE", help="write the bus traffic as a python-can log (.log, .asc, .blf)")
    p.add_argument("--gait", metavar="FILE", help="gait TOML (or shipped name) for walk scenarios")
    p.add_argument("--video", metavar="FILE", help="camera view beside a top-down field view (.mp4 or .gif)")
    p.add_argument("--snapshot", metavar="FILE.png", help="the last such picture as a PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sim", help="the body node (fieldsim) alone, e.g. over socketcan:vcan0")
    p.add_argument("--bus", default=DEFAULT_BUS_URL, help=BUS_HELP)
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help="scenario TOML or shipped name for the world side (default: the shipped posture scenario)")
    p.add_argument("--seed", type=_count, default=0)
    p.add_argument("--realtime", action="store_true")
    p.add_argument("--ticks", type=_positive_count, help="stop after this many ticks (default: the scenario's limit)")
    p.add_argument("--wait-s", type=_seconds, default=30.0, help="how long to wait for the runtime (s)")
    p.add_argument("--lockstep-timeout-s", type=_seconds, default=2.0,
                   help="lockstep: wall seconds to wait for a buffer's BufferDone before counting its frames missing "
                        "(default 2; raise it on slow or emulated machines)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser("robot", help="the onboard runtime alone, serving a body over the bus")
    p.add_argument("--bus", default=DEFAULT_BUS_URL, help=BUS_HELP)
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help="scenario TOML or shipped name for the robot side (default: the shipped posture scenario)")
    p.add_argument("--max-wall-s", type=_seconds, default=None, help="give up after this many wall seconds")
    p.add_argument("--link-timeout-s", type=_seconds, default=None, metavar="SECONDS",
                   help="wall seconds without a valid frame from the body before the link counts as lost "
                        f"(default {LINK_TIMEOUT_S}; raise it on slow or emulated machines)")
    p.add_argument("--gait", metavar="FILE", help="gait TOML (or shipped name) for walk scenarios")
    p.add_argument("--json", action="store_true")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_robot)

    p = sub.add_parser("replay", help="run the runtime against a recorded bus log; did it say the same?")
    p.add_argument("log", help="a log written by ers7 run --record (.log, .asc, .blf)")
    p.add_argument("--scenario", help="scenario of the run (default: from LOG.meta.json)")
    p.add_argument("--gait", help="gait of the run (default: from LOG.meta.json)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("bus", help="the bus contract")
    bsub = p.add_subparsers(dest="bus_command", required=True)
    q = bsub.add_parser("dbc", help="print the path of the DBC file")
    q.set_defaults(func=cmd_bus_dbc)

    p = sub.add_parser("bench", help="speed and quality benchmarks (results: benchmarks/RESULTS.md)")
    bench = p.add_subparsers(dest="bench_command", required=True)
    q = bench.add_parser("bus", help="lockstep ticks per second over the bus")
    q.add_argument("--ticks", type=_positive_count, default=5000)
    q.add_argument("--vcan", default="auto", choices=("auto", "yes", "no"),
                   help="also measure over socketcan:vcan0 (auto: if it exists)")
    q.add_argument("--repeat", type=_positive_count, default=1,
                   help="measure the buses in turn this many times; report the best, each run and the median")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_bus)
    q = bench.add_parser("motion", help="cost per 8 ms tick: gait + bus + servos + body + physics")
    q.add_argument("--ticks", type=_positive_count, default=3000)
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_motion)

    q = bench.add_parser("trial", help="robot seconds per wall second of acquisition trials, whole stack")
    q.add_argument("--trials", type=_positive_count, default=4)
    q.add_argument("--seed", type=_count, default=0)
    q.add_argument("--no-profile", action="store_true", help="skip the profiled run that gives cost shares")
    q.add_argument("--repeat", type=_positive_count, default=1,
                   help="time the run this many times; report the best, each run and the median")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_trial)

    q = bench.add_parser("landing", help="where acquisition lands: the seeds' initial vs learned policies")
    q.add_argument("--trials", type=_positive_count, default=24, help="trials per policy and seed (default 24)")
    q.add_argument("--seeds", default="1,2,3,4", help="trial seeds, comma-separated (default 1,2,3,4)")
    q.add_argument("--sensor", default="head_tilt", choices=("head_tilt", "chest_ir"),
                   help="capture sensor: head_tilt compares seed 000's policies, chest_ir seed 001's")
    q.add_argument("--gait", default="kohl_stone_learned", help="gait TOML or shipped name")
    q.add_argument("--robots", type=_positive_count, default=2, help="simulated robots (processes) in parallel")
    q.add_argument("--quick", action="store_true", help="a smoke version: 4 trials, seed 1")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_landing)

    q = bench.add_parser("acquisition", help="capture rate against each policy parameter, and ground truth's "
                                             "account of why trials fail (issue 11)")
    q.add_argument("--gaits", default="kohl_stone_learned",
                   help="shipped gait names, comma-separated (default kohl_stone_learned)")
    q.add_argument("--trials", type=_positive_count, default=36, help="trials per cell, a multiple of 12 (default 36)")
    q.add_argument("--robots", type=_positive_count, default=2, help="simulated robots (processes) in parallel")
    q.add_argument("--out", type=Path, default=Path("benchmarks/acquisition"),
                   help="folder for cells.jsonl (resumable), summary.json, sweeps.md, sweeps.png")
    q.add_argument("--no-grid", action="store_true", help="the one-at-a-time sweeps only")
    q.add_argument("--only", default=None, help="sweep only these parameters, comma-separated")
    q.add_argument("--oracle", action="store_true",
                   help="diagnosis: the behaviour reads the true ball instead of its own estimate")
    q.add_argument("--quick", action="store_true", help="a smoke version: capture_dist at two values, 12 trials")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_acquisition)

    q = bench.add_parser("pool", help="parallel efficiency of a pool of robots: processes and Ray vs one robot")
    q.add_argument("--evaluations", type=int, default=8, help="policy evaluations in the batch (default 8)")
    q.add_argument("--trials", type=int, default=3, help="acquisition trials per evaluation (default 3)")
    q.add_argument("--robots", type=int, default=2, help="robots in the pool (default 2)")
    q.add_argument("--seed", type=_count, default=0)
    q.add_argument("--ray", default="auto", choices=("auto", "yes", "no"), help="also on a local Ray cluster")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_pool)

    q = bench.add_parser("landscape", help="gait speed landscape: Fig 7 gaits, sweeps, random gaits")
    q.add_argument("--seed", type=_count, default=0)
    q.add_argument("--seeds", type=_positive_count, default=5, help="seeds per speed figure")
    q.add_argument("--random", type=_count, default=30, help="random gaits from the policy bounds")
    q.add_argument("--png", default="benchmarks/landscape.png", help="where to write the sweep plot")
    q.add_argument("--quick", action="store_true", help="a small smoke version")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_landscape)

    add_vision_bench(bench, make_vision_sampler, host=machine)
    add_pose_bench(bench, _count, _positive_count)
    add_vision_command(sub)
    add_export_command(sub)

    learner_cli.add_learn_command(sub)
    learner_cli.set_experiment_finder(resolve_experiment, _experiment_list_text)
    learner_cli.add_bench_commands(bench)

    p = sub.add_parser("report", help="a layered run's tables (seed 000 Tables 3, 4, the t-test) and Fig 4 "
                                      "into RUN_DIR/report/")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a folder made by ers7 learn EXPERIMENT.toml")
    p.set_defaults(func=cmd_report)
    return ap


def _experiment_list_text() -> str:
    from lab.paths import EXPERIMENTS_DIR, describe

    return "\n".join(f"experiment {n}: {d}" for n, d in describe(EXPERIMENTS_DIR))


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING if a.verbose else logging.ERROR,
                        format="%(levelname)s %(name)s: %(message)s")
    one_core_per_robot()
    try:
        rc = a.func(a)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at interpreter exit
        return rc
    except ConfigError as e:
        print(f"ers7: error: {e}", file=sys.stderr)
        return 2
    except Ers7Error as e:
        print(f"ers7: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("ers7: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`ers7 run ... | head`): not an error of ours; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141

