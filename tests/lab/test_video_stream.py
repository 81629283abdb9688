"""--video streams: each frame goes to the encoder as it is drawn (H.264 MP4, or GIF), nothing
per frame is kept, and the camera's YUV is converted by OpenCV within a level of the formula."""

from __future__ import annotations

import math
import sys
import tracemalloc
from collections import deque

import cv2
import numpy as np
import pytest
from PIL import Image

from ers7 import spec
from ers7.errors import ConfigError
from fieldsim.field import FieldGeometry
from lab.media import video
from lab.media.observers import media_observers
from lab.sim.run import run_scenario
from lab.media.video import GIF_EVERY_FRAMES, FfmpegH264Writer, RunRecorder, VideoError, open_video, yuv_to_bgr

from tests.conftest import ROOT

H, W = spec.CAMERA_HEIGHT_PX, spec.CAMERA_WIDTH_PX


def feed(rec: RunRecorder, ticks: range, rng: np.random.Generator) -> None:
    """Drive the recorder like ``run_scenario``: a robot circling, a camera frame every drawn tick."""
    for tick in ticks:
        a = tick * 0.002
        truth = {"robot": {"x_mm": 900 * math.cos(a), "y_mm": 600 * math.sin(a), "heading_rad": a + 1.57},
                 "ball": {"x_mm": 300.0, "y_mm": -200.0 + tick % 400}}
        yuv = rng.integers(0, 256, (H, W, 3), np.uint8) if tick % rec.every_ticks == 0 else None
        rec.on_tick(tick, truth, yuv, "supervise/acquire/search")


def read_back(path) -> tuple[int, tuple, str]:
    cap = cv2.VideoCapture(str(path))
    fourcc = int(cap.get(cv2.CAP_PROP_FOURCC))
    n, shape = 0, None
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        n, shape = n + 1, frame.shape
    cap.release()
    return n, shape, "".join(chr((fourcc >> 8 * i) & 255) for i in range(4)).lower()


def test_recorder_writes_as_it_draws_and_keeps_no_frames(tmp_path, monkeypatch):
    monkeypatch.setattr(video, "TRACK_POINTS", 50)
    rng = np.random.default_rng(0)
    with RunRecorder(FieldGeometry.build(), video=tmp_path / "r.mp4") as rec:
        feed(rec, range(0, 240), rng)  # 60 frames: the encoder is open and warm
        assert rec.writer is not None and rec.writer.frames == rec.frames_drawn == 60
        tracemalloc.start()
        try:
            before = tracemalloc.take_snapshot()
            feed(rec, range(240, 1200), rng)  # 240 more frames, 0.8 MB each if they were kept
            grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(before, "filename"))
        finally:
            tracemalloc.stop()
        assert rec.writer.frames == rec.frames_drawn == 300
        assert grown < 5 * rec.last.nbytes, f"{grown} bytes held after 240 frames"
        # nothing that grows with the run: no frame list, the trajectories are bounded
        held = [(k, len(v)) for k, v in vars(rec).items() if isinstance(v, (list, deque))]
        assert held and all(n <= 50 for _, n in held), held
        report = rec.close()
    assert report == {"video": str(tmp_path / "r.mp4"), "video_frames": 300, "video_codec": "h264"}
    assert rec.close() == {}  # idempotent
    assert read_back(tmp_path / "r.mp4")[:2] == (300, (320, rec.last.shape[1], 3))


def test_acquire_mp4_is_h264_reads_back_and_leaves_the_run_alone(tmp_path, channel_name):
    mp4, snap = tmp_path / "a.mp4", tmp_path / "a.png"
    sc = ROOT / "scenarios" / "acquire.toml"
    a = run_scenario(sc, bus_url=f"virtual:{channel_name}a", max_ticks=800, observers=media_observers(video=mp4, snapshot=snap))
    assert a["video_codec"] == "h264" and a["video_frames"] == 200
    n, shape, fourcc = read_back(mp4)
    assert n == 200 and shape == cv2.imread(str(snap)).shape and shape[0] == 320
    assert fourcc in ("avc1", "h264")
    # H.264 in yuv420p (what browsers play) needs an even size
    assert shape[0] % 2 == 0 and shape[1] % 2 == 0
    b = run_scenario(sc, bus_url=f"virtual:{channel_name}b", max_ticks=800)
    wall = {"bus", "wall_time_s", "realtime_factor"}
    assert {k: v for k, v in a.items() if k not in wall and not k.startswith(("video", "snapshot"))} == \
        {k: v for k, v in b.items() if k not in wall}


