"""The kinematics (ers7/kinematics_kernel.py, which ers7/kinematics.py's plain-float functions
call) reproduce the recorded results of the plain-float functions they replaced: forward
kinematics, ground planes, ground axes, head poses and the legs' IK, reachable or not, compiled
and run uncompiled (``ERS7_COMPILED=0``) alike."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np

from ers7 import kinematics, spec

from tests.conftest import ROOT

#: SHA-256 of _results() from the plain-float functions the kernels replaced (their twins,
#: deleted in issue 27; computed at d23e980).  A change of the kinematics' arithmetic changes it:
#: say why where you update it.
PLAIN_FLOAT_DIGEST = "19e21fb58b50f49a868b061233835436c0ae9395abbc2e71473cec2bb18df004"


def _results() -> str:
    """3,000 random poses through every function, the SHA-256 of the results' reprs (values
    and types)."""
    h = hashlib.sha256()
    rng = np.random.default_rng(27)
    lo, hi = np.array(spec.JOINT_MIN_RAD[:12]), np.array(spec.JOINT_MAX_RAD[:12])
    for k in range(3000):
        feet = kinematics.foot_positions_list(rng.uniform(lo, hi))
        h.update(repr(feet).encode())
        for pts in (feet, feet[:3], [feet[0], feet[0], feet[1]]):  # four, three, and in a line
            h.update(repr(kinematics.plane_slopes(pts)).encode())
        h.update(repr(kinematics.ground_axes(*(float(v) for v in rng.normal(0, 0.2, 2)))).encode())
        h.update(repr(kinematics.head_pose(*(float(v) for v in rng.uniform(-1.6, 1.6, 3)))).encode())
        targets = np.asarray(feet).ravel() + (rng.normal(0, 40, 12) if k % 2 else 0.0)
        if k % 5 == 0:
            targets[3 * (k % 4): 3 * (k % 4) + 3] = rng.normal(0, 300, 3)  # far out, or on the axis
        out = [0.0] * 12
        n = kinematics.leg_ik_into(targets.tolist(), out)
        h.update(repr((n, out)).encode())
        h.update(repr(kinematics.leg_ik_one(k % 4, targets[:3].tolist())).encode())
    return h.hexdigest()


def test_the_kinematics_give_the_recorded_results():
    assert _results() == PLAIN_FLOAT_DIGEST


def test_the_same_kernels_uncompiled_give_the_same_results():
    code = "from tests.ers7.test_kinematics_kernel import _results; print(_results())"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env=dict(os.environ, ERS7_COMPILED="0"), timeout=300)
    assert out.stdout.strip() == PLAIN_FLOAT_DIGEST
