"""Progress off a terminal (issue 29 item 1): one status line an iteration, with the count, the
total, the postfix and an ETA; nothing with --no-progress."""

from __future__ import annotations

import io

from learner.progress import StatusLines, _duration
from learner.cli import main

CFG = ('seed = 3\nbudget_evaluations = 20\n[task]\nname = "abstract"\nfunction = 2\nnoise = 0.1\n'
       '[optimiser]\nname = "hill_climbing"\nt = 5\n')


def test_a_line_per_iteration_with_count_total_postfix_and_eta():
    out = io.StringIO()
    bar = StatusLines(20, "run", "eval", prefix="ers7 learn: ", file=out, min_interval_s=0.0)
    for it in range(1, 5):
        bar.update(5)
        bar.set_postfix(iter=it, best=f"{-1.0 / it:.3g}")
    lines = out.getvalue().splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("ers7 learn: run: 5/20 evals (25%), iter=1 best=-1") and "ETA" in lines[0]
    assert lines[-1].startswith("ers7 learn: run: 20/20 evals (100%), iter=4") and "ETA" not in lines[-1]


def test_lines_are_throttled_but_the_last_is_always_written():
    out = io.StringIO()
    bar = StatusLines(10, "cells", "cell", per_update=True, file=out, min_interval_s=3600.0)
    for _ in range(10):
        bar.update(1)
    lines = out.getvalue().splitlines()
    assert lines == [lines[0], lines[-1]] and "1/10 cells" in lines[0] and "10/10 cells (100%)" in lines[-1]


def test_a_resumed_bar_counts_its_rate_from_where_it_resumed():
    out = io.StringIO()
    bar = StatusLines(100, "run", "eval", initial=90, file=out, min_interval_s=0.0)
    assert "ETA" not in bar.line()  # nothing done this session: no rate yet
    bar.update(5)
    bar.set_postfix(iter=19)
    assert "95/100 evals (95%)" in out.getvalue() and "ETA" in out.getvalue()


def test_durations_read_as_a_person_would():
    assert [_duration(s) for s in (40, 125, 840, 7500)] == ["40 s", "2 min 5 s", "14 min", "2 h 5 min"]


def test_learn_off_a_terminal_writes_status_lines_and_no_progress_none(tmp_path, capsys):
    cfg = tmp_path / "exp.toml"
    cfg.write_text(CFG)
    assert main(["learn", "--config", str(cfg), "--run-dir", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err.splitlines()
    status = [ln for ln in err if "evals (" in ln]
    assert status and status[-1].startswith("ers7 learn: a (hill_climbing, abstract): 20/20 evals (100%)")
    assert main(["learn", "--config", str(cfg), "--run-dir", str(tmp_path / "b"), "--no-progress"]) == 0
    assert not [ln for ln in capsys.readouterr().err.splitlines() if "evals (" in ln]
