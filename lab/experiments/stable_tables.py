"""Seed 004 Tables 1 and 2 across the four stable-gait runs, beside the speed-only fast gait.

    python -m lab.experiments.stable_tables --p1 RUN --p2 RUN --head-p1 RUN --head-p2 RUN \\
        --fast-run benchmarks/gait_compare/run --fast-label policy_gradient-1 --out DIR

Each RUN is a finished (or partial) ``experiments/stable-gait*.toml`` comparison folder; a run not
given, or without a final re-score yet, is left out of the tables.  ``--fast-run`` is the
comparison whose run ``--fast-label`` learned the speed-only baseline on the same course from the
same start (seed 004's "fast gait").  Writes ``DIR/tables.md`` (Table 1: each component's
percentage reduction, initial to final, per weighting, with and without head motion, beside the
seed's; Table 2: the speeds of the start, the stable gaits and the fast gait, by the robot's clock
and the stopwatch, beside the seed's; the learned parameters) and ``DIR/tables.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError
from ers7.files import atomic_write
import lab.experiments.tasks  # noqa: F401  (registers the robot tasks the run folders name)
from lab.experiments.compare.report import SEED004_TABLE1, reduction_pct

#: seed 004 Table 2's speeds (mm/s)
SEED004_TABLE2 = {"initial": 198.0, "stable": 259.0, "stable_head": 237.0, "fast": 340.0}
#: seed 004 Figs 6 and 7's F, start -> end, per weighting and head motion
SEED004_F = {("p1", False): (0.78, 0.83), ("p2", False): (0.72, 0.83),
             ("p1", True): (0.60, 0.74), ("p2", True): (0.57, 0.76)}
ARMS = (("p1", False), ("p2", False), ("p1", True), ("p2", True))
COMPONENTS = {"m_t": "M_t", "m_a": "M_a", "m_d": "M_d", "m_theta": "M_θ"}


def _final_run(res: Mapping[str, Any], label: str | None = None) -> dict | None:
    for m in res["methods"].values():
        for r in m["runs"]:
            if r.get("final") and (label is None or r["name"] == label):
                return r
    return None


def tables(runs: Mapping[tuple[str, bool], str | Path], fast_run: str | Path | None,
           fast_label: str = "policy_gradient-1") -> dict[str, Any]:
    """The tables' data: per (weighting, head) arm its start and final components, F and speeds."""
    from lab.experiments.compare.results import collect

    out: dict[str, Any] = {"arms": {}, "fast": None}
    for (w, head), path in runs.items():
        res = collect(path)
        if res["task"].get("name") != "stable-gait":
            raise ConfigError(f"{path}: not a stable-gait comparison (task {res['task'].get('name')!r})")
        if res["task"].get("weights") != w or bool(res["task"].get("head")) is not head:
            raise ConfigError(f"{path}: its task is weights {res['task'].get('weights')!r}, head "
                              f"{res['task'].get('head')!r}, not the {w}{' head' if head else ''} arm it was given as")
        ini, run = res.get("initial") or {}, _final_run(res)
        if "stability" not in ini or run is None:
            continue
        fin = run["final"]
        out["arms"][f"{w}{'-head' if head else ''}"] = {
            "weights": w, "head": head, "run_dir": str(path), "evaluations": run["evaluations"],
            "iterations": run["iterations"], "costs": res["costs"],
            "initial": {"F": ini["mean"], **ini["stability"]}, "final": {"F": fin["mean"], **fin["stability"]},
            "policy": fin["policy"], "initial_policy": ini["policy"],
            "reduction_pct": {c: reduction_pct(ini["stability"]["components"][c]["mean"],
                                               fin["stability"]["components"][c]["mean"]) for c in COMPONENTS}}
    if fast_run is not None:
        res = collect(fast_run)
        run = _final_run(res, fast_label)
        if run is None:
            raise ConfigError(f"{fast_run}: no finished run {fast_label!r} with a final re-score")
        out["fast"] = {"run_dir": str(fast_run), "run": fast_label, "robot_mm_s": run["final"]["mean"],
                       "stopwatch_mm_s": (run["final"].get("truth") or {}).get("mean")}
    return out


def _f(x: float | None, nd: int = 1) -> str:
    return "—" if x is None else f"{x:.{nd}f}"


