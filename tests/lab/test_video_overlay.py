"""The field view's overlays: legend, camera axis and field of view, the believed ball beside the
true one, and trails that fade and stay bounded; drawn from read-only looks, so runs are unchanged."""

from __future__ import annotations

import math
import tracemalloc
from collections import deque

import numpy as np

from ers7 import spec
from fieldsim.field import FieldGeometry
from lab.media import video
from lab.media.observers import media_observers
from lab.sim.run import run_scenario
from lab.media.video import (BALL_BGR, BELIEF_BGR, FOV_BGR, LEGEND_W_PX, ROBOT_TRAIL_BGR, RunRecorder, legend_panel)

from tests.conftest import ROOT

W2 = spec.CAMERA_WIDTH_PX * 2  # the camera panel's width: the field view starts here


def near(img: np.ndarray, xy, bgr, radius: int = 8, tol: int = 40) -> int:
    """Pixels within ``radius`` of ``xy`` (x, y) whose colour is within ``tol`` of ``bgr``."""
    x, y = xy
    patch = img[max(0, y - radius):y + radius + 1, max(0, x - radius):x + radius + 1].astype(int)
    return int((np.abs(patch - np.array(bgr)).max(axis=2) <= tol).sum())


def truth(x_mm: float, y_mm: float, heading_rad: float, ball=(300.0, -200.0)) -> dict:
    return {"robot": {"x_mm": x_mm, "y_mm": y_mm, "heading_rad": heading_rad},
            "ball": {"x_mm": ball[0], "y_mm": ball[1]}}


def test_frame_has_legend_fov_and_believed_ball_where_they_belong():
    rec = RunRecorder(FieldGeometry.build())
    ball, believed = (300.0, -200.0), (700.0, 400.0)
    rec.on_tick(0, truth(-1000.0, 0.0, 0.0, ball), None, "supervise/acquire/approach",
                camera=(-930.0, 0.0, 0.0), believed_ball=believed)
    img, view = rec.last, rec.view
    field = img[:, W2:W2 + view.w_px]
    # the legend is its own panel, on the right, as drawn once (only its live line differs)
    legend = img[:, W2 + view.w_px:]
    assert legend.shape[1] == LEGEND_W_PX
    assert np.array_equal(legend[:-30], legend_panel()[:-30])
    assert near(legend, (17, 42 + 24 * 3), BELIEF_BGR, 6, 10) > 10  # its believed-ball symbol
    assert near(legend[-30:], (60, 18), BELIEF_BGR, 60, 60) > 5  # "belief off by … mm"
    # the believed ball: a magenta ring at its place on the field, the true ball orange at its own
    assert near(field, view.px(believed), BELIEF_BGR, tol=10) > 20
    assert near(field, view.px(ball), BALL_BGR, 3, 10) > 8
    assert near(field, view.px(ball), BELIEF_BGR, 2, 10) == 0  # drawn beside, not over, the truth
    # the field of view: tinted yellow along the optical axis (+x), not behind the robot
    ahead, behind = view.px((-930.0 + 800.0, 300.0)), view.px((-1500.0, 300.0))
    tinted = field[ahead[1], ahead[0]].astype(int) - view.background[ahead[1], ahead[0]].astype(int)
    assert tinted[2] > 20 and tinted[1] > 10  # more red and green: towards FOV_BGR's yellow
    assert np.array_equal(field[behind[1], behind[0]], view.background[behind[1], behind[0]])
    half = spec.CAMERA_FOV_H_RAD / 2
    edge = view.px((-930.0 + 1000.0 * math.cos(half), 1000.0 * math.sin(half)))
    assert near(field, edge, FOV_BGR, 2, 30) > 0  # the wedge's edge at +FOV/2


