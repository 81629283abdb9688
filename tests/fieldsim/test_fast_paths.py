"""The simulator's and runtime's plain-float hot paths give exactly what their numpy forms give.

* ``kinematics.foot_positions_list`` against the vectorised leg forward kinematics;
* ``ServoBank.bits`` (packbits) against the weighted sum of the mask.
"""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import kinematics


def foot_positions_vectorised(q):
    q = np.asarray(q, dtype=float).reshape(4, 3)
    pads = kinematics.PAD_VECTORS_MM
    u, z = kinematics.leg_plane_foot_mm(q[:, 0], q[:, 2], pads[:, 0], pads[:, 1])
    ab = q[:, 1]
    out = np.empty((4, 3))
    out[:, 0] = kinematics.HIP_POSITIONS_MM[:, 0] + kinematics.LEG_X_SIGN * u
    out[:, 1] = kinematics.HIP_POSITIONS_MM[:, 1] + kinematics.LEG_Y_SIGN * (-z * np.sin(ab))
    out[:, 2] = z * np.cos(ab)
    return out


def test_foot_positions_list_equals_the_vectorised_form():
    rng = np.random.default_rng(7)
    for _ in range(2000):
        q = rng.uniform(-2.5, 2.5, 12)
        assert kinematics.foot_positions_list(q) == foot_positions_vectorised(q).tolist()
    assert kinematics.foot_positions_list(np.zeros(12)) == foot_positions_vectorised(np.zeros(12)).tolist()


@pytest.mark.parametrize("bad", [np.zeros(11), np.zeros((4, 3)), np.r_[np.zeros(11), np.nan]])
def test_foot_positions_list_rejects_bad_angles(bad):
    with pytest.raises(ValueError):
        kinematics.foot_positions_list(bad)


def test_servo_bits_equals_the_weighted_sum():
    from fieldsim.servo import ServoBank
    rng = np.random.default_rng(3)
    for _ in range(500):
        mask = rng.random(15) < rng.random()
        assert ServoBank.bits(mask) == int(np.dot(mask.astype(np.int64), 1 << np.arange(15)))
