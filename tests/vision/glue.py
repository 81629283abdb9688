"""Test-side glue that meets both sides (as lab/cli.py does): the bench's frame source."""

from __future__ import annotations

from fieldsim.camera_node import BenchSampler
from fieldsim.field import FieldSpec
from runtime.motion import GaitParams, MotionEngine, Walk


def walk_engine(stand: bool = False) -> MotionEngine:
    e = MotionEngine(GaitParams.kohl_stone_initial())
    if not stand:
        e.request(Walk(speed_fraction=1.0))
    return e


def make_sampler(rng, field_spec_kwargs=None) -> BenchSampler:
    return BenchSampler(rng, walk_engine, FieldSpec(**(field_spec_kwargs or {})))
