"""Fig 3's search finds a ball 1.8 m behind the robot (issue 28 item 3), on a learned L1 gait and
on the Fig 7 initial gait: the far head row looks below the horizon whatever the stance's pitch."""

from __future__ import annotations

import dataclasses

import pytest

from lab.experiments.tasks import acquisition_scenario
from lab.sim.run import run_scenario
from lab.sim.scenario import BallPlacement, RobotPlacement


@pytest.mark.parametrize("gait", ["l1_a", "kohl_stone_initial"])
def test_the_search_finds_a_ball_1800_mm_behind_the_robot(gait):
    sc = acquisition_scenario(gait=gait, trials=1, trial_timeout_s=25.0)
    sc = dataclasses.replace(
        sc, max_robot_time_s=30.0,
        world=dataclasses.replace(sc.world, robot=RobotPlacement(900.0, 0.0, 0.0), ball=BallPlacement(-900.0, 0.0)),
        settings=dataclasses.replace(sc.settings, experimenter=dataclasses.replace(
            sc.settings.experimenter, random_start=False)))
    seen = []

    def observer(node, world, controller):
        b = controller.behavior.ball
        if not seen and b.valid and b.last_seen_s is not None:
            seen.append(world.ground_truth()["time_s"])

    r = run_scenario(sc, bus_url=f"local:behind{len(gait)}", seed=1, observer=observer)
    assert seen and seen[0] < 10.0  # a 3 s scan, then about half a turn at 1.5 rad/s
    assert r["results"][0]["outcome"] != "lost_ball"
