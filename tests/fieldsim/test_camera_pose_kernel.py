"""The compiled camera pose and image motion (fieldsim/camera_pose_kernel.py) are the interpreted
ones, bit for bit, over random robot poses, body attitudes and head angles."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled, kinematics
from fieldsim import camera_pose as cp

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")


def test_poses_and_image_motion_are_the_interpreted_ones(monkeypatch):
    rng = np.random.default_rng(71)
    prev = None
    moved = 0
    for _ in range(5000):
        up, fwd, left = kinematics.ground_axes(*rng.normal(0.0, 0.15, 2))
        # the body model's basis: tuples of numpy floats
        basis = tuple(tuple(np.float64(v) for v in axis) for axis in (up, fwd, left))
        args = ((float(rng.uniform(-2700, 2700)), float(rng.uniform(-1800, 1800))), float(rng.uniform(-4, 4)), basis,
                float(rng.uniform(40, 160)), rng.uniform(-1.6, 1.6, 3))
        monkeypatch.setattr(cp, "POSE_COMPILED", True)
        fast = cp.camera_pose_in_field(*args)
        monkeypatch.setattr(cp, "POSE_COMPILED", False)
        slow = cp.camera_pose_in_field(*args)
        assert np.array_equal(fast.position_mm, slow.position_mm) and np.array_equal(fast.rotation, slow.rotation)
        if prev is not None:
            dt = float(rng.uniform(0.002, 0.04))
            monkeypatch.setattr(cp, "POSE_COMPILED", True)
            a = cp.blur_from_poses(prev, fast, dt, 0.01)
            monkeypatch.setattr(cp, "POSE_COMPILED", False)
            b = cp.blur_from_poses(prev, fast, dt, 0.01)
            assert a == b
            moved += a != (0.0, 0.0)
        prev = fast
    assert moved > 1000  # both the moving and the behind-the-camera answers were compared
