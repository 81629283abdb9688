"""The body step (fieldsim/body_kernel.py) reproduces the recorded trajectory of the plain-Python
model it replaced, compiled and run uncompiled (``ERS7_COMPILED=0``) alike."""

from __future__ import annotations

import hashlib
import math
import os
import random
import subprocess
import sys

import numpy as np
import pytest

from ers7 import compiled, kinematics, spec

from ers7.compiled import jit
from fieldsim import body_kernel
from fieldsim.body import BodyModel, BodyParams

from tests.conftest import ROOT

from .trot import Trot, cycle_table, stand_angles

needs_numba = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")

#: SHA-256 of _trajectory()'s outputs from the plain-Python BodyModel the kernel replaced (at
#: ae0fd9a, the last commit before the kernel; its twin was deleted in issue 27).  A change of
#: the model's arithmetic changes it: say why where you update it.  Updated in issue 31: the body
#: stands one pad radius higher (pads, not their centres, touch the floor); falls and flight are
#: unchanged (the assertion beside it), and so is every output but the height.
INTERPRETED_DIGEST = "ca323cf7ddd80605b763750f046b9a5123fb38ed43406d6f146e0b2be014a376"


def _trajectory(model=BodyModel):
    """Trots with noisy joints and random friction, then random poses that make the body tip,
    fly and fall (30 falls, 3,582 airborne steps); returns (digest, falls, airborne steps)."""
    h = hashlib.sha256()
    rng = np.random.default_rng(2026)
    airborne = 0
    for trot in (Trot(), Trot(locus_length_mm=80.0, period_s=0.32), Trot(locus_length_mm=0.0, turn_mm=-40.0)):
        table = cycle_table(trot)
        b = model()
        for k in range(400):
            q = np.asarray(table[k % len(table)], float) + rng.normal(0, 0.05, 12)
            r = b.step(q, 0.008, None if k % 3 else float(rng.uniform(0.2, 1.2)))
            h.update(repr((r, b.height_mm, b.basis, list(b.joint_load_nm))).encode())
            airborne += r.airborne
    b = model(BodyParams(fall_after_s=0.05, get_up_after_s=0.2))
    for k in range(4000):
        if k % 200 == 0:
            q0 = np.asarray(stand_angles(), float) + rng.normal(0, 0.3, 12)
        r = b.step(q0 + rng.normal(0, 0.02 if k % 7 else 0.4, 12), 0.008)
        h.update(repr((r, b.height_mm, b.basis, list(b.joint_load_nm), b.fallen)).encode())
        airborne += r.airborne
    return h.hexdigest(), b.falls, airborne


def test_the_pads_touch_the_floor_not_their_centres():
    """Standing still, the lowest pad centre is one pad radius above the floor (spec.FOOT_DIAMETER_MM)."""
    b = BodyModel()
    for _ in range(50):
        r = b.step(np.asarray(stand_angles(), float), 0.008)
    up = np.asarray(b.basis[0])
    centres_above_floor = [b.height_mm + float(np.dot(up, f)) for f in r.feet_body_mm]
    assert min(centres_above_floor) == pytest.approx(spec.FOOT_DIAMETER_MM / 2, abs=1e-9)


def test_the_model_reproduces_the_recorded_trajectory():
    digest, falls, airborne = _trajectory()
    assert (falls, airborne) == (30, 3582)  # the trajectory reaches falls and flight
    assert digest == INTERPRETED_DIGEST


@pytest.mark.parametrize("switch", [{"ERS7_COMPILED": "0"}, {"ERS7_COMPILED": "1", "NUMBA_DISABLE_JIT": "1"}])
def test_the_same_functions_uncompiled_give_the_same_trajectory(switch):
    # the kernel's Python source run as Python (the switch the stack uses, and numba's own, which
    # is what a debugger steps through): the compiled run's trajectory, bit for bit
    code = "from tests.fieldsim.test_body_kernel import _trajectory; print(_trajectory()[0])"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env=dict(os.environ, **switch), timeout=300)
    assert out.stdout.strip() == INTERPRETED_DIGEST


def test_the_kernels_feet_are_the_kinematics_feet():
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = np.asarray(stand_angles(), float)[:12] + rng.normal(0, 0.5, 12)
        assert BodyModel().step(q, 0.008).feet_body_mm == kinematics.foot_positions_list(q)


def _magnitudes(n: int, seed: int):
    r = random.Random(seed)
    for _ in range(n):
        yield r.choice((-1.0, 1.0)) * r.random() * 10.0 ** r.uniform(-8, 8)


@needs_numba  # uncompiled, py_hypot is math.hypot itself
def test_hypot_is_cpythons_not_the_c_librarys():
    pairs = list(zip(_magnitudes(50_000, 1), _magnitudes(50_000, 2)))
    pairs += [(0.0, 0.0), (3.0, 4.0), (-0.0, 5.0), (1e-300, 1e-300), (1e300, 1e300), (7.0, 7.0),
              (math.inf, 1.0), (1.0, -math.inf)]
    got = [body_kernel.py_hypot(x, y) for x, y in pairs]
    assert got == [math.hypot(x, y) for x, y in pairs]


def test_square_is_cpythons_pow_which_is_not_x_times_x():
    xs = list(_magnitudes(100_000, 3))
    got = [body_kernel.py_square(x, 2.0) for x in xs]
    assert got == [x ** 2 for x in xs]
    assert any(x ** 2 != x * x for x in xs)  # the test can tell pow from a product


def test_bad_angles_and_dt_are_refused_and_change_nothing():
    b = BodyModel()
    b.step(np.zeros(12), 0.008)
    before = b._st.copy()
    with pytest.raises(ValueError, match="12 finite leg angles"):
        b.step(np.r_[np.zeros(11), np.nan], 0.008)
    with pytest.raises(ValueError, match="12 finite leg angles"):
        b.step(np.zeros(11), 0.008)
    with pytest.raises(ValueError, match="dt_s must be positive"):
        b.step(np.zeros(12), 0.0)
    assert np.array_equal(b._st, before)


def test_warm_reports_the_first_calls_time():
    w = body_kernel.warm()
    assert set(w) == {"first_call_s", "cached"} and w["first_call_s"] >= 0.0
    assert isinstance(w["cached"], bool)


@needs_numba
def test_without_a_writable_cache_the_kernels_compile_uncached(monkeypatch):
    import numba

    real = numba.njit

    def njit(*args, **kw):  # numba's error when no cache directory is writable anywhere
        if kw.get("cache"):
            raise RuntimeError("cannot cache function 'f': no locator available for file 'f.py'")
        return real(*args, **kw)
    monkeypatch.setattr(numba, "njit", njit)

    def f(x):
        return x + 1.0
    compiled = jit(f)
    assert compiled(1.0) == 2.0 and compiled._cache.__class__.__name__ == "NullCache"
