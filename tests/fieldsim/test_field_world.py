"""The robot in the field: walls stop it, IR ray casts, the three chin-pinch outcomes, the held
ball turning with the robot, and determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import spec
from fieldsim import ers7_shape as shape
from fieldsim.body import head_point, head_pose
from fieldsim.field import FieldSpec
from fieldsim.ball_contact import HoldParams, _closest_on_segment, pusher_positions
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank, ServoParams

from .helpers import HEAD_DOWN_RAD, STAND, Driver, approach
from .trot import Trot, cycle_table, stand_angles


def test_world_rejects_a_foreign_dt_and_bad_placements():
    w = FieldWorld()
    servos = ServoBank(np.random.default_rng(0))
    with pytest.raises(ValueError, match="dt_s"):
        w.step(0.004, servos)
    with pytest.raises(ValueError, match="2500"):
        w.place_robot(2500.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="nan"):
        w.place_ball(math.nan, 0.0)
    with FieldWorld(physics_dt_s=0.004) as w4:
        assert w4.field.steps_per_tick == 2


def test_trot_moves_the_robot_and_a_wall_stops_it():
    d = Driver()
    d.world.place_robot(1700.0, 700.0, 0.0)  # beside the goal mouth: a solid end wall 500 mm ahead
    d.trot(125 * 8)
    gt = d.world.ground_truth()
    # the chest (105 mm ahead of the centre) and the head stop at the wall's inside face
    assert gt["robot"]["x_mm"] + shape.TORSO_FRONT_MM <= 2200.0 + 1.0
    assert gt["robot"]["x_mm"] > 1700.0 + 250.0
    assert "wall" in gt["contacts"]
    assert gt["falls"] == 0


def test_speed_in_the_field_is_near_the_no_slip_estimate():
    d = Driver()
    d.world.place_robot(-1500.0, 0.0, 0.0)
    d.trot(125)
    x0 = d.world.ground_truth()["robot"]["x_mm"]
    d.trot(125 * 5)
    speed = (d.world.ground_truth()["robot"]["x_mm"] - x0) / 5.0
    nominal = Trot().no_slip_speed_mm_s()
    assert 0.75 * nominal < speed < 1.1 * nominal  # servo lag shortens the real locus


def _standing_world(x=0.0, y=0.0, heading=0.0, wall_height_mm=None):
    d = Driver(FieldWorld(FieldSpec(wall_height_mm=wall_height_mm)) if wall_height_mm else None)
    d.world.place_robot(x, y, heading)
    d.world.place_ball(1500.0, 1000.0)
    d.stand(10)
    return d


def test_horizontal_ray_hits_the_ball_at_the_right_distance():
    d = _standing_world()
    w = d.world
    w.place_ball(500.0, 0.0)
    h = w.body.height_mm
    # a ray from the body origin's foot-print at the ball's centre height, straight ahead
    up, fwd, left = w.body.basis
    o = tuple(up[i] * (42.0 - h) for i in range(3))
    dist = w.ray_mm(o, fwd, 1500.0)
    assert dist == pytest.approx(500.0 - 42.0, abs=0.5)


def test_head_ir_reads_the_wall_ahead():
    # walls taller than the head, so the level head IR meets one (the default border is 10 cm)
    d = _standing_world(1400.0, 700.0, 0.0, wall_height_mm=300.0)
    d.stand(12)
    w = d.world
    pose = head_pose(*[float(v) for v in d.servos.angle_rad[spec.HEAD]])
    cam = w.frame().to_world(head_point(pose, (spec.CAMERA_FROM_TILT2_MM[0], 0.0, spec.CAMERA_FROM_TILT2_MM[1])))
    assert cam[2] < 300.0  # below the wall top: the head IR sees the wall
    axis = w.frame().dir_to_world(pose[1][0])
    expected = (2200.0 - cam[0]) / axis[0]  # along the (slightly pitched) camera axis
    far = [f.head_far_ir_mm for f in d.frames if f.head_far_ir_mm is not None]
    near = [f.head_near_ir_mm for f in d.frames if f.head_near_ir_mm is not None]
    assert far and np.mean(far) == pytest.approx(expected, rel=0.05)
    assert not near  # 650 mm is beyond the near sensor's 500 mm


def test_chest_ir_reads_the_floor_when_nothing_is_ahead():
    d = _standing_world()
    reads = [f.chest_ir_mm for f in d.frames if f.chest_ir_mm is not None]
    w = d.world
    cd = spec.CHEST_IR_DOWN_RAD
    exact = w.ray_mm((spec.CHEST_IR_X_MM, 0.0, spec.CHEST_IR_Z_MM), (math.cos(cd), 0.0, -math.sin(cd)), 900.0)
    pitch = w.body.last.pitch_rad
    height = w.body.height_mm + spec.CHEST_IR_X_MM * -math.sin(pitch) + spec.CHEST_IR_Z_MM * math.cos(pitch)
    assert exact == pytest.approx(height / math.sin(cd + pitch), rel=0.03)
    assert np.mean(reads) == pytest.approx(exact, rel=0.1)


# --- the chin pinch -------------------------------------------------------------------------

def test_head_lowered_in_time_holds_the_ball_blocks_the_tilt_and_reads_near_on_the_chest_ir():
    d, _ = approach(lower_at_tick=110)
    gt = d.world.ground_truth()
    assert gt["ball_held"] and gt["captures"] == 1
    tilt = d.servos.angle_rad[spec.joint_index("neck_tilt1")]
    assert tilt > HEAD_DOWN_RAD + math.radians(8.0)  # seed 000: the tilt stops short
    assert d.servos.setpoint_rad[12] == pytest.approx(HEAD_DOWN_RAD)
    chest = [f.chest_ir_mm for f in d.frames[-40:] if f.chest_ir_mm is not None]
    assert max(chest) < 120.0  # seed 001: the ball under the chin reads near
    assert d.ball_distance_mm() < shape.TORSO_FRONT_MM + 42.0 + 40.0
    # the same stance with the ball gone: the 30 deg ray reaches the floor, far beyond the ball
    d.world.place_ball(2000.0, 0.0)
    d.stand(40, HEAD_DOWN_RAD)
    free_chest = [f.chest_ir_mm for f in d.frames[-30:] if f.chest_ir_mm is not None]
    assert np.mean(free_chest) > np.mean(chest) + 15.0


def test_the_chest_irs_30_deg_ray_also_sees_a_ball_resting_a_few_cm_ahead_of_the_pocket():
    # Sony p.18 / Tekkotsu aim the chest IR 30 deg down: from this tall stance (front 120 mm) the
    # ray meets the floor ~210 mm out, so a ball the head knocked 70-80 mm ahead of the chest
    # face still reads near -- the reading says "ball close ahead", not "ball held"
    d, _ = approach(lower_at_tick=60)
    gt = d.world.ground_truth()
    assert not gt["ball_held"]
    fx, _ = d.world.planar.to_robot_frame(gt["ball"]["x_mm"], gt["ball"]["y_mm"])
    assert 40.0 < fx - 42.0 - shape.TORSO_FRONT_MM < 120.0
    chest = [f.chest_ir_mm for f in d.frames[-40:] if f.chest_ir_mm is not None]
    assert max(chest) < 120.0


def test_head_lowered_too_early_knocks_the_ball_away():
    d, chest_tick = approach(lower_at_tick=85)
    gt = d.world.ground_truth()
    assert not gt["ball_held"] and gt["captures"] == 0
    assert chest_tick is None  # the chest never touched it: the head did
    assert d.ball_distance_mm() > 400.0
    assert d.servos.angle_rad[12] == pytest.approx(HEAD_DOWN_RAD, abs=0.01)


def test_head_lowered_too_late_the_chest_bumps_the_ball_away():
    d, chest_tick = approach(lower_at_tick=150)
    gt = d.world.ground_truth()
    assert chest_tick is not None and chest_tick < 150
    assert not gt["ball_held"] and gt["captures"] == 0
    assert d.ball_distance_mm() > shape.TORSO_FRONT_MM + 42.0 + 40.0
    assert d.servos.angle_rad[12] == pytest.approx(HEAD_DOWN_RAD, abs=0.01)


@pytest.mark.parametrize("lower_at_tick,first_part", [(110, "chin_capture"), (85, "head_push"),
                                                      (150, "chest")])
def test_the_contact_journal_names_what_touched_the_ball_first(lower_at_tick, first_part):
    d, _ = approach(lower_at_tick=lower_at_tick, journal=True)
    events = d.world.contact.events
    assert events and events[0].part == first_part
    assert all(e.time_s > 0 for e in events) and events == sorted(events, key=lambda e: e.time_s)
    if first_part == "chin_capture":  # in the pocket, straight from above, the head coming down
        e = events[0]
        assert shape.POCKET_GAP_MIN_MM <= e.gap_mm <= shape.POCKET_GAP_MAX_MM and e.normal_z < -0.7
        assert e.tilt1_rate_deg_s < -50.0


def test_the_journal_is_off_by_default_and_changes_nothing():
    on, _ = approach(lower_at_tick=110, journal=True)
    off, _ = approach(lower_at_tick=110)
    assert off.world.contact.events == []
    assert on.world.ground_truth() == off.world.ground_truth()


def _capture_then_turn(hold: HoldParams):
    d = Driver(FieldWorld(hold=hold))
    d.world.place_robot(0.0, 0.0, 0.0)
    d.stand(20)
    d.ball_ahead(5.0)
    d.stand(60, HEAD_DOWN_RAD)
    assert d.world.ball_held
    h0 = d.world.ground_truth()["robot"]["heading_rad"]
    turn = np.c_[cycle_table(Trot(locus_length_mm=0.0, turn_mm=40.0)), np.zeros((80, 3))]
    turn[:, 12] = HEAD_DOWN_RAD
    for k in range(250):
        d.tick(turn[k % len(turn)])
    return d, d.world.ground_truth()["robot"]["heading_rad"] - h0


def _head_over_ball(tilt1_deg: float, nod_deg: float, gap_mm: float, lateral_mm: float = 0.0,
                    overlap: bool = True):
    """A standing robot with its head held at (tilt1, nod); then the ball is put ``gap_mm``
    ahead of the chest (under the head if ``overlap``).  Returns the world, the servos and the
    normal from the head's nearest point to the ball's centre."""
    q = STAND.copy()
    q[12], q[14] = math.radians(tilt1_deg), math.radians(nod_deg)
    w = FieldWorld()
    w.place_robot(0.0, 0.0, 0.0)
    w.place_ball(1500.0, 1000.0)
    servos = ServoBank(np.random.default_rng(0), ServoParams(noise_rad=0.0), initial_rad=q)
    servos.command(q)
    for _ in range(10):
        w.step(w.physics_dt_s, servos)
    w.place_ball(shape.TORSO_FRONT_MM + w.ball.radius_mm + gap_mm, lateral_mm)
    pose = head_pose(*[float(v) for v in servos.angle_rad[spec.HEAD]])
    ha, hb, _, _ = pusher_positions(w.frame(), pose, w.body.last.feet_body_mm)
    centre = (*w.ball.body.position, w.ball.radius_mm)
    _, qh = _closest_on_segment(ha, hb, centre)
    d = math.dist(qh, centre)
    assert (d < w.ball.radius_mm + shape.HEAD_RADIUS_MM) == overlap  # the head on the ball's top
    return w, servos, [(centre[i] - qh[i]) / d for i in range(3)]


def test_a_chin_coming_down_beyond_the_balls_centre_pins_it_in_the_pocket():
    # the ball 40 mm ahead of the chest (outside the 30 mm pocket, inside the pinch reach); the
    # head comes down from -60 deg onto its far top and drags it back under the chin
    w, servos, _ = _head_over_ball(-60.0, 30.0, 40.0, overlap=False)
    cmd = servos.setpoint_rad.copy()
    cmd[12] = math.radians(-75.0)
    servos.command(cmd)
    for _ in range(60):
        servos.step(w.physics_dt_s)
        w.step(w.physics_dt_s, servos)
    gt = w.ground_truth()
    assert gt["ball_held"] and gt["captures"] == 1
    fx, _ = w.planar.to_robot_frame(*w.ball.position_mm)
    gap = fx - w.ball.radius_mm - shape.TORSO_FRONT_MM
    # pinned where the chin caught it, not shoved back against the chest
    assert 15.0 <= gap <= shape.POCKET_GAP_MAX_MM
    # and the tilt stopped short of its command on the ball
    assert servos.angle_rad[12] > math.radians(-75.0) + math.radians(1.5)


def test_a_chin_landing_short_of_the_balls_centre_or_beside_the_legs_pushes_it_away():
    # (tilt1, nod, gap, lateral): the chin meets the ball's near top; the ball sits outside the legs
    for args in ((-75.0, 0.0, 45.0, 0.0), (-75.0, 30.0, 35.0, 30.0)):
        w, servos, n = _head_over_ball(*args)
        x0, y0 = w.planar.to_robot_frame(*w.ball.position_mm)
        for _ in range(40):
            w.step(w.physics_dt_s, servos)
        gt = w.ground_truth()
        assert not gt["ball_held"] and gt["captures"] == 0, args
        x, y = w.planar.to_robot_frame(*w.ball.position_mm)
        assert x > x0 + 5.0 or abs(y) > abs(y0) + 5.0, (args, x0, y0, x, y)


def test_held_ball_turns_with_the_robot():
    d, turned = _capture_then_turn(HoldParams())
    assert turned > 1.0
    assert d.world.ball_held
    x, y = d.world.planar.to_robot_frame(*d.world.ball.position_mm)
    assert abs(y) < shape.POCKET_HALF_WIDTH_MM and x < shape.TORSO_FRONT_MM + 42.0 + 40.0


def test_a_weak_hold_is_torn_loose_by_the_turn_and_the_tilt_is_freed():
    d, turned = _capture_then_turn(HoldParams(force_n=0.002))
    assert turned > 1.0
    assert not d.world.ball_held and d.world.releases >= 1
    assert d.servos.angle_rad[12] == pytest.approx(HEAD_DOWN_RAD, abs=0.02)


def test_a_kick_releases_the_ball():
    d = Driver()
    d.world.place_robot(0.0, 0.0, 0.0)
    d.stand(20)
    d.ball_ahead(5.0)
    d.stand(60, HEAD_DOWN_RAD)
    assert d.world.ball_held
    bx, by = d.world.ball.position_mm
    d.world.ball.body.velocity = (1500.0, 0.0)  # an impulse from outside (a kick)
    d.stand(20, HEAD_DOWN_RAD)
    assert not d.world.ball_held
    assert d.world.ball.position_mm[0] > bx + 100.0


def test_falls_show_in_ground_truth():
    d = Driver()
    d.world.place_robot(0.0, 0.0, 0.0)
    bad = np.r_[stand_angles(Trot()), 0.0, 0.0, 0.0]  # Trot()'s stance, front legs swung back: it tips
    bad[0] = bad[3] = -0.9
    bad[2] = bad[5] = 0.2
    for _ in range(100):
        d.tick(bad)
    gt = d.world.ground_truth()
    assert gt["fallen"] and gt["falls"] == 1
    assert d.frames[-1].paws == (False, False, False, False)


def _run(seed: int):
    d = Driver(seed=seed, noise=True)
    d.world.place_robot(-1000.0, 0.0, 0.0)
    d.trot(160)
    d.ball_ahead(150.0)
    d.trot(110)
    d.stand(80, HEAD_DOWN_RAD)
    return d.world.ground_truth(), d.frames


def test_two_seeded_runs_are_exactly_equal():
    a, fa = _run(7)
    b, fb = _run(7)
    assert a == b
    assert fa == fb
    c, fc = _run(8)
    assert fc != fa  # the seed reaches the sensor noise


def test_the_world_hands_the_stance_loads_and_the_battery_voltage_to_the_servos():
    from .helpers import Driver

    d = Driver()
    d.world.battery.used_s = 0.5 * d.world.battery.capacity_s
    d.trot(30)
    assert d.servos.supply_mv == pytest.approx(d.world.battery.mv)
    assert list(d.servos.load_nm[:12]) == list(d.world.body.joint_load_nm)
    assert np.abs(d.servos.load_nm[:12]).max() > 0.05
    slowest = np.minimum(d.servos.speed_up_rad_s, d.servos.speed_down_rad_s)
    assert (slowest[:12] < d.servos.max_speed_rad_s[:12]).any()


def test_the_sensors_ask_for_the_body_frame_only_on_ticks_an_ir_sensor_reads():
    # a frame computed every tick and one asked for by the sensors give the same readings; the
    # lazy one is computed on 7 ticks of 15 (the chest reads every 5th tick, the head every 3rd)
    eager, lazy = Driver(seed=4, noise=True), Driver(seed=4, noise=True)
    asked = []

    def frame():
        asked.append(lazy.k)
        return lazy.world.frame()

    for k in range(30):
        cmd = STAND.copy()
        for d in (eager, lazy):
            d.servos.command(cmd)
            for _ in range(d.world.field.steps_per_tick):
                d.servos.step(d.world.physics_dt_s)
                d.world.step(d.world.physics_dt_s, d.servos)
        a = eager.world.sensors.sense(eager.world.body.last, eager.world.frame(), eager.servos,
                                      eager.world.battery, eager.rng)
        b = lazy.world.sensors.sense(lazy.world.body.last, frame, lazy.servos, lazy.world.battery, lazy.rng)
        assert a == b
        eager.k += 1
        lazy.k += 1
    assert asked == [k for k in range(30) if k % 5 == 0 or k % 3 == 0]


def test_sensor_frame_of_is_the_constructors_frame():
    from fieldsim.world import SensorFrame

    args = dict(chest_ir_mm=None, head_near_ir_mm=123.5, head_far_ir_mm=None, accel_m_s2=(0.1, -0.2, 9.8),
                paws=(True, False, True, True), battery_pct=97.25, battery_mv=8300.0)
    a, b = SensorFrame(**args), SensorFrame.of(**args)
    assert a == b and repr(a) == repr(b) and hash(a) == hash(b)
    assert vars(a) == vars(b) and list(vars(a)) == list(vars(b))
