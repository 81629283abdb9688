"""Progress on a terminal, and the text form of a report.

Long runs show a bar on stderr -- robot time against its limit, trials and captures so far, how
many times faster than real time -- and nothing at all when stderr is not a terminal (a log, a
pipe, CI).  The bar reads the wall clock for its rate; that is display only and never reaches a
result.  :func:`report_lines` turns a report into readable indented lines (``ers7 run`` without
``--json``), not a Python repr.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

from ers7 import spec
from lab.sim.session import Observer

#: how often the bar asks the controller for its counts: every 1.024 s of robot time
_REFRESH_BUFFERS = 32


def on_terminal() -> bool:
    """True when stderr is a terminal: the one condition for drawing progress."""
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def bar(total: float | None, desc: str, unit: str = "it", *, enabled: bool | None = None):
    """A tqdm bar on stderr, disabled unless it is a terminal (or ``enabled`` says so)."""
    from tqdm import tqdm

    try:  # tqdm draws nothing on a terminal that reports no size (a bare pty): give it one
        size = os.get_terminal_size(sys.stderr.fileno())
        sized = size.columns > 0 and size.lines > 0
    except (OSError, ValueError, AttributeError):
        sized = False
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False,
                dynamic_ncols=sized, ncols=None if sized else 100, nrows=None if sized else 24,
                disable=not (on_terminal() if enabled is None else enabled))


def work_done(counts: dict, work: tuple[int, str, str]) -> int:
    """How much of a kind's ``work`` (:meth:`lab.sim.kinds.ScenarioKind.work`) the controller's
    report ``counts`` says is done (a count, or a list of finished items), at most its total."""
    done = counts.get(work[2], 0)
    return min(work[0], len(done) if isinstance(done, (list, tuple)) else int(done or 0))


class RunProgress(Observer):
    """A session observer (``run_scenario(progress=True)``): a bar of robot time against the
    scenario's limit, with the controller's own counts (trials, captures, traversals, keyframes)
    and the real-time factor.  A context manager; :meth:`close` is idempotent."""

    def __init__(self, limit_ticks: int, desc: str, *, enabled: bool | None = None,
                 work: tuple[int, str, str] | None = None) -> None:
        # the bar counts the run's work when its kind says what that is (trials, traversals:
        # ScenarioKind.work), else robot time against the scenario's limit
        self._work = work
        if work is None:
            self._bar = bar(round(limit_ticks * spec.TICK_S, 1), desc, unit="robot s", enabled=enabled)
            self._bar.bar_format = "{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.0f} robot s{postfix}"
        else:
            total, unit, _ = work
            self._bar = bar(total, desc, unit=unit, enabled=enabled)
            self._bar.bar_format = "{desc}: {percentage:3.0f}%|{bar}| {n}/{total} " + unit + "s{postfix}"
        self._wall0 = time.perf_counter()
        self._buffers = 0
        self.enabled = not self._bar.disable

    def __call__(self, node, world, controller, *, force: bool = False) -> None:
        self._buffers += 1
        if not self.enabled or (self._buffers % _REFRESH_BUFFERS and not force):
            return
        robot_s = node.sim_time_s
        post = {}
        counts = controller.report_dict() if hasattr(controller, "report_dict") else {}
        if self._work is None:
            self._bar.n = round(robot_s, 1)
        else:
            self._bar.n = work_done(counts, self._work)
            post["robot s"] = f"{robot_s:.0f}"
        for key in ("trials", "captures", "traversals_done", "keyframes_done"):
            v = counts.get(key)
            if isinstance(v, (list, tuple)):
                v = len(v)
            if v is not None:
                post[key.replace("_done", "")] = v
        wall = time.perf_counter() - self._wall0
        if wall > 0:
            post["x"] = f"{robot_s / wall:.1f} real time"
        self._bar.set_postfix(post, refresh=True)

    def on_buffer(self, session) -> None:
        self(session.node, session.world, session.controller)

    def on_close(self, session, ok: bool) -> None:
        if ok and self.enabled:
            self(session.node, session.world, session.controller, force=True)  # the last count, not the last refresh's
        self.close()

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> "RunProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _scalar(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return "null" if v is None else str(v)


def report_lines(report: dict, indent: int = 0, width: int = 100) -> list[str]:
    """A report as indented ``key: value`` lines: tables nest, a short list of plain values stays
    on its line, anything longer is one item a line (``- ``)."""
    pad = "    " * indent
    out = []
    for k, v in report.items():
        if isinstance(v, dict):
            if not v:
                out.append(f"{pad}{k}: {{}}")
                continue
            out.append(f"{pad}{k}:")
            out.extend(report_lines(v, indent + 1, width))
        elif isinstance(v, (list, tuple)):
            plain = all(not isinstance(x, (dict, list, tuple)) for x in v)
            inline = f"{pad}{k}: [{', '.join(_scalar(x) for x in v)}]"
            if plain and len(inline) <= width:
                out.append(inline)
                continue
            out.append(f"{pad}{k}:")
            for x in v:
                if isinstance(x, dict):
                    sub = report_lines(x, indent + 1, width)
                    first = sub[0].lstrip() if sub else "{}"
                    out.append(f"{pad}  - {first}")
                    out.extend(sub[1:])
                else:
                    out.append(f"{pad}  - {_scalar(x)}")
        else:
            out.append(f"{pad}{k}: {_scalar(v)}")
    return out
