"""``ers7 bench abstract``: seed 003's abstract simulation (Fig 11) and search volume (Fig 10).

Method: each of our four optimisers, with the seeds' settings (t = 15, η = 2; amoeba MAX = 3; GA
3 species, ρ = 0.3), runs on each of the ten functions of :mod:`learner.abstract` at each noise
level, ``seeds`` times, with the same evaluation budget (a run stops before a batch that would
exceed it). One trial per policy; trial seeds derive from (run seed, iteration, candidate, 0).
The score of a run is the **noise-free, normalised** value of the policy the optimiser
recommends at the end (its ``incumbent``: π for policy gradient and hill climbing, the best
vertex for amoeba, the best member for the GA): 0 = the start policy, 1 = the best point known.
We report the mean over functions × seeds with a t-based 95 % interval.

Search volume: for ``volume_seeds`` runs per optimiser on function 0 at noise 0.1, the hull volume
(:mod:`learner.volume`, ε units) of all policies evaluated so far, at fixed evaluation counts.
"""

from __future__ import annotations

import sys

import json
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ers7.files import atomic_write

from .abstract import ABSTRACT_12D, N_FUNCTIONS, AbstractTask
from .errors import ConfigError
from .optimiser import OURS, make_optimiser
from .stats import mean_ci
from .tasks import trial_seed
from .volume import hull_volume

__all__ = ["run_abstract_benchmark", "run_once", "DEFAULT_NOISE"]

DEFAULT_NOISE = (0.0, 0.05, 0.1, 0.2, 0.4, 0.8)
VOLUME_AT = (15, 30, 60, 100, 150, 200, 250, 300, 345)


def run_once(algorithm: str, function: int, noise: float, seed: int, budget: int,
             options: dict | None = None) -> tuple[float, np.ndarray]:
    """One run; returns (normalised noise-free value of the final incumbent, all evaluated
    policies as an array in evaluation order)."""
    task = AbstractTask(function, noise)
    run_seed = int(np.random.SeedSequence([seed, function, int(round(noise * 1e6))]).generate_state(1)[0])
    opt = make_optimiser(algorithm, ABSTRACT_12D, np.random.default_rng(run_seed), options or {})
    seen: list[np.ndarray] = []
    it = 0
    while True:
        batch = opt.ask()
        if opt.evaluations + len(batch) > budget:
            break
        scores = [task(p, trial_seed(run_seed, it, c, 0)) for c, p in enumerate(batch)]
        seen += [ABSTRACT_12D.to_vector(p) for p in batch]
        opt.tell(batch, scores)
        it += 1
    value = task.function.normalised(ABSTRACT_12D.to_vector(opt.incumbent()))
    return value, np.array(seen)


