"""Running code in a fresh Python with numpy's or OpenBLAS's CPU-specific kernels switched off,
for the tests that require a run's bits not to depend on the CPU (docs/vision.md, "Across
machines")."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT

#: numpy's AVX-512 dispatch targets (``NPY_DISABLE_CPU_FEATURES`` ignores those a CPU lacks)
NUMPY_AVX512 = ("X86_V4", "AVX512_SKX", "AVX512_CLX", "AVX512_CNL", "AVX512_ICL", "AVX512_SPR")


def skip_without_numpy_avx512() -> None:
    """Skip the calling test on a CPU where numpy runs no AVX-512 loops (nothing to switch off)."""
    from numpy._core._multiarray_umath import __cpu_features__  # noqa: PLC0415

    if not any(__cpu_features__.get(f) for f in NUMPY_AVX512):
        pytest.skip("this CPU has no AVX-512: numpy runs no AVX-512 loops to switch off")


def run_python(code: str, openblas_coretype: str | None = None, numpy_avx512: bool = True) -> str:
    """``code``'s stripped stdout from ``python -c`` in the checkout, with OpenBLAS's kernel forced
    to ``openblas_coretype`` and/or numpy's AVX-512 loops off; the caller's settings of either are
    dropped. Fails the test if the code fails."""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    if openblas_coretype:
        env["OPENBLAS_CORETYPE"] = openblas_coretype
    if not numpy_avx512:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(NUMPY_AVX512)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip()
