"""Sensitivity of the capture rate to one contact value that stays an assumption (issue 28 item 4).

For each value of one parameter -- a field of :class:`fieldsim.ers7_shape.ContactGeometry`
(``torso_front_mm``, ``pocket_gap_min_mm``, ``pocket_gap_max_mm``, ``pocket_half_width_mm``,
``pinch_reach_mm``) or ``robot_restitution`` (the ball's bounce off chest, head and feet) -- it
runs the seed's initial acquisition policy (``SEED000_INITIAL``, head-tilt sensor) on one gait:
``trials`` trials on each trial seed, the same seeds for every value, so the values differ only
in the world's contact (set before anything moves, ``FieldWorld.set_contact``).  Per value: the
robot's own capture count (the seed's score), ground truth's, the failure kinds of
:func:`lab.bench.acquisition_trace.failure_kind`, and a Wilson 95 % interval on the score.

``python -m lab.bench.contact_sweep --param pocket_gap_max_mm --values 10,20,30,45 --gait l1_a
--trials 12 --seeds 1,2,3,4 --robots 2 --out benchmarks/contact_sweep/pocket_gap_max_mm.json``
(about 1 s of wall time a trial on 2 shared cores).  ``markdown`` renders a result as a table.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

from behaviors.acquisition_policy import SEED000_INITIAL
from ers7.errors import ConfigError
from fieldsim.ers7_shape import ContactGeometry
from learner.stats import wilson_interval

from .acquisition_trace import failure_kind, trace_acquisition
from .outputs import write_result

GEOMETRY_PARAMS = tuple(f.name for f in dataclasses.fields(ContactGeometry))
PARAMS = GEOMETRY_PARAMS + ("robot_restitution",)


class ContactSetup:
    """Sets one contact value on a world (picklable, for the process pool)."""

    def __init__(self, param: str, value: float) -> None:
        if param not in PARAMS:
            raise ConfigError(f"contact sweep param {param!r}; valid: {', '.join(PARAMS)}")
        self.param, self.value = param, float(value)
        if param in GEOMETRY_PARAMS:  # validates now, in the parent, not in a worker
            ContactGeometry(**{param: self.value})

    def __call__(self, world) -> None:
        if self.param == "robot_restitution":
            world.set_contact(robot_restitution=self.value)
        else:
            world.set_contact(dataclasses.replace(world.contact.geometry, **{self.param: self.value}))


def _cell(job: tuple) -> dict:
    """One (value, seed) cell: its trials' outcomes (a top-level function, for the pool)."""
    param, value, gait, trials, seed = job
    traces = trace_acquisition(SEED000_INITIAL.to_dict(), gait=gait, trials=trials, seed=seed,
                               setup=ContactSetup(param, value))
    return {"value": value, "seed": seed, "trials": len(traces),
            "captures": sum(t["outcome"] == "captured" for t in traces),
            "captures_truth": sum(failure_kind(t) == "captured" for t in traces),
            "kinds": dict(Counter(failure_kind(t) for t in traces))}


def contact_sweep(param: str, values, *, gait: str = "l1_a", trials: int = 12, seeds=(1, 2, 3, 4),
                  robots: int = 2) -> dict:
    """The sweep of ``param`` over ``values`` (module doc); cells run on ``robots`` processes.
    Raises ``ConfigError`` for an unknown parameter or a bad value, count or seed."""
    values = [float(v) for v in values]
    for v in values:
        ContactSetup(param, v)
    if not (isinstance(trials, int) and trials >= 1):
        raise ConfigError(f"contact sweep trials {trials!r} must be an integer >= 1")
    if not (isinstance(robots, int) and robots >= 1):
        raise ConfigError(f"contact sweep robots {robots!r} must be an integer >= 1")
    seeds = [int(s) for s in seeds]
    jobs = [(param, v, gait, trials, s) for v in values for s in seeds]
    if robots == 1:
        cells = [_cell(j) for j in jobs]
    else:
        with ProcessPoolExecutor(max_workers=robots, mp_context=mp.get_context("spawn")) as pool:
            cells = list(pool.map(_cell, jobs))
    rows = []
    for v in values:
        mine = [c for c in cells if c["value"] == v]
        n = sum(c["trials"] for c in mine)
        k = sum(c["captures"] for c in mine)
        kinds = Counter()
        for c in mine:
            kinds.update(c["kinds"])
        lo, hi = wilson_interval(k, n)
        rows.append({"value": v, "trials": n, "captures": k, "score": k / n if n else None,
                     "wilson95": [lo, hi], "captures_truth": sum(c["captures_truth"] for c in mine),
                     "kinds": dict(sorted(kinds.items()))})
    default = (getattr(ContactGeometry(), param) if param in GEOMETRY_PARAMS else 0.8)
    return {"param": param, "default": default, "gait": gait, "policy": "SEED000_INITIAL",
            "trials_per_seed": trials, "seeds": seeds, "rows": rows}


def markdown(result: dict) -> str:
    """The sweep as a markdown table (value, captures / trials, score and its Wilson interval)."""
    lines = [f"`{result['param']}` (default {result['default']:g}) on `{result['gait']}`, "
             f"{result['policy']}, {result['trials_per_seed']} trials x seeds {result['seeds']}:", "",
             "| value | captures / trials | score | Wilson 95 % | truth captures | failure kinds |",
             "|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lo, hi = r["wilson95"]
        mark = " (default)" if r["value"] == result["default"] else ""
        kinds = ", ".join(f"{k} {v}" for k, v in r["kinds"].items() if k != "captured")
        lines.append(f"| {r['value']:g}{mark} | {r['captures']} / {r['trials']} | {r['score']:.2f} | "
                     f"{lo:.2f}-{hi:.2f} | {r['captures_truth']} | {kinds} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lab.bench.contact_sweep", description=__doc__.split("\n")[0])
    ap.add_argument("--param", required=True, choices=PARAMS)
    ap.add_argument("--values", required=True, help="comma-separated values (negative ones: --values=-15,-10)")
    ap.add_argument("--gait", default="l1_a")
    ap.add_argument("--trials", type=int, default=12, help="trials per seed")
    ap.add_argument("--seeds", default="1,2,3,4")
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--out", default="", help="write the JSON here (and the table beside it, .md)")
    a = ap.parse_args(argv)
    r = contact_sweep(a.param, [float(v) for v in a.values.split(",")], gait=a.gait, trials=a.trials,
                      seeds=[int(s) for s in a.seeds.split(",")], robots=a.robots)
    table = markdown(r)
    print(table)
    if a.out:
        write_result(a.out, r, table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
