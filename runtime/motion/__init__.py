"""Motion: the seed 002 trot (half-elliptical loci + IK), head control, capture motion and kicks.

>>> from runtime.motion import MotionEngine, GaitParams, Walk
>>> engine = MotionEngine(GaitParams.kohl_stone_learned())
>>> engine.request(Walk())
>>> engine.step(0.0).shape
(15,)
"""

from runtime.motion.engine import MotionEngine, MotionStatus
from runtime.motion.gait import (FIG7_INITIAL, FIG7_LEARNED, GAIT_PARAM_NAMES, GAITS_DIR, L1_GAITS, PARAM_BOUNDS,
                                 GaitParams, ParamBound,
                                 expected_speed_mm_s, foot_targets_mm, gait_file_text, load_gait)
from runtime.motion.requests import Capture, HeadPosture, Kick, Stand, TurnInPlace, Walk

__all__ = [
    "MotionEngine", "MotionStatus", "GaitParams", "ParamBound", "PARAM_BOUNDS", "GAIT_PARAM_NAMES",
    "GAITS_DIR", "FIG7_INITIAL", "FIG7_LEARNED", "L1_GAITS", "load_gait", "gait_file_text", "expected_speed_mm_s", "foot_targets_mm",
    "Stand", "Walk", "TurnInPlace", "HeadPosture", "Capture", "Kick",
]
