"""Append-only trial results and supervision events, exportable as JSON.

A finished trial's result is appended the moment its outcome is known (before the kick and the
turn that follow it), and nothing removes or edits it: a fall, a battery change or a lost link
afterwards cannot lose it.  Records are frozen values with ``to_dict()``.

>>> log = ResultLog()
>>> log.append(Event(t_s=1.0, kind="battery_change", detail="3.0 %"))
>>> log.to_json_dict()["events"][0]["kind"]
'battery_change'
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class Event:
    """A supervision event (fall, battery change, link loss, interrupted trial, ...)."""

    t_s: float
    kind: str
    detail: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def _jsonable(v: Any) -> Any:
    # Non-finite floats are not JSON; a missing measure is None.
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


class ResultLog:
    """Append-only lists of trial results (anything with ``to_dict()``) and :class:`Event` s."""

    def __init__(self) -> None:
        self._results: list = []
        self._events: list[Event] = []

    def append(self, record) -> None:
        """Append a result or an event.  Raises ``ValueError`` for a value without ``to_dict``."""
        if isinstance(record, Event):
            self._events.append(record)
        elif callable(getattr(record, "to_dict", None)):
            self._results.append(record)
        else:
            raise ValueError(f"not a result record (no to_dict()): {record!r}")

    @property
    def results(self) -> tuple:
        return tuple(self._results)

    @property
    def events(self) -> tuple[Event, ...]:
        return tuple(self._events)

    def event_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for e in self._events:
            out[e.kind] = out.get(e.kind, 0) + 1
        return out

    def to_json_dict(self) -> dict:
        return {"results": [_jsonable(r.to_dict()) for r in self._results],
                "events": [e.to_dict() for e in self._events]}

    def to_json(self) -> str:
        return json.dumps(self.to_json_dict(), sort_keys=True, allow_nan=False)
