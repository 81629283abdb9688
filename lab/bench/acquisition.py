"""``ers7 bench acquisition``: how the capture rate depends on each policy parameter, and why.

Issue 11 item 1.  From a base policy (seed 000's initial one), each of the five parameters is
swept alone, and a coarse grid crosses capture_dist, slowdown_factor and capture_angle; every cell
runs on every gait named.  Each cell is ``trials`` acquisition trials through the whole stack
(``lab.bench.acquisition_trace``), split into runs of 12 with their own seeds, so a cell's answer does
not depend on how many processes ran it.  Besides the robot's own capture count, each cell
keeps ground truth's account of how its trials failed (``failure_kind``) and how far the ball
really was when the capture began.

Cells are appended to ``OUT/cells.jsonl`` as they finish: a killed bench run picks up where it
stopped (a cell is keyed by gait, policy, trials and the ``--oracle`` switch).  ``OUT/summary.json``,
``OUT/sweeps.md`` and ``OUT/sweeps.png`` are rewritten at the end.
"""

from __future__ import annotations

import sys

import json
import multiprocessing as mp
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tqdm import tqdm

from behaviors.acquisition_policy import SEED000_INITIAL
from ers7.errors import ConfigError
from ers7.files import atomic_write
from lab.bench.machine import machine
from learner.stats import wilson_interval
from runtime.motion import FIG7_LEARNED

#: seed 000 Table 3, "Initial"
BASE_POLICY = SEED000_INITIAL.to_dict()
#: one-at-a-time sweeps around BASE_POLICY (the issue's values, widened to both sides)
SWEEPS = {
    "capture_dist_mm": (60.0, 100.0, 140.0, 180.0, 220.0),
    "capture_angle_deg": (5.0, 15.0, 25.0, 35.0),
    "slowdown_factor": (0.4, 0.6, 0.8, 1.0),
    "slowdown_dist_mm": (100.0, 200.0, 300.0, 400.0),
    "turn_cutoff_deg": (30.0, 60.0, 90.0),
}
#: the coarse grid (the other two parameters at BASE_POLICY)
GRID = {"capture_dist_mm": (100.0, 160.0), "slowdown_factor": (0.6, 1.0), "capture_angle_deg": (15.0, 30.0)}
RUN_TRIALS = 12  # trials per seeded run inside a cell (seed 000: n = 12 per policy)


def cell_policies(sweeps: dict | None = None, grid: dict | None = None) -> list[tuple[str, dict]]:
    """(label, policy) for every sweep point and grid point, duplicates removed."""
    sweeps = SWEEPS if sweeps is None else sweeps
    grid = GRID if grid is None else grid
    out: dict[str, tuple[str, dict]] = {}
    for name, values in sweeps.items():
        for v in values:
            pol = dict(BASE_POLICY, **{name: float(v)})
            out.setdefault(_key(pol), (f"sweep:{name}", pol))
    if grid:
        import itertools

        names = list(grid)
        for combo in itertools.product(*(grid[n] for n in names)):
            pol = dict(BASE_POLICY, **{n: float(v) for n, v in zip(names, combo)})
            out.setdefault(_key(pol), ("grid", pol))
    return list(out.values())


def _key(policy: dict) -> str:
    return ",".join(f"{k}={policy[k]:g}" for k in sorted(policy))


def _run(job: tuple) -> dict:
    """One seeded run of RUN_TRIALS trials (a top-level function so a pool can pickle it)."""
    from lab.bench.acquisition_trace import failure_kind, trace_acquisition
    from lab.process import one_core_per_robot

    one_core_per_robot()
    gait, policy, seed, oracle = job
    t0 = time.perf_counter()
    traces = trace_acquisition(policy, gait=gait, trials=RUN_TRIALS, seed=seed, oracle=oracle)
    caps = [t["capture"] for t in traces if t["capture"] is not None]
    return {"captures": sum(t["outcome"] == "captured" for t in traces), "trials": len(traces),
            "captured_truth": sum(failure_kind(t) == "captured" for t in traces),
            "kinds": dict(Counter(failure_kind(t) for t in traces)),
            "outcomes": dict(Counter(t["outcome"] for t in traces)),
            "capture_true_dist_mm": [round(c["true_dist_mm"], 1) for c in caps],
            "capture_dist_error_mm": [round(c["dist_error_mm"], 1) for c in caps if c["dist_error_mm"] is not None],
            "capture_speed_mm_s": [round(c["robot_speed_mm_s"], 1) for c in caps],
            "wall_s": time.perf_counter() - t0}


