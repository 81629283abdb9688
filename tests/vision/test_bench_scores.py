"""``vision.bench.score``: the beacon distance and bearing scores, on hand-made records."""

from __future__ import annotations

import math

import pytest

from vision.bench import score


def _rec(**kw):
    r = {"walking": False, "ball_px": 0, "ball_true_mm": 1000.0, "ball_bearing_rad": 0.0, "ball": None,
         "whole_beacons": [], "visible_beacons": [], "beacon_names": [], "beacons": {}, "beacon_truth": {}}
    r.update(kw)
    return r


def test_beacon_distance_scores_whole_named_beacons_only():
    recs = [
        _rec(whole_beacons=["a"], visible_beacons=["a"], beacon_names=["a"],
             beacons={"a": (900.0, 0.01)}, beacon_truth={"a": (1000.0, 0.0)}),
        _rec(whole_beacons=["b"], visible_beacons=["b"], beacon_names=["b"],
             beacons={"b": (2200.0, -0.02)}, beacon_truth={"b": (2000.0, 0.0)}),
        # seen but not whole: not scored
        _rec(visible_beacons=["c"], beacon_names=["c"], beacons={"c": (10.0, 1.0)}, beacon_truth={"c": (1000.0, 0.0)}),
    ]
    s = score(recs)
    assert s["beacon_distances_scored"] == 2
    assert s["beacon_distance_median_rel_error"] == pytest.approx(0.1)
    assert s["beacon_distance_median_signed_rel_error"] == pytest.approx(0.0)  # -0.1 and +0.1
    assert s["beacon_bearing_median_error_deg"] == pytest.approx(math.degrees(0.015))


def test_no_beacon_frames_score_none():
    s = score([_rec()])
    assert s["beacon_distances_scored"] == 0 and s["beacon_distance_median_rel_error"] is None
