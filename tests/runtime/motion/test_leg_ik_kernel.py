"""The compiled leg IK (``ers7.kinematics_kernel.leg_ik_into``) is ``ers7.kinematics.leg_ik_into``,
bit for bit.  (The gait engine's foot targets and IK, ``runtime.motion.gait_kernel``, are one
source: their bits are pinned in ``tests/test_scalar_models.py``.)"""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled, kinematics, spec

if not compiled.ENABLED:  # ERS7_COMPILED=0: numba is not to be imported
    pytest.skip("the compiled kernels are off (ERS7_COMPILED=0)", allow_module_level=True)

from ers7 import kinematics_kernel  # noqa: E402

LO, HI = np.array(spec.JOINT_MIN_RAD[:12]), np.array(spec.JOINT_MAX_RAD[:12])


def _both(targets):
    ref = [0.0] * 15
    n_ref = kinematics.leg_ik_into(list(targets), ref)
    got = np.full(15, np.nan)
    n_got = kinematics_kernel.leg_ik_into(np.asarray(targets, dtype=float), got, kinematics_kernel.ik_constants(),
                                          kinematics._TWO_PI)
    return np.array(ref[:12]), n_ref, got[:12], n_got


def test_random_targets_reachable_and_not_give_the_same_angles_to_the_last_bit():
    rng = np.random.default_rng(11)
    clamped = 0
    cases = [kinematics.foot_positions_mm(rng.uniform(LO, HI)).ravel() for _ in range(3000)]  # reachable
    cases += [rng.normal(0.0, 150.0, 12) for _ in range(3000)]  # anywhere: out of reach, behind, above
    cases += [kinematics.foot_positions_mm(rng.uniform(LO, HI)).ravel() + rng.normal(0, 30, 12) for _ in range(3000)]
    cases.append(kinematics.HIP_POSITIONS_MM.ravel().copy())  # every foot at its hip: on the J1 axis
    for t in cases:
        ref, n_ref, got, n_got = _both(t)
        assert n_ref == n_got and ref.view(np.int64).tolist() == got.view(np.int64).tolist(), t
        clamped += n_ref
    assert clamped > 1000  # the clamping branches ran, not only the exact inverse
