"""What a comparison run has measured, read from its folder (runs nothing, works on a partial run).

Per method and run: the learning curve of its training evaluations (blocks of one batch: mean,
95 % band, best so far), the search volume (the convex hull of every policy evaluated so far, in
ε units: seed 003 Fig 10), and its re-scored incumbents (each checkpoint's cells: mean with its
t-based 95 % interval, and for a rate task the captures with a Wilson interval).  Per method: the
final incumbents of all its runs pooled.  Beside the robot's own score, ground truth where the
task records one: the experimenter's stopwatch (``gait-trial``) or the world's capture count
(``acquisition``).  Then the methods ranked by their pooled final score, with Welch's t-test
between each pair.

**Departure, said once:** seed 003 Fig 9 plots "the best policy found at each instant" (the
highest noisy score so far, biased upwards by the noise); we give that curve too, but rank the
methods on their final incumbents scored again on fresh trials.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ers7.errors import ConfigError
from lab.experiments.compare.schema import GROUP_INITIAL, Method, open_comparison
from lab.experiments.layered.stages import Stages
from learner.evaluate import Evaluation
from learner.folder import RunFolder
from learner.records import read_evaluations
from learner.report import curve_blocks
from learner.run import replay_incumbents
from learner.stats import mean_ci, welch_t_test, wilson_interval
from learner.tasks import task_unit
from learner.volume import hull_volume

__all__ = ["collect", "checkpoints", "run_name", "trial_rows", "score_summary", "VOLUME_AT"]

#: evaluation counts at which the search volume is measured (seed 003 Fig 10's axis), and the end
VOLUME_AT = (15, 30, 60, 100, 150, 200, 250, 300, 350)
_VOLUME_DIRECTIONS = 200  # LPs of the radial hull estimator per point (learner.volume)


def run_name(method: Method | str, run: int) -> str:
    return f"{method.label if isinstance(method, Method) else method}-{run}"


def checkpoints(folder: RunFolder, every_evaluations: int) -> list[int]:
    """The iterations (counted done: 1 … n) whose incumbent is re-scored: the first at or past each
    multiple of ``every_evaluations`` evaluations (none when 0), and the last."""
    ck = folder.checkpoint
    n = 0 if ck is None else ck.iteration
    if n == 0:
        return []
    spent, its = 0, []
    mark = every_evaluations
    for i in range(n):
        spent += len((ck.told or {}).get(i, ()))
        if every_evaluations and spent >= mark:
            its.append(i + 1)
            while mark <= spent:
                mark += every_evaluations
    return sorted(set(its) | {n})


def _finite(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def trial_rows(path: Path) -> dict[int, dict[str, Any]]:
    """A ``trials.jsonl`` by trial seed (a trial re-run after a crash counts once; a line cut by
    a crash is skipped)."""
    rows: dict[int, dict[str, Any]] = {}
    if not path.exists():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            r = json.loads(line)
            rows[int(r["seed"])] = r
        except (ValueError, KeyError, TypeError):
            continue
    return rows


def _truth_score(row: Mapping[str, Any] | None, traversals: int) -> float | None:
    """Ground truth's value of one trial, in the score's unit, or None when the task keeps none."""
    if row is None:
        return None
    if row.get("objective_truth") is not None:  # seed 004's F with the stopwatch's time
        return float(row["objective_truth"])
    if row.get("captures_truth") is not None:
        return float(row["captures_truth"]) / float(row["trials"])
    if "truth_speeds_mm_s" in row:
        # the robot's rule: a traversal it did not time counts 0 mm/s
        return float(sum(v for v in row["truth_speeds_mm_s"][:traversals] if v is not None)) / traversals
    return None


def score_summary(evs: Sequence[Evaluation], rows: Mapping[int, Mapping[str, Any]], traversals: int) -> dict:
    """One policy's cells: the robot's score (mean, t-based 95 % interval over cells), ground
    truth's beside it, and for a rate task the captures and trials with Wilson intervals."""
    scores = [e.score for e in evs]
    out: dict[str, Any] = {"n": len(scores)}
    if not scores:
        return out
    m, lo, hi = mean_ci(scores)
    out.update(mean=m, low=_finite(lo), high=_finite(hi), scores=scores)
    trows = [rows.get(int(s)) for e in evs for s in e.trial_seeds]
    truth = [_truth_score(r, traversals) for r in trows]
    if truth and all(t is not None for t in truth):
        tm, tlo, thi = mean_ci(truth)
        out["truth"] = {"mean": tm, "low": _finite(tlo), "high": _finite(thi)}
    if trows and all(r is not None and "captures" in r for r in trows):
        n = sum(int(r["trials"]) for r in trows)
        k = sum(int(r["captures"]) for r in trows)
        out["count"] = {"captures": k, "trials": n, "rate": k / n, "wilson95": list(wilson_interval(k, n))}
        if all(r.get("captures_truth") is not None for r in trows):
            kt = sum(int(r["captures_truth"]) for r in trows)
            out["count_truth"] = {"captures": kt, "trials": n, "rate": kt / n, "wilson95": list(wilson_interval(kt, n))}
    if trows and all(r is not None and r.get("components") for r in trows):
        out["stability"] = stability_summary(trows, traversals)
    rt = [float(r.get("robot_time_s") or 0.0) for r in trows if r is not None]
    out["robot_time_s"] = sum(rt)
    return out


