"""Gait parameters, gait files and the half-elliptical trot locus."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ers7.errors import ConfigError
from runtime.motion.gait import (GAIT_PARAM_NAMES, GAITS_DIR, LEG_PHASE, GaitParams,
                                 expected_speed_mm_s, foot_targets_mm, load_gait, locus_point)

# Seed 002 Fig 7, cm (lengths) / s / fraction, in the paper's order.
FIG7_INITIAL = (4.2, 2.8, 4.9, 5.6, 0.0, -2.8, 4.893, 0.035, 7.7, 11.2, 0.704, 0.5)
FIG7_BEST = (4.081, 0.574, 5.152, 6.02, 0.217, -2.982, 5.285, 0.049, 7.483, 10.843, 0.679, 0.430)


def _mm(fig7):
    # Every entry but the last two (s, fraction) is a Fig 7 centimetre value: x 10.
    return tuple(v * 10 for v in fig7[:10]) + fig7[10:]


@pytest.mark.parametrize("name, fig7", [("kohl_stone_initial", FIG7_INITIAL),
                                        ("kohl_stone_learned", FIG7_BEST)])
def test_shipped_gait_files_hold_fig7_converted_to_mm(name, fig7):
    gait = load_gait(GAITS_DIR / f"{name}.toml")
    np.testing.assert_allclose(gait.as_vector(), _mm(fig7), rtol=1e-12)
    assert GaitParams.from_vector(gait.as_vector()) == gait


def test_no_slip_speed_estimate_matches_the_design_sanity_figures():
    initial = expected_speed_mm_s(GaitParams.kohl_stone_initial())
    learned = expected_speed_mm_s(GaitParams.kohl_stone_learned())
    assert initial == pytest.approx(140, abs=3)
    assert learned == pytest.approx(180, abs=3)
    assert learned / initial == pytest.approx(1.30, abs=0.01)


def _write(tmp_path, body: str):
    p = tmp_path / "g.toml"
    p.write_text(body)
    return p


def _gait_toml(**override) -> str:
    values = GaitParams.kohl_stone_initial().as_dict() | override
    return "[gait]\n" + "".join(f"{k} = {v!r}\n" for k, v in values.items() if v is not None)


def test_gait_file_with_a_missing_parameter_is_refused_naming_it(tmp_path):
    with pytest.raises(ConfigError, match="missing parameter.*locus_time_s"):
        load_gait(_write(tmp_path, _gait_toml(locus_time_s=None)))


def test_gait_file_with_an_unknown_parameter_is_refused_naming_it(tmp_path):
    with pytest.raises(ConfigError, match="unknown parameter.*tail_wag_mm"):
        load_gait(_write(tmp_path, _gait_toml(tail_wag_mm=3.0)))
    with pytest.raises(ConfigError, match="unknown key.*speed"):
        load_gait(_write(tmp_path, "speed = 3\n" + _gait_toml()))


def test_gait_file_out_of_bounds_names_parameter_value_and_bound(tmp_path):
    with pytest.raises(ConfigError, match=r"front_height_mm = 400.0 mm is above its upper bound 145.0"):
        load_gait(_write(tmp_path, _gait_toml(front_height_mm=400.0)))
    with pytest.raises(ConfigError, match=r"ground_fraction = 0.0 fraction is below its lower bound 0.1"):
        load_gait(_write(tmp_path, _gait_toml(ground_fraction=0.0)))


def test_gait_file_other_faults_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="not a number"):
        load_gait(_write(tmp_path, _gait_toml(locus_length_mm="long")))
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_gait(_write(tmp_path, "[gait\n"))
    with pytest.raises(ConfigError, match="cannot read"):
        load_gait(tmp_path / "absent.toml")
    with pytest.raises(ConfigError, match=r"\[gait\] table"):
        load_gait(_write(tmp_path, "name = 'x'\n"))


def test_gait_params_validate_on_construction_and_are_value_errors():
    values = dict(zip(GAIT_PARAM_NAMES, GaitParams.kohl_stone_initial().as_vector()))
    with pytest.raises(ValueError, match="locus_length_mm = nan"):
        GaitParams(**(values | {"locus_length_mm": float("nan")}))


def test_stance_is_the_flat_bottom_at_constant_speed_and_swing_the_half_ellipse():
    gf, cx, cy, sx, sy, lift = 0.43, 10.0, 70.0, 50.0, 8.0, 40.0
    stance = np.array([locus_point(p, gf, cx, cy, sx, sy, lift) for p in np.linspace(0, gf, 20, endpoint=False)])
    assert np.all(stance[:, 2] == 0.0)
    steps = np.diff(stance[:, :2], axis=0)
    np.testing.assert_allclose(steps, np.tile(steps[0], (len(steps), 1)), atol=1e-12)   # constant
    assert steps[0][0] < 0 and steps[0][1] < 0                                           # moves back
    np.testing.assert_allclose(stance[0, :2], (cx + sx / 2, cy + sy / 2))
    swing = np.array([locus_point(p, gf, cx, cy, sx, sy, lift) for p in np.linspace(gf, 1, 50, endpoint=False)])
    along = ((swing[:, 0] - cx) * sx + (swing[:, 1] - cy) * sy) / math.hypot(sx, sy)
    half = math.hypot(sx, sy) / 2
    np.testing.assert_allclose((along / half) ** 2 + (swing[:, 2] / lift) ** 2, 1.0, atol=1e-12)
    # Continuous where the phases meet: lift-off and touch-down.
    np.testing.assert_allclose(locus_point(gf - 1e-9, gf, cx, cy, sx, sy, lift),
                               locus_point(gf, gf, cx, cy, sx, sy, lift), atol=1e-5)
    np.testing.assert_allclose(locus_point(1 - 1e-9, gf, cx, cy, sx, sy, lift),
                               locus_point(0.0, gf, cx, cy, sx, sy, lift), atol=1e-5)


def test_trot_moves_diagonal_pairs_together_half_a_cycle_apart():
    assert LEG_PHASE[0] == LEG_PHASE[3] and LEG_PHASE[1] == LEG_PHASE[2]
    assert abs(LEG_PHASE[0] - LEG_PHASE[1]) == 0.5
    gait = GaitParams.kohl_stone_initial()   # ground fraction 0.5: one pair down at a time
    for phase in np.linspace(0.01, 0.99, 30):
        a = np.array(foot_targets_mm(gait, phase))
        b = np.array(foot_targets_mm(gait, (phase + 0.5) % 1.0))
        # lf at phase+0.5 is where rf (its lateral mirror) is at phase.
        np.testing.assert_allclose(b[0] * [1, -1, 1], a[1], atol=1e-9)


def test_skew_for_a_left_turn_moves_front_stance_feet_right_and_hind_feet_left():
    gait = GaitParams.kohl_stone_initial()
    early, late = 0.1, 0.3           # both inside stance for lf and rh (phase offset 0)
    d = np.array(foot_targets_mm(gait, late, 1.0, 30.0)) - np.array(foot_targets_mm(gait, early, 1.0, 30.0))
    assert d[0, 1] < 0 and d[3, 1] > 0        # lf moves right (-y), rh moves left (+y)
    assert d[0, 0] < 0 and d[3, 0] < 0        # and both still push the body forward


def test_runswift_stance_is_l1_a_on_runswifts_body_heights():
    # issue 31 item 3: l1_a's loci and timing, front / rear J1 heights 100 / 132 mm (REFERENCE.md, RU)
    rs, l1 = load_gait(GAITS_DIR / "runswift_stance.toml"), load_gait(GAITS_DIR / "l1_a.toml")
    assert (rs.front_height_mm, rs.rear_height_mm) == (100.0, 132.0)
    for name in GAIT_PARAM_NAMES:
        if name not in ("front_height_mm", "rear_height_mm"):
            assert getattr(rs, name) == getattr(l1, name), name
