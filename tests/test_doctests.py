"""The ``>>>`` examples in every package's docstrings stay true (they are documentation)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

PACKAGES = ("ers7", "vision", "fieldsim", "runtime", "behaviors", "learner", "lab")


def modules_with_examples() -> list[str]:
    finder = doctest.DocTestFinder()
    out = []
    for pkg_name in PACKAGES:
        pkg = importlib.import_module(pkg_name)
        for m in pkgutil.walk_packages(pkg.__path__, pkg_name + "."):
            if m.name.endswith("__main__"):
                continue
            mod = importlib.import_module(m.name)
            if any(t.examples for t in finder.find(mod)):
                out.append(m.name)
    return out


MODULES = modules_with_examples()


def test_the_examples_are_found():
    # the modules whose docstrings show their use; a finder that found none would pass vacuously
    for name in ("ers7.validation", "ers7.contract.endpoint", "learner.space", "fieldsim.field", "runtime.walk"):
        assert name in MODULES, name


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0, result
