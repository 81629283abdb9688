"""A robot whose body departs from the drawing (``fieldsim.tolerances``) while its onboard vision
stays nominal: the ball percept is biased by the amount the geometry predicts, worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import spec
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import camera_pose_of_world
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank
from fieldsim.tolerances import BodyTolerances
from runtime.motion import MotionEngine, Stand
from runtime.motion.gait import GaitParams
from tests.fieldsim.helpers import settle
from vision.colour_table import default_table
from vision.geometry import CameraPose
from vision.recognise import BALL_RADIUS_MM, Recogniser

ROBOT_X = -1000.0
HEAD = (0.0, 0.0, -0.25)  # level neck, nose 14 deg down: the ball 300 mm ahead sits mid-image


@pytest.fixture(scope="module")
def rec():
    return Recogniser(default_table())


def percept(rec, tolerances, ball_ahead_of_neck_mm=300.0, ball_y_mm=0.0, head=HEAD):
    """(the ball percept of the nominal onboard vision, the world's true camera pose relative to
    the robot's place, the ball's true x ahead of the body centre) for a standing robot of
    ``tolerances`` (settling moves it a few mm: the truth is taken after)."""
    rng = np.random.default_rng(0)
    with FieldWorld(tolerances=tolerances) as w:
        w.place_robot(ROBOT_X, 0.0, 0.0)
        bx = spec.NECK_TILT1_AXIS_MM[0] + ball_ahead_of_neck_mm
        w.place_ball(ROBOT_X + bx, ball_y_mm)
        servos = ServoBank(rng, sensor_offset_rad=w.joint_sensor_offset_rad)
        engine = MotionEngine(GaitParams.kohl_stone_initial())
        engine.request(Stand())
        settle(w, servos, engine, head)
        q = servos.measured_rad()  # what the robot reads
        pose = camera_pose_of_world(w, q - servos.sensor_offset_rad)  # where the camera truly is
        r = CameraRenderer(w.field.geometry, tolerances=w.tolerances)
        X, Y = w.robot.position
        assert abs(w.robot.angle) < 1e-3 and abs(Y) < 1.0
        f = r.render(pose, (X, Y, w.robot.angle), w.ball.position_mm, rng)
        rel = pose.position_mm - np.array([X, Y, 0.0])
        return rec.process(f.yuv, CameraPose.from_joints(q)).ball, rel, w.ball.position_mm[0] - X


@pytest.mark.parametrize("pitch_deg", [2.0, -2.0])
def test_a_camera_mounted_two_degrees_off_reads_a_300_mm_ball_short_or_long_by_the_predicted_mm(rec, pitch_deg):
    nominal, pose, bx = percept(rec, None)
    off, _, _ = percept(rec, BodyTolerances(camera_pitch_rad=math.radians(pitch_deg)))
    assert nominal is not None and off is not None
    # by hand: the camera at (cx, cz) above the carpet sees the ball's centre (bx, R) at a
    # depression d = atan((cz - R) / (bx - cx)); a camera pitched up by p shows it p lower in
    # the image, which the nominal robot reads as the depression d + p, i.e. at
    # cx + (cz - R) / tan(d + p) -- short for p > 0, long for p < 0
    cx, cz = pose[0], pose[2]
    d = math.atan2(cz - BALL_RADIUS_MM, bx - cx)
    predicted = cx + (cz - BALL_RADIUS_MM) / math.tan(d + math.radians(pitch_deg)) - bx
    assert abs(predicted) > 15.0 and math.copysign(1.0, predicted) == -math.copysign(1.0, pitch_deg)
    bias = off.x_mm - nominal.x_mm  # the same frame but for the mount: the vision's own error cancels
    assert bias == pytest.approx(predicted, rel=0.1, abs=1.0)


def test_a_pan_sensor_two_degrees_off_turns_the_bearing_by_about_as_much(rec):
    # the pan joint settles 2 deg right of the reading: the robot's belief turns the whole head,
    # and the ball it sees, 2 deg left about the (upright) neck, 67.5 mm ahead of the body
    # centre -- from the body centre that is a bearing of 2 deg x (bx - 67.5) / bx
    nominal, _, _ = percept(rec, None)
    off, _, bx = percept(rec, BodyTolerances(head_sensor_offset_rad=(0.0, math.radians(2.0), 0.0)))
    shift = math.degrees(off.bearing_rad - nominal.bearing_rad)
    lever = (bx - spec.NECK_TILT1_AXIS_MM[0]) / bx
    assert shift == pytest.approx(2.0 * lever, rel=0.1)


def test_a_nominal_robot_reads_the_300_mm_ball_within_a_few_mm(rec):
    nominal, _, bx = percept(rec, None)
    assert abs(nominal.x_mm - bx) < 10.0 and abs(nominal.y_mm) < 5.0