def markdown(t: Mapping[str, Any], command: str = "") -> str:
    arms = t["arms"]
    lines = ["# Seed 004 Tables 1 and 2 on the simulated ERS-7", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    lines += ["## Table 1: percentage reduction in each component, initial to final", "",
              "The robot's own components, the initial policy's 10 re-scored trials against the final incumbent's "
              "(each M over its whole range: lab/sim/kinds/stable_gait.py). Negative: it grew.", "",
              "| arm | " + " | ".join(COMPONENTS.values()) + " | F, initial → final | seed 004's F |",
              "|---|" + "---|" * (len(COMPONENTS) + 2)]
    for w, head in ARMS:
        key = f"{w}{'-head' if head else ''}"
        s0, s1 = SEED004_F[(w, head)]
        a = arms.get(key)
        if a is not None:
            lines.append(f"| ours, {w}{', head motion' if head else ''} | "
                         + " | ".join(_f(a["reduction_pct"][c]) for c in COMPONENTS)
                         + f" | {a['initial']['F']:.3f} → {a['final']['F']:.3f} | {s0:.2f} → {s1:.2f} |")
        if not head:
            seed = SEED004_TABLE1[w]
            lines.append(f"| seed 004, {w} | " + " | ".join(_f(seed[c]) for c in COMPONENTS) + " | | |")
    lines += ["", "## The final incumbents' components, with and without head motion", "",
              "Seed 004 Fig 7: with head motion \"the overall effect ... is negative\". The components of each "
              "final incumbent (10 fresh trials), and the head motion it learned.", "",
              "| arm | F | " + " | ".join(COMPONENTS.values()) + " | head limits tilt / pan (deg) |",
              "|---|---|" + "---|" * (len(COMPONENTS) + 1)]
    for w, head in ARMS:
        a = arms.get(f"{w}{'-head' if head else ''}")
        if a is None:
            continue
        comps = " | ".join(f"{a['final']['components'][c]['mean']:.4f}" for c in COMPONENTS)
        limits = (f"{a['policy']['head_tilt_limit_deg']:.2f} / {a['policy']['head_pan_limit_deg']:.2f} "
                  f"(from {a['initial_policy']['head_tilt_limit_deg']:.0f} / {a['initial_policy']['head_pan_limit_deg']:.0f})"
                  if head else "—")
        lines.append(f"| {w}{', head motion' if head else ''} | {a['final']['F']:.3f} | {comps} | {limits} |")
    lines += ["", "## Table 2: speeds (mm/s)", "",
              "| gait | seed 004 | ours: robot's clock | ours: stopwatch |", "|---|---|---|---|"]
    first = next(iter(arms.values()), None)
    if first is not None:
        lines.append(f"| start: hand-tuned (ours: Fig 7's initial) | {SEED004_TABLE2['initial']:.0f} | "
                     f"{first['initial']['speed_robot_mm_s']['mean']:.0f} | "
                     f"{first['initial']['speed_stopwatch_mm_s']['mean']:.0f} |")
    for w, head in ARMS:
        a = arms.get(f"{w}{'-head' if head else ''}")
        if a is None:
            continue
        seed = SEED004_TABLE2["stable_head" if head else "stable"]
        lines.append(f"| stable{' with head motion' if head else ''}, {w} | {seed:.0f} | "
                     f"{a['final']['speed_robot_mm_s']['mean']:.0f} | {a['final']['speed_stopwatch_mm_s']['mean']:.0f} |")
    fast = t.get("fast")
    if fast is not None:
        lines.append(f"| fast (speed only; {fast['run']} of {fast['run_dir']}) | {SEED004_TABLE2['fast']:.0f} | "
                     f"{fast['robot_mm_s']:.0f} | {_f(fast['stopwatch_mm_s'], 0)} |")
    if arms:
        names = list(next(iter(arms.values()))["initial_policy"])
        lines += ["", "## The learned parameters", "",
                  "| parameter | initial | " + " | ".join(arms) + " |", "|---|---|" + "---|" * len(arms)]
        for k in names:
            lines.append(f"| {k} | {first['initial_policy'][k]:.4g} | "
                         + " | ".join(f"{a['policy'][k]:.4g}" if k in a["policy"] else "—" for a in arms.values())
                         + " |")
        lines += ["", "## Cost", "", "| arm | evaluations | trials | robot time | wall time |", "|---|---|---|---|---|"]
        for key, a in arms.items():
            c = a["costs"]
            lines.append(f"| {key} | {a['evaluations']} | {c['trials']} | {c['robot_time_s'] / 3600:.1f} h | "
                         f"{c['wall_time_s'] / 60:.1f} min |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lab.experiments.stable_tables", description=__doc__.split("\n\n")[0])
    for w, head in ARMS:
        ap.add_argument(f"--{'head-' if head else ''}{w}", metavar="RUN", help=f"the stable-gait{'-head' if head else ''}-{w} run folder")
    ap.add_argument("--fast-run", metavar="RUN", help="the comparison that learned the speed-only fast gait")
    ap.add_argument("--fast-label", default="policy_gradient-1", help="its run (default policy_gradient-1)")
    ap.add_argument("--out", required=True, metavar="DIR")
    a = ap.parse_args(argv)
    runs = {}
    for w, head in ARMS:
        v = getattr(a, f"{'head_' if head else ''}{w}")
        if v:
            if not Path(v).is_dir():
                print(f"stable_tables: {v}: no such run folder", file=sys.stderr)
                return 2
            runs[(w, head)] = v
    try:
        t = tables(runs, a.fast_run, a.fast_label)
    except ConfigError as e:
        print(f"stable_tables: {e}", file=sys.stderr)
        return 2
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m lab.experiments.stable_tables " + " ".join(argv if argv is not None else sys.argv[1:])
    atomic_write(out / "tables.md", markdown(t, command).encode())
    atomic_write(out / "tables.json", json.dumps(t, indent=1).encode())
    print(f"wrote {out / 'tables.md'}, {out / 'tables.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
