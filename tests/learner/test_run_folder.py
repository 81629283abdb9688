"""Run folders never lose a finished evaluation silently: damaged lines are quarantined with
their line number and the good records after them kept; edited, duplicated, missing and cut
records are found (digest, trial seeds, the checkpoint's ledger) and re-evaluated; folders that
predate digests still resume."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from learner.errors import ConfigError
from learner.records import QUARANTINE_NAME, RecordError, parse_record, read_evaluations, record_digest
from learner.config import RunConfig
from learner.run import run_learning
from learner.tasks import TaskSpec

ROOT = Path(__file__).resolve().parents[2]


def _config() -> RunConfig:
    return RunConfig(TaskSpec("abstract", {"function": 1, "noise": 0.2}), "policy_gradient", {"t": 5},
                     budget_evaluations=60, seed=4)


def _final(run_dir: Path):
    ckpt = json.loads((run_dir / "checkpoint.json").read_text())
    evs = sorted(read_evaluations(run_dir / "evaluations.jsonl"), key=lambda e: (e.iteration, e.candidate))
    return ckpt["optimiser"], evs


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished run folder's bytes and its end state."""
    d = tmp_path_factory.mktemp("ref") / "run"
    run_learning(_config(), d, progress=False)
    return {p.name: p.read_bytes() for p in d.iterdir()}, _final(d)


def _copy(finished, tmp_path: Path) -> Path:
    d = tmp_path / "run"
    d.mkdir()
    for name, data in finished[0].items():
        (d / name).write_bytes(data)
    return d


def _lines(d: Path) -> list[bytes]:
    return (d / "evaluations.jsonl").read_bytes().splitlines(keepends=True)


def _write_lines(d: Path, lines: list[bytes]) -> None:
    (d / "evaluations.jsonl").write_bytes(b"".join(lines))


def _resume(d: Path) -> list[str]:
    messages: list[str] = []
    run_learning(_config(), d, resume=True, progress=False, log=messages.append)
    return messages


def _quarantine(d: Path) -> list[dict]:
    return [json.loads(x) for x in (d / QUARANTINE_NAME).read_text().splitlines()]


def test_a_damaged_middle_line_is_quarantined_and_the_records_after_it_kept(finished, tmp_path):
    d = _copy(finished, tmp_path)
    lines = _lines(d)
    lines[29] = b'{"iteration": 5, "candidate": 4, "pol\x00\xff garbage\n'
    _write_lines(d, lines)
    messages = _resume(d)
    q = _quarantine(d)
    assert [(e["line"], e["reason"].split(" (")[0]) for e in q] == [(30, "not UTF-8")]
    assert any(f"evaluations.jsonl line 30: not UTF-8" in m for m in messages), messages
    # the 30 records after it are kept, and only the lost one is evaluated again
    assert any("re-evaluating 1 told evaluation(s)" in m and "iteration 5 candidate 4" in m for m in messages)
    assert _final(d) == finished[1]
    assert len(_lines(d)) == 60


def test_an_edited_score_fails_its_digest_and_is_re_evaluated(finished, tmp_path):
    d = _copy(finished, tmp_path)
    lines = _lines(d)
    rec = json.loads(lines[12])
    rec["score"] = rec["trial_scores"][0] = 99.0
    lines[12] = (json.dumps(rec) + "\n").encode()
    _write_lines(d, lines)
    messages = _resume(d)
    assert [e["reason"] for e in _quarantine(d)] == ["digest mismatch: the record was edited or damaged"]
    assert any("line 13: digest mismatch" in m for m in messages)
    assert _final(d) == finished[1]


def test_a_forged_digest_is_caught_by_the_ledger(finished, tmp_path):
    d = _copy(finished, tmp_path)
    lines = _lines(d)
    rec = json.loads(lines[7])
    del rec["sha256"]
    rec["score"] = rec["trial_scores"][0] = 99.0
    lines[7] = (json.dumps({**rec, "sha256": record_digest(rec)}) + "\n").encode()
    _write_lines(d, lines)
    _resume(d)
    assert [e["line"] for e in _quarantine(d)] == [8]
    assert "differs from what the optimiser was told" in _quarantine(d)[0]["reason"]
    assert _final(d) == finished[1]


@pytest.mark.parametrize("digest", [True, False], ids=["with-digest", "legacy"])
def test_a_byte_flip_that_still_parses_leaves_no_duplicate(finished, tmp_path, digest):
    d = _copy(finished, tmp_path)
    lines = _lines(d)
    if not digest:
        lines = [(json.dumps({k: v for k, v in json.loads(x).items() if k != "sha256"}) + "\n").encode()
                 for x in lines]
    assert b'"candidate": 2,' in lines[17]
    lines[17] = lines[17].replace(b'"candidate": 2,', b'"candidate": 3,')  # '2' ^ 0x01 == '3'
    _write_lines(d, lines)
    _resume(d)
    evs = _final(d)[1]
    assert len({(e.iteration, e.candidate) for e in evs}) == len(evs) == 60
    assert [e["line"] for e in _quarantine(d)] == [18]
    assert _final(d) == finished[1]


