"""Bad numbers on the command line exit 2 naming the value (no traceback, no hang); a closed pipe
ends the run quietly."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lab.cli import main
from tests.conftest import ROOT


@pytest.mark.parametrize("argv,needle", [
    (["run", "scenarios/posture.toml", "--seed", "-1"], "'-1' must be >= 0"),
    (["sim", "--wait-s", "nan"], "'nan' must be a finite number of seconds > 0"),
    (["robot", "--max-wall-s", "nan"], "'nan' must be a finite number of seconds > 0"),
    (["sim", "--lockstep-timeout-s", "0"], "'0' must be a finite number of seconds > 0"),
    (["robot", "--link-timeout-s", "0"], "'0' must be a finite number of seconds > 0"),
    (["bench", "bus", "--ticks", "0"], "'0' must be >= 1"),
    (["bench", "trial", "--trials", "two"], "'two' is not an integer"),
])
def test_a_bad_number_exits_2_naming_it(argv, needle, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert needle in capsys.readouterr().err


def test_a_reader_that_goes_away_ends_the_run_without_a_traceback():
    # `true` closes the pipe at once, so the report meets a closed pipe every time
    cmd = f"{sys.executable} -m lab.cli run scenarios/posture.toml | true"
    r = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, cwd=ROOT)
    assert "Traceback" not in r.stderr and "BrokenPipeError" not in r.stderr, r.stderr
    assert r.returncode == 141  # 128 + SIGPIPE, as a shell tool that met a closed pipe
