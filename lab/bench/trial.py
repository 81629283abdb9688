"""``ers7 bench trial``: robot seconds per wall second of acquisition trials, the whole stack in the loop."""

from __future__ import annotations

import contextlib
import cProfile
import pstats
import statistics
import tempfile
from pathlib import Path

from lab.bench.machine import compiled_kernels, machine
from lab.paths import SCENARIOS_DIR
from lab.sim.progress import on_terminal
from lab.sim.run import run_scenario

#: Functions whose cumulative time ``bench_trial`` reports as cost shares.
_TRIAL_PARTS = {
    "camera_render": ("fieldsim/camera.py", "render"),
    "vision": ("vision/recognise.py", "process"),
    "body_and_physics": ("fieldsim/field_world.py", "step"),
    "sensors": ("fieldsim/field_world.py", "sense"),
    "gait_engine": ("runtime/motion/engine.py", "step"),
    "servos": ("fieldsim/servo.py", "step"),
    "behaviour": ("behaviors/controllers.py", "update"),
}


@contextlib.contextmanager
def acquisition_scenario(trials: int, max_robot_time_s: float | None = None):
    """``scenarios/acquire.toml`` shortened to ``trials`` trials (and, if given, its robot-time
    limit set), as a file in a temporary folder for the ``with`` block."""
    text = (SCENARIOS_DIR / "acquire.toml").read_text().replace("trials = 12", f"trials = {trials}")
    if max_robot_time_s is not None:
        text = text.replace("max_robot_time_s = 1200.0", f"max_robot_time_s = {max_robot_time_s}")
    with tempfile.TemporaryDirectory() as d:
        sc = Path(d) / "acquire.toml"
        sc.write_text(text)
        yield sc


def bench_trial(trials: int = 4, seed: int = 0, profile: bool = True, bus_url: str = "local:bench-trial",
                repeat: int = 1) -> dict:
    """Robot-time seconds per wall second of acquisition trials with the whole stack in the loop.

    Runs ``scenarios/acquire.toml`` (shortened to ``trials``), after one untimed warm-up run and
    with OpenCV kept to this thread as in a learning task, in lockstep on an in-process bus
    (``local:``, ers7's python-can bus without per-receiver deep copies; ``bus_url`` may name
    another): camera frames rendered into the shared-memory ring, vision, world model, the Fig 3
    behaviour, gait engine, servos, body model and pymunk.  A second, profiled run gives each
    part's share.

    With ``repeat`` > 1 the timed run is made that many times: ``realtime_factor`` is the best,
    ``realtime_factor_runs`` each run's and ``realtime_factor_median`` their median (the hosts'
    speed varies by +-15 % run to run).  Every repeat must give the same report apart from its
    wall time (the simulation is deterministic); a difference raises ``AssertionError``.
    """
    if not (isinstance(repeat, int) and repeat >= 1):
        raise ValueError(f"repeat must be a positive integer, got {repeat!r}")
    from lab.process import one_core_per_robot

    kernels = compiled_kernels()  # before the timed runs: a first compile takes seconds
    one_core_per_robot()  # as every learning task runs: OpenCV on this thread, not on both cores
    with acquisition_scenario(int(trials)) as sc:
        # one untimed run first: the colour table, the camera's maps and the caches warm, as in a
        # learning run, where they are paid once for hundreds of trials
        run_scenario(sc, bus_url=bus_url, seed=seed)
        runs = [run_scenario(sc, bus_url=bus_url, seed=seed, progress=on_terminal()) for _ in range(repeat)]
        for other in runs[1:]:
            if _without_wall(other) != _without_wall(runs[0]):
                raise AssertionError("bench trial: two runs with the same seed gave different reports")
        r = max(runs, key=lambda x: x["realtime_factor"])
        out = {"bus": bus_url, "trials": r["trials"], "captures": r["captures"], "robot_time_s": r["robot_time_s"],
               "wall_time_s": r["wall_time_s"], "realtime_factor": r["realtime_factor"], "target_realtime_factor": 30,
               "camera_frames": r["camera"]["frames"], "machine": machine(), "kernels": kernels}
        if repeat > 1:
            factors = [x["realtime_factor"] for x in runs]
            out["realtime_factor_runs"] = factors
            out["realtime_factor_median"] = round(statistics.median(factors), 2)
        if profile:
            prof = cProfile.Profile()
            prof.enable()
            run_scenario(sc, bus_url=bus_url, seed=seed, progress=on_terminal())
            prof.disable()
            st = pstats.Stats(prof)
            total = max(v[3] for v in st.stats.values())  # the outermost call's cumulative time
            shares = {}
            for name, (file, func) in _TRIAL_PARTS.items():
                cum = sum(v[3] for (f, _, fn), v in st.stats.items() if f.endswith(file) and fn == func)
                shares[name] = round(cum / total, 3)
            out["cost_shares"] = shares
    return out


def _without_wall(report: dict) -> dict:
    """A run's report less what depends on the wall clock."""
    return {k: v for k, v in report.items() if k not in ("wall_time_s", "realtime_factor")}
