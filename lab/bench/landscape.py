"""The locomotion landscape: gait speed measured the way seed 002 measured it, and its shape.

Seed 002 (Kohl & Stone 2004) timed each policy as the robot walked between two landmarks, three
traversals per policy, averaged.  Here a traversal is: the robot stands ``run_up_mm`` behind the
first of two lines across the field (x = const), waits a random part of a gait cycle (so the trot
phase at the lines varies), walks straight with the gait, and is timed from the ground-truth
moment its body centre crosses the first line to the moment it crosses the second (linear
interpolation between physics steps).  Speed = line spacing / that time.  Falls are counted; a
robot that falls gets up (the body model's scripted get-up) and the clock keeps running, as it
would for a robot timing itself.  A traversal that does not reach the second line in
``timeout_s`` scores its net progress past the first line over the time it had (possibly <= 0).

Per-traversal randomness, all from a seed (a ``numpy.random.Generator`` per traversal, derived
from the base seed and the traversal index with ``numpy.random.SeedSequence``):

* the start pose: lateral offset U(-30, 30) mm and heading N(0, 1 deg) -- a robot that turned
  round by itself at the end of the last traversal (assumption);
* the standing delay before the walk request, U(0, 1) gait cycle, which sets the trot phase;
* the servos' tracking disturbance (:data:`SERVO`: the true joints wander ~0.3 deg off their
  commands, an assumption) and sensor noise;
* the lane: the traversal crosses the field U(-600, 600) mm off its long axis (the papers'
  robots walked between landmark pairs on a shared field, never along one line; assumption), so
  it meets different carpet -- the carpet's friction varies across the field
  (``fieldsim.field.CarpetFriction``, one field for every traversal, seed :data:`CARPET_SEED`);
* the battery's charge, U(10, 100) % (packs were changed when low, seed 002): a fuller pack
  runs the servos faster (``fieldsim.servo``: no-load speed proportional to the voltage).

The loop is the one the bus node runs, without the bus: ``MotionEngine.step`` -> ``ServoBank``
-> ``FieldWorld.step`` every 8 ms, deterministic given the seed.

>>> from runtime.motion import GaitParams
>>> t = traverse(GaitParams.kohl_stone_initial(), seed=0, spacing_mm=300.0)
>>> 100 < t.speed_mm_s < 200, t.falls
(True, 0)
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ers7 import spec
from fieldsim.drivers import line_crossing_s
from fieldsim.field import CarpetFriction
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank, ServoParams
from lab.bench.machine import machine
from lab.sim.progress import bar
from runtime.motion import MotionEngine, Walk
from runtime.motion.gait import (GAIT_PARAM_NAMES, PARAM_BOUNDS, GaitParams,
                                 expected_speed_mm_s)

TICK_S = spec.TICK_S
#: Start-pose scatter of a traversal (assumption: a robot that turned round by itself).
START_Y_SPREAD_MM = 30.0
START_HEADING_SD_RAD = math.radians(1.0)
#: Servo tracking disturbance for traversals (assumption: ~0.3 deg of backlash / PID error,
#: drifting over ~0.1 s; see ``fieldsim.servo.ServoParams``).
SERVO = ServoParams(tracking_noise_rad=0.005)
#: The field every traversal walks on: its carpet friction field's seed (fixed: one venue).
CARPET_SEED = 2004
#: Lateral lanes the traversals use (assumption, see the module doc), mm either side of y = 0.
LANE_HALF_WIDTH_MM = 600.0
#: Battery charge at the start of a traversal, percent (packs changed when low; assumption).
BATTERY_PCT_RANGE = (10.0, 100.0)


@dataclass(frozen=True)
class Traversal:
    """One timed walk between the two lines (mm, s)."""

    speed_mm_s: float        # line spacing / crossing time (or net progress / time on timeout)
    time_s: float | None     # crossing time between the lines; None if the second was not reached
    falls: int
    completed: bool


@dataclass(frozen=True)
class Evaluation:
    """A policy's score as the paper formed it: the mean of ``len(traversals)`` traversals."""

    speed_mm_s: float
    falls: int
    traversals: tuple[Traversal, ...]


