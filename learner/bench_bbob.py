"""``ers7 bench bbob``: COCO's bbob-noisy suite (f101–f130) at small budgets, ours vs the peers.

Method: every optimiser starts at 0 in [−5, 5]^d with ε = 0.5 (:func:`learner.bbob.bbob_space`),
default options (ours: t = 15, η = 2, amoeba MAX = 3, GA 3 species; CMA-ES σ₀ = 1 ε with
pycma's noise handler; NGOpt and TBPSA told the budget and that the function is noisy), one
fresh COCO problem (instance 1) per run, and the same budget of noisy evaluations (a run stops
before a batch that would exceed it). COCO's own noise generator is used.

Measure: the **precision of the final recommendation** (the optimiser's ``incumbent``):
Δf = median of 15 noisy evaluations at the recommendation − median of 15 at COCO's x_opt,
floored at 1e-8 (the median cancels the noise models' multiplicative and heavy-tailed parts;
re-evaluations are not counted in the budget). This is *not* COCO's ERT/ECDF post-processing,
which scores the best noisy value seen along a run; ours scores what each optimiser would hand
over, which is what a robot would walk with.

Aggregation: per (function, dimension), the median log10 Δf over seeds; then per dimension each
optimiser's mean rank (1 = best) over the 30 functions, and its wins.
"""

from __future__ import annotations

import sys

import os
import platform
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ers7.files import atomic_write

from .bbob import FUNCTIONS, bbob_space
from .errors import ConfigError
from .optimiser import OURS, PEERS, make_optimiser

__all__ = ["run_bbob_benchmark", "run_bbob_once", "available_optimisers"]

GROUPS = {
    "moderate noise (f101–f106)": range(101, 107),
    "severe noise (f107–f121)": range(107, 122),
    "severe noise, multimodal (f122–f130)": range(122, 131),
}


def available_optimisers() -> list[str]:
    """Ours plus the peers whose package is installed."""
    import importlib.util

    need = {"cma": "cma", "ngopt": "nevergrad", "tbpsa": "nevergrad"}
    return list(OURS) + [p for p in PEERS if importlib.util.find_spec(need[p]) is not None]


def _problem(function: int, dim: int):
    import cocoex

    suite = cocoex.Suite("bbob-noisy", "", f"dimensions:{dim} instance_indices:1")
    return suite, suite.get_problem_by_function_dimension_instance(function, dim, 1)


def _x_opt(problem) -> np.ndarray:
    # cocoex writes the optimum to a file in the working directory; do it in a private one.
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as d:
        os.chdir(d)
        try:
            problem._best_parameter("print")
            return np.loadtxt(os.path.join(d, "._bbob_problem_best_parameter.txt"))
        finally:
            os.chdir(cwd)


def run_bbob_once(algorithm: str, function: int, dim: int, seed: int, budget: int) -> float:
    """log10 Δf of one run (see module docstring)."""
    suite, problem = _problem(function, dim)
    try:
        space = bbob_space(dim)
        options: dict[str, Any] = {"budget": budget} if algorithm in ("ngopt", "tbpsa") else {}
        rng = np.random.default_rng(np.random.SeedSequence([seed, function, dim]))
        opt = make_optimiser(algorithm, space, rng, options)
        while True:
            batch = opt.ask()
            if opt.evaluations + len(batch) > budget:
                break
            opt.tell(batch, [-float(problem(space.to_vector(p))) for p in batch])
        rec = space.to_vector(opt.incumbent())
        f_rec = float(np.median([problem(rec) for _ in range(15)]))
        xo = _x_opt(problem)
        f_ref = float(np.median([problem(xo) for _ in range(15)]))
        return float(np.log10(max(f_rec - f_ref, 1e-8)))
    finally:
        problem.free()
        del suite


def _plot(path: Path, dims: Sequence[int], ranks: dict[int, dict[str, float]]) -> None:
    from .report import new_figure

    fig = new_figure(7.0, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    algs = list(next(iter(ranks.values())))
    w = 0.8 / len(dims)
    for k, d in enumerate(dims):
        ax.bar(np.arange(len(algs)) + k * w, [ranks[d][a] for a in algs], w, label=f"{d}-D")
    ax.set_xticks(np.arange(len(algs)) + w * (len(dims) - 1) / 2, algs, rotation=20, fontsize=8)
    ax.set_ylabel("mean rank over f101–f130 (1 = best)")
    ax.set_title("bbob-noisy, final-recommendation precision")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)


