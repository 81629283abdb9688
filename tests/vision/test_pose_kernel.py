"""The camera pose (one kernel, ``vision/pose_kernel.py``, compiled or not): feet in a line take
numpy's least-squares plane, bad input is refused by name, and perception warms the kernel.  The
poses' bits are pinned in ``tests/test_scalar_models.py``."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import kinematics, spec
from vision.geometry import CameraPose, body_basis_from_feet

STANCE = np.array([[80.0, 62.5, -110.0], [80.0, -62.5, -110.0], [-75.0, 62.5, -120.0], [-75.0, -62.5, -120.0]])


def test_feet_in_a_line_take_the_minimum_norm_least_squares_plane():
    line = np.array([[0.0, 0.0, -100.0], [50.0, 0.0, -100.0], [100.0, 0.0, -100.0], [150.0, 0.0, -100.0]])
    pose = CameraPose.from_joints(np.zeros(15), (line, (0, 1)))
    assert np.isfinite(pose.rotation).all() and np.isfinite(pose.position_mm).all()
    _, a, b = kinematics.ground_plane(line)
    up, _, _, height = body_basis_from_feet(line, (0, 1))
    np.testing.assert_allclose(up, kinematics.up_vector_in_body(a, b), atol=1e-12)
    assert height == pytest.approx(100.0 + spec.FOOT_DIAMETER_MM / 2)  # pad centres 100 mm down, pads touching


def test_the_ground_points_set_the_height_over_the_feet_down():
    # the height is over the feet touching the carpet, or over the lowest foot with none given
    feet = STANCE.copy()
    feet[3, 2] += 20.0  # a foot lifted
    up, _, _, lowest = body_basis_from_feet(feet)
    _, _, _, lifted = body_basis_from_feet(feet, (3,))
    assert lowest > lifted > 0.0
    assert lowest == pytest.approx(float(np.max(-(feet @ up))) + spec.FOOT_DIAMETER_MM / 2)
    assert lifted == pytest.approx(float(-(feet[3] @ up)) + spec.FOOT_DIAMETER_MM / 2)


def test_bad_input_is_refused_by_name():
    q = np.zeros(15)
    q[13] = np.nan
    with pytest.raises(ValueError, match="finite joint angles"):
        CameraPose.from_joints(q)
    with pytest.raises(ValueError, match="finite joint angles"):
        CameraPose.from_joints(np.zeros(14))
    with pytest.raises(ValueError, match="four ground points"):
        CameraPose.from_joints(np.zeros(15), (STANCE[:3], (0,)))
    with pytest.raises(ValueError, match="feet down"):
        CameraPose.from_joints(np.zeros(15), (STANCE, (0, 4)))


def test_perception_warms_the_kernel_as_it_starts():
    from runtime.perception import Perception  # noqa: F401 -- its construction warms the kernel
    from vision import pose_kernel

    r = pose_kernel.warm()
    assert set(r) == {"first_call_s", "cached"}
