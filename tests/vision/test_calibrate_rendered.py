"""``ers7 vision calibrate --render``: a colour table from frames the simulator renders for one
robot, and ``ers7 bench vision --unit/--error-scale``: the same table on another robot."""

from __future__ import annotations

import json

import numpy as np

from fieldsim.unit import FITTED_ERROR_SCALE
from lab.sim.camera_frames import render_labelled_frames
from lab.cli import main
from vision.colour_table import CLASSES, ColourTable, default_table


def test_calibrate_render_builds_a_table_that_classifies_a_robots_frames(tmp_path, capsys):
    out = tmp_path / "t.ctab"
    assert main(["vision", "calibrate", "--render", "12", "--unit", "0", "--seed", "3", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    table = ColourTable.load(out)
    # another robot's frames (unit 2) under another run's light: most of each class still classifies
    frames = list(render_labelled_frames(6, unit=2, seed=4))
    right = total = 0
    for yuv, labels in frames:
        got = table.classify(yuv)
        keep = labels != 0
        right += int((got[keep] == labels[keep]).sum())
        total += int(keep.sum())
    assert right > 0.9 * total
    # the shipped table (600 frames of robot 0) classifies most of robot 2's shaded ball orange;
    # 12 frames see too few of its dark shades for that
    shipped = default_table()
    ball = np.concatenate([shipped.classify(y)[lab == CLASSES.index("orange")] for y, lab in frames])
    assert len(ball) > 100 and np.mean(ball == CLASSES.index("orange")) > 0.9
    # the same seed and unit render the same labelled frames
    a, b = next(render_labelled_frames(1, unit=0, seed=5)), next(render_labelled_frames(1, unit=0, seed=5))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_calibrate_wants_files_or_render_not_both(tmp_path, capsys):
    assert main(["vision", "calibrate", "--out", str(tmp_path / "t.ctab")]) == 2
    assert "one of the two" in capsys.readouterr().err


def test_bench_vision_runs_a_given_unit_and_the_clean_camera(capsys):
    assert main(["bench", "vision", "--frames", "4", "--passes", "1", "--unit", "2", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["camera"] == {"unit": 2, "error_scale": FITTED_ERROR_SCALE}  # the simulator's default
    assert main(["bench", "vision", "--frames", "4", "--passes", "1", "--error-scale", "0", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["camera"]["error_scale"] == 0.0 and "ball_blob_radius_ratio_median" in res
    assert main(["bench", "vision", "--frames", "4", "--error-scale", "9"]) == 2
