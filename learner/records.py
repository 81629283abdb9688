"""``evaluations.jsonl``: one policy evaluation per line, each with a digest; damage is quarantined.

A record is the :meth:`Evaluation.to_json` object plus ``"sha256"``, the SHA-256 of that object
as canonical JSON (sorted keys, no spaces). Reading checks every line strictly: it must end with a
newline, be UTF-8 JSON without ``NaN``/``Infinity``, have exactly the record's keys with the
right types (a bool is not a number), finite scores whose mean is ``score``, and a digest that
matches. Records without ``"sha256"`` (run folders written before digests) are accepted as they
are; edits to them cannot be detected by the digest, only by the run's checks (see
:mod:`learner.run`).

A damaged line is never cut silently: :class:`EvaluationLog` moves it, with its line number and
the reason, to ``evaluations.quarantine.jsonl`` beside the log and keeps every good record after
it. The digest is a checksum against damage and careless edits, not a signature: whoever
recomputes it can forge a record.

>>> ev = Evaluation(0, 1, {"x": 0.5}, (7,), (2.0,), 2.0)
>>> parse_record(encode_record(ev).encode()) == (ev, True)
True
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError
from ers7.files import atomic_write, fsync_dir

from .evaluate import Evaluation

__all__ = ["QUARANTINE_NAME", "RecordError", "record_digest", "encode_record", "parse_record",
           "Entry", "scan_evaluations", "read_evaluations", "EvaluationLog"]

QUARANTINE_NAME = "evaluations.quarantine.jsonl"
DIGEST_KEY = "sha256"
_KEYS = ("iteration", "candidate", "policy", "trial_seeds", "trial_scores", "score")


class RecordError(ConfigError):
    """One line of ``evaluations.jsonl`` is not a valid record; the message says why."""


def record_digest(payload: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of a record's fields as canonical JSON."""
    blob = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()


def encode_record(ev: Evaluation) -> str:
    """One line (with its newline) for ``ev``; raises ``ValueError`` for a non-finite number."""
    payload = ev.to_json()
    return json.dumps({**payload, DIGEST_KEY: record_digest(payload)}, allow_nan=False) + "\n"


def _int(d: Mapping[str, Any], key: str) -> int:
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise RecordError(f"{key} = {v!r}: must be an integer ≥ 0")
    return v


def _number(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise RecordError(f"{what} = {v!r}: must be a finite number")
    return float(v)


def parse_record(raw: bytes) -> tuple[Evaluation, bool]:
    """One line → (evaluation, whether it carried a digest); raises :class:`RecordError`."""
    if not raw.endswith(b"\n"):
        raise RecordError("cut (no end of line): a write interrupted by a crash")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise RecordError(f"not UTF-8 ({e.reason} at byte {e.start})") from e
    try:
        d = json.loads(text)  # NaN and Infinity parse here; the field checks name and refuse them
    except json.JSONDecodeError as e:
        raise RecordError(f"not JSON ({e.msg} at column {e.colno})") from e
    if not isinstance(d, dict):
        raise RecordError(f"a JSON {type(d).__name__}, not a record object")
    extra = sorted(set(d) - set(_KEYS) - {DIGEST_KEY})
    missing = [k for k in _KEYS if k not in d]
    if extra or missing:
        raise RecordError("; ".join(([f"unknown keys {extra}"] if extra else [])
                                    + ([f"missing keys {missing}"] if missing else [])))
    digest = d.pop(DIGEST_KEY, None)
    iteration, candidate = _int(d, "iteration"), _int(d, "candidate")
    policy = d["policy"]
    if not isinstance(policy, dict) or not policy:
        raise RecordError(f"policy = {policy!r}: must be a non-empty object of numbers")
    policy = {str(k): _number(v, f"policy.{k}") for k, v in policy.items()}
    seeds, scores = d["trial_seeds"], d["trial_scores"]
    if not isinstance(seeds, list) or not seeds or not all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
        raise RecordError(f"trial_seeds = {seeds!r}: must be a non-empty list of integers ≥ 0")
    if not isinstance(scores, list) or len(scores) != len(seeds):
        raise RecordError(f"trial_scores = {scores!r}: must be a list of {len(seeds)} numbers")
    scores = [_number(s, "trial_scores[]") for s in scores]
    score = _number(d["score"], "score")
    if score != sum(scores) / len(scores):
        raise RecordError(f"score = {score!r} is not the mean of trial_scores {scores!r}")
    if digest is not None and (not isinstance(digest, str) or digest != record_digest(d)):
        raise RecordError("digest mismatch: the record was edited or damaged")
    return Evaluation(iteration, candidate, policy, tuple(seeds), tuple(scores), score), digest is not None


class Entry:
    """One good record of the log: its current 1-based ``line``, raw bytes and evaluation."""

    __slots__ = ("line", "raw", "ev", "digest")

    def __init__(self, line: int, raw: bytes, ev: Evaluation, digest: bool) -> None:
        self.line, self.raw, self.ev, self.digest = line, raw, ev, digest

    def __repr__(self) -> str:
        return f"Entry(line={self.line}, iteration={self.ev.iteration}, candidate={self.ev.candidate})"


def scan_evaluations(path: Path) -> tuple[list[Entry], list[tuple[int, bytes, str]]]:
    """Every line of ``path``: (good entries, damaged lines as (line, raw, reason)). A missing
    file is empty. Raises :class:`ConfigError` when ``path`` cannot be read (e.g. a folder)."""
    if not path.exists():
        return [], []
    entries: list[Entry] = []
    damage: list[tuple[int, bytes, str]] = []
    try:
        with open(path, "rb") as f:
            for n, raw in enumerate(f, 1):
                try:
                    ev, has_digest = parse_record(raw)
                except RecordError as e:
                    damage.append((n, raw, str(e)))
                else:
                    entries.append(Entry(n, raw, ev, has_digest))
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror})") from e
    return entries, damage


