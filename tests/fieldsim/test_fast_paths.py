"""The simulator's and runtime's plain-float hot paths give exactly what their numpy forms give.

* ``kinematics.foot_positions_list`` against the vectorised leg forward kinematics;
* ``ServoBank.bits`` (packbits) against the weighted sum of the mask;
* the camera's rasteriser (walls culled by the view, boxes in plain floats, a goal mouth cast
  over its whole box) and palette (one 32-bit lookup) against their plain forms, pixel for
  pixel, over random camera poses anywhere on the field.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from ers7 import kinematics


def foot_positions_vectorised(q):
    q = np.asarray(q, dtype=float).reshape(4, 3)
    pads = kinematics.PAD_VECTORS_MM
    u, z = kinematics.leg_plane_foot_mm(q[:, 0], q[:, 2], pads[:, 0], pads[:, 1])
    ab = q[:, 1]
    out = np.empty((4, 3))
    out[:, 0] = kinematics.HIP_POSITIONS_MM[:, 0] + kinematics.LEG_X_SIGN * u
    out[:, 1] = kinematics.HIP_POSITIONS_MM[:, 1] + kinematics.LEG_Y_SIGN * (-z * np.sin(ab))
    out[:, 2] = z * np.cos(ab)
    return out


def test_foot_positions_list_equals_the_vectorised_form():
    rng = np.random.default_rng(7)
    for _ in range(2000):
        q = rng.uniform(-2.5, 2.5, 12)
        assert kinematics.foot_positions_list(q) == foot_positions_vectorised(q).tolist()
    assert kinematics.foot_positions_list(np.zeros(12)) == foot_positions_vectorised(np.zeros(12)).tolist()


@pytest.mark.parametrize("bad", [np.zeros(11), np.zeros((4, 3)), np.r_[np.zeros(11), np.nan]])
def test_foot_positions_list_rejects_bad_angles(bad):
    with pytest.raises(ValueError):
        kinematics.foot_positions_list(bad)


def test_servo_bits_equals_the_weighted_sum():
    from fieldsim.servo import ServoBank
    rng = np.random.default_rng(3)
    for _ in range(500):
        mask = rng.random(15) < rng.random()
        want = int(np.dot(mask.astype(np.int64), 1 << np.arange(15)))
        assert ServoBank.bits(mask) == want
        assert ServoBank.bits(mask.tolist()) == want  # any other mask takes the general path


# --- the camera ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def renderer():
    from fieldsim.camera import CameraRenderer
    return CameraRenderer()


def random_poses(renderer, n, seed):
    """(position, rotation, ball) anywhere on the carpet, looking anywhere, the ball anywhere
    (in the goals and at the walls too)."""
    rng = np.random.default_rng(seed)
    g = renderer.geometry
    s = g.spec
    out = []
    while len(out) < n:
        x, y = rng.uniform(-s.half_length_mm, s.half_length_mm), rng.uniform(-s.half_width_mm, s.half_width_mm)
        if not g.inside(x, y, 5.0):
            continue
        yaw, pitch, roll = rng.uniform(-math.pi, math.pi), rng.uniform(-1.4, 0.6), rng.uniform(-0.6, 0.6)
        cz, sz, cp, sp, cr, sr = (f(a) for a in (yaw, pitch, roll) for f in (math.cos, math.sin))
        R = (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
             @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))
        ball = (float(rng.uniform(-s.half_length_mm - s.goal_depth_mm, s.half_length_mm + s.goal_depth_mm)),
                float(rng.uniform(-s.half_width_mm, s.half_width_mm)))
        out.append((np.array([x, y, rng.uniform(30, 320)]), R, ball))
    return out


def walls_plain(r, R, c, ids):
    """Every wall quad in front of the camera plane clipped and filled, none culled."""
    from fieldsim.raster import NEAR_MM, WALL, _clip_near, _to_camera
    loc = _to_camera(r._wall_pts, c, R)  # the products in the renderer's order (CPU-independent)
    for i in range(8):
        q = loc[4 * i:4 * i + 4]
        if q[:, 0].max() < NEAR_MM:
            continue
        if q[:, 0].min() < NEAR_MM:
            q = np.array(_clip_near(q.tolist()))
        poly = np.empty((len(q), 2))
        poly[:, 0] = (r.cx - 0.5) - r.fx * q[:, 1] / q[:, 0]
        poly[:, 1] = (r.cy - 0.5) - r.fy * q[:, 2] / q[:, 0]
        cv2.fillConvexPoly(ids, np.round(poly * 16.0).astype(np.int32), WALL, cv2.LINE_8, 4)


def boxes_plain(r, R, c):
    """The image boxes of beacons and goal mouths, every box projected with numpy."""
    from fieldsim.raster import _CUBOID_EDGES, NEAR_MM, _to_camera
    out, inside = [None] * r._n_boxes, [False] * r._n_boxes
    for k in range(r._n_boxes):
        p = _to_camera(r._box_corners[k], c, R)
        front = p[:, 0] >= NEAR_MM
        if not front.any():
            continue
        q = p
        if not front.all():
            i, j = _CUBOID_EDGES
            cross = front[i] != front[j]
            i, j = i[cross], j[cross]
            f = (NEAR_MM - p[i, 0]) / (p[j, 0] - p[i, 0])
            q = np.concatenate([p[front], p[i] + f[:, None] * (p[j] - p[i])])
        u, v = r.cx - r.fx * q[:, 1] / q[:, 0], r.cy - r.fy * q[:, 2] / q[:, 0]
        u0, u1 = max(0, math.floor(max(u.min(), -1.0))), min(r.W, math.ceil(min(u.max(), r.W + 1.0)) + 1)
        v0, v1 = max(0, math.floor(max(v.min(), -1.0))), min(r.H, math.ceil(min(v.max(), r.H + 1.0)) + 1)
        if u0 < u1 and v0 < v1:
            out[k] = (v0, v1, u0, u1)
        inside[k] = bool(front.all() and u.min() >= -1 and u.max() <= r.W + 1 and v.min() >= -1
                         and v.max() <= r.H + 1)
    return out, inside


def mouth_plain(r, R, c, sx, box, ids):
    """A goal mouth cast ray by ray: only the rays through it, gathered and scattered back."""
    s = r._s
    v0, v1, u0, u1 = box
    dx, dy, dz = (a.ravel() for a in r._rays(R, v0, v1, u0, u1))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(sx * dx > 1e-9, (sx * s.half_length_mm - c[0]) / dx, np.inf)
    y, z = c[1] + t * dy, c[2] + t * dz
    m = np.flatnonzero((np.abs(y) < s.goal_width_mm / 2) & (z >= 0.0) & (z < s.wall_height_mm))
    oid, _ = r._goal(np.full(m.size, sx, dtype=np.float32), dx[m], dy[m], dz[m], c)
    vv, uu = np.divmod(m, u1 - u0)
    ids[v0:v1, u0:u1][vv, uu] = oid


def test_culled_walls_and_plain_float_boxes_draw_what_the_plain_forms_draw(renderer):
    r = renderer.raster
    culled = 0
    for c, R, _ in random_poses(renderer, 400, seed=11):
        got, want = np.zeros((r.H, r.W), np.uint8), np.zeros((r.H, r.W), np.uint8)
        r._walls(R, c, got)
        walls_plain(r, R, c, want)
        assert np.array_equal(got, want)
        assert r._boxes(R, c) == boxes_plain(r, R, c)
        culled += int((((r._wall_pts - c) @ R)[:, 0].reshape(8, 4).max(axis=1) >= 1.0).sum())
    assert culled > 400  # walls in front of the camera were there to cull


def test_a_goal_mouth_cast_over_its_box_equals_the_ray_by_ray_cast(renderer):
    r = renderer.raster
    before = np.random.default_rng(12).integers(0, r.n_ids, (r.H, r.W)).astype(np.uint8)
    seen = 0
    for c, R, _ in random_poses(renderer, 600, seed=12):
        boxes, _ = r._boxes(R, c)
        for g, sx in enumerate((1, -1)):
            box = boxes[2 * len(r.beacons) + g]
            if box is None:
                continue
            got, want = before.copy(), before.copy()
            r._mouth(R, c, sx, box, got)
            mouth_plain(r, R, c, sx, box, want)
            assert np.array_equal(got, want)
            seen += int((got != before).any())
    assert seen > 20  # views into a goal were there to cast


def test_the_palette_word_lookup_equals_a_lookup_per_channel():
    # the render's one 32-bit lookup and its finishing pass (vignette, noise) equal a lookup per
    # channel of the palette under the frame's light, then the numpy finishing pass
    from fieldsim.camera import CameraRenderer
    from fieldsim.camera_pose import CameraPoseField
    from fieldsim.camera_response import finish_numpy
    from fieldsim.unit import RobotUnit

    r = CameraRenderer(unit=RobotUnit(2), lighting_rng=np.random.default_rng(4))
    for c, R, ball in random_poses(r, 30, seed=13):
        pose = CameraPoseField(c, R)
        got = r.render(pose, (0.0, 0.0, 0.0), ball, np.random.default_rng(1), truth=True)
        ids, _, _ = r.raster.object_ids(pose, ball)
        pal = r.palette(r.light_factor(pose))
        lut = np.zeros((256, 3), np.uint8)
        lut[:len(pal)] = pal
        want = cv2.merge([cv2.LUT(ids, lut[:, i].copy()) for i in range(3)])
        n = r.H * r.W * 3
        off = int(np.random.default_rng(1).integers(0, r._noise.size - n + 1) // 3 * 3)
        finish_numpy(want.reshape(-1), r._A, r._B, r._noise, off)
        assert np.array_equal(got.yuv, want)
        assert np.array_equal(got.object_ids, r.raster.unshaded(ids))


def test_the_floor_plan_is_built_once_per_field_and_equals_a_fresh_build():
    from fieldsim.camera import CameraRenderer
    from fieldsim.field import FieldGeometry, FieldSpec

    a, b = CameraRenderer(), CameraRenderer()
    assert a.raster._floor_plan is b.raster._floor_plan
    assert np.array_equal(a.raster._floor_plan, a.raster._build_floor_plan())
    with pytest.raises(ValueError):  # shared: nobody may draw on it
        a.raster._floor_plan[0, 0] = 0
    small = CameraRenderer(FieldGeometry.build(FieldSpec(length_mm=3600.0, width_mm=2400.0)))
    assert small.raster._floor_plan.shape != a.raster._floor_plan.shape
    assert np.array_equal(small.raster._floor_plan, small.raster._build_floor_plan())


def test_an_unblocked_servo_step_equals_the_step_that_clips_to_the_blocks():
    from ers7 import spec
    from fieldsim.servo import ServoBank

    rng = np.random.default_rng(11)
    fast, plain = ServoBank(np.random.default_rng(1)), ServoBank(np.random.default_rng(1))
    plain._any_block = lambda: True  # always takes the clipping path
    plain._blocking = True
    j = spec.joint_index("neck_tilt1")
    for k in range(600):
        cmd = rng.uniform(spec.JOINT_MIN_RAD, spec.JOINT_MAX_RAD) * rng.uniform(0.0, 1.2)
        loads = rng.normal(0.0, 0.4, 12).tolist()
        for b in (fast, plain):
            if k % 100 == 30:
                b.block(j, lo_rad=-0.2)
            if k % 100 == 70:
                b.unblock(j if k % 200 else None)
            b.command(cmd)
            b.set_load(loads)
            b.step(spec.TICK_S)
        assert np.array_equal(fast.angle_rad, plain.angle_rad)
        assert np.array_equal(fast.saturated, plain.saturated)
        assert np.array_equal(fast.velocity_rad_s, plain.velocity_rad_s)
    assert not fast._blocking  # the last call unblocked every joint
