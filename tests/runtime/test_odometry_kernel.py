"""The compiled leg odometry (``runtime.odometry_kernel``) is the interpreted step, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7 import compiled, kinematics

if not compiled.ENABLED:  # ERS7_COMPILED=0: numba is not to be imported
    pytest.skip("the compiled kernels are off (ERS7_COMPILED=0)", allow_module_level=True)

from runtime import odometry_kernel  # noqa: E402
from runtime.localisation import LegOdometry  # noqa: E402


def _pair():
    a, b = LegOdometry(), LegOdometry()
    a.compiled, b.compiled = False, True
    return a, b


def test_random_walks_of_the_legs_give_the_same_motion_to_the_last_bit():
    rng = np.random.default_rng(7)
    steps = coasting = 0
    for _ in range(150):
        interp, comp = _pair()
        base = rng.uniform(-1.5, 1.5, 15)
        down = rng.uniform(0.2, 0.9)  # how often a paw is down: some walks coast, some stand
        for i in range(40):
            q = base + rng.normal(0.0, 0.05, 15)
            paws = tuple(bool(p) for p in rng.random(4) < down)
            fa, fb = interp.forward_kinematics(q), comp.forward_kinematics(q)
            assert np.array_equal(np.array(fa), fb)
            # with and without the caller's forward kinematics
            ra = interp.step(q, paws, fa if i % 2 else None)
            rb = comp.step(q, paws, fb if i % 2 else None)
            assert ra == rb, (i, paws, ra, rb)
            steps += 1
            if i == 20:
                interp.reset()
                comp.reset()
        assert interp.coasted == comp.coasted
        coasting += interp.coasted
    assert steps == 6000 and coasting > 50  # the coasting branch was taken


@pytest.mark.parametrize("feet", [
    [[60.0, 60.0, -100.0], [60.0, -60.0, -100.0], [-60.0, 60.0, -100.0], [-60.0, -60.0, -100.0]],  # flat
    [[0.0, 0.0, -90.0], [10.0, 0.0, -95.0], [20.0, 0.0, -100.0], [30.0, 0.0, -105.0]],  # in a line
    [[50.0, 50.0, -90.0]] * 4,  # one point: no plane
], ids=["flat", "collinear", "coincident"])
def test_degenerate_ground_planes_fall_back_alike(feet):
    interp, comp = _pair()
    q = np.zeros(15)
    moved = [[x + 3.0, y - 1.0, z] for x, y, z in feet]
    for f, paws in ((feet, (True, True, False, True)), (moved, (True, True, True, True)),
                    (feet, (False, True, True, False))):
        assert interp.step(q, paws, f) == comp.step(q, paws, np.array(f))


def test_a_non_finite_angle_is_refused_on_both_paths():
    for odo in _pair():
        q = np.zeros(15)
        q[4] = math.nan
        with pytest.raises(ValueError, match="12 finite leg angles"):
            odo.forward_kinematics(q)
    assert kinematics.foot_positions_list(np.zeros(12))  # the interpreted form, for a good pose


@pytest.mark.parametrize("joints", [np.zeros(11), np.zeros((3, 5)), [0.1] * 8])
def test_the_compiled_path_refuses_too_few_angles_before_its_kernel_reads_them(joints):
    _, comp = _pair()
    with pytest.raises(ValueError, match="expected 12 finite leg angles"):
        comp.forward_kinematics(joints)


def test_the_compiled_path_refuses_feet_of_the_wrong_shape():
    _, comp = _pair()
    with pytest.raises(ValueError, match=r"expected the four feet \(4, 3\)"):
        comp.step(np.zeros(15), (True,) * 4, [[0.0, 0.0, -90.0]] * 3)


def test_warming_compiles_every_signature_the_runtime_calls():
    odometry_kernel.warm()
    before = {f: len(f.signatures) for f in (odometry_kernel.feet, odometry_kernel.step)}
    _, comp = _pair()
    q = np.linspace(-0.5, 0.5, 15)
    comp.step(q, (True, False, True, False))
    comp.step(q, [1, 0, 1, 1], comp.forward_kinematics(q))  # paws of any truthy type
    assert {f: len(f.signatures) for f in before} == before


def _ground_bits(g):
    points, down = g
    return np.asarray(points, dtype=float).tobytes(), down


def test_one_sample_call_is_the_three_calls_it_replaces():
    # LegOdometry.sample (compiled: one kernel call) against forward_kinematics, GroundFeet.update
    # and step, interpreted, on random walks with resets of either and a refused sample between
    from vision.geometry import GroundFeet  # noqa: PLC0415

    rng = np.random.default_rng(21)
    for walk in range(60):
        interp, comp = _pair()
        g_interp, g_comp = GroundFeet(), GroundFeet()
        base = rng.uniform(-1.2, 1.2, 15)
        for i in range(40):
            q = base + rng.normal(0.0, 0.05, 15)
            paws = tuple(bool(p) for p in rng.random(4) < 0.6)
            if i == 7:  # a non-finite angle: refused, and neither the ground nor the odometry moves
                bad = q.copy()
                bad[rng.integers(0, 12)] = math.inf
                for odo, g in ((interp, g_interp), (comp, g_comp)):
                    with pytest.raises(ValueError, match="12 finite leg angles"):
                        odo.sample(bad, paws, g)
            feet = interp.forward_kinematics(q)
            want = (g_interp.update(q, paws, feet), interp.step(q, paws, feet))
            got = comp.sample(q, paws, g_comp)
            assert _ground_bits(got[0]) == _ground_bits(want[0]) and got[1] == want[1], (walk, i)
            if i == 20:
                (interp.reset(), comp.reset()) if walk % 2 else (g_interp.reset(), g_comp.reset())
        assert interp.coasted == comp.coasted


def test_a_refused_first_sample_leaves_the_ground_unset():
    from vision.geometry import GroundFeet  # noqa: PLC0415

    _, comp = _pair()
    g = GroundFeet()
    q = np.zeros(15)
    q[0] = math.nan
    with pytest.raises(ValueError):
        comp.sample(q, (True, True, True, True), g)
    points, held = g.state_for_update()
    assert not held and not points.any()
