"""A run that ends on the peer's word says so: ``ended_by: peer`` and exit 3, unless the job was the peer's."""

from __future__ import annotations

import threading
from types import SimpleNamespace as NS

from lab.sim.run import EXIT_ENDED_BY_PEER, _body_end, _robot_end, exit_status, run_body, run_robot

from tests.conftest import ROOT


def test_the_body_ending_a_runtime_job_is_not_success_but_ending_a_walk_is():
    link, ctl = NS(body_done=True), NS(finished=False)
    assert _robot_end(link, ctl, world_ends=False) == {"finished": False, "ended_by": "peer"}
    assert exit_status(_robot_end(link, ctl, world_ends=False)) == EXIT_ENDED_BY_PEER == 3
    assert exit_status(_robot_end(link, ctl, world_ends=True)) == 0
    assert exit_status(_robot_end(NS(body_done=False), ctl, False)) == 1  # timeout


def test_the_runtime_ending_a_walk_early_is_not_success_but_ending_its_own_job_is():
    node = NS(driver=NS(finished=False), peer_done=True, stats=NS(ticks=10))
    assert exit_status(_body_end(node, None, False, world_ends=True)) == 3
    assert exit_status(_body_end(node, None, False, world_ends=False)) == 0
    node = NS(driver=NS(finished=False), peer_done=False, stats=NS(ticks=10))
    assert _body_end(node, 10, True, False)["ended_by"] == "max_ticks" and exit_status(_body_end(node, 10, True, False)) == 0
    assert exit_status(_body_end(node, 10, False, False)) == 1  # the scenario's time limit, not finished


def test_two_halves_of_a_posture_run_report_who_ended_it(channel_name):
    out = {}
    url = f"virtual:{channel_name}"
    robot = threading.Thread(target=lambda: out.setdefault(
        "robot", run_robot(bus_url=url, scenario=ROOT / "scenarios" / "posture.toml", max_wall_s=120)))
    robot.start()
    body = run_body(bus_url=url, scenario=ROOT / "scenarios" / "posture.toml", seed=0, realtime=False,
                    max_ticks=None, wait_s=30)
    robot.join(timeout=60)
    assert out["robot"]["ended_by"] == "self" and exit_status(out["robot"]) == 0
    assert body["ended_by"] == "peer" and body["finished"] and exit_status(body) == 0
