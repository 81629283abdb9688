"""What a layered run has measured, read from its folder (runs nothing): per gait its h1, L2 run,
Fig 4 curve, the initial and the best learned policy's evaluations with Welch's t-test, and the
transfer (seed 000 Tables 3 and 4, Fig 4).

**Best learned policy** (``best = "curve"``): on a gait with a Fig 4 curve, the base policy of the
iteration ≥ 1 with the highest curve rate (the earliest of equals); elsewhere, and with
``best = "final"``, the final base policy π (seed 000's h2, "the final learned acquisition policy").
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError
from lab.experiments.layered.schema import (GROUP_CURVE, GROUP_INITIAL, GROUP_LEARNED, GROUP_TRANSFER, derived_seed,
                                            open_run)
from lab.experiments.layered.stages import Stages
from learner.evaluate import Evaluation
from learner.folder import RunFolder
from learner.records import read_evaluations
from learner.stats import mean_ci, welch_t_test, wilson_interval
from learner.tasks import trial_seed

__all__ = ["collect_results", "base_policies", "pick_best", "rate"]


def base_policies(l2_dir: Path) -> list[dict[str, float]]:
    """π₀ … π_n of a finished (or partial) L2 run: candidate 0 of each told iteration (the base,
    with ``include_base``) and the run's incumbent after the last."""
    folder = RunFolder.open(l2_dir)
    policy, _ = folder.policy("incumbent")
    told = folder.iterations
    base = {ev.iteration: dict(ev.policy) for ev in folder.evaluations if ev.candidate == 0 and ev.iteration < told}
    if sorted(base) != list(range(told)):
        raise ConfigError(f"{l2_dir}: base policies of iterations {sorted(set(range(told)) - set(base))} missing")
    return [base[i] for i in range(told)] + [dict(policy)]


def rate(evs: list[Evaluation]) -> float:
    return float(sum(e.score for e in evs) / len(evs))


def pick_best(pis: list[dict[str, float]], rates: list[float], rule: str) -> tuple[int, dict[str, float]]:
    """(iteration, policy) of the best learned policy: the highest curve rate among iterations ≥ 1
    (the earliest of equals) when ``rule`` is "curve" and there is a curve, else the final π."""
    if rule == "curve" and len(rates) == len(pis) and len(pis) > 1:
        i = max(range(1, len(pis)), key=lambda k: (rates[k], -k))
        return i, pis[i]
    return len(pis) - 1, pis[-1]


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _summary(evs_by_repeat: list[list[Evaluation]], chunk: int) -> dict[str, Any]:
    """Rates of one policy's repeated evaluations: per repeat, pooled, Wilson and t intervals."""
    rates = [rate(evs) for evs in evs_by_repeat]
    caps = sum(round(e.score * chunk) for evs in evs_by_repeat for e in evs)
    n = sum(len(evs) * chunk for evs in evs_by_repeat)
    m, lo, hi = mean_ci(rates) if rates else (math.nan, math.nan, math.nan)
    return {"rates": rates, "captures": caps, "trials": n, "rate": caps / n if n else None,
            "wilson95": list(wilson_interval(caps, n)) if n else None,
            "mean_ci95": [_finite(lo), _finite(hi)] if rates else None}


def _ttest(a: list[float], b: list[float]) -> dict[str, Any] | None:
    if len(a) < 2 or len(b) < 2:
        return None
    with warnings.catch_warnings():  # identical samples: no variance, p undefined (None below)
        warnings.simplefilter("ignore", RuntimeWarning)
        r = welch_t_test(a, b)
    return {"test": "Welch two-sample t-test, two-sided", "statistic": _finite(r.statistic),
            "p_value": _finite(r.p_value), "df": _finite(r.df), "mean_difference": _finite(r.mean_difference),
            "n_a": len(a), "n_b": len(b)}


