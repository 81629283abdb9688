"""Docs that are true (issue 12 item 8): every shell command in ``README.md`` and ``docs/*.md``
and every command of the README's "Commands" table is run here -- as written, shortened, or as a
parsed usage line -- or skipped with the reason, and the report keys the docs name beside it are
checked in what it prints.

``COMMANDS`` is the one table: the command as the docs write it (continuations joined, comment
and repeated spaces dropped) -> how it is run. A command found in the docs but not in the table
fails, and so does an entry the docs no longer hold. The commands run in a scratch folder that
links the checkout's data (``scenarios/``, ``experiments/``, ``runtime/motion/gaits/``, file by
file, with the shortened copies of ``SHORT_COPIES``), so whatever they write stays out of the tree.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import ROOT

DOCS = ("README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")))
SHELL_LANGS = {"bash", "sh", "shell", "console"}
#: first words that make a plain ``` block a block of commands (``ers7:`` -- an error line -- does not)
COMMAND_WORDS = {"ers7", ".venv/bin/ers7", "python", "python3", "bash", "sh", "sudo", "candump", "cansend",
                 "cantools", "pip"}
#: -P: the scratch folder's runtime/ (gait files) must not shadow the runtime package
ERS7 = (sys.executable, "-P", "-m", "lab.cli")
TIMEOUT_S = 300


# --- what the docs say ------------------------------------------------------------------------


def _fenced_blocks(text: str):
    """(language, 1-based line of the first body line, body lines) of every ``` block."""
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"\s*```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not re.match(r"\s*```\s*$", lines[j]):
            j += 1
        yield m.group(1), i + 2, lines[i + 1:j]
        i = j + 1


def _same_program(command: str) -> str:
    """``.venv/bin/ers7 ...`` and ``ers7 ...`` are one command (the console script either way)."""
    return re.sub(r"^\.venv/bin/ers7 ", "ers7 ", command)


def _commands_of_block(first_line: int, body: list[str]):
    """(line, command) per logical line: ``\\`` continuations joined, ``# comments`` and a ``$ `` prompt
    dropped, runs of spaces made one."""
    held, start = "", first_line
    for n, line in enumerate(body, first_line):
        if not held:
            start = n
        line = re.sub(r"\s+#.*$", "", line) if not line.lstrip().startswith("#") else ""
        if line.rstrip().endswith("\\"):
            held += line.rstrip()[:-1] + " "
            continue
        text = " ".join((held + line).split())
        held = ""
        if text.startswith("$ "):
            text = text[2:]
        if text:
            yield start, _same_program(text)


def _table_commands(text: str):
    """(line, command) for every backticked span in the first column of README's "Commands" table."""
    lines = text.splitlines()
    start = lines.index("## Commands")
    for n, line in enumerate(lines[start + 1:], start + 2):
        if line.startswith("## "):
            break
        if not line.startswith("|") or re.match(r"\|[-| ]+\|$", line):
            continue
        first = re.split(r"(?<!\\)\|", line)[1]
        for span in re.findall(r"`([^`]+)`", first):
            if span != "command":
                yield n, _same_program(" ".join(span.replace("\\|", "|").split()))


def doc_commands() -> dict[str, list[str]]:
    """Every command the docs show -> where (``FILE:LINE``)."""
    found: dict[str, list[str]] = {}
    for name in DOCS:
        text = (ROOT / name).read_text(encoding="utf-8")
        for lang, first, body in _fenced_blocks(text):
            words = next((ln.split() for ln in body if ln.strip()), [""])
            if lang in SHELL_LANGS or (lang == "" and words[0] in COMMAND_WORDS):
                for n, cmd in _commands_of_block(first, body):
                    found.setdefault(cmd, []).append(f"{name}:{n}")
        if name == "README.md":
            for n, cmd in _table_commands(text):
                found.setdefault(cmd, []).append(f"{name}:{n} (Commands table)")
    return found


