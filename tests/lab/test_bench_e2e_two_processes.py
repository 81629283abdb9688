"""The two-process injection (issue 13 item 2): random and stale frames sent into `ers7 sim` and
`ers7 robot` over UDP multicast are rejected by reason, and neither report changes otherwise."""

from lab.bench.e2e_two_processes import bench_e2e_two_processes


def test_injected_frames_are_rejected_and_the_reports_are_the_clean_runs():
    r = bench_e2e_two_processes("scenarios/posture.toml", per_buffer_random=20, per_buffer_stale=2, seed=1,
                                group_base="239.77.0")
    assert r["reports_identical_apart_from_rejections"], r["differences"]
    injected = r["random_injected"] + r["stale_injected"]
    assert r["random_injected"] >= 20 * 200 and r["stale_injected"] > 100
    # everything a node heard of the flood it rejected; only the last buffers' injection can go unheard
    for side in ("runtime", "body"):
        assert injected - 3 * 22 <= r[f"{side}_rejected"] <= injected
        reasons = r[f"{side}_rejected_by_reason"]
        assert reasons.get("bad_crc", 0) > 0 and reasons.get("unknown_id", 0) > 0
        assert reasons.get("old_counter", 0) + reasons.get("unexpected_sender", 0) > 100  # the stale replays
    assert r["clean_rejected"] == {"runtime": 0, "body": 0}
