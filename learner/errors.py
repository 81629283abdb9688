"""Exceptions of the learner, all rooted in :class:`ers7.errors.Ers7Error`.

Bad input (names, configs, scores) raises a :class:`~ers7.errors.ConfigError` subclass, which is
also a ``ValueError``; a checkpoint that cannot be used raises :class:`CheckpointError`.
"""

from __future__ import annotations

from collections.abc import Iterable

from ers7.errors import ConfigError, Ers7Error

__all__ = ["LearnerError", "UnknownNameError", "ScoreError", "CheckpointError", "ConfigError"]


class LearnerError(Ers7Error):
    """Base of the learner's own failures that are not bad input."""


class UnknownNameError(ConfigError):
    """An optimiser, task, back end or space name is not registered; the message lists the valid ones."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(sorted(valid))
        super().__init__(f"unknown {kind} {name!r}; valid {kind}s: {', '.join(self.valid)}")


class ScoreError(ConfigError):
    """A score told to an optimiser is not a finite number, or the told batch is not the asked one."""


class CheckpointError(LearnerError):
    """No usable checkpoint: corrupt, foreign (another run's) or missing."""
