"""The learner: policy spaces, ask/tell optimisers with JSON state, evaluators, resumable runs,
statistics and the seed 003 benchmarks (see ``docs/learner.md``).

Importing this package needs neither OpenCV, a CAN driver, Ray, pycma, nevergrad nor cocoex;
those load only when the optimiser, evaluator back end or benchmark that needs them is chosen.
"""

from .errors import CheckpointError, LearnerError, ScoreError, UnknownNameError
from .optimiser import OPTIMISERS, Optimiser, make_optimiser, restore_optimiser
from .space import Param, PolicySpace, get_space, register_space, space_names

__all__ = [
    "CheckpointError",
    "LearnerError",
    "ScoreError",
    "UnknownNameError",
    "OPTIMISERS",
    "Optimiser",
    "make_optimiser",
    "restore_optimiser",
    "Param",
    "PolicySpace",
    "get_space",
    "register_space",
    "space_names",
]
