"""The ``>>>`` examples in the learner's docstrings stay true."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["learner.space", "learner.optimiser", "learner.policy_gradient", "learner.tasks", "learner.stats"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0, result
