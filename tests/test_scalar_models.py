"""One source for each scalar model: the leg odometry, ball filter, gait engine and vision pose
are their kernels alone, compiled unless ``ERS7_COMPILED=0``.  Their workloads'
(``tests/scalar_models.py``) digests are pinned, and a subprocess runs them again with the other
setting, as STUMPY runs its suite again with ``NUMBA_DISABLE_JIT``: compiled and as Python, the
same functions must give the same bits."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import pytest

from ers7 import compiled
from tests import scalar_models

from .conftest import ROOT

#: recorded on the code that still had the interpreted twins (d23e980), compiled and with
#: ERS7_COMPILED=0 alike, and unchanged since: a change of a model's arithmetic changes its
#: digest; say why where you update one
DIGESTS = {
    "ball_filter": "ec96be232b17d62a6faa14bcaab929c9f2df2086166d484a3c20707ed6d4e882",
    "gait_engine": "a80a182ecb34592d826e884a6cee0b75bde7a7725b91e0592a19e95803697a26",
    "odometry": "9b5d5a4b28b4fcf7d8a1370c771df00bb5c7bf3c4126637580f97c56b856d2f1",
    # issue 31: the height is over the floor, a pad radius below the pad centres
    "vision_pose": "6667f47dda500ad53f47f156c8420d5a82a6089fd0528943321cd1ce7b2bcae0",
}


@pytest.mark.parametrize("name", sorted(scalar_models.WORKLOADS))
def test_each_models_workload_gives_its_recorded_bits(name):
    assert scalar_models.WORKLOADS[name]() == DIGESTS[name]


def test_the_other_setting_of_the_switch_gives_the_same_bits():
    other = "1" if not compiled.ENABLED else "0"
    if other == "1" and importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed: the kernels cannot run compiled here")
    env = dict(os.environ, ERS7_COMPILED=other, PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    code = "import json, sys; from ers7 import compiled; from tests import scalar_models; " \
           "print(json.dumps([compiled.ENABLED, scalar_models.digests()]))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    enabled, digests = json.loads(r.stdout.strip().splitlines()[-1])
    assert enabled == (other == "1")  # the subprocess ran the other way
    assert digests == scalar_models.digests() == DIGESTS
