"""The body model: support, attitude, locomotion from stance feet, falls, accelerometer, head."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import kinematics, spec
from ers7.errors import ConfigError
from fieldsim.body import BodyModel, BodyParams, head_point, head_pose

from .trot import Trot, cycle_table, stand_angles

DT = spec.TICK_S


def _integrate(body: BodyModel, table, ticks: int):
    """Drive the body with true angles; integrate its planar velocity (robot frame -> plane)."""
    x = y = th = 0.0
    for k in range(ticks):
        r = body.step(table[k % len(table)], DT)
        vx, vy = r.velocity_mm_s
        x += (math.cos(th) * vx - math.sin(th) * vy) * DT
        y += (math.sin(th) * vx + math.cos(th) * vy) * DT
        th += r.yaw_rate_rad_s * DT
    return x, y, th


def test_standing_on_four_feet_level_and_at_the_right_height():
    q = stand_angles()
    b = BodyModel()
    r = b.step(q, DT)
    feet = kinematics.foot_positions_mm(q)
    assert r.contacts == (True, True, True, True)
    # front pad centres 120 mm, hind 130 mm below the body: nose-down pitch, height in between,
    # plus the pad radius (the pads, not their centres, touch the floor)
    assert r.pitch_rad == pytest.approx(math.atan2(10.0, feet[0, 0] - feet[2, 0]), abs=1e-6)
    pad_mm = spec.FOOT_DIAMETER_MM / 2
    assert 120.0 + pad_mm < r.height_mm < 130.0 + pad_mm
    assert abs(r.roll_rad) < 1e-9
    for _ in range(20):
        r = b.step(q, DT)
    assert r.velocity_mm_s == (0.0, 0.0)
    # at rest the accelerometer reads +g along "up", which tilts backwards in a nose-down body
    assert r.accel_m_s2 == pytest.approx((-spec.GRAVITY_M_S2 * math.sin(r.pitch_rad), 0.0,
                                          spec.GRAVITY_M_S2 * math.cos(r.pitch_rad)), abs=1e-6)


def test_trot_walks_forward_near_the_no_slip_speed():
    t = Trot()
    b = BodyModel()
    cycles = 6
    x, y, th = _integrate(b, cycle_table(t), cycles * len(cycle_table(t)))
    speed = x / (cycles * t.period_s)
    assert 0.8 * t.no_slip_speed_mm_s() < speed < 1.1 * t.no_slip_speed_mm_s()
    assert abs(y) < 0.1 * x and abs(th) < 0.1
    assert b.falls == 0


def test_longer_locus_walks_faster_and_ground_fraction_below_half_still_walks():
    slow = _integrate(BodyModel(), cycle_table(Trot(locus_length_mm=30.0)), 320)[0]
    fast = _integrate(BodyModel(), cycle_table(Trot(locus_length_mm=60.0)), 320)[0]
    assert fast > 1.5 * slow > 0
    b = BodyModel()
    x = _integrate(b, cycle_table(Trot(ground_fraction=0.43)), 320)[0]
    assert x > 0 and b.falls == 0


def test_skewed_loci_turn_the_body():
    _, _, th = _integrate(BodyModel(), cycle_table(Trot(locus_length_mm=0.0, turn_mm=40.0)), 250)
    assert th > 0.5  # turns left (counter-clockwise)
    _, _, th = _integrate(BodyModel(), cycle_table(Trot(locus_length_mm=0.0, turn_mm=-40.0)), 250)
    assert th < -0.5


def test_swinging_feet_are_off_the_ground_and_the_stance_pair_bears_weight():
    table = cycle_table(Trot(ground_fraction=0.5, front_lift_mm=20, rear_lift_mm=20))
    b = BodyModel()
    seen = set()
    for k in range(160):
        seen.add(b.step(table[k % len(table)], DT).contacts)
    assert (True, False, False, True) in seen and (False, True, True, False) in seen


def _hind_legs_forward():
    """A posture whose feet all stand behind... the centre of mass ends up ahead of them."""
    q = stand_angles()
    # swing the front legs far back under the belly: all four feet behind the mass centre
    for leg in (0, 1):
        q[3 * leg] = -0.9
        q[3 * leg + 2] = 0.2
    return q


def test_a_bad_posture_falls_lies_down_and_gets_up():
    p = BodyParams()
    b = BodyModel(p)
    q = _hind_legs_forward()
    feet = kinematics.foot_positions_mm(q)
    assert feet[:, 0].max() < 0  # every foot behind the body centre
    fell_at = None
    for k in range(round((p.fall_after_s + p.get_up_after_s + 1.0) / DT)):
        r = b.step(q, DT)
        if r.fallen and fell_at is None:
            fell_at = k * DT
            assert r.contacts == (False, False, False, False)
            assert abs(r.accel_m_s2[1]) == pytest.approx(spec.GRAVITY_M_S2)
    assert fell_at is not None and fell_at == pytest.approx(p.fall_after_s, abs=0.05)
    assert b.falls >= 1
    # after the scripted get-up a good posture stands again
    for _ in range(round(p.get_up_after_s / DT) + 5):
        r = b.step(stand_angles(), DT)
    assert not r.fallen and r.contacts == (True, True, True, True)


def test_good_posture_never_falls():
    b = BodyModel()
    for _ in range(500):
        b.step(stand_angles(), DT)
    assert b.falls == 0


def test_legs_pulled_up_fast_leave_the_body_airborne_then_it_lands():
    b = BodyModel()
    tall = stand_angles(Trot(front_height_mm=135.0, rear_height_mm=140.0))
    low = stand_angles(Trot(front_height_mm=110.0, rear_height_mm=115.0))
    for _ in range(10):
        b.step(tall, DT)
    r = b.step(low, DT)  # 25 mm in one 8 ms step: faster than gravity (0.3 mm)
    assert r.airborne and r.accel_m_s2[2] == pytest.approx(0.0, abs=1e-6)
    for _ in range(20):
        r = b.step(low, DT)
    assert not r.airborne and r.height_mm < 120.0 + spec.FOOT_DIAMETER_MM / 2  # landed on the low stance


@pytest.mark.parametrize("kw", [{"mu": 0.0}, {"fall_after_s": -1.0}, {"single_foot_traction": 2.0}])
def test_bad_body_params_are_refused(kw):
    with pytest.raises(ConfigError, match=list(kw)[0]):
        BodyParams(**kw)


def test_bad_dt_and_angles_are_refused():
    with pytest.raises(ValueError, match="dt_s"):
        BodyModel().step(np.zeros(12), 0.0)
    with pytest.raises(ValueError):
        BodyModel().step(np.full(12, np.nan), DT)


def test_head_pose_follows_the_neck_geometry():
    o, (x, _, z) = head_pose(0.0, 0.0, 0.0)
    assert o == pytest.approx((67.5, 0.0, 99.5))
    o, (x, _, _) = head_pose(math.radians(-75.0), 0.0, 0.0)
    assert o[0] > 67.5 + 70.0 and o[2] < 19.5 + 30.0  # neck forward, nearly horizontal
    assert x[2] < -0.9  # the camera looks almost straight down
    _, (x, _, _) = head_pose(0.0, math.radians(30.0), 0.0)
    assert x[1] == pytest.approx(math.sin(math.radians(30.0)))  # pan turns left
    cam = head_point(head_pose(0.0, 0.0, 0.0), (81.06, 0.0, 14.6))
    assert cam == pytest.approx((148.56, 0.0, 114.1))


def test_joint_loads_are_the_weight_share_times_the_signed_lever_arm():
    """tau = J^T F: the load on each leg joint is the foot's weight share times d(foot z)/dq."""
    body = BodyModel()
    q = stand_angles(Trot())
    s = body.step(q, 0.008)
    assert all(s.contacts)
    share_n = spec.BODY_MASS_KG * spec.GRAVITY_M_S2 / 4
    for j in range(12):
        dq = np.zeros(12)
        dq[j] = 1e-6
        dz = (kinematics.foot_positions_mm(q + dq) - kinematics.foot_positions_mm(q - dq))[j // 3] / 2e-6
        up = body.basis[0]
        assert body.joint_load_nm[j] == pytest.approx(share_n * 1e-3 * float(np.dot(dz, up)), abs=1e-6)
    body.step(q, 0.008)
    lifted = q.copy()
    lifted[2] += 0.6  # bend the left front knee: that foot leaves the ground and carries nothing
    s = body.step(lifted, 0.008)
    assert not s.contacts[0] and body.joint_load_nm[:3] == [0.0, 0.0, 0.0]


def test_the_carpet_friction_changes_the_walk():
    # grip sets how much stance-foot disagreement the pads absorb -- a landing foot still moving
    # forward brakes the body more on grippier carpet, so the sign depends on the gait
    def speed(mu):
        body = BodyModel()
        table = cycle_table(Trot())
        v = []
        for k in range(400):
            s = body.step(table[k % len(table)], 0.008, mu=mu)
            if k >= 100:
                v.append(s.velocity_mm_s[0])
        return float(np.mean(v))
    v = [speed(mu) for mu in (0.5, 0.7, 0.9)]
    assert min(abs(a - b) for a, b in zip(v, v[1:])) > 1.0, v
    assert speed(0.7) == v[1]