# --- how each is run --------------------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    """Run it and check its exit code, the report keys the docs name and the files they say it
    writes. ``sub``: (old, new) replacements that shorten it or point it at this test's files
    (each old text must be in the command); ``add``: arguments appended; ``argv``: a concrete
    command run in its place (a usage line with placeholders, a script's ers7 step). In all three
    ``{work}`` is the scratch folder, ``{root}`` the checkout and ``{run:ID}`` the run folder printed
    by the entry ``ID``.
    ``[--flag]`` is run with the flag."""

    why: str = ""
    sub: tuple[tuple[str, str], ...] = ()
    add: str = ""
    argv: str | None = None
    keys: tuple[str, ...] = ()  # in the --json object, or as `key:` lines of the text report
    values: tuple[tuple[str, str], ...] = ()  # (key, value) the docs print for a seeded, lockstep run
    files: tuple[str, ...] = ()
    json_files: tuple[tuple[str, tuple[str, ...]], ...] = ()  # (file, keys its JSON object has)
    doc: str | None = None  # another doc that names the keys, beside the ones holding the command
    rc: int = 0
    id: str | None = None
    needs: tuple[str, ...] = ()
    pair: str | None = None  # the command that runs beside it, as a second process
    fresh: tuple[str, ...] = ()  # folders removed before it runs, so that it must write them


@dataclass(frozen=True)
class Parse:
    """Not run (``why``); every flag of it (each alternative of ``a|b``) must parse, with sample
    values for the placeholders, and be listed by its subcommand's ``--help``; the shipped files it
    names must exist."""

    why: str


@dataclass(frozen=True)
class Same:
    """The very ers7 command of another entry, run there, after a step that is not run (``why``)."""

    key: str
    why: str


@dataclass(frozen=True)
class Skip:
    why: str


#: copies with fewer trials, traversals or iterations, in place of the files of that name
SHORT_COPIES: dict[str, tuple[tuple[str, str], ...]] = {
    "scenarios/acquire.toml": (("trials = 12", "trials = 1"),),
    "scenarios/walk.toml": (("traversals = 3", "traversals = 1"),),
    "scenarios/gait-trial.toml": (("traversals = 3", "traversals = 1"),),
    "experiments/chin-pinch-short.toml": (("iterations = 2", "iterations = 1"), ("t = 8", "t = 2"),
                                          ("trials = 12", "trials = 1"), ("trials = 20", "trials = 1"),
                                          ("chunk_trials = 10", "chunk_trials = 1")),
}

PG2 = "--optimiser-option t=2"  # two policies an iteration: the shortest policy-gradient run
SHORT = "experiments/chin-pinch-short.toml"
LAYERED_RUN = "ers7 learn experiments/chin-pinch-short.toml --robots 2"
RECORD = "ers7 run scenarios/acquire-one.toml --record /tmp/run.log"
LEARNER_RUN_FILES = ("config.json", "evaluations.jsonl", "checkpoint.json", "checkpoint.prev.json", "curve.png",
                     "summary.md")
UDP_GROUP = ("239.74.163.2", f"239.74.{os.getpid() % 250}.77")  # a group of its own: no other run meets it

COMMANDS: dict[str, Run | Parse | Same | Skip] = {
    # README: Quick start
    "bash scripts/install.sh && .venv/bin/ers7 learn experiments/chin-pinch-short.toml --robots 2":
        Same(LAYERED_RUN, "after scripts/install.sh, which installs system packages and the venv (not run)"),
    "bash scripts/run.sh":
        Run("scripts/run.sh is scripts/install.sh (not run), then this", argv="ers7 run scenarios/posture.toml",
            keys=("ticks", "max_tracking_error_rad", "rms_tracking_error_rad", "rejected_frames", "robot_time_s",
                  "wall_time_s", "realtime_factor", "late_commands"),
            values=(("ticks", "1353"), ("max_tracking_error_rad", "0.067098"), ("rms_tracking_error_rad", "0.008642"),
                    ("rejected_frames", "0"), ("robot_time_s", "10.848"), ("late_commands", "0"))),
    "bash scripts/test.sh": Skip("installs everything, boots a VM for vcan0 and runs the whole suite"),
    # README: Walking on the field
    "ers7 run --list": Run(),
    "ers7 run scenarios/walk.toml --json": Run("one traversal, not three (SHORT_COPIES)", keys=("speed_mm_s",)),
    "ers7 run scenarios/walk.toml --gait runtime/motion/gaits/kohl_stone_learned.toml":
        Run("one traversal, not three (SHORT_COPIES)", keys=("speed_mm_s",)),
    # README: Trials the robot runs on itself
    "ers7 run scenarios/acquire.toml --json":
        Run("one trial, not twelve (SHORT_COPIES)",
            keys=("trials", "captures", "outcomes", "robot_time_s", "wall_time_s")),
    "ers7 run scenarios/gait-trial.toml --json": Run("one traversal, not three (SHORT_COPIES)", keys=("speed_mm_s",)),
    "ers7 run scenarios/acquire.toml --video run.mp4":
        Run("one trial, not twelve (SHORT_COPIES)", keys=("video_frames", "video_codec"), files=("run.mp4",)),
    # README: Learning
    "ers7 learn --task gait-speed --task-option steer=false --optimiser policy_gradient --budget 300 --robots 2":
        Run("2 iterations of 2 policies, not 20 of 15", sub=(("--budget 300", f"{PG2} --budget 4"),),
            keys=("run folder", "evaluations"), files=tuple(f"{{run:straight}}/{f}" for f in LEARNER_RUN_FILES),
            doc="docs/learner.md", id="straight"),
    "ers7 learn --task gait-speed --task-option traversals=3 --optimiser policy_gradient --budget 345":
        Run("one traversal an evaluation, 2 iterations of 2 policies",
            sub=(("traversals=3", "traversals=1"), ("--budget 345", f"{PG2} --budget 4"))),
    "ers7 learn --help": Run(),
    "ers7 bench abstract":
        Run("one seed, one function, no noise, 30 evaluations, no volume figure",
            add="--seeds 1 --budget 30 --functions 1 --noise 0 --volume-seeds 0",
            files=("benchmarks/learner/abstract_fig11.png", "benchmarks/learner/abstract_table.md")),
    # README: The two sides as two processes
    "candump vcan0 | python -m cantools decode $(ers7 bus dbc)":
        Skip("needs vcan0 (tests/vcan/test_two_processes.py decodes a candump capture with cantools; "
             "`ers7 bus dbc` is run here)"),
    "ers7 robot --bus socketcan:vcan0 --scenario scenarios/posture.toml":
        Parse("needs vcan0: tests/vcan/test_two_processes.py runs the pair there; the same pair over "
              "udp_multicast is run here (docs/bus.md)"),
    "ers7 sim --bus socketcan:vcan0 --scenario scenarios/posture.toml":
        Parse("needs vcan0: tests/vcan/test_two_processes.py runs the pair there"),
    # README: Commands table
    "ers7 run SCENARIO [--bus URL] [--seed N] [--realtime] [--record FILE] [--gait FILE] [--video FILE] "
    "[--snapshot FILE.png] [--json] [--report FILE]": Parse("a usage line; its instances are the ers7 run commands above"),
    "ers7 sim --bus URL [--scenario S] [--realtime] [--seed N] [--ticks N] [--json] [--report FILE]":
        Parse("a usage line; an instance is docs/bus.md's udp_multicast pair"),
    "ers7 robot --bus URL [--scenario S] [--link-timeout-s SECONDS] [--json] [--report FILE]": Parse("a usage line; an instance is docs/bus.md's udp_multicast pair"),
    "ers7 bus dbc": Run(),
    "ers7 bench bus [--repeat N] [--json]": Run("twice, 500 ticks", sub=(("[--repeat N]", "--repeat 2 --ticks 500"),),
                                                 keys=("local_ticks_per_s_runs", "local_ticks_per_s_median")),
    "ers7 bench motion [--json]": Run(),
    "ers7 bench trial [--repeat N] [--json]": Run("one trial, not four, twice, and no profiled run",
                                                   sub=(("[--repeat N]", "--repeat 2"),), add="--trials 1 --no-profile",
                                                   keys=("realtime_factor_runs", "realtime_factor_median")),
    "ers7 bench pool [--evaluations 8] [--trials 3] [--robots 2] [--ray auto|yes|no] [--json]":
        Parse("runs one robot, a process pool and Ray over the batch (over 2 min); "
              "tests/lab/bench/test_pool.py runs a small batch"),
    "ers7 bench landing [--sensor head_tilt|chest_ir] [--gait G] [--trials 24] [--seeds 1,2,3,4] [--robots 2] "
    "[--quick] [--json]": Parse("about 2 min, and --quick 15 s; tests/lab/test_bench_landing.py runs it on one "
                                "robot and on two"),
    "ers7 bench recognition [--fast G] [--stable G] [--runs 4] [--robot-time-s 120] [--min-visible-px 30] "
    "[--robots N] [--out DIR] [--resume] [--quick] [--json]":
        Parse("a usage line; docs/REPRODUCTION.md's `ers7 bench recognition --quick` is run here, and "
              "tests/lab/test_recognition.py runs short ones"),
    "ers7 bench acquisition [--gaits G,G] [--trials 36] [--only PARAM,…] [--no-grid] [--oracle] [--out DIR] "
    "[--quick]": Parse("a usage line; docs/behaviors.md's `ers7 bench acquisition --quick` is run here"),
    "ers7 bench vision [--json]": Run("100 frames, not 500", add="--frames 100"),
    "ers7 bench calibration [--units 0,1,...] [--samples N] [--quick] [--json]":
        Run("its short variant", argv="ers7 bench calibration --quick --json", keys=("summary", "per_unit"),
            doc="docs/sensing.md"),
    "ers7 bench pose [--trials N] [--kick pose|default] [--json]":
        Run("one trial", argv="ers7 bench pose --trials 1 --kick pose --json"),
    "ers7 bench landscape [--json]": Run("its --quick version", add="--quick", files=("benchmarks/landscape.png",)),
    "ers7 replay LOG [--json] [--report FILE]":
        Run("LOG: the recording of docs/export.md's run",
            argv="ers7 replay {work}/run.log --json --report {work}/replay.json", keys=("reproduced", "verified"),
            json_files=(("{work}/replay.json", ("reproduced", "verified")),), doc="docs/bus.md", needs=("record",)),
    "ers7 export RUN.log --mcap run.mcap [--images jpeg|png|raw] [--json]":
        Parse("a usage line; docs/export.md's `ers7 export` is run here"),
    "ers7 vision calibrate …": Parse("its arguments are in docs/vision.md; --help parses"),
    "ers7 vision check TABLE": Run("TABLE: the shipped colour table", argv="ers7 vision check {root}/vision/default.ctab"),
    "ers7 learn …": Parse("its arguments are in docs/learner.md; --help parses"),
    "ers7 bench bbob":
        Run("bbob-noisy f101 in 2-D, one seed, 20 evaluations", add="--dims 2 --budget 20 --seeds 1 --functions 101",
            files=("benchmarks/learner/bbob_table.md",)),
    "ers7 learn EXPERIMENT.toml [--robots N] [--backend process|ray]":
        Parse(f"a usage line; its instance `{LAYERED_RUN}` is run here"),
    "ers7 report RUN_DIR [--before OLD/report/summary.json]":
        Parse("a usage line; its instance `ers7 report runs/chin-pinch-<id>` is run here, and "
              "tests/lab/test_layered.py runs --before"),
    "ers7 fit-sensing OUT_DIR [--grid 0,1,2] [--predict SCALE]":
        Run("one scale, one one-trial cell, on one robot",
            argv="ers7 fit-sensing {work}/fit --grid 1 --trials 1 --seeds 1 --robots 1",
            files=("{work}/fit/fit.json", "{work}/fit/fit.md", "{work}/fit/fit.png"), doc="docs/sensing.md"),
    # docs/REPRODUCTION.md
    "ers7 learn experiments/chin-pinch.toml --robots 2":
        Parse(f"the whole experiment, hours on 2 cores (about 5,700 trials and 3,100 traversals): its short version `{LAYERED_RUN}` is run here, and "
              "tests/lab/test_layered.py runs a tiny one end to end, killed and resumed"),
    "ers7 learn --resume runs/chin-pinch-<id> --robots 2":
        Run("the short run's folder", sub=(("runs/chin-pinch-<id>", "{run:short}"),),
            keys=("run folder", "gait a", "curve", "summary"), doc="README.md", needs=("short",)),
    "ers7 report runs/chin-pinch-<id>":
        Run("the short run's folder, its report/ removed first", sub=(("runs/chin-pinch-<id>", "{run:short}"),),
            fresh=("{run:short}/report",),
            files=("{run:short}/report/tables.md", "{run:short}/report/fig4_a.png", "{run:short}/report/summary.md"),
            json_files=(("{run:short}/report/summary.json", ("results", "paths", "findings")),),
            doc="docs/learner.md", needs=("short",)),
    LAYERED_RUN:
        Run("L2 one iteration of 2 one-trial policies, 1-trial evaluations (SHORT_COPIES)",
            keys=("run folder", "gait a", "curve", "summary"), doc="README.md", id="short",
            files=("{run:short}/experiment.json", "{run:short}/stages.json", "{run:short}/eval/a/evaluations.jsonl",
                   "{run:short}/report/fig4_a.png", "{run:short}/report/summary.md")),
    "ers7 bench recognition --out benchmarks/recognition/after":
        Parse("8 runs of 120 s of robot time, about 70 s on one core; its smoke version `--quick` is run here"),
    "ers7 bench recognition --out benchmarks/recognition/after --resume":
        Parse("the whole run again, keeping its finished runs; tests/lab/test_recognition.py resumes a short one"),
    "ers7 bench recognition --quick --out runs/recognition-quick":
        Run(files=("runs/recognition-quick/summary.json", "runs/recognition-quick/table3.md",
                   "runs/recognition-quick/runs/fast-seed1.json")),
    # docs/behaviors.md
    "ers7 bench acquisition --gaits kohl_stone_learned,l1_a --trials 36 --out runs/acq":
        Parse("hours on 2 cores (≈ 15 min per gait at 24 trials a cell); its smoke version `--quick` is run here"),
    "ers7 bench acquisition --only capture_dist_mm --trials 24":
        Parse("one sweep of 24-trial cells, about 10 min; its smoke version `--quick` (that sweep at two values) "
              "is run here"),
    "ers7 bench acquisition --quick": Run(files=("benchmarks/acquisition/summary.json",
                                                 "benchmarks/acquisition/sweeps.md")),
    # docs/bus.md
    "python -m can.viewer -i udp_multicast -c 239.74.163.2":
        Skip("interactive: a curses viewer that runs until it is quit; "
             "tests/lab/test_two_processes_udp.py drives it on a pseudo-terminal"),
    "ers7 robot --bus udp_multicast:239.74.163.2 --scenario scenarios/acquire-one.toml":
        Run("a multicast group of its own", sub=(UDP_GROUP,), keys=("finished",),
            pair="ers7 sim --bus udp_multicast:239.74.163.2 --scenario scenarios/acquire-one.toml", doc="README.md"),
    "ers7 sim --bus udp_multicast:239.74.163.2 --scenario scenarios/acquire-one.toml":
        Run("a multicast group of its own", sub=(UDP_GROUP,), keys=("finished",),
            pair="ers7 robot --bus udp_multicast:239.74.163.2 --scenario scenarios/acquire-one.toml", doc="README.md"),
    # docs/export.md
    RECORD:
        Run("into the scratch folder, not /tmp", sub=(("/tmp/", "{work}/"),), id="record",
            files=("{work}/run.log", "{work}/run.log.frames.npz", "{work}/run.log.meta.json",
                   "{work}/run.log.truth.jsonl.gz")),
    "ers7 export /tmp/run.log --mcap /tmp/run.mcap":
        Run("the recording made above, into the scratch folder", sub=(("/tmp/", "{work}/"), ("/tmp/", "{work}/")),
            keys=("mcap", "messages", "topics", "total_messages", "warnings", "wall_time_s"),
            files=("{work}/run.mcap",), needs=("record",)),
    # docs/learner.md
    "python -m learner learn --list": Run(),
    "python -m learner learn --config experiments/abstract_policy_gradient.toml --run-dir runs/pg1":
        Run(id="pg1", files=tuple(f"runs/pg1/{f}" for f in LEARNER_RUN_FILES)),
    "python -m learner learn --task abstract --task-option function=3 --task-option noise=0.2 --optimiser amoeba "
    "--budget 350 --robots 3": Run(),
    "python -m learner learn --resume runs/pg1": Run(needs=("pg1",)),
    "python -m learner bench abstract [--json]":
        Run("one seed, one function, no noise, 30 evaluations, no volume figure",
            add="--seeds 1 --budget 30 --functions 1 --noise 0 --volume-seeds 0"),
    "python -m learner bench bbob [--json]":
        Run("bbob-noisy f101 in 2-D, one seed, 20 evaluations", add="--dims 2 --budget 20 --seeds 1 --functions 101"),
    "ers7 learn --task gait-speed --task-option traversals=3 --optimiser policy_gradient --budget 345 --seed 21":
        Run("one traversal an evaluation, 2 iterations of 2 policies", id="steered",
            sub=(("traversals=3", "traversals=1"), ("--budget 345", f"{PG2} --budget 4"))),
    "ers7 learn --task gait-speed --task-option steer=false --optimiser policy_gradient --budget 345 --robots 2 "
    "--seed 1": Run("2 iterations of 2 policies", sub=(("--budget 345", f"{PG2} --budget 4"),)),
    "ers7 learn --task acquisition --optimiser policy_gradient --optimiser-option t=8 --budget 64":
        Run("2 iterations of 2 one-trial policies", add="--task-option trials=1",
            sub=(("t=8 --budget 64", "t=2 --budget 4"),)),
    "ers7 learn --task acquisition --task-option gait=l1_a --task-option drop_rate=0.05 --task-option jitter_ticks=3 "
    "--optimiser policy_gradient --optimiser-option t=8 --optimiser-option include_base=true --budget 24 --robots 2 "
    "--seed 1":
        Run("1 iteration of 2 one-trial policies under the same faults", add="--task-option trials=1",
            sub=(("t=8", "t=2"), ("--budget 24", "--budget 2"))),
    "ers7 learn export RUN_DIR --gait runtime/motion/gaits/mine.toml":
        Run("RUN_DIR: the steered gait-speed run above", sub=(("RUN_DIR", "{run:steered}"),),
            files=("runtime/motion/gaits/mine.toml",), needs=("steered",)),
    "ers7 learn experiments/chin-pinch.toml --robots 2 [--backend process|ray] [--run-dir DIR] [--seed N]":
        Parse(f"the whole experiment, hours on 2 cores (about 5,700 trials and 3,100 traversals): its short version `{LAYERED_RUN}` is run here"),
    "ers7 learn --resume DIR [--robots N]":
        Run("DIR: the short run's folder", argv="ers7 learn --resume {run:short} --robots 1", needs=("short",)),
    "ers7 report DIR": Same("ers7 report runs/chin-pinch-<id>", "DIR is a layered run's folder; tests/lab/test_compare.py "
                                                                "runs it on a comparison's"),
    # docs/learner.md: Comparisons (tests/lab/test_compare.py runs the short variants end to end,
    # resumes one after two kills, and writes their reports)
    "ers7 learn experiments/gait-pg.toml --robots 2":
        Parse("seed 002 on the robot, hours of robot time: gait-pg-short is run by tests/lab/test_compare.py"),
    "ers7 learn experiments/gait-compare.toml --robots 2":
        Parse("seed 003 Fig 9 on the robot, ~45 h of robot time: the comparison machinery is run by "
              "tests/lab/test_compare.py"),
    "ers7 learn experiments/gait-pg-from-l1a.toml --robots 2":
        Parse("seed 002 from a fast start, 5.3 h of robot time: the comparison machinery is run by "
              "tests/lab/test_compare.py"),
    **{f"ers7 learn experiments/stable-gait{h}-{w}.toml --robots 2":
       Parse("seed 004 on the robot, hours of robot time: its short variants are run by tests/lab/test_stable_gait.py "
             "and tests/lab/test_compare.py")
       for h in ("", "-head") for w in ("p1", "p2")},
    "ers7 learn experiments/stable-gait-p2-from-fast.toml --robots 2":
        Parse("seed 004 from the fast gait, hours of robot time: its machinery is the stable-gait short variant's"),
    "ers7 bench recognition --fast gait_trial_pg --stable benchmarks/stable_gait/gaits/stable_p2.toml "
    "--out benchmarks/recognition/stable_p2":
        Run("one run of 8 s a gait", sub=(("--out benchmarks/recognition/stable_p2", "--out {work}/rec_stable"),
                                          ("benchmarks/stable_gait", "{root}/benchmarks/stable_gait")),
            add="--runs 1 --robot-time-s 8"),
    "ers7 learn experiments/stable-gait-short.toml":
        Parse("run end to end, and reported, by tests/lab/test_stable_gait.py"),
    "ers7 learn --task stable-gait --task-option weights=p1 --task-option head=true --optimiser policy_gradient "
    "--optimiser-option t=19 --budget 38":
        Run("1 iteration of 2 one-traversal policies", add="--task-option traversals=1",
            sub=(("t=19 --budget 38", "t=2 --budget 2"),)),
    "ers7 learn experiments/acquisition-4p.toml --robots 2":
        Parse("seed 001 on the robot: acquisition-4p-short is run by tests/lab/test_compare.py"),
    "ers7 learn experiments/gait-pg-short.toml":
        Parse("run end to end, and reported, by tests/lab/test_compare.py"),
    "ers7 learn experiments/acquisition-4p-short.toml":
        Parse("run end to end, and reported, by tests/lab/test_compare.py"),
    "ers7 learn experiments/gait-compare-short.toml":
        Parse("the comparison of two methods in a run is run end to end by tests/lab/test_compare.py "
              "(on the abstract task) and the robot task by gait-pg-short there"),
}


# --- running them -----------------------------------------------------------------------------


@dataclass
class Result:
    command: str  # as run
    rc: int
    stdout: str
    stderr: str
    wall_s: float

    def report(self) -> dict:
        """The --json object on the last line, else the `key:` lines of the text report."""
        lines = self.stdout.strip().splitlines()
        if lines and lines[-1].startswith("{"):
            return json.loads(lines[-1])
        report: dict[str, str] = {}
        for ln in lines:  # the first `key: value` of a name (a top-level line comes before the nested ones)
            if m := re.match(r"\s*([^:\s][^:]*):(?:\s+(.*)|$)", ln):
                report.setdefault(m.group(1), (m.group(2) or "").strip())
        return report

    def run_folder(self) -> str:
        m = re.search(r"^run folder: (.+)$", self.stdout, re.M)
        assert m, f"{self.command}: printed no run folder"
        return m.group(1)


def _argv(command: str) -> list[str]:
    words = shlex.split(command)
    if words[0] == "ers7":
        return [*ERS7, *words[1:]]
    if words[0] == "python":
        return [sys.executable, "-P", *words[1:]]
    raise AssertionError(f"{command}: not an ers7 or python command")


class Runner:
    """Runs table entries in the scratch folder, once each, in the order their ``needs`` ask."""

    def __init__(self, work: Path):
        self.work = work
        self.results: dict[str, Result] = {}
        self.ids = {e.id: k for k, e in COMMANDS.items() if isinstance(e, Run) and e.id}

    def expand(self, text: str) -> str:
        text = text.replace("{work}", str(self.work)).replace("{root}", str(ROOT))
        return re.sub(r"\{run:(\w+)\}", lambda m: self.result(self.ids[m.group(1)]).run_folder(), text)

    def command(self, key: str) -> str:
        e = COMMANDS[key]
        text = e.argv or key
        for old, new in e.sub:
            assert old in text, f"{key}: {old!r} to replace is not in it"
            text = text.replace(old, new, 1)
        text = re.sub(r"\[(--[^]]+)\]", r"\1", f"{text} {e.add}".strip())
        assert not re.search(r"[][|&;<>$`]", text), f"{key}: still a placeholder or shell syntax: {text}"
        return self.expand(text)

    def result(self, key: str) -> Result:
        if key not in self.results:
            e = COMMANDS[key]
            for need in e.needs:
                self.result(self.ids[need])
            for folder in e.fresh:
                shutil.rmtree(self.work / self.expand(folder))
            keys = [key] if e.pair is None else [k for k in COMMANDS if k in (key, e.pair)]  # doc order
            procs, t0 = [], time.monotonic()
            for k in keys:
                cmd = self.command(k)
                procs.append((k, cmd, subprocess.Popen(_argv(cmd), cwd=self.work, text=True, env=_ENV,
                                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE)))
                time.sleep(0.3 if e.pair else 0)
            for k, cmd, p in procs:
                try:
                    out, err = p.communicate(timeout=TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    for *_, q in procs:
                        q.kill()
                    raise
                self.results[k] = Result(cmd, p.returncode, out, err, time.monotonic() - t0)
        return self.results[key]


_ENV = {**os.environ, "MPLBACKEND": "Agg"}


def _scratch(work: Path) -> None:
    """``work`` as a checkout's data folders: a link per shipped file, and the shortened copies."""
    for folder in ("scenarios", "experiments", "runtime/motion/gaits"):
        (work / folder).mkdir(parents=True)
        for f in sorted((ROOT / folder).iterdir()):
            (work / folder / f.name).symlink_to(f.resolve())
    for name, edits in SHORT_COPIES.items():
        text = (ROOT / name).read_text(encoding="utf-8")
        for old, new in edits:
            assert re.search(rf"^{re.escape(old)}\b", text, re.M), f"{name}: no line {old!r} to shorten"
            text = re.sub(rf"^{re.escape(old)}\b", new, text, count=1, flags=re.M)
        (work / name).unlink()
        (work / name).write_text(text, encoding="utf-8")


@pytest.fixture(scope="module")
def runner(tmp_path_factory) -> Runner:
    work = tmp_path_factory.mktemp("docs-commands")
    _scratch(work)
    return Runner(work)


def _entries(kind) -> list[str]:
    return [k for k, e in COMMANDS.items() if isinstance(e, kind)]


def _id(key: str) -> str:
    return re.sub(r"\s+", "_", key)[:70]


# --- the table against the docs ---------------------------------------------------------------


FOUND = doc_commands()


def test_the_extractor_finds_blocks_continuations_and_the_commands_table():
    assert any(w.endswith("(Commands table)") for w in FOUND["ers7 bus dbc"])
    joined = ("python -m learner learn --task abstract --task-option function=3 --task-option noise=0.2 "
              "--optimiser amoeba --budget 350 --robots 3")
    assert joined in FOUND  # a \ continuation
    assert "ers7 bench acquisition --quick" in FOUND  # a plain ``` block of commands
    assert not any(k.startswith("ers7:") for k in FOUND)  # an error line in a plain block is no command
    assert "ers7 run scenarios/walk.toml --json" in FOUND  # .venv/bin/ers7 is ers7, the comment dropped
    assert len(FOUND["ers7 bench abstract"]) == 2  # README's block and its Commands table


def test_every_command_in_the_docs_is_in_the_table():
    missing = {k: v for k, v in FOUND.items() if k not in COMMANDS}
    assert not missing, f"commands in the docs with no entry in COMMANDS (add how each is run): {missing}"


def test_every_entry_of_the_table_is_still_in_the_docs():
    gone = [k for k in COMMANDS if k not in FOUND]
    assert not gone, f"COMMANDS entries no doc holds any more (remove or update them): {gone}"


def _leaf_commands(parser: argparse.ArgumentParser, words: tuple[str, ...] = ("ers7",)):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield " ".join(words)
    for name, p in (subs[0].choices.items() if subs else ()):
        yield from _leaf_commands(p, (*words, name))


def test_every_command_of_the_cli_is_in_the_readme_commands_table():
    import lab.cli

    table = [c for c, where in FOUND.items() if any("Commands table" in w for w in where)]
    missing = [c for c in _leaf_commands(lab.cli.build_parser())
               if not any(t == c or t.startswith(c + " ") for t in table)]
    assert not missing, f"ers7 commands README's Commands table does not list: {missing}"


def test_the_table_refers_to_itself_consistently():
    for key, e in COMMANDS.items():
        if isinstance(e, Same):
            assert isinstance(COMMANDS.get(e.key), Run), key
            assert e.key in key or key.endswith(("RUN_DIR", "DIR")), key  # same command (or its usage line)
        if isinstance(e, Run):
            assert e.pair is None or COMMANDS[e.pair].pair == key, key
            ids = {x.id for x in COMMANDS.values() if isinstance(x, Run)}
            for need in (*e.needs, *re.findall(r"\{run:(\w+)\}", " ".join(
                    [e.argv or "", *(n for _, n in e.sub), *e.files, *(f for f, _ in e.json_files)]))):
                assert need in ids, f"{key}: no entry has id {need!r}"
            assert e.why or not (e.sub or e.add or e.argv), f"{key}: shortened without saying how"


@pytest.mark.parametrize("key", [k for k in _entries(Run) if COMMANDS[k].keys or COMMANDS[k].values], ids=_id)
def test_the_keys_checked_are_the_docs_words(key):
    e = COMMANDS[key]
    docs = {w.split(":")[0] for w in FOUND[key]} | ({e.doc} if e.doc else set())
    text = "\n".join((ROOT / d).read_text(encoding="utf-8") for d in docs)
    for k in e.keys:
        assert re.search(rf"(?<![\w-]){re.escape(k)}(?![\w-])", text), f"{key}: no doc of {sorted(docs)} names {k!r}"
    for k, v in e.values:
        assert re.search(rf"^{re.escape(k)}:\s+{re.escape(v)}(?!\S)", text, re.M), f"{key}: no doc prints {k}: {v}"


# --- run ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("key", _entries(Run), ids=_id)
def test_a_documented_command_does_what_the_docs_say(key, runner):
    e = COMMANDS[key]
    r = runner.result(key)
    assert r.rc == e.rc, f"{r.command}: exit {r.rc}\n{r.stderr[-3000:]}"
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    report = r.report()
    missing = [k for k in e.keys if k not in report]
    assert not missing, f"{r.command}: no {missing} in its report (has {sorted(report)[:60]})"
    wrong = {k: (v, report[k]) for k, v in e.values if str(report[k]) != v}
    assert not wrong, f"{r.command}: the docs print other values (docs, now): {wrong}"
    for f in e.files:
        path = Path(runner.expand(f))
        path = path if path.is_absolute() else runner.work / path
        assert path.is_file() and path.stat().st_size > 0, f"{r.command}: did not write {f}"
    for f, keys in e.json_files:
        doc = json.loads((runner.work / runner.expand(f)).read_text(encoding="utf-8"))
        assert set(keys) <= set(doc), f"{f}: no {set(keys) - set(doc)}"


# --- parse -------------------------------------------------------------------------------------

#: sample values for the placeholders of usage lines
SAMPLES = {"SCENARIO": "posture", "S": "posture", "URL": "virtual:ers7", "N": "1", "FILE": "x.toml",
           "FILE.png": "x.png", "G": "kohl_stone_learned", "G,G": "kohl_stone_learned,l1_a",
           "PARAM,…": "capture_dist_mm", "DIR": "runs/x", "LOG": "x.log", "RUN.log": "x.log", "RUN_DIR": "runs/x",
           "EXPERIMENT.toml": "experiments/chin-pinch.toml", "SECONDS": "30"}


def _parser_of(words: list[str]) -> tuple[argparse.ArgumentParser, list[str], list[str]]:
    """(the subcommand's parser, the subcommand words, the rest)."""
    if words[0] == "python":
        assert words[1:3] == ["-m", "learner"], words
        import learner.cli

        parser, words = learner.cli.build_parser(), words[3:]
    else:
        import lab.cli

        parser, words = lab.cli.build_parser(), words[1:]
    top, sub = parser, []
    while words:
        actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not actions or words[0] not in actions[0].choices:
            break
        parser = actions[0].choices[words[0]]
        sub.append(words.pop(0))
    return top, sub, words


@pytest.mark.parametrize("key", _entries(Parse), ids=_id)
def test_a_documented_usage_line_parses(key, capsys):
    words = key.replace("[", " ").replace("]", " ").split()
    top, sub, rest = _parser_of(words)
    with pytest.raises(SystemExit) as out:
        top.parse_args([*sub, "--help"])
    assert out.value.code == 0
    help_text = capsys.readouterr().out
    for flag in (w for w in rest if w.startswith("--")):
        assert re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", help_text), f"{key}: --help has no {flag}"
    if "…" in rest:
        return  # "see the docs": its --help is the usage line
    alternatives = [w.split("|") for w in rest if "|" in w]
    for i in range(max((len(a) for a in alternatives), default=1)):
        argv = list(sub)
        for w in rest:
            argv.append(w.split("|")[i % len(w.split("|"))] if "|" in w else SAMPLES.get(w, w))
        try:
            top.parse_args(argv)
        except SystemExit as e:
            pytest.fail(f"{key}: {argv} does not parse: {capsys.readouterr().err.strip()} (exit {e.code})")
    for w in rest:
        if re.match(r"(scenarios|experiments|runtime|scripts)/", w):
            assert (ROOT / w).is_file(), f"{key}: no {w}"


def _inline_commands() -> list[tuple[str, str]]:
    """(where, command) of every backticked ``ers7 ...`` / ``python -m learner ...`` in the docs'
    prose (outside ``` blocks and the Commands table, which the table above covers)."""
    out = []
    for name in DOCS:
        text = (ROOT / name).read_text(encoding="utf-8")
        if name == "README.md":
            start = text.index("## Commands")
            text = text[:start] + text[text.index("\n## ", start + 1):]
        text = re.sub(r"```.*?```", "", text, flags=re.S)
        for m in re.finditer(r"`((?:\.venv/bin/)?ers7 [^`]+|python -m learner [^`]+)`", text):
            out.append((f"{name}:{text[:m.start()].count(chr(10)) + 1}", _same_program(" ".join(m.group(1).split()))))
    return out


@pytest.mark.parametrize("where, command", _inline_commands(), ids=lambda x: _id(x))
def test_a_command_named_in_the_prose_has_those_subcommands_and_flags(where, command, capsys):
    """Prose names commands in part (`ers7 sim --lockstep-timeout-s`, `ers7 bench abstract|bbob`): each
    subcommand must exist and each flag be in its --help (what they do is for the table above)."""
    words = command.replace("[", " ").replace("]", " ").split()
    for i, w in enumerate(words[:3]):
        if "|" in w and not w.startswith("-"):  # `ers7 bench abstract|bbob`: each of them
            for alt in w.split("|"):
                test_a_command_named_in_the_prose_has_those_subcommands_and_flags(
                    where, " ".join([*words[:i], alt, *words[i + 1:]]), capsys)
            return
    top, sub, rest = _parser_of(words)
    assert sub, f"{where}: `{command}`: no such subcommand"
    parser = top
    for w in sub:
        parser = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[w]
    nested = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert not (nested and rest and not rest[0].startswith("-") and rest[0] != "…"), \
        f"{where}: `{command}`: {rest[0]!r} is not a subcommand of `{' '.join(sub)}`"
    help_text = parser.format_help()
    for flag in (w.split("=")[0] for w in rest if w.startswith("--")):
        assert re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", help_text), \
            f"{where}: `{command}`: `{' '.join(sub)}` has no {flag}"
