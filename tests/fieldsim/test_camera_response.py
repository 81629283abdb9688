"""The ERS-7 camera's faults (issue 28, item 1), each shown acting: the vignette and its colour
cast, the sensor noise, the per-robot colour response, the run's lighting, the shaded ball, the
blur of a turning head, and scale 0 as the clean camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import spec
from ers7.errors import ConfigError
from fieldsim import camera_response as cr
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import CameraPoseField, blur_from_poses, camera_pose_in_field
from fieldsim.unit import RobotUnit
from lab.sim.streams import Stream, stream_rng


def pose_looking(from_xyz, at_xyz) -> CameraPoseField:
    p = np.asarray(from_xyz, float)
    x = np.asarray(at_xyz, float) - p
    x /= np.linalg.norm(x)
    y = np.cross([0.0, 0.0, 1.0], x)
    y /= np.linalg.norm(y)
    return CameraPoseField(p, np.column_stack([x, y, np.cross(x, y)]))


def flat(value, A, B):
    """A flat (160, 208, 3) frame of ``value`` through the vignette alone (no noise)."""
    img = np.empty((160, 208, 3), np.uint8)
    img[:] = value
    flat_view = img.reshape(-1)
    cr.finish_numpy(flat_view, A.ravel(), B.ravel(), np.zeros(img.size, np.int8), 0)
    return img.astype(float)


# --- vignetting ----------------------------------------------------------------------------------
def test_a_vignetted_corner_is_darker_and_bluer_by_rUNSWifts_amounts():
    A, B = cr.vignette_maps(208, 160, 1.0)
    grey = flat((128, 128, 128), A, B)
    # Y 128 at the centre reads ~112 top-centre, ~96 mid-edge (the far side from the Y centre at
    # x = 110), ~79 in the far corner: -38 % (REFERENCE.md, RU05 ring.h inverted)
    assert grey[80, 110, 0] == 128
    assert abs(grey[0, 110, 0] - 112) <= 1.5
    assert abs(grey[80, 0, 0] - 96) <= 1.5
    assert abs(grey[0, 0, 0] - 79) <= 1.5 and abs(grey[159, 0, 0] - 79) <= 1.5
    # neutral chroma reads U (Cb) ~147, V (Cr) ~129 in the corner: toward blue
    assert abs(grey[0, 0, 1] - 147) <= 1.5 and abs(grey[0, 0, 2] - 129) <= 1.5
    assert grey[0, 0, 1] > grey[80, 104, 1] + 15
    # saturated chroma is compressed toward that point: an orange's U 55, V 204 keeps ~40 % of
    # its offset in the corner
    orange = flat((149, 55, 204), A, B)
    assert 147 - 0.5 * (147 - 55) < orange[0, 0, 1] < 147 - 0.3 * (147 - 55)
    assert 129 + 0.3 * (204 - 129) < orange[0, 0, 2] < 129 + 0.5 * (204 - 129)
    assert orange[80, 104, 1] == 55 and orange[80, 104, 2] == 204


def test_a_rendered_corner_of_the_carpet_is_darker_and_bluer_than_the_centre():
    # a camera looking straight down sees only carpet; the unit's camera darkens and blues the
    # corners, the clean camera does not
    pose = CameraPoseField(np.array([-1200.0, 600.0, 200.0]),
                           np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))
    for unit, dark in ((None, False), (RobotUnit(1, error_scale=1.0), True)):
        r = CameraRenderer(unit=unit)
        ids, _, _ = r.raster.object_ids(pose, (0.0, 0.0))
        assert (ids == 1).all()  # carpet, everywhere
        img = np.zeros((9, 160, 208, 3))
        for k in range(9):  # noise averaged away
            img[k] = r.render(pose, (0.0, 0.0, 0.0), (0.0, 0.0), np.random.default_rng(k)).yuv
        m = img.mean(axis=0)
        corner, centre = m[:6, :6].mean(axis=(0, 1)), m[77:83, 101:107].mean(axis=(0, 1))
        if dark:  # Y -38 %; the carpet's U (Cb) 113 pulled toward the corner's 147
            assert corner[0] < 0.70 * centre[0] and corner[1] > centre[1] + 12
        else:
            assert np.array_equal(corner, centre)


# --- noise ---------------------------------------------------------------------------------------
def test_noise_sigma_on_a_flat_patch_matches_the_units_sigma():
    r = CameraRenderer(unit=RobotUnit(2, error_scale=1.0))
    lo = [s[0] for s in cr.NOISE_SIGMA]
    hi = [s[2] for s in cr.NOISE_SIGMA]
    assert all(a <= s <= b for a, s, b in zip(lo, r.noise.sigma, hi))
    one = np.ones(160 * 208 * 3, np.float32)
    zero = np.zeros_like(one)
    rng = np.random.default_rng(5)
    patches = []
    for _ in range(40):
        img = np.full(160 * 208 * 3, 128, np.uint8)
        cr.finish(img, one, zero, r._noise, int(rng.integers(0, r._noise.size - img.size) // 3 * 3))
        patches.append(img.reshape(160, 208, 3)[60:100, 80:130].astype(float))
    sd = np.concatenate(patches).reshape(-1, 3).std(axis=0)
    for got, want in zip(sd, r.noise.sigma):
        # integer noise: sqrt(sigma^2 + 1/12) from the rounding
        assert abs(got - math.sqrt(want ** 2 + 1 / 12)) < 0.05 * want + 0.03, (sd, r.noise.sigma)
    # the sigma is the unit's: another unit's differs, and scale 0 has none
    assert CameraRenderer(unit=RobotUnit(3)).noise.sigma != r.noise.sigma
    assert cr.SensorNoise.sample(RobotUnit(2, error_scale=0.0)).sigma == (0.0, 0.0, 0.0)
    half = cr.SensorNoise.sample(RobotUnit(2, error_scale=0.5)).sigma
    assert np.allclose(half, np.array(r.noise.sigma) / 2)


# --- the colour response -------------------------------------------------------------------------
def test_two_units_colours_differ_and_one_unit_is_the_same_in_two_renderers():
    a, b = CameraRenderer(unit=RobotUnit(1)), CameraRenderer(unit=RobotUnit(1))
    c = CameraRenderer(unit=RobotUnit(2))
    assert a.response == b.response and np.array_equal(a.palette(1.0), b.palette(1.0))
    assert a.response != c.response and not np.array_equal(a.palette(1.0), c.palette(1.0))
    pose = pose_looking((-1000.0, 0.0, 200.0), (0.0, 0.0, 0.0))
    fa = a.render(pose, (0.0, 0.0, 0.0), (-600.0, 50.0), np.random.default_rng(3)).yuv
    fb = b.render(pose, (0.0, 0.0, 0.0), (-600.0, 50.0), np.random.default_rng(3)).yuv
    assert np.array_equal(fa, fb)
    # within rUNSWift's ranges at the sourced magnitudes, scale 1 (gain, and offset per plane; our
    # U is its V = Cb, our V its U = Cr)
    for k in range(12):
        resp = cr.ColourResponse.sample(RobotUnit(k, error_scale=1.0))
        for p in range(3):
            assert cr.RESPONSE_GAIN[p][0] <= resp.gain[p] <= cr.RESPONSE_GAIN[p][1]
            assert cr.RESPONSE_OFFSET[p][0] <= resp.offset[p] <= cr.RESPONSE_OFFSET[p][1]
    # the departure from the identity scales with error_scale
    full, half = (cr.ColourResponse.sample(RobotUnit(4, error_scale=1.0)),
                  cr.ColourResponse.sample(RobotUnit(4, error_scale=0.5)))
    assert np.allclose(np.array(half.gain) - 1, (np.array(full.gain) - 1) / 2)
    assert np.allclose(half.offset, np.array(full.offset) / 2)
    assert cr.ColourResponse.sample(RobotUnit(4, error_scale=0.0)).is_identity
    with pytest.raises(ConfigError, match="gain"):
        cr.ColourResponse(gain=(1.0, 0.0, 1.0))


# --- lighting ------------------------------------------------------------------------------------
def test_lighting_differs_between_two_run_seeds_and_is_equal_for_the_same_seed():
    def field(seed, scale=1.0):
        return cr.LightingField.sample(stream_rng(seed, Stream.LIGHTING), scale)

    assert field(3) == field(3)
    assert field(3) != field(4)
    pts = [(x, y) for x in np.linspace(-2700, 2700, 19) for y in np.linspace(-1800, 1800, 13)]
    for seed in range(6):
        f = field(seed)
        vals = np.array([f.factor_at(x, y) for x, y in pts])
        assert abs(f.level - 1) <= cr.LIGHT_RUN
        dev = np.abs(vals / f.level - 1)
        assert dev.max() <= cr.LIGHT_FIELD * 1.01  # the amplitude holds between the normalising grid's points
        assert vals.max() - vals.min() > 0.3 * cr.LIGHT_FIELD  # it does vary across the field
    assert field(3, scale=0.0) == cr.LightingField() and cr.LightingField().factor_at(100.0, 50.0) == 1.0
    # in a frame: the same view under two runs' light differs in brightness
    pose = pose_looking((-1000.0, 0.0, 200.0), (0.0, 0.0, 0.0))
    a = CameraRenderer(unit=RobotUnit(1), lighting_rng=stream_rng(3, Stream.LIGHTING))
    b = CameraRenderer(unit=RobotUnit(1), lighting_rng=stream_rng(8, Stream.LIGHTING))
    ya = a.render(pose, (0.0, 0.0, 0.0), (-600.0, 50.0), np.random.default_rng(1)).yuv[..., 0].mean()
    yb = b.render(pose, (0.0, 0.0, 0.0), (-600.0, 50.0), np.random.default_rng(1)).yuv[..., 0].mean()
    ratio = a.light_factor(pose) / b.light_factor(pose)
    assert abs(ratio - 1) > 0.01 and abs(ya / yb - ratio) < 0.02


# --- the shaded ball -----------------------------------------------------------------------------
def test_the_shaded_balls_top_is_brighter_than_its_underside_and_has_a_highlight():
    pose = pose_looking((-400.0, 0.0, 150.0), (0.0, 0.0, 21.0))
    ball = (-150.0, 0.0)
    r = CameraRenderer(unit=RobotUnit(1))
    ids, _, _ = r.raster.object_ids(pose, ball)
    top, up, low, under, spot = r.raster.ball_ids
    counts = {k: int((ids == k).sum()) for k in r.raster.ball_ids}
    assert all(counts[k] > 0 for k in (top, up, low, spot)), counts
    img = np.mean([r.render(pose, (0.0, 0.0, 0.0), ball, np.random.default_rng(k)).yuv for k in range(8)], axis=0)
    y = {k: img[..., 0][ids == k].mean() for k in counts if counts[k]}
    assert y[spot] > y[top] > y[up] > y[low]
    # the ball's upper rows are brighter than its lower rows (the highlight aside)
    rows = np.nonzero((ids == top) | (ids == up) | (ids == low) | (ids == under))[0]
    ball_px = np.isin(ids, r.raster.ball_ids) & (ids != spot)
    upper = img[..., 0][ball_px & (np.arange(160)[:, None] < np.percentile(rows, 25))].mean()
    lower = img[..., 0][ball_px & (np.arange(160)[:, None] > np.percentile(rows, 75))].mean()
    assert upper > 1.6 * lower
    # ground truth counts every band as the ball
    f = r.render(pose, (0.0, 0.0, 0.0), ball, np.random.default_rng(0), truth=True)
    assert f.truth["ball"].visible_px == sum(counts.values())
    # the band factors follow the stated Lambert model; scale 0 is a flat ball
    assert cr.ball_band_factors((0.75, 0.25), 1.0)[1] == pytest.approx(cr.lambert(0.25) / cr.lambert(0.75))
    flat_r = CameraRenderer(unit=RobotUnit(1, error_scale=0.0))
    pal = flat_r.palette(1.0)
    assert all(np.array_equal(pal[k], pal[top]) for k in r.raster.ball_ids)


# --- blur ----------------------------------------------------------------------------------------
def test_the_blur_follows_a_turning_head_through_the_camera_node():
    from ers7.contract.frame_ring import FrameRing
    from fieldsim.camera_node import CameraNode
    from fieldsim.field_world import FieldWorld

    seen = []

    class Recording(CameraRenderer):
        def render(self, pose, robot, ball_mm, rng, blur_px=(0.0, 0.0), truth=False):
            seen.append(blur_px)
            return super().render(pose, robot, ball_mm, rng, blur_px=blur_px, truth=truth)

    pan_rate = 2.0  # rad/s: a head sweep
    with FieldWorld() as w, FrameRing.create(n_slots=2) as ring:
        w.place_robot(0.0, 0.0, 0.0)
        node = CameraNode(ring, Recording(w.field.geometry), np.random.default_rng(0))
        q = np.zeros(spec.JOINT_COUNT)
        q[spec.HEAD] = (-0.3, 0.0, 0.0)
        for tick in range(12):
            q[spec.HEAD.start + 1] = pan_rate * tick * spec.TICK_S  # pan
            node.on_tick(tick, tick * spec.TICK_US, w, q.copy())
    fx = (spec.CAMERA_WIDTH_PX / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
    moving = seen[1:]  # the first frame has no earlier pose
    assert moving
    for du, dv in moving:
        # a pan of pan_rate over the 1/100 s exposure smears ~fx * pan_rate * 0.01 px sideways
        assert abs(abs(du) - fx * pan_rate * 0.01) < 0.1 * fx * pan_rate * 0.01 and abs(dv) < 0.3 * abs(du)


def test_the_blur_of_a_rotation_is_the_angle_swept_over_the_exposure():
    basis = (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    fx = (spec.CAMERA_WIDTH_PX / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
    fy = (spec.CAMERA_HEIGHT_PX / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
    # the camera sits ahead of the pan axis, so a pan also carries it sideways: ~8 % more smear
    # (at 1 m) than the angle alone
    a = camera_pose_in_field((0.0, 0.0), 0.0, basis, 110.0, (-0.3, 0.0, 0.0))
    b = camera_pose_in_field((0.0, 0.0), 0.0, basis, 110.0, (-0.3, 0.02, 0.0))  # pan 0.02 rad in 8 ms
    du, dv = blur_from_poses(a, b, spec.TICK_S, 0.01)
    assert 1.0 < abs(du) / (fx * 0.02 * 0.01 / spec.TICK_S) < 1.15 and abs(dv) < 0.1 * abs(du)
    c = camera_pose_in_field((0.0, 0.0), 0.0, basis, 110.0, (-0.3, 0.0, 0.02))  # nod (tilt2)
    du, dv = blur_from_poses(a, c, spec.TICK_S, 0.01)
    assert abs(abs(dv) - fy * 0.02 * 0.01 / spec.TICK_S) < 0.1 * abs(dv) and abs(du) < 0.1 * abs(dv)
    # the body turning (heading) smears too: the whole camera pose moves
    d = camera_pose_in_field((0.0, 0.0), 0.02, basis, 110.0, (-0.3, 0.0, 0.0))
    assert abs(blur_from_poses(a, d, spec.TICK_S, 0.01)[0]) > 0.8 * fx * 0.02 * 0.01 / spec.TICK_S


# --- scale 0 -------------------------------------------------------------------------------------
def test_error_scale_0_is_the_clean_camera():
    clean = CameraRenderer()
    zero = CameraRenderer(unit=RobotUnit(2, error_scale=0.0), lighting_rng=stream_rng(3, Stream.LIGHTING))
    assert not clean._finish and not zero._finish
    assert zero.lighting == cr.LightingField() and zero.response.is_identity and zero.noise.sigma == (0.0,) * 3
    pose = pose_looking((-1000.0, 0.0, 200.0), (0.0, 0.0, 0.0))
    a = clean.render(pose, (0.0, 0.0, 0.0), (-600.0, 50.0), np.random.default_rng(1), truth=True)
    b = zero.render(pose, (0.0, 0.0, 0.0), (-600.0, 50.0), np.random.default_rng(2))
    assert np.array_equal(a.yuv, b.yuv)
    # noise-free, unvignetted: every pixel is its object's palette colour
    ids, _, _ = clean.raster.object_ids(pose, (-600.0, 50.0))
    assert np.array_equal(a.yuv, clean.palette(1.0)[ids])
    # and the ball one flat colour
    ball = a.yuv[a.object_ids == 6]
    assert len(ball) > 50 and (ball == ball[0]).all()