def _traversal_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def traverse(gait: GaitParams, seed: int, spacing_mm: float = 1500.0, run_up_mm: float = 350.0,
             timeout_s: float | None = None, first_line_x_mm: float | None = None,
             carpet_seed: int | None = CARPET_SEED) -> Traversal:
    """Time one walk of ``gait`` between two lines ``spacing_mm`` apart (see the module doc).

    ``timeout_s`` defaults to the time at 40 mm/s plus the run-up at that speed.  The lines are
    centred on the field unless ``first_line_x_mm`` is given.  ``carpet_seed`` None walks on
    uniform carpet.  Raises ``ValueError`` for a spacing or run-up that is not positive or does
    not fit on the field.
    """
    if not (spacing_mm > 0 and run_up_mm > 0):
        raise ValueError(f"spacing_mm and run_up_mm must be positive, got {spacing_mm!r}, "
                         f"{run_up_mm!r}")
    rng = _traversal_rng(seed, 0)
    x1 = -0.5 * spacing_mm if first_line_x_mm is None else float(first_line_x_mm)
    x2 = x1 + spacing_mm
    x0 = x1 - run_up_mm
    if timeout_s is None:
        timeout_s = (spacing_mm + run_up_mm) / 40.0 + 2.0
    y0 = float(rng.uniform(-START_Y_SPREAD_MM, START_Y_SPREAD_MM))
    h0 = float(rng.normal(0.0, START_HEADING_SD_RAD))
    delay_s = float(rng.uniform(0.0, gait.locus_time_s))
    y0 += float(rng.uniform(-LANE_HALF_WIDTH_MM, LANE_HALF_WIDTH_MM))
    charge = float(rng.uniform(*BATTERY_PCT_RANGE)) / 100.0

    engine = MotionEngine(gait)
    carpet = (None if carpet_seed is None
              else CarpetFriction(np.random.default_rng(np.random.SeedSequence([int(carpet_seed)]))))
    with FieldWorld(carpet=carpet) as world:
        if x2 + 300.0 > world.field.spec.half_length_mm:
            raise ValueError(f"lines at x = {x1} and {x2} mm do not fit on the field")
        world.battery.used_s = (1.0 - charge) * world.battery.capacity_s
        world.place_robot(x0, y0, h0)
        q = engine.step(0.0)
        servos = ServoBank(rng, SERVO, initial_rad=q)
        t = 0.0
        walking = False
        t1 = None
        x_prev = x0
        end_s = delay_s + timeout_s
        while t < end_s:
            if not walking and t >= delay_s:
                engine.request(Walk(speed_fraction=1.0, turn_deg=0.0))
                walking = True
            t += TICK_S
            servos.command(engine.step(t))
            servos.step(TICK_S)
            world.step(TICK_S, servos)
            x = world.robot.position.x
            if t1 is None:
                t1 = line_crossing_s(x1, t, x, x_prev, TICK_S)
            elif (t2 := line_crossing_s(x2, t, x, x_prev, TICK_S)) is not None:
                return Traversal(spacing_mm / (t2 - t1), t2 - t1, world.body.falls, True)
            x_prev = x
        falls = world.body.falls
        if t1 is None:  # never reached the first line: net progress over the whole walk
            return Traversal((x_prev - x0) / (t - delay_s), None, falls, False)
        return Traversal((x_prev - x1) / (t - t1), None, falls, False)


def evaluate(gait: GaitParams, seed: int, traversals: int = 3, **kw) -> Evaluation:
    """The paper's score: mean speed of ``traversals`` traversals, seeds derived from ``seed``."""
    runs = tuple(traverse(gait, int(np.random.SeedSequence([int(seed), i]).generate_state(1)[0]),
                          **kw) for i in range(traversals))
    return Evaluation(float(np.mean([r.speed_mm_s for r in runs])),
                      sum(r.falls for r in runs), runs)


