"""The registry of twins: the pixel and particle models that keep a numpy (or OpenCV) path beside
their kernel, because the kernel's loops run as Python (``ERS7_COMPILED=0``) would be far too
slow.  ``ers7.compiled.ENABLED`` alone chooses which runs; ``tests/test_twins.py`` runs every
twin here on the same inputs and wants the same bits, one parametrised test.

A :class:`Twin` is its name, the two callables (the kernel's path and the numpy path; each takes
one case's arguments, which it may change, and returns what is compared), and a generator of
cases.  Compiled, the cases are the whole workload; with the kernels run as Python
(``ERS7_COMPILED=0``) a few small ones, which still hold the kernel's Python to numpy's bits.
``tally`` reduces each case and the kernel path's answer to what ``covered`` then checks over the
whole workload: that the cases reached every branch worth reaching (the clip at the walls, a
ball hidden by a goal box, ...).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache

import numpy as np


@dataclass(frozen=True)
class Twin:
    """Two paths of one model, the inputs to compare them on, and what the inputs must reach."""

    name: str
    kernel: Callable
    numpy: Callable
    cases: Callable[[np.random.Generator, bool], Iterable[tuple]]  # (rng, whole workload?) -> args
    tally: Callable[[tuple, object], object] | None = None  # (a case's args, the kernel's answer) -> a count
    covered: Callable[[list], None] | None = None  # the whole workload's tallies -> asserts


def same(a, b) -> bool:
    """Equal to the bit: arrays by dtype, shape and bytes (so NaNs and signed zeros count),
    containers element by element, anything else by ``==``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
                and a.shape == b.shape and a.tobytes() == b.tobytes())
    if isinstance(a, (tuple, list)) and not hasattr(a, "_fields"):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return type(b) is dict and list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


# --- the particles (runtime.localisation, runtime.particles_kernel) -------------------------------
def _particles(rng, n):
    from runtime import field_map  # noqa: PLC0415

    p = np.column_stack([rng.uniform(-field_map.HALF_LENGTH_MM, field_map.HALF_LENGTH_MM, n),
                         rng.uniform(-field_map.HALF_WIDTH_MM, field_map.HALF_WIDTH_MM, n),
                         rng.uniform(-math.pi, math.pi, n)])
    return p


def _predict_cases(rng, whole):
    from runtime import field_map  # noqa: PLC0415

    n = 300 if whole else 12
    for i in range(400 if whole else 12):
        p = _particles(rng, n)
        if i % 50 == 0:  # headings at the wrap, a NaN particle (numpy's clip lets it through), a -0.0
            p[:, 2] = np.linspace(math.pi - 1e-9, math.pi + 1e-9, n)
            p[0] = (np.nan, 0.0, 0.0)
            p[1, 2] = -0.0
        # small steps as a walk gives, and large ones that throw particles against the walls
        scale = 2000.0 if i % 10 == 0 else 20.0
        dx, dy = (float(v) for v in rng.normal(0.0, scale, 2))
        yield (p, rng.normal(0.0, 1.0, (3, n)), dx, dy, float(rng.normal(0.0, 0.5 if i % 7 else 4.0)),
               float(rng.uniform(0.0, 0.3 * scale)), float(rng.uniform(0.0, 0.1)),
               field_map.HALF_LENGTH_MM, field_map.HALF_WIDTH_MM)


def _predict_tally(args, p):
    from runtime import field_map  # noqa: PLC0415

    h = p[:, 2][~np.isnan(p[:, 2])]
    return int(np.count_nonzero(np.abs(p[:, 0]) == field_map.HALF_LENGTH_MM)), bool(np.all(np.abs(h) <= math.pi))


def _predict_covered(tallies):
    assert sum(clipped for clipped, _ in tallies) > 0  # the walls' clip was taken
    assert all(wrapped for _, wrapped in tallies)


def _in_place(fn, out: int = 0):
    """A path that updates its argument ``out`` in place, returning it."""
    def run(*args):
        fn(*args)
        return args[out]
    return run


def _likelihood_cases(rng, whole):
    from runtime.field_map import BEACONS, GOALS  # noqa: PLC0415

    landmarks = [BEACONS[k] for k in sorted(BEACONS)] + [GOALS[k] for k in sorted(GOALS)]
    n = 300 if whole else 12
    for i in range(300 if whole else 12):
        at = landmarks[int(rng.integers(0, len(landmarks)))]
        with_distance = i % 3 != 0
        distance = float(rng.uniform(300.0, 4000.0)) if with_distance else 0.0
        floor = float(rng.choice([0.0, 0.02, 0.5]))
        yield (_particles(rng, n), float(at[0]), float(at[1]), float(rng.uniform(-math.pi, math.pi)),
               float(rng.uniform(0.05, 0.3)), with_distance, distance, 50.0 + 0.1 * distance, floor, 1.0 - floor,
               np.full(n, np.nan))


