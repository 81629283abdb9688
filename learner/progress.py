"""Progress of a long run, wherever its stderr goes (issue 29 item 1).

On a terminal, a tqdm bar as before.  Anywhere else -- ``nohup``, a batch job, a pipe, Jupyter's
captured stderr -- a bar draws nothing useful, so :func:`progress_bar` gives a
:class:`StatusLines` instead, with the bar's small interface (``update``, ``set_postfix``,
``close``, ``n``): one plain line per iteration (each ``set_postfix``), or per finished unit when
the caller never sets a postfix (cells), with the count, the total, the postfix (mean, best, ...)
and the ETA::

    ers7 learn: gait-trial pg-0: 45/350 evals (13%), iter=3 best=152.1 current=131.9, 2 min 5 s elapsed, ETA 14 min

The ETA and the elapsed time read the wall clock: display only, never a result.  ``enabled=False``
(``--no-progress``) gives a bar that says nothing at all.
"""

from __future__ import annotations

import math
import os
import sys
import time
from typing import Any, TextIO


def on_terminal(stream: TextIO | None = None) -> bool:
    """True when ``stream`` (default stderr) is a terminal: the one condition for drawing a bar."""
    s = sys.stderr if stream is None else stream
    return bool(getattr(s, "isatty", lambda: False)())


def _duration(s: float) -> str:
    """``"2 h 5 min"``, ``"14 min"``, ``"2 min 5 s"``, ``"40 s"``."""
    if not math.isfinite(s) or s < 0:
        return "?"
    s = int(round(s))
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60} min"
    if s >= 600:
        return f"{s // 60} min"
    if s >= 60:
        return f"{s // 60} min {s % 60} s"
    return f"{s} s"


class StatusLines:
    """A progress bar's interface that writes one line per step to a stream that is not a terminal.

    ``per_update``: a line at each :meth:`update` (units that are long: cells, trials); otherwise a
    line at each :meth:`set_postfix` (one an iteration), and the first update's line only when no
    postfix ever comes.  ``initial`` units were done before (a resume): the rate counts only these.
    Lines come at most every ``min_interval_s`` of wall time (amoeba's iterations are one
    evaluation each), except the one that reaches the total.
    """

    def __init__(self, total: float | None, desc: str, unit: str = "it", *, initial: float = 0,
                 per_update: bool = False, prefix: str = "", file: TextIO | None = None,
                 min_interval_s: float = 5.0) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self._min_interval_s = min_interval_s
        self._last_emit = -math.inf
        self.n = initial
        self._initial = initial
        self._per_update = per_update
        self._prefix = prefix
        self._file = file
        self._postfix = ""
        self._t0 = time.perf_counter()
        self.disable = False
        self._closed = False

    # --- tqdm's interface, the part the runs use ---------------------------------------------
    def update(self, k: float = 1) -> None:
        self.n += k
        if self._per_update and k:
            self._emit()

    def set_postfix(self, ordered_dict: dict | None = None, refresh: bool = True, **kwargs: Any) -> None:
        items = {**(ordered_dict or {}), **kwargs}
        self._postfix = " ".join(f"{k}={v}" for k, v in items.items())
        if not self._per_update:
            self._emit()

    def set_description(self, desc: str, refresh: bool = True) -> None:
        self.desc = desc

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        self._closed = True

    def __enter__(self) -> StatusLines:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- the line ------------------------------------------------------------------------------
    def line(self) -> str:
        """The status line as it would be written now."""
        n = int(self.n) if float(self.n).is_integer() else round(self.n, 1)
        parts = [f"{self.desc}: {n}" + (f"/{self.total:g}" if self.total else "") + f" {self.unit}s"]
        if self.total:
            parts[0] += f" ({100.0 * self.n / self.total:.0f}%)"
        if self._postfix:
            parts[0] += f", {self._postfix}"
        elapsed = time.perf_counter() - self._t0
        parts.append(f"{_duration(elapsed)} elapsed")
        done = self.n - self._initial
        if self.total and done > 0 and self.n < self.total:
            parts.append(f"ETA {_duration(elapsed / done * (self.total - self.n))}")
        return self._prefix + ", ".join(parts)

    def _emit(self) -> None:
        if self._closed:
            return
        now = time.perf_counter()
        final = bool(self.total) and self.n >= self.total
        if not final and now - self._last_emit < self._min_interval_s:
            return
        self._last_emit = now
        f = sys.stderr if self._file is None else self._file
        print(self.line(), file=f, flush=True)


def progress_bar(total: float | None, desc: str, unit: str = "it", *, initial: float = 0,
                 enabled: bool = True, per_update: bool = False, prefix: str = "",
                 leave: bool = False):
    """A tqdm bar on a terminal, :class:`StatusLines` elsewhere, a silent bar when not ``enabled``."""
    from tqdm import tqdm

    if enabled and not on_terminal():
        return StatusLines(total, desc, unit, initial=initial, per_update=per_update, prefix=prefix)
    try:  # tqdm draws nothing on a terminal that reports no size (a bare pty): give it one
        size = os.get_terminal_size(sys.stderr.fileno())
        sized = size.columns > 0 and size.lines > 0
    except (OSError, ValueError, AttributeError):
        sized = False
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, file=sys.stderr, leave=leave,
                dynamic_ncols=sized, ncols=None if sized else 100, nrows=None if sized else 24,
                disable=not enabled)
