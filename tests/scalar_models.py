"""Workloads of the scalar models that keep their kernel alone (leg odometry, ball filter, gait
engine, vision pose), each reduced to a digest of every bit it produced.

``tests/test_scalar_models.py`` pins the digests and runs the workloads again in a subprocess with
the other ``ERS7_COMPILED`` setting, as STUMPY runs its suite with ``NUMBA_DISABLE_JIT``: the
kernels' Python, compiled or not, must give the same bits.  ``python -m tests.scalar_models``
prints the digests as JSON.  Only the models' public API is used, so the same workloads ran on
the code before the interpreted twins were deleted and gave these digests there too.
"""

from __future__ import annotations

import hashlib
import json
import math
import struct

import numpy as np


def _floats(h, *values) -> None:
    h.update(struct.pack(f"<{len(values)}d", *values))


def odometry() -> str:
    """Random walks of the legs through ``LegOdometry.sample`` and ``step`` (with and without the
    caller's forward kinematics), coasting, resets of either state, refused samples, and ground
    planes that are flat, in a line or a point."""
    from runtime.localisation import LegOdometry  # noqa: PLC0415
    from vision.geometry import GroundFeet  # noqa: PLC0415

    rng, h = np.random.default_rng(21), hashlib.sha256()
    for walk in range(24):
        odo, alone, g = LegOdometry(), LegOdometry(), GroundFeet()
        base = rng.uniform(-1.2, 1.2, 15)
        down = rng.uniform(0.2, 0.9)  # how often a paw is down: some walks coast, some stand
        for i in range(30):
            q = base + rng.normal(0.0, 0.05, 15)
            paws = tuple(bool(p) for p in rng.random(4) < down)
            if i == 7:  # a non-finite angle: refused, and neither the ground nor the odometry moves
                bad = q.copy()
                bad[rng.integers(0, 12)] = math.inf
                try:
                    odo.sample(bad, paws, g)
                except ValueError:
                    h.update(b"refused")
            (points, feet_down), step = odo.sample(q, paws, g)
            h.update(np.asarray(points, dtype=float).tobytes() + bytes(feet_down))
            _floats(h, *step)
            feet = alone.forward_kinematics(q) if i % 2 else None
            _floats(h, *alone.step(q, paws, feet))
            if i == 20:
                (odo.reset(), alone.reset()) if walk % 2 else g.reset()
        h.update(struct.pack("<2q", odo.coasted, alone.coasted))
    flat = [[60.0, 60.0, -100.0], [60.0, -60.0, -100.0], [-60.0, 60.0, -100.0], [-60.0, -60.0, -100.0]]
    line = [[0.0, 0.0, -90.0], [10.0, 0.0, -95.0], [20.0, 0.0, -100.0], [30.0, 0.0, -105.0]]
    for feet in (flat, line, [[50.0, 50.0, -90.0]] * 4):
        odo = LegOdometry()
        moved = [[x + 3.0, y - 1.0, z] for x, y, z in feet]
        for f, paws in ((feet, (True, True, False, True)), (moved, (True, True, True, True)),
                        (feet, (False, True, True, False))):
            _floats(h, *odo.step(np.zeros(15), paws, f))
    return h.hexdigest()


def ball_filter() -> str:
    """Random trajectories with late steps (older than the estimate), long blind spells (a restart
    at the next sighting), steps of every size and sign, and moves before any sighting."""
    from runtime.world_model import BallFilter  # noqa: PLC0415

    rng, h = np.random.default_rng(8), hashlib.sha256()
    for _ in range(12):
        f, t = BallFilter(), 0.0
        for _ in range(200):
            op = rng.integers(0, 10)
            if op < 6:
                t_step = t - 0.008 if op == 0 else t + (0.008 if op < 4 else float(rng.uniform(0, 3)))
                t = max(t, t_step)
                args = (t_step, float(rng.normal(0, 3)), float(rng.normal(0, 1)), float(rng.normal(0, 0.05)))
                f.move(*((t_step, -0.0, 0.0, -0.0) if op == 5 else args))
            elif op < 9:
                f.update(t, float(rng.uniform(-3000, 3000)), float(rng.uniform(-3000, 3000)))
            else:
                t += 0.032
                f.predict(t)
            s = f.state
            h.update(np.concatenate([f.x, f.P.ravel()]).tobytes() + repr((s.valid, f.updates)).encode())
            _floats(h, s.x_mm, s.y_mm, s.vx_mm_s, s.vy_mm_s)
    return h.hexdigest()


def gait_engine() -> str:
    """The engine's joint targets, status and odometry over walks, turns, stands, kicks and a
    capture, head moving."""
    from runtime.motion import (Capture, GaitParams, HeadPosture, Kick, MotionEngine, Stand,  # noqa: PLC0415
                                TurnInPlace, Walk)

    h = hashlib.sha256()
    for requests in ([Walk(speed_fraction=1.0, turn_deg=20.0)], [TurnInPlace(rate_rad_s=-0.8)], [Stand()],
                     [Walk(speed_fraction=0.7, turn_deg=-10.0), Kick("left"), Kick("right"), Capture(),
                      Walk(speed_fraction=1.0, turn_deg=0.0)]):
        e = MotionEngine(GaitParams.kohl_stone_initial())
        e.request(HeadPosture(tilt1_rad=-0.4, pan_rad=0.3))
        for k in range(150 * len(requests)):
            if k % 150 == 0:
                e.request(requests[k // 150])
            h.update(e.step(k * 0.008).tobytes())
            s = e.status
            h.update(repr((s.leg_mode, s.head_mode, s.ik_clamped_legs, s.ik_clamped_total)).encode())
            _floats(h, s.cycle_phase, *e.odometry)
    return h.hexdigest()


def vision_pose() -> str:
    """``CameraPose.from_joints`` from the legs alone and from ground points with any set of feet
    down over random joint angles, from a walk's ground estimate, and from feet in a line."""
    from vision.geometry import CameraPose, GroundFeet  # noqa: PLC0415

    stance = np.array([[80.0, 62.5, -110.0], [80.0, -62.5, -110.0], [-75.0, 62.5, -120.0], [-75.0, -62.5, -120.0]])
    rng, h, g = np.random.default_rng(41), hashlib.sha256(), GroundFeet()
    for i in range(600):
        q = rng.uniform(-1.6, 1.6, 15)
        ground = None
        if i % 3 == 1:
            down = tuple(int(j) for j in np.flatnonzero(rng.random(4) < 0.5))
            ground = (stance + rng.normal(0.0, 40.0, (4, 3)), down)
        elif i % 3 == 2:
            ground = g.update(q, rng.random(4) < 0.6)
        pose = CameraPose.from_joints(q, ground)
        h.update(pose.position_mm.tobytes() + pose.rotation.tobytes())
    line = np.array([[0.0, 0.0, -100.0], [50.0, 0.0, -100.0], [100.0, 0.0, -100.0], [150.0, 0.0, -100.0]])
    pose = CameraPose.from_joints(np.zeros(15), (line, (0, 1)))
    h.update(pose.position_mm.tobytes() + pose.rotation.tobytes())
    return h.hexdigest()


WORKLOADS = {"odometry": odometry, "ball_filter": ball_filter, "gait_engine": gait_engine,
             "vision_pose": vision_pose}


def digests() -> dict[str, str]:
    return {name: run() for name, run in WORKLOADS.items()}


if __name__ == "__main__":
    print(json.dumps(digests(), sort_keys=True))
