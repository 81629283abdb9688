"""Leg inverse kinematics: exact inverse of the forward kinematics, clamping, never NaN."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ers7 import spec
from ers7.kinematics import foot_positions_mm, leg_ik, leg_ik_one
from runtime.motion.gait import GAIT_PARAM_NAMES, PARAM_BOUNDS, GaitParams, foot_targets_mm

LO = np.array(spec.JOINT_MIN_RAD[:12])
HI = np.array(spec.JOINT_MAX_RAD[:12])


def _within_limits(q) -> bool:
    return bool(np.all(np.isfinite(q)) and np.all(q >= LO - 1e-12) and np.all(q <= HI + 1e-12))


def test_fk_of_ik_reproduces_every_reachable_foot():
    rng = np.random.default_rng(7)
    for _ in range(500):
        q = rng.uniform(LO, HI)
        feet = foot_positions_mm(q)
        q2, n = leg_ik(feet)
        assert n == 0
        np.testing.assert_allclose(foot_positions_mm(q2), feet, atol=1e-7)


def test_ik_of_fk_returns_the_angles_on_the_folded_knee_branch():
    rng = np.random.default_rng(8)
    gamma = np.array([math.atan2(*spec.FRONT_LOWER_LEG_MM)] * 2 + [math.atan2(*spec.HIND_LOWER_LEG_MM)] * 2)
    for _ in range(300):
        q = rng.uniform(LO, HI).reshape(4, 3)
        q[:, 2] = rng.uniform(gamma + 0.01, HI.reshape(4, 3)[:, 2])       # folded branch
        q[:, 0] = rng.uniform(-1.2, 1.2, 4)                               # rotator well inside
        q[:, 1] = rng.uniform(-0.15, 1.5, 4)                              # abductor, foot below
        q2, n = leg_ik(foot_positions_mm(q.ravel()))
        assert n == 0
        np.testing.assert_allclose(q2, q.ravel(), atol=1e-7)


@pytest.mark.parametrize("target", [(500.0, 0.0, -500.0), (65.0, 62.5, 0.0), (65.0, 62.5, -20.0),
                                    (65.0, -300.0, -80.0), (0.0, 0.0, 400.0), (-1e6, 1e6, 1e6)])
def test_unreachable_targets_are_clamped_counted_and_finite(target):
    (angles, clamped) = leg_ik_one("lf", target)
    assert clamped
    q = np.zeros(12)
    q[0:3] = angles
    assert _within_limits(q)
    q_all, n = leg_ik(np.tile(target, (4, 1)))
    assert n >= 1 and _within_limits(q_all)


def test_ik_refuses_bad_input_naming_it():
    with pytest.raises(ValueError, match="finite"):
        leg_ik(np.full((4, 3), np.nan))
    with pytest.raises(ValueError, match=r"\(4, 3\)"):
        leg_ik(np.zeros(12))
    with pytest.raises(ValueError, match="unknown leg 'xx'"):
        leg_ik_one("xx", (0.0, 0.0, -100.0))


def _gait_strategy():
    return st.builds(lambda vals: GaitParams(**dict(zip(GAIT_PARAM_NAMES, vals))),
                     st.tuples(*[st.floats(PARAM_BOUNDS[n].lo, PARAM_BOUNDS[n].hi) for n in GAIT_PARAM_NAMES]))


@settings(max_examples=300, deadline=None)
@given(gait=_gait_strategy(), phase=st.floats(0.0, 1.0, exclude_max=True),
       speed=st.floats(-1.0, 1.0), turn=st.floats(-90.0, 90.0))
def test_ik_over_the_policy_bounds_gives_finite_angles_within_limits(gait, phase, speed, turn):
    q, n = leg_ik(np.array(foot_targets_mm(gait, phase, speed, turn)))
    assert 0 <= n <= 4
    assert _within_limits(q), q


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e5, 1e5), min_size=12, max_size=12))
def test_ik_of_any_finite_target_stays_finite_and_within_limits(values):
    q, n = leg_ik(np.array(values).reshape(4, 3))
    assert _within_limits(q)
    assert 0 <= n <= 4