# --- colour classification (vision.colour_table, vision.colour_kernel) ----------------------------
def _every_colour() -> np.ndarray:
    """All 2^24 colours as a 4096 x 4096 YUV image."""
    c = np.arange(1 << 24, dtype=np.uint32)
    return np.stack([(c >> 16) & 255, (c >> 8) & 255, c & 255], axis=-1).astype(np.uint8).reshape(4096, 4096, 3)


def _classify_cases(rng, whole):
    from vision import colour_table as ct  # noqa: PLC0415

    shipped = ct.default_table()
    if whole:
        yield shipped, _every_colour()
    classes = ("none", "a", "b", "c")
    display = {c: (0, 0, 0) for c in classes}
    size = (64, 96) if whole else (6, 9)
    for bits in ((4, 6, 6), (8, 1, 3), (1, 1, 1), (8, 8, 8), (5, 7, 2)):
        t = ct.ColourTable.uniform(classes, display, bits)
        table = ct.ColourTable(t.classes, t.display_rgb, rng.integers(0, 4, t.table.shape).astype(np.uint8))
        yield table, rng.integers(0, 256, (*size, 3)).astype(np.uint8)
    big = rng.integers(0, 256, (160, 416, 3) if whole else (8, 10, 3)).astype(np.uint8)
    yield shipped, big[:, ::2]  # a strided view


def _classify_covered(tallies):
    from vision import colour_table as ct  # noqa: PLC0415

    assert tallies[0] == len(ct.default_table().classes)  # every class is some colour's


# --- segmentation (vision.segment, vision.segment_kernel) ----------------------------------------
SEGMENT_COLOURS = (6, 5, 3, 4)


def _segment_cases(rng, whole):
    for _ in range(2000 if whole else 6):
        h, w = (int(v) for v in rng.integers(1, 90 if whole else 12, 2))
        img = rng.choice(np.array([0, 3, 4, 5, 6], np.uint8), (h, w), p=[0.5, 0.2, 0.1, 0.1, 0.1])
        for min_area, max_regions in ((4, 16), (1, 3), (0, 16), (7, 2)):
            yield img, SEGMENT_COLOURS, min_area, max_regions
    # equal squares whose first pixels and first 2 x 2 blocks order them differently (OpenCV's
    # label order where areas tie), and a checkerboard: one region under 8-connectivity
    img = np.zeros((40, 40), np.uint8)
    for v in range(1, 37, 5):
        for u in range(1 + v % 2, 37, 6):
            img[v:v + 2, u:u + 2] = 6
    img[30:40, 0:10] = (np.indices((10, 10)).sum(axis=0) % 2 * 5).astype(np.uint8)
    yield img, SEGMENT_COLOURS, 1, 64
    if whole:  # class images of rendered camera frames
        from fieldsim.camera_pose import CameraPoseField  # noqa: PLC0415
        from vision.colour_table import default_table  # noqa: PLC0415

        from .fieldsim.test_fast_paths import random_poses  # noqa: PLC0415

        renderer, table = _renderers()[0], default_table()
        for c, R, ball in random_poses(renderer, 300, seed=53):
            cls = table.classify(renderer.render(CameraPoseField(c, R), (0.0, 0.0, 0.0), ball, rng).yuv)
            yield cls, SEGMENT_COLOURS, 4, 16


def _segment_tally(args, regions):
    return (sum(len(v) for v in regions.values()), sum(bool(v) for v in regions.values()),
            [r.area for r in regions[6]], [r.area for r in regions[5]])


def _segment_covered(tallies):
    assert sum(found for found, _, _, _ in tallies[:8000]) > 20_000
    _, _, squares, board = tallies[8000]
    assert len(set(squares)) == 1 and len(squares) > 20  # the tied squares
    assert board == [50]  # the checkerboard, one region
    assert sum(colours for _, colours, _, _ in tallies[8001:]) > 200  # the rendered frames showed colours