def bench_acquisition(gaits=(FIG7_LEARNED,), trials: int = 36, robots: int = 2, out: Path | None = None,
                      oracle: bool = False, sweeps: dict | None = None, grid: dict | None = None,
                      progress: bool = True) -> dict:
    """Run every cell (module docstring) on every gait; returns the summary (also written to ``out``)."""
    if not (isinstance(trials, int) and trials >= RUN_TRIALS and trials % RUN_TRIALS == 0):
        raise ConfigError(f"trials = {trials!r}: must be a positive multiple of {RUN_TRIALS}")
    if not (isinstance(robots, int) and robots >= 1):
        raise ConfigError(f"robots = {robots!r}: must be an integer >= 1")
    if not gaits:
        raise ConfigError("gaits: name at least one gait")
    from runtime.motion import GAITS_DIR

    for g in gaits:  # names are checked before hours of work
        if not (GAITS_DIR / f"{g}.toml").is_file():
            shipped = ", ".join(sorted(p.stem for p in GAITS_DIR.glob("*.toml")))
            raise ConfigError(f"gait {g!r} is not a shipped gait; shipped: {shipped}")
    out = Path(out) if out is not None else None
    done: dict[str, dict] = {}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        cells_path = out / "cells.jsonl"
        if cells_path.exists():
            for n, line in enumerate(cells_path.read_text().splitlines(), 1):
                try:
                    c = json.loads(line)
                    done[c["key"]] = c
                except (json.JSONDecodeError, KeyError, TypeError):
                    pass  # a line cut by a kill: that cell runs again
    policies = cell_policies(sweeps, grid)
    runs = trials // RUN_TRIALS
    todo = []
    for gait in gaits:
        for label, pol in policies:
            key = f"{gait}|{_key(pol)}|{trials}|{'oracle' if oracle else 'robot'}"
            if key not in done:
                todo.append((key, label, gait, pol))
    wall0 = time.perf_counter()
    jobs = [(key, (gait, pol, 1000 + r, oracle)) for key, _, gait, pol in todo for r in range(runs)]
    bar = tqdm(total=len(jobs) * RUN_TRIALS, unit="trial", desc="acquisition sweep", disable=not (progress and sys.stderr.isatty()))
    parts: dict[str, list[dict]] = {}
    meta = {key: (label, gait, pol) for key, label, gait, pol in todo}

    def finish(key: str, part: dict) -> None:
        parts.setdefault(key, []).append(part)
        bar.update(RUN_TRIALS)
        if len(parts[key]) == runs:
            label, gait, pol = meta[key]
            cell = _merge(key, label, gait, pol, parts.pop(key), oracle)
            done[key] = cell
            if out is not None:
                with open(out / "cells.jsonl", "a") as f:
                    f.write(json.dumps(cell) + "\n")

    if robots == 1:
        for key, job in jobs:
            finish(key, _run(job))
    else:
        with ProcessPoolExecutor(max_workers=robots, mp_context=mp.get_context("spawn")) as pool:
            for (key, _), part in zip(jobs, pool.map(_run, [j for _, j in jobs])):
                finish(key, part)
    bar.close()
    mine = [c for c in done.values() if c["gait"] in gaits and c["trials"] == trials and c["oracle"] == oracle]
    summary = {"base_policy": BASE_POLICY, "gaits": list(gaits), "trials_per_cell": trials, "oracle": oracle,
               "cells": sorted(mine, key=lambda c: (c["gait"], c["label"], _key(c["policy"]))),
               "wall_time_s": round(time.perf_counter() - wall0, 1), "machine": machine()}
    if out is not None:
        atomic_write(out / "summary.json", json.dumps(summary, indent=1) + "\n")
        atomic_write(out / "sweeps.md", markdown(summary, sweeps))
        plot(summary, out / "sweeps.png", sweeps)
    return summary


