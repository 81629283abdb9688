"""Layered learning (seed 000 §2.2), in three parts: the experiment file's schema
(:mod:`~lab.experiments.layered.schema`), the run (:mod:`~lab.experiments.layered.run`, which
registers ``kind = "layered"`` with ``ers7 learn``) and what it measured
(:mod:`~lab.experiments.layered.results`).  Importing this package registers the kind."""

from lab.experiments.layered.results import base_policies, collect_results, pick_best
from lab.experiments.layered.run import run_experiment
from lab.experiments.layered.schema import (EXPERIMENT_FORMAT, EvaluationPlan, Experiment, GaitSource, Layer,
                                            derived_seed, load_experiment, open_run)

__all__ = ["Layer", "GaitSource", "EvaluationPlan", "Experiment", "load_experiment", "open_run",
           "run_experiment", "collect_results", "base_policies", "pick_best", "derived_seed", "EXPERIMENT_FORMAT"]
