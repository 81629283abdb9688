"""``ers7 bench motion``: the cost of one 8 ms tick with gait, bus, servos, body and physics."""

from __future__ import annotations

import time

import numpy as np

from ers7 import spec
from ers7.contract.bus import open_bus
from fieldsim.field_world import FieldWorld
from fieldsim.node import VirtualERS7
from fieldsim.servo import ServoBank
from lab.bench.machine import compiled_kernels, machine
from lab.sim.progress import bar
from lab.sim.run import lockstep_buffer
from runtime.link import Link
from runtime.motion import GaitParams, MotionEngine, Walk
from runtime.walk import WalkController


def bench_motion(ticks: int = 3000) -> dict:
    """Cost of one 8 ms tick with gait engine + bus + servos + body + physics, lockstep, in process.

    Also times the parts alone (same gait, same number of ticks) so the report says what
    dominates.  The robot trots the Fig 7 initial gait across the open field.
    """
    gait = GaitParams.kohl_stone_initial()
    out = {"ticks": ticks, "machine": machine(), "kernels": compiled_kernels(), "target_us_per_tick": 100.0}

    def fresh_world():
        w = FieldWorld()
        w.place_robot(-2000.0, 0.0, 0.0)
        return w

    stand = MotionEngine(gait).step(0.0)
    # the whole tick on python-can's virtual bus (the documented default) and on our local one
    shown = bar(3, "bench motion", unit="part")  # drawn between timed loops only
    for key, url in (("virtual_full_tick_us", "virtual:bench-motion"), ("full_tick_us", "local:bench-motion")):
        shown.update(1)
        with open_bus(url) as b1, open_bus(url) as b2:
            node = VirtualERS7(b1, np.random.default_rng(0), fresh_world(), initial_rad=stand)
            link = Link(b2, WalkController(gait, stand_s=0.0))
            t0 = time.perf_counter()
            while node.stats.ticks < ticks:
                lockstep_buffer(node, link)
            out[key] = round((time.perf_counter() - t0) / node.stats.ticks * 1e6, 1)
            out["falls"] = node.world.ground_truth()["falls"]
            node.close()
    out["bus"] = "local"

    shown.update(1)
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
    shown.close()
    return out
