"""A comparison's report: ``report/summary.md`` (tables beside the seed's figures), ``curves.png``
(seed 002 Fig 6 / seed 003 Fig 9 style), ``volume.png`` (seed 003 Fig 10) and ``results.json``;
for a stable-gait run also seed 004's components and Table 1 in the summary and ``stability.png``
(its Figs 6 and 7).

Written by ``ers7 learn COMPARISON`` at its end and by ``ers7 report RUN_DIR`` at any time (a
partial run reports what it has).  Plots use :func:`learner.report.new_figure` (Agg, no pyplot).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ers7.files import atomic_write
from learner.report import new_figure

__all__ = ["write_report"]


def _num(x: float | None, nd: int = 1) -> str:
    return "—" if x is None else f"{x:.{nd}f}"


def _ci(s: Mapping[str, Any] | None, nd: int = 1) -> str:
    if not s or "mean" not in s:
        return "—"
    band = f" ({_num(s.get('low'), nd)} … {_num(s.get('high'), nd)})" if s.get("low") is not None else ""
    return f"{s['mean']:.{nd}f}{band}"


def _count(c: Mapping[str, Any] | None) -> str:
    if not c:
        return "—"
    lo, hi = c["wilson95"]
    return f"{c['captures']}/{c['trials']} = {c['rate']:.0%} ({lo:.0%} … {hi:.0%})"


def _hms(s: float) -> str:
    h, rem = divmod(int(round(s)), 3600)
    return f"{h} h {rem // 60:02d} min" if h else f"{rem // 60} min {rem % 60:02d} s"


def write_curves(path: Path, res: Mapping[str, Any]) -> Path:
    """Per method: the training evaluations' block means averaged over runs (line; band = the
    runs' spread when there are ≥ 2) and every re-scored incumbent with its 95 % interval (markers);
    the initial policy's score as a dashed line."""
    fig = new_figure(7.5, 4.5)
    ax = fig.add_subplot(1, 1, 1)
    colours = {}
    for label, m in res["methods"].items():
        runs = [r for r in m["runs"] if r["training"]["x"]]
        if not runs:
            continue
        n = min(len(r["training"]["x"]) for r in runs)
        x = np.array(runs[0]["training"]["x"][:n])
        means = np.array([r["training"]["mean"][:n] for r in runs])
        line, = ax.plot(x, means.mean(axis=0), lw=1.2, color=f"C{list(res['methods']).index(label)}",
                        label=f"{label}: training block mean ({len(runs)} run(s))")
        colours[label] = line.get_color()
        if len(runs) > 1:
            ax.fill_between(x, means.min(axis=0), means.max(axis=0), color=line.get_color(), alpha=0.12, lw=0)
        for r in m["runs"]:
            cks = r["checkpoints"]
            if not cks:
                continue
            xs = np.array([c["evaluations"] for c in cks], dtype=float)
            ys = np.array([c["mean"] for c in cks])
            lo = np.array([c["low"] if c.get("low") is not None else c["mean"] for c in cks])
            hi = np.array([c["high"] if c.get("high") is not None else c["mean"] for c in cks])
            ax.errorbar(xs, ys, yerr=[ys - lo, hi - ys], fmt="o", ms=4, capsize=3, color=line.get_color())
    ini = res.get("initial")
    if ini and "mean" in ini:
        ax.axhline(ini["mean"], ls="--", color="0.4", lw=1, label=f"initial policy, re-scored ({ini['mean']:.3g})")
    ax.set_xlabel("policy evaluations")
    ax.set_ylabel(res["unit"])
    ax.set_title(f"{res['name']}: training (lines), incumbents re-scored (95 % CI)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    return path


def write_volume(path: Path, res: Mapping[str, Any]) -> Path:
    """Seed 003 Fig 10: the hull volume of the policies evaluated so far (ε units, log scale)."""
    fig = new_figure(7.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for j, (label, m) in enumerate(res["methods"].items()):
        for k, r in enumerate(m["runs"]):
            pts = [(v["evaluations"], v["volume"]) for v in r["volume"] if v["volume"] > 0]
            if pts:
                xs, ys = zip(*pts)
                ax.plot(xs, ys, marker=".", color=f"C{j}", ls=("-", "--", ":", "-.")[k % 4], label=f"{label} run {k}")
    ax.set_yscale("log")
    ax.set_xlabel("policy evaluations")
    ax.set_ylabel("convex-hull volume of the policies evaluated (ε units)")
    ax.set_title(f"{res['name']}: search volume (seed 003 Fig 10)")
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    else:  # fewer policies than a 12-D hull needs (d + 1 affinely independent)
        ax.text(0.5, 0.5, "no full-dimensional hull yet", transform=ax.transAxes, ha="center")
    fig.tight_layout()
    fig.savefig(path)
    return path


def summary_text(res: Mapping[str, Any], run_dir: Path) -> str:
    unit, rate = res["unit"], "rate" in res["unit"]
    ini = res.get("initial") or {}
    # a rate, or a score on [0, 1] like seed 004's F, needs three decimals; speeds one
    nd = 3 if rate or abs(ini.get("mean", 100.0)) < 10.0 else 1
    paper = res.get("seed_paper") or {}
    lines = [f"# {res['name']}", "", res["description"], "",
             f"Task `{res['task']['name']}` {dict((k, v) for k, v in res['task'].items() if k != 'name')}; "
             f"{res['runs_per_method']} run(s) per method, {res['budget_evaluations']} evaluations each; every "
             f"re-scored policy gets {res['cells']} fresh trials"
             + (f" of the task with {res['eval_task']}" if res["eval_task"] else "") + f". Score: {unit}.", ""]
    if paper.get("source"):
        lines += [f"The seed: {paper['source']}", ""]
    c = res["costs"]
    lines += ["## Cost", "",
              f"{c['evaluations']} training evaluations and {c['eval_cells']} evaluation cells: {c['trials']} trials, "
              f"{_hms(c['robot_time_s'])} of robot time ({c['robot_time_s'] / 3600:.1f} h), "
              f"{_hms(c['wall_time_s'])} of wall time (the stages' sessions summed).", ""]
    truth_cols = any("truth" in (m["final"] or {}) or "truth_mean" in (m["final"] or {}) for m in res["methods"].values())
    head = ["policy", "runs", "robot's score, mean (95 % CI)"]
    if truth_cols:
        head.append("ground truth, mean")
    if rate:
        head += ["robot's count (Wilson 95 %)", "ground truth's count (Wilson 95 %)"]
    if paper.get("scores"):
        head.append("seed")
    lines += ["## Final policies, scored again", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def row(name: str, runs: str, s: Mapping[str, Any] | None, truth: float | None, seed: Any) -> str:
        cells = [name, runs, _ci(s, nd)]
        if truth_cols:
            cells.append(_num(truth, nd))
        if rate:
            cells += [_count((s or {}).get("count")), _count((s or {}).get("count_truth"))]
        if paper.get("scores"):
            cells.append("—" if seed is None else str(seed))
        return "| " + " | ".join(cells) + " |"

    ini = res.get("initial")
    if ini and "mean" in ini:
        lines.append(row("initial", "—", ini, (ini.get("truth") or {}).get("mean"), paper.get("initial")))
    for label in res["ranking"] + [lab for lab in res["methods"] if lab not in res["ranking"]]:
        f = res["methods"][label]["final"]
        lines.append(row(f"{label} (final incumbents)", str((f or {}).get("runs", 0)), f,
                         (f or {}).get("truth_mean"), (paper.get("scores") or {}).get(label)))
    lines.append("")
    if res["ranking"]:
        lines += [f"Ranked by the robot's score: {' > '.join(res['ranking'])}."
                  + (f" The seed's ranking: {' > '.join(paper['ranking'])}." if paper.get("ranking") else ""), ""]
    if res["pairwise"]:
        lines += ["| pair | difference | Welch p |", "|---|---|---|"]
        for p in res["pairwise"]:
            pv = "—" if p.get("p_value") is None else f"{p['p_value']:.3g}"
            lines.append(f"| {p['a']} − {p['b']} | {_num(p.get('mean_difference'), nd)} | {pv} |")
        lines.append("")
    lines += ["## Every re-scored incumbent", "", "| run | after iteration | evaluations | robot's score (95 % CI) |"
              + (" ground truth |" if truth_cols else "") + (" robot's count | truth's count |" if rate else ""),
              "|---|---|---|---|" + ("---|" if truth_cols else "") + ("---|---|" if rate else "")]
    for label, m in res["methods"].items():
        for r in m["runs"]:
            for ck in r["checkpoints"]:
                extra = f" {_ci(ck.get('truth'), nd)} |" if truth_cols else ""
                if rate:
                    extra += f" {_count(ck.get('count'))} | {_count(ck.get('count_truth'))} |"
                lines.append(f"| {r['name']} | {ck['iteration']} | {ck['evaluations']} | {_ci(ck, nd)} |{extra}")
    lines.append("")
    # the learned parameters beside the start (and the seed's learned policy, when given)
    finals = [(r["name"], r["final"]["policy"]) for m in res["methods"].values() for r in m["runs"] if r.get("final")]
    if finals and ini:
        learned = paper.get("learned_policy") or {}
        lines += ["## The learned parameters", "",
                  "| parameter | initial | " + " | ".join(n for n, _ in finals) + (" | seed's learned |" if learned else " |"),
                  "|---|---|" + "---|" * len(finals) + ("---|" if learned else "")]
        for k, v in ini["policy"].items():
            lines.append(f"| {k} | {v:.4g} | " + " | ".join(f"{p[k]:.4g}" for _, p in finals)
                         + (f" | {learned[k]:.4g} |" if k in learned else (" | — |" if learned else " |")))
        lines.append("")
    eps = res.get("epsilon") or {}
    moved = [(r["name"], r["checkpoints"]) for m in res["methods"].values() for r in m["runs"] if r["checkpoints"]]
    if moved and ini and eps:
        lines += ["## What the learner changed, in steps of ε", "",
                  "Each re-scored incumbent against the one before it (the first against the initial policy): "
                  "the three parameters that moved most, in units of their ε.", "",
                  "| run | after evaluations | largest moves (ε) |", "|---|---|---|"]
        for name, cks in moved:
            prev = ini["policy"]
            for ck in cks:
                d = sorted(((k, (ck["policy"][k] - prev[k]) / eps[k]) for k in prev if eps.get(k)),
                           key=lambda kv: -abs(kv[1]))[:3]
                lines.append(f"| {name} | {ck['evaluations']} | " + ", ".join(f"{k} {v:+.1f}" for k, v in d) + " |")
                prev = ck["policy"]
        lines.append("")
    lines += stability_lines(res)
    if paper.get("notes"):
        lines += ["## Beside the seed", "", str(paper["notes"]), ""]
    lines += ["Figures: `curves.png` (training and re-scored incumbents), `volume.png` (search volume).",
              f"Regenerate: `ers7 report {run_dir}`; continue a partial run: `ers7 learn --resume {run_dir} --robots 2`.",
              ""]
    return "\n".join(lines)


_M_NAMES = {"m_t": "M_t", "m_a": "M_a", "m_d": "M_d", "m_theta": "M_θ"}
#: seed 004 Table 1: percentage reduction of each component, without head motion, per weighting
SEED004_TABLE1 = {"p1": {"m_t": -4.76, "m_a": 34.7, "m_d": 60.0, "m_theta": 76.9},
                  "p2": {"m_t": -4.5, "m_a": 32.6, "m_d": 57.14, "m_theta": 51.2}}


def reduction_pct(start: float, end: float) -> float | None:
    """Seed 004 Table 1's figure: how much a component fell, in % of its start (negative: it rose)."""
    return None if not start else 100.0 * (start - end) / start


def stability_lines(res: Mapping[str, Any]) -> list[str]:
    """The stable-gait sections (seed 004 Tables 1 and 2 of one comparison), or none for another task."""
    ini = res.get("initial") or {}
    if "stability" not in ini:
        return []
    weights = (res.get("task") or {}).get("weights")
    seed_t1 = SEED004_TABLE1.get(weights) if isinstance(weights, str) and not (res.get("task") or {}).get("head") else None
    lines = ["## Seed 004's components and speeds, every re-scored policy", "",
             "The robot's own components (mean over the cell's trials [t 95 %]) and its speed by its clock and by "
             "the stopwatch (lab/sim/kinds/stable_gait.py: each M over its whole range).", "",
             "| policy | F (robot) | M_t | M_a | M_d | M_θ | speed, robot's clock | speed, stopwatch |",
             "|---|---|---|---|---|---|---|---|"]

    def row(name: str, s: Mapping[str, Any]) -> str:
        st = s["stability"]
        comps = " | ".join(_ci(st["components"][c], 4) for c in _M_NAMES)
        return (f"| {name} | {_ci(s, 4)} | {comps} | {_ci(st['speed_robot_mm_s'])} | "
                f"{_ci(st['speed_stopwatch_mm_s'])} |")

    lines.append(row("initial", ini))
    finals = []
    for m in res["methods"].values():
        for r in m["runs"]:
            for ck in r["checkpoints"]:
                if "stability" in ck:
                    lines.append(row(f"{r['name']} after {ck['evaluations']}", ck))
            if r.get("final") and "stability" in r["final"]:
                finals.append((r["name"], r["final"]))
    lines.append("")
    if finals:
        lines += ["## Seed 004 Table 1: percentage reduction in each component, initial to final", "",
                  "| run | " + " | ".join(_M_NAMES.values()) + " | speed (stopwatch) |",
                  "|---|" + "---|" * (len(_M_NAMES) + 1)]
        for name, f in finals:
            red = [reduction_pct(ini["stability"]["components"][c]["mean"], f["stability"]["components"][c]["mean"])
                   for c in _M_NAMES]
            v0, v1 = ini["stability"]["speed_stopwatch_mm_s"]["mean"], f["stability"]["speed_stopwatch_mm_s"]["mean"]
            lines.append(f"| {name} | " + " | ".join(_num(x, 1) for x in red) + f" | {v0:.0f} → {v1:.0f} mm/s |")
        if seed_t1:
            lines.append(f"| seed 004, {weights} | " + " | ".join(_num(seed_t1[c], 1) for c in _M_NAMES) + " | — |")
        lines.append("")
    return lines


def write_stability(path: Path, res: Mapping[str, Any]) -> Path | None:
    """Seed 004 Figs 6 / 7 style: per training iteration F and its four components (the
    iteration's mean), the re-scored incumbents' F with 95 % bars; None for another task."""
    runs = [r for m in res["methods"].values() for r in m["runs"] if r.get("training_components")]
    if not runs:
        return None
    fig = new_figure(8.0, 6.0)
    top, bottom = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    for r in runs:
        tc = r["training_components"]
        top.plot(tc["iteration"], tc["objective"], label=f"{r['name']}: training mean", lw=1.2)
        cks = [c for c in r["checkpoints"] if "stability" in c]
        if cks:
            x = [c["iteration"] for c in cks]
            y = [c["mean"] for c in cks]
            err = [[c["mean"] - (c["low"] if c["low"] is not None else c["mean"]) for c in cks],
                   [(c["high"] if c["high"] is not None else c["mean"]) - c["mean"] for c in cks]]
            top.errorbar(x, y, yerr=err, fmt="o", capsize=3, label=f"{r['name']}: incumbent re-scored (95 %)")
        for c, name in _M_NAMES.items():
            bottom.plot(tc["iteration"], tc[c], label=f"{name} ({r['name']})" if len(runs) > 1 else name)
    ini = res.get("initial") or {}
    if "mean" in ini:
        top.axhline(ini["mean"], color="grey", ls=":", label="initial, re-scored")
    top.set_ylabel("F (seed 004 Eq. 1)")
    top.set_title(f"{res['name']}: F and its components by iteration (seed 004 Figs 6, 7)")
    top.legend(fontsize=7)
    bottom.set_xlabel("iteration")
    bottom.set_ylabel("component (each over its range)")
    bottom.set_yscale("log")
    bottom.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def write_report(run_dir: str | Path, res: Mapping[str, Any]) -> dict[str, Path]:
    """Write ``report/`` for the comparison run in ``run_dir`` from :func:`collect`'s ``res``."""
    run_dir = Path(run_dir)
    out = run_dir / "report"
    out.mkdir(exist_ok=True)
    paths = {"curves": write_curves(out / "curves.png", res), "volume": write_volume(out / "volume.png", res)}
    stability = write_stability(out / "stability.png", res)
    if stability is not None:
        paths["stability"] = stability
    atomic_write(out / "summary.md", summary_text(res, run_dir).encode())
    atomic_write(out / "results.json", json.dumps(res, indent=1).encode())
    paths.update(summary=out / "summary.md", json=out / "results.json")
    return paths
