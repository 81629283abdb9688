"""The robot's own chest-IR floor estimate (behaviors/chest_ir.py) on the shipped stances: seed 001's
runswift_stance puts the floor past the sensor's minimum range and the capture threshold, the
lower L1 / Fig 7 stances do not (issue 31 item 3); and the estimate is where the simulator's
floor is (the body stands on its pads, not their centres)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from behaviors.acquire import AcquisitionConfig
from behaviors.chest_ir import body_pitch_rad, chest_ir_floor_mm
from ers7 import spec
from runtime.motion import GAITS_DIR, MotionEngine, load_gait

NEAR_MM = AcquisitionConfig().chest_ir_capture_mm  # the behaviour's "reads near" threshold, 110
MIN_MM = spec.CHEST_IR_RANGE_MM[0]                 # the sensor's minimum range, 100 (Sony p.13)


def _stance_legs(gait: str) -> np.ndarray:
    """The 12 leg angles the engine commands standing on ``gait``'s stance."""
    return np.array(MotionEngine(load_gait(GAITS_DIR / f"{gait}.toml")).step(0.0))[:spec.LEG_JOINT_COUNT]


def test_runswift_stance_puts_the_floor_well_past_the_minimum_range_and_the_capture_threshold():
    floor = chest_ir_floor_mm(_stance_legs("runswift_stance"))
    assert floor > MIN_MM + 30.0 and floor > NEAR_MM + 20.0
    # the sourced pitch: asin((132 - 100) / 130), rUNSWift's ~14 deg
    assert math.degrees(body_pitch_rad(_stance_legs("runswift_stance"))) == pytest.approx(14.25, abs=0.05)


def test_runswift_stance_is_l1_a_lifted_so_its_floor_is_farther_by_the_lift_over_the_rays_sine():
    # same pitch, body 15.9 mm higher: the ray (30 deg + pitch below the horizontal) meets the
    # floor lift / sin(44.25 deg) farther
    lifted, low = chest_ir_floor_mm(_stance_legs("runswift_stance")), chest_ir_floor_mm(_stance_legs("l1_a"))
    lift_mm = (100.0 + 132.0) / 2 - (84.07478822039587 + 116.13092652229524) / 2
    assert lifted - low == pytest.approx(lift_mm / math.sin(math.radians(30.0 + 14.25)), abs=0.5)


@pytest.mark.parametrize("gait", ["l1_a", "l1_b", "l1_c", "kohl_stone_initial", "runswift_stance"])
def test_the_robots_floor_estimate_is_where_the_simulators_ray_meets_the_floor(gait):
    # the world's truth (a test may read it; the robot never does): the chest IR's ray cast in
    # the field world, the robot settled on the stance; before the pads touched the floor the
    # estimate was ~16 mm farther than the simulator's floor on every stance
    from lab.bench.chest_ir_aim import chest_ir_aim
    row, = chest_ir_aim((gait,))
    assert row["floor_estimate_mm"] == pytest.approx(row["floor_range_mm"], abs=2.0)


@pytest.mark.parametrize("gait", ["l1_b", "kohl_stone_initial"])
def test_the_lower_stances_floor_reads_near_by_the_robots_own_estimate(gait):
    # the blind case the behaviour's chest_ir_blind_checks warning is for
    assert chest_ir_floor_mm(_stance_legs(gait)) < NEAR_MM