def collect_results(run_dir: str | Path) -> dict[str, Any]:
    """Everything the layered run in ``run_dir`` has measured so far, read from its folder (runs
    nothing): per gait its h1, L2 run, Fig 4 curve, initial and learned evaluations and t-test,
    and the transfer; a part not yet run is None. Raises :class:`ConfigError` for a folder that
    holds no layered run."""
    run_dir = Path(run_dir)
    exp = open_run(run_dir)
    stages = Stages(run_dir).done
    ev = exp.evaluation
    n = ev.chunks

    def groups(gait: str) -> dict[int, dict[int, Evaluation]]:
        path = run_dir / "eval" / gait / "evaluations.jsonl"
        out: dict[int, dict[int, Evaluation]] = {}
        if path.exists():
            seed = derived_seed(exp.seed, "eval", gait)
            for e in read_evaluations(path):
                if e.trial_seeds == (trial_seed(seed, e.iteration, e.candidate, 0),) and e.candidate < n:
                    out.setdefault(e.iteration, {}).setdefault(e.candidate, e)
        return out

    def complete(gs: dict[int, dict[int, Evaluation]], gid: int, policy: Mapping[str, float] | None):
        cells = gs.get(gid, {})
        if len(cells) < n or (policy is not None and any(dict(c.policy) != dict(policy) for c in cells.values())):
            return None
        return [cells[c] for c in range(n)]

    def repeated(gs, base: int, policy) -> dict[str, Any] | None:
        reps = [complete(gs, base + r, policy) for r in range(ev.repeats)]
        done = [r for r in reps if r is not None]
        if not done:
            return None
        out = _summary(done, ev.chunk_trials)
        out["policy"] = dict(policy) if policy is not None else dict(done[0][0].policy)
        out["repeats_done"] = len(done)
        return out

    initial = exp.initial_policy()
    result: dict[str, Any] = {"format": "ers7.layered.results", "run_dir": str(run_dir), "name": exp.name,
                              "experiment_id": exp.experiment_id(), "seed": exp.seed,
                              "evaluation": {"trials": ev.trials, "chunk_trials": ev.chunk_trials,
                                             "repeats": ev.repeats, "best": ev.best,
                                             "transfer_from": ev.transfer_from},
                              "layers": {k: dict(getattr(exp, k.lower()).text) for k in ("L1", "L2")},
                              "initial_policy": initial, "gaits": {}, "transfer": None,
                              "finished": "evaluation" in stages}
    best: dict[str, dict[str, float]] = {}
    for g in exp.gaits:
        l1 = stages.get(f"l1/{g.key}")
        l2 = stages.get(f"l2/{g.key}")
        gr: dict[str, Any] = {"h1": g.from_gait or (l1 or {}).get("gait_file"),
                              "h1_source": "shipped gait" if g.from_gait else "L1 run",
                              "l1": l1, "l2": l2, "curve": None, "best": None, "initial": None, "learned": None,
                              "t_test": None}
        result["gaits"][g.key] = gr
        if l2 is None:
            continue
        pis = base_policies(run_dir / "l2" / g.key)
        gr["l2"] = {**l2, "final_policy": pis[-1]}
        gs = groups(g.key)
        rates: list[float] = []
        if g.key in ev.curve_gaits:
            curve = []
            for i, pi in enumerate(pis):
                cells = complete(gs, GROUP_CURVE + i, pi)
                if cells is None:
                    break
                s = _summary([cells], ev.chunk_trials)
                curve.append({"iteration": i, "policy": pi, "captures": s["captures"], "trials": s["trials"],
                              "rate": s["rate"], "wilson95": s["wilson95"]})
                rates.append(s["rate"])
            gr["curve"] = curve
            if len(curve) < len(pis):
                continue  # the best is not known until the curve is whole
        i, pol = pick_best(pis, rates, ev.best)
        best[g.key] = pol
        gr["best"] = {"iteration": i, "policy": pol, "rule": ev.best if rates else "final"}
        gr["initial"] = repeated(gs, GROUP_INITIAL, initial)
        gr["learned"] = repeated(gs, GROUP_LEARNED, pol)
        if gr["initial"] and gr["learned"]:
            gr["t_test"] = _ttest(gr["learned"]["rates"], gr["initial"]["rates"])
    if ev.transfer_from and ev.transfer_from in best:
        tr: dict[str, Any] = {"from": ev.transfer_from, "policy": best[ev.transfer_from], "to": {}}
        for key in ev.transfer_to:
            s = repeated(groups(key), GROUP_TRANSFER, best[ev.transfer_from])
            native = result["gaits"][key]["learned"]
            tr["to"][key] = {"transferred": s, "native": native,
                             "t_test": _ttest(s["rates"], native["rates"]) if s and native else None}
        result["transfer"] = tr
    return result
