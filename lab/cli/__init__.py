"""The ``ers7`` command line.

    ers7 run SCENARIO [--bus URL] [--seed N] [--realtime] [--record FILE] [--json]   (a file or a shipped name)
    ers7 run --list                              (the shipped scenarios)
    ers7 sim --bus URL [--scenario S] [--realtime] [--seed N] [--json]
    ers7 robot --bus URL [--scenario S] [--json]
    ers7 bus dbc
    ers7 bench bus [--json]
    ers7 learn ... / ers7 bench abstract|bbob   (see docs/learner.md)
    ers7 learn experiments/chin-pinch.toml [--robots N]   (a layered experiment, lab/experiments/layered/schema.py)
    ers7 report RUN_DIR                         (its tables and Fig 4 into RUN_DIR/report/)
    ers7 export RUN.log --mcap run.mcap         (a recorded run for Foxglove, docs/export.md)

Exit codes: 0 success, 1 the job ran but failed (e.g. timeout), 2 bad input.
"""

from __future__ import annotations

import logging
import os
import sys

from ers7.errors import ConfigError, Ers7Error
from lab.sim.camera_frames import render_labelled_frames
from lab.cli.bench import add_bench_command
from lab.cli.common import Parser
from lab.cli.experiments import add_experiment_commands
from lab.cli.sim import add_sim_commands
from lab.media.export import add_export_command
from lab.process import one_core_per_robot
from vision.cli import add_vision_command


def build_parser() -> Parser:
    """The ``ers7`` parser: each area adds its own commands (python-can's per-tool modules)."""
    ap = Parser(prog="ers7", description="Simulated Sony Aibo ERS-7: body, bus, runtime, learning")
    ap.add_argument("-v", "--verbose", action="store_true", help="log link and body warnings")
    sub = ap.add_subparsers(dest="command", required=True)
    add_sim_commands(sub)
    bench = add_bench_command(sub)
    add_vision_command(sub, render_frames=render_labelled_frames)
    add_export_command(sub)
    add_experiment_commands(sub, bench)
    return ap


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

