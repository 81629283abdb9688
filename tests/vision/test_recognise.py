"""Recognisers on rendered frames with known answers: the ball's distance and bearing, beacon
identity, a ball cut by the image edge, no false ball in noise; and one head model shared by the
runtime and the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import spec
from fieldsim.body import head_pose as sim_head_pose
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import camera_pose_of_world
from fieldsim.field import FieldSpec
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank
from runtime.motion import MotionEngine, Stand
from runtime.motion.gait import GaitParams
from tests.fieldsim.helpers import settle
from vision.colour_table import default_table
from vision.geometry import CameraPose
from vision.recognise import Recogniser

LOW_WALLS = FieldSpec(wall_height_mm=100.0)  # the shipped border height, stated for the record


def snapshot(robot, ball, head, field_spec=FieldSpec(), seed=0):
    """Render one frame of a standing robot; returns (yuv, measured joints, truth)."""
    rng = np.random.default_rng(seed)
    with FieldWorld(field_spec) as w:
        w.place_robot(*robot)
        w.place_ball(*ball)
        servos = ServoBank(rng)
        engine = MotionEngine(GaitParams.kohl_stone_initial())
        engine.request(Stand())
        settle(w, servos, engine, head)
        q = servos.measured_rad()
        r = CameraRenderer(w.field.geometry)
        X, Y = w.robot.position
        f = r.render(camera_pose_of_world(w, q), (X, Y, w.robot.angle), w.ball.position_mm, rng,
                     truth=True)
        return f.yuv, q, f.truth


@pytest.fixture(scope="module")
def rec():
    return Recogniser(default_table())


def test_the_runtime_and_the_simulator_share_one_head_model_and_it_is_a_rotation():
    # one head model serves both sides, so camera and percepts agree: the simulator's
    # (ers7.kinematics.head_pose) and the one the camera pose's kernel runs, bit for bit
    from ers7 import kinematics_kernel  # noqa: PLC0415
    from ers7.kinematics import head_pose  # noqa: PLC0415

    assert head_pose is sim_head_pose
    for t1, p, t2 in [(0, 0, 0), (-0.7, 0.5, 0.3), (-1.2, -1.4, -0.2)]:
        o, axes = head_pose(t1, p, t2)
        fo, f_axes = head_pose(float(t1), float(p), float(t2))  # floats, as the kernel takes them
        ko, *k_axes = kinematics_kernel.head_pose(float(t1), float(p), float(t2), spec.NECK_LENGTH_MM,
                                                  *(float(v) for v in spec.NECK_TILT1_AXIS_MM))
        assert np.array(ko).tobytes() == np.array(fo).tobytes()
        assert np.array(k_axes).tobytes() == np.array(f_axes).tobytes()
        R = np.array(axes)
        assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
        # the nod axis sits one neck length from the tilt1 axis
        assert np.linalg.norm(np.subtract(o, spec.NECK_TILT1_AXIS_MM)) == pytest.approx(spec.NECK_LENGTH_MM)
    # tilt2 positive raises the nose; tilt1 negative lowers the neck forward
    assert head_pose(0.0, 0.0, 0.3)[1][0][2] > 0 > head_pose(0.0, 0.0, -0.2)[1][0][2]
    assert head_pose(-0.5, 0.0, 0.0)[0][0] > head_pose(0.0, 0.0, 0.0)[0][0]


def test_at_error_scale_zero_the_world_builds_the_onboard_head_and_at_scale_one_it_differs_by_the_tolerance():
    # the head model above is shared only by the nominal robot: a unit at error scale 0 is built
    # to the drawing the onboard kernel reads; at scale 1 its neck, camera offset, camera mount
    # and head sensors depart from it by the unit's drawn tolerances (fieldsim.tolerances)
    from fieldsim.body import true_head_pose  # noqa: PLC0415
    from fieldsim.tolerances import BodyTolerances  # noqa: PLC0415
    from fieldsim.unit import RobotUnit  # noqa: PLC0415
    from vision import pose_kernel  # noqa: PLC0415

    onboard = np.asarray(pose_kernel.CONSTANTS[pose_kernel.NECK:pose_kernel.CAMERA + 2])
    ideal = BodyTolerances.sample(RobotUnit(4, error_scale=0.0))
    assert ideal.head_constants().tobytes() == onboard.tobytes()
    assert ideal.camera_mount() is None and ideal.joint_sensor_offset_rad() is None
    t = BodyTolerances.sample(RobotUnit(4, error_scale=1.0))
    assert not np.array_equal(t.head_constants(), onboard)
    reading = (0.0, 0.0, 0.0)  # the head as the robot reads it: level and straight
    true = np.subtract(reading, t.head_sensor_offset_rad)
    o, axes = sim_head_pose(*reading)  # what the robot believes
    to, t_axes = true_head_pose(*true, t.neck_length_mm)
    # the nod axis: one true neck length up the truly tilted neck, against one nominal one
    assert np.linalg.norm(np.subtract(to, spec.NECK_TILT1_AXIS_MM)) == pytest.approx(t.neck_length_mm)
    assert np.linalg.norm(np.subtract(to, o)) > abs(t.neck_length_mm - spec.NECK_LENGTH_MM)
    # the optical axis: level in belief; truly raised by the mount less the two tilt sensors' offsets
    cam_x = np.array(t_axes).T @ t.camera_mount()[:, 0]
    assert axes[0][2] == pytest.approx(0.0, abs=1e-12)
    o1, _, o2 = t.head_sensor_offset_rad
    assert math.asin(cam_x[2]) == pytest.approx(t.camera_pitch_rad - o1 - o2, abs=math.radians(0.05))


@pytest.mark.parametrize("ball,head", [((-600.0, 0.0), (-0.5, 0.0, 0.0)),
                                       ((0.0, 300.0), (-0.2, 0.3, 0.1)),
                                       ((700.0, -400.0), (0.0, -0.2, 0.1))])
def test_ball_distance_and_bearing_on_known_frames(rec, ball, head):
    yuv, q, truth = snapshot((-1000.0, 0.0, 0.0), ball, head)
    assert truth["ball"].visible_px >= 30
    p = rec.process(yuv, CameraPose.from_joints(q))
    assert p.ball is not None
    t = truth["ball"]
    assert abs(p.ball.distance_mm - t.distance_mm) / t.distance_mm < 0.10
    assert abs(math.degrees(p.ball.bearing_rad - t.bearing_rad)) < 2.0


def test_no_ball_when_none_is_in_view_even_with_orange_ish_noise(rec):
    yuv, q, truth = snapshot((-1000.0, 0.0, 0.0), (1500.0, 1200.0), (-0.3, -0.8, 0.0))
    assert truth["ball"].visible_px == 0
    noisy = yuv.copy()
    rng = np.random.default_rng(3)
    vs, us = rng.integers(0, 160, 300), rng.integers(0, 208, 300)
    noisy[vs, us] = (150, 80, 190)  # isolated orange pixels
    assert rec.process(noisy, CameraPose.from_joints(q)).ball is None


def test_ball_cut_by_the_image_edge_is_still_found(rec):
    # head panned left: the ball ahead sits on the right edge of the image, partly outside
    yuv, q, truth = snapshot((-1000.0, 0.0, 0.0), (-500.0, 0.0), (0.0, 0.40, -0.1))
    t = truth["ball"]
    assert t.visible_px >= 30 and t.box_px[2] == 207 and not t.whole
    p = rec.process(yuv, CameraPose.from_joints(q))
    assert p.ball is not None
    assert abs(p.ball.distance_mm - t.distance_mm) / t.distance_mm < 0.15


@pytest.mark.parametrize("robot,pan,name", [
    ((1350.0, 0.0, math.pi / 2), 0.0, "beacon_yellow_left"),
    ((1350.0, 0.0, -math.pi / 2), 0.0, "beacon_yellow_right"),
    ((-1350.0, 0.0, math.pi / 2), 0.0, "beacon_sky_blue_left"),
    ((-1350.0, 0.0, -math.pi / 2), 0.0, "beacon_sky_blue_right")])
def test_beacon_identity_from_which_colour_is_on_top(rec, robot, pan, name):
    yuv, q, truth = snapshot(robot, (0.0, 0.0), (0.0, pan, 0.15), LOW_WALLS)
    assert truth[name].whole
    p = rec.process(yuv, CameraPose.from_joints(q))
    assert [b.name for b in p.beacons] == [name]
    b = p.beacons[0]
    assert abs(b.slope_deg - 90.0) < 5.0
    # from the body centre to the beacon's axis (it read 8-25 % short from the camera before)
    assert abs(b.distance_mm - truth[name].distance_mm) / truth[name].distance_mm < 0.03
    assert abs(math.remainder(b.bearing_rad - truth[name].bearing_rad, math.tau)) < math.radians(1.0)


@pytest.mark.parametrize("axis,cam_z,pitch", [((1500.0, 300.0), 200.0, 0.25), ((2500.0, -900.0), 260.0, -0.1),
                                              ((700.0, 100.0), 150.0, 0.0)])
def test_beacon_range_recovers_the_axis_from_exact_band_points(axis, cam_z, pitch):
    # a camera ahead of the body centre, pitched; the band centroids drawn where beacon_range
    # says they lie (on the visible face, r pi / 4 in front of the axis, at 250 and 350 mm)
    from vision.geometry import CameraIntrinsics
    from vision.recognise import BEACON_RADIUS_MM, beacon_range

    intr = CameraIntrinsics()
    c, s = math.cos(pitch), math.sin(pitch)
    R = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])  # columns: camera x, y, z (pitched down)
    pose = CameraPose(np.array([170.0, 10.0, cam_z]), R)
    cx, cy = pose.position_mm[:2]
    d = np.array(axis) - (cx, cy)
    face = np.array(axis) - BEACON_RADIUS_MM * math.pi / 4 * d / np.linalg.norm(d)
    up = pose.project(intr, (*face, 350.0))
    lo = pose.project(intr, (*face, 250.0))
    mid = pose.project(intr, (*face, 300.0))
    dist, brg = beacon_range(pose, intr, up[:2], lo[:2], mid[:2])
    assert dist == pytest.approx(math.hypot(*axis), rel=1e-9)
    assert brg == pytest.approx(math.atan2(axis[1], axis[0]), abs=1e-9)


def test_the_shipped_field_shows_whole_beacons_and_30_cm_walls_would_hide_the_lower_band(rec):
    # why the field border is modelled at 10 cm (fieldsim/field.py, docs/field.md)
    yuv, q, truth = snapshot((1350.0, 0.0, math.pi / 2), (0.0, 0.0), (0.0, 0.0, 0.15))
    assert truth["beacon_yellow_left"].whole
    assert [b.name for b in rec.process(yuv, CameraPose.from_joints(q)).beacons] == ["beacon_yellow_left"]
    yuv, q, truth = snapshot((1350.0, 0.0, math.pi / 2), (0.0, 0.0), (0.0, 0.0, 0.15),
                             FieldSpec(wall_height_mm=300.0))
    t = truth["beacon_yellow_left"]
    assert t.visible_px > 0 and not t.whole


def test_two_seeded_renders_are_equal_and_seeds_differ():
    a = snapshot((-1000.0, 0.0, 0.0), (-600.0, 0.0), (-0.5, 0.0, 0.0), seed=4)[0]
    b = snapshot((-1000.0, 0.0, 0.0), (-600.0, 0.0), (-0.5, 0.0, 0.0), seed=4)[0]
    c = snapshot((-1000.0, 0.0, 0.0), (-600.0, 0.0), (-0.5, 0.0, 0.0), seed=5)[0]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


