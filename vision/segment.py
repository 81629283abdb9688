"""Segmentation of a class image into connected regions (CMVision's blobs).

Per colour class of interest: 8-connected components (OpenCV's union-find labelling, the same
result CMVision's run-length merge gives) with area, inclusive bounding box, centroid and density
(area over box area).  OpenCV is imported on first use, so importing vision stays light.

>>> import numpy as np
>>> img = np.zeros((10, 10), np.uint8); img[2:5, 3:7] = 6
>>> r = segment(img, (6,))[6][0]
>>> (r.area, r.box, r.density)
(12, (3, 2, 6, 4), 1.0)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ers7 import compiled

from . import segment_kernel as _segment_kernel


class Region(NamedTuple):
    """A connected region of one colour class (pixels; box inclusive: u0, v0, u1, v1)."""

    colour: int
    area: int
    box: tuple[int, int, int, int]
    centroid: tuple[float, float]
    density: float

    @property
    def width(self) -> int:
        return self.box[2] - self.box[0] + 1

    @property
    def height(self) -> int:
        return self.box[3] - self.box[1] + 1


def segment(class_img: np.ndarray, colours, min_area: int = 4,
            max_regions: int = 16) -> dict[int, list[Region]]:
    """Regions of each colour in ``colours``, largest first, at least ``min_area`` pixels, by one
    of two twins chosen by ``ers7.compiled.ENABLED`` (``tests/twins.py`` holds them equal): the
    compiled labelling (:func:`segment_by_kernel`), else OpenCV's (:func:`segment_by_opencv`): the
    kernel's loops run as Python take ~13 times OpenCV's (0.66 against 0.05 ms a frame).

    Raises ``ValueError`` for a class image that is not 2-D uint8.
    """
    if class_img.dtype != np.uint8 or class_img.ndim != 2:
        raise ValueError(f"expected a 2-D uint8 class image, got {class_img.dtype} {class_img.shape}")
    if compiled.ENABLED:
        return segment_by_kernel(class_img, colours, min_area, max_regions)
    return segment_by_opencv(class_img, colours, min_area, max_regions)


def segment_by_opencv(class_img: np.ndarray, colours, min_area: int = 4,
                      max_regions: int = 16) -> dict[int, list[Region]]:
    """:func:`segment` of a 2-D uint8 class image by OpenCV's labelling."""
    import cv2  # noqa: PLC0415 -- deferred: importing vision (and the runtime) needs no OpenCV

    out: dict[int, list[Region]] = {}
    for c in colours:
        mask = (class_img == c).view(np.uint8)
        regions: list[Region] = []
        # fewer pixels than min_area make no region (most frames show most colours not at all);
        # then label only the colour's bounding box (most colours cover a small part of the image)
        if cv2.countNonZero(mask) >= max(min_area, 1):
            u0, v0, bw, bh = cv2.boundingRect(mask)
            n, _, stats, cents = cv2.connectedComponentsWithStats(mask[v0:v0 + bh, u0:u0 + bw], connectivity=8)
            areas = stats[1:, cv2.CC_STAT_AREA]
            order = np.argsort(-areas, kind="stable") if n > 2 else range(n - 1)
            for i in order[:max_regions]:
                a = int(areas[i])
                if a < min_area:
                    break
                x, y, w, h = stats[i + 1, :4].tolist()
                x, y = x + u0, y + v0
                regions.append(Region(int(c), a, (x, y, x + w - 1, y + h - 1),
                                      (float(cents[i + 1, 0]) + u0 + 0.5, float(cents[i + 1, 1]) + v0 + 0.5),
                                      a / (w * h)))
        out[int(c)] = regions
    return out


def segment_by_kernel(class_img: np.ndarray, colours, min_area: int = 4,
                      max_regions: int = 16) -> dict[int, list[Region]]:
    """:func:`segment` of a 2-D uint8 class image through :func:`vision.segment_kernel.regions`
    (its docstring says why the regions are OpenCV's, in the same order)."""
    import cv2  # noqa: PLC0415 -- deferred, as in segment_by_opencv

    k = _segment_kernel
    class_img = np.ascontiguousarray(class_img)

    rows = np.empty((max(int(max_regions), 0), 7))
    out: dict[int, list[Region]] = {}
    for c in colours:
        found: list[Region] = []
        mask = (class_img == c).view(np.uint8)
        if cv2.countNonZero(mask) >= max(min_area, 1):
            u0, v0, bw, bh = cv2.boundingRect(mask)
            n = k.regions(class_img, int(c), u0, v0, bw, bh, int(min_area), rows.shape[0], rows)
            for a, x0, y0, x1, y1, cu, cv in rows[:n].tolist():
                a, box = int(a), (int(x0), int(y0), int(x1), int(y1))
                found.append(Region(int(c), a, box, (cu, cv), a / ((box[2] - box[0] + 1) * (box[3] - box[1] + 1))))
        out[int(c)] = found
    return out


def warm_segment_kernel() -> dict | None:
    """Load (or compile) the segmentation kernel now, if it is in use; its first call's report."""
    return _segment_kernel.warm() if compiled.ENABLED else None
