"""Frames of one robot's camera with their truth: the source of ``ers7 bench vision`` and of the
robot's colour calibration (``ers7 vision calibrate --render``, the fit's tables).

It lives in ``lab.sim`` because ``vision`` may not import ``fieldsim`` (``vision.bench`` and
``vision.calibrate`` are handed these), and because the benches, the experiments and the CLI
above all use it.
"""

from __future__ import annotations

from fieldsim.camera_node import BenchSampler
from fieldsim.field import FieldSpec
from runtime.motion import GaitParams, MotionEngine, Walk


def make_vision_sampler(rng, field_spec_kwargs=None, unit: int | None = None, error_scale: float | None = None):
    """The vision benchmark's frame source: the simulator's camera on a walking or standing robot.

    ``unit`` is the robot whose camera renders (:class:`fieldsim.unit.RobotUnit` with
    ``error_scale``; None: :data:`fieldsim.unit.DEFAULT_UNIT` at :data:`~fieldsim.unit.FITTED_ERROR_SCALE`;
    scale 0 is the clean camera); the
    run's lighting comes from a generator spawned from ``rng`` (so the sampled poses are the
    same whichever the unit)."""
    from fieldsim.unit import DEFAULT_UNIT, FITTED_ERROR_SCALE, RobotUnit

    def walk_engine(stand: bool = False) -> MotionEngine:
        e = MotionEngine(GaitParams.kohl_stone_initial())
        if not stand:
            e.request(Walk(speed_fraction=1.0))
        return e

    robot = RobotUnit(unit_id=DEFAULT_UNIT if unit is None else unit,
                      error_scale=FITTED_ERROR_SCALE if error_scale is None else error_scale)
    return BenchSampler(rng, walk_engine, FieldSpec(**(field_spec_kwargs or {})), unit=robot,
                        lighting_rng=rng.spawn(1)[0])



def render_labelled_frames(n_frames: int, unit: int | None = None, error_scale: float | None = None, seed: int = 0,
                           walking_fraction: float = 0.5):
    """Yield ``n_frames`` (yuv, labels) pairs for :func:`vision.calibrate.build_table`: frames of
    one robot's camera (``unit``, default :data:`fieldsim.unit.CALIBRATION_UNIT`, at ``error_scale``,
    default the fitted one) under one run's
    light, standing and walking as in ``ers7 bench vision``, each pixel labelled with the class
    of the object it shows (ground truth as the labeller: the ball's dark underside is labelled
    orange, as a person labelling the ball would).  Raises ``ValueError`` for a bad count."""
    import math

    import numpy as np

    from fieldsim.unit import CALIBRATION_UNIT
    from vision.colour_table import CLASSES

    if not (isinstance(n_frames, int) and n_frames >= 1):
        raise ValueError(f"n_frames must be a positive integer, got {n_frames!r}")
    rng = np.random.default_rng(seed)
    with make_vision_sampler(rng, None, CALIBRATION_UNIT if unit is None else unit, error_scale) as sampler:
        materials = sampler.renderer.raster.materials
        label_of = np.zeros(256, dtype=np.uint8)  # anything not a class (the room) is "none"
        for i, m in enumerate(materials):
            label_of[i] = CLASSES.index(m) if m in CLASSES else 0
        for i in range(n_frames):
            walking = math.floor((i + 1) * walking_fraction) > math.floor(i * walking_fraction)
            frame, _, _ = sampler.sample(walking)
            yield frame.yuv, label_of[frame.object_ids]