def test_without_camera_or_belief_nothing_of_them_is_drawn():
    rec = RunRecorder(FieldGeometry.build())
    rec.on_tick(0, truth(-1000.0, 0.0, 0.0), None, "walk")
    field = rec.last[:, W2:W2 + rec.view.w_px]
    assert near(field, (field.shape[1] // 2, field.shape[0] // 2), BELIEF_BGR, 400, 10) == 0
    assert near(field, (field.shape[1] // 2, field.shape[0] // 2), FOV_BGR, 400, 10) == 0


def test_trails_fade_with_age_and_are_bounded(monkeypatch):
    monkeypatch.setattr(video, "TRACK_POINTS", 60)
    rec = RunRecorder(FieldGeometry.build())
    ticks = range(0, 8 * 100, 4)  # 100 track points offered, 60 kept
    for tick in ticks:  # a straight walk along y = -1000, far from everything else drawn
        rec.on_tick(tick, truth(-2000.0 + 4.0 * tick, -1000.0, 0.0), None, "walk")
    assert len(rec._robot_track) == len(rec._ball_track) == 60
    view = rec.view
    field = rec.last[:, W2:W2 + view.w_px]
    oldest, newest = rec._robot_track[0], rec._robot_track[-5]
    old_px, new_px = field[view.px(oldest)[1], view.px(oldest)[0]], field[view.px(newest)[1], view.px(newest)[0]]
    carpet = np.array(view.carpet_bgr)
    # newest close to the trail colour, oldest close to the carpet, both on the line
    assert np.abs(new_px.astype(int) - ROBOT_TRAIL_BGR).max() < 10
    assert np.abs(old_px.astype(int) - carpet).sum() < np.abs(new_px.astype(int) - carpet).sum() / 2
    assert not np.array_equal(old_px, carpet)
    # the first 40 points offered are gone: no trail where the walk began
    start = view.px((-2000.0 + 16.0, -1000.0))
    assert np.array_equal(field[start[1], start[0]], view.background[start[1], start[0]])


def test_drawing_with_overlays_holds_nothing_per_frame(monkeypatch):
    monkeypatch.setattr(video, "TRACK_POINTS", 50)
    rec = RunRecorder(FieldGeometry.build())

    def feed(ticks):
        for tick in ticks:
            a = tick * 0.002
            rec.on_tick(tick, truth(900 * math.cos(a), 600 * math.sin(a), a + 1.57), None, "x",
                        camera=(900 * math.cos(a), 600 * math.sin(a), a + 1.2), believed_ball=(350.0, -150.0))

    feed(range(0, 800, 4))
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        feed(range(800, 4000, 4))  # 800 frames more
        grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(before, "filename"))
    finally:
        tracemalloc.stop()
    assert grown < 3 * rec.last.nbytes, f"{grown} bytes held after 800 frames"
    held = [(k, len(v)) for k, v in vars(rec).items() if isinstance(v, (list, deque))]
    assert held and all(n <= 50 for _, n in held), held


def test_a_seeing_run_draws_its_camera_and_belief_and_is_unchanged(tmp_path, channel_name, monkeypatch):
    seen = []
    on_tick = RunRecorder.on_tick

    labels, percepts = [], []

    def spy(self, tick, gt, yuv, label, *, camera=None, believed_ball=None, percepts=None):
        if tick % self.every_ticks == 0:
            seen.append((gt["robot"], gt["ball"], camera, believed_ball))
            labels.append(label)
            percept_list.append(percepts)
        return on_tick(self, tick, gt, yuv, label, camera=camera, believed_ball=believed_ball, percepts=percepts)

    percept_list = percepts

    monkeypatch.setattr(RunRecorder, "on_tick", spy)
    sc = ROOT / "scenarios" / "acquire-one.toml"
    snap = tmp_path / "a.png"
    a = run_scenario(sc, bus_url=f"virtual:{channel_name}a", max_ticks=320, observers=media_observers(snapshot=snap))
    assert len(seen) == 80 and all(c is not None for _, _, c, _ in seen)
    r, _, (cx, cy, yaw), _ = seen[0]
    # the lens is ahead of the body centre, looking about where the body heads at the start
    assert 50 < math.hypot(cx - r["x_mm"], cy - r["y_mm"]) < 250 and abs(yaw - r["heading_rad"]) < 0.5
    believed = [(b, bb) for _, b, _, bb in seen if bb is not None]
    assert len(believed) > 40  # the ball is 500 mm ahead: seen, and believed, most of the time
    errors = [math.dist((b["x_mm"], b["y_mm"]), bb) for b, bb in believed]
    assert max(errors) < 250, errors  # the filter's estimate, placed on the field, is near the truth
    # the label says which trial of how many, and the captures so far; vision's report is drawn
    assert labels[0].startswith("trial 1/1, captures 0") and "supervise/" in labels[0]
    assert sum(p is not None and p.ball is not None for p in percepts) > 40
    b = run_scenario(sc, bus_url=f"virtual:{channel_name}b", max_ticks=320)
    wall = {"bus", "wall_time_s", "realtime_factor"}
    assert {k: v for k, v in a.items() if k not in wall and k != "snapshot"} == \
        {k: v for k, v in b.items() if k not in wall}


def test_vision_s_report_is_drawn_on_a_copy_of_the_camera_panel():
    from vision.recognise import BallPercept, BeaconPercept, Percepts

    panel = np.zeros((spec.CAMERA_HEIGHT_PX * 2, spec.CAMERA_WIDTH_PX * 2, 3), np.uint8)
    ball = BallPercept(1.0, 800.0, 0.0, 800.0, 0.0, (100.0, 80.0), 10.0, 300)
    beacon = BeaconPercept("beacon_yellow_left", 1.0, 2000.0, 0.1, (40.0, 30.0), (-64.0, -50.0), 90.0)
    out = video.draw_percepts(panel, Percepts(ball=ball, beacons=(beacon,)))
    assert panel.max() == 0  # the panel itself is untouched
    ring = out[160 - 20:160 + 21, 200 - 20:200 + 21]  # the ball's circle, radius 20 px at twice the size
    assert (ring.astype(int).sum(axis=2) > 200).sum() > 60  # drawn anti-aliased: bright, not exact
    assert (out[160 - 4:160 + 5, 200 - 4:200 + 5] == 0).all()  # a circle, not a disc
    assert (out[60, 70:91] == video.PERCEPT_BGR).all(axis=1).any()  # the beacon's cross at (80, 60)
    assert video.draw_percepts(panel, None) is panel