# --- the camera's rasteriser (fieldsim.raster, fieldsim.raster_kernel) ----------------------------
@cache
def _renderers():
    """Two renderers, their rasterisers on the kernels and on numpy and OpenCV."""
    from fieldsim.camera import CameraRenderer  # noqa: PLC0415

    fast, slow = CameraRenderer(), CameraRenderer()
    fast.raster.compiled, slow.raster.compiled = True, False
    return fast, slow


def _object_ids(which):
    def run(c, R, ball):
        from fieldsim.camera_pose import CameraPoseField  # noqa: PLC0415

        return _renderers()[which].raster.object_ids(CameraPoseField(c, R), ball)
    return run


def _raster_cases(rng, whole):
    from .fieldsim.test_fast_paths import random_poses  # noqa: PLC0415

    fast = _renderers()[0]
    yield from random_poses(fast, 1500 if whole else 1, seed=21)
    s = fast.geometry.spec
    for _ in range(400 if whole else 1):
        sx = rng.choice((-1.0, 1.0))
        # a camera near the goal line, looking towards the goal box; the ball in or by the mouth
        c = np.array([sx * rng.uniform(s.half_length_mm - 400, s.half_length_mm - 30),
                      rng.uniform(-400, 400), rng.uniform(40, 300)])
        at = np.array([sx * rng.uniform(s.half_length_mm, s.half_length_mm + s.goal_depth_mm),
                       rng.uniform(-400, 400), rng.uniform(0, 150)])
        x = (at - c) / np.linalg.norm(at - c)
        y = np.cross([0.0, 0.0, 1.0], x)
        y /= np.linalg.norm(y)
        yield c, np.column_stack([x, y, np.cross(x, y)]), (
            float(sx * rng.uniform(s.half_length_mm - 100, s.half_length_mm + s.goal_depth_mm - 42)),
            float(rng.uniform(-s.goal_width_mm / 2 - 100, s.goal_width_mm / 2 + 100)))
    # rays along the floor plane, and one straight down (zero horizontal length: division by zero)
    for pitch in (0.0, 1e-7, -1e-7, -math.pi / 2, math.pi / 2) if whole else (1e-7,):
        cp, sp = math.cos(pitch), math.sin(pitch)
        R = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
        for c in ([-2000.0, 0.0, 100.0], [1300.0, 1550.0, 250.0], [0.0, 0.0, 1e-3]):
            yield np.array(c), R, (0.0, 0.0)


DRAWN = ("beacon", "ball", "goal", "whole ball", "whole beacon")


def _raster_tally(args, answer):
    from fieldsim import raster  # noqa: PLC0415

    ids, beacons_whole, ball_whole = answer
    return (bool((ids >= raster.BEACON0).any()), bool((ids == raster.BALL).any()),
            bool(((ids == raster.GOAL_YELLOW) | (ids == raster.GOAL_SKY_BLUE)).any()), ball_whole,
            any(beacons_whole.values()))


def _raster_covered(tallies):
    poses, mouths = tallies[:1500], tallies[1500:1900]
    drawn = {name: sum(t[i] for t in poses) for i, name in enumerate(DRAWN)}
    # the views exercised every kernel, and both answers of the whole-object checks
    assert min(drawn.values()) > 30, drawn
    # walls and goal boxes did hide part of a ball
    assert sum(ball and not whole for _, ball, _, whole, _ in mouths) > 20


def _blur(which):
    return lambda img, blur: _renderers()[which]._blur(img, blur)


def _blur_cases(rng, whole):
    # short, long (halved first) and diagonal smears, through the whole blur
    for _ in range(1500 if whole else 2):
        img = rng.integers(0, 256, (160, 208, 3)).astype(np.uint8)
        length = 10.0 ** rng.uniform(-0.5, 1.8)
        a = rng.uniform(0.0, 2.0 * math.pi)
        yield img, (length * math.cos(a), length * math.sin(a))


def _blur_covered(tallies):
    assert sum(tallies) > 1000  # most smears changed the image


def _fill_kernel(img, poly, colour):
    from fieldsim import raster_kernel  # noqa: PLC0415

    raster_kernel.fill_convex_poly(img, np.ascontiguousarray(poly), len(poly), colour, 4)
    return img


def _fill_opencv(img, poly, colour):
    import cv2  # noqa: PLC0415

    cv2.fillConvexPoly(img, poly, colour, cv2.LINE_8, 4)
    return img


