"""The compiled ray casts (fieldsim/raster_kernel.py) draw what the interpreted ones draw, pixel
for pixel: whole object-id images and their whole-beacon and whole-ball flags, over random
camera poses anywhere on the field, balls in the goals and at the walls, and cameras looking
into the goal mouths from close by."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import compiled
from fieldsim import raster
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import CameraPoseField

from .test_fast_paths import random_poses

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")


@pytest.fixture(scope="module")
def pair():
    """A renderer whose rasteriser runs the kernels, and one whose rasteriser runs numpy."""
    fast, slow = CameraRenderer(), CameraRenderer()
    fast.raster.compiled, slow.raster.compiled = True, False
    return fast.raster, slow.raster


def same_frame(fast, slow, c, R, ball):
    pose = CameraPoseField(c, R)
    got, want = fast.object_ids(pose, ball), slow.object_ids(pose, ball)
    assert np.array_equal(got[0], want[0])
    assert got[1:] == want[1:]
    return got


def test_the_kernels_object_ids_are_the_modules():
    from fieldsim import raster_kernel as k

    assert (k.BACKGROUND, k.CARPET, k.GOAL_YELLOW, k.GOAL_SKY_BLUE, k.BALL) == (
        raster.BACKGROUND, raster.CARPET, raster.GOAL_YELLOW, raster.GOAL_SKY_BLUE, raster.BALL)


def test_compiled_ray_casts_draw_what_numpy_draws_over_random_poses(pair):
    fast, slow = pair
    drawn = {"beacon": 0, "ball": 0, "goal": 0, "whole ball": 0, "whole beacon": 0}
    for c, R, ball in random_poses(CameraRenderer(), 1500, seed=21):
        ids, beacons_whole, ball_whole = same_frame(fast, slow, c, R, ball)
        drawn["beacon"] += bool((ids >= raster.BEACON0).any())
        drawn["ball"] += bool((ids == raster.BALL).any())
        drawn["goal"] += bool(((ids == raster.GOAL_YELLOW) | (ids == raster.GOAL_SKY_BLUE)).any())
        drawn["whole ball"] += ball_whole
        drawn["whole beacon"] += any(beacons_whole.values())
    # the views exercised every kernel, and both answers of the whole-object checks
    assert min(drawn.values()) > 30, drawn


def test_balls_at_the_walls_and_in_the_goals_and_cameras_at_the_mouths(pair):
    fast, slow = pair
    rng = np.random.default_rng(22)
    s = fast.geometry.spec
    hidden = 0
    for _ in range(400):
        sx = rng.choice((-1.0, 1.0))
        # a camera near the goal line, looking towards the goal box; the ball in or by the mouth
        c = np.array([sx * rng.uniform(s.half_length_mm - 400, s.half_length_mm - 30),
                      rng.uniform(-400, 400), rng.uniform(40, 300)])
        at = np.array([sx * rng.uniform(s.half_length_mm, s.half_length_mm + s.goal_depth_mm),
                       rng.uniform(-400, 400), rng.uniform(0, 150)])
        x = (at - c) / np.linalg.norm(at - c)
        y = np.cross([0.0, 0.0, 1.0], x)
        y /= np.linalg.norm(y)
        R = np.column_stack([x, y, np.cross(x, y)])
        ball = (float(sx * rng.uniform(s.half_length_mm - 100, s.half_length_mm + s.goal_depth_mm - 42)),
                float(rng.uniform(-s.goal_width_mm / 2 - 100, s.goal_width_mm / 2 + 100)))
        ids, _, ball_whole = same_frame(fast, slow, c, R, ball)
        hidden += bool((ids == raster.BALL).any()) and not ball_whole
    assert hidden > 20  # walls and goal boxes did hide part of a ball


def test_a_camera_grazing_the_carpet_and_a_vertical_ray(pair):
    fast, slow = pair
    # rays along the floor plane, and one straight down (zero horizontal length: division by zero)
    for pitch in (0.0, 1e-7, -1e-7, -math.pi / 2, math.pi / 2):
        cp, sp = math.cos(pitch), math.sin(pitch)
        R = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
        for c in ([-2000.0, 0.0, 100.0], [1300.0, 1550.0, 250.0], [0.0, 0.0, 1e-3]):
            same_frame(fast, slow, np.array(c), R, (0.0, 0.0))


def test_warming_compiles_the_signatures_rendering_uses(pair):
    # a signature first met while rendering would compile (or load) in the middle of a run
    from fieldsim import raster_kernel as k

    k.warm()
    kernels = (k.beacon, k.mouth, k.ball, k.boxes, k.wall_polygons, k.fill_polygons, k.floor_homography,
               k.sky_polygon, k.fill_convex_poly, k.blur_taps)
    before = [list(f.signatures) for f in kernels]
    fast, _ = pair
    renderer = CameraRenderer()
    rng = np.random.default_rng(24)
    for c, R, ball in random_poses(CameraRenderer(), 60, seed=23):
        fast.object_ids(CameraPoseField(c, np.asfortranarray(R)), ball)  # any layout of the pose
        renderer.render(CameraPoseField(c, R), (0.0, 0.0, 0.0), ball, rng, blur_px=rng.normal(0.0, 4.0, 2))
    assert [list(f.signatures) for f in kernels] == before


def test_the_compiled_blur_taps_are_numpys():
    # the motion blur's kernel built by the compiled taps against numpy's float32 scalar updates,
    # over short, long (halved first) and diagonal smears, through the whole blur
    fast, slow = CameraRenderer(), CameraRenderer()
    slow.raster.compiled = False
    rng = np.random.default_rng(25)
    blurred = 0
    for _ in range(1500):
        img = rng.integers(0, 256, (160, 208, 3)).astype(np.uint8)
        length = 10.0 ** rng.uniform(-0.5, 1.8)
        a = rng.uniform(0.0, 2.0 * math.pi)
        blur = (length * math.cos(a), length * math.sin(a))
        got, want = fast._blur(img, blur), slow._blur(img, blur)
        assert np.array_equal(got, want), blur
        blurred += not np.array_equal(want, img)
    assert blurred > 1000
