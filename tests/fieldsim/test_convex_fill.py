"""The compiled convex fill (fieldsim/raster_kernel.py, ``fill_convex_poly``) draws what OpenCV's
``cv2.fillConvexPoly`` draws, pixel for pixel -- outline and interior, polygons inside the image,
across its edges and with vertices 10^5-10^6 pixels away -- and the rasteriser falls back to
OpenCV's fill when an OpenCV build fills otherwise."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ers7 import compiled
from fieldsim import raster
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import CameraPoseField

from .test_fast_paths import random_poses

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")

H, W = 160, 208


def both(poly, shape=(H, W), colour=3):
    """(OpenCV's fill, the kernel's fill) of ``poly`` on zero images of ``shape``."""
    from fieldsim import raster_kernel

    want = np.zeros(shape, np.uint8)
    got = want.copy()
    cv2.fillConvexPoly(want, poly, colour, cv2.LINE_8, 4)
    raster_kernel.fill_convex_poly(got, np.ascontiguousarray(poly), len(poly), colour, 4)
    return got, want


def test_the_fill_is_opencvs_over_random_and_far_polygons():
    polys = raster.probe_polygons(np.random.default_rng(31), 12_000)
    far = drawn = 0
    for poly in polys:
        got, want = both(poly)
        assert np.array_equal(got, want), poly.tolist()
        far += int(np.abs(poly).max()) > 16 * 100_000
        drawn += bool(want.any())
    # the probes reached far outside the image, and most of them drew something in it
    assert far > 500 and drawn > 2500, (far, drawn)


def test_the_fill_is_opencvs_on_small_and_odd_images():
    rng = np.random.default_rng(32)
    for shape in ((1, 1), (1, 7), (9, 1), (3, 4), (40, 13)):
        for poly in raster.probe_polygons(rng, 600):
            got, want = both(poly // 16, shape)  # the same shapes, shrunk towards the small image
            assert np.array_equal(got, want), (shape, poly.tolist())


def test_the_walls_of_rendered_frames_are_opencvs():
    # whole frames: the kernel's fill against OpenCV's inside the rasteriser, over views that
    # put wall corners behind the camera (vertices far above the image) and in front of it
    fast, slow = CameraRenderer().raster, CameraRenderer().raster
    assert fast.own_fill
    slow.own_fill = False
    walls = 0
    for c, R, ball in random_poses(CameraRenderer(), 800, seed=33):
        pose = CameraPoseField(c, R)
        got, want = fast.object_ids(pose, ball), slow.object_ids(pose, ball)
        assert np.array_equal(got[0], want[0])
        walls += bool((want[0] == raster.WALL).any())
    assert walls > 200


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
