"""``ers7 bench bus``: lockstep 8 ms frames per second over the bus.

The real body node and runtime link run in lockstep -- per 32 ms command buffer a Sync, four
JointState and Sensors samples, four JointCommands and a BufferDone, all encoded, sent, received
and validated -- with a controller that holds a posture and a world whose sensors never change,
so the figure is the cost of the bus protocol, not of physics.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from ers7 import spec
from ers7.contract.bus import is_in_process, open_bus
from fieldsim.node import VirtualERS7
from fieldsim.world import Battery, EmptyWorld, SensorFrame
from lab.bench.machine import compiled_kernels, machine
from lab.sim.progress import bar
from runtime.link import Link


class HoldPosture:
    """A controller that commands the measured posture back (the cheapest honest controller)."""

    finished = False

    def update(self, inp):
        return np.tile(inp.joints.angles_rad, (spec.FRAMES_PER_BUFFER, 1))

    def on_link_lost(self):
        pass

    def on_link_restored(self):
        pass


class _StillWorld:
    """A world with constant sensors, so the bus benchmark measures the bus."""

    physics_dt_s = spec.TICK_S

    def __init__(self):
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


def _lockstep_ticks_per_s(bus_url: str, ticks: int, world) -> float:
    virtual = is_in_process(bus_url)
    with open_bus(bus_url) as b1, open_bus(bus_url) as b2:
        node = VirtualERS7(b1, np.random.default_rng(0), world)
        link = Link(b2, HoldPosture())
        buffers = -(-ticks // spec.FRAMES_PER_BUFFER)
        t0 = time.perf_counter()
        for _ in range(buffers):
            node.publish_buffer()
            while link.last_done_tick != node.buffer_tick:
                link.poll(0.0 if virtual else 0.05)
            node.wait_buffer_done()
            node.advance_buffer()
        dt = time.perf_counter() - t0
        ticks = node.stats.ticks
        assert node.stats.missing_commands == 0, "benchmark lost commands"
    return ticks / dt


#: the parts of a lockstep buffer ``local_us_per_buffer_by_phase`` times, in the order they run
PHASES = ("body_publish", "runtime_answer", "body_hears_answer", "body_plays_frames")


def _lockstep_phases_us(bus_url: str, ticks: int, world) -> dict[str, float]:
    """Microseconds a 32 ms buffer in each part of the lockstep loop (:data:`PHASES`): the body's
    Sync and samples, the runtime's handling of them and its answer, the body's receipt of the
    answer, its four frames played.  Its own run, after the timed ones: the clock calls between
    the parts cost ~0.1 us each, which the ticks/s figures do not carry."""
    virtual = is_in_process(bus_url)
    clock = time.perf_counter
    spent = dict.fromkeys(PHASES, 0.0)
    with open_bus(bus_url) as b1, open_bus(bus_url) as b2:
        node = VirtualERS7(b1, np.random.default_rng(0), world)
        link = Link(b2, HoldPosture())
        buffers = -(-ticks // spec.FRAMES_PER_BUFFER)
        for _ in range(buffers):
            t0 = clock()
            node.publish_buffer()
            t1 = clock()
            while link.last_done_tick != node.buffer_tick:
                link.poll(0.0 if virtual else 0.05)
            t2 = clock()
            node.wait_buffer_done()
            t3 = clock()
            node.advance_buffer()
            t4 = clock()
            for part, dt in zip(PHASES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
                spent[part] += dt
    return {part: round(v / buffers * 1e6, 1) for part, v in spent.items()}


def vcan_available() -> bool:
    return os.path.exists("/sys/class/net/vcan0")


def bench_bus(ticks: int = 5000, vcan: str = "auto", repeat: int = 1) -> dict:
    """Lockstep ticks/s on each bus; a bar on a terminal counts the runs (it is drawn between
    them, never inside a timed loop).

    With ``repeat`` > 1 the buses are measured in turn that many times: each figure is the best
    run, ``<bus>_ticks_per_s_runs`` lists every run and ``<bus>_ticks_per_s_median`` their median
    (the hosts' speed varies by +-15 % run to run).  ``local_us_per_buffer_by_phase`` splits a
    local buffer into :data:`PHASES`, from one more run.  ``target_ticks_per_s`` is issue 10's
    target for ``local``."""
    if not (isinstance(repeat, int) and repeat >= 1):
        raise ValueError(f"repeat must be a positive integer, got {repeat!r}")
    # the servos' kernels are loaded (or compiled) before the timed runs, not inside the first
    out = {"ticks": ticks, "machine": machine(), "kernels": compiled_kernels()}
    with_vcan = vcan == "yes" or (vcan == "auto" and vcan_available())
    buses = [("virtual", "virtual:bench", ticks, _StillWorld),
             ("virtual_with_empty_world", "virtual:bench", ticks, EmptyWorld),
             ("local", "local:bench", ticks, _StillWorld)]
    if with_vcan:
        buses.append(("vcan", "socketcan:vcan0", max(ticks // 5, 200), _StillWorld))
    runs: dict[str, list[float]] = {name: [] for name, *_ in buses}
    with bar(len(buses) * repeat, "bench bus", unit="bus") as shown:
        for _ in range(repeat):
            for name, url, n, world in buses:
                runs[name].append(round(_lockstep_ticks_per_s(url, n, world()), 1))
                shown.update(1)
    for name, figures in runs.items():
        out[f"{name}_ticks_per_s"] = max(figures)
        if repeat > 1:
            out[f"{name}_ticks_per_s_runs"] = figures
            out[f"{name}_ticks_per_s_median"] = round(statistics.median(figures), 1)
    for name in ("virtual", "local"):
        out[f"{name}_us_per_tick"] = round(1e6 / out[f"{name}_ticks_per_s"], 1)
    # where a local buffer's time goes (its own run: the timed ones carry no clock calls inside)
    out["local_us_per_buffer_by_phase"] = _lockstep_phases_us("local:bench", ticks, _StillWorld())
    out["target_ticks_per_s"] = 20000  # issue 10's, for local (issue 2's, for any bus, was 5,000)
    out.setdefault("vcan_ticks_per_s", None)
    return out


