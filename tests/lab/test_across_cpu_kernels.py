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
import os
import platform
import subprocess
import sys

import pytest

from tests.conftest import ROOT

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
from lab.run import run_scenario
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


_AVX512 = ("X86_V4", "AVX512_SKX", "AVX512_CLX", "AVX512_CNL", "AVX512_ICL", "AVX512_SPR")


def _python(code: str, coretype: str | None, numpy_avx512: bool = True) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    if coretype:
        env["OPENBLAS_CORETYPE"] = coretype
    if not numpy_avx512:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(_AVX512)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip()


def test_three_trials_report_the_same_with_the_generic_blas_kernel():
    if _python(_PRODUCTS, None) == _python(_PRODUCTS, "Prescott"):
        pytest.skip("this CPU's OpenBLAS kernel gives the generic kernel's bits: nothing to compare")
    native, generic = _python(_RUN, None), _python(_RUN, "Prescott")
    assert json.loads(native)["trials"] == 3
    assert native == generic


def test_three_trials_report_the_same_with_numpys_avx512_loops_off():
    from numpy._core._multiarray_umath import __cpu_features__  # noqa: PLC0415

    if not any(__cpu_features__.get(f) for f in _AVX512):
        pytest.skip("this CPU has no AVX-512: numpy runs no AVX-512 loops to switch off")
    native, off = _python(_RUN, None), _python(_RUN, None, numpy_avx512=False)
    assert json.loads(native)["trials"] == 3
    assert native == off
