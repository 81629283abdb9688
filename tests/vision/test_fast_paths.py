"""The vision hot paths give exactly what their plain versions give.

* ``ColourTable.classify`` (one lookup by the pixel's whole colour) against the table at
  ``cell_index``, for every one of the 2^24 colours;
* ``segment`` (skipping colours with fewer pixels than a region needs, then labelling only each
  colour's bounding box) against labelling the whole image;
* ``body_basis_from_legs`` (normal equations in plain floats) against ``kinematics.ground_plane``.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ers7 import kinematics, spec
from vision.colour_table import ColourTable, default_table
from vision.geometry import body_basis_from_legs
from vision.segment import Region, segment


def segment_whole_image(class_img, colours, min_area=4, max_regions=16):
    out = {}
    for c in colours:
        mask = (class_img == c).view(np.uint8)
        regions = []
        if mask.any():
            _, _, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
            areas = stats[1:, cv2.CC_STAT_AREA]
            for i in np.argsort(-areas, kind="stable")[:max_regions]:
                a = int(areas[i])
                if a < min_area:
                    break
                x, y, w, h = (int(v) for v in stats[i + 1, :4])
                regions.append(Region(int(c), a, (x, y, x + w - 1, y + h - 1),
                                      (float(cents[i + 1, 0]) + 0.5, float(cents[i + 1, 1]) + 0.5), a / (w * h)))
        out[int(c)] = regions
    return out


def every_colour() -> np.ndarray:
    """A 4096 x 4096 YUV image holding each 8-bit colour once."""
    c = np.arange(1 << 24, dtype=np.uint32)
    return np.stack([c >> 16, (c >> 8) & 255, c & 255], axis=-1).astype(np.uint8).reshape(4096, 4096, 3)


@pytest.mark.parametrize("bits", [None, (4, 5, 7), (8, 8, 8), (1, 3, 2)])
def test_classify_equals_the_table_at_every_colour(bits):
    if bits is None:
        table = default_table()
    else:
        rng = np.random.default_rng(sum(bits))
        cells = rng.integers(0, 4, tuple(1 << b for b in bits)).astype(np.uint8)
        table = ColourTable(("none", "a", "b", "c"), ((0, 0, 0),) * 4, cells)
    img = every_colour()
    want = table.table.ravel().take(table.cell_index(img))
    assert np.array_equal(table.classify(img), want)
    # and for an image that is a strided view, not a contiguous array
    assert np.array_equal(table.classify(img[::7, 3::5]), want[::7, 3::5])


@pytest.mark.parametrize("density", [0.0005, 0.02, 0.2, 0.6])
def test_segment_equals_labelling_the_whole_image(density):
    rng = np.random.default_rng(int(density * 100))
    for _ in range(10):
        img = np.where(rng.random((160, 208)) < density, rng.integers(3, 7, (160, 208)), 0).astype(np.uint8)
        img[rng.integers(0, 150):, rng.integers(0, 200):][:8, :8] = 6  # a blob somewhere
        got, want = segment(img, (6, 5, 3, 4)), segment_whole_image(img, (6, 5, 3, 4))
        for c in want:
            assert [(r.area, r.box, r.density) for r in got[c]] == [(r.area, r.box, r.density) for r in want[c]]
            for a, b in zip(got[c], want[c]):
                assert np.allclose(a.centroid, b.centroid, rtol=0, atol=1e-9)


def test_body_basis_equals_the_least_squares_ground_plane():
    rng = np.random.default_rng(5)
    for _ in range(300):
        q = rng.uniform(spec.JOINT_MIN_RAD, spec.JOINT_MAX_RAD)
        up, fwd, left, height = body_basis_from_legs(q)
        feet = kinematics.foot_positions_mm(q[:12])
        _, a, b = kinematics.ground_plane(feet)
        want_up = kinematics.up_vector_in_body(a, b)
        want_fwd = np.array([1.0, 0.0, 0.0]) - want_up[0] * want_up
        want_fwd /= np.linalg.norm(want_fwd)
        assert np.allclose(up, want_up, atol=1e-12) and np.allclose(fwd, want_fwd, atol=1e-12)
        assert np.allclose(left, np.cross(want_up, want_fwd), atol=1e-12)
        assert height == pytest.approx(float(np.max(-(feet @ want_up))) + spec.FOOT_DIAMETER_MM / 2, abs=1e-9)  # pads touch the floor
