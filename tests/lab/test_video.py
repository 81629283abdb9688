"""--video and --snapshot: camera view beside a top-down field view, for people."""

from __future__ import annotations

import cv2
import pytest

from ers7.errors import ConfigError
from lab.media.observers import media_observers
from lab.sim.run import run_scenario

from .test_run import SHORT
from .test_walk import write


def test_snapshot_and_gif_of_a_walk(tmp_path, channel_name):
    sc = write(tmp_path)
    snap, gif = tmp_path / "s.png", tmp_path / "w.gif"
    a = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=1, observers=media_observers(snapshot=snap, video=gif))
    img = cv2.imread(str(snap))
    assert img is not None and img.shape[0] == 320 and img.shape[1] > 416 + 300
    # left half is the camera (carpet green dominates the lower rows), right the field from above
    lower_left = img[200:320, :416].reshape(-1, 3).mean(axis=0)
    assert lower_left[1] > lower_left[0] and lower_left[1] > lower_left[2]
    assert gif.stat().st_size > 10_000 and a["video_frames"] > 50
    # the video is drawn beside the run, never in it: the same seed walks the same without one
    b = run_scenario(sc, bus_url=f"virtual:{channel_name}", seed=1)
    assert a["traversal_speeds_mm_s"] == b["traversal_speeds_mm_s"]


def test_video_needs_a_field_and_a_known_format(tmp_path, channel_name):
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    with pytest.raises(ConfigError, match="need a field world"):
        run_scenario(p, bus_url=f"virtual:{channel_name}", observers=media_observers(snapshot=tmp_path / "x.png"))
    with pytest.raises(ConfigError, match=r"\.mp4, \.gif"):
        run_scenario(write(tmp_path), bus_url=f"virtual:{channel_name}", observers=media_observers(video=tmp_path / "x.avi"))
