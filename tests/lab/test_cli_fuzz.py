"""A fuzzer over the whole command line (issue 33 item 4), generated from the parser.

Every option and positional argument of every ``ers7`` subcommand (walked from
``lab.cli.build_parser``, so a new option is covered without a new test) is given values of the
wrong type, huge, negative, zero, NaN and infinite numbers, unicode and empty strings, and paths
that do not exist, are folders, are symlink loops or are unwritable.  Each case runs in process
through ``lab.cli.main`` with every run trapped (a simulation, a learning run, a process pool: the
input got past validation), under a wall-clock alarm.  A case must end in one of:

* exit 2, one line on stderr, no traceback (refused);
* the trap, or exit 0/1 without a traceback (the value is one the command takes: a zero seed, a
  unicode digit ``int`` reads, a folder that will be made).

A value of the wrong type for a typed option (text for a number, NaN or infinity for a count)
must be refused.  The default run takes every option once with a value chosen in rotation and a
fixed sample of the rest; ``ERS7_FUZZ_ALL=1`` runs every option with every value (a few minutes).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import importlib
import io
import multiprocessing.pool
import os
import random
import signal
from pathlib import Path

import pytest

import lab.experiments.tasks
import lab.sim.run
import learner.run
from lab.cli import build_parser, main


class Accepted(BaseException):
    """The input got past validation: something started to run.  A BaseException, so that no
    ``except Exception`` in the command swallows the trap or the alarm."""


def _options() -> list[tuple[tuple[str, ...], argparse.Action]]:
    """(subcommand path, action) for every option and positional that takes a value."""
    out = []

    def walk(p: argparse.ArgumentParser, path: tuple[str, ...]) -> None:
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    walk(sub, (*path, name))
            elif not isinstance(a, argparse._HelpAction) and a.nargs != 0 and path:
                out.append((path, a))
    walk(build_parser(), ())
    return out


OPTIONS = _options()

# the optional learners' libraries, imported before any alarm: an alarm that lands inside an
# import leaves a module half made (nevergrad's registry then refuses its own names)
for _lib in ("nevergrad", "cma", "cocoex"):
    try:
        importlib.import_module(_lib)
    except ImportError:
        pass

#: what each value is; "typed_bad" values must be refused by any option with a number type
VALUES = {
    "word": "abc", "empty": "", "fraction": "1.5", "nan": "nan", "inf": "inf", "-inf": "-inf", "overflow": "1e999",
    "unicode": "ünï", "fullwidth_digit": "１", "huge": "9" * 30, "negative": "-5", "zero": "0",
    "missing_path": "{tmp}/no/such/file", "folder": "{tmp}", "loop": "{loop}", "unwritable": "/proc/ers7-fuzz",
}
TYPED_BAD = {"word", "empty", "unicode", "nan", "inf", "-inf", "overflow"}

#: the other arguments a subcommand needs before the fuzzed one can be reached
BASE = {("run",): ["posture"], ("replay",): ["{tmp}/none.log"], ("export",): ["{tmp}/none.log", "--mcap", "{tmp}/o.mcap"],
        ("vision", "calibrate"): ["--out", "{tmp}/t.ctab"], ("vision", "check"): ["{tmp}/t.ctab"],
        ("report",): ["{tmp}/rd"], ("fit-sensing",): ["{tmp}/od"]}


def _is_typed(a: argparse.Action) -> bool:
    """An option whose parser converts to a number (int, float or one of our checked types)."""
    t = a.type
    return t is int or t is float or getattr(t, "__name__", "") in (
        "count", "positive_count", "robots", "seconds", "finite_nonnegative", "parse", "scale", "<lambda>")


def _argv(path, action, value: str, tmp: Path, loop: Path) -> list[str]:
    fill = lambda s: s.replace("{tmp}", str(tmp)).replace("{loop}", str(loop))  # noqa: E731
    base = [fill(b) for b in BASE.get(path, [])]
    v = fill(value)
    if action.option_strings:
        return [*path, *base, action.option_strings[-1], v]
    positionals = [b for b in base if not b.startswith("--")]
    rest = base[len(positionals):] if positionals else base
    return [*path, v, *positionals[1:], *rest]


def _cases(everything: bool) -> list[tuple[tuple[str, ...], argparse.Action, str]]:
    names = sorted(VALUES)
    rng = random.Random(33)
    out = []
    for i, (path, a) in enumerate(OPTIONS):
        if a.choices is not None:
            chosen = ["word", "empty"]
        elif everything:
            chosen = names
        else:
            chosen = [names[i % len(names)]] + (["word"] if _is_typed(a) else [])
            chosen += rng.sample(names, 1)
        out += [(path, a, n) for n in dict.fromkeys(chosen)]
    return out


CASES = _cases(os.environ.get("ERS7_FUZZ_ALL") == "1")


@pytest.fixture
def trapped(monkeypatch, tmp_path):
    """Nothing runs; the working folder is a fresh one (a case may write a default output)."""
    def boom(*a, **k):
        raise Accepted("the run started")

    monkeypatch.setattr(lab.sim.run, "lockstep_buffer", boom)
    monkeypatch.setattr(lab.experiments.tasks, "run_scenario", boom)
    monkeypatch.setattr(learner.run, "run_learning", boom)
    monkeypatch.setattr(concurrent.futures.ProcessPoolExecutor, "__init__", boom)
    monkeypatch.setattr(multiprocessing.pool.Pool, "__init__", boom)
    monkeypatch.chdir(tmp_path)


def _alarm(*_):
    raise Accepted("still running after the alarm: the input was taken")


@pytest.mark.parametrize("path, action, value", CASES,
                         ids=[f"{' '.join(p)} {a.option_strings[-1] if a.option_strings else a.dest}={v}"
                              for p, a, v in CASES])
def test_every_option_refuses_a_bad_value_in_one_line_or_takes_it(path, action, value, trapped, tmp_path, capsys):
    loop = tmp_path / "loop-a"
    loop.symlink_to(tmp_path / "loop-b")
    (tmp_path / "loop-b").symlink_to(loop)
    argv = _argv(path, action, VALUES[value], tmp_path, loop)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(2)  # a taken value runs until here: the trap catches most runs sooner
    taken = False
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main(argv)
            except SystemExit as e:  # argparse's own exits (--help is not fuzzed)
                rc = e.code
    except Accepted:
        rc, taken = None, True
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    err = capsys.readouterr().err
    assert "Traceback" not in err, (argv, err)
    if rc == 2:
        assert len(err.strip().splitlines()) == 1, (argv, err)
    else:
        assert taken or rc in (0, 1), (argv, rc, err)
        if _is_typed(action) and value in TYPED_BAD:
            pytest.fail(f"{' '.join(argv)}: a {value} value for a number option was taken (rc {rc})")
