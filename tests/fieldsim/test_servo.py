"""The servo model: limits with fault bits, speed caps, lag, blocking, seeded noise."""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from ers7 import spec
from fieldsim.servo import ServoBank, ServoParams

from tests.conftest import ROOT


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


# --- the kernels (fieldsim/servo_kernel.py) against the numpy expressions they replaced ---

def _awkward(rng, n):
    """Random floats with NaNs, infinities and zeros of both signs among them."""
    x = rng.normal(0, 1.0, n)
    pick = rng.random(n)
    x[pick < 0.05] = np.nan
    x[(pick >= 0.05) & (pick < 0.10)] = np.inf * rng.choice([-1.0, 1.0], int(((pick >= 0.05) & (pick < 0.10)).sum()))
    x[(pick >= 0.10) & (pick < 0.15)] = 0.0
    x[(pick >= 0.15) & (pick < 0.20)] = -0.0
    return x


def _same(a, b):
    """Equal bit for bit, NaNs and signs of zero included."""
    return np.array_equal(np.asarray(a).view(np.int64), np.asarray(b).view(np.int64))


def test_the_kernels_clip_is_numpys_clip_nans_and_signed_zeros_included():
    from fieldsim import servo_kernel
    rng = np.random.default_rng(4)
    x, lo, hi = _awkward(rng, 20000), -np.abs(_awkward(rng, 20000)), np.abs(_awkward(rng, 20000))
    got = np.array([servo_kernel.clip(a, b, c) for a, b, c in zip(x.tolist(), lo.tolist(), hi.tolist())])
    assert _same(got, np.clip(x, lo, hi))


def test_the_kernels_command_step_and_load_are_the_numpy_expressions():
    from fieldsim import servo_kernel
    rng = np.random.default_rng(8)
    lo, hi = np.array(spec.JOINT_MIN_RAD), np.array(spec.JOINT_MAX_RAD)
    w0 = np.array(spec.JOINT_MAX_SPEED_RAD_S)
    for trial in range(300):
        sp = _awkward(rng, 15) * 2.0
        clipped, fault = np.empty(15), np.empty(15, dtype=bool)
        n = servo_kernel.command(sp, lo, hi, clipped, fault)
        want = np.clip(sp, lo, hi)
        assert _same(clipped, want) and np.array_equal(fault, want != sp) and n == int(np.count_nonzero(want != sp))

        angle, up, down = _awkward(rng, 15), np.abs(rng.normal(3, 1, 15)), np.abs(rng.normal(3, 1, 15))
        blo, bhi = np.full(15, -np.inf), np.full(15, np.inf)
        blocking = trial % 2 == 1
        if blocking:
            blo[rng.integers(0, 15)], bhi[rng.integers(0, 15)] = rng.normal(0, 0.3, 2)
        alpha, dt = 0.28346868942621073, 0.008
        new, vel, sat = np.empty(15), np.empty(15), np.empty(15, dtype=bool)
        servo_kernel.step(want, angle, up, down, blo, bhi, blocking, alpha, dt, new, vel, sat)
        with np.errstate(invalid="ignore"):  # inf - inf in the awkward angles
            w = (want - angle) * alpha
            move = np.clip(w, down * -dt, up * dt)
            ref = angle + move
            ref_b = np.clip(ref, blo, bhi) if blocking else ref
            ref_sat = (move != w) | (ref_b != ref) if blocking else move != w
            ref_vel = (ref_b - angle) / dt
        assert _same(new, ref_b) and _same(vel, ref_vel) and np.array_equal(sat, ref_sat)

        k = int(rng.integers(0, 16))
        given = rng.normal(0, 0.6, k)  # only the first k are read, as from the body's 12 leg loads
        torque = np.zeros(15)
        torque[:k] = given
        v, inv = float(rng.uniform(0.8, 1.15)), 1.0 / 0.85
        s_up, s_dn, load = np.empty(15), np.empty(15), np.full(15, np.nan)
        servo_kernel.set_load(given, k, v, inv, w0, s_up, s_dn, load)
        t = torque * inv
        f_up = np.clip(np.where(t < 0.0, v + t, v), 0.0, 1.0)
        f_dn = np.clip(np.where(t > 0.0, v - t, v), 0.0, 1.0)
        assert _same(s_up, w0 * f_up) and _same(s_dn, w0 * f_dn) and _same(load, torque)