def _merge(key, label, gait, pol, parts, oracle) -> dict:
    n = sum(p["trials"] for p in parts)
    k = sum(p["captures"] for p in parts)
    kt = sum(p["captured_truth"] for p in parts)
    lo, hi = wilson_interval(k, n)
    kinds, outcomes = Counter(), Counter()
    for p in parts:
        kinds.update(p["kinds"])
        outcomes.update(p["outcomes"])
    dists = [d for p in parts for d in p["capture_true_dist_mm"]]
    errs = [e for p in parts for e in p["capture_dist_error_mm"]]

    def mean(v):
        return round(sum(v) / len(v), 1) if v else None
    return {"key": key, "label": label, "gait": gait, "policy": pol, "oracle": oracle, "trials": n,
            "captures": k, "rate": round(k / n, 3), "wilson95": [round(lo, 3), round(hi, 3)],
            "captures_truth": kt, "kinds": dict(sorted(kinds.items())), "outcomes": dict(sorted(outcomes.items())),
            "capture_true_dist_mm_mean": mean(dists), "capture_dist_error_mm_mean": mean(errs),
            "capture_dist_abs_error_mm_mean": mean([abs(e) for e in errs]),
            "wall_s": round(sum(p["wall_s"] for p in parts), 1)}


def _sweep_rows(summary: dict, name: str, values) -> list[dict]:
    rows = []
    for c in summary["cells"]:
        others = all(c["policy"][k] == BASE_POLICY[k] for k in BASE_POLICY if k != name)
        if others and c["policy"][name] in values:
            rows.append(c)
    return sorted(rows, key=lambda c: (c["gait"], c["policy"][name]))


def markdown(summary: dict, sweeps: dict | None = None) -> str:
    """The sweeps and the grid as markdown tables: captured (Wilson 95 %) and how the rest failed."""
    sweeps = SWEEPS if sweeps is None else sweeps
    lines = [f"Trials per cell: {summary['trials_per_cell']}; base policy {summary['base_policy']}"
             + ("; ORACLE ball (diagnosis)" if summary["oracle"] else ""), ""]

    def row(c, first):
        lo, hi = c["wilson95"]
        kinds = ", ".join(f"{k} {v}" for k, v in c["kinds"].items() if k != "captured")
        return (f"| {c['gait']} | {first} | {100 * c['rate']:.0f} % ({100 * lo:.0f}–{100 * hi:.0f}) | "
                f"{c['capture_true_dist_mm_mean']} | {c['capture_dist_abs_error_mm_mean']} | {kinds} |")
    for name, values in sweeps.items():
        lines += [f"#### {name}", "", f"| gait | {name} | captured (95 %) | true ball distance at capture start (mm) "
                  "| its error (mm, mean abs) | failures (ground truth) |", "|---|---|---|---|---|---|"]
        lines += [row(c, f"{c['policy'][name]:g}") for c in _sweep_rows(summary, name, values)]
        lines.append("")
    grid = [c for c in summary["cells"] if c["label"] == "grid"]
    if grid:
        lines += ["#### grid", "", "| gait | capture_dist, slowdown_factor, capture_angle | captured (95 %) | "
                  "true distance (mm) | error (mm) | failures |", "|---|---|---|---|---|---|"]
        lines += [row(c, f"{c['policy']['capture_dist_mm']:g}, {c['policy']['slowdown_factor']:g}, "
                         f"{c['policy']['capture_angle_deg']:g}")
                  for c in sorted(grid, key=lambda c: (c["gait"], _key(c["policy"])))]
    return "\n".join(lines) + "\n"


def plot(summary: dict, path: Path, sweeps: dict | None = None) -> None:
    """Capture rate against each swept parameter, one line per gait, Wilson 95 % bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweeps = SWEEPS if sweeps is None else sweeps
    fig, axes = plt.subplots(1, len(sweeps), figsize=(3.2 * len(sweeps), 3.2), sharey=True)
    axes = axes if len(sweeps) > 1 else [axes]
    for ax, (name, values) in zip(axes, sweeps.items()):
        rows = _sweep_rows(summary, name, values)
        for gait in summary["gaits"]:
            g = [c for c in rows if c["gait"] == gait]
            if not g:
                continue
            x = [c["policy"][name] for c in g]
            y = [100 * c["rate"] for c in g]
            err = [[100 * (c["rate"] - c["wilson95"][0]) for c in g], [100 * (c["wilson95"][1] - c["rate"]) for c in g]]
            ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=gait)
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("capture rate (%)")
    axes[0].legend(fontsize=7)
    fig.suptitle("acquisition: one parameter at a time from seed 000's initial policy"
                 + (" (oracle ball)" if summary["oracle"] else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
