"""Seed 001's initial policy with the chest IR as the capture sensor, on one gait: the robot's count
and ground truth's, side by side (issue 31 item 3).

    python benchmarks/chest_ir_stance/run.py GAIT [--seeds 1-9] [--trials 12] [--tag TAG]
        [--sensor chest_ir|head_tilt] [--policy seed001_initial|seed000_initial|seed001_pg|seed001_amoeba|seed001_hc]

Each seed is one ``AcquisitionTask`` run of ``trials`` trials (the shipped ``acquire`` scenario,
capture_sensor = "chest_ir", policy ``AcquisitionPolicy4.seed001_initial()``: 200 mm, 0.7, 15 deg,
110 mm), one process, cells in order (``lab.bench.landing._landing_run``, the landing bench's cell).
Cells are appended to ``benchmarks/chest_ir_stance/<GAIT>.jsonl`` as they finish (a killed run
resumes); the summary (Wilson 95 %) is printed and written to ``<GAIT>.json``.  ``--tag TAG``
names them ``TAG_<GAIT>.jsonl`` / ``.json`` instead (``before_``, ``after_``); ``--sensor`` and
``--policy`` run the control (seed 000's initial policy with the head tilt on ``l1_a``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from behaviors.acquisition_policy import AcquisitionPolicy4, AcquisitionPolicy5
from lab.bench.landing import _landing_run
from learner.stats import wilson_interval

HERE = Path(__file__).parent
#: seed 001 Table II, the best policy each method learned on the real ERS-7 (slowdown_dist mm,
#: slowdown_factor, capture_angle deg, capture_dist mm): is the seed's gain there to be found here?
SEED001_BEST = {"seed001_pg": (125.4, 1.0, 17.4, 152.4), "seed001_amoeba": (208.4, 1.0, 33.4, 161.7),
                "seed001_hc": (240.0, 1.0, 35.0, 170.0)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("gait")
    ap.add_argument("--seeds", default="1-9", help="first-last trial seeds (default 1-9)")
    ap.add_argument("--trials", type=int, default=12, help="trials per seed (seed 001: 12 per evaluation)")
    ap.add_argument("--tag", default="", help="output name prefix (before, after, ...)")
    ap.add_argument("--sensor", default="chest_ir", choices=("chest_ir", "head_tilt"))
    ap.add_argument("--policy", default="seed001_initial", choices=("seed001_initial", "seed000_initial", *SEED001_BEST))
    a = ap.parse_args(argv)
    lo, hi = (int(x) for x in a.seeds.split("-"))
    stem = f"{a.tag}_{a.gait}" if a.tag else a.gait
    if a.sensor != "chest_ir" or a.policy != "seed001_initial":
        stem += f"_{a.sensor}_{a.policy}"
    log = HERE / f"{stem}.jsonl"
    done = {}
    if log.exists():
        for line in log.read_text().splitlines():
            c = json.loads(line)
            done[c["seed"]] = c
    if a.policy in SEED001_BEST:
        policy = AcquisitionPolicy4(*SEED001_BEST[a.policy]).to_dict()
    else:
        policy = (AcquisitionPolicy4.seed001_initial() if a.policy == "seed001_initial"
                  else AcquisitionPolicy5.seed000_initial()).to_dict()
    for seed in range(lo, hi + 1):
        if seed in done:
            continue
        t0 = time.perf_counter()
        cell = _landing_run((a.policy, policy, seed, a.trials, a.sensor, a.gait))
        cell["wall_time_s"] = round(time.perf_counter() - t0, 1)
        done[seed] = cell
        with log.open("a") as f:
            f.write(json.dumps(cell) + "\n")
        print(json.dumps(cell), flush=True)
    cells = [done[s] for s in range(lo, hi + 1)]
    n = sum(c["trials"] for c in cells)
    k = sum(c["captures"] for c in cells)
    truth: dict[str, int] = {}
    robot: dict[str, int] = {}
    for c in cells:
        for o, v in c["outcomes_truth"].items():
            truth[o] = truth.get(o, 0) + v
        for o, v in c["outcomes"].items():
            robot[o] = robot.get(o, 0) + v
    # Ground truth (lab/sim/kinds/acquire.py): a robot "captured" is labelled captured (held) or
    # not_held; any other robot outcome with the ball held is held_but_missed.  So the trials truth
    # says ended with the ball held are captured + held_but_missed.
    kt = truth.get("captured", 0) + truth.get("held_but_missed", 0)
    summary = {"gait": a.gait, "policy": policy, "capture_sensor": a.sensor, "seeds": [lo, hi], "trials": n,
               "robot_captures": k, "robot_wilson95": [round(x, 3) for x in wilson_interval(k, n)],
               "truth_held": kt, "robot_captures_held": truth.get("captured", 0),
               "robot_captures_not_held": truth.get("not_held", 0), "truth_wilson95": [round(x, 3) for x in wilson_interval(kt, n)],
               "robot_outcomes": robot, "truth_outcomes": truth,
               "chest_ir_blind_checks": sum(c["chest_ir_blind_checks"] for c in cells),
               "wall_time_s": round(sum(c["wall_time_s"] for c in cells), 1),
               "robot_time_s": round(sum(c["robot_time_s"] for c in cells), 1)}
    (HERE / f"{stem}.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
