"""``ers7 bench ...``: the speed and quality benchmarks (results: ``benchmarks/RESULTS.md``)."""

from __future__ import annotations

from pathlib import Path

from ers7.errors import ConfigError
from ers7.validation import check_output_path
from lab.bench.bus import bench_bus
from lab.bench.landing import bench_landing
from lab.bench.landscape import bench_landscape
from lab.bench.machine import machine
from lab.bench.motion import bench_motion
from lab.bench.pool import bench_pool
from lab.bench.pose import add_bench_command as add_pose_bench
from lab.bench.trial import bench_trial
from lab.sim.camera_frames import make_vision_sampler
from lab.cli.common import MAX_COUNT, count, emit, positive_count, robots, seconds
from runtime.motion import FIG7_INITIAL, FIG7_LEARNED, L1_GAITS
from vision.bench import add_bench_command as add_vision_bench


def cmd_bench_bus(a) -> int:
    report = bench_bus(ticks=a.ticks, vcan=a.vcan, repeat=a.repeat)
    emit(report, a.json)
    return 0


def cmd_bench_motion(a) -> int:
    emit(bench_motion(ticks=a.ticks), a.json)
    return 0


def cmd_bench_trial(a) -> int:
    emit(bench_trial(trials=a.trials, seed=a.seed, profile=not a.no_profile, repeat=a.repeat), a.json)
    return 0


def _seed_list(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"--seeds {text!r}: must be integers separated by commas") from None
    if not seeds:
        raise ConfigError(f"--seeds {text!r}: names no seed")
    if not all(0 <= v <= MAX_COUNT for v in seeds):
        raise ConfigError(f"--seeds {text!r}: each seed must be 0 … 2**63 - 1")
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
        emit({k: v for k, v in r.items()}, True)
        return 0
    from lab.bench.acquisition import markdown

    print(markdown(r, sweeps), end="")
    print(f"written: {a.out / 'summary.json'}, {a.out / 'sweeps.md'}, {a.out / 'sweeps.png'}; "
          f"wall {r['wall_time_s']} s")
    return 0


def _unit_list(text: str) -> tuple[int, ...]:
    try:
        units = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"--units {text!r}: must be integers separated by commas") from None
    if not units or min(units) < 0 or max(units) > MAX_COUNT:
        raise ConfigError(f"--units {text!r}: must name robots 0 or above")
    return units


def cmd_bench_calibration(a) -> int:
    from lab.bench.calibration import bench_calibration

    units, samples = ((0, 1), 4) if a.quick else (_unit_list(a.units), a.samples)
    emit(bench_calibration(units=units, samples=samples, seed=a.seed), a.json)
    return 0


def cmd_bench_landing(a) -> int:
    trials, seeds = (4, (1,)) if a.quick else (a.trials, _seed_list(a.seeds))
    r = bench_landing(trials=trials, seeds=seeds, capture_sensor=a.sensor, gait=a.gait, robots=a.robots,
                      progress=not a.json)
    if a.json:
        emit(r, True)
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


def cmd_bench_recognition(a) -> int:
    import shlex
    import sys

    from lab.bench.recognition import GaitArm, RecognitionConfig, bench_recognition, markdown

    check_output_path("--out", a.out, folder=True)
    runs, robot_s = (1, 8.0) if a.quick else (a.runs, a.robot_time_s)
    config = RecognitionConfig(arms=(GaitArm("fast", a.fast), GaitArm("stable", a.stable)), runs=runs,
                               first_seed=a.first_seed, robot_time_s=robot_s, min_visible_px=a.min_visible_px)
    command = shlex.join(["ers7", *sys.argv[1:]]) if sys.argv[1:2] == ["bench"] else "ers7 bench recognition"
    r = bench_recognition(config, out=a.out, resume=a.resume, robots=a.robots, progress=not a.json, command=command)
    if a.json:
        emit({k: v for k, v in r.items() if k != "runs"}, True)
        return 0
    print(markdown(r), end="")
    print(f"written: {a.out / 'summary.json'}, {a.out / 'table3.md'}, {a.out / 'runs'}/; "
          f"robot {r['robot_time_s']} s, wall {r['wall_time_s']} s")
    return 0


def cmd_bench_pool(a) -> int:
    r = bench_pool(evaluations=a.evaluations, trials=a.trials, robots=a.robots, seed=a.seed, ray=a.ray)
    if a.json:
        emit(r, True)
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
    emit(bench_landscape(seed=a.seed, seeds=a.seeds, random_n=a.random, png_path=a.png, quick=a.quick), a.json)
    return 0


