"""The compiled camera pose (vision/pose_kernel.py) is the interpreted one, bit for bit: from the
legs alone and from ground points with any set of feet down, over random joint angles; feet in
a line fall back to the interpreted least squares; bad input is refused the same way."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import compiled
from vision.geometry import CameraPose, GroundFeet

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the compiled kernels are off (ERS7_COMPILED=0)")

STANCE = np.array([[80.0, 62.5, -110.0], [80.0, -62.5, -110.0], [-75.0, 62.5, -120.0], [-75.0, -62.5, -120.0]])


@pytest.fixture
def both_paths(monkeypatch):
    def pose(q, ground=None):
        monkeypatch.setattr(CameraPose, "compiled", True)
        fast = CameraPose.from_joints(q, ground)
        monkeypatch.setattr(CameraPose, "compiled", False)
        slow = CameraPose.from_joints(q, ground)
        return fast, slow
    return pose


def same(a, b):
    return np.array_equal(a.position_mm, b.position_mm) and np.array_equal(a.rotation, b.rotation)


def test_the_compiled_pose_is_the_interpreted_one(both_paths):
    rng = np.random.default_rng(41)
    for i in range(4000):
        q = rng.uniform(-1.6, 1.6, 15)
        ground = None
        if i % 2:
            down = tuple(int(j) for j in np.flatnonzero(rng.random(4) < 0.5))
            ground = (STANCE + rng.normal(0.0, 40.0, (4, 3)), down)
        fast, slow = both_paths(q, ground)
        assert same(fast, slow), (q.tolist(), ground)


def test_the_ground_estimate_of_a_walk_gives_the_same_pose(both_paths):
    # GroundFeet's answers (lists of feet, any paws down) as perception passes them
    rng = np.random.default_rng(42)
    g = GroundFeet()
    for _ in range(500):
        q = rng.uniform(-0.8, 0.8, 15)
        ground = g.update(q, rng.random(4) < 0.6)
        fast, slow = both_paths(q, ground)
        assert same(fast, slow)


def test_feet_in_a_line_take_the_interpreted_least_squares(both_paths):
    line = np.array([[0.0, 0.0, -100.0], [50.0, 0.0, -100.0], [100.0, 0.0, -100.0], [150.0, 0.0, -100.0]])
    fast, slow = both_paths(np.zeros(15), (line, (0, 1)))
    assert same(fast, slow)
    assert np.isfinite(fast.rotation).all()


def test_bad_input_is_refused_by_name(both_paths, monkeypatch):
    monkeypatch.setattr(CameraPose, "compiled", True)
    q = np.zeros(15)
    q[13] = np.nan
    with pytest.raises(ValueError, match="finite joint angles"):
        CameraPose.from_joints(q)
    with pytest.raises(ValueError, match="four ground points"):
        CameraPose.from_joints(np.zeros(15), (STANCE[:3], (0,)))
    with pytest.raises(ValueError, match="feet down"):
        CameraPose.from_joints(np.zeros(15), (STANCE, (0, 4)))


def test_warming_compiles_the_signatures_perception_uses():
    from runtime.perception import Perception  # noqa: F401 -- its construction warms the kernel
    from vision import pose_kernel as k
    from vision.geometry import warm_pose_kernel

    assert warm_pose_kernel() is not None
    before = list(k.camera_pose_parts.signatures)
    g = GroundFeet()
    for q in np.random.default_rng(43).uniform(-0.5, 0.5, (20, 15)):
        CameraPose.from_joints(q)
        CameraPose.from_joints(q.tolist(), g.update(q, (True, False, True, False)))
    assert list(k.camera_pose_parts.signatures) == before
