"""The issue-28 contact benches in their tiny variants: the sensitivity sweep and the arrival
distributions run, report what they say, and reject bad input by name."""

from __future__ import annotations

import pytest

from ers7.errors import ConfigError
from lab.bench.arrival import arrival, histogram_png
from lab.bench.arrival import markdown as arrival_markdown
from lab.bench.contact_sweep import ContactSetup, contact_sweep, markdown


def test_a_tiny_contact_sweep_reports_each_value_with_an_interval():
    r = contact_sweep("pocket_half_width_mm", [25.0, 0.5], gait="l1_a", trials=2, seeds=(1,), robots=1)
    wide, none = r["rows"]
    assert wide["trials"] == none["trials"] == 2
    assert none["captures_truth"] == 0  # a 0.5 mm pocket holds nothing: the value reaches the world
    assert wide["captures_truth"] >= none["captures_truth"]
    lo, hi = wide["wilson95"]
    assert 0.0 <= lo <= wide["score"] <= hi <= 1.0
    assert "| 25 (default) |" in markdown(r)


def test_the_sweep_names_a_bad_parameter_or_value():
    with pytest.raises(ConfigError, match="valid: torso_front_mm"):
        ContactSetup("chest_mm", 1.0)
    with pytest.raises(ConfigError, match="pocket_half_width_mm"):
        contact_sweep("pocket_half_width_mm", [-5.0], trials=1, seeds=(1,), robots=1)


def test_a_tiny_arrival_run_gives_percentiles_and_a_histogram(tmp_path):
    r = arrival(("l1_a",), trials=2, seeds=(1,), robots=1)
    s = r["summary"]["l1_a"]
    assert s["captures_started"] >= 1
    assert s["abs_lateral_mm"]["p5"] <= s["abs_lateral_mm"]["p95"] < 200.0
    assert abs(s["heading_error_deg"]["p50"]) < 45.0
    assert "| l1_a |" in arrival_markdown(r)
    png = histogram_png(r, tmp_path / "arrival.png")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_the_sourced_30_deg_aim_puts_a_held_ball_on_the_chest_irs_ray_and_the_floor_farther():
    from lab.bench.chest_ir_aim import chest_ir_aim

    (now,) = chest_ir_aim(("l1_c",))
    (old,) = chest_ir_aim(("l1_c",), down_deg=60.0)
    # (since the body stands on its pads, issue 31, the old 60 deg ray meets a held ball too; the
    # aim's difference is the floor, 40 mm farther along the sourced ray)
    assert now["held_gap15"]["on_ball"]
    assert now["floor_range_mm"] > old["floor_range_mm"] + 25.0
    # but a held ball lies inside the sensor's 100 mm minimum range: it reads 100 mm
    assert now["held_gap0"]["reads_mm"] == 100.0 and now["held_gap0"]["range_mm"] < 100.0


def test_on_runswift_stance_the_chest_ir_tells_a_held_ball_from_the_bare_floor():
    # issue 31 item 3: the settled stance in the field world, the simulator's own ray
    from behaviors.acquire import AcquisitionConfig
    from ers7 import spec
    from lab.bench.chest_ir_aim import chest_ir_aim, near_probability

    near_mm = AcquisitionConfig().chest_ir_capture_mm
    (r,) = chest_ir_aim(("runswift_stance",))
    # the gait's heights are to the pad centres (rUNSWift's front 100 / rear 132 mm); the body
    # origin stands a pad radius (11.7 mm) higher over the floor
    assert r["height_mm"] == pytest.approx(116.0 + spec.FOOT_DIAMETER_MM / 2, abs=1.0)
    assert r["pitch_deg"] == pytest.approx(14.3, abs=0.2)
    # the bare floor lies past the sensor's minimum and the capture threshold, and reads so
    assert r["floor_range_mm"] > near_mm + 10.0 and r["floor_reads_mm"] > near_mm + 10.0
    # a held ball (gaps 0-30 mm) is on the ray, inside the minimum range: it reads the minimum
    for gap in (0, 15, 30):
        held = r[f"held_gap{gap}"]
        assert held["on_ball"] and held["reads_mm"] == spec.CHEST_IR_RANGE_MM[0]
    # one noisy reading: the held ball is "near" ~9 times in 10, the floor under 1 in 10
    assert near_probability(r["held_gap15"]["range_mm"]) > 0.85 > 0.1 > r["floor_near_prob"]
    # and the robot's own estimate agrees the floor is past the threshold: no blind checks
    assert r["floor_estimate_mm"] > near_mm + 20.0


def test_on_l1_a_the_floor_reads_past_a_held_ball_and_on_l1_b_it_does_not():
    # since the body stands on its pads (issue 31): l1_a's floor at 117 mm along the ray, past the
    # 110 mm threshold (near in about 1 reading of 5); l1_b's at 104 mm, near as a held ball is
    from behaviors.acquire import AcquisitionConfig
    from lab.bench.chest_ir_aim import chest_ir_aim

    near_mm = AcquisitionConfig().chest_ir_capture_mm
    a, b = chest_ir_aim(("l1_a", "l1_b"))
    assert a["held_gap15"]["reads_mm"] == b["held_gap15"]["reads_mm"] == 100.0
    assert a["floor_reads_mm"] > near_mm + 5.0 and a["floor_near_prob"] < 0.3
    assert b["floor_reads_mm"] < near_mm and b["floor_near_prob"] > 0.7
    # and the robot's own estimate says which is which (the blind-check warning's condition)
    assert a["floor_estimate_mm"] > near_mm > b["floor_estimate_mm"]
