"""The particle filter's kernels (``runtime.particles_kernel``) compile the one signature the
localiser calls, whatever the number types it is given; ``tests/twins.py`` holds them equal to
the numpy twins in ``runtime.localisation``."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled

if not compiled.ENABLED:  # ERS7_COMPILED=0: the localiser runs the numpy twins, nothing compiles
    pytest.skip("the compiled kernels are off (ERS7_COMPILED=0)", allow_module_level=True)

from runtime import particles_kernel  # noqa: E402
from runtime.localisation import Localiser  # noqa: E402


def test_integer_steps_and_sightings_take_the_float_signatures():
    a, b = Localiser(np.random.default_rng(2)), Localiser(np.random.default_rng(2))
    a.predict(5, 0, 0, 0)
    b.predict(5.0, 0.0, 0.0, 0.0)
    a.observe("beacon_yellow_left", 1500, 0)
    b.observe("beacon_yellow_left", 1500.0, 0.0)
    assert np.array_equal(a.p, b.p) and np.array_equal(a.w, b.w)
    # one signature each: no second compile inside a buffer
    assert len(particles_kernel.predict.signatures) == 1
    assert len(particles_kernel.likelihood.signatures) == 1


def test_warm_reports_its_first_call():
    r = particles_kernel.warm()
    assert set(r) == {"first_call_s", "cached"} and r["first_call_s"] >= 0.0
