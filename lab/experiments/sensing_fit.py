"""The one fit of the sensing errors (issue 28 item 6), and the capture rates it predicts.

Fidelity rule: the camera's and the calibration's errors are sourced magnitudes, and one free
scale on all of them together (:attr:`fieldsim.unit.RobotUnit.error_scale`) may be fitted to one
declared seed figure.  The figure: seed 000, footnote 2 -- "the initial ball-acquisition skill
had a success rate of 36 % with the initial gait" (the hand-tuned gait the policy was tuned for;
ours is ``kohl_stone_initial``, seed 002 Fig 7's initial ERS-210 gait, not seed 000's ERS-7 one:
a departure stated in ``docs/sensing.md``).  Every other capture rate is then a prediction.

A *cell* is ``trials`` acquisition trials of one policy on one gait, robot unit and error scale,
with one trial seed (the shipped ``acquire`` scenario's random open-field starts, scored by the
robot's own capture sensor, :class:`lab.experiments.tasks.AcquisitionTask`).  Cells run on
``robots`` processes; each is written to ``OUT/cells/<key>.json`` atomically as it ends, so a
run that stops resumes where it was (``resume=True``) and the result does not depend on how many
processes ran it.  :func:`fit_error_scale` evaluates a grid of scales and chooses the grid value
whose rate is nearest the figure; :func:`capture_rates` runs any list of cells (the predictions).

>>> round(abs(0.36 - 0.30), 2)
0.06
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import multiprocessing as mp
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from behaviors.acquisition_policy import SEED000_INITIAL
from ers7.errors import ConfigError
from ers7.files import atomic_write
from ers7.validation import check_integer, check_number, check_text
from fieldsim.unit import CALIBRATION_UNIT, DEFAULT_UNIT, FITTED_ERROR_SCALE
from learner.stats import wilson_interval

#: the declared figure: seed 000 footnote 2 (the initial policy on the gait it was tuned for)
FIT_FIGURE = ("seed 000, footnote 2: the initial acquisition policy captures 36 % on the "
              "hand-tuned gait it was tuned for")
FIT_TARGET = 0.36
FIT_GAIT = "kohl_stone_initial"
#: the grid of error scales the fit evaluates (0: the ideal robot; 1: the sourced magnitudes)
FIT_GRID = (0.0, 0.5, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0)
#: seed 000's figures the fitted scale predicts with the initial policy: its rate on the L1 gaits
PREDICTED_GAITS = {"l1_a": (0.14, 0.26), "l1_b": (0.14, 0.26), "l1_c": (0.14, 0.26)}


@dataclasses.dataclass(frozen=True)
class Cell:
    """``trials`` acquisition trials (trial seed ``seed``) of ``policy`` on ``gait``, robot
    ``unit`` at ``error_scale``; ``label`` groups cells into one rate."""

    label: str
    gait: str
    policy: tuple[tuple[str, float], ...]
    seed: int
    trials: int = 12
    unit: int = DEFAULT_UNIT
    error_scale: float = FITTED_ERROR_SCALE
    capture_sensor: str = "head_tilt"
    colour_table: str | None = None

    def __post_init__(self) -> None:
        check_text("Cell", "label", self.label)
        check_text("Cell", "gait", self.gait)
        check_integer("Cell", "trials", self.trials, lo=1, hi=10_000)
        check_integer("Cell", "seed", self.seed, lo=0)
        check_integer("Cell", "unit", self.unit, lo=0)
        check_number("Cell", "error_scale", self.error_scale, lo=0.0, hi=5.0)
        check_text("Cell", "capture_sensor", self.capture_sensor, choices=("head_tilt", "chest_ir"))

    @property
    def key(self) -> str:
        """A file name fixed by everything that sets the cell's outcome (not by ``label``)."""
        d = dataclasses.asdict(self)
        d.pop("label")
        digest = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]
        return f"{self.gait}-u{self.unit}-s{self.error_scale:g}-seed{self.seed}-{digest}"


