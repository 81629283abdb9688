"""The compiled labelling (vision/segment_kernel.py) finds OpenCV's regions: the same areas, boxes
and centroids, in the same order (OpenCV's label order where areas tie), on random class images
of every size, on patterns that make the order and the 8-connectivity matter, and on class
images of rendered camera frames."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled
from vision import segment as seg

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")

COLOURS = (6, 5, 3, 4)


@pytest.fixture
def both(monkeypatch):
    def regions(img, min_area=4, max_regions=16):
        monkeypatch.setattr(seg, "SEGMENT_COMPILED", True)
        fast = seg.segment(img, COLOURS, min_area, max_regions)
        monkeypatch.setattr(seg, "SEGMENT_COMPILED", False)
        slow = seg.segment(img, COLOURS, min_area, max_regions)
        return fast, slow
    return regions


def test_random_class_images_of_every_size(both):
    rng = np.random.default_rng(51)
    found = 0
    for _ in range(2000):
        h, w = (int(v) for v in rng.integers(1, 90, 2))
        img = rng.choice(np.array([0, 3, 4, 5, 6], np.uint8), (h, w), p=[0.5, 0.2, 0.1, 0.1, 0.1])
        for min_area, max_regions in ((4, 16), (1, 3), (0, 16), (7, 2)):
            fast, slow = both(img, min_area, max_regions)
            assert fast == slow, (img.shape, min_area, max_regions)
            found += sum(len(v) for v in fast.values())
    assert found > 20_000


def test_ties_keep_opencvs_label_order_and_diagonals_connect(both):
    # equal squares whose first pixels and first 2 x 2 blocks order them differently
    img = np.zeros((40, 40), np.uint8)
    for v in range(1, 37, 5):
        for u in range(1 + v % 2, 37, 6):
            img[v:v + 2, u:u + 2] = 6
    # a checkerboard is one region under 8-connectivity
    img[30:40, 0:10] = (np.indices((10, 10)).sum(axis=0) % 2 * 5).astype(np.uint8)
    fast, slow = both(img, 1, 64)
    assert fast == slow
    assert len({r.area for r in fast[6]}) == 1 and len(fast[6]) > 20
    assert len(fast[5]) == 1 and fast[5][0].area == 50


def test_class_images_of_rendered_frames(both):
    from fieldsim.camera import CameraRenderer
    from fieldsim.camera_pose import CameraPoseField
    from vision.colour_table import default_table

    from ..fieldsim.test_fast_paths import random_poses

    renderer, table = CameraRenderer(), default_table()
    rng = np.random.default_rng(52)
    seen = 0
    for c, R, ball in random_poses(renderer, 300, seed=53):
        cls = table.classify(renderer.render(CameraPoseField(c, R), (0.0, 0.0, 0.0), ball, rng).yuv)
        fast, slow = both(cls)
        assert fast == slow
        seen += sum(bool(v) for v in fast.values())
    assert seen > 200
