"""``ers7 report RUN_DIR``: seed 000's tables and Figure 4 from a layered run folder.

Writes into ``RUN_DIR/report/``:

* ``tables.md`` -- the layers (F, O, T, M, h), our Table 3 beside the seed's, the t-tests (initial
  vs best learned, ``repeats`` evaluations each), Table 4 (the policy learned on the transfer gait
  tried on the others, beside the seed's), Fig 4's numbers, and the seed's qualitative findings
  as held, not held, or not yet run;
* ``fig4_<gait>.png`` -- the learning curve of each gait with a curve: the capture rate of each
  iteration's base policy with its Wilson 95 % interval, the initial and best learned policy's
  mean over the repeated evaluations with its t-based 95 % interval (the seed's error bars);
* ``summary.md`` (the headline and where everything is) and ``summary.json`` (the measured
  results, :func:`lab.experiments.layered.collect_results`, plus the report's paths).

This module only formats: it is given those results (``ers7 report`` reads them from the folder).

Nothing is measured here; a part the run has not reached yet is written as "not yet run". The
seed's own numbers (:data:`SEED_TABLE3`, :data:`SEED_TABLE4`) are what its paper prints.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError
from ers7.files import AtomicFile, atomic_write
from learner.stats import wilson_interval

__all__ = ["write_report", "SEED_TABLE3", "SEED_TABLE4", "PARAMS", "REPORT_KEYS"]

#: the five policy parameters in the seed's column order
PARAMS = ("slowdown_dist_mm", "slowdown_factor", "capture_angle_deg", "capture_dist_mm", "turn_cutoff_deg")
#: seed 000 Table 3: policy values and success rate (initial: on gaits A/B/C)
SEED_TABLE3 = {
    "initial": ((200, 0.8, 15, 110, 90), "26%/14%/14%"),
    "a": ((193, 1, 32, 155, 80), "77%"),
    "b": ((187, 1, 19, 155, 69), "84%"),
    "c": ((228, 1, 31, 129, 84), "52%"),
}
#: seed 000's rates per gait, (initial, best learned) in %: its Table 3 (Fig 4's own points are missing
#: from the text; the initial rates are §5's "14-26 %" split as Table 3 prints them)
SEED_FIG4_RATES = {"a": (26.0, 77.0), "b": (14.0, 84.0), "c": (14.0, 52.0)}
#: seed 000 Table 4: gait -> (natively learned, best on gait A)
SEED_TABLE4 = {"b": ("84%", "91%"), "c": ("52%", "53%")}
#: the keys of summary.json (a test checks them)
REPORT_KEYS = ("results", "paths", "findings")
NOT_RUN = "*not yet run*"


def _pct(x: float | None) -> str:
    return NOT_RUN if x is None else f"{100 * x:.0f}%"


def _p(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def _policy_cells(policy: Mapping[str, float] | None) -> list[str]:
    if policy is None:
        return [NOT_RUN] * len(PARAMS)
    return [f"{policy[k]:.3g}" for k in PARAMS]


def findings(results: Mapping[str, Any]) -> dict[str, str]:
    """The seed's qualitative findings, each "held", "not held" or "not yet run" (with why)."""
    gaits = results["gaits"]
    out = {}
    tests = {k: g["t_test"] for k, g in gaits.items()}
    if all(t is not None for t in tests.values()):
        beat = {k: (g["learned"]["rate"] > g["initial"]["rate"] and t["p_value"] is not None and t["p_value"] < 0.05)
                for (k, g), t in zip(gaits.items(), tests.values())}
        doubled = {k: g["learned"]["rate"] >= 2 * g["initial"]["rate"] for k, g in gaits.items()}
        out["learned beats initial on every gait (p < 0.05)"] = (
            "held" if all(beat.values()) else "not held: " + ", ".join(k for k, v in beat.items() if not v))
        out["learned at least doubles the initial capture rate"] = (
            "held" if all(doubled.values()) else "not held: " + ", ".join(k for k, v in doubled.items() if not v))
    else:
        out["learned beats initial on every gait (p < 0.05)"] = "not yet run"
        out["learned at least doubles the initial capture rate"] = "not yet run"
    finals = {k: (g["l2"] or {}).get("final_policy") for k, g in gaits.items()}
    if all(f is not None for f in finals.values()):
        sf = {k: f["slowdown_factor"] for k, f in finals.items()}
        out["slowdown_factor rises to 1"] = ("held" if all(v >= 1.0 - 1e-9 for v in sf.values()) else
                                             "not held: final slowdown_factor " +
                                             ", ".join(f"{k} {v:.2f}" for k, v in sf.items()))
    else:
        out["slowdown_factor rises to 1"] = "not yet run"
    tr = results.get("transfer")
    if tr and all(v["t_test"] is not None for v in tr["to"].values()):
        worse = [k for k, v in tr["to"].items()
                 if v["t_test"]["p_value"] is not None and v["t_test"]["p_value"] < 0.05
                 and v["t_test"]["mean_difference"] < 0]
        out[f"the policy from gait {tr['from']} transfers (not significantly worse than native)"] = (
            "held" if not worse else "not held: significantly worse on " + ", ".join(worse))
    elif results["evaluation"].get("transfer_from"):
        out[f"the policy from gait {results['evaluation']['transfer_from']} transfers"] = "not yet run"
    return out


