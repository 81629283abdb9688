"""Comparisons (seeds 001–003 on the robot): learning methods on one robot task, several runs
each, every run's policies scored again.  Three parts: the file's schema
(:mod:`~lab.experiments.compare.schema`), the run (:mod:`~lab.experiments.compare.run`, which
registers ``kind = "compare"`` with ``ers7 learn``), what it measured
(:mod:`~lab.experiments.compare.results`) and its report (:mod:`~lab.experiments.compare.report`).
Importing this package registers the kind."""

from lab.experiments.compare.run import run_comparison
from lab.experiments.compare.schema import Comparison, load_comparison, open_comparison

__all__ = ["Comparison", "load_comparison", "open_comparison", "run_comparison"]