def _fill_cases(rng, whole):
    from fieldsim import raster  # noqa: PLC0415

    for poly in raster.probe_polygons(rng, 12_000 if whole else 8):
        yield np.zeros((160, 208), np.uint8), poly, 3
    for shape in ((1, 1), (1, 7), (9, 1), (3, 4), (40, 13)):
        for poly in raster.probe_polygons(rng, 600 if whole else 8):
            yield np.zeros(shape, np.uint8), poly // 16, 3  # the same shapes, shrunk towards the small image


def _fill_covered(tallies):
    # most of the probes (some far outside the image) drew something in it
    assert sum(tallies[:12_000]) > 2500


@cache
def _wall_fillers():
    """Two rasterisers on the kernels: one filling the walls with the kernel's convex fill, one
    with OpenCV's."""
    from fieldsim.camera import CameraRenderer  # noqa: PLC0415

    own, opencv = CameraRenderer().raster, CameraRenderer().raster
    own.compiled = opencv.compiled = True
    own.own_fill, opencv.own_fill = True, False
    return own, opencv


def _walls(which):
    def run(c, R, ball):
        from fieldsim.camera_pose import CameraPoseField  # noqa: PLC0415

        return _wall_fillers()[which].object_ids(CameraPoseField(c, R), ball)[0]
    return run


def _walls_cases(rng, whole):
    from .fieldsim.test_fast_paths import random_poses  # noqa: PLC0415

    # views that put wall corners behind the camera (vertices far above the image) and in front
    yield from random_poses(_renderers()[0], 800 if whole else 1, seed=33)


def _walls_tally(args, ids):
    from fieldsim import raster  # noqa: PLC0415

    return bool((ids == raster.WALL).any())


def _walls_covered(tallies):
    assert sum(tallies) > 200  # walls were drawn


# --- the camera's finishing pass (fieldsim.camera_response: vignette and noise) -------------------
def _finish_cases(rng, whole):
    from fieldsim.camera_response import vignette_maps  # noqa: PLC0415

    n = 160 * 208 * 3
    for k in range(60 if whole else 2):
        scale = (0.0, 1.0, 2.5, float(rng.uniform(0.0, 5.0)))[k % 4]
        A, B = vignette_maps(208, 160, scale)
        sigma = rng.uniform(0.0, 12.0, 3)  # up to far noisier than any ERS-7: the clip at both ends
        bank = np.clip(np.round(rng.normal(0.0, 1.0, (2 * n // 3, 3)) * sigma), -127, 127).astype(np.int8).ravel()
        img = rng.integers(0, 256, n).astype(np.uint8)
        img[: n // 4] = rng.choice(np.array([0, 1, 254, 255], np.uint8), n // 4)  # the ends
        yield img, A.ravel(), B.ravel(), bank, int(rng.integers(0, n // 3)) * 3


def _finish_covered(tallies):
    assert sum(tallies) > 0  # frames were changed


def _twins() -> tuple[Twin, ...]:
    from fieldsim import camera_response  # noqa: PLC0415
    from runtime import localisation, particles_kernel  # noqa: PLC0415
    from vision import segment  # noqa: PLC0415
    from vision.colour_table import ColourTable  # noqa: PLC0415

    return (
        Twin("particles.predict", _in_place(particles_kernel.predict), _in_place(localisation.predict_numpy),
             _predict_cases, _predict_tally, _predict_covered),
        Twin("particles.likelihood", _in_place(particles_kernel.likelihood, -1),
             _in_place(localisation.likelihood_numpy, -1), _likelihood_cases),
        Twin("colour.classify", ColourTable.classify_kernel, ColourTable.classify_numpy, _classify_cases,
             lambda args, classes: len(np.unique(classes)), _classify_covered),
        Twin("segment", segment.segment_by_kernel, segment.segment_by_opencv, _segment_cases, _segment_tally,
             _segment_covered),
        Twin("raster.object_ids", _object_ids(0), _object_ids(1), _raster_cases, _raster_tally, _raster_covered),
        Twin("raster.blur", _blur(0), _blur(1), _blur_cases, lambda args, img: not np.array_equal(img, args[0]),
             _blur_covered),
        Twin("raster.convex_fill", _fill_kernel, _fill_opencv, _fill_cases, lambda args, img: bool(img.any()),
             _fill_covered),
        Twin("raster.walls", _walls(0), _walls(1), _walls_cases, _walls_tally, _walls_covered),
        Twin("camera.finish", _in_place(camera_response.finish), _in_place(camera_response.finish_numpy),
             _finish_cases, lambda args, img: int(img.any()), _finish_covered),
    )


#: every twin, by name
TWINS = {t.name: t for t in _twins()}
