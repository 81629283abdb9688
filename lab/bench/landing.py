"""``ers7 bench landing``: where acquisition lands -- the seeds' initial vs learned policies, whole stack."""

from __future__ import annotations

import multiprocessing as mp
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from behaviors.acquisition_policy import SEED000_INITIAL, AcquisitionPolicy4, AcquisitionPolicy5
from ers7.errors import ConfigError
from lab.bench.machine import machine
from lab.experiments.tasks import AcquisitionTask
from learner.stats import wilson_interval
from runtime.motion import FIG7_LEARNED

#: The policies ``bench_landing`` compares, per capture sensor: (label, policy), the seeds' own.
LANDING_POLICIES = {
    "head_tilt": (  # seed 000 Table 3
        ("seed000_initial", SEED000_INITIAL.to_dict()),
        ("seed000_learned_gait_a", AcquisitionPolicy5.seed000_learned_gait_a().to_dict()),
    ),
    "chest_ir": (  # seed 001 Table II
        ("seed001_initial", AcquisitionPolicy4.seed001_initial().to_dict()),
        ("seed001_best_pg", {"slowdown_dist_mm": 125.4, "slowdown_factor": 1.0, "capture_angle_deg": 17.4,
                             "capture_dist_mm": 152.4}),
    ),
}


def _landing_run(job: tuple) -> dict:
    """One (policy, seed) cell of the landing table; a top-level function so a pool can pickle it."""
    label, policy, seed, trials, sensor, gait = job
    task = AcquisitionTask(trials=trials, capture_sensor=sensor, gait=gait)
    try:
        r = task.report(policy, seed)
    finally:
        task.close()
    truth = r.get("outcomes_truth") or {}
    return {"policy": label, "seed": seed, "trials": r["trials"], "captures": r["captures"],
            "captures_truth": truth.get("captured", 0),
            "outcomes": {k: v for k, v in r["outcomes"].items() if v},
            "outcomes_truth": truth, "chest_ir_blind_checks": r.get("chest_ir_blind_checks", 0),
            "robot_time_s": r["robot_time_s"]}


def bench_landing(trials: int = 24, seeds=(1, 2, 3, 4), capture_sensor: str = "head_tilt",
                  gait: str = FIG7_LEARNED, robots: int = 2, progress: bool = True) -> dict:
    """Where acquisition lands (issue 5 item 8): the seeds' initial and learned policies, whole stack.

    Every (policy, seed) cell is ``trials`` trials of ``scenarios/acquire.toml``'s random
    open-field starts (``lab.experiments.tasks.AcquisitionTask``); cells run on ``robots`` processes and the
    result does not depend on how many.  Scores are the robot's own counts, with ground truth's
    count beside them and Wilson 95 % intervals over all seeds.
    """
    if capture_sensor not in LANDING_POLICIES:
        raise ConfigError(f"capture_sensor {capture_sensor!r} is not valid; valid: {', '.join(LANDING_POLICIES)}")
    if not (isinstance(trials, int) and trials >= 1):
        raise ConfigError(f"trials {trials!r} must be an integer >= 1")
    if not (isinstance(robots, int) and robots >= 1):
        raise ConfigError(f"robots {robots!r} must be an integer >= 1")
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ConfigError("seeds must name at least one seed")
    jobs = [(label, pol, s, trials, capture_sensor, gait)
            for label, pol in LANDING_POLICIES[capture_sensor] for s in seeds]
    wall0 = time.perf_counter()
    bar = tqdm(total=len(jobs), unit="run", desc="landing", disable=not (progress and sys.stderr.isatty()))
    cells = []
    if robots == 1:
        for job in jobs:
            cells.append(_landing_run(job))
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=robots, mp_context=mp.get_context("spawn")) as pool:
            for cell in pool.map(_landing_run, jobs):
                cells.append(cell)
                bar.update()
    bar.close()
    policies = {}
    for label, pol in LANDING_POLICIES[capture_sensor]:
        mine = [c for c in cells if c["policy"] == label]
        n = sum(c["trials"] for c in mine)
        k = sum(c["captures"] for c in mine)
        kt = sum(c["captures_truth"] for c in mine)
        lo, hi = wilson_interval(k, n)
        policies[label] = {"policy": pol, "trials": n, "captures": k, "rate": round(k / n, 3),
                           "wilson95": [round(lo, 3), round(hi, 3)], "captures_truth": kt,
                           "per_seed": [c["captures"] for c in mine]}
    warnings = []
    blind = sum(c["chest_ir_blind_checks"] for c in cells)
    if blind:
        warnings.append(f"{blind} chest-IR capture checks in {sum(c['trials'] for c in cells)} trials were made "
                        "from a stance whose floor lies nearer than chest_ir_capture_mm along the sensor's "
                        "ray: the robot's counts are no evidence there (docs/behaviors.md)")
    return {"gait": gait, "capture_sensor": capture_sensor, "trials_per_seed": trials, "seeds": list(seeds),
            "policies": policies, "cells": cells, "warnings": warnings,
            "expected": ("initial roughly 15-45 %; the learned policy clearly better (seed 000 Table 3, "
                         "issue 5 item 8)") if capture_sensor == "head_tilt" else
                        "initial about 36 %, PG best about 64 % (seed 001)",
            "wall_time_s": round(time.perf_counter() - wall0, 1), "machine": machine()}