def _tables(results: Mapping[str, Any], figures: Mapping[str, str]) -> str:
    gaits = results["gaits"]
    ev = results["evaluation"]
    lines = [f"# {results['name']}: layered learning, seed 000's tables beside ours", "",
             f"Run folder `{results['run_dir']}` (experiment {results['experiment_id']}, run seed {results['seed']}). "
             f"Evaluations: {ev['trials']} trials each, {ev['repeats']} of them for the initial and the best learned "
             f"policy (best rule: {ev['best']}). "
             + ("The run has finished." if results["finished"] else "**The run has not finished: parts are not yet run.**"),
             "", "## Layers (seed 000 §2.2)", "", "| | F | O | T | M | h |", "|---|---|---|---|---|---|"]
    for name, t in results["layers"].items():
        lines.append(f"| {name} | " + " | ".join(t[k].replace("|", "/") for k in ("F", "O", "T", "M", "h")) + " |")
    head = "| policy | " + " | ".join(PARAMS) + " | success rate |"
    rule = "|---" * (len(PARAMS) + 2) + "|"
    lines += ["", "## Table 3: learned policies and their success rates", "", "Ours (success rate: all trials of "
              "the repeated evaluations of that policy on its own gait):", "", head, rule]
    ini = " / ".join(f"{k.upper()} {_pct((g['initial'] or {}).get('rate'))}" for k, g in gaits.items())
    lines.append("| Initial | " + " | ".join(_policy_cells(results["initial_policy"])) + f" | {ini} |")
    for k, g in gaits.items():
        best = g["best"]
        lines.append(f"| Best: gait {k.upper()} | " + " | ".join(_policy_cells(best and best["policy"])) +
                     f" | {_pct((g['learned'] or {}).get('rate'))} |")
    lines += ["", "Seed 000 (its Table 3):", "", head, rule]
    for k, (vals, rate) in SEED_TABLE3.items():
        label = "Initial" if k == "initial" else f"Best: gait {k.upper()}"
        lines.append(f"| {label} | " + " | ".join(str(v) for v in vals) + f" | {rate} |")
    lines += ["", "## Initial vs best learned policy (Welch's two-sample t-test)", "",
              "| gait | initial: per evaluation | mean (95 % CI) | learned: per evaluation | mean (95 % CI) | t | df | p |",
              "|---|---|---|---|---|---|---|---|"]

    def rates(s: Mapping[str, Any] | None) -> tuple[str, str]:
        if not s:
            return NOT_RUN, NOT_RUN
        lo, hi = s["mean_ci95"] or (None, None)
        # a rate lies in [0, 1]; the t interval of a few evaluations can reach past it
        ci = f" ({_pct(max(lo, 0.0))}–{_pct(min(hi, 1.0))})" if lo is not None and hi is not None else ""
        return " / ".join(_pct(r) for r in s["rates"]), f"{_pct(s['rate'])}{ci}"

    for k, g in gaits.items():
        t = g["t_test"]
        a, b = rates(g["initial"]), rates(g["learned"])
        tcols = [NOT_RUN] * 3 if t is None else [_p(t["statistic"]), _p(t["df"]), _p(t["p_value"])]
        lines.append(f"| {k.upper()} | {a[0]} | {a[1]} | {b[0]} | {b[1]} | " + " | ".join(tcols) + " |")
    lines += ["", "Seed 000, gait A: 26 % → 77 % over five 100-trial evaluations each, significant by a t-test "
              "(its value is not printed)."]
    tr = results.get("transfer")
    lines += ["", "## Table 4: the best policy learned on one gait, tried on the others", ""]
    if tr is None:
        lines.append(NOT_RUN if results["evaluation"].get("transfer_from") else "No transfer in this experiment.")
    else:
        src = tr["from"].upper()
        lines += [f"| gait | natively learned | best on gait {src} | Welch p | seed: natively learned | "
                  f"seed: best on gait A |", "|---|---|---|---|---|---|"]
        for k, v in tr["to"].items():
            seed = SEED_TABLE4.get(k, ("", ""))
            p = _p(v["t_test"]["p_value"]) if v["t_test"] else NOT_RUN
            lines.append(f"| {k.upper()} | {_pct((v['native'] or {}).get('rate'))} | "
                         f"{_pct((v['transferred'] or {}).get('rate'))} | {p} | {seed[0]} | {seed[1]} |")
    lines += ["", "## Figure 4: each iteration's base policy", ""]
    for k, g in gaits.items():
        if g["curve"] is None:
            continue
        lines += [f"Gait {k.upper()}" + (f" (`{figures[k]}`)" if k in figures else "") + ":", "",
                  "| iteration | captures | rate | Wilson 95 % | " + " | ".join(PARAMS) + " |",
                  "|---" * (4 + len(PARAMS)) + "|"]
        for c in g["curve"]:
            lo, hi = c["wilson95"]
            lines.append(f"| {c['iteration']} | {c['captures']}/{c['trials']} | {_pct(c['rate'])} | "
                         f"{_pct(lo)}–{_pct(hi)} | " + " | ".join(_policy_cells(c["policy"])) + " |")
        lines.append("")
    lines += ["## The seed's findings", "", "| finding | here |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in findings(results).items()]
    return "\n".join(lines) + "\n"


def before_section(results: Mapping[str, Any], before: Mapping[str, Any], label: str) -> str:
    """This run beside an earlier run of the experiment (``before``: its ``collect_results``, as
    its ``report/summary.json`` holds it), gait by gait: the initial and learned rates and the
    final L2 policy -- so a model change's effect stays visible for a release."""
    lines = [f"## Before and after: this run beside {label}", "",
             "| gait | initial: before → now | learned: before → now | final L2 policy before | final L2 policy now |",
             "|---|---|---|---|---|"]
    for k, g in results["gaits"].items():
        b = before.get("gaits", {}).get(k) or {}

        def rate(x: Mapping[str, Any], which: str) -> str:
            return _pct((x.get(which) or {}).get("rate"))

        def final(x: Mapping[str, Any]) -> str:
            pol = (x.get("l2") or {}).get("final_policy")
            return NOT_RUN if pol is None else ", ".join(_policy_cells(pol))
        lines.append(f"| {k.upper()} | {rate(b, 'initial')} → {rate(g, 'initial')} | {rate(b, 'learned')} → "
                     f"{rate(g, 'learned')} | {final(b)} | {final(g)} |")
    lines.append("")
    lines.append("Policies: " + ", ".join(PARAMS) + ".")
    return "\n".join(lines) + "\n"


def _figure(path: Path, key: str, g: Mapping[str, Any]) -> list[str]:
    """Fig 4 for one gait (y axis: capture rate (%)); returns its legend's labels."""
    from learner.report import new_figure

    fig = new_figure()
    ax = fig.add_subplot(1, 1, 1)
    curve = g["curve"]
    xs = [c["iteration"] for c in curve]
    ys = [100 * c["rate"] for c in curve]
    lo = [100 * (c["rate"] - c["wilson95"][0]) for c in curve]
    hi = [100 * (c["wilson95"][1] - c["rate"]) for c in curve]
    ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o-", capsize=3, color="C0",
                label=f"base policy, {curve[0]['trials'] if curve else 0} trials (Wilson 95 %)")
    best_it = (g["best"] or {}).get("iteration")
    chosen = next((c for c in curve if c["iteration"] == best_it), None)
    if chosen is not None:  # the curve's highest point, the one the rule picked: its noisy value
        ax.plot([best_it], [100 * chosen["rate"]], marker="*", ms=14, color="C2", ls="none",
                label=f"chosen as best: iteration {best_it}, {100 * chosen['rate']:.0f} % on the curve")
    for label, s, x, colour in (("initial", g["initial"], 0, "C3"),
                                ("best learned, re-measured", g["learned"], best_it, "C2")):
        if s and x is not None and s.get("rates"):
            m = 100 * sum(s["rates"]) / len(s["rates"])
            n = len(s["rates"])
            if n >= 3 and s["mean_ci95"] and s["mean_ci95"][0] is not None:  # a t interval over the evaluations
                err, how = [[m - 100 * s["mean_ci95"][0]], [100 * s["mean_ci95"][1] - m]], "t 95 %"
            else:  # fewer than 3 repeats: the pooled trials' Wilson interval
                lo_, hi_ = wilson_interval(int(s["captures"]), int(s["trials"]))
                err, how = [[m - 100 * lo_], [100 * hi_ - m]], "pooled Wilson 95 %"
            ax.errorbar([x + 0.12], [m], yerr=err, fmt="s", capsize=4, color=colour,
                        label=f"{label}: {m:.0f} %, mean of {n} evaluation{'s' * (n != 1)} ({how})")
    seed = SEED_FIG4_RATES.get(key)
    if seed is not None:  # the seed's own numbers beside ours (its Table 3; Fig 4 itself is missing)
        ax.axhline(seed[0], color="C3", ls=":", lw=1, label=f"seed 000: initial {seed[0]:.0f} %")
        ax.axhline(seed[1], color="C2", ls=":", lw=1, label=f"seed 000: best learned {seed[1]:.0f} %")
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("iteration")
    ax.set_ylabel("capture rate (%)")
    ax.set_ylim(0, 100)
    ax.set_title(f"Acquisition learning on gait {key.upper()} (seed 000 Fig 4)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    trials = curve[0]["trials"] if curve else 0
    fig.text(0.01, 0.01, f"Iteration 0 is the initial policy scored once on the curve's own {trials} trials; 'initial' "
             "is its mean over the t-test's evaluations,\non other trial seeds: the two differ by noise. The star is the "
             "curve's highest point, which the rule picks; the green square re-measures it.",
             fontsize=6.5, color="0.3")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    with AtomicFile(path) as out:  # an exclusive temporary name, never a fixed one
        fig.savefig(out.file, format="png")
    return [t.get_text() for t in ax.get_legend().get_texts()]


def read_before(path: str | Path) -> dict[str, Any]:
    """An earlier run's results from its ``report/summary.json`` (or the run folder holding it).
    Raises :class:`ConfigError` naming the file when it is missing or not a report."""
    p = Path(path)
    if p.is_dir():
        p = p / "report" / "summary.json" if (p / "report").is_dir() else p / "summary.json"
    try:
        data = json.loads(p.read_text())
        return dict(data["results"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"--before {str(path)!r}: not an ers7 report's summary.json ({e})") from e


def write_report(run_dir: str | Path, results: Mapping[str, Any],
                 before: tuple[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """Write ``RUN_DIR/report/`` from ``results`` (:func:`lab.experiments.layered.collect_results` of that
    folder) and return its paths: ``tables``, ``summary`` (summary.md), ``json``, ``figures``
    (gait -> PNG) and ``curve`` (the first figure, or None).  ``before`` = (label, an earlier
    run's results) adds a before-and-after section to the tables.  Raises :class:`ConfigError`
    when the folder cannot be written."""
    run_dir = Path(run_dir)
    out = run_dir / "report"
    try:
        out.mkdir(exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{out}: cannot create ({e.strerror})") from e
    figures: dict[str, str] = {}
    for key, g in results["gaits"].items():
        if g["curve"]:
            path = out / f"fig4_{key}.png"
            _figure(path, key, g)
            figures[key] = str(path)
    tables = out / "tables.md"
    text = _tables(results, {k: Path(v).name for k, v in figures.items()})
    if before is not None:
        text += "\n" + before_section(results, before[1], before[0])
    atomic_write(tables, text)
    found = findings(results)
    lines = [f"# {results['name']}", ""]
    for key, g in results["gaits"].items():
        ini, lrn, t = g["initial"], g["learned"], g["t_test"]
        if ini and lrn:
            p = f", Welch p = {_p(t['p_value'])}" if t else ""
            lines.append(f"* gait {key.upper()}: capture rate {_pct(ini['rate'])} ({ini['captures']}/{ini['trials']}) "
                         f"initial → {_pct(lrn['rate'])} ({lrn['captures']}/{lrn['trials']}) learned{p}")
        else:
            lines.append(f"* gait {key.upper()}: {NOT_RUN}")
    lines += [""] + [f"* {k}: {v}" for k, v in found.items()]
    lines += ["", "Tables: `tables.md`." + (" Figure 4: " + ", ".join(f"`{Path(v).name}`" for v in figures.values())
                                            if figures else "")]
    summary = out / "summary.md"
    atomic_write(summary, "\n".join(lines) + "\n")
    paths = {"tables": str(tables), "summary": str(summary), "json": str(out / "summary.json"),
             "figures": figures, "curve": next(iter(figures.values()), None)}
    atomic_write(out / "summary.json", json.dumps({"results": results, "paths": paths, "findings": found},
                                                  indent=2, allow_nan=False))
    return paths