def policy_items(policy: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
    return tuple(sorted((str(k), float(v)) for k, v in policy.items()))


def run_cell(cell: Cell) -> dict[str, Any]:
    """One cell, whole stack (a top-level function, so a process pool can run it)."""
    from lab.experiments.tasks import AcquisitionTask

    task = AcquisitionTask(trials=cell.trials, capture_sensor=cell.capture_sensor, gait=cell.gait,
                           unit=cell.unit, error_scale=cell.error_scale, colour_table=cell.colour_table)
    wall0 = time.perf_counter()
    try:
        r = task.report(dict(cell.policy), cell.seed)
    finally:
        task.close()
    truth = r.get("outcomes_truth") or {}
    return {"cell": dataclasses.asdict(cell), "trials": r["trials"], "captures": r["captures"],
            "captures_truth": truth.get("captured", 0),
            "outcomes": {k: v for k, v in r["outcomes"].items() if v},
            "robot_time_s": r["robot_time_s"], "wall_time_s": round(time.perf_counter() - wall0, 2)}


def run_cells(cells: Sequence[Cell], out_dir: str | Path, *, robots: int = 2, resume: bool = True,
              progress: bool = True, desc: str = "cells") -> list[dict[str, Any]]:
    """Every cell's result, in ``cells``' order: read from ``out_dir/cells`` where a finished one
    is there (``resume``), run (on ``robots`` processes) and written where not."""
    from lab.sim.progress import bar

    check_integer("run_cells", "robots", robots, lo=1, hi=64)
    folder = Path(out_dir) / "cells"
    folder.mkdir(parents=True, exist_ok=True)
    done: dict[str, dict[str, Any]] = {}
    for c in cells:
        p = folder / f"{c.key}.json"
        if resume and p.exists():
            done[c.key] = json.loads(p.read_text())
    todo = [c for c in dict.fromkeys(cells) if c.key not in done]
    with bar(len(todo), desc, unit="cell", enabled=progress and sys.stderr.isatty()) as b:
        def keep(res: dict[str, Any]) -> None:
            c = Cell(**{**res["cell"], "policy": tuple(tuple(x) for x in res["cell"]["policy"])})
            atomic_write(folder / f"{c.key}.json", (json.dumps(res, indent=1) + "\n").encode())
            done[c.key] = res
            b.update()
        if robots == 1 or len(todo) <= 1:
            for c in todo:
                keep(run_cell(c))
        else:
            with ProcessPoolExecutor(max_workers=robots, mp_context=mp.get_context("spawn")) as pool:
                for res in pool.map(run_cell, todo):
                    keep(res)
    return [done[c.key] for c in cells]


def rates(results: Iterable[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Captures / trials per label, with Wilson 95 % intervals, robot and wall time."""
    out: dict[str, dict[str, Any]] = {}
    for r in results:
        o = out.setdefault(r["cell"]["label"], {"trials": 0, "captures": 0, "captures_truth": 0,
                                                "robot_time_s": 0.0, "wall_time_s": 0.0, "per_seed": []})
        o["trials"] += r["trials"]
        o["captures"] += r["captures"]
        o["captures_truth"] += r["captures_truth"]
        o["robot_time_s"] += r["robot_time_s"]
        o["wall_time_s"] += r["wall_time_s"]
        o["per_seed"].append(r["captures"])
    for o in out.values():
        lo, hi = wilson_interval(o["captures"], o["trials"])
        o["rate"] = round(o["captures"] / o["trials"], 4)
        o["wilson95"] = [round(lo, 4), round(hi, 4)]
        o["robot_time_s"] = round(o["robot_time_s"], 1)
        o["wall_time_s"] = round(o["wall_time_s"], 1)
    return out


#: how the shipped table is calibrated (``ers7 vision calibrate --render 600 --unit 0 --seed 1``),
#: and so how the fit calibrates one at each scale
CALIBRATION_FRAMES, CALIBRATION_SEED = 600, 1


def calibrated_table(out_dir: str | Path, error_scale: float) -> str:
    """The colour table a team would have at ``error_scale``: calibrated on the calibration robot
    (:data:`fieldsim.unit.CALIBRATION_UNIT`) at that scale, as the shipped table is at the fitted
    one; built once into ``OUT/tables/`` (atomically) and its path returned."""
    from lab.sim.camera_frames import render_labelled_frames
    from vision.calibrate import build_table

    path = Path(out_dir) / "tables" / f"unit{CALIBRATION_UNIT}-scale{error_scale:g}.ctab"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        build_table(render_labelled_frames(CALIBRATION_FRAMES, unit=CALIBRATION_UNIT, error_scale=float(error_scale),
                                           seed=CALIBRATION_SEED)).save(path)
    return str(path)


def fit_cells(grid: Sequence[float] = FIT_GRID, trials: int = 12, seeds: Sequence[int] = tuple(range(1, 9)),
              gait: str = FIT_GAIT, unit: int = DEFAULT_UNIT, tables: Mapping[float, str] | None = None) -> list[Cell]:
    """The fit's cells: seed 000's initial policy on ``gait`` at every scale of ``grid``, seeing
    with ``tables[scale]`` (None: the shipped table)."""
    if not grid:
        raise ConfigError("the fit's grid names no error scale")
    pol = policy_items(SEED000_INITIAL.to_dict())
    return [Cell(f"scale {s:g}", gait, pol, int(seed), int(trials), int(unit), float(s),
                 colour_table=None if tables is None else tables[float(s)])
            for s in grid for seed in seeds]


def choose(by_scale: Mapping[float, Mapping[str, Any]], target: float = FIT_TARGET) -> float:
    """The grid scale whose rate is nearest ``target`` (ties: the smaller scale, the gentler world)."""
    return min(sorted(by_scale), key=lambda s: abs(by_scale[s]["rate"] - target))


def fit_error_scale(out_dir: str | Path, *, grid: Sequence[float] = FIT_GRID, trials: int = 12,
                    seeds: Sequence[int] = tuple(range(1, 9)), gait: str = FIT_GAIT, unit: int = DEFAULT_UNIT,
                    robots: int = 2, resume: bool = True, progress: bool = True) -> dict[str, Any]:
    """Run the fit's grid and write ``OUT/fit.json``: the figure, the grid, every scale's rate and
    the value chosen (the record the fidelity rule asks for).  At each scale the robot sees with a
    table calibrated on the calibration robot at that scale (:func:`calibrated_table`): the team
    calibrates the robots it has."""
    tables = {float(s): calibrated_table(out_dir, s) for s in grid}
    cells = fit_cells(grid, trials, seeds, gait, unit, tables)
    wall0 = time.perf_counter()
    res = run_cells(cells, out_dir, robots=robots, resume=resume, progress=progress, desc="fit")
    by_label = rates(res)
    by_scale = {float(s): by_label[f"scale {s:g}"] for s in grid}
    chosen = choose(by_scale)
    record = {"figure": FIT_FIGURE, "target": FIT_TARGET, "gait": gait, "unit": unit,
              "colour_tables": f"calibrated at each scale on unit {CALIBRATION_UNIT} ({CALIBRATION_FRAMES} "
                               f"frames, seed {CALIBRATION_SEED})",
              "policy": SEED000_INITIAL.to_dict(), "trials_per_scale": trials * len(seeds),
              "grid": [float(s) for s in grid],
              "rates": {f"{s:g}": by_scale[s] for s in by_scale}, "chosen_error_scale": chosen,
              "robot_time_s": round(sum(r["robot_time_s"] for r in res), 1),
              "wall_time_s_this_call": round(time.perf_counter() - wall0, 1)}
    atomic_write(Path(out_dir) / "fit.json", (json.dumps(record, indent=1) + "\n").encode())
    return record


def overlaps(a: Sequence[float], b: Sequence[float]) -> bool:
    """Whether intervals ``a`` and ``b`` (lo, hi) share a point."""
    return a[0] <= b[1] and b[0] <= a[1]


def predict(out_dir: str | Path, error_scale: float, *, trials: int = 12, seeds: Sequence[int] = tuple(range(1, 9)),
            unit: int = DEFAULT_UNIT, robots: int = 2, resume: bool = True, progress: bool = True) -> dict[str, Any]:
    """The initial policy on each L1 gait at the fitted ``error_scale``, against seed 000's
    14-26 % (a prediction: nothing here is fitted); written to ``OUT/predictions.json``."""
    pol = policy_items(SEED000_INITIAL.to_dict())
    cells = [Cell(g, g, pol, int(seed), int(trials), int(unit), float(error_scale))
             for g in PREDICTED_GAITS for seed in seeds]
    res = run_cells(cells, out_dir, robots=robots, resume=resume, progress=progress, desc="predict")
    by = rates(res)
    record = {"error_scale": float(error_scale), "unit": unit, "policy": SEED000_INITIAL.to_dict(),
              "gaits": {g: {**by[g], "seed000": list(PREDICTED_GAITS[g]),
                            # held: our 95 % interval meets the seed's range
                            "held": overlaps(by[g]["wilson95"], PREDICTED_GAITS[g])}
                        for g in PREDICTED_GAITS}}
    atomic_write(Path(out_dir) / "predictions.json", (json.dumps(record, indent=1) + "\n").encode())
    return record


def predict_table(record: Mapping[str, Any]) -> str:
    lines = [f"The initial policy at error_scale {record['error_scale']:g} (unit {record['unit']}): a prediction.", "",
             "| gait | captures / trials | rate (Wilson 95 %) | seed 000 | interval meets it |", "|---|---|---|---|---|"]
    for g, r in record["gaits"].items():
        lo, hi = r["seed000"]
        lines.append(f"| `{g}` | {r['captures']} / {r['trials']} | {r['rate']:.0%} ({r['wilson95'][0]:.0%}–"
                     f"{r['wilson95'][1]:.0%}) | {lo:.0%}–{hi:.0%} | {'yes' if r['held'] else 'no'} |")
    return "\n".join(lines) + "\n"


def fit_table(record: Mapping[str, Any]) -> str:
    """The fit's record as a markdown table."""
    lines = [f"Figure: {record['figure']} (target {record['target']:.0%}); gait `{record['gait']}`, "
             f"unit {record['unit']}, {record['trials_per_scale']} trials a scale.", "",
             "| error_scale | captures / trials | rate (Wilson 95 %) |", "|---|---|---|"]
    for s, r in record["rates"].items():
        mark = " **chosen**" if float(s) == record["chosen_error_scale"] else ""
        lines.append(f"| {s}{mark} | {r['captures']} / {r['trials']} | {r['rate']:.0%} "
                     f"({r['wilson95'][0]:.0%}–{r['wilson95'][1]:.0%}) |")
    return "\n".join(lines) + "\n"


def fit_plot(record: Mapping[str, Any], path: str | Path) -> Path | None:
    """Rate against error scale with the intervals, the figure's 36 % and the chosen scale (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = [float(s) for s in record["rates"]]
    ys = [r["rate"] for r in record["rates"].values()]
    lo = [r["rate"] - r["wilson95"][0] for r in record["rates"].values()]
    hi = [r["wilson95"][1] - r["rate"] for r in record["rates"].values()]
    fig, ax = plt.subplots(figsize=(5.5, 3.6), dpi=110)
    ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o-", capsize=3, label="ours (Wilson 95 %)")
    ax.axhline(record["target"], color="C3", ls="--", label=f"seed 000: {record['target']:.0%}")
    ax.axvline(record["chosen_error_scale"], color="0.5", ls=":", label="chosen")
    ax.set_xlabel("error_scale (1 = sourced magnitudes)")
    ax.set_ylabel("capture rate")
    ax.set_ylim(0, 1)
    ax.set_title(f"initial policy on {record['gait']}", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out