def _plot_fig11(path: Path, levels: Sequence[float], stats: dict[str, list[tuple[float, float, float]]]) -> None:
    from .report import new_figure

    fig = new_figure(7.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(levels))
    for k, (alg, rows) in enumerate(stats.items()):
        m = np.array([r[0] for r in rows])
        lo = np.array([r[1] for r in rows])
        hi = np.array([r[2] for r in rows])
        xs = x + (k - 1.5) * 0.06
        ax.errorbar(xs, m, yerr=[m - lo, hi - m], marker="o", capsize=3, label=alg)
    ax.set_xticks(x, [f"{v:g}" for v in levels])
    ax.set_xlabel("noise level (noise s.d. / function s.d.)")
    ax.set_ylabel("normalised final value (0 start, 1 best known)")
    ax.set_title("Seed 003 Fig 11 style: ten 12-input functions, 95 % CI")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def _plot_fig10(path: Path, vol: dict[str, list[list[float]]]) -> None:
    from .report import new_figure

    fig = new_figure(7.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    for alg, runs in vol.items():
        arr = np.array(runs, dtype=float)
        with np.errstate(divide="ignore"):
            logs = np.where(arr > 0, np.log10(np.where(arr > 0, arr, 1.0)), np.nan)
        ax.plot(VOLUME_AT[: arr.shape[1]], np.nanmean(logs, axis=0), marker="o", label=alg)
    ax.set_xlabel("policy evaluations")
    ax.set_ylabel("log10 hull volume (ε units)")
    ax.set_title("Seed 003 Fig 10 style: search volume, function 0, noise 0.1")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def run_abstract_benchmark(
    *,
    seeds: int = 10,
    budget: int = 350,
    noise_levels: Sequence[float] | None = None,
    n_functions: int = N_FUNCTIONS,
    volume_seeds: int = 2,
    out_dir: Path = Path("benchmarks/learner"),
    progress: bool = True,
) -> dict[str, Any]:
    """Run the benchmark, write ``abstract_fig11.png``, ``abstract_table.md`` (and with
    ``volume_seeds`` > 0 ``abstract_fig10_volume.png``, ``abstract_volume.md``) into ``out_dir``,
    and return a JSON-ready summary (with ``table_markdown``).

    Raises :class:`ConfigError` on seeds < 1, budget < 16 or a bad function count.
    """
    levels = tuple(DEFAULT_NOISE if noise_levels is None else noise_levels)
    if seeds < 1 or budget < 16 or not 1 <= n_functions <= N_FUNCTIONS or volume_seeds < 0:
        raise ConfigError(f"seeds={seeds}, budget={budget}, functions={n_functions}, volume_seeds={volume_seeds}: "
                          "need seeds ≥ 1, budget ≥ 16, 1 ≤ functions ≤ 10, volume_seeds ≥ 0")
    if any(v < 0 for v in levels):
        raise ConfigError(f"noise levels {levels}: must be ≥ 0")
    out_dir.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    total = len(OURS) * len(levels) * n_functions * seeds
    bar = tqdm(total=total, unit="run", disable=not (progress and sys.stderr.isatty()))
    stats: dict[str, list[tuple[float, float, float]]] = {}
    raw: dict[str, dict[str, list[float]]] = {}
    for alg in OURS:
        stats[alg], raw[alg] = [], {}
        for level in levels:
            vals = []
            for f in range(n_functions):
                for s in range(seeds):
                    vals.append(run_once(alg, f, level, s, budget)[0])
                    bar.update(1)
            raw[alg][f"{level:g}"] = vals
            stats[alg].append(mean_ci(vals))
    bar.close()

    header = "| algorithm | " + " | ".join(f"noise {v:g}" for v in levels) + " |"
    rows = [header, "|---|" + "---|" * len(levels)]
    for alg, st in stats.items():
        cells = []
        for k, (m, lo, hi) in enumerate(st):
            best = max(stats[a][k][0] for a in stats)
            cell = f"{m:.3f} [{lo:.3f}, {hi:.3f}]" if not np.isnan(lo) else f"{m:.3f}"
            cells.append(f"**{cell}**" if m == best else cell)
        rows.append(f"| {alg} | " + " | ".join(cells) + " |")
    table = "\n".join(rows)
    note = (f"Mean normalised noise-free final value over {n_functions} functions × {seeds} seeds "
            f"(95 % t-interval), budget {budget} evaluations; best per noise level in bold.")
    atomic_write(out_dir / "abstract_table.md", note + "\n\n" + table + "\n")
    _plot_fig11(out_dir / "abstract_fig11.png", levels, stats)
    files = ["abstract_fig11.png", "abstract_table.md"]

    volume: dict[str, list[list[float]]] = {}
    if volume_seeds:
        at = [n for n in VOLUME_AT if n <= budget]
        for alg in OURS:
            volume[alg] = []
            for s in range(volume_seeds):
                _, seen = run_once(alg, 0, 0.1, 100 + s, budget)
                vrng = np.random.default_rng(s)
                volume[alg].append([
                    hull_volume(seen[:n], ABSTRACT_12D.epsilon, directions=200, rng=vrng).volume
                    for n in at if n <= len(seen)
                ])
        vrows = ["| algorithm | " + " | ".join(f"{n} evals" for n in at) + " |", "|---|" + "---|" * len(at)]
        for alg, runs in volume.items():
            arr = np.array(runs)
            vrows.append(f"| {alg} | " + " | ".join(f"{v:.3g}" for v in arr.mean(axis=0)) + " |")
        atomic_write(out_dir / "abstract_volume.md",
            f"Mean convex-hull volume (ε units, radial estimator beyond {len(ABSTRACT_12D.names) + 14} points) of all "
            f"policies evaluated so far, {volume_seeds} runs per algorithm, function 0, noise 0.1.\n\n"
            + "\n".join(vrows) + "\n")
        _plot_fig10(out_dir / "abstract_fig10_volume.png", volume)
        files += ["abstract_fig10_volume.png", "abstract_volume.md"]

    summary = {
        "benchmark": "abstract",
        "budget": budget,
        "seeds": seeds,
        "functions": n_functions,
        "noise_levels": list(levels),
        "mean": {a: [r[0] for r in st] for a, st in stats.items()},
        "ci95": {a: [[r[1], r[2]] for r in st] for a, st in stats.items()},
        "volume": volume,
        "python": platform.python_version(),
        "files": [str(out_dir / f) for f in files],
        "table_markdown": table,
    }
    return summary
