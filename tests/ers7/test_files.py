"""Atomic writes go through an exclusive temporary file in the target's folder: a planted
``<name>.tmp`` (file or symlink) is never written through, and a failed write leaves nothing."""

from __future__ import annotations

import os

import pytest

from ers7.files import atomic_write
from learner.config import RunConfig
from learner.run import run_learning
from learner.tasks import TaskSpec
from vision.colour_table import ColourTable, default_table


def _plant(folder, name):
    """A symlink at the old fixed temporary name, pointing at a file that must stay untouched."""
    victim = folder / "victim.txt"
    victim.write_text("keep me")
    os.symlink(victim, folder / f"{name}.tmp")
    return victim


def test_atomic_write_ignores_a_planted_tmp_and_leaves_no_temporary(tmp_path):
    victim = _plant(tmp_path, "a.json")
    atomic_write(tmp_path / "a.json", "new")
    assert (tmp_path / "a.json").read_text() == "new" and victim.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.json.tmp", "victim.txt"]
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError):
        atomic_write(tmp_path / "d", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.json.tmp", "d", "victim.txt"]


def test_checkpoints_and_colour_tables_do_not_write_through_a_planted_tmp(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    victim = _plant(run, "checkpoint.json")
    cfg = RunConfig(TaskSpec("abstract", {"function": 1}), "hill_climbing", {"t": 2}, budget_evaluations=4)
    run_learning(cfg, run, progress=False)
    assert victim.read_text() == "keep me"
    table_victim = _plant(tmp_path, "t.ct")
    default_table().save(tmp_path / "t.ct")
    assert ColourTable.load(tmp_path / "t.ct").to_bytes() == default_table().to_bytes()
    assert table_victim.read_text() == "keep me"
