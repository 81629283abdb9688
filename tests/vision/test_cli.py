"""The calibrate/check commands: a table from labelled frames; bad files refused with a message."""

from __future__ import annotations

import numpy as np

from vision.cli import main
from vision.colour_table import CLASSES, ColourTable, default_table


def test_calibrate_builds_a_table_that_classifies_its_training_colours(tmp_path, capsys):
    yuv = np.zeros((2, 8, 8, 3), np.uint8)
    labels = np.zeros((2, 8, 8), np.uint8)
    yuv[:, :, :4] = (150, 80, 190)   # orange-ish
    labels[:, :, :4] = 1
    yuv[:, :, 4:] = (90, 100, 90)    # carpet-ish
    labels[:, :, 4:] = 2
    np.savez(tmp_path / "f.npz", yuv=yuv, labels=labels, classes=np.array(["none", "orange", "carpet"]))
    out = tmp_path / "t.ctab"
    assert main(["calibrate", str(tmp_path / "f.npz"), "--out", str(out)]) == 0
    t = ColourTable.load(out)
    cls = t.classify(yuv[0])
    assert (cls[:, :4] == CLASSES.index("orange")).all() and (cls[:, 4:] == CLASSES.index("carpet")).all()
    assert main(["check", str(out)]) == 0


def test_check_refuses_a_truncated_table_with_the_reason(tmp_path, capsys):
    p = tmp_path / "bad.ctab"
    p.write_bytes(default_table().to_bytes()[:-10])
    assert main(["check", str(p)]) == 2
    assert "wrong size" in capsys.readouterr().err
