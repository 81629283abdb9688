"""Every ``python -m`` entry point runs and prints its own usage line (issue 12 item 4)."""

import subprocess
import sys

import pytest

from tests.conftest import ROOT


@pytest.mark.parametrize("module, usage", [
    ("ers7", "usage: ers7 "),
    ("vision", "usage: python -m vision [-h] {calibrate,check}"),
    ("vision check", "usage: python -m vision check [-h] table"),
    ("learner", "usage: python -m learner "),
])
def test_python_m_prints_its_own_usage(module, usage):
    r = subprocess.run([sys.executable, "-m", *module.split(), "--help"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(usage), r.stdout.splitlines()[:1]


def test_python_m_ers7_runs_the_command_line():
    r = subprocess.run([sys.executable, "-m", "ers7", "run", "no-such-scenario.toml"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "no-such-scenario.toml" in r.stderr and "Traceback" not in r.stderr
