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
    assert now["held_gap15"]["on_ball"] and not old["held_gap15"]["on_ball"]
    assert now["floor_range_mm"] > old["floor_range_mm"] + 25.0
    # but a held ball lies inside the sensor's 100 mm minimum range: it reads 100 mm
    assert now["held_gap0"]["reads_mm"] == 100.0 and now["held_gap0"]["range_mm"] < 100.0
