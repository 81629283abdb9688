"""`ers7 learn export RUN_DIR --gait out.toml`: a gait run's incumbent as a gait file --gait accepts."""

from __future__ import annotations

import json
import subprocess
import sys

from lab.cli import main
from lab.experiments.tasks import gait_params
from runtime.motion import load_gait

from tests.conftest import ROOT


def _learn(run, *extra) -> None:
    assert main(["learn", "--task", "gait-speed", "--task-option", "steer=false", "--optimiser", "policy_gradient",
                 "--optimiser-option", "t=3", "--budget", "6", "--seed", "4", "--run-dir", str(run),
                 "--no-progress", *extra]) == 0


def test_export_writes_the_incumbent_as_a_gait_file_that_walks(tmp_path, capsys):
    run = tmp_path / "run"
    log = tmp_path / "trials.jsonl"
    _learn(run, "--task-option", f"trial_log={json.dumps(str(log))}")
    out = tmp_path / "gaits" / "mine.toml"
    assert main(["learn", "export", str(run), "--gait", str(out), "--comment", "measured: nothing yet"]) == 0
    assert main(["learn", "export", str(run), "--policy", str(tmp_path / "p.json")]) == 0
    pol = json.loads((tmp_path / "p.json").read_text())
    assert pol["which"] == "incumbent" and pol["iterations"] == 2 and pol["evaluations"] == 6
    # the file holds exactly the run's incumbent, and says where it came from
    assert load_gait(out) == gait_params(pol["policy"])
    text = out.read_text()
    assert "--optimiser policy_gradient" in text and "--seed 4" in text and "measured: nothing yet" in text
    assert "6 evaluations in 2 iterations" in text and "robot time" in text
    # the best observed policy on request
    best = tmp_path / "best.toml"
    assert main(["learn", "export", str(run), "--gait", str(best), "--which", "best"]) == 0
    # --gait accepts it
    r = subprocess.run([sys.executable, "-m", "lab.cli", "run", "scenarios/walk.toml", "--gait", str(out), "--json"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.splitlines()[-1])["speed_mm_s"] > 50.0


def test_export_refuses_bad_input_naming_it(tmp_path, capsys):
    assert main(["learn", "export", str(tmp_path / "none"), "--gait", str(tmp_path / "g.toml")]) == 2
    assert "no readable run" in capsys.readouterr().err
    assert main(["learn", "export", str(tmp_path)]) == 2
    assert "needs a format" in capsys.readouterr().err
    assert main(["learn", "--gait", str(tmp_path / "g.toml"), "--task", "abstract"]) == 2
    assert "--gait goes with `learn export RUN_DIR`" in capsys.readouterr().err
    run = tmp_path / "abstract"
    assert main(["learn", "--task", "abstract", "--optimiser", "hill_climbing", "--optimiser-option", "t=2",
                 "--budget", "2", "--run-dir", str(run), "--no-progress"]) == 0
    assert main(["learn", "export", str(run), "--gait", str(tmp_path / "g.toml")]) == 2
    assert "not one of gait12, stable_gait11, stable_gait15" in capsys.readouterr().err
    _learn(tmp_path / "gait")
    assert main(["learn", "export", str(tmp_path / "gait"), "--gait", str(tmp_path / "g.txt")]) == 2
    assert "must end in .toml" in capsys.readouterr().err
