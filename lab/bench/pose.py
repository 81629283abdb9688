"""``ers7 bench pose``: the robot's pose estimate against ground truth over acquisition trials.

Runs ``scenarios/acquire.toml`` (``trials`` trials, seeded, lockstep, whole stack) with a lab-side
observer that reads, every command buffer, the world's true robot pose and ball and the robot's
own estimate (``WorldModelPercepts.pose()``: None when the localiser is not confident).  Ground
truth is read here only; the robot never sees it.

Scores (JSON keys): ``position_error_mm`` and ``heading_error_deg`` (median and 90th percentile
over the buffers where the robot gave a pose), ``confident_share`` (buffers with a pose over all
buffers), ``confident_wrong_share`` (of those, the share more than 500 mm or 45 degrees off),
``kicks`` and ``kicks_correct_share`` (each kick's side against the side the field centre truly
lay on when the robot decided it), and ``wall_start_share``: the share of trials whose ball lay
within ``wall_mm`` (300) of a wall or corner at the trial's start, from ground truth -- what the
kick is for (seed 000: "to keep the ball in the open field").  ``kick="default"`` runs the same
trials with the robot's localiser removed before its first sighting, so it always kicks to its
default side: the before of issue 11 item 3.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from behaviors.acquire import field_centre_side
from ers7.errors import ConfigError
from lab.bench.machine import machine
from lab.bench.trial import acquisition_scenario
from lab.sim.progress import on_terminal
from lab.sim.run import run_scenario
from runtime.localisation import Pose2D

KICK_MODES = ("pose", "default")
WALL_MM = 300.0
WRONG_MM, WRONG_DEG = 500.0, 45.0


class PoseObserver:
    """A ``run_scenario`` observer: each buffer's true pose and ball beside the robot's estimate."""

    def __init__(self, kick: str) -> None:
        self.kick = kick
        self.t: list[float] = []
        self.truth: list[tuple[float, float, float]] = []
        self.ball: list[tuple[float, float]] = []
        self.est: list[Pose2D | None] = []
        self.world = None
        self.controller = None

    def __call__(self, node, world, controller) -> None:
        if self.world is None:
            self.world, self.controller = world, controller
            if self.kick == "default":
                # the before: no localiser, so pose() is None and every kick goes the default way
                controller.behavior.percepts.localiser = None
        gt = world.ground_truth()
        r, b = gt["robot"], gt["ball"]
        self.t.append(float(gt["time_s"]))
        self.truth.append((r["x_mm"], r["y_mm"], r["heading_rad"]))
        self.ball.append((b["x_mm"], b["y_mm"]))
        self.est.append(controller.behavior.percepts.pose())

    def at(self, t_s: float) -> int:
        """Index of the first buffer at or after sim time ``t_s`` (the last one if none)."""
        return min(bisect.bisect_left(self.t, t_s - 1e-9), len(self.t) - 1)


def _pct(xs, q):
    return float(np.percentile(xs, q)) if xs else None


def score(obs: PoseObserver, results: list[dict], wall_mm: float = WALL_MM) -> dict:
    """The bench's scores (module docstring) from an observer's records and the trial results."""
    pos, head, wrong = [], [], 0
    for (x, y, h), e in zip(obs.truth, obs.est):
        if e is None:
            continue
        d = math.hypot(e.x_mm - x, e.y_mm - y)
        a = abs(math.degrees(math.remainder(e.heading_rad - h, math.tau)))
        pos.append(d)
        head.append(a)
        wrong += d > WRONG_MM or a > WRONG_DEG
    g = obs.world.field.geometry
    kicks, correct = 0, 0
    at_wall = 0
    for r in results:
        i = obs.at(r["start_s"])
        bx, by = obs.ball[i]
        at_wall += not g.inside(bx, by, wall_mm)
        if r.get("kick") is not None:
            x, y, h = obs.truth[obs.at(r["end_s"])]
            kicks += 1
            correct += r["kick"] == field_centre_side(Pose2D(x, y, h))
    n = len(obs.est)
    return {
        "buffers": n,
        "confident_share": len(pos) / n if n else None,
        "confident_wrong_share": wrong / len(pos) if pos else None,
        "position_error_mm": {"median": _pct(pos, 50), "p90": _pct(pos, 90)},
        "heading_error_deg": {"median": _pct(head, 50), "p90": _pct(head, 90)},
        "kicks": kicks,
        "kicks_correct_share": correct / kicks if kicks else None,
        "trials": len(results),
        "wall_start_trials": at_wall,
        "wall_start_share": at_wall / len(results) if results else None,
        "wall_mm": wall_mm,
    }


def bench_pose(trials: int = 48, seed: int = 0, kick: str = "pose", bus_url: str = "local:bench-pose") -> dict:
    """Acquisition trials scored for the pose estimate (module docstring).  Raises ``ConfigError``
    for a trial count below 1 or an unknown ``kick`` mode."""
    if not (isinstance(trials, int) and not isinstance(trials, bool) and trials >= 1):
        raise ConfigError(f"bench pose: trials = {trials!r} must be an integer >= 1")
    if kick not in KICK_MODES:
        raise ConfigError(f"bench pose: kick = {kick!r}; valid: {', '.join(KICK_MODES)}")
    obs = PoseObserver(kick)
    with acquisition_scenario(trials, max_robot_time_s=100.0 * trials + 200.0) as sc:
        r = run_scenario(sc, bus_url=bus_url, seed=seed, observer=obs, progress=on_terminal())
    results = obs.controller.results.to_json_dict()["results"]
    out = {"kick": kick, "seed": seed, "captures": r["captures"], "score": r.get("score"),
           "robot_time_s": r["robot_time_s"], "wall_time_s": r["wall_time_s"], "machine": machine()}
    out.update(score(obs, results))
    return out


def format_report(res: dict) -> str:
    def f(v, spec=".3g"):
        return "n/a" if v is None else format(v, spec)
    pe, he = res["position_error_mm"], res["heading_error_deg"]
    return "\n".join([
        f"pose benchmark: {res['trials']} acquisition trials, seed {res['seed']}, kick {res['kick']}",
        f"  position error mm     median {f(pe['median'])}  p90 {f(pe['p90'])}",
        f"  heading error deg     median {f(he['median'])}  p90 {f(he['p90'])}",
        f"  confident share       {f(res['confident_share'])} (of them wrong by > {WRONG_MM:g} mm or "
        f"{WRONG_DEG:g} deg: {f(res['confident_wrong_share'])})",
        f"  kicks                 {res['kicks']}, toward the field centre: {f(res['kicks_correct_share'])}",
        f"  trials starting at a wall (ball within {res['wall_mm']:g} mm): {res['wall_start_trials']} "
        f"= {f(res['wall_start_share'])}",
        f"  captures {res['captures']}; robot {res['robot_time_s']:.0f} s in {res['wall_time_s']:.0f} s wall",
    ])


def add_bench_command(bench_subparsers, count_type=int, positive_count_type=int) -> None:
    """Register ``pose`` under ``ers7 bench``; the CLI passes its argument types (counts that
    name a bad value)."""
    q = bench_subparsers.add_parser("pose", help="pose estimate vs ground truth over acquisition trials")
    q.add_argument("--trials", type=positive_count_type, default=48)
    q.add_argument("--seed", type=count_type, default=0)
    q.add_argument("--kick", choices=KICK_MODES, default="pose",
                   help="pose: kick by the pose estimate; default: no localiser (the before)")
    q.add_argument("--json", action="store_true")

    def run(a) -> int:
        import json

        res = bench_pose(trials=a.trials, seed=a.seed, kick=a.kick)
        print(json.dumps(res, sort_keys=True) if a.json else format_report(res))
        return 0

    q.set_defaults(func=run)
