"""The rasteriser falls back to OpenCV's fill when an OpenCV build fills otherwise than the
kernel's convex fill (fieldsim/raster_kernel.py, ``fill_convex_poly``); ``tests/twins.py`` holds
the kernel's fill equal to ``cv2.fillConvexPoly``'s, pixel for pixel, alone and in whole frames."""

from __future__ import annotations

import cv2
import pytest

from ers7 import compiled
from fieldsim import raster

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")


def test_an_opencv_that_fills_otherwise_keeps_opencvs_fill(monkeypatch):
    real = cv2.fillConvexPoly

    def without_outline(img, pts, colour, line_type, shift):  # a different fill
        real(img, pts, colour, line_type, shift)
        cv2.polylines(img, [pts], True, 0, 1, cv2.LINE_8, shift)
        return img

    monkeypatch.setattr(raster, "_OWN_FILL", None)
    monkeypatch.setattr(raster.cv2, "fillConvexPoly", without_outline)
    assert raster.own_fill_agrees() is False
    r = raster.Rasteriser(raster.FieldGeometry.build())
    assert r.compiled and not r.own_fill
    monkeypatch.setattr(raster, "_OWN_FILL", None)  # measured again, with the real OpenCV, later