def run_bbob_benchmark(
    *,
    dims: Sequence[int] = (5, 10),
    budget: int = 1000,
    seeds: int = 3,
    functions: Sequence[int] | None = None,
    optimisers: Sequence[str] | None = None,
    out_dir: Path = Path("benchmarks/learner"),
    progress: bool = True,
) -> dict[str, Any]:
    """Run the benchmark, write ``bbob_table.md`` and ``bbob_ranks.png`` into ``out_dir``, and
    return a JSON-ready summary (with ``table_markdown``).

    Raises :class:`ConfigError` when cocoex is missing or arguments are out of range.
    """
    try:
        import cocoex  # noqa: F401 - checked up front so the error is immediate
    except ImportError as e:
        raise ConfigError("bench bbob needs cocoex: pip install 'ers7[coco]'") from e
    funcs = list(FUNCTIONS if functions is None else functions)
    algs = list(optimisers or available_optimisers())
    bad = [f for f in funcs if f not in FUNCTIONS]
    if bad or seeds < 1 or budget < 20 or any(d not in (2, 3, 5, 10, 20, 40) for d in dims):
        raise ConfigError(f"functions {bad or funcs}, seeds={seeds}, budget={budget}, dims={list(dims)}: out of range")
    out_dir.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    bar = tqdm(total=len(dims) * len(funcs) * seeds * len(algs), unit="run", disable=not (progress and sys.stderr.isatty()))
    med: dict[int, dict[int, dict[str, float]]] = {}
    for d in dims:
        med[d] = {}
        for f in funcs:
            med[d][f] = {}
            for a in algs:
                vals = []
                for s in range(seeds):
                    vals.append(run_bbob_once(a, f, d, s, budget))
                    bar.update(1)
                med[d][f][a] = float(np.median(vals))
    bar.close()

    from scipy.stats import rankdata

    ranks: dict[int, dict[str, float]] = {}
    wins: dict[int, dict[str, int]] = {}
    group_rows = []
    for d in dims:
        r = np.array([rankdata([med[d][f][a] for a in algs], method="average") for f in funcs])
        ranks[d] = {a: float(r[:, i].mean()) for i, a in enumerate(algs)}
        wins[d] = {a: int(np.sum(r[:, i] == 1.0)) for i, a in enumerate(algs)}
        for g, rng_ in GROUPS.items():
            idx = [k for k, f in enumerate(funcs) if f in rng_]
            if idx:
                group_rows.append((d, g, {a: float(np.median([med[d][funcs[k]][a] for k in idx])) for a in algs}))

    lines = ["| optimiser | " + " | ".join(f"{d}-D mean rank (wins)" for d in dims) + " |",
             "|---|" + "---|" * len(dims)]
    for a in algs:
        lines.append(f"| {a} | " + " | ".join(f"{ranks[d][a]:.2f} ({wins[d][a]})" for d in dims) + " |")
    lines += ["", "| dim | function group | " + " | ".join(algs) + " |", "|---|---|" + "---|" * len(algs)]
    for d, g, vals in group_rows:
        best = min(vals.values())
        lines.append(f"| {d} | {g} | " + " | ".join(
            (f"**{vals[a]:.2f}**" if vals[a] == best else f"{vals[a]:.2f}") for a in algs) + " |")
    table = "\n".join(lines)
    atomic_write(out_dir / "bbob_table.md",
        f"bbob-noisy, {len(funcs)} functions, instance 1, {seeds} seeds, budget {budget} noisy evaluations. "
        "Top: mean rank of the median final precision (1 = best) and wins. Bottom: median over the group of "
        "the per-function median log10 Δf (lower is better; −8 = solved).\n\n" + table + "\n")
    _plot(out_dir / "bbob_ranks.png", list(dims), ranks)
    return {
        "benchmark": "bbob-noisy",
        "dims": list(dims),
        "budget": budget,
        "seeds": seeds,
        "functions": funcs,
        "optimisers": algs,
        "mean_rank": {str(d): ranks[d] for d in dims},
        "wins": {str(d): wins[d] for d in dims},
        "median_log10_df": {str(d): {str(f): med[d][f] for f in funcs} for d in dims},
        "python": platform.python_version(),
        "files": [str(out_dir / "bbob_table.md"), str(out_dir / "bbob_ranks.png")],
        "table_markdown": table,
    }
