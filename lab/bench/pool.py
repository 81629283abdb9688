"""``ers7 bench pool``: how well a pool of simulated robots scales, on processes and on Ray.

The same batch of acquisition-policy evaluations (the seed 000 initial policy and its
neighbours, each a whole evaluation of ``trials`` trials) runs on one robot inline, on a pool of
``robots`` worker processes, and on a local Ray cluster of ``robots`` actors.  Every back end
must return the same scores (the trial seeds do not depend on who runs them).  The batch runs
twice (iterations 0 and 1, other trial seeds): the first pays the pool's start-up (a process
pool spawns its workers on first use; Ray's runtime starts before, in ``startup_s``), the second
is the steady state an L2 layer lives in, and gives ``wall_s`` and the parallel efficiency
T(1 robot) / (robots x T(robots)).
"""

from __future__ import annotations

import importlib.util
import time

from behaviors.acquisition_policy import SEED000_INITIAL
from ers7.errors import ConfigError
from lab.bench.machine import machine
import lab.experiments.tasks  # noqa: F401  (registers the robot tasks, among them "acquisition")
from lab.sim.progress import bar
from learner.evaluate import make_evaluator
from learner.tasks import TaskSpec

#: the seed 000 initial policy (slowdown_dist, slowdown_factor, capture_angle, capture_dist, turn_cutoff)
_BASE = SEED000_INITIAL.to_dict()


def batch(n: int) -> list[dict]:
    """``n`` policies around the seed 000 initial one: candidate k moves capture_dist by 5k mm."""
    return [{**_BASE, "capture_dist_mm": _BASE["capture_dist_mm"] + 5.0 * (k - n // 2)} for k in range(n)]


def _timed(backend: str, spec: TaskSpec, policies: list[dict], robots: int, seed: int) -> dict:
    t0 = time.perf_counter()
    with make_evaluator(backend, spec, trials=1, run_seed=seed, robots=robots) as ev, \
            bar(2 * len(policies), f"bench pool: {backend}", unit="eval") as shown:
        t1 = time.perf_counter()
        tick = lambda _ev: shown.update(1)  # noqa: E731 -- display only
        first = ev.evaluate(policies, iteration=0, on_result=tick)  # a process pool spawns its workers here
        t2 = time.perf_counter()
        steady = ev.evaluate(policies, iteration=1, on_result=tick)
        t3 = time.perf_counter()
    return {"backend": backend, "robots": robots, "startup_s": round(t1 - t0, 2),
            "first_batch_s": round(t2 - t1, 2), "wall_s": round(t3 - t2, 2),
            "scores": [e.score for e in first + steady]}


def bench_pool(evaluations: int = 8, trials: int = 3, robots: int = 2, seed: int = 0, ray: str = "auto") -> dict:
    """Run the batch on each back end; ``ray`` is ``auto`` (if installed), ``yes`` or ``no``."""
    for name, v, lo in (("evaluations", evaluations, 1), ("trials", trials, 1), ("robots", robots, 2)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ConfigError(f"bench pool {name} = {v!r}: must be an integer >= {lo}")
    if ray not in ("auto", "yes", "no"):
        raise ConfigError(f"bench pool ray = {ray!r}: valid: auto, yes, no")
    spec = TaskSpec("acquisition", {"trials": trials})
    policies = batch(evaluations)
    runs = [_timed("inline", spec, policies, 1, seed), _timed("process", spec, policies, robots, seed)]
    if ray == "yes" or (ray == "auto" and importlib.util.find_spec("ray") is not None):
        runs.append(_timed("ray", spec, policies, robots, seed))
    one = runs[0]["wall_s"]
    for r in runs:
        r["efficiency"] = round(one / (r["robots"] * r["wall_s"]), 3) if r["wall_s"] > 0 else None
        r["same_scores_as_inline"] = r["scores"] == runs[0]["scores"]
    return {"evaluations": evaluations, "trials_per_evaluation": trials, "robots": robots,
            "task": spec.name, "runs": runs, "target_efficiency": 0.8,
            "machine": machine()}
