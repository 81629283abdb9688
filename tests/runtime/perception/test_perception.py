"""The runtime's perception loop: camera node, frame ring and perception on a walking robot; its
ball percept tracks the true ball, and two seeded walks agree exactly."""

from __future__ import annotations

import math

import numpy as np

from ers7 import spec
from ers7.contract.frame_ring import FrameRing
from fieldsim.camera import CameraRenderer
from fieldsim.camera_node import CameraNode
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank
from runtime.motion import MotionEngine, Stand, Walk
from runtime.motion.gait import GaitParams
from runtime.perception import Perception
from tests.fieldsim.helpers import settle


def run_walk(seed, ticks=500):
    """Walk toward a ball 1.5 m ahead: body, camera node, ring and runtime perception."""
    rng = np.random.default_rng(seed)
    out = []
    with FieldWorld() as w, FrameRing.create(n_slots=4) as ring:
        w.place_robot(-1500.0, 0.0, 0.0)
        w.place_ball(0.0, 60.0)
        servos = ServoBank(rng)
        engine = MotionEngine(GaitParams.kohl_stone_initial())
        engine.request(Stand())
        settle(w, servos, engine, (-0.05, 0.0, 0.0))
        engine.request(Walk(speed_fraction=1.0))
        cam = CameraNode(ring, CameraRenderer(w.field.geometry), rng)
        per = Perception(ring)
        for k in range(ticks):
            t_s = 40 * spec.TICK_S + k * spec.TICK_S
            q = servos.measured_rad()
            for values in cam.on_tick(k, int(round(t_s * 1e6)), w, q):
                per.on_frame_ready(values)
            p = per.update(t_s, q)
            if p is not None:
                gt = w.ground_truth()
                r, b = gt["robot"], gt["ball"]
                dx, dy = b["x_mm"] - r["x_mm"], b["y_mm"] - r["y_mm"]
                c, s = math.cos(r["heading_rad"]), math.sin(r["heading_rad"])
                st = per.world.ball.state
                out.append((c * dx + s * dy, -s * dx + c * dy, st.x_mm, st.y_mm, p.ball is not None))
            servos.command(engine.step(t_s))
            for _ in range(w.field.steps_per_tick):
                servos.step(w.physics_dt_s)
                w.step(w.physics_dt_s, servos)
        return out, cam.frames, per.stats, ring.stats


def test_runtime_ball_percept_tracks_the_true_ball_while_walking_toward_it():
    out, frames, stats, ring_stats = run_walk(7)
    # ticks span 0.320 .. 4.312 s: the first tick's frame, then frames 10..129 of the 30 Hz clock
    assert frames == 121
    assert stats.processed == frames and ring_stats.dropped_total == 0
    a = np.array(out)
    true_d = np.hypot(a[:, 0], a[:, 1])
    est_d = np.hypot(a[:, 2], a[:, 3])
    assert true_d[-1] < true_d[0] - 300  # it really walked toward the ball
    seen = a[:, 4] > 0
    assert seen.mean() > 0.9
    rel = np.abs(est_d - true_d)[seen] / true_d[seen]
    assert np.median(rel) < 0.10 and np.percentile(rel, 90) < 0.25
    brg = np.degrees(np.abs(np.arctan2(a[:, 3], a[:, 2]) - np.arctan2(a[:, 1], a[:, 0])))[seen]
    assert np.median(brg) < 3.0


def test_walk_with_perception_is_deterministic():
    a, *_ = run_walk(11, ticks=150)
    b, *_ = run_walk(11, ticks=150)
    assert a == b and len(a) > 30
