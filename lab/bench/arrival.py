"""How the robot arrives at the ball: lateral offset and heading error when it decides to capture.

Issue 28 item 3.  For each gait it runs the seed's initial acquisition policy
(``SEED000_INITIAL``, head-tilt sensor) through the whole stack and, at every capture start (the
buffer the behaviour enters ``acquire/capture``,
:class:`lab.bench.acquisition_trace.CaptureObserver`), reads from ground truth:

* ``lateral_mm`` -- the ball's centre left (+) of the robot's midline, in its horizontal frame;
* ``heading_error_deg`` -- the angle between the robot's heading and the line from its body
  centre to the ball's centre (+: the ball lies to the left), ``atan2(lateral, forward)``;
* ``gap_mm`` -- the ball's surface ahead of the chest face, and the robot's forward speed.

Per gait: percentiles (5, 25, 50, 75, 95) of each, of |lateral| and |heading error|, and the share
of arrivals with |lateral| beyond the pocket's half width.  ``histogram_png`` draws the two
distributions per gait.  The truth is read on the lab side only; the robot never sees it.

``python -m lab.bench.arrival --trials 12 --seeds 1,2,3,4 --out benchmarks/arrival/before.json``
writes the JSON, a markdown table (``.md``) and the histogram (``.png``) side by side.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from behaviors.acquisition_policy import SEED000_INITIAL
from ers7.errors import ConfigError
from fieldsim.ers7_shape import POCKET_HALF_WIDTH_MM
from runtime.motion import FIG7_INITIAL, L1_GAITS

from .acquisition_trace import trace_acquisition
from .outputs import write_result

GAITS = L1_GAITS + (FIG7_INITIAL,)
PERCENTILES = (5, 25, 50, 75, 95)


def _cell(job: tuple) -> list[dict]:
    """One (gait, seed) cell: its capture starts (a top-level function, for the pool)."""
    gait, trials, seed = job
    out = []
    for t in trace_acquisition(SEED000_INITIAL.to_dict(), gait=gait, trials=trials, seed=seed):
        c = t["capture"]
        if c is None:
            continue
        out.append({"seed": seed, "trial": t["trial"], "outcome": t["outcome"], "truth": t["truth"],
                    "lateral_mm": c["true_lateral_mm"], "heading_error_deg": c["true_bearing_deg"],
                    "gap_mm": c["true_gap_mm"], "true_dist_from_neck_mm": c["true_dist_mm"],
                    "robot_speed_mm_s": c["robot_speed_mm_s"]})
    return out


def _percentiles(vals) -> dict:
    a = np.asarray([v for v in vals if v is not None and math.isfinite(v)], float)
    if not len(a):
        return {}
    return {f"p{p}": round(float(np.percentile(a, p)), 1) for p in PERCENTILES}


def arrival(gaits=GAITS, *, trials: int = 12, seeds=(1, 2, 3, 4), robots: int = 2) -> dict:
    """The arrival distributions per gait (module doc).  Raises ``ConfigError`` for a bad count."""
    if not (isinstance(trials, int) and trials >= 1):
        raise ConfigError(f"arrival trials {trials!r} must be an integer >= 1")
    if not (isinstance(robots, int) and robots >= 1):
        raise ConfigError(f"arrival robots {robots!r} must be an integer >= 1")
    jobs = [(g, trials, int(s)) for g in gaits for s in seeds]
    if robots == 1:
        cells = [_cell(j) for j in jobs]
    else:
        with ProcessPoolExecutor(max_workers=robots, mp_context=mp.get_context("spawn")) as pool:
            cells = list(pool.map(_cell, jobs))
    per = {}
    for (g, _, _), recs in zip(jobs, cells):
        per.setdefault(g, []).extend(recs)
    summary = {}
    for g, recs in per.items():
        lat = [r["lateral_mm"] for r in recs]
        hd = [r["heading_error_deg"] for r in recs]
        summary[g] = {
            "captures_started": len(recs),
            "lateral_mm": _percentiles(lat), "abs_lateral_mm": _percentiles([abs(v) for v in lat]),
            "heading_error_deg": _percentiles(hd), "abs_heading_error_deg": _percentiles([abs(v) for v in hd]),
            "gap_mm": _percentiles([r["gap_mm"] for r in recs]),
            "outside_pocket_share": (round(sum(abs(v) > POCKET_HALF_WIDTH_MM for v in lat) / len(lat), 3)
                                     if lat else None),
        }
    return {"policy": "SEED000_INITIAL", "trials_per_seed": trials, "seeds": [int(s) for s in seeds],
            "pocket_half_width_mm": POCKET_HALF_WIDTH_MM, "summary": summary, "records": per}


def markdown(result: dict) -> str:
    """Percentile table per gait."""
    lines = [f"Arrival at capture start, {result['policy']}, {result['trials_per_seed']} trials x seeds "
             f"{result['seeds']} (truth; lateral + = ball left of the midline):", "",
             "| gait | n | lateral mm p5/p25/p50/p75/p95 | abs lateral p50/p95 | heading error deg p5/p50/p95 "
             "| abs heading p50/p95 | outside +-%g mm |" % result["pocket_half_width_mm"],
             "|---|---|---|---|---|---|---|"]
    for g, s in result["summary"].items():
        if not s["lateral_mm"]:
            lines.append(f"| {g} | 0 | | | | | |")
            continue
        la, al, hd, ah = s["lateral_mm"], s["abs_lateral_mm"], s["heading_error_deg"], s["abs_heading_error_deg"]
        lines.append(f"| {g} | {s['captures_started']} | {'/'.join(str(la[f'p{p}']) for p in PERCENTILES)} | "
                     f"{al['p50']}/{al['p95']} | {hd['p5']}/{hd['p50']}/{hd['p95']} | {ah['p50']}/{ah['p95']} | "
                     f"{s['outside_pocket_share']:.0%} |")
    return "\n".join(lines)


def histogram_png(result: dict, path: str | Path) -> Path:
    """Histograms of lateral offset and heading error per gait (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gaits = list(result["records"])
    fig, axes = plt.subplots(2, 1, figsize=(7, 6))
    for key, ax, unit, edges in (("lateral_mm", axes[0], "lateral offset at capture start (mm, + left)",
                                  np.arange(-60, 61, 5)),
                                 ("heading_error_deg", axes[1], "heading error at capture start (deg, + left)",
                                  np.arange(-20, 21, 2))):
        for g in gaits:
            vals = [r[key] for r in result["records"][g]]
            if vals:
                ax.hist(np.clip(vals, edges[0], edges[-1]), bins=edges, histtype="step", lw=1.5,
                        label=f"{g} (n={len(vals)})")
        ax.set_xlabel(unit)
        ax.set_ylabel("captures started")
        if key == "lateral_mm":
            for x in (-result["pocket_half_width_mm"], result["pocket_half_width_mm"]):
                ax.axvline(x, color="k", ls=":", lw=1)
        ax.legend(fontsize=7)
    fig.suptitle(f"Arrival, {result['policy']} ({result['trials_per_seed']} trials x {len(result['seeds'])} seeds)",
                 fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lab.bench.arrival", description=__doc__.split("\n")[0])
    ap.add_argument("--gaits", default=",".join(GAITS))
    ap.add_argument("--trials", type=int, default=12, help="trials per seed")
    ap.add_argument("--seeds", default="1,2,3,4")
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--out", default="", help="write the JSON here, and .md and .png beside it")
    a = ap.parse_args(argv)
    r = arrival(a.gaits.split(","), trials=a.trials, seeds=[int(s) for s in a.seeds.split(",")], robots=a.robots)
    table = markdown(r)
    print(table)
    if a.out:
        write_result(a.out, r, table, histogram_png)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
