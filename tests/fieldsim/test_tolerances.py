"""The robot as built (``fieldsim.tolerances``): drawn per unit, scaled by its error scale, and
acting where the world renders, stands and reports its joints."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ers7 import spec
from ers7.contract.bus import open_bus
from ers7.errors import ConfigError
from fieldsim import tolerances as tol
from fieldsim.body import BodyModel, head_pose, true_head_pose
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import camera_pose_of_world
from fieldsim.field_world import FieldWorld
from fieldsim.node import VirtualERS7
from fieldsim.servo import ServoBank, ServoParams
from fieldsim.tolerances import BodyTolerances
from fieldsim.unit import RobotUnit
from tests.fieldsim.helpers import STAND


def deviations(t: BodyTolerances) -> np.ndarray:
    n = BodyTolerances()
    return np.array([t.focal_rel, t.cx_offset_px, t.cy_offset_px, t.camera_forward_mm - n.camera_forward_mm,
                     t.camera_up_mm - n.camera_up_mm, t.camera_pitch_rad, t.camera_yaw_rad, t.camera_roll_rad,
                     t.neck_length_mm - n.neck_length_mm, *t.head_sensor_offset_rad, *t.lower_leg_delta_mm])


def test_a_unit_is_the_same_robot_twice_and_two_units_differ():
    a, b = BodyTolerances.sample(RobotUnit(3)), BodyTolerances.sample(RobotUnit(3))
    assert a == b
    c = BodyTolerances.sample(RobotUnit(4))
    assert np.all(deviations(a) != deviations(c))


def test_scale_zero_is_the_nominal_robot_exactly_and_the_scale_multiplies_every_deviation():
    assert BodyTolerances.sample(RobotUnit(5, error_scale=0.0)) == BodyTolerances()
    assert BodyTolerances().nominal and BodyTolerances().camera_mount() is None
    assert BodyTolerances().joint_sensor_offset_rad() is None
    one, two = (deviations(BodyTolerances.sample(RobotUnit(5, error_scale=s))) for s in (1.0, 2.0))
    np.testing.assert_allclose(two, 2.0 * one, rtol=1e-9, atol=1e-12)
    assert np.all(one != 0)


def test_the_draws_have_the_sourced_spread_over_a_pool():
    # the sourced magnitudes are scale 1 (the fitted default scales them, fieldsim.unit)
    pool = np.array([deviations(BodyTolerances.sample(RobotUnit(u, error_scale=1.0))) for u in range(400)])
    # rUNSWift RobotDef.h: pan 95 % within 4 deg, tilt within 3 deg
    pan95 = np.percentile(np.abs(np.degrees(pool[:, 10])), 95)
    tilt95 = np.percentile(np.abs(np.degrees(pool[:, [9, 11]])), 95)
    assert 3.2 < pan95 < 4.8 and 2.4 < tilt95 < 3.6
    # the teams' 184-200 px for the 192 px focal length as the 95 % range
    f95 = np.percentile(np.abs(pool[:, 0]) * 192.0, 95)
    assert 6.0 < f95 < 10.0
    assert np.all(np.abs(pool) <= tol.CLIP_SIGMA * np.array(
        [tol.FOCAL_REL_SIGMA] + [tol.PRINCIPAL_PX_SIGMA] * 2 + [tol.CAMERA_OFFSET_MM_SIGMA] * 2
        + [tol.MOUNT_RAD_SIGMA] * 3 + [tol.NECK_MM_SIGMA, tol.HEAD_TILT_RAD_SIGMA, tol.HEAD_PAN_RAD_SIGMA,
                                       tol.HEAD_TILT_RAD_SIGMA] + [tol.LOWER_LEG_MM_SIGMA] * 4) + 1e-12)


@pytest.mark.parametrize("bad", [{"focal_rel": 0.9}, {"neck_length_mm": -1.0}, {"camera_pitch_rad": math.nan},
                                 {"head_sensor_offset_rad": (0.0, 0.0)}, {"lower_leg_delta_mm": (0, 0, 0, 50.0)}])
def test_a_bad_tolerance_is_refused_by_name(bad):
    with pytest.raises(ConfigError, match=next(iter(bad))):
        BodyTolerances(**bad)


def test_sample_needs_a_robot_unit():
    with pytest.raises(TypeError, match="RobotUnit"):
        BodyTolerances.sample(3)


def test_the_true_camera_intrinsics_move_the_image():
    t = BodyTolerances(focal_rel=0.04, cx_offset_px=3.0, cy_offset_px=-2.0)
    fx, fy, cx, cy = t.intrinsics()
    fx0 = (spec.CAMERA_WIDTH_PX / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
    assert fx == pytest.approx(1.04 * fx0) and (cx, cy) == (107.0, 78.0)
    # a renderer of that robot projects with them; the nominal one with Sony's field of view
    nominal, built = CameraRenderer(), CameraRenderer(tolerances=t)
    assert (built.raster.fx, built.raster.fy, built.raster.cx, built.raster.cy) == (fx, fy, cx, cy)
    assert (nominal.raster.fx, nominal.raster.cx) == (fx0, 104.0)
    # and its frames show the ball off where the nominal camera shows it: the centroid moves by
    # the principal point's shift and stretches by the focal length about it
    from fieldsim.camera_pose import CameraPoseField

    c, s = math.cos(0.3), math.sin(0.3)  # looking 0.3 rad down: columns = camera x, y, z
    pose = CameraPoseField(np.array([-1000.0, 0.0, 150.0]), np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))
    ball = (-600.0, 40.0)
    cents = []
    for r in (nominal, built):
        ids, _, _ = r.raster.object_ids(pose, ball)
        vs, us = np.nonzero(ids == 6)  # the ball's object id
        cents.append((us.mean(), vs.mean()))
    (u0, v0), (u1, v1) = cents
    assert u1 - cx == pytest.approx(1.04 * (u0 - 104.0), abs=0.6)
    assert v1 - cy == pytest.approx(1.04 * (v0 - 80.0), abs=0.6)


def test_the_head_reading_carries_the_offset_while_the_joint_and_the_camera_use_the_truth():
    t = BodyTolerances(head_sensor_offset_rad=(math.radians(2.0), math.radians(-3.0), math.radians(1.5)))
    off = t.joint_sensor_offset_rad()
    assert off is not None and list(off[:12]) == [0.0] * 12
    s = ServoBank(np.random.default_rng(0), ServoParams(noise_rad=0.0), initial_rad=STAND, sensor_offset_rad=off)
    cmd = STAND.copy()
    cmd[spec.HEAD] = (-0.4, 0.2, 0.1)
    for _ in range(200):
        s.command(cmd)
        s.step(spec.TICK_S)
    # the loop closes on the sensor: the reading shows the command, the joint stands off it
    np.testing.assert_allclose(s.measured_rad(), cmd, atol=1e-9)
    np.testing.assert_allclose(s.angle_rad, cmd - off, atol=1e-9)
    row = np.zeros(18)
    lo, hi = np.full(15, -4.0), np.full(15, 4.0)
    s.read_state(row, lo, hi)
    np.testing.assert_allclose(row[1:16], cmd, atol=1e-9)

    class Spy:
        renderer = None

        def __init__(self):
            self.angles = []

        def on_tick(self, tick, sim_time_us, world, measured_rad, truth=False):
            self.angles.append(np.array(measured_rad))
            return []

    spy = Spy()
    with open_bus("local:tolerances") as bus, FieldWorld(tolerances=t) as w:
        node = VirtualERS7(bus, np.random.default_rng(0), w, camera=spy, initial_rad=cmd,
                           servo_params=ServoParams(noise_rad=0.0))
        np.testing.assert_array_equal(node.servos.sensor_offset_rad, off)
        node._sample()
        reading = node._state_rows[0][1:16]
        np.testing.assert_allclose(reading, cmd, atol=1e-9)  # on the bus: the command, as read
        np.testing.assert_allclose(spy.angles[0], node.servos.angle_rad, atol=1e-12)  # the camera: the truth
        np.testing.assert_allclose(spy.angles[0][spec.HEAD] - reading[spec.HEAD], -off[spec.HEAD], atol=1e-9)
        node.close()


def test_a_nominal_world_takes_its_old_paths():
    with FieldWorld() as w, FieldWorld(tolerances=BodyTolerances.sample(RobotUnit(2, 0.0))) as z:
        for world in (w, z):
            assert world.head_constants is None and world.camera_mount is None
            assert world.joint_sensor_offset_rad is None
        q = np.r_[STAND[:12], -0.3, 0.2, 0.1]
        a, b = camera_pose_of_world(w, q), camera_pose_of_world(z, q)
        assert a.position_mm.tobytes() == b.position_mm.tobytes() and a.rotation.tobytes() == b.rotation.tobytes()
    assert true_head_pose(-0.3, 0.2, 0.1, spec.NECK_LENGTH_MM) == head_pose(-0.3, 0.2, 0.1)


def test_the_world_camera_sits_on_the_true_neck_camera_offset_and_mount():
    t = BodyTolerances(neck_length_mm=81.0, camera_forward_mm=82.0, camera_up_mm=14.0,
                       camera_pitch_rad=math.radians(1.0))
    q = np.r_[STAND[:12], 0.0, 0.0, 0.0]
    with FieldWorld() as w, FieldWorld(tolerances=t) as z:
        a, b = camera_pose_of_world(w, q), camera_pose_of_world(z, q)
        # head level and straight: the neck stands along the body's up, the camera's offset along
        # the head's axes -- 1 mm up, then 0.94 mm forward and 0.6 mm down -- and it looks 1 deg higher
        d = b.position_mm - a.position_mm
        assert np.linalg.norm(d) == pytest.approx(math.hypot(0.94, 1.0 - 0.6), abs=1e-6)
        angle = math.degrees(math.acos(np.clip(a.rotation[:, 0] @ b.rotation[:, 0], -1, 1)))
        assert angle == pytest.approx(1.0, abs=1e-6)
        assert np.allclose(b.rotation.T @ b.rotation, np.eye(3))


def test_longer_legs_stand_the_body_higher():
    legs = np.asarray(STAND[:12])
    heights = []
    for t in (None, BodyTolerances(lower_leg_delta_mm=(2.0, 2.0, 2.0, 2.0))):
        b = BodyModel(tolerances=t)
        for _ in range(50):
            b.step(legs, spec.TICK_S)
        heights.append(b.height_mm)
    # by the pads' lengthening along the lower legs, as the legs' forward kinematics place the feet
    from ers7 import kinematics_kernel as kk  # noqa: PLC0415

    feet = []
    for cst in (kk.constants(), BodyTolerances(lower_leg_delta_mm=(2.0,) * 4).leg_constants(kk.constants())):
        f = np.zeros((4, 3))
        assert kk.feet_into(np.ascontiguousarray(legs), cst, f)
        feet.append(f)
    drop = float(np.mean(feet[0][:, 2] - feet[1][:, 2]))
    assert 1.0 < drop < 2.0
    assert heights[1] - heights[0] == pytest.approx(drop, abs=0.1)


def test_the_scenario_world_is_its_units_robot():
    from contextlib import ExitStack  # noqa: PLC0415

    from lab.sim.assembly import make_camera, make_world  # noqa: PLC0415
    from lab.sim.scenario import load_scenario  # noqa: PLC0415

    sc = load_scenario("scenarios/acquire.toml")
    built = dataclasses.replace(sc, world=dataclasses.replace(sc.world, unit=6, error_scale=1.0, camera=True))
    ideal = dataclasses.replace(sc, world=dataclasses.replace(built.world, error_scale=0.0))
    w, _ = make_world(built, np.random.default_rng(0))
    w0, _ = make_world(ideal, np.random.default_rng(0))
    try:
        assert w.tolerances == BodyTolerances.sample(RobotUnit(6, error_scale=1.0))
        assert w0.tolerances == BodyTolerances()
        with ExitStack() as stack:
            cam = make_camera(built, w, 0, stack)
            assert (cam.renderer.raster.fx, cam.renderer.raster.cx) == w.tolerances.intrinsics()[::2]
    finally:
        w.close()
        w0.close()
