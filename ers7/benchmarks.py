"""Benchmarks of the foundation (``ers7 bench bus``).  Results go to ``benchmarks/RESULTS.md``.

The bus benchmark runs the real body node and runtime link in lockstep -- Sync, JointState,
Sensors, JointCommand, TickDone every tick, all encoded, sent, received and validated -- with a
controller that holds a posture, so the figure is the cost of the bus protocol, not of physics.
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError


class _Hold:
    """A controller that commands the measured posture back (the cheapest honest controller)."""

    finished = False

    def update(self, inp):
        return inp.joints.angles_rad

    def on_link_lost(self):
        pass

    def on_link_restored(self):
        pass


class _StillWorld:
    """A world with constant sensors, so the bus benchmark measures the bus."""

    physics_dt_s = spec.TICK_S

    def __init__(self):
        from fieldsim.world import Battery, SensorFrame

        self.battery = Battery()
        self._frame = SensorFrame(paws=(True, True, True, True))

    def step(self, dt_s, servos):
        pass

    def sense(self, servos, rng):
        return self._frame

    def ground_truth(self):
        return {}

    def close(self):
        pass


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "machine": platform.machine()}


def _lockstep_ticks_per_s(bus_url: str, ticks: int, world) -> float:
    from ers7.contract.bus import is_in_process, open_bus
    from fieldsim.node import VirtualERS7
    from runtime.link import Link

    virtual = is_in_process(bus_url)
    with open_bus(bus_url) as b1, open_bus(bus_url) as b2:
        node = VirtualERS7(b1, np.random.default_rng(0), world)
        link = Link(b2, _Hold())
        t0 = time.perf_counter()
        for _ in range(ticks):
            node.publish_tick()
            while link.last_done_tick != node.tick:
                link.poll(0.0 if virtual else 0.05)
            node.wait_tick_done()
            node.advance()
        dt = time.perf_counter() - t0
        assert node.stats.missing_commands == 0, "benchmark lost commands"
    return ticks / dt


def vcan_available() -> bool:
    return os.path.exists("/sys/class/net/vcan0")


def bench_bus(ticks: int = 5000, vcan: str = "auto") -> dict:
    from fieldsim.world import EmptyWorld

    out = {"ticks": ticks, "machine": machine()}
    out["virtual_ticks_per_s"] = round(_lockstep_ticks_per_s("virtual:bench", ticks, _StillWorld()), 1)
    out["virtual_us_per_tick"] = round(1e6 / out["virtual_ticks_per_s"], 1)
    out["virtual_with_empty_world_ticks_per_s"] = round(
        _lockstep_ticks_per_s("virtual:bench", ticks, EmptyWorld()), 1)
    out["local_ticks_per_s"] = round(_lockstep_ticks_per_s("local:bench", ticks, _StillWorld()), 1)
    out["local_us_per_tick"] = round(1e6 / out["local_ticks_per_s"], 1)
    out["target_ticks_per_s"] = 5000
    if vcan == "yes" or (vcan == "auto" and vcan_available()):
        out["vcan_ticks_per_s"] = round(_lockstep_ticks_per_s("socketcan:vcan0", max(ticks // 5, 200),
                                                              _StillWorld()), 1)
    else:
        out["vcan_ticks_per_s"] = None
    return out


def bench_motion(ticks: int = 3000) -> dict:
    """Cost of one 8 ms tick with gait engine + bus + servos + body + physics, lockstep, in process.

    Also times the parts alone (same gait, same number of ticks) so the report says what
    dominates.  The robot trots the Fig 7 initial gait across the open field.
    """
    from ers7.contract.bus import open_bus
    from ers7.launcher import lockstep_tick
    from fieldsim.field_world import FieldWorld
    from fieldsim.node import VirtualERS7
    from fieldsim.servo import ServoBank
    from runtime.link import Link
    from runtime.motion import GaitParams, MotionEngine, Walk
    from runtime.walk import WalkController

    gait = GaitParams.kohl_stone_initial()
    out = {"ticks": ticks, "machine": machine(), "target_us_per_tick": 100.0}

    def fresh_world():
        w = FieldWorld()
        w.place_robot(-2000.0, 0.0, 0.0)
        return w

    stand = MotionEngine(gait).step(0.0)
    # the whole tick on python-can's virtual bus (the documented default) and on our local one
    for key, url in (("virtual_full_tick_us", "virtual:bench-motion"), ("full_tick_us", "local:bench-motion")):
        with open_bus(url) as b1, open_bus(url) as b2:
            node = VirtualERS7(b1, np.random.default_rng(0), fresh_world(), initial_rad=stand)
            link = Link(b2, WalkController(gait, stand_s=0.0))
            t0 = time.perf_counter()
            for _ in range(ticks):
                lockstep_tick(node, link)
            out[key] = round((time.perf_counter() - t0) / ticks * 1e6, 1)
            out["falls"] = node.world.ground_truth()["falls"]
            node.close()
    out["bus"] = "local"

    eng = MotionEngine(gait)
    eng.request(Walk())
    t0 = time.perf_counter()
    targets = [eng.step(k * spec.TICK_S) for k in range(ticks)]
    out["gait_engine_us"] = round((time.perf_counter() - t0) / ticks * 1e6, 1)

    servos = ServoBank(np.random.default_rng(0), initial_rad=stand)
    world = fresh_world()
    rng = np.random.default_rng(1)
    t_servo = t_world = t_sense = 0.0
    for q in targets:
        a = time.perf_counter()
        servos.command(q)
        servos.step(spec.TICK_S)
        b = time.perf_counter()
        world.step(spec.TICK_S, servos)
        c = time.perf_counter()
        world.sense(servos, rng)
        d = time.perf_counter()
        t_servo += b - a
        t_world += c - b
        t_sense += d - c
    out["servos_us"] = round(t_servo / ticks * 1e6, 1)
    out["body_and_physics_us"] = round(t_world / ticks * 1e6, 1)
    out["sensors_us"] = round(t_sense / ticks * 1e6, 1)
    parts = out["gait_engine_us"] + out["servos_us"] + out["body_and_physics_us"] + out["sensors_us"]
    out["bus_and_link_us"] = round(out["full_tick_us"] - parts, 1)
    out["realtime_factor"] = round(spec.TICK_S * 1e6 / out["full_tick_us"], 1)
    return out


def make_vision_sampler(rng, field_spec_kwargs=None):
    """The vision benchmark's frame source: the simulator's camera on a walking or standing robot.

    Lives here because ``vision`` may not import ``fieldsim``.
    """
    from fieldsim.camera_node import BenchSampler
    from fieldsim.field import FieldSpec
    from runtime.motion import GaitParams, MotionEngine, Walk

    def walk_engine(stand: bool = False) -> MotionEngine:
        e = MotionEngine(GaitParams.kohl_stone_initial())
        if not stand:
            e.request(Walk(speed_fraction=1.0))
        return e

    return BenchSampler(rng, walk_engine, FieldSpec(**(field_spec_kwargs or {})))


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


def bench_trial(trials: int = 4, seed: int = 0, profile: bool = True, bus_url: str = "local:bench-trial") -> dict:
    """Robot-time seconds per wall second of acquisition trials with the whole stack in the loop.

    Runs ``scenarios/acquire.toml`` (shortened to ``trials``) in lockstep on an in-process bus
    (``local:``, ers7's python-can bus without per-receiver deep copies; ``bus_url`` may name
    another): camera frames rendered into the shared-memory ring, vision, world model, the Fig 3
    behaviour, gait engine, servos, body model and pymunk.  A second, profiled run gives each
    part's share.
    """
    import cProfile
    import pstats
    import tempfile
    from pathlib import Path

    from ers7.launcher import run_scenario

    src = Path(__file__).resolve().parents[1] / "scenarios" / "acquire.toml"
    text = src.read_text().replace("trials = 12", f"trials = {int(trials)}")
    with tempfile.TemporaryDirectory() as d:
        sc = Path(d) / "acquire.toml"
        sc.write_text(text)
        r = run_scenario(sc, bus_url=bus_url, seed=seed)
        out = {"bus": bus_url, "trials": r["trials"], "captures": r["captures"], "robot_time_s": r["robot_time_s"],
               "wall_time_s": r["wall_time_s"], "realtime_factor": r["realtime_factor"], "target_realtime_factor": 30,
               "camera_frames": r["camera"]["frames"], "machine": machine()}
        if profile:
            prof = cProfile.Profile()
            prof.enable()
            run_scenario(sc, bus_url=bus_url, seed=seed)
            prof.disable()
            st = pstats.Stats(prof)
            total = max(v[3] for v in st.stats.values())  # the outermost call's cumulative time
            shares = {}
            for name, (file, func) in _TRIAL_PARTS.items():
                cum = sum(v[3] for (f, _, fn), v in st.stats.items() if f.endswith(file) and fn == func)
                shares[name] = round(cum / total, 3)
            out["cost_shares"] = shares
    return out


#: The policies ``bench_landing`` compares, per capture sensor: (label, policy), the seeds' own.
LANDING_POLICIES = {
    "head_tilt": (  # seed 000 Table 3
        ("seed000_initial", {"slowdown_dist_mm": 200.0, "slowdown_factor": 0.8, "capture_angle_deg": 15.0,
                             "capture_dist_mm": 110.0, "turn_cutoff_deg": 90.0}),
        ("seed000_learned_gait_a", {"slowdown_dist_mm": 193.0, "slowdown_factor": 1.0, "capture_angle_deg": 32.0,
                                    "capture_dist_mm": 155.0, "turn_cutoff_deg": 80.0}),
    ),
    "chest_ir": (  # seed 001 Table II
        ("seed001_initial", {"slowdown_dist_mm": 200.0, "slowdown_factor": 0.7, "capture_angle_deg": 15.0,
                             "capture_dist_mm": 110.0}),
        ("seed001_best_pg", {"slowdown_dist_mm": 125.4, "slowdown_factor": 1.0, "capture_angle_deg": 17.4,
                             "capture_dist_mm": 152.4}),
    ),
}


def _landing_run(job: tuple) -> dict:
    """One (policy, seed) cell of the landing table; a top-level function so a pool can pickle it."""
    label, policy, seed, trials, sensor, gait = job
    from ers7.tasks import AcquisitionTask

    task = AcquisitionTask(trials=trials, capture_sensor=sensor, gait=gait)
    try:
        r = task.report(policy, seed)
    finally:
        task.close()
    truth = r.get("outcomes_truth") or {}
    return {"policy": label, "seed": seed, "trials": r["trials"], "captures": r["captures"],
            "captures_truth": truth.get("captured", 0),
            "outcomes": {k: v for k, v in r["outcomes"].items() if v},
            "outcomes_truth": truth, "chest_ir_blind_checks": r.get("chest_ir_blind_checks", 0),
            "robot_time_s": r["robot_time_s"]}


def bench_landing(trials: int = 24, seeds=(1, 2, 3, 4), capture_sensor: str = "head_tilt",
                  gait: str = "kohl_stone_learned", robots: int = 2, progress: bool = True) -> dict:
    """Where acquisition lands (issue 5 item 8): the seeds' initial and learned policies, whole stack.

    Every (policy, seed) cell is ``trials`` trials of ``scenarios/acquire.toml``'s random
    open-field starts (``ers7.tasks.AcquisitionTask``); cells run on ``robots`` processes and the
    result does not depend on how many.  Scores are the robot's own counts, with ground truth's
    count beside them and Wilson 95 % intervals over all seeds.
    """
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing as mp

    from tqdm import tqdm

    from learner.stats import wilson_interval

    if capture_sensor not in LANDING_POLICIES:
        raise ConfigError(f"capture_sensor {capture_sensor!r} is not valid; valid: {', '.join(LANDING_POLICIES)}")
    if not (isinstance(trials, int) and trials >= 1):
        raise ConfigError(f"trials {trials!r} must be an integer >= 1")
    if not (isinstance(robots, int) and robots >= 1):
        raise ConfigError(f"robots {robots!r} must be an integer >= 1")
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ConfigError("seeds must name at least one seed")
    jobs = [(label, pol, s, trials, capture_sensor, gait)
            for label, pol in LANDING_POLICIES[capture_sensor] for s in seeds]
    wall0 = time.perf_counter()
    bar = tqdm(total=len(jobs), unit="run", desc="landing", disable=not progress)
    cells = []
    if robots == 1:
        for job in jobs:
            cells.append(_landing_run(job))
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=robots, mp_context=mp.get_context("spawn")) as pool:
            for cell in pool.map(_landing_run, jobs):
                cells.append(cell)
                bar.update()
    bar.close()
    policies = {}
    for label, pol in LANDING_POLICIES[capture_sensor]:
        mine = [c for c in cells if c["policy"] == label]
        n = sum(c["trials"] for c in mine)
        k = sum(c["captures"] for c in mine)
        kt = sum(c["captures_truth"] for c in mine)
        lo, hi = wilson_interval(k, n)
        policies[label] = {"policy": pol, "trials": n, "captures": k, "rate": round(k / n, 3),
                           "wilson95": [round(lo, 3), round(hi, 3)], "captures_truth": kt,
                           "per_seed": [c["captures"] for c in mine]}
    warnings = []
    blind = sum(c["chest_ir_blind_checks"] for c in cells)
    if blind:
        warnings.append(f"{blind} chest-IR capture checks in {sum(c['trials'] for c in cells)} trials were made "
                        "from a stance whose floor lies nearer than chest_ir_capture_mm along the sensor's "
                        "ray: the robot's counts are no evidence there (docs/behaviors.md)")
    return {"gait": gait, "capture_sensor": capture_sensor, "trials_per_seed": trials, "seeds": list(seeds),
            "policies": policies, "cells": cells, "warnings": warnings,
            "expected": ("initial roughly 15-45 %; the learned policy clearly better (seed 000 Table 3, "
                         "issue 5 item 8)") if capture_sensor == "head_tilt" else
                        "initial about 36 %, PG best about 64 % (seed 001)",
            "wall_time_s": round(time.perf_counter() - wall0, 1), "machine": machine()}
