"""Policy spaces: the seeds' tables (the robot's, from ``lab.experiments.spaces``), validation, the
registry, clamping (property-tested) and JSON round trip over every registered space."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lab.experiments.spaces import ACQUISITION_4D, ACQUISITION_5D, GAIT_12D, STABLE_GAIT_15D
from learner.errors import ConfigError, UnknownNameError
from learner.space import Param, PolicySpace, get_space, register_space, space_names
from tests.conftest import ROOT

#: every space registered once lab.experiments.spaces is imported: the learner's own and the robot's
SPACES = space_names()


def test_seed_spaces_have_the_papers_dimensions_and_values():
    assert (GAIT_12D.dim, ACQUISITION_4D.dim, ACQUISITION_5D.dim, STABLE_GAIT_15D.dim) == (12, 4, 5, 15)
    # Seed 002 Fig 7 in mm: initial front locus height 4.2 cm, ε 0.35 cm; skew 0.035 cm/deg, ε
    # 0.175 (mm/deg here, ×10 like every cm value); time 0.704 s, ε 0.016 s, as printed.
    g = GAIT_12D.to_dict(GAIT_12D.initial)
    assert g["front_locus_height_mm"] == 42.0 and g["locus_time_s"] == 0.704
    assert g["locus_skew_multiplier"] == 0.35 and GAIT_12D.params[7].unit == "mm/deg"
    assert GAIT_12D.epsilon.tolist() == [3.5] * 7 + [1.75] + [3.5, 3.5, 0.016, 0.05]
    # Seed 001 Table I and seed 000 Tables 2-3.
    assert ACQUISITION_4D.initial.tolist() == [200.0, 0.7, 15.0, 110.0]
    assert ACQUISITION_4D.epsilon.tolist() == [20.0, 0.5, 5.0, 20.0]
    assert ACQUISITION_5D.initial.tolist() == [200.0, 0.8, 15.0, 110.0, 90.0]
    assert ACQUISITION_5D.epsilon.tolist() == [10.0, 0.1, 5.0, 10.0, 10.0]
    assert "locus_skew_multiplier" not in STABLE_GAIT_15D.names
    assert STABLE_GAIT_15D.params[-4].lower == -10.0 and STABLE_GAIT_15D.params[-4].upper == 10.0


def test_seed_002_learned_gait_lies_within_our_bounds():
    best_cm = [4.081, 0.574, 5.152, 6.02, 0.217, -2.982, 5.285]
    best = np.array([v * 10 for v in best_cm] + [0.49, 74.83, 108.43, 0.679, 0.430])
    assert GAIT_12D.contains(best)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(lower=0.0, upper=1.0, epsilon=-0.1, initial=0.5), "x_mm.epsilon = -0.1"),
        (dict(lower=0.0, upper=1.0, epsilon=0.0, initial=0.5), "x_mm.epsilon = 0.0"),
        (dict(lower=0.0, upper=1.0, epsilon=0.1, initial=2.0), "exclude the start policy value 2.0"),
        (dict(lower=1.0, upper=1.0, epsilon=0.1, initial=1.0), "lower must be < upper"),
        (dict(lower=0.0, upper=float("nan"), epsilon=0.1, initial=0.5), "x_mm.upper = nan"),
    ],
)
def test_param_refuses_bad_values_naming_them(kwargs, needle):
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.").replace("[", r"\[")):
        Param("x_mm", "mm", **kwargs)


def test_overrides_refuse_unknown_key_negative_epsilon_and_excluding_bounds():
    with pytest.raises(ConfigError, match=r"space\.epsilon\.nope = 1"):
        ACQUISITION_4D.with_overrides(epsilon={"nope": 1})
    with pytest.raises(ConfigError, match=r"capture_dist_mm\.epsilon = -5\.0"):
        ACQUISITION_4D.with_overrides(epsilon={"capture_dist_mm": -5})
    with pytest.raises(ConfigError, match=r"exclude the start policy value 110\.0"):
        ACQUISITION_4D.with_overrides(bounds={"capture_dist_mm": [200, 300]})
    s = ACQUISITION_4D.with_overrides(initial={"capture_dist_mm": 250}, bounds={"capture_dist_mm": [200, 300]})
    assert s.to_dict(s.initial)["capture_dist_mm"] == 250.0


def test_duplicate_and_unknown_names():
    p = Param("a", "1", 0, 1, 0.1, 0.5)
    with pytest.raises(ConfigError, match="duplicate"):
        PolicySpace("d", (p, p))
    with pytest.raises(UnknownNameError, match="abstract12, acquisition4, acquisition5, gait12, stable_gait11, stable_gait15"):
        get_space("gait13")
    with pytest.raises(ConfigError, match="unknown parameters"):
        ACQUISITION_4D.to_vector({**ACQUISITION_4D.to_dict(ACQUISITION_4D.initial), "x": 1.0})
    with pytest.raises(ConfigError, match="lacks parameters"):
        ACQUISITION_4D.to_vector({"slowdown_factor": 1.0})


def test_the_registry_takes_a_name_once_and_the_learner_alone_knows_no_robot_space():
    assert SPACES == ["abstract12", "acquisition4", "acquisition5", "gait12", "stable_gait11", "stable_gait15"]
    register_space(GAIT_12D)  # the same space again (a module imported twice): nothing changes
    assert get_space("gait12") is GAIT_12D
    other = PolicySpace("gait12", (Param("a", "1", 0, 1, 0.1, 0.5),))
    with pytest.raises(ConfigError, match="'gait12' is already registered"):
        register_space(other)
    with pytest.raises(ConfigError, match="'abstract12' is already registered"):
        register_space(PolicySpace("abstract12", (Param("a", "1", 0, 1, 0.1, 0.5),)))
    assert get_space("gait12") is GAIT_12D
    code = "from learner.space import space_names; import learner.run, learner.cli; print(space_names())"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "['abstract12']", r.stdout + r.stderr


def test_a_worker_process_that_builds_a_robot_task_finds_its_space():
    # a pool worker gets a TaskSpec with its factory path and nothing registered: importing the
    # factory's module (lab.experiments.tasks) must register the robot's spaces too
    code = ("from learner.tasks import TaskSpec; "
            "t = TaskSpec('gait-speed', {'steer': False}, 'lab.experiments.tasks:GaitSpeedTask').build(); "
            "print(t.space.name); t.close()")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "gait12", r.stdout + r.stderr


@pytest.mark.parametrize("name", SPACES)
def test_json_round_trip(name):
    s = get_space(name)
    assert type(s).from_json(s.to_json()) == s


@settings(max_examples=200, deadline=None)
@given(
    space=st.sampled_from(SPACES),
    steps=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=15, max_size=15),
)
def test_clamp_stays_in_bounds_and_is_identity_inside(space, steps):
    s = get_space(space)
    x = s.initial + np.array(steps[: s.dim]) * s.epsilon
    c = s.clamp(x)
    assert s.contains(c)
    inside = (x >= s.lower) & (x <= s.upper)
    assert np.array_equal(c[inside], x[inside])
    assert np.array_equal(s.clamp(c), c)
    assert s.to_vector(s.to_dict(c)).tolist() == c.tolist()
