"""Measure gaits on the L1 tasks: steered speed, straight speed and the ball turning check.

    python benchmarks/l1_gaits/measure.py GAIT [GAIT ...] [--seeds 5] [--json OUT]

GAIT is a shipped gait name or a path.  Each gait: the steered gait-speed task (3 traversals a
trial, put down 45 deg off-axis) and the straight one (steer = false, 3 traversals) on the same
fresh trial seeds (1000, 1001, ...: never a learning run's), and scenarios/steer-ball.toml on
three seeds.  Prints a markdown table; mean and sample s.d. over the trials.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from lab.paths import SCENARIOS_DIR
from lab.sim.run import run_scenario
from lab.experiments.tasks import GaitSpeedTask, gait_policy
from runtime.motion import GAITS_DIR, load_gait


def _gait(name: str):
    p = Path(name)
    return load_gait(p if p.suffix else GAITS_DIR / f"{name}.toml")


def measure(name: str, seeds: int) -> dict:
    policy = gait_policy(_gait(name))
    out: dict = {"gait": name}
    for key, steer in (("steered", True), ("straight", False)):
        task = GaitSpeedTask(traversals=3, steer=steer)
        try:
            t0 = time.perf_counter()
            reports = [task.report(policy, 1000 + i) for i in range(seeds)]
            wall = time.perf_counter() - t0
        finally:
            task.close()
        scores = [sum(r["traversal_speeds_mm_s"]) / (len(r["traversal_outcomes"]) or 1) for r in reports]
        out[key] = {"mean_mm_s": statistics.mean(scores), "sd_mm_s": statistics.stdev(scores) if seeds > 1 else 0.0,
                    "scores": scores, "robot_time_s": sum(r["robot_time_s"] for r in reports), "wall_s": wall,
                    "outcomes": [o for r in reports for o in r["traversal_outcomes"]]}
        if steer:
            turned = [t["turned_s"] for r in reports for t in r["traversals_detail"] if t["turned_s"] is not None]
            out[key]["turned_s"] = statistics.mean(turned) if turned else None
    gait_path = Path(name) if Path(name).suffix else GAITS_DIR / f"{name}.toml"
    balls = [run_scenario(SCENARIOS_DIR / "steer-ball.toml", bus_url=f"local:mball{s}", seed=s, gait=gait_path)
             for s in range(1, 4)]
    out["ball"] = {"arrived_facing": sum(b["arrived_facing"] for b in balls), "runs": len(balls),
                   "reached_s": [b["reached_s"] for b in balls],
                   "heading_change_deg": [b["heading_change_deg"] for b in balls],
                   "final_bearing_deg": [b["final_bearing_deg"] for b in balls]}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("gaits", nargs="+")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    rows = [measure(g, a.seeds) for g in a.gaits]
    print("| gait | steered mm/s (mean ± s.d.) | missed / traversals | time to turn 45° → 10° (s) | straight mm/s | ball 45° off: arrived facing | reached (s) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        s, st, b = r["steered"], r["straight"], r["ball"]
        miss = sum(o != "done" for o in s["outcomes"])
        reached = ", ".join("—" if x is None else f"{x:.1f}" for x in b["reached_s"])
        turned = "—" if s["turned_s"] is None else f"{s['turned_s']:.2f}"
        print(f"| {Path(r['gait']).stem} | {s['mean_mm_s']:.1f} ± {s['sd_mm_s']:.1f} | {miss} / {len(s['outcomes'])} | "
              f"{turned} | {st['mean_mm_s']:.1f} ± {st['sd_mm_s']:.1f} | {b['arrived_facing']} / {b['runs']} | {reached} |")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
