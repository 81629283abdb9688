"""The camera renderer's painter's order against an exact per-pixel ray cast of the same scene.

The renderer draws beacons, walls (polygons), the carpet (a homography warp of the floor plan),
goal mouths and the ball back to front; ``reference_ids`` casts every pixel's ray against floor,
walls, goal boxes, beacons and ball with a depth buffer, the way the renderer used to.  They must
agree up to polygon-edge pixels, in ordinary views and in the awkward ones: against a wall,
looking into a goal, the ball in a goal mouth, objects crossing the camera plane.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import CameraPoseField, camera_pose_in_field
from fieldsim.field import FieldGeometry, FieldSpec
from fieldsim.raster import BALL, BEACON0, CARPET, LINE, WALL


@pytest.fixture(scope="module")
def renderer():
    return CameraRenderer(FieldGeometry.build(FieldSpec()))


def reference_ids(r: CameraRenderer, pose: CameraPoseField, ball_mm) -> np.ndarray:
    """Object ids by casting every pixel's ray (lines painted as carpet)."""
    R, c = np.asarray(pose.rotation, float), np.asarray(pose.position_mm, float)
    dx, dy, dz = (a.ravel() for a in r.raster._rays(R, 0, r.H, 0, r.W))
    oid, depth, _ = r.raster._scene(dx, dy, dz, c)
    for k, b in enumerate(r.raster.beacons):
        (bx, by), rad = b.centre_mm, b.radius_mm
        ox, oy = c[0] - bx, c[1] - by
        a = dx * dx + dy * dy
        bq = ox * dx + oy * dy
        disc = bq * bq - a * (ox * ox + oy * oy - rad * rad)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (-bq - np.sqrt(np.maximum(disc, 0))) / a
        z = c[2] + t * dz
        hit = (disc >= 0) & (t > 0) & (z >= b.bands[0].z_min_mm) & (z <= b.bands[-1].z_max_mm) & (t < depth)
        band = np.where(z >= b.bands[2].z_min_mm, 2, np.where(z >= b.bands[1].z_min_mm, 1, 0))
        oid[hit] = (BEACON0 + 3 * k + band[hit]).astype(np.uint8)
        depth[hit] = t[hit]
    rad = r.raster.ball_radius_mm
    o = c - np.array([ball_mm[0], ball_mm[1], rad])
    a = dx * dx + dy * dy + dz * dz
    bq = dx * o[0] + dy * o[1] + dz * o[2]
    disc = bq * bq - a * (o @ o - rad * rad)
    with np.errstate(invalid="ignore"):
        t = (-bq - np.sqrt(np.maximum(disc, 0))) / a
    hit = (disc >= 0) & (t > 0) & (t < depth)
    oid[hit] = BALL
    return oid.reshape(r.H, r.W)


