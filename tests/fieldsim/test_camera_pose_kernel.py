"""The camera pose and image motion (fieldsim/camera_pose_kernel.py) reproduce the recorded
poses of the plain-float functions they replaced, over random robot poses, body attitudes and
head angles, compiled and run uncompiled (``ERS7_COMPILED=0``) alike."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np

from ers7 import kinematics
from fieldsim import camera_pose as cp

from tests.conftest import ROOT

#: SHA-256 of _poses()'s output from the plain-float camera_pose_in_field and blur_from_poses the
#: kernel replaced (their twins, deleted in issue 27; computed at d23e980 with POSE_COMPILED off).
#: A change of the pose arithmetic changes it: say why where you update it.
PLAIN_FLOAT_DIGEST = "73fd976b744872400620ad937b251bef9257b14f784ded7d061836db444ceccd"


def _poses() -> tuple[str, int]:
    """5,000 poses and the image motion between each and the last: (SHA-256 of their bits and
    types, how many moved)."""
    h = hashlib.sha256()
    rng = np.random.default_rng(71)
    prev = None
    moved = 0
    for _ in range(5000):
        up, fwd, left = kinematics.ground_axes(*(float(v) for v in rng.normal(0.0, 0.15, 2)))
        # the body model's basis: tuples of numpy floats
        basis = tuple(tuple(np.float64(v) for v in axis) for axis in (up, fwd, left))
        pose = cp.camera_pose_in_field((float(rng.uniform(-2700, 2700)), float(rng.uniform(-1800, 1800))),
                                       float(rng.uniform(-4, 4)), basis, float(rng.uniform(40, 160)),
                                       rng.uniform(-1.6, 1.6, 3))
        h.update(pose.position_mm.tobytes() + pose.rotation.tobytes())
        if prev is not None:
            blur = cp.blur_from_poses(prev, pose, float(rng.uniform(0.002, 0.04)), 0.01)
            h.update(repr(blur).encode())
            moved += blur != (0.0, 0.0)
        prev = pose
    return h.hexdigest(), moved


def test_poses_and_image_motion_are_the_recorded_ones():
    digest, moved = _poses()
    assert moved > 1000  # both the moving and the behind-the-camera answers are in the digest
    assert digest == PLAIN_FLOAT_DIGEST


def test_the_same_kernels_uncompiled_give_the_same_poses():
    code = "from tests.fieldsim.test_camera_pose_kernel import _poses; print(_poses()[0])"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env=dict(os.environ, ERS7_COMPILED="0"), timeout=300)
    assert out.stdout.strip() == PLAIN_FLOAT_DIGEST
