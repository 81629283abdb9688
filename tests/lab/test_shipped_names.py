"""Shipped scenarios and experiments are package data, found by name (issue 12 item 4)."""

from __future__ import annotations

import json
import tomllib

import pytest

from lab.cli import main
from lab.paths import EXPERIMENTS_DIR, SCENARIOS_DIR, resolve_experiment, resolve_scenario

from tests.conftest import ROOT


def test_every_shipped_file_is_package_data():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["lab"]
    lab = ROOT / "lab"
    shipped = {p for pattern in data for p in lab.glob(pattern)}
    assert shipped == set(SCENARIOS_DIR.glob("*.toml")) | set(EXPERIMENTS_DIR.glob("*.toml"))
    assert len(shipped) >= 10


def test_the_checkouts_paths_and_the_package_folders_are_the_same_files():
    assert (ROOT / "scenarios" / "posture.toml").resolve() == (SCENARIOS_DIR / "posture.toml").resolve()
    assert (ROOT / "experiments" / "chin-pinch.toml").resolve() == (EXPERIMENTS_DIR / "chin-pinch.toml").resolve()


@pytest.mark.parametrize("given", ["posture", "posture.toml", "scenarios/posture.toml"])
def test_a_scenario_by_name_or_path(given, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert resolve_scenario(given).resolve() == (SCENARIOS_DIR / "posture.toml").resolve()


def test_a_name_that_is_neither_lists_the_shipped_ones(capsys):
    assert main(["run", "postur"]) == 2
    err = capsys.readouterr().err
    assert "scenario 'postur': no such file, and not a shipped scenario" in err and "posture" in err
    assert len(err.strip().splitlines()) == 1


def test_a_checkout_path_given_outside_the_checkout_names_the_shipped_file(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # scenarios/walk.toml is the checkout's path; here it does not exist
    assert main(["run", "scenarios/walk.toml"]) == 2
    err = capsys.readouterr().err
    assert "the shipped scenario of that name is 'walk'" in err and len(err.strip().splitlines()) == 1
    assert main(["learn", "experiments/gait-pg-short.toml"]) == 2
    assert "the shipped experiment of that name is 'gait-pg-short'" in capsys.readouterr().err


def test_run_list_names_every_shipped_scenario_with_its_description(capsys):
    assert main(["run", "--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml"))
    assert all(len(ln.split(maxsplit=1)) == 2 for ln in lines)


def test_run_without_a_scenario_says_so(capsys):
    assert main(["run"]) == 2
    assert "needs a scenario" in capsys.readouterr().err


def test_ers7_run_by_name_runs_the_shipped_scenario(capsys):
    assert main(["run", "posture", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["finished"]


def test_experiments_by_name_and_in_the_list(capsys):
    assert resolve_experiment("chin-pinch-short") == EXPERIMENTS_DIR / "chin-pinch-short.toml"
    assert main(["learn", "--list"]) == 0
    out = capsys.readouterr().out
    assert "experiment chin-pinch-short: " in out and "experiment abstract_amoeba: " in out
    assert main(["learn", "chin-pinch-shrt"]) == 2
    assert "experiment 'chin-pinch-shrt': no such file" in capsys.readouterr().err
