"""A process that runs robots keeps OpenCV to one thread, and the camera's frames do not depend on it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from tests.conftest import ROOT

RENDER = """
import sys
import numpy as np
import cv2
if sys.argv[1] == "one":
    from lab.process import one_core_per_robot
    one_core_per_robot()
    assert cv2.getNumThreads() == 1, cv2.getNumThreads()
from fieldsim.camera import CameraRenderer
from fieldsim.camera_pose import camera_pose_of_world
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank
with FieldWorld() as w:
    w.place_robot(-900.0, 300.0, 0.4)
    w.place_ball(-500.0, 350.0)
    s = ServoBank(np.random.default_rng(0))
    r = CameraRenderer(w.field.geometry)
    X, Y = w.robot.position
    f = r.render(camera_pose_of_world(w, s.measured_rad()), (X, Y, w.robot.angle), w.ball.position_mm,
                 np.random.default_rng(1))
    sys.stdout.buffer.write(f.yuv.tobytes())
"""


def _render(mode: str) -> np.ndarray:
    out = subprocess.run([sys.executable, "-c", RENDER, mode], capture_output=True, cwd=ROOT, check=True)
    return np.frombuffer(out.stdout, np.uint8)


def test_one_thread_for_opencv_renders_the_same_frame():
    one, many = _render("one"), _render("many")
    assert one.size == 208 * 160 * 3 and np.array_equal(one, many)
