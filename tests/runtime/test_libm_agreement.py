"""The localiser's transcendental functions are the C library's on every CPU.

numpy vectorises float64 ``arctan2`` and ``exp`` on CPUs with AVX-512 (its ``X86_V4`` loops),
and there they differ from the C library in the last bit; the compiled kernels call the C
library. So the localiser's numpy twins compute those two with the C library itself
(``runtime.localisation._atan2``, ``_exp``), and keep numpy's ``sin``, ``cos`` and ``hypot``,
which these tests hold to be the C library's. The last test runs the localiser with numpy's
AVX-512 loops switched off (``NPY_DISABLE_CPU_FEATURES``) and on, and requires the same bits.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math

import numpy as np

from runtime.localisation import _atan2, _exp
from tests.cpu_kernels import run_python, skip_without_numpy_avx512


def _c_hypot():
    libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
    libm.hypot.restype, libm.hypot.argtypes = ctypes.c_double, (ctypes.c_double, ctypes.c_double)
    return libm.hypot


def test_atan2_and_exp_are_the_c_librarys_element_by_element():
    rng = np.random.default_rng(5)
    y, x = rng.normal(0.0, 3000.0, (40, 50)), rng.normal(0.0, 3000.0, (40, 50))
    got = _atan2(y, x)
    assert got.shape == (40, 50) and got.dtype == np.float64
    assert got.ravel().tolist() == [math.atan2(a, b) for a, b in zip(y.ravel().tolist(),
                                                                                   x.ravel().tolist())]
    z = -rng.exponential(20.0, 3000)
    assert _exp(z).tolist() == [math.exp(v) for v in z.tolist()]
    # broadcasting as numpy's, and the edge values as C99 gives them
    assert _atan2(1.0, np.array([1.0, -1.0])).tolist() == [math.atan2(1.0, 1.0), math.atan2(1.0, -1.0)]
    edges = np.array([0.0, -0.0, math.inf, -math.inf])
    for a in edges.tolist():
        for b in edges.tolist():
            assert math.copysign(1.0, float(_atan2(a, b))) == math.copysign(1.0, math.atan2(a, b))
            assert float(_atan2(a, b)) == math.atan2(a, b)
    assert math.isnan(float(_atan2(math.nan, 1.0))) and math.isnan(float(_exp(math.nan)))
    assert _exp(np.array([-1e4, 0.0])).tolist() == [0.0, 1.0]


def test_numpys_sin_cos_and_hypot_are_the_c_librarys_here():
    # what the localiser still takes from numpy: if a numpy or a CPU vectorises these, this fails
    # and they must move to the C library like atan2 and exp
    rng = np.random.default_rng(9)
    a = np.concatenate([rng.uniform(-4.0, 4.0, 100_000), rng.uniform(-1e4, 1e4, 20_000)])
    assert np.sin(a).tolist() == [math.sin(v) for v in a.tolist()]
    assert np.cos(a).tolist() == [math.cos(v) for v in a.tolist()]
    hypot = _c_hypot()
    x, y = rng.normal(0.0, 3000.0, 30_000), rng.normal(0.0, 3000.0, 30_000)
    assert np.hypot(x, y).tolist() == [hypot(u, v) for u, v in zip(x.tolist(), y.tolist())]


_LOCALISER = """
import hashlib, math, numpy as np
from ers7 import compiled
from runtime import localisation, particles_kernel
from runtime.localisation import BEACONS, GOALS, Localiser
twins = [(localisation.predict_numpy, localisation.likelihood_numpy)]
if compiled.ENABLED:
    twins.append((particles_kernel.predict, particles_kernel.likelihood))
for localisation._predict, localisation._likelihood in twins:  # each twin in turn
    rng = np.random.default_rng(4)
    lf = Localiser(np.random.default_rng(21))
    names = sorted(BEACONS) + sorted(GOALS)
    for i in range(200):
        lf.predict(float(rng.normal(0, 15)), float(rng.normal(0, 5)), float(rng.normal(0, 0.05)), 0.032)
        name = names[int(rng.integers(0, len(names)))]
        d = None if (name in GOALS or i % 3 == 0) else float(rng.uniform(300.0, 4000.0))
        lf.observe(name, d, float(rng.uniform(-math.pi, math.pi)))
    print(lf.resets, hashlib.sha256(lf.p.tobytes() + lf.w.tobytes()).hexdigest())
"""

def test_the_localiser_is_the_same_with_numpys_avx512_loops_off():
    skip_without_numpy_avx512()
    native = run_python(_LOCALISER).splitlines()
    off = run_python(_LOCALISER, numpy_avx512=False).splitlines()
    # random sightings mostly contradict the belief: the sensor resets redraw particles (their
    # headings through atan2), and every likelihood goes through atan2 and exp
    assert all(int(line.split()[0]) > 1000 for line in native)
    # the numpy twins (and the kernels, when compiled) the same bits with the loops on and off,
    # and the two paths the same as each other
    assert native == off and len(set(native)) == 1