#: seed 004's four components, in the order of its Eq. 1 and Table 1
COMPONENTS = ("m_t", "m_a", "m_d", "m_theta")


def stability_summary(trows: Sequence[Mapping[str, Any]], traversals: int) -> dict[str, Any]:
    """A stable-gait policy's trials: each of seed 004's four components (the robot's, and with
    the stopwatch's time) with its t 95 % interval over trials, and the speeds by the robot's
    clock and the stopwatch (a traversal not timed counts 0 mm/s, as the gait trial's score)."""
    out: dict[str, Any] = {}
    for key in ("components", "components_truth"):
        out[key] = {}
        for c in COMPONENTS:
            m, lo, hi = mean_ci([float(r[key][c]) for r in trows])
            out[key][c] = {"mean": m, "low": _finite(lo), "high": _finite(hi)}
    for key, name in (("robot_speeds_mm_s", "speed_robot_mm_s"), ("stopwatch_speeds_mm_s", "speed_stopwatch_mm_s")):
        per = [float(sum(v for v in (r.get(key) or [])[:traversals] if v is not None and np.isfinite(v))) / traversals
               for r in trows]
        m, lo, hi = mean_ci(per)
        out[name] = {"mean": m, "low": _finite(lo), "high": _finite(hi)}
    return out


def training_components(folder: RunFolder, rows: Mapping[int, Mapping[str, Any]]) -> dict[str, list[float]] | None:
    """Per iteration of a stable-gait run's training: the mean of each component over the
    iteration's trials (seed 004 Figs 6 and 7's subcomponents), or None for another task."""
    by_it: dict[int, list[Mapping[str, Any]]] = {}
    for e in folder.evaluations:
        for sd in e.trial_seeds:
            r = rows.get(int(sd))
            if r is None or not r.get("components"):
                return None
            by_it.setdefault(e.iteration, []).append(r)
    if not by_it:
        return None
    its = sorted(by_it)
    out: dict[str, list[float]] = {"iteration": [float(i) for i in its]}
    for c in COMPONENTS:
        out[c] = [float(np.mean([r["components"][c] for r in by_it[i]])) for i in its]
    out["objective"] = [float(np.mean([r["score"] for r in by_it[i]])) for i in its]
    return out


def _volume(folder: RunFolder, seed: int) -> list[dict[str, float]]:
    """Seed 003 Fig 10: hull volume (ε units) of the policies evaluated so far, at VOLUME_AT."""
    evs = sorted(folder.evaluations, key=lambda e: (e.iteration, e.candidate))
    if not evs:
        return []
    space = folder.space
    pts = np.array([space.to_vector(e.policy) for e in evs])
    out = []
    rng = np.random.default_rng(seed)
    for n in [k for k in VOLUME_AT if k <= len(pts)] + ([len(pts)] if len(pts) not in VOLUME_AT else []):
        est = hull_volume(pts[:n], space.epsilon, rng=rng, directions=_VOLUME_DIRECTIONS)
        out.append({"evaluations": n, "volume": est.volume, "se": est.stderr, "method": est.method})
    return out


def _welch(a: Sequence[float], b: Sequence[float]) -> dict[str, Any] | None:
    if len(a) < 2 or len(b) < 2:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = welch_t_test(a, b)
    return {"statistic": _finite(r.statistic), "p_value": _finite(r.p_value), "df": _finite(r.df),
            "mean_difference": _finite(r.mean_difference)}