def random_gaits(n: int, rng: np.random.Generator) -> list[GaitParams]:
    """``n`` gaits drawn uniformly from :data:`PARAM_BOUNDS` (the seed's "random parameters")."""
    out = []
    for _ in range(n):
        out.append(GaitParams(**{k: float(rng.uniform(PARAM_BOUNDS[k].lo, PARAM_BOUNDS[k].hi))
                                 for k in GAIT_PARAM_NAMES}))
    return out


#: Default sweep grids around the initial gait (inside PARAM_BOUNDS).
SWEEPS: dict[str, tuple[float, ...]] = {
    "ground_fraction": (0.15, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.7, 0.85),
    "locus_length_mm": (10.0, 30.0, 48.93, 65.0, 80.0, 95.0, 110.0, 120.0),
    "locus_time_s": (0.2, 0.25, 0.35, 0.45, 0.55, 0.704, 0.9, 1.2, 1.6),
}


def sweep(base: GaitParams, name: str, values, seed: int, traversals: int = 1, **kw) -> dict:
    """Speeds of ``base`` with parameter ``name`` set to each of ``values`` (same seeds for all).

    Returns ``{"param", "values", "speed_mm_s", "falls", "no_slip_mm_s", "best_value",
    "interior_optimum"}``; ``interior_optimum`` is true when the best point is neither end and
    beats both ends.
    """
    speeds, falls, noslip = [], [], []
    for v in values:
        g = dataclasses.replace(base, **{name: float(v)})
        e = evaluate(g, seed, traversals, **kw)
        speeds.append(round(e.speed_mm_s, 2))
        falls.append(e.falls)
        noslip.append(round(expected_speed_mm_s(g), 1) if g.locus_length_mm > 0 else 0.0)
    best = int(np.argmax(speeds))
    interior = 0 < best < len(values) - 1 and speeds[best] > max(speeds[0], speeds[-1])
    return {"param": name, "values": [float(v) for v in values], "speed_mm_s": speeds,
            "falls": falls, "no_slip_mm_s": noslip, "best_value": float(values[best]),
            "interior_optimum": bool(interior)}


def _mean_sd(xs) -> tuple[float, float]:
    a = np.asarray(xs, float)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0


