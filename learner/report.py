"""Run reports: the learning-curve PNG with 95 % bands and ``summary.md``.

The caller of a run writes them once it returns (:func:`write_reports`; ``ers7 learn`` does), so
the run itself (:mod:`learner.run`) never imports this module.

Plotting uses matplotlib's object API with the Agg canvas (no pyplot, no global backend change),
imported only when a report is written.

The curve bins evaluations in order into blocks of B = the largest batch the optimiser asked
(one iteration for policy gradient, hill climbing and the GA; the simplex size for amoeba), and
draws per block the mean score with its t-based 95 % band over the block's policies, the block's
best, and the best score so far.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ers7.files import atomic_write

from .config import RunConfig, RunResult
from .evaluate import Evaluation
from .stats import mean_ci
from .tasks import task_unit

__all__ = ["write_reports", "write_curve", "write_summary", "curve_blocks", "new_figure"]


def write_reports(config: RunConfig, result: RunResult) -> None:
    """Write ``curve.png`` and ``summary.md`` of the run ``config`` made into ``result.run_dir``."""
    write_curve(result.run_dir / "curve.png", result.records, title=f"{config.optimiser} on {config.task.name}",
                ylabel=task_unit(config.task.name))
    write_summary(result.run_dir / "summary.md", config, result)


def new_figure(width_in: float = 7.0, height_in: float = 4.0):
    """A matplotlib Figure bound to an Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _ordered(evaluations: Sequence[Evaluation]) -> list[Evaluation]:
    return sorted(evaluations, key=lambda e: (e.iteration, e.candidate))


def curve_blocks(evaluations: Sequence[Evaluation]) -> dict[str, np.ndarray]:
    """Per block: evaluations at its end ``x``, ``mean``, ``low``, ``high``, ``block_best``, and
    ``best_so_far`` (see module docstring)."""
    evs = _ordered(evaluations)
    if not evs:
        return {k: np.array([]) for k in ("x", "mean", "low", "high", "block_best", "best_so_far")}
    sizes: dict[int, int] = {}
    for e in evs:
        sizes[e.iteration] = sizes.get(e.iteration, 0) + 1
    block = max(2, max(sizes.values()))
    scores = np.array([e.score for e in evs])
    cols: dict[str, list[float]] = {k: [] for k in ("x", "mean", "low", "high", "block_best", "best_so_far")}
    for start in range(0, len(scores), block):
        chunk = scores[start:start + block]
        m, lo, hi = mean_ci(chunk)
        cols["x"].append(start + len(chunk))
        cols["mean"].append(m)
        cols["low"].append(lo)
        cols["high"].append(hi)
        cols["block_best"].append(float(chunk.max()))
        cols["best_so_far"].append(float(scores[: start + len(chunk)].max()))
    return {k: np.array(v, dtype=float) for k, v in cols.items()}


def write_curve(path: Path, evaluations: Sequence[Evaluation], *, title: str = "", ylabel: str = "score") -> None:
    """Write the learning-curve PNG for one run; ``ylabel`` names the score's unit."""
    c = curve_blocks(evaluations)
    fig = new_figure()
    ax = fig.add_subplot(1, 1, 1)
    if c["x"].size:
        ax.fill_between(c["x"], c["low"], c["high"], alpha=0.25, label="95 % band of block mean")
        ax.plot(c["x"], c["mean"], "-", label="block mean")
        ax.plot(c["x"], c["block_best"], ".", label="block best")
        ax.plot(c["x"], c["best_so_far"], "-", lw=2, label="best so far")
    ax.set_xlabel("policy evaluations")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if c["x"].size:  # an empty run has nothing to name
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def write_summary(path: Path, config: RunConfig, result: RunResult) -> None:
    """Write ``summary.md``: the run, best observed policy against the start, the incumbent."""
    evs = _ordered(result.records)
    space = result.space
    start = space.to_dict(space.initial)
    lines = [
        f"# Learning run {config.run_id()}",
        "",
        f"* task: `{config.task.name}` {dict(config.task.params) or ''}",
        f"* optimiser: `{config.optimiser}` {dict(config.optimiser_options) or ''}",
        f"* seed {config.seed}; {config.trials_per_policy} trial(s) per policy; budget {config.budget_evaluations}",
        f"* {result.evaluations} policy evaluations in {result.iterations} iterations",
        f"* best observed score: {result.best_score:.6g} (noisy: the maximum of noisy scores is biased "
        "upwards; re-evaluate before claiming it)",
    ]
    if evs:
        first = [e.score for e in evs if e.iteration == 0]
        m, lo, hi = mean_ci(first)
        band = "" if np.isnan(lo) else f" (95 % CI {lo:.4g} … {hi:.4g})"
        lines.append(f"* first-iteration mean score: {m:.6g}{band}")
    lines += ["", "![learning curve](curve.png)", "",
              "| parameter | unit | start | best observed | incumbent |", "|---|---|---|---|---|"]
    for p in space.params:
        lines.append(f"| {p.name} | {p.unit} | {start[p.name]:.6g} | {result.best_policy[p.name]:.6g} | "
                     f"{result.incumbent[p.name]:.6g} |")
    lines.append("")
    atomic_write(path, "\n".join(lines))