def collect(run_dir: str | Path) -> dict[str, Any]:
    """Everything :mod:`lab.experiments.compare.report` writes, as JSON-ready data (module docstring)."""
    run_dir = Path(run_dir)
    comp = open_comparison(run_dir)
    stages = Stages(run_dir)
    spec = comp.eval_task("")
    traversals = int(spec.params.get("traversals", 3))
    unit = task_unit(str(comp.task["name"]))
    out: dict[str, Any] = {"name": comp.name, "description": comp.description, "task": dict(comp.task),
                           "unit": unit, "runs_per_method": comp.runs, "budget_evaluations": comp.budget_evaluations,
                           "cells": comp.evaluation.cells, "eval_task": dict(comp.evaluation.task),
                           "seed_paper": dict(comp.seed_paper), "initial": None, "methods": {}}
    robot_s = 0.0
    trials = 0
    init_dir = run_dir / "eval" / "initial"
    if (init_dir / "evaluations.jsonl").exists():
        rows = trial_rows(init_dir / "trials.jsonl")
        evs = sorted((e for e in read_evaluations(init_dir / "evaluations.jsonl") if e.iteration == GROUP_INITIAL),
                     key=lambda e: e.candidate)
        out["initial"] = {"policy": comp.initial_policy(), **score_summary(evs, rows, traversals)}
        robot_s += sum(float(r.get("robot_time_s") or 0.0) for r in rows.values())
        trials += len(rows)
    for m in comp.methods:
        runs, finals = [], []
        for k in range(comp.runs):
            name = run_name(m, k)
            sub = run_dir / "runs" / name
            if not (sub / "config.json").exists():
                continue
            try:
                folder = RunFolder.open(sub)
            except ConfigError:
                continue
            blocks = curve_blocks(folder.evaluations)
            train_rows = trial_rows(sub / "trials.jsonl")
            robot_s += sum(float(r.get("robot_time_s") or 0.0) for r in train_rows.values())
            trials += len(train_rows)
            out.setdefault("epsilon", folder.space.to_dict(folder.space.epsilon))
            run: dict[str, Any] = {
                "name": name, "evaluations": len(folder.evaluations), "iterations": folder.iterations,
                "finished": f"runs/{name}" in stages.done,
                "training": {k2: [float(x) for x in v] for k2, v in blocks.items()},
                "training_components": training_components(folder, train_rows),
                "volume": _volume(folder, comp.seed + k), "checkpoints": []}
            evdir = run_dir / "eval" / name
            if (evdir / "evaluations.jsonl").exists() and run["finished"]:
                rows = trial_rows(evdir / "trials.jsonl")
                robot_s += sum(float(r.get("robot_time_s") or 0.0) for r in rows.values())
                trials += len(rows)
                evs = read_evaluations(evdir / "evaluations.jsonl")
                spent = np.cumsum([len((folder.checkpoint.told or {}).get(i, ())) for i in range(folder.iterations)])
                pis = replay_incumbents(sub)
                for i in checkpoints(folder, comp.evaluation.every_evaluations):
                    cell = sorted((e for e in evs if e.iteration == i), key=lambda e: e.candidate)  # file order is
                    # finishing order, which a pool of robots does not fix
                    if len(cell) < comp.evaluation.cells:
                        continue
                    run["checkpoints"].append({"iteration": i, "evaluations": int(spent[i - 1]), "policy": pis[i],
                                               **score_summary(cell, rows, traversals)})
                if run["checkpoints"] and run["checkpoints"][-1]["iteration"] == folder.iterations:
                    run["final"] = run["checkpoints"][-1]
                    finals.append(run["final"])
            runs.append(run)
        pooled_scores = [s for f in finals for s in f["scores"]]
        final = None
        if pooled_scores:
            fm, flo, fhi = mean_ci(pooled_scores)
            final = {"mean": fm, "low": _finite(flo), "high": _finite(fhi), "n": len(pooled_scores),
                     "scores": pooled_scores, "runs": len(finals)}
            if all("truth" in f for f in finals):
                final["truth_mean"] = float(np.mean([f["truth"]["mean"] for f in finals]))
            if all("count" in f for f in finals):
                k_, n_ = sum(f["count"]["captures"] for f in finals), sum(f["count"]["trials"] for f in finals)
                final["count"] = {"captures": k_, "trials": n_, "rate": k_ / n_, "wilson95": list(wilson_interval(k_, n_))}
            if all("count_truth" in f for f in finals):
                k_ = sum(f["count_truth"]["captures"] for f in finals)
                n_ = sum(f["count_truth"]["trials"] for f in finals)
                final["count_truth"] = {"captures": k_, "trials": n_, "rate": k_ / n_,
                                        "wilson95": list(wilson_interval(k_, n_))}
        out["methods"][m.label] = {"optimiser": dict(m.optimiser), "runs": runs, "final": final}
    ranked = sorted((lab for lab, v in out["methods"].items() if v["final"]),
                    key=lambda lab: -out["methods"][lab]["final"]["mean"])
    out["ranking"] = ranked
    out["pairwise"] = [{"a": a, "b": b, **(_welch(out["methods"][a]["final"]["scores"],
                                                  out["methods"][b]["final"]["scores"]) or {})}
                       for i, a in enumerate(ranked) for b in ranked[i + 1:]]
    out["costs"] = {"trials": trials, "robot_time_s": robot_s,
                    "wall_time_s": sum(float(v.get("wall_s_sessions", 0.0)) for v in stages.done.values()),
                    "evaluations": sum(r["evaluations"] for v in out["methods"].values() for r in v["runs"]),
                    "eval_cells": sum(int(v.get("cells", 0)) for k, v in stages.done.items() if k.startswith("eval/"))}
    return out
