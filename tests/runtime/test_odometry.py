"""The leg odometry (``runtime.odometry_kernel``, compiled or not) refuses bad input before its
kernel reads it, and compiles every signature the runtime calls once.  Its bits are pinned in
``tests/test_scalar_models.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime import odometry_kernel
from runtime.localisation import LegOdometry
from vision.geometry import GroundFeet


def test_a_non_finite_angle_is_refused():
    q = np.zeros(15)
    q[4] = math.nan
    with pytest.raises(ValueError, match="12 finite leg angles"):
        LegOdometry().forward_kinematics(q)
    with pytest.raises(ValueError, match="12 finite leg angles"):
        LegOdometry().step(q, (True,) * 4)


@pytest.mark.parametrize("joints", [np.zeros(11), np.zeros((3, 5)), [0.1] * 8])
def test_too_few_angles_are_refused_before_the_kernel_reads_them(joints):
    with pytest.raises(ValueError, match="expected 12 finite leg angles"):
        LegOdometry().forward_kinematics(joints)
    with pytest.raises(ValueError, match="expected 12 finite leg angles"):
        LegOdometry().sample(joints, (True,) * 4, GroundFeet())


def test_feet_of_the_wrong_shape_are_refused():
    with pytest.raises(ValueError, match=r"expected the four feet \(4, 3\)"):
        LegOdometry().step(np.zeros(15), (True,) * 4, [[0.0, 0.0, -90.0]] * 3)


def test_standing_still_on_four_feet_is_no_motion_and_lifting_all_coasts():
    odo, q = LegOdometry(), np.linspace(-0.3, 0.3, 15)
    assert odo.step(q, (True,) * 4) == (0.0, 0.0, 0.0)  # the first sample only sets the state
    assert odo.step(q, (True,) * 4) == (0.0, 0.0, 0.0)
    assert odo.coasted == 0
    odo.step(q, (False,) * 4)
    assert odo.coasted == 1


def test_warming_compiles_every_signature_the_runtime_calls():
    odometry_kernel.warm()
    kernels = (odometry_kernel.feet, odometry_kernel.step, odometry_kernel.sample)
    if not all(hasattr(k, "signatures") for k in kernels):
        pytest.skip("ERS7_COMPILED=0: the kernels are plain Python, nothing compiles")
    before = {k: len(k.signatures) for k in kernels}
    odo, g = LegOdometry(), GroundFeet()
    q = np.linspace(-0.5, 0.5, 15)
    odo.step(q, (True, False, True, False))
    odo.step(q, [1, 0, 1, 1], odo.forward_kinematics(q))  # paws of any truthy type
    odo.sample(q, np.array([True, False, True, True]), g)
    odo.sample(list(q), (1, 1, 0, 0), g)
    assert {k: len(k.signatures) for k in kernels} == before


def test_a_refused_sample_changes_neither_the_ground_nor_the_odometry():
    odo, g = LegOdometry(), GroundFeet()
    q = np.zeros(15)
    q[0] = math.nan
    with pytest.raises(ValueError):
        odo.sample(q, (True, True, True, True), g)
    points, held = g.state_for_update()
    assert not held and not points.any()  # the first sample's: left unset
    good = np.linspace(-0.2, 0.2, 15)
    ground, _ = odo.sample(good, (True, False, True, False), g)
    with pytest.raises(ValueError):
        odo.sample(q, (True, True, True, True), g)
    again, step = odo.sample(good, (True, False, True, False), g)
    assert np.array_equal(ground[0], again[0]) and step == (0.0, 0.0, 0.0)


def test_one_sample_call_is_the_ground_update_and_the_step():
    rng = np.random.default_rng(21)
    for walk in range(10):
        one, two = LegOdometry(), LegOdometry()
        g_one, g_two = GroundFeet(), GroundFeet()
        base = rng.uniform(-1.2, 1.2, 15)
        for _ in range(30):
            q = base + rng.normal(0.0, 0.05, 15)
            paws = tuple(bool(p) for p in rng.random(4) < 0.6)
            feet = two.forward_kinematics(q)
            want = (g_two.update(q, paws, feet), two.step(q, paws, feet))
            got = one.sample(q, paws, g_one)
            assert got[0][1] == want[0][1] and np.array_equal(got[0][0], want[0][0]) and got[1] == want[1]
        assert one.coasted == two.coasted