def pose_looking(from_xyz, at_xyz, roll_rad=0.0) -> CameraPoseField:
    """A camera at ``from_xyz`` (mm) with its optical axis through ``at_xyz``."""
    p = np.asarray(from_xyz, float)
    x = np.asarray(at_xyz, float) - p
    x /= np.linalg.norm(x)
    y = np.cross([0.0, 0.0, 1.0], x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    y, z = cr * y + sr * z, -sr * y + cr * z
    return CameraPoseField(p, np.column_stack([x, y, z]))


def compare(r, pose, ball):
    got, _, _ = r.raster.object_ids(pose, ball)
    got = r.raster.unshaded(got)  # the ball's silhouette: its shading bands as one id
    want = reference_ids(r, pose, ball)
    got = np.where(got == LINE, CARPET, got)
    return got, want, float(np.mean(got == want))


AWKWARD = {
    # (camera position, look-at point, ball): what makes each view hard
    "open field, ball ahead": ((-1000, 0, 200), (0, 0, 0), (-600, 50)),
    "into the yellow goal": ((1700, 100, 180), (2500, 0, 60), (1500, -200)),
    "ball in the sky-blue goal mouth": ((-1500, 0, 150), (-2300, 0, 40), (-2230, 120)),
    "against the side wall, along it": ((300, 1380, 160), (1500, 1450, 120), (900, 1300)),
    "into a corner": ((1800, 1100, 200), (2300, 1500, 50), (2000, 1200)),
    "beacon straddling the camera plane": ((1380, 1400, 250), (1000, 1600, 300), (0, 0)),
    "ball under the chin": ((0, 0, 90), (60, 0, 0), (40, 0)),
    "looking up over the wall": ((-500, -900, 220), (1350, -1600, 350), (-400, -800)),
}


def floor_cells_at_a_wall(r: CameraRenderer, pose: CameraPoseField, pixels: np.ndarray) -> bool:
    """True when every given pixel's ray meets the carpet within half a floor-plan cell's
    diagonal of the walls' foot."""
    from fieldsim.raster import FLOOR_CELL_MM

    R, c = np.asarray(pose.rotation, float), np.asarray(pose.position_mm, float)
    dx, dy, dz = (a[pixels].astype(float) for a in r.raster._rays(R, 0, r.H, 0, r.W))
    if np.any(dz >= 0):
        return False
    t = -c[2] / dz
    x, y = c[0] + t * dx, c[1] + t * dy
    gap = np.min([d - (n[0] * x + n[1] * y) for n, d in zip(r.raster._edge_n, r.raster._edge_d)], axis=0)
    return bool(np.all(np.abs(gap) <= FLOOR_CELL_MM * math.sqrt(0.5) + 0.1))


def edges(ids: np.ndarray, reach: int = 2) -> np.ndarray:
    """Pixels with a differently labelled pixel at most ``reach`` pixels away (either axis)."""
    p = np.pad(ids, reach, mode="edge")
    out = np.zeros(ids.shape, bool)
    for dv in range(2 * reach + 1):
        for du in range(2 * reach + 1):
            out |= p[dv:dv + ids.shape[0], du:du + ids.shape[1]] != ids
    return out


@pytest.mark.parametrize("name", list(AWKWARD))
def test_painters_order_matches_the_exact_ray_cast(renderer, name):
    cam, at, ball = AWKWARD[name]
    got, want, agree = compare(renderer, pose_looking(cam, at, roll_rad=0.1), ball)
    assert agree >= 0.985, (name, agree)
    # polygons are filled half a pixel wide of their edges (OpenCV rounds both ends of a span):
    # every disagreement lies at an edge of the exact image, or is a floor-plan cell that the
    # wall's foot crosses (a grazing view stretches those along the junction)
    off = (got != want) & ~edges(want, 1)
    assert not off.any() or floor_cells_at_a_wall(renderer, pose_looking(cam, at, roll_rad=0.1), off), name
    # the exact parts (ball, beacons) are the cast's, pixel for pixel, but where a wall's edge
    # covers them
    for oid in (BALL, *range(BEACON0, renderer.raster.n_ids)):
        n_want, n_got = int((want == oid).sum()), int((got == oid).sum())
        assert n_got <= n_want and n_want - n_got <= max(3, 0.05 * n_want), (name, oid, n_got, n_want)


def test_random_robot_poses_agree_with_the_ray_cast(renderer):
    rng = np.random.default_rng(7)
    g = renderer.geometry
    s = g.spec
    worst = 1.0
    for _ in range(40):
        while True:
            x, y = rng.uniform(-s.half_length_mm, s.half_length_mm), rng.uniform(-s.half_width_mm, s.half_width_mm)
            if g.inside(x, y, 150.0):
                break
        heading = rng.uniform(-math.pi, math.pi)
        basis = (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
        head = (rng.uniform(-1.2, 0.0), rng.uniform(-1.5, 1.5), rng.uniform(-0.3, 0.7))
        pose = camera_pose_in_field((x, y), heading, basis, rng.uniform(80, 140), head)
        b = rng.uniform(150, 1500)
        ball = (float(np.clip(x + b * math.cos(heading), -2150, 2150)),
                float(np.clip(y + b * math.sin(heading), -1400, 1400)))
        _, _, agree = compare(renderer, pose, ball)
        worst = min(worst, agree)
    assert worst >= 0.985


def test_the_ball_in_a_goal_is_partly_hidden_by_the_end_wall(renderer):
    # seen from the side, a ball behind the end wall beside the mouth shows only above the wall
    pose = pose_looking((-1600, -500, 120), (-2250, 250, 60))
    ball = (-2250.0, 280.0)  # in the goal mouth's corner, behind the wall's end
    got, want, _ = compare(renderer, pose, ball)
    n_ref = int((want == BALL).sum())
    assert 0 < int((got == BALL).sum()) and abs(int((got == BALL).sum()) - n_ref) <= max(3, 0.05 * n_ref)
    full = reference_ids(renderer, pose, ball)
    assert (full == WALL).any()


def test_sphere_box_holds_every_ball_pixel(renderer):
    rng = np.random.default_rng(3)
    for _ in range(30):
        pose = pose_looking((rng.uniform(-500, 500), rng.uniform(-500, 500), rng.uniform(60, 250)),
                            (rng.uniform(-200, 200), rng.uniform(-200, 200), 0.0), rng.uniform(-0.5, 0.5))
        ball = (float(rng.uniform(-300, 300)), float(rng.uniform(-300, 300)))
        want = reference_ids(renderer, pose, ball) == BALL
        box = renderer.raster._sphere_box(np.asarray(pose.rotation), np.asarray(pose.position_mm),
                                          (ball[0], ball[1], renderer.raster.ball_radius_mm),
                                          renderer.raster.ball_radius_mm)
        if box is None:
            assert not want.any()
            continue
        v0, v1, u0, u1 = box
        inside = np.zeros_like(want)
        inside[v0:v1, u0:u1] = True
        assert not (want & ~inside).any()


def test_a_long_smear_is_a_line_kernel_split_in_halves(renderer):
    img = np.zeros((renderer.H, renderer.W, 3), np.uint8)
    img[70:90, 95:115] = 200  # a bright square
    out = renderer._blur(img, (24.0, 7.0))
    # the light is spread along the motion, not lost, and the square's centre is dimmed
    assert abs(float(out.astype(float).sum()) - float(img.astype(float).sum())) < 0.02 * float(img.astype(float).sum())
    assert out[80, 105, 0] < 200
    row = out[80, :, 0].astype(float)
    assert np.count_nonzero(row > 10) > 20 + 15  # wider than the square: smeared along u
    col = out[:, 105, 0].astype(float)
    assert np.count_nonzero(col > 10) < np.count_nonzero(row > 10)  # less along v (7 px vs 24)


def test_the_camera_pose_is_the_matrix_composition():
    # camera_pose_in_field multiplies in plain floats: the same pose as the matrix product
    # H(heading) M(basis) [head pose], to rounding
    from ers7 import kinematics, spec

    rng = np.random.default_rng(11)
    for _ in range(500):
        basis = kinematics.ground_axes(*rng.uniform(-0.3, 0.3, 2))
        head, heading = rng.uniform([-1.3, -1.6, -0.3], [0.1, 1.6, 0.9]), float(rng.uniform(-math.pi, math.pi))
        xy, h = rng.uniform(-2000, 2000, 2), float(rng.uniform(80, 140))
        pose = camera_pose_in_field(tuple(xy), heading, basis, h, head)
        o, axes = kinematics.head_pose(*(float(v) for v in head))
        up, fwd, left = (np.asarray(v) for v in basis)
        M = np.array([fwd, left, up])
        c, s = math.cos(heading), math.sin(heading)
        H = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        cam = np.asarray(o) + spec.CAMERA_FROM_TILT2_MM[0] * np.asarray(axes[0]) \
            + spec.CAMERA_FROM_TILT2_MM[1] * np.asarray(axes[2])
        np.testing.assert_allclose(pose.position_mm, H @ M @ cam + [xy[0], xy[1], h], rtol=0, atol=1e-9)
        np.testing.assert_allclose(pose.rotation, H @ M @ np.array(axes).T, rtol=0, atol=1e-12)


def test_the_blur_is_the_matrix_form_of_the_image_motion():
    # blur_from_poses sees the current optical axis from the earlier pose in plain floats: the
    # same image motion as the matrix product R_prev^T (p - c_prev), to rounding
    from ers7 import spec
    from fieldsim.camera_pose import blur_from_poses

    rng = np.random.default_rng(12)
    fx = (spec.CAMERA_WIDTH_PX / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
    fy = (spec.CAMERA_HEIGHT_PX / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
    moved = 0
    for _ in range(500):
        a = pose_looking(rng.uniform(-1500, 1500, 3), rng.uniform(-1500, 1500, 3), rng.uniform(-0.5, 0.5))
        b = pose_looking(a.position_mm + rng.normal(0, 5, 3), a.position_mm + a.rotation[:, 0] * 1000
                         + rng.normal(0, 30, 3), rng.uniform(-0.5, 0.5))
        got = blur_from_poses(a, b, 0.033, 0.01)
        loc = a.rotation.T @ (b.position_mm + 1000.0 * b.rotation[:, 0] - a.position_mm)
        want = (0.0, 0.0) if loc[0] <= 1.0 else (fx * loc[1] / loc[0] * 0.01 / 0.033,
                                                  fy * loc[2] / loc[0] * 0.01 / 0.033)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        moved += got != (0.0, 0.0)
    assert moved > 400
    # poses given as plain sequences, and no earlier pose
    still = CameraPoseField((0.0, 0.0, 200.0), np.eye(3).tolist())
    assert blur_from_poses(still, still, 0.033, 0.01) == (0.0, 0.0)
    assert blur_from_poses(None, still, 0.033, 0.01) == (0.0, 0.0)
