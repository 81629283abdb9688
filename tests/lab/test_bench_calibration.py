"""``ers7 bench calibration`` in its short variant: the ideal robot reads a near ball within a
few mm, robots built off their drawing err by their tolerances, and the samples are paired."""

from __future__ import annotations

import pytest

from lab.bench.calibration import bench_calibration, sample_unit


@pytest.fixture(scope="module")
def short():
    return bench_calibration(units=(0, 1), scales=(1.0, 0.0), samples=6, seed=3)


def test_the_ideal_robot_reads_a_near_ball_within_a_few_mm_and_a_built_one_errs_more(short):
    s = short["summary"]
    assert set(s) == {f"{g} scale {k}" for g in ("kohl_stone_initial", "l1_a") for k in ("0", "1")}
    for gait in ("kohl_stone_initial", "l1_a"):
        ideal, built = s[f"{gait} scale 0"], s[f"{gait} scale 1"]
        assert ideal["ball_seen"] >= 6 and built["ball_seen"] >= 6
        assert ideal["bearing_abs_err_deg_p90"] < 0.5
        assert built["bearing_abs_err_deg_p90"] > 2 * ideal["bearing_abs_err_deg_p90"]
        assert built["dist_abs_err_mm_p90"] > ideal["dist_abs_err_mm_p90"]
        assert 60.0 < ideal["runswift_dist_sigma_mm"] < 85.0


def test_by_default_it_measures_the_fitted_world_the_sourced_magnitudes_and_the_ideal_robot():
    from fieldsim.unit import FITTED_ERROR_SCALE

    r = bench_calibration(units=(1,), gaits=("l1_a",), samples=1, seed=3)
    assert r["scales"] == [FITTED_ERROR_SCALE, 1.0, 0.0]


def test_each_robot_has_its_own_bias_and_the_scales_see_the_same_balls():
    a = sample_unit("kohl_stone_initial", 1, 1.0, 4, seed=3)
    b = sample_unit("kohl_stone_initial", 1, 0.0, 4, seed=3)
    assert [r["true_mm"] for r in a] == pytest.approx([r["true_mm"] for r in b], abs=5.0)
    assert a == sample_unit("kohl_stone_initial", 1, 1.0, 4, seed=3)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="samples"):
        bench_calibration(samples=0)
    with pytest.raises(ValueError, match="unknown gait"):
        bench_calibration(gaits=("trot",), samples=1)
