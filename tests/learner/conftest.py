"""Shared fixtures for the learner tests."""

from __future__ import annotations

import numpy as np
import pytest

from learner.space import PolicySpace, Param


@pytest.fixture
def small_space() -> PolicySpace:
    """A 3-D space with unit ε and a known optimum at (4, −2, 1)."""
    return PolicySpace(
        "small",
        (
            Param("a_mm", "mm", -10.0, 10.0, 1.0, 0.0),
            Param("b_mm", "mm", -10.0, 10.0, 1.0, 0.0),
            Param("c", "1", -10.0, 10.0, 1.0, 0.0),
        ),
    )


@pytest.fixture
def sphere():
    """Factory of sphere scores."""
    return sphere_score


def sphere_score(space: PolicySpace, optimum: np.ndarray):
    """Score = −squared distance to ``optimum`` in ε units (maximum 0)."""

    def score(policy) -> float:
        x = space.to_vector(policy)
        return -float(np.sum(((x - optimum) / space.epsilon) ** 2))

    return score


@pytest.fixture(autouse=True)
def _no_leaked_robot_processes():
    """Fail a test that leaves evaluator worker processes running (evaluators are context
    managers whose close() must reap their robots)."""
    import multiprocessing

    before = {p.pid for p in multiprocessing.active_children()}
    yield
    leaked = [p for p in multiprocessing.active_children() if p.pid not in before]
    if leaked:
        pytest.fail(f"test leaked robot worker processes: {leaked}")
