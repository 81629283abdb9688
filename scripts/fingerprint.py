#!/usr/bin/env python3
"""Fingerprints of every shipped scenario report and of two short learning runs.

A refactor that must not change behaviour is checked by running this before and after and
diffing the two outputs: one line per run, its deterministic content (every report field but
the wall-clock ones) as canonical JSON and its SHA-256.  Runs go through the ``ers7`` console
script, so the same command checks any layout of the code.

    .venv/bin/python scripts/fingerprint.py > before.txt
    ... change ...
    .venv/bin/python scripts/fingerprint.py > after.txt && diff before.txt after.txt
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the CLI by module, so a checkout on PYTHONPATH is measured rather than the installed one
CLI = ("import sys\ntry:\n    from lab.cli import main\nexcept ImportError:\n    from ers7.cli import main\n"
       "sys.exit(main())")
ERS7 = [sys.executable, "-c", CLI]

#: report fields that measure the wall clock, not the simulation
WALL_KEYS = ("wall", "realtime_factor", "latency", "jitter", "elapsed", "timestamp", "created", "run_dir",
             "record", "log", "profile", "seconds_per")

RUNS = [
    ("posture", ["run", "scenarios/posture.toml", "--json", "--seed", "0"]),
    ("walk", ["run", "scenarios/walk.toml", "--json", "--seed", "0"]),
    ("walk-pg-gait", ["run", "scenarios/walk.toml", "--json", "--seed", "3",
                      "--gait", "runtime/motion/gaits/sim_learned_pg.toml"]),
    ("acquire-one", ["run", "scenarios/acquire-one.toml", "--json", "--seed", "1"]),
    ("acquire", ["run", "scenarios/acquire.toml", "--json", "--seed", "0"]),
    ("gait-trial", ["run", "scenarios/gait-trial.toml", "--json", "--seed", "0"]),
]


def strip(value):
    """``value`` without its wall-clock fields (recursively)."""
    if isinstance(value, dict):
        return {k: strip(v) for k, v in value.items() if not any(w in k for w in WALL_KEYS)}
    if isinstance(value, list):
        return [strip(v) for v in value]
    return value


def line(name: str, value) -> str:
    text = json.dumps(strip(value), sort_keys=True)
    return f"{name} {hashlib.sha256(text.encode()).hexdigest()[:16]} {text}"


def run_json(args: list[str]) -> dict:
    out = subprocess.run([*ERS7, *args], cwd=ROOT, capture_output=True, text=True)
    if out.returncode not in (0, 1):
        raise SystemExit(f"ers7 {' '.join(args)} failed ({out.returncode}):\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def learn(name: str, task_args: list[str]) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        out = subprocess.run([*ERS7, "learn", *task_args, "--run-dir", str(run_dir), "--no-progress"],
                             cwd=ROOT, capture_output=True, text=True)
        if out.returncode != 0:
            raise SystemExit(f"ers7 learn {' '.join(task_args)} failed:\n{out.stderr}")
        evals = [json.loads(x) for x in (run_dir / "evaluations.jsonl").read_text().splitlines() if x.strip()]
        # records carry their digest since #13; fingerprint the evaluations themselves, as before
        evals = [{k: v for k, v in e.items() if k != "sha256"} for e in evals]
        # a pool of robots appends evaluations as they finish; the run's content is their set
        return line(name, sorted(evals, key=lambda e: (e["iteration"], e["candidate"])))


def main() -> None:
    only = set(sys.argv[1:])
    for name, args in RUNS:
        if not only or name in only:
            print(line(name, run_json(args)), flush=True)
    if not only or "learn-gait" in only:
        print(learn("learn-gait", ["--task", "gait-speed", "--optimiser", "policy_gradient", "--budget", "8", "--optimiser-option", "t=4",
                                   "--seed", "5", "--robots", "2"]), flush=True)
    if not only or "learn-acquire" in only:
        print(learn("learn-acquire", ["--task", "acquisition", "--optimiser", "policy_gradient", "--optimiser-option", "t=2", "--budget", "4",
                                      "--seed", "2", "--task-option", "trials=2"]), flush=True)


if __name__ == "__main__":
    main()
