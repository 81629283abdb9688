"""Colour classification refuses what is not a YUV image and classifies an empty one, by either
twin (``tests/twins.py`` holds the kernel's classes equal to numpy's over all 2^24 colours)."""

from __future__ import annotations

import numpy as np
import pytest

from vision import colour_table as ct


def test_refusals_and_the_empty_image():
    table = ct.default_table()
    with pytest.raises(ValueError, match="uint8 YUV image"):
        table.classify(np.zeros((4, 4, 3), np.float32))
    with pytest.raises(ValueError, match="uint8 YUV image"):
        table.classify(np.zeros((4, 4), np.uint8))
    assert table.classify(np.zeros((0, 5, 3), np.uint8)).shape == (0, 5)
