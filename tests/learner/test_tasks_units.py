"""A task names what its score measures, and learning curves carry it on their y axis."""

from __future__ import annotations

import pytest

import lab.experiments.tasks  # noqa: F401  (registers the robot tasks)
from learner.tasks import register_task, task_unit


def test_robot_tasks_name_their_units_and_the_others_say_score():
    assert task_unit("gait-speed") == "mean traversal speed (mm/s)"
    assert task_unit("acquisition") == "capture rate (captures / trials)"
    assert task_unit("abstract") == "score"


def test_the_curve_of_a_run_is_labelled_with_its_task_unit(tmp_path, monkeypatch):
    import learner.report as report
    from learner.evaluate import Evaluation  # noqa: F401 -- the record type write_curve reads

    seen = {}
    real = report.new_figure

    def spy():
        fig = real()
        seen["fig"] = fig
        return fig
    monkeypatch.setattr(report, "new_figure", spy)
    report.write_curve(tmp_path / "c.png", [], ylabel=task_unit("acquisition"))
    assert seen["fig"].axes[0].get_ylabel() == "capture rate (captures / trials)"


def test_a_name_is_registered_once():
    from ers7.errors import ConfigError

    with pytest.raises(ConfigError, match="already registered"):
        register_task("acquisition", "lab.experiments.tasks:AcquisitionTask", unit="x")
