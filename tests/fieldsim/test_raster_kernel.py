"""The ray casts' kernels (fieldsim/raster_kernel.py) share the rasteriser's object ids and compile
every signature rendering uses once.  ``tests/twins.py`` holds whole object-id images, the blur
and the convex fill equal to the numpy and OpenCV twins."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled
from fieldsim import raster
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import CameraPoseField

from .test_fast_paths import random_poses

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")


def test_the_kernels_object_ids_are_the_modules():
    from fieldsim import raster_kernel as k

    assert (k.BACKGROUND, k.CARPET, k.GOAL_YELLOW, k.GOAL_SKY_BLUE, k.BALL) == (
        raster.BACKGROUND, raster.CARPET, raster.GOAL_YELLOW, raster.GOAL_SKY_BLUE, raster.BALL)


def test_warming_compiles_the_signatures_rendering_uses():
    # a signature first met while rendering would compile (or load) in the middle of a run
    from fieldsim import raster_kernel as k

    k.warm()
    kernels = (k.beacon, k.mouth, k.ball, k.boxes, k.wall_polygons, k.fill_polygons, k.floor_homography,
               k.sky_polygon, k.fill_convex_poly, k.blur_taps)
    before = [list(f.signatures) for f in kernels]
    renderer = CameraRenderer()
    fast = renderer.raster
    rng = np.random.default_rng(24)
    for c, R, ball in random_poses(CameraRenderer(), 60, seed=23):
        fast.object_ids(CameraPoseField(c, np.asfortranarray(R)), ball)  # any layout of the pose
        renderer.render(CameraPoseField(c, R), (0.0, 0.0, 0.0), ball, rng, blur_px=rng.normal(0.0, 4.0, 2))
    assert [list(f.signatures) for f in kernels] == before
