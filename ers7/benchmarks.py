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