def read_evaluations(path: str | Path, *, repair: bool = False) -> list[Evaluation]:
    """The records of an ``evaluations.jsonl``, in file order.

    A cut last line (a record being written, or a crash) is skipped. Any other damaged line raises
    :class:`RecordError` naming the file, line and reason — unless ``repair``, which moves every
    damaged line to the quarantine file (see :class:`EvaluationLog`) and returns the rest.
    """
    path = Path(path)
    if repair:
        if not path.exists():
            return []
        with EvaluationLog(path, log=lambda m: None) as log:
            return [e.ev for e in log.entries]
    entries, damage = scan_evaluations(path)
    for n, raw, reason in damage:
        if not raw.endswith(b"\n"):
            continue  # the last line, still being written or cut by a crash
        raise RecordError(f"{path} line {n}: {reason} (ers7 learn --resume {path.parent} moves it to "
                          f"{QUARANTINE_NAME} and re-evaluates it)")
    return [e.ev for e in entries]


class EvaluationLog:
    """The open ``evaluations.jsonl`` of a run: quarantines damage on open, appends records.

    Opening scans the file and moves each damaged line to ``evaluations.quarantine.jsonl`` (one
    JSON object per line: ``line``, ``reason``, ``text`` and the exact bytes as ``raw_base64``),
    rewriting the log atomically without it; ``log`` is told about each, naming file and line.
    The quarantine is written and fsynced before the log is replaced, so a crash in between
    quarantines the same line again, and identical entries are not repeated. A context manager;
    ``close()`` is idempotent. Raises :class:`ConfigError` when the file cannot be read or written.
    """

    def __init__(self, path: str | Path, *, log: Callable[[str], None]) -> None:
        self.path = Path(path)
        self.quarantine_path = self.path.with_name(QUARANTINE_NAME)
        self._log = log
        self._out = None
        self.entries, damage = scan_evaluations(self.path)
        self.quarantined = 0
        undigested = sum(1 for e in self.entries if not e.digest)
        if undigested:
            log(f"{self.path}: {undigested} records carry no digest (written before digests); "
                f"they are accepted, and edits to them are caught only by the run's own checks")
        if damage:
            self._move(damage)
        self._open()

    # --- quarantine ------------------------------------------------------------------------------
    def quarantine(self, bad: Mapping[Entry, str]) -> None:
        """Move these good-looking entries out of the log (why: ``bad[entry]``)."""
        if bad:
            self._move([(e.line, e.raw, reason) for e, reason in bad.items()], drop=set(bad))

    def _move(self, damage: list[tuple[int, bytes, str]], drop: set[Entry] = frozenset()) -> None:
        known = set()
        if self.quarantine_path.exists():
            try:
                for raw in self.quarantine_path.read_bytes().splitlines():
                    try:
                        q = json.loads(raw)
                        known.add((q["line"], q["raw_base64"]))
                    except (ValueError, KeyError, TypeError):
                        continue
            except OSError as e:
                raise ConfigError(f"{self.quarantine_path}: cannot read ({e.strerror})") from e
        lines = []
        for n, raw, reason in damage:
            self._log(f"{self.path} line {n}: {reason}; moved to {QUARANTINE_NAME}")
            b64 = base64.b64encode(raw).decode()
            if (n, b64) not in known:
                lines.append(json.dumps({"line": n, "reason": reason, "file": self.path.name,
                                         "text": raw.decode("utf-8", "replace"), "raw_base64": b64}) + "\n")
        self.quarantined += len(damage)
        was_open = self._out is not None
        self.close_file()
        try:
            if lines:
                with open(self.quarantine_path, "a", encoding="utf-8") as q:
                    q.writelines(lines)
                    q.flush()
                    os.fsync(q.fileno())
            self.entries = [e for e in self.entries if e not in drop]
            atomic_write(self.path, b"".join(e.raw for e in self.entries))
        except OSError as e:
            raise ConfigError(f"{self.path}: cannot quarantine damaged lines ({e.strerror})") from e
        for n, e in enumerate(self.entries, 1):
            e.line = n
        if was_open:
            self._open()

    # --- appending -------------------------------------------------------------------------------
    def _open(self) -> None:
        new = not self.path.exists()
        try:
            self._out = open(self.path, "ab")
        except OSError as e:
            raise ConfigError(f"{self.path}: cannot write ({e.strerror})") from e
        if new:
            fsync_dir(self.path.parent)

    def append(self, ev: Evaluation) -> None:
        """Write one record and flush it to the OS (so a killed process keeps it)."""
        raw = encode_record(ev).encode()
        self._out.write(raw)
        self._out.flush()
        self.entries.append(Entry(len(self.entries) + 1, raw, ev, True))

    def sync(self) -> None:
        """fsync the records written so far (before a checkpoint that counts them)."""
        if self._out is not None:
            self._out.flush()
            os.fsync(self._out.fileno())

    def close_file(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None

    def close(self) -> None:
        self.close_file()

    def __enter__(self) -> EvaluationLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
