"""The experimenter's stopwatch beside a gait trial (issue 31): the true track, kept after every
tick, and the distance and speed over an interval the robot clocked."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from ers7 import spec
from fieldsim.drivers import Stopwatch, WorldDriver


class _Inner(WorldDriver):
    def __init__(self) -> None:
        self.ticks = []

    def after_tick(self, world, tick: int) -> None:
        self.ticks.append(tick)

    def report(self) -> dict:
        return {"inner": len(self.ticks)}


def test_the_stopwatch_measures_the_true_track_and_passes_the_world_on():
    inner = _Inner()
    watch = Stopwatch(inner)
    world = SimpleNamespace(robot=SimpleNamespace(position=(0.0, 0.0)))
    for tick in range(1000):  # 8 s walking (300, 400) mm/s: 500 mm/s along a diagonal
        t_s = (tick + 1) * spec.TICK_S
        world.robot.position = (300.0 * t_s, 400.0 * t_s)
        watch.after_tick(world, tick)
    assert inner.ticks == list(range(1000)) and watch.report() == {"inner": 1000}  # the inner driver still drives
    m = watch.measure(2.0, 6.0)
    assert m["distance_mm"] == pytest.approx(2000.0) and m["speed_mm_s"] == pytest.approx(500.0)
    assert watch.position_at(4.0) == pytest.approx((1200.0, 1600.0))
    # outside the run, or an empty interval: nothing to measure
    assert watch.measure(2.0, 9.0) is None and watch.measure(3.0, 3.0) is None and watch.position_at(-1.0) is None
    assert not watch.finished and math.isclose(watch.measure(0.008, 8.0)["speed_mm_s"], 500.0)
