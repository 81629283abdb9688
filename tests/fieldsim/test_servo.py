"""The servo model: limits with fault bits, speed caps, lag, blocking, seeded noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import spec
from fieldsim.servo import ServoBank, ServoParams


def bank(**kw):
    return ServoBank(np.random.default_rng(0), ServoParams(**kw))


def test_out_of_limit_command_is_clamped_and_raises_only_that_fault_bit():
    b = bank()
    cmd = np.zeros(spec.JOINT_COUNT)
    j = spec.joint_index("neck_pan")
    cmd[j] = math.radians(120)  # limit is 88 degrees
    b.command(cmd)
    assert b.setpoint_rad[j] == pytest.approx(math.radians(88))
    assert b.fault[j] and b.fault.sum() == 1
    assert ServoBank.bits(b.fault) == 1 << j
    b.command(np.zeros(spec.JOINT_COUNT))
    assert not b.fault.any()
    assert b.clamped_commands == 1


def test_no_joint_moves_faster_than_its_maximum_speed():
    b = bank(noise_rad=0.0)
    far = [hi if abs(hi) > abs(lo) else lo for lo, hi in zip(spec.JOINT_MIN_RAD, spec.JOINT_MAX_RAD)]
    b.command(np.array(far))
    before = b.angle_rad.copy()
    b.step(spec.TICK_S)
    moved = np.abs(b.angle_rad - before)
    assert np.all(moved <= np.array(spec.JOINT_MAX_SPEED_RAD_S) * spec.TICK_S + 1e-12)
    assert b.saturated.all()  # every joint was asked to move further than its cap


def test_first_order_lag_reaches_63_percent_after_one_time_constant():
    b = bank(lag_s=0.024, noise_rad=0.0)
    j = spec.joint_index("lf_knee")
    cmd = np.zeros(spec.JOINT_COUNT)
    cmd[j] = 0.01  # small step: no speed cap
    b.command(cmd)
    for _ in range(3):  # 24 ms
        b.step(spec.TICK_S)
    assert b.angle_rad[j] == pytest.approx(0.01 * (1 - math.exp(-1)), rel=1e-9)


def test_a_blocked_joint_stops_at_the_block_and_reports_saturation():
    b = bank(noise_rad=0.0)
    j = spec.joint_index("neck_tilt1")
    cmd = np.zeros(spec.JOINT_COUNT)
    cmd[j] = math.radians(-60)
    b.block(j, lo_rad=math.radians(-20))
    b.command(cmd)
    for _ in range(100):
        b.step(spec.TICK_S)
    assert b.angle_rad[j] == pytest.approx(math.radians(-20))
    assert b.saturated[j]
    b.unblock(j)
    for _ in range(100):
        b.step(spec.TICK_S)
    assert b.angle_rad[j] == pytest.approx(math.radians(-60), abs=1e-6)


def test_sensor_noise_is_seeded_and_small():
    a, c = ServoBank(np.random.default_rng(5)), ServoBank(np.random.default_rng(5))
    assert np.array_equal(a.measured_rad(), c.measured_rad())
    m = np.array([ServoBank(np.random.default_rng(s)).measured_rad() for s in range(200)])
    assert 0.0002 < m.std() < 0.0004


def test_bad_parameters_are_refused_with_the_value():
    with pytest.raises(ValueError, match="-1"):
        ServoParams(lag_s=-1)
    with pytest.raises(ValueError, match="shape"):
        bank().command(np.zeros(3))


def test_loads_never_set_leave_the_no_load_speed_caps():
    b = bank(lag_s=1e-6)
    b.command(np.full(spec.JOINT_COUNT, 0.5))
    b.step(0.008)
    cap = np.array(spec.JOINT_MAX_SPEED_RAD_S) * 0.008
    np.testing.assert_allclose(b.angle_rad[:12], np.minimum(0.5, cap)[:12])


def test_a_joint_moving_against_its_load_slows_along_the_torque_speed_line():
    p = ServoParams(lag_s=1e-6)
    b = ServoBank(np.random.default_rng(0), p)
    tau = -0.3 * p.stall_torque_nm  # the load pushes the joint down; moving up the motor works
    b.set_load([tau] + [0.0] * 11, supply_mv=p.reference_mv)
    b.command(np.full(spec.JOINT_COUNT, 0.5))
    b.step(0.008)
    w0 = spec.JOINT_MAX_SPEED_RAD_S[0]
    assert b.velocity_rad_s[0] == pytest.approx(0.7 * w0)
    assert b.saturated[0]
    assert b.speed_down_rad_s[0] == pytest.approx(w0)   # moving with the load: not slowed
    assert b.velocity_rad_s[3] == pytest.approx(w0)     # an unloaded joint: not slowed


def test_a_flat_battery_slows_loaded_joints_and_a_stall_stops_them():
    p = ServoParams(lag_s=1e-6)
    b = ServoBank(np.random.default_rng(0), p)
    w0 = spec.JOINT_MAX_SPEED_RAD_S[0]
    b.set_load([-0.3 * p.stall_torque_nm], supply_mv=0.9 * p.reference_mv)
    assert b.speed_up_rad_s[0] == pytest.approx(0.6 * w0)
    b.set_load([-2.0 * p.stall_torque_nm])   # the supply is kept from the last call
    b.command(np.full(spec.JOINT_COUNT, 0.5))
    b.step(0.008)
    assert b.angle_rad[0] == 0.0
    with pytest.raises(ValueError):
        b.set_load([0.0] * 16)
    with pytest.raises(ValueError):
        b.set_load([0.0], supply_mv=0.0)
    with pytest.raises(ValueError):
        ServoParams(stall_torque_nm=0.0)
