"""The particle filter's compiled motion update (``runtime.particles_kernel``) is the
interpreted one, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import compiled

if not compiled.ENABLED:  # ERS7_COMPILED=0: numba is not to be imported
    pytest.skip("the compiled kernels are off (ERS7_COMPILED=0)", allow_module_level=True)

from runtime import field_map, particles_kernel  # noqa: E402
from runtime.localisation import Localiser  # noqa: E402


def _pair(seed):
    a, b = Localiser(np.random.default_rng(seed)), Localiser(np.random.default_rng(seed))
    a.compiled, b.compiled = False, True
    assert np.array_equal(a.p, b.p)
    return a, b


def test_random_odometry_steps_move_every_particle_alike():
    rng = np.random.default_rng(3)
    interp, comp = _pair(11)
    clipped = 0
    for i in range(400):
        # small steps as a walk gives, and large ones that throw particles against the walls
        scale = 2000.0 if i % 10 == 0 else 20.0
        dx, dy = rng.normal(0.0, scale, 2)
        dth = float(rng.normal(0.0, 0.5 if i % 7 else 4.0))
        dt = float(rng.choice([0.0, 0.008, 0.032]))
        interp.predict(float(dx), float(dy), dth, dt)
        comp.predict(float(dx), float(dy), dth, dt)
        assert np.array_equal(interp.p, comp.p), i
        clipped += int(np.count_nonzero(np.abs(comp.p[:, 0]) == field_map.HALF_LENGTH_MM))
    assert clipped > 0  # the walls' clip was taken
    assert np.all(np.abs(comp.p[:, 2]) <= math.pi)


def test_headings_near_the_wrap_and_a_nan_particle_alike():
    interp, comp = _pair(5)
    for lf in (interp, comp):
        lf.p[:, 2] = np.linspace(math.pi - 1e-9, math.pi + 1e-9, len(lf.p))
        lf.p[0] = (np.nan, 0.0, 0.0)  # numpy's clip lets a NaN through: so must the kernel
        lf.p[1, 2] = -0.0
    interp.predict(1.0, -1.0, 1e-12, 0.008)
    comp.predict(1.0, -1.0, 1e-12, 0.008)
    assert np.array_equal(interp.p, comp.p, equal_nan=True)
    assert math.isnan(comp.p[0, 0])


def test_integer_steps_take_the_float_signature():
    interp, comp = _pair(2)
    interp.predict(5, 0, 0, 0)
    comp.predict(5, 0, 0, 0)
    assert np.array_equal(interp.p, comp.p)
    assert len(particles_kernel.predict.signatures) == 1  # no second compile inside a buffer


def test_warm_reports_its_first_call():
    r = particles_kernel.warm()
    assert set(r) == {"first_call_s", "cached"} and r["first_call_s"] >= 0.0


def test_sightings_weigh_and_resample_every_particle_alike():
    # beacon sightings with and without a distance, goal sightings, good and contradicting ones
    # (gated, sensor resets), between odometry steps: particles and weights equal to the last bit
    from runtime.localisation import BEACONS, GOALS  # noqa: PLC0415

    rng = np.random.default_rng(17)
    interp, comp = _pair(23)
    names = sorted(BEACONS) + sorted(GOALS)
    fused = 0
    for i in range(300):
        step = (float(rng.normal(0, 15)), float(rng.normal(0, 5)), float(rng.normal(0, 0.05)), 0.032)
        interp.predict(*step)
        comp.predict(*step)
        name = names[int(rng.integers(0, len(names)))]
        distance = None if (name in GOALS or i % 3 == 0) else float(rng.uniform(300.0, 4000.0))
        bearing = float(rng.uniform(-math.pi, math.pi))
        for lf in (interp, comp):
            lf.observe(name, distance, bearing)
        assert np.array_equal(interp.p, comp.p) and np.array_equal(interp.w, comp.w), (i, name)
        assert (interp.sightings, interp.gated, interp.resets) == (comp.sightings, comp.gated, comp.resets)
        fused = comp.sightings
    assert fused > 100 and comp.resets > 0  # weighed, and reset from sightings
    assert len(particles_kernel.likelihood.signatures) == 1  # one signature: no compile inside a buffer