def test_mp4_without_imageio_ffmpeg_falls_back_to_mp4v_and_says_so(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import raises ImportError
    rec = RunRecorder(FieldGeometry.build(), video=tmp_path / "f.mp4")
    with pytest.warns(RuntimeWarning, match="browsers do not play"):
        feed(rec, range(0, 40), np.random.default_rng(1))
    report = rec.close()
    assert report["video_codec"] == "mp4v" and "imageio-ffmpeg" in report["video_warning"]
    assert read_back(tmp_path / "f.mp4")[0] == 10


def test_gif_streams_at_half_rate(tmp_path):
    gif = tmp_path / "g.gif"
    with RunRecorder(FieldGeometry.build(), video=gif, snapshot=tmp_path / "g.png") as rec:
        feed(rec, range(0, 84), np.random.default_rng(2))  # 21 frames drawn
        report = rec.close()
    assert report["video_codec"] == "gif" and report["video_frames"] == math.ceil(21 / GIF_EVERY_FRAMES)
    im = Image.open(gif)
    assert im.n_frames == 11 and im.size == (rec.last.shape[1], 320) and im.info["loop"] == 0
    im.seek(10)
    last = np.asarray(im.convert("RGB"))[..., ::-1].astype(int)
    drawn = cv2.imread(str(tmp_path / "g.png")).astype(int)
    assert np.abs(last[:, W * 2:] - drawn[:, W * 2:]).mean() < 4  # the field view, through 256 colours


def test_writer_checks_frames_and_reports_a_dead_encoder(tmp_path):
    with pytest.raises(ConfigError, match=r"\.mp4, \.gif"):
        open_video(tmp_path / "x.avi", 8, 8, 25.0)
    with open_video(tmp_path / "x.gif", 8, 8, 25.0) as w:
        with pytest.raises(ValueError, match=r"\(4, 8, 3\)"):
            w.write(np.zeros((4, 8, 3), np.uint8))
    with pytest.raises(VideoError, match="closed"):
        w.write(np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ValueError, match="even"):
        FfmpegH264Writer(tmp_path / "odd.mp4", 9, 8, 25.0, "/bin/false")
    w = FfmpegH264Writer(tmp_path / "dead.mp4", 640, 480, 25.0, "/bin/false")  # exits at once
    with pytest.raises(VideoError, match="ffmpeg"):
        for _ in range(50):  # past the pipe's buffer
            w.write(np.zeros((480, 640, 3), np.uint8))
        w.close()
    w.close()


def reference_bgr(yuv: np.ndarray) -> np.ndarray:
    """BT.601 full-range YUV to BGR in floating point, rounded: the formula the camera renders by."""
    y = yuv[..., 0].astype(np.float64)
    u = yuv[..., 1] - 128.0
    v = yuv[..., 2] - 128.0
    bgr = np.stack([y + 1.772 * u, y - 0.344136 * u - 0.714136 * v, y + 1.402 * v], axis=-1)
    return np.clip(np.rint(bgr), 0, 255)


def test_yuv_to_bgr_is_the_formula_within_one_level():
    levels = np.r_[0:256:3, 255].astype(np.uint8)
    grid = np.stack(np.meshgrid(levels, levels, levels, indexing="ij"), axis=-1).reshape(1, -1, 3)
    assert np.abs(yuv_to_bgr(grid).astype(int) - reference_bgr(grid)).max() <= 1
    frame = np.random.default_rng(3).integers(0, 256, (H, W, 3), np.uint8)
    out = yuv_to_bgr(frame)
    assert out.shape == frame.shape and out.dtype == np.uint8
    assert np.abs(out.astype(int) - reference_bgr(frame)).max() <= 1
