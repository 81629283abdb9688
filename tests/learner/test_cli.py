"""The ``learn`` command: run folder contents, bad input, resume; experiment configs load;
``learner`` imports without the optional packages."""

from __future__ import annotations

import argparse
import tomllib
import json
import subprocess
import sys
from pathlib import Path

import pytest

import lab.experiments.tasks  # noqa: F401 -- registers the robot's tasks, as the ers7 command line does: the list below names them
from learner.cli import add_bench_commands, add_learn_command, main
from learner.errors import ConfigError, UnknownNameError
from learner.config import RunConfig, load_config

ROOT = Path(__file__).resolve().parents[2]
# learner run configs; files with a top-level `kind` are other runners' (tests/lab/test_layered*.py)
EXPERIMENTS = sorted(p for p in (ROOT / "experiments").glob("*.toml")
                     if "kind" not in tomllib.loads(p.read_text(encoding="utf-8")))


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "exp.toml"
    p.write_text(text)
    return p


BASE = '[task]\nname = "abstract"\nfunction = 2\nnoise = 0.1\n[optimiser]\nname = "hill_climbing"\nt = 5\n'


def test_learn_writes_the_run_folder(tmp_path, capsys):
    run_dir = tmp_path / "run"
    cfg = _write(tmp_path, "seed = 3\nbudget_evaluations = 40\n" + BASE)
    assert main(["learn", "--config", str(cfg), "--run-dir", str(run_dir), "--no-progress"]) == 0
    assert "evaluations: 40" in capsys.readouterr().out
    for name in ("config.json", "evaluations.jsonl", "checkpoint.json", "curve.png", "summary.md"):
        assert (run_dir / name).stat().st_size > 0, name
    lines = (run_dir / "evaluations.jsonl").read_text().splitlines()
    assert len(lines) == 40 and set(json.loads(lines[0])) == {
        "iteration", "candidate", "policy", "trial_seeds", "trial_scores", "score", "sha256"}
    assert (run_dir / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| x00 | 1 |" in (run_dir / "summary.md").read_text()
    # Resuming a finished run changes nothing and succeeds.
    before = (run_dir / "evaluations.jsonl").read_bytes()
    assert main(["learn", "--resume", str(run_dir), "--no-progress"]) == 0
    assert (run_dir / "evaluations.jsonl").read_bytes() == before


def test_two_seeded_runs_through_the_cli_are_identical(tmp_path):
    cfg = _write(tmp_path, "seed = 9\nbudget_evaluations = 30\n" + BASE)
    for d in ("a", "b"):
        assert main(["learn", "--config", str(cfg), "--run-dir", str(tmp_path / d), "--no-progress"]) == 0
    assert (tmp_path / "a/evaluations.jsonl").read_bytes() == (tmp_path / "b/evaluations.jsonl").read_bytes()


def test_robots_with_the_process_pool_match_inline(tmp_path):
    cfg = _write(tmp_path, "seed = 9\nbudget_evaluations = 20\ntrials_per_policy = 2\n" + BASE)
    assert main(["learn", "--config", str(cfg), "--run-dir", str(tmp_path / "a"), "--no-progress"]) == 0
    assert main(["learn", "--config", str(cfg), "--run-dir", str(tmp_path / "b"), "--no-progress",
                 "--robots", "2", "--backend", "process"]) == 0

    def records(d):
        return sorted((tmp_path / d / "evaluations.jsonl").read_text().splitlines())

    assert records("a") == records("b")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--task", "abstract", "--optimiser", "annealing"], "unknown optimiser 'annealing'; valid optimisers: amoeba, cma"),
        (["--task", "walk", "--optimiser", "amoeba"], "unknown task 'walk'; valid tasks: abstract, acquisition, bbob-noisy, gait-speed"),
        (["--task", "abstract", "--optimiser", "amoeba", "--task-option", "speed=3"], "task.speed = 3: unknown parameter"),
        (["--task", "abstract", "--optimiser", "amoeba", "--optimiser-option", "eta=2"], "optimiser.eta = 2: unknown option for amoeba"),
        (["--task", "abstract", "--optimiser", "amoeba", "--robots", "0"], "--robots = 0"),
    ],
)
def test_bad_names_and_options_exit_2_with_a_message(tmp_path, capsys, args, needle):
    assert main(["learn", *args, "--run-dir", str(tmp_path / "r"), "--no-progress"]) == 2
    assert needle in capsys.readouterr().err


@pytest.mark.parametrize(
    "extra, needle",
    [
        ("colour = 3\n", "config key 'colour' = 3: unknown"),
        ("[space.epsilon]\nx03 = -0.5\n", "x03.epsilon = -0.5: must be > 0"),
        ("[space.bounds]\nx03 = [0.2, 0.9]\n", "x03.bounds = [0.2, 0.9] exclude the start policy value 0.0"),
        ("[space.initial]\nx99 = 0.1\n", "space.initial.x99 = 0.1: unknown parameter"),
        ("[space.gain]\nx00 = 1\n", "space.gain = {'x00': 1}: unknown key"),
    ],
)
def test_bad_configs_are_refused_naming_key_and_value(tmp_path, extra, needle):
    # TOML tables must follow top-level keys, so a top-level extra goes first.
    text = extra + BASE if not extra.startswith("[") else BASE + extra
    with pytest.raises(ConfigError) as e:
        load_config(_write(tmp_path, text))
    assert needle in str(e.value)


def test_unknown_names_raise_unknown_name_error():
    with pytest.raises(UnknownNameError):
        RunConfig.from_mapping({"task": {"name": "abstract"}, "optimiser": {"name": "sgd"}})


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.name for p in EXPERIMENTS])
def test_shipped_experiments_load(path):
    if "bbob" in path.name:
        pytest.importorskip("cocoex")
    if "cma" in path.name:
        pytest.importorskip("cma")
    cfg = load_config(path)
    assert cfg.budget_evaluations >= 1 and cfg.resolved_space().dim >= 2


def test_commands_attach_to_a_foreign_parser():
    parser = argparse.ArgumentParser(prog="ers7")
    sub = parser.add_subparsers(dest="cmd", required=True)
    add_learn_command(sub)
    bench = sub.add_parser("bench")
    add_bench_commands(bench.add_subparsers(dest="bench", required=True))
    a = parser.parse_args(["learn", "--task", "abstract", "--optimiser", "amoeba", "--robots", "3"])
    assert callable(a.func) and a.robots == 3
    b = parser.parse_args(["bench", "abstract", "--json", "--seeds", "1"])
    assert callable(b.func) and b.json
    c = parser.parse_args(["bench", "bbob", "--json", "--dims", "5"])
    assert callable(c.func) and c.dims == [5]


def test_importing_learner_needs_no_optional_package():
    code = (
        "import sys; import learner, learner.cli, learner.run, learner.evaluate, learner.stats, learner.tasks,"
        " learner.config, learner.folder, learner.report;"
        "bad = [m for m in ('cv2', 'can', 'ray', 'cma', 'nevergrad', 'cocoex', 'matplotlib') if m in sys.modules];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
