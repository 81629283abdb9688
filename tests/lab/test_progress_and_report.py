"""Progress on a terminal and nowhere else; readable text reports; ``--report FILE`` (issue 12 item 3)."""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys

from lab.sim.progress import report_lines

from tests.conftest import ROOT

ERS7 = [sys.executable, "-m", "lab.cli"]


def _run_with_stderr_on_a_terminal(args):
    master, slave = pty.openpty()
    try:
        p = subprocess.run(ERS7 + args, cwd=ROOT, stdout=subprocess.PIPE, stderr=slave, timeout=300)
        os.close(slave)
        slave = -1
        chunks = []
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # the terminal's other end is closed: all read
                break
            if not data:
                break
            chunks.append(data)
        return p, b"".join(chunks).decode(errors="replace")
    finally:
        if slave >= 0:
            os.close(slave)
        os.close(master)


def test_a_run_on_a_terminal_shows_robot_time_trials_captures_and_speed():
    p, err = _run_with_stderr_on_a_terminal(["run", "acquire-one"])
    assert p.returncode == 0
    assert "robot s" in err and "trials=" in err and "captures=" in err and "real time" in err
    # the bar counts the run's work, its one trial, and ends full (not at robot time / the time limit)
    assert "1/1 trials" in err and "100%" in err


def test_a_run_whose_work_is_its_robot_time_shows_it_against_the_limit():
    p, err = _run_with_stderr_on_a_terminal(["run", "posture"])
    assert p.returncode == 0 and "robot s" in err and "trials" not in err


def test_a_run_whose_stderr_is_not_a_terminal_prints_no_progress():
    p = subprocess.run(ERS7 + ["run", "acquire-one", "--json"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and p.stderr == ""
    json.loads(p.stdout.strip().splitlines()[-1])


def test_the_text_report_is_lines_not_a_repr(capsys, tmp_path):
    from lab.cli import main

    out_file = tmp_path / "report.json"
    assert main(["run", "acquire-one", "--report", str(out_file)]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert max(len(ln) for ln in lines) < 150  # the results list once printed as one 3,143-char repr
    assert "results:" in lines and any(ln.startswith("  - index: 0") for ln in lines)
    assert "{'" not in text and "[{" not in text
    report = json.loads(out_file.read_text())
    assert report["trials"] == 1 and f"trials: {report['trials']}" in lines


def test_report_lines_nest_tables_and_keep_short_lists_inline():
    lines = report_lines({"a": 1, "t": {"x": 0.1234567, "y": None}, "short": [1, 2], "long": list(range(60)),
                          "rows": [{"k": 1, "v": "z"}], "empty": {}})
    assert lines[:4] == ["a: 1", "t:", "    x: 0.123457", "    y: null"]
    assert "short: [1, 2]" in lines and "long:" in lines and "  - 59" in lines
    assert lines[lines.index("rows:") + 1:lines.index("rows:") + 3] == ["  - k: 1", "    v: z"]
    assert "empty: {}" in lines
