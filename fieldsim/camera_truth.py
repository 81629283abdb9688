"""Ground truth of a rendered frame: per object, what the image shows of it and where it really is.

It comes back only when ``CameraRenderer.render(..., truth=True)`` asks for it -- the channel
tests, benchmarks and calibration use; it is never written into the frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .field import FieldGeometry
from .raster import BALL, BEACON0, GOAL_SKY_BLUE, GOAL_YELLOW


@dataclass(frozen=True)
class ObjectTruth:
    """Ground truth of one object in one frame (tests, benchmarks and calibration only).

    ``visible_px``: pixels showing it; ``box_px``: (u0, v0, u1, v1) inclusive or None;
    ``distance_mm``/``bearing_rad``: from the robot's body centre on the carpet, bearing from
    its heading (+ left); ``whole``: entirely in the image and unoccluded (beacons: both
    coloured bands).
    """

    name: str
    visible_px: int
    box_px: tuple[int, int, int, int] | None
    distance_mm: float
    bearing_rad: float
    whole: bool


def object_truth(img_ids: np.ndarray, geometry: FieldGeometry, robot, ball_mm, beacon_whole: dict[str, bool],
                 ball_whole: bool) -> dict[str, ObjectTruth]:
    """Ball, beacons and goals in an object-id image of ``geometry``'s field, by name.

    ``robot`` = (x_mm, y_mm, heading_rad); ``ball_mm`` = ball centre (x, y) on the carpet;
    ``beacon_whole`` (by beacon name) and ``ball_whole``: whether the rasteriser found them
    wholly visible.
    """
    beacons = geometry.beacons
    counts = np.bincount(img_ids.ravel(), minlength=BEACON0 + 3 * len(beacons))
    rx, ry, rh = robot

    def rel(x, y):
        dx, dy = x - rx, y - ry
        b = math.atan2(dy, dx) - rh
        return math.hypot(dx, dy), math.atan2(math.sin(b), math.cos(b))

    def box(mask):
        vs, us = np.nonzero(mask)
        if vs.size == 0:
            return None
        return int(us.min()), int(vs.min()), int(us.max()), int(vs.max())

    out = {}
    d, brg = rel(*ball_mm)
    out["ball"] = ObjectTruth("ball", int(counts[BALL]), box(img_ids == BALL) if counts[BALL] else None,
                              d, brg, ball_whole)
    for k, b in enumerate(beacons):
        ids = (BEACON0 + 3 * k + 1, BEACON0 + 3 * k + 2)
        n = int(counts[ids[0]] + counts[ids[1]])
        m = (img_ids == ids[0]) | (img_ids == ids[1]) if n else None
        d, brg = rel(*b.centre_mm)
        out[b.name] = ObjectTruth(b.name, n, box(m) if n else None, d, brg, beacon_whole[b.name])
    s = geometry.spec
    for name, gid, sx in (("goal_yellow", GOAL_YELLOW, 1), ("goal_sky_blue", GOAL_SKY_BLUE, -1)):
        n = int(counts[gid])
        d, brg = rel(sx * (s.half_length_mm + s.goal_depth_mm / 2), 0.0)
        out[name] = ObjectTruth(name, n, box(img_ids == gid) if n else None, d, brg, False)
    return out
