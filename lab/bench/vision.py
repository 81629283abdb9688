"""The frame source of ``ers7 bench vision``: the simulator's camera on a walking or standing robot.

It lives here because ``vision`` may not import ``fieldsim``; ``vision.bench`` is handed it.
"""

from __future__ import annotations

from fieldsim.camera_node import BenchSampler
from fieldsim.field import FieldSpec
from runtime.motion import GaitParams, MotionEngine, Walk


def make_vision_sampler(rng, field_spec_kwargs=None):
    """The vision benchmark's frame source: the simulator's camera on a walking or standing robot."""
    def walk_engine(stand: bool = False) -> MotionEngine:
        e = MotionEngine(GaitParams.kohl_stone_initial())
        if not stand:
            e.request(Walk(speed_fraction=1.0))
        return e

    return BenchSampler(rng, walk_engine, FieldSpec(**(field_spec_kwargs or {})))