def landscape_report(seed: int = 0, seeds: int = 5, spacing_mm: float = 1500.0,
                     sweep_traversals: int = 1, cv_repeats: int = 6, random_n: int = 30,
                     sweeps: dict | None = None, png_path: str | Path | None = None) -> dict:
    """Measure the landscape (see ``docs/gait.md`` "Locomotion landscape"); deterministic in seed.

    * Fig 7 initial and learned: ``seeds`` 3-traversal evaluations each, mean +- sd (mm/s);
    * the coefficient of variation of the 3-traversal average of the initial gait over
      ``cv_repeats`` evaluations (the paper's score noise);
    * 1-D sweeps (:data:`SWEEPS`) around the initial gait, ``sweep_traversals`` per point;
    * ``random_n`` gaits uniform in :data:`PARAM_BOUNDS`, one traversal each: the fraction that
      fall and the fraction slower than half the initial speed.

    Writes a PNG of the sweeps to ``png_path`` when given.  Returns a JSON-able dict.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    kw = {"spacing_mm": spacing_mm}
    ini, lrn = GaitParams.kohl_stone_initial(), GaitParams.kohl_stone_learned()
    out: dict = {"seed": seed, "spacing_mm": spacing_mm}
    for label, g in (("initial", ini), ("learned", lrn)):
        evals = [evaluate(g, seed * 1000 + k, 3, **kw) for k in range(seeds)]
        m, sd = _mean_sd([e.speed_mm_s for e in evals])
        out[label] = {"speed_mm_s": round(m, 2), "sd_mm_s": round(sd, 2), "evaluations": seeds,
                      "falls": sum(e.falls for e in evals),
                      "no_slip_mm_s": round(expected_speed_mm_s(g), 1),
                      "traversal_speeds_mm_s": [round(t.speed_mm_s, 2) for e in evals
                                                for t in e.traversals]}
    out["learned_over_initial"] = round(out["learned"]["speed_mm_s"]
                                        / out["initial"]["speed_mm_s"] - 1.0, 4)
    avgs = [evaluate(ini, 50_000 + seed * 1000 + k, 3, **kw).speed_mm_s for k in range(cv_repeats)]
    m, sd = _mean_sd(avgs)
    out["score_noise"] = {"mean_mm_s": round(m, 2), "sd_mm_s": round(sd, 3),
                          "cv": round(sd / m, 5) if m else None, "repeats": cv_repeats}
    todo = sweeps or SWEEPS
    with bar(len(todo), "landscape: sweeps", unit="sweep") as shown:
        out["sweeps"] = []
        for name, vals in todo.items():
            out["sweeps"].append(sweep(ini, name, vals, seed, sweep_traversals, **kw))
            shown.update(1)
    init_speed = out["initial"]["speed_mm_s"]
    rand = []
    with bar(random_n, "landscape: random gaits", unit="gait") as shown:
        for i, g in enumerate(random_gaits(random_n, rng)):
            t = traverse(g, seed * 1000 + 900 + i, **kw)
            rand.append({"speed_mm_s": round(t.speed_mm_s, 2), "falls": t.falls,
                         "completed": t.completed})
            shown.update(1)
    n = max(1, len(rand))
    out["random"] = {
        "n": len(rand),
        "fell_fraction": round(sum(r["falls"] > 0 for r in rand) / n, 3),
        "slow_fraction": round(sum(r["speed_mm_s"] < 0.5 * init_speed for r in rand) / n, 3),
        "bad_fraction": round(sum(r["falls"] > 0 or r["speed_mm_s"] < 0.5 * init_speed
                                  for r in rand) / n, 3),
        "best_mm_s": max((r["speed_mm_s"] for r in rand), default=None),
        "speeds_mm_s": [r["speed_mm_s"] for r in rand],
    }
    if png_path is not None:
        plot_sweeps(out["sweeps"], png_path, init_speed)
        out["png"] = str(png_path)
    return out


def plot_sweeps(sweeps: list[dict], path: str | Path, initial_speed_mm_s: float | None = None) -> None:
    """One panel per sweep: measured speed and the no-slip estimate against the parameter."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sweeps), figsize=(4.2 * len(sweeps), 3.6), squeeze=False)
    for ax, s in zip(axes[0], sweeps):
        ax.plot(s["values"], s["speed_mm_s"], "o-", label="measured (landmark-timed)")
        ax.plot(s["values"], s["no_slip_mm_s"], "--", color="grey", label="no-slip estimate")
        fell = [v for v, f in zip(s["values"], s["falls"]) if f]
        if fell:
            ax.plot(fell, [sp for sp, f in zip(s["speed_mm_s"], s["falls"]) if f], "rx",
                    label="fell")
        if initial_speed_mm_s:
            ax.axhline(initial_speed_mm_s, color="k", lw=0.5)
        ax.set_xlabel(s["param"])
        ax.set_ylabel("speed (mm/s)")
        top = max(max(s["speed_mm_s"]), 1.0) * 1.6
        ax.set_ylim(min(0.0, min(s["speed_mm_s"])), top)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Fig 7 initial gait: 1-D sweeps")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def bench_landscape(seed: int = 0, seeds: int = 5, spacing_mm: float = 1500.0,
                    random_n: int = 30, png_path: str | Path | None = "benchmarks/landscape.png",
                    quick: bool = False) -> dict:
    """``ers7 bench landscape --json``: :func:`landscape_report` plus the machine and wall time.

    ``quick`` runs a small version (2 seeds, 600 mm spacing, 10 random gaits) for a smoke test.
    """
    if quick:
        seeds, spacing_mm, random_n = 2, 600.0, 10
    t0 = time.perf_counter()
    rep = landscape_report(seed=seed, seeds=seeds, spacing_mm=spacing_mm, random_n=random_n,
                           png_path=png_path)
    rep["wall_s"] = round(time.perf_counter() - t0, 1)
    rep["machine"] = machine()
    return rep
