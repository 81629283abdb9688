"""The camera's pose rests on where the feet last touched the carpet, not on lifted feet."""

import numpy as np
import pytest

from ers7 import kinematics, spec
from runtime.motion import GaitParams, MotionEngine, Walk
from vision.geometry import CameraPose, GroundFeet, body_basis_from_feet, body_basis_from_legs


def _trot_frames(n=120):
    e = MotionEngine(GaitParams.kohl_stone_learned())
    e.request(Walk(speed_fraction=1.0))
    return [e.step(k * spec.TICK_S) for k in range(n)]


def test_a_lifted_foot_counts_where_it_last_touched_down():
    g = GroundFeet()
    frames = _trot_frames()
    stand = frames[0]
    feet0, down0 = g.update(stand, (True, True, True, True))
    assert down0 == (0, 1, 2, 3)
    lifted = frames[60]
    fk = kinematics.foot_positions_mm(np.asarray(lifted)[:12])
    feet, down = g.update(lifted, (True, False, False, True))  # a diagonal pair up
    assert down == (0, 3)
    np.testing.assert_allclose(feet[[0, 3]], fk[[0, 3]])
    np.testing.assert_allclose(feet[[1, 2]], feet0[[1, 2]])


def test_over_a_trot_cycle_the_ground_feet_keep_the_gaits_own_pitch():
    # The engine places stance feet on the carpet of a body pitched exactly as the gait's front
    # and rear heights say; the swing pair is in the air.  Paws from the trot's phase.
    from runtime.motion.gait import LEG_PHASE, body_pitch

    g = GaitParams.kohl_stone_learned()
    e = MotionEngine(g)
    e.request(Walk(speed_fraction=1.0))
    sin_p = body_pitch(g.front_height_mm, g.rear_height_mm)[0]
    want_deg = np.degrees(np.arcsin(sin_p))
    ground, err_ground, err_all = GroundFeet(), [], []
    for k in range(400):
        q = e.step(k * spec.TICK_S)
        phase = e.status.cycle_phase
        paws = tuple(((phase + LEG_PHASE[i]) % 1.0) < g.ground_fraction for i in range(4))
        on_carpet = ground.update(q, paws)
        if k < 150:  # let the stroke and lift reach the steady trot
            continue
        for basis, out in ((body_basis_from_feet(*on_carpet), err_ground), (body_basis_from_legs(q), err_all)):
            up = basis[0]
            out.append(abs(-np.degrees(np.arcsin(up[0])) - want_deg))  # nose-down pitch tilts up backward
    assert max(err_all) > 1.0          # the lifted pair tilts the four-feet plane
    assert max(err_ground) < 0.3       # the feet where they touched down do not


def test_from_joints_without_ground_is_the_all_four_feet_estimate():
    # no ground estimate: the plane through the legs' four feet, the height over the lowest
    q = np.asarray(_trot_frames(40)[-1], dtype=float)
    a = CameraPose.from_joints(q)
    feet = kinematics.foot_positions_mm(q[:12])
    b = CameraPose.from_joints(q, (feet, ()))
    np.testing.assert_allclose(a.rotation, b.rotation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.position_mm, b.position_mm, rtol=0, atol=1e-9)
    up, _, _, h = body_basis_from_legs(q)
    assert h == pytest.approx(float(np.max(-(feet @ up))) + spec.FOOT_DIAMETER_MM / 2)  # pads touch the floor


def test_one_forward_kinematics_serves_the_ground_and_the_odometry_exactly():
    # perception computes the legs' FK once a sample and hands it to both users: the answers
    # must be the ones each computes alone, to the bit
    from runtime.localisation import LegOdometry

    frames = _trot_frames(40)
    paws = [(True, k % 2 == 0, k % 2 == 0, True) for k in range(40)]
    g_alone, g_shared = GroundFeet(), GroundFeet()
    o_alone, o_shared = LegOdometry(), LegOdometry()
    for q, p in zip(frames, paws):
        feet = LegOdometry().forward_kinematics(q)
        a, b = g_alone.update(q, p), g_shared.update(q, p, feet)
        assert a[1] == b[1] and np.array_equal(a[0], b[0])
        assert o_alone.step(q, p) == o_shared.step(q, p, feet)
