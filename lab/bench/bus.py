"""``ers7 bench bus``: lockstep 8 ms frames per second over the bus.

The real body node and runtime link run in lockstep -- per 32 ms command buffer a Sync, four
JointState and Sensors samples, four JointCommands and a BufferDone, all encoded, sent, received
and validated -- with a controller that holds a posture and a world whose sensors never change,
so the figure is the cost of the bus protocol, not of physics.
"""

from __future__ import annotations

import os
import time

import numpy as np

from ers7 import spec
from ers7.contract.bus import is_in_process, open_bus
from fieldsim.node import VirtualERS7
from fieldsim.world import Battery, EmptyWorld, SensorFrame
from lab.bench.machine import machine
from lab.progress import bar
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


def vcan_available() -> bool:
    return os.path.exists("/sys/class/net/vcan0")


def bench_bus(ticks: int = 5000, vcan: str = "auto") -> dict:
    """Lockstep ticks/s on each bus; a bar on a terminal counts the runs (it is drawn between
    them, never inside a timed loop)."""
    out = {"ticks": ticks, "machine": machine()}
    with_vcan = vcan == "yes" or (vcan == "auto" and vcan_available())
    with bar(4 if with_vcan else 3, "bench bus", unit="bus") as shown:
        out["virtual_ticks_per_s"] = round(_lockstep_ticks_per_s("virtual:bench", ticks, _StillWorld()), 1)
        out["virtual_us_per_tick"] = round(1e6 / out["virtual_ticks_per_s"], 1)
        shown.update(1)
        out["virtual_with_empty_world_ticks_per_s"] = round(
            _lockstep_ticks_per_s("virtual:bench", ticks, EmptyWorld()), 1)
        shown.update(1)
        out["local_ticks_per_s"] = round(_lockstep_ticks_per_s("local:bench", ticks, _StillWorld()), 1)
        out["local_us_per_tick"] = round(1e6 / out["local_ticks_per_s"], 1)
        shown.update(1)
        out["target_ticks_per_s"] = 5000
        if with_vcan:
            out["vcan_ticks_per_s"] = round(_lockstep_ticks_per_s("socketcan:vcan0", max(ticks // 5, 200),
                                                                  _StillWorld()), 1)
            shown.update(1)
        else:
            out["vcan_ticks_per_s"] = None
    return out


