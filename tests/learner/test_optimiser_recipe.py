"""The recipe "A new optimiser" in ``docs/learner.md`` holds: its class, read from the page,
passes the optimiser contract test and learns, checkpoints and resumes through a whole run."""

from __future__ import annotations

import re
import sys
import types

import numpy as np
import pytest

import learner.optimiser
from learner.config import RunConfig
from learner.folder import RunFolder, extend_budget
from learner.records import read_evaluations
from learner.run import run_learning
from learner.tasks import TaskSpec
from tests.conftest import ROOT
from tests.learner import test_optimisers as contract

NAME, PATH = "random_walk", "learner.random_walk:RandomWalk"


def _recipe_source() -> str:
    text = (ROOT / "docs" / "learner.md").read_text(encoding="utf-8")
    section = text.split("### A new optimiser", 1)[1]
    m = re.search(r"```python\n(.*?)```", section, re.S)
    assert m, "docs/learner.md: the recipe has no python block"
    return m.group(1)


@pytest.fixture
def registered(monkeypatch):
    """The recipe's module as ``learner.random_walk``, registered as the recipe says."""
    module = types.ModuleType("learner.random_walk")
    module.__package__ = "learner"
    monkeypatch.setitem(sys.modules, "learner.random_walk", module)  # before exec: dataclasses look it up
    exec(compile(_recipe_source(), "docs/learner.md (recipe)", "exec"), module.__dict__)
    monkeypatch.setitem(learner.optimiser.OPTIMISERS, NAME, PATH)
    return module


def test_the_recipes_optimiser_passes_the_contract_test(registered, small_space, sphere):
    contract.test_ask_is_in_bounds_and_repeatable_until_told(NAME, small_space)
    contract.test_tell_refuses_nan_wrong_length_and_foreign_policies(NAME, small_space)
    contract.test_two_seeded_runs_are_exactly_equal(NAME, small_space, sphere)
    contract.test_json_state_round_trip_mid_run_continues_identically(NAME, small_space, sphere)
    contract.test_improves_on_a_noise_free_sphere(NAME, small_space, sphere)
    # a name registered but left out of OURS and PEERS fails the registry's own test
    with pytest.raises(AssertionError):
        contract.test_registry_covers_ours_and_peers()
    with pytest.raises(learner.optimiser.ConfigError, match="optimiser.t = 0"):
        learner.optimiser.make_optimiser(NAME, small_space, np.random.default_rng(0), {"t": 0})


def test_the_recipes_optimiser_runs_checkpoints_and_resumes(registered, tmp_path):
    def config(budget: int) -> RunConfig:
        return RunConfig(TaskSpec("abstract", {"function": 2, "noise": 0.1}), NAME, {"t": 5},
                         budget_evaluations=budget, seed=7)

    whole = run_learning(config(40), tmp_path / "whole", progress=False, log=lambda m: None)
    run_learning(config(20), tmp_path / "part", progress=False, log=lambda m: None)
    extend_budget(tmp_path / "part", 40, log=lambda m: None)
    resumed = run_learning(RunFolder.open(tmp_path / "part").run_config(), tmp_path / "part", resume=True,
                           progress=False, log=lambda m: None)
    assert resumed.incumbent == whole.incumbent and resumed.evaluations == whole.evaluations == 40
    assert read_evaluations(tmp_path / "part" / "evaluations.jsonl") == \
        read_evaluations(tmp_path / "whole" / "evaluations.jsonl")
    assert RunFolder.open(tmp_path / "part").policy("incumbent") == (dict(whole.incumbent), None)
