"""Every twin of ``tests/twins.py`` -- a pixel or particle model's kernel path and its numpy (or
OpenCV) path -- gives the same bits on the same inputs: the whole workload compiled, a few small
cases with the kernels run as Python (``ERS7_COMPILED=0``)."""

from __future__ import annotations

import copy
import zlib

import pytest

from ers7 import compiled
from tests.twins import TWINS, same


@pytest.mark.parametrize("name", sorted(TWINS))
def test_the_kernel_path_and_the_numpy_path_give_the_same_bits(name):
    import numpy as np  # noqa: PLC0415

    twin = TWINS[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    tallies = []
    for i, args in enumerate(twin.cases(rng, compiled.ENABLED)):
        got = twin.kernel(*copy.deepcopy(args))
        want = twin.numpy(*copy.deepcopy(args))
        assert same(got, want), (name, i)
        if twin.tally is not None:
            tallies.append(twin.tally(args, got))
    assert tallies or twin.tally is None
    if compiled.ENABLED and twin.covered is not None:
        twin.covered(tallies)