def add_bench_command(sub):
    """``bench`` and its benchmarks on the ``ers7`` parser's subcommands; returns the bench
    subparsers (the learner adds its own benchmarks there)."""
    p = sub.add_parser("bench", help="speed and quality benchmarks (results: benchmarks/RESULTS.md)")
    bench = p.add_subparsers(dest="bench_command", required=True)
    q = bench.add_parser("bus", help="lockstep ticks per second over the bus")
    q.add_argument("--ticks", type=positive_count, default=5000)
    q.add_argument("--vcan", default="auto", choices=("auto", "yes", "no"),
                   help="also measure over socketcan:vcan0 (auto: if it exists)")
    q.add_argument("--repeat", type=positive_count, default=1,
                   help="measure the buses in turn this many times; report the best, each run and the median")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_bus)
    q = bench.add_parser("motion", help="cost per 8 ms tick: gait + bus + servos + body + physics")
    q.add_argument("--ticks", type=positive_count, default=3000)
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_motion)

    q = bench.add_parser("trial", help="robot seconds per wall second of acquisition trials, whole stack")
    q.add_argument("--trials", type=positive_count, default=4)
    q.add_argument("--seed", type=count, default=0)
    q.add_argument("--no-profile", action="store_true", help="skip the profiled run that gives cost shares")
    q.add_argument("--repeat", type=positive_count, default=1,
                   help="time the run this many times; report the best, each run and the median")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_trial)

    q = bench.add_parser("landing", help="where acquisition lands: the seeds' initial vs learned policies")
    q.add_argument("--trials", type=positive_count, default=24, help="trials per policy and seed (default 24)")
    q.add_argument("--seeds", default="1,2,3,4", help="trial seeds, comma-separated (default 1,2,3,4)")
    q.add_argument("--sensor", default="head_tilt", choices=("head_tilt", "chest_ir"),
                   help="capture sensor: head_tilt compares seed 000's policies, chest_ir seed 001's")
    q.add_argument("--gait", default=FIG7_LEARNED, help="gait TOML or shipped name")
    q.add_argument("--robots", type=robots, default=2, help="simulated robots (processes) in parallel")
    q.add_argument("--quick", action="store_true", help="a smoke version: 4 trials, seed 1")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_landing)

    q = bench.add_parser("acquisition", help="capture rate against each policy parameter, and ground truth's "
                                             "account of why trials fail (issue 11)")
    q.add_argument("--gaits", default=FIG7_LEARNED,
                   help="shipped gait names, comma-separated (default kohl_stone_learned)")
    q.add_argument("--trials", type=positive_count, default=36, help="trials per cell, a multiple of 12 (default 36)")
    q.add_argument("--robots", type=robots, default=2, help="simulated robots (processes) in parallel")
    q.add_argument("--out", type=Path, default=Path("benchmarks/acquisition"),
                   help="folder for cells.jsonl (resumable), summary.json, sweeps.md, sweeps.png")
    q.add_argument("--no-grid", action="store_true", help="the one-at-a-time sweeps only")
    q.add_argument("--only", default=None, help="sweep only these parameters, comma-separated")
    q.add_argument("--oracle", action="store_true",
                   help="diagnosis: the behaviour reads the true ball instead of its own estimate")
    q.add_argument("--quick", action="store_true", help="a smoke version: capture_dist at two values, 12 trials")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_acquisition)

    q = bench.add_parser("recognition", help="seed 004 Table 3: true/false positive ratios of vision against "
                                             "ground truth, on a fast and a steady gait")
    q.add_argument("--fast", default=L1_GAITS[0],
                   help=f"the fast gait: a shipped name or a gait file (default {L1_GAITS[0]})")
    q.add_argument("--stable", default=FIG7_INITIAL,
                   help=f"the steady gait: a shipped name or a gait file (default {FIG7_INITIAL})")
    q.add_argument("--runs", type=positive_count, default=4, help="runs per gait, seeds first-seed.. (default 4)")
    q.add_argument("--first-seed", type=count, default=1)
    q.add_argument("--robot-time-s", type=seconds, default=120.0, help="robot time per run (default 120 s)")
    q.add_argument("--min-visible-px", type=positive_count, default=30,
                   help="visible pixels that put an object in view (default 30)")
    q.add_argument("--robots", type=robots, default=1, help="simulated robots (processes) in parallel")
    q.add_argument("--out", type=Path, default=Path("benchmarks/recognition"),
                   help="folder for runs/*.json (one a run), summary.json, table3.md")
    q.add_argument("--resume", action="store_true", help="keep the runs already in --out (same configuration)")
    q.add_argument("--quick", action="store_true", help="a smoke version: 1 run a gait of 8 s")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_recognition)

    q = bench.add_parser("pool", help="parallel efficiency of a pool of robots: processes and Ray vs one robot")
    q.add_argument("--evaluations", type=positive_count, default=8, help="policy evaluations in the batch (default 8)")
    q.add_argument("--trials", type=positive_count, default=3, help="acquisition trials per evaluation (default 3)")
    q.add_argument("--robots", type=robots, default=2, help="robots in the pool (default 2)")
    q.add_argument("--seed", type=count, default=0)
    q.add_argument("--ray", default="auto", choices=("auto", "yes", "no"), help="also on a local Ray cluster")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_pool)

    q = bench.add_parser("landscape", help="gait speed landscape: Fig 7 gaits, sweeps, random gaits")
    q.add_argument("--seed", type=count, default=0)
    q.add_argument("--seeds", type=positive_count, default=5, help="seeds per speed figure")
    q.add_argument("--random", type=count, default=30, help="random gaits from the policy bounds")
    q.add_argument("--png", default="benchmarks/landscape.png", help="where to write the sweep plot")
    q.add_argument("--quick", action="store_true", help="a small smoke version")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_landscape)

    q = bench.add_parser("calibration", help="near-ball distance and bearing error of robots built off their "
                                             "drawing (fieldsim.tolerances), slow and fast gait, error scale fitted, 1 and 0")
    q.add_argument("--units", default="0,1,2,3,4,5,6,7", help="robots of the pool, comma-separated")
    q.add_argument("--samples", type=positive_count, default=40, help="walking frames per robot, gait and scale")
    q.add_argument("--seed", type=count, default=0)
    q.add_argument("--quick", action="store_true", help="a small smoke version (robots 0, 1; 4 frames)")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bench_calibration)

    add_vision_bench(bench, make_vision_sampler, host=machine)
    add_pose_bench(bench, count, positive_count)
    return bench
