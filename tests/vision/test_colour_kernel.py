"""The compiled classification (vision/colour_kernel.py) gives every colour the class the
interpreted one gives it: all 2^24 YUV colours, through the shipped table and tables of other
bit depths, and frames of any layout."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled
from vision import colour_table as ct

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")


def both(table, yuv, monkeypatch):
    monkeypatch.setattr(ct, "CLASSIFY_COMPILED", True)
    fast = table.classify(yuv)
    monkeypatch.setattr(ct, "CLASSIFY_COMPILED", False)
    slow = table.classify(yuv)
    return fast, slow


def every_colour() -> np.ndarray:
    """All 2^24 colours as a 4096 x 4096 YUV image."""
    c = np.arange(1 << 24, dtype=np.uint32)
    return np.stack([(c >> 16) & 255, (c >> 8) & 255, c & 255], axis=-1).astype(np.uint8).reshape(4096, 4096, 3)


def test_every_colour_through_the_shipped_table(monkeypatch):
    table = ct.default_table()
    fast, slow = both(table, every_colour(), monkeypatch)
    assert np.array_equal(fast, slow)
    assert len(np.unique(fast)) == len(table.classes)  # every class is some colour's


def test_tables_of_other_bit_depths(monkeypatch):
    rng = np.random.default_rng(61)
    classes = ("none", "a", "b", "c")
    display = {c: (0, 0, 0) for c in classes}
    yuv = rng.integers(0, 256, (64, 96, 3)).astype(np.uint8)
    for bits in ((4, 6, 6), (8, 1, 3), (1, 1, 1), (8, 8, 8), (5, 7, 2)):
        t = ct.ColourTable.uniform(classes, display, bits)
        table = ct.ColourTable(t.classes, t.display_rgb, rng.integers(0, 4, t.table.shape).astype(np.uint8))
        fast, slow = both(table, yuv, monkeypatch)
        assert np.array_equal(fast, slow), bits


def test_views_and_refusals(monkeypatch):
    table = ct.default_table()
    big = np.random.default_rng(62).integers(0, 256, (160, 416, 3)).astype(np.uint8)
    fast, slow = both(table, big[:, ::2], monkeypatch)  # a strided view
    assert np.array_equal(fast, slow)
    monkeypatch.setattr(ct, "CLASSIFY_COMPILED", True)
    with pytest.raises(ValueError, match="uint8 YUV image"):
        table.classify(np.zeros((4, 4, 3), np.float32))
    assert table.classify(np.zeros((0, 5, 3), np.uint8)).shape == (0, 5)
