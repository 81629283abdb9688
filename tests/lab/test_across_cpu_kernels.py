"""A run's report does not depend on which CPU-specific kernels numpy picks.

numpy hands its matrix products to OpenBLAS, which picks a kernel for the CPU at run time; the
kernels disagree in the last bits (docs/vision.md, "Across machines").  The ball filter and the
field's camera pose do not use them; the renderer's rays, the runtime's camera pose and the
localiser still do.  numpy also vectorises float64 ``arctan2`` and ``exp`` with AVX-512 where
the CPU has it, and those loops differ from the C library in the last bit; the simulation calls
the C library's instead.  These run three acquisition trials with the CPU's own kernels and with
OpenBLAS's generic one (``OPENBLAS_CORETYPE=Prescott``), or with numpy's AVX-512 loops off
(``NPY_DISABLE_CPU_FEATURES``), and require the same report: a failure means a report now
depends on the CPU it ran on.
"""

from __future__ import annotations

import json
import platform

import pytest

from tests.cpu_kernels import run_python, skip_without_numpy_avx512

pytestmark = pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"),
                                reason="OPENBLAS_CORETYPE names x86-64 kernels")

_PRODUCTS = """
import hashlib, numpy as np
rng = np.random.default_rng(0)
h = hashlib.sha256()
for _ in range(200):
    a, b = rng.normal(size=(4, 4)), rng.normal(size=(4, 4))
    h.update((a @ b).tobytes())
print(h.hexdigest())
"""

_RUN = """
import json, sys, tempfile
from pathlib import Path
from lab.paths import SCENARIOS_DIR
from lab.sim.run import run_scenario
text = (SCENARIOS_DIR / "acquire.toml").read_text().replace("trials = 12", "trials = 3")
with tempfile.TemporaryDirectory() as d:
    sc = Path(d) / "acquire.toml"
    sc.write_text(text)
    r = run_scenario(sc, bus_url="local:blas-kernels", seed=4)
wall = ("wall", "realtime_factor", "latency", "jitter", "elapsed", "profile")
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not any(w in k for w in wall)}
    return [strip(x) for x in v] if isinstance(v, list) else v
print(json.dumps(strip(r), sort_keys=True))
"""


def test_three_trials_report_the_same_with_the_generic_blas_kernel():
    if run_python(_PRODUCTS) == run_python(_PRODUCTS, "Prescott"):
        pytest.skip("this CPU's OpenBLAS kernel gives the generic kernel's bits: nothing to compare")
    native, generic = run_python(_RUN), run_python(_RUN, "Prescott")
    assert json.loads(native)["trials"] == 3
    assert native == generic


def test_three_trials_report_the_same_with_numpys_avx512_loops_off():
    skip_without_numpy_avx512()
    native, off = run_python(_RUN), run_python(_RUN, numpy_avx512=False)
    assert json.loads(native)["trials"] == 3
    assert native == off