def test_a_nan_or_a_wrong_type_names_the_file_and_line(finished, tmp_path):
    d = _copy(finished, tmp_path)
    lines = _lines(d)
    lines[3] = lines[3].replace(b'"iteration": 0', b'"iteration": true')
    rec = json.loads(lines[40])
    rec["score"] = float("nan")
    lines[40] = (json.dumps(rec) + "\n").encode()
    _write_lines(d, lines)
    jsonl = d / "evaluations.jsonl"
    with pytest.raises(RecordError, match=rf"{jsonl} line 4: iteration = True: must be an integer"):
        read_evaluations(jsonl)
    proc = subprocess.run([sys.executable, "-m", "learner", "learn", "--resume", str(d), "--no-progress"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"{jsonl} line 4: iteration = True: must be an integer" in proc.stderr
    assert f"{jsonl} line 41: score = nan: must be a finite number" in proc.stderr
    assert _final(d) == finished[1]


def test_a_finished_run_whose_last_record_was_cut_re_evaluates_just_that_one(finished, tmp_path):
    d = _copy(finished, tmp_path)
    lines = _lines(d)
    lines[-1] = lines[-1][:40]
    _write_lines(d, lines)
    messages = _resume(d)
    assert any("re-evaluating 1 told evaluation(s) that no good record holds: iteration 11 candidate 4" in m
               for m in messages), messages
    assert _lines(d)[:59] == lines[:59] and len(_lines(d)) == 60
    assert _final(d) == finished[1]
    assert _quarantine(d)[0]["reason"].startswith("cut (no end of line)")


def test_records_of_an_old_folder_without_digests_still_resume(finished, tmp_path):
    d = _copy(finished, tmp_path)
    old = [(json.dumps({k: v for k, v in json.loads(x).items() if k != "sha256"}) + "\n").encode()
           for x in _lines(d)]
    # crashed mid-iteration 11 (records of candidates 0 and 1 on disk); candidate 1's trial seed
    # took a byte flip that still parses, which only the run's seed check can see
    rec = json.loads(old[56])
    assert (rec["iteration"], rec["candidate"]) == (11, 1)
    rec["trial_seeds"][0] ^= 1
    old[56] = (json.dumps(rec) + "\n").encode()
    _write_lines(d, old[:57])
    for name in ("checkpoint.json", "checkpoint.prev.json"):
        os.unlink(d / name)
    # a version-1 checkpoint at iteration 11: no ledger of told evaluations
    ckpt = json.loads(finished[0]["checkpoint.prev.json"])
    payload = {k: v for k, v in ckpt.items() if k not in ("sha256", "told")} | {"version": 1}
    import hashlib
    payload["sha256"] = hashlib.sha256(json.dumps({k: v for k, v in payload.items()}, sort_keys=True,
                                                  separators=(",", ":")).encode()).hexdigest()
    (d / "checkpoint.json").write_text(json.dumps(payload))
    messages = _resume(d)
    assert any("57 records carry no digest" in m for m in messages), messages
    assert any("predates the ledger" in m for m in messages), messages
    assert [(e["line"], e["reason"].split(" are")[0]) for e in _quarantine(d)] == \
        [(57, f"trial seeds [{rec['trial_seeds'][0]}]")]
    assert _final(d) == finished[1]


def test_a_checkpoint_that_is_a_folder_is_a_clear_error(finished, tmp_path):
    d = _copy(finished, tmp_path)
    os.unlink(d / "checkpoint.json")
    (d / "checkpoint.json").mkdir()
    with pytest.raises(ConfigError, match=r"checkpoint.json is a folder; move it away"):
        _resume(d)
    proc = subprocess.run([sys.executable, "-m", "learner", "learn", "--resume", str(d), "--no-progress"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "checkpoint.json is a folder" in proc.stderr


def test_parse_record_is_strict_on_types():
    good = json.loads(json.dumps({"iteration": 0, "candidate": 1, "policy": {"x": 0.5}, "trial_seeds": [7],
                                  "trial_scores": [2.0], "score": 2.0}))
    assert parse_record((json.dumps(good) + "\n").encode())[1] is False
    for key, bad, why in [("candidate", 1.0, "candidate = 1.0"), ("score", True, "score = True"),
                          ("policy", {"x": "0.5"}, "policy.x = '0.5'"), ("trial_seeds", [True], "trial_seeds"),
                          ("score", 3.0, "not the mean")]:
        with pytest.raises(RecordError, match=why):
            parse_record((json.dumps({**good, key: bad}) + "\n").encode())
    with pytest.raises(RecordError, match="unknown keys"):
        parse_record((json.dumps({**good, "extra": 1}) + "\n").encode())