#: SHA-256 of _bank_run()'s states from the numpy bank the kernel replaced (its twin, deleted in
#: issue 27; computed at d23e980 with ``compiled = False``).  A change of the servo arithmetic
#: changes it: say why where you update it.
NUMPY_BANK_DIGEST = "e4a8c0a17e80e8dab90968683762f1aca330c654f7d5f043cfde1241dfa494f7"


def _bank_run() -> str:
    """1,500 steps of a bank with tracking noise, awkward commands (NaN, infinities, -0.0), loads,
    supplies, blocks and readings; the SHA-256 of every state's bytes."""
    h = hashlib.sha256()
    rng = np.random.default_rng(12)
    b = ServoBank(np.random.default_rng(1), ServoParams(tracking_noise_rad=0.005, noise_rad=0.0003),
                  initial_rad=np.full(15, 0.1))
    lo, hi = np.full(15, -2.3561), np.full(15, 2.3561)
    for k in range(1500):
        sp, n = _awkward(rng, 15) * 2.0, int(rng.integers(0, 16))
        tq, mv = rng.normal(0, 0.6, n).tolist(), (None if k % 9 else float(rng.uniform(6000, 8400)))
        joint, edge = int(rng.integers(0, 15)), float(rng.normal(0, 0.3))
        if k % 4 == 0:
            b.command(sp)
        b.set_load(tq, mv)
        if k % 50 == 10:
            b.block(joint, lo_rad=edge)
        if k % 50 == 40:
            b.unblock()
        with np.errstate(invalid="ignore"):
            b.step(0.008)
        row = np.full(18, -1.0)
        b.read_state(row, lo, hi)
        for a in (b.angle_rad, b.velocity_rad_s, b.saturated, b.fault, b.speed_up_rad_s, b.speed_down_rad_s,
                  b.load_nm, row):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(repr(b.clamped_commands).encode())
    return h.hexdigest()


def test_the_bank_runs_the_numpy_banks_recorded_steps():
    assert _bank_run() == NUMPY_BANK_DIGEST


def test_the_same_kernels_uncompiled_run_the_same_steps():
    # ERS7_COMPILED=0 runs the kernels' Python source as Python: the same bits as compiled
    code = "from tests.fieldsim.test_servo import _bank_run; print(_bank_run())"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env=dict(os.environ, ERS7_COMPILED="0"), timeout=300)
    assert out.stdout.strip() == NUMPY_BANK_DIGEST


@pytest.mark.parametrize("noise_rad", [0.0, 0.0003])
def test_read_state_is_the_numpy_readings(noise_rad):
    """A frame's JointState readings (angles plus noise, clipped, and the two bit fields) equal
    the numpy expressions, bit for bit and draw for draw: awkward angles (NaN, infinities, -0.0)
    and masks, with and without sensor noise."""
    rng = np.random.default_rng(21)
    lo, hi = np.full(15, -2.3561), np.full(15, 2.3561)
    b = ServoBank(np.random.default_rng(5), ServoParams(noise_rad=noise_rad))
    ref_rng = np.random.default_rng(5)  # the bank's generator, drawn as measured_rad draws it
    weights = 1 << np.arange(15)
    for _ in range(500):
        angle = _awkward(rng, 15) * 3.0
        fault, sat = rng.random(15) < rng.random(), rng.random(15) < rng.random()
        b.angle_rad, b.fault, b.saturated = angle.copy(), fault.copy(), sat.copy()
        row = np.full(18, -1.0)
        b.read_state(row, lo, hi)
        measured = angle + ref_rng.normal(0.0, noise_rad, 15) if noise_rad else angle
        assert _same(row[1:16], np.clip(measured, lo, hi)) and row[0] == -1.0  # the tick is the caller's
        assert row[16] == int(np.dot(fault, weights)) and row[17] == int(np.dot(sat, weights))
    assert b._rng.random() == ref_rng.random()  # the same draws, in the same order


def test_read_state_without_noise_keeps_a_negative_zero():
    b = ServoBank(np.random.default_rng(5), ServoParams(noise_rad=0.0))
    b.angle_rad = np.full(15, -0.0)
    row = np.zeros(18)
    b.read_state(row, np.full(15, -1.0), np.full(15, 1.0))
    assert np.signbit(row[1:16]).all()  # -0.0 + 0.0 would have read +0.0
