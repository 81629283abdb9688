"""Evaluation cells: a policy scored again, after learning, in resumable pieces.

A cell is one evaluation (one trial of the task: one scenario) of one policy, recorded as one line
of ``evaluations.jsonl`` in the learner's record format and flushed as it finishes, so a
``kill -9`` anywhere loses only the cells in flight.  A cell is identified by (group, chunk): the
group names what it evaluates (the caller's numbering, kept in the record's ``iteration``), the
chunk is its index among the group's cells (the record's ``candidate``), and its trial seed is
``trial_seed(seed, group, chunk, 0)``.  A record whose policy or seed is not the one planned is
quarantined and the cell runs again.  Used by the layered experiments and the comparisons.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from learner.evaluate import Evaluation, make_evaluator
from learner.records import EvaluationLog
from learner.tasks import TaskSpec, trial_seed

__all__ = ["Cells"]


class Cells:
    """The evaluation cells in ``folder`` (module docstring): ``chunks`` cells a group, each one
    trial of ``task``, trial seeds from ``seed``; the evaluator (``backend``, ``robots``) is made
    only when a cell must run; ``bar`` (a tqdm bar or None) counts finished cells."""

    def __init__(self, folder: Path, seed: int, task: TaskSpec, chunks: int, *, backend: str, robots: int,
                 bar: Any = None, log: Callable[[str], None]) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.folder, self.seed, self.task, self.chunks, self.bar = folder, int(seed), task, int(chunks), bar
        self.log = EvaluationLog(folder / "evaluations.jsonl", log=log)
        self._backend, self._robots, self._evaluator = backend, robots, None

    def seeds(self, group: int, chunk: int) -> tuple[int, ...]:
        return (trial_seed(self.seed, group, chunk, 0),)

    def recorded(self) -> int:
        """Records in the file (good or not yet checked): what a progress bar starts from."""
        return sum(1 for _ in self.log.entries)

    def run(self, group: int, policy: Mapping[str, float]) -> list[Evaluation]:
        """Every cell of ``group`` with ``policy``, reusing the good records; returns them by chunk."""
        n = self.chunks
        done: dict[int, Evaluation] = {}
        bad = {}
        for e in self.log.entries:
            ev = e.ev
            if ev.iteration != group:
                continue
            if ev.candidate >= n or dict(ev.policy) != dict(policy) or ev.trial_seeds != self.seeds(group, ev.candidate):
                bad[e] = f"not the planned cell (group {group}, chunk {ev.candidate}): policy or seed differs"
            elif ev.candidate in done:
                bad[e] = "duplicate of an earlier record of this cell"
            else:
                done[ev.candidate] = ev
        self.log.quarantine(bad)
        if len(done) == n:
            return [done[c] for c in range(n)]
        if self._evaluator is None:
            self._evaluator = make_evaluator(self._backend, self.task, trials=1, run_seed=self.seed,
                                             robots=self._robots)

        def record(ev: Evaluation) -> None:
            self.log.append(ev)
            if self.bar is not None:
                self.bar.update(1)

        evs = self._evaluator.evaluate([dict(policy)] * n, group, done=done, on_result=record)
        self.log.sync()
        return evs

    def close(self) -> None:
        if self._evaluator is not None:
            self._evaluator.close()
        self.log.close()
