"""A short run of the injection bench: every random or stale frame is rejected by both nodes, by reason,
and the run's report is the clean run's apart from the rejection counts."""

from __future__ import annotations

from lab.bench.e2e import bench_e2e

from tests.conftest import ROOT


def test_random_and_stale_frames_are_counted_and_change_nothing_else(channel_name):
    r = bench_e2e(ROOT / "scenarios" / "posture.toml", random=3000, stale=300, bus=f"local:{channel_name}")
    n = r["random_injected"] + r["stale_injected"]
    assert r["random_injected"] == 3000 and r["stale_injected"] == 300
    assert r["runtime_rejected"] == r["body_rejected"] == n
    assert r["report_identical_apart_from_rejections"] and r["finished"] and r["clean_rejected_frames"] == 0
    for reasons in (r["runtime_rejected_by_reason"], r["body_rejected_by_reason"]):
        assert reasons["bad_crc"] > 1000 and reasons["unknown_id"] > 1000
        assert reasons.get("old_counter", 0) + reasons.get("repeated_counter", 0) > 0
        assert "out_of_range" not in reasons  # a random payload fails its CRC first
