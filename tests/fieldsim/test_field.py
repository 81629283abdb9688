"""The field as data, the physics-rate check, and the ball's rolling and bouncing."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from ers7.errors import ConfigError
from fieldsim.field import BallParams, Field, FieldGeometry, FieldSpec, check_physics_dt


def test_geometry_has_walls_goals_corners_beacons_and_lines():
    g = FieldGeometry.build()
    names = {s.name for s in g.solids}
    assert {"wall_left", "wall_right", "goal_yellow_back", "goal_sky_blue_back"} <= names
    assert sum(n.startswith("corner_") for n in names) == 4
    assert {s.colour for s in g.solids if s.name.startswith("goal_yellow")} == {"yellow"}
    assert {s.colour for s in g.solids if s.name.startswith("goal_sky_blue")} == {"sky_blue"}
    assert len(g.beacons) == 4
    for b in g.beacons:
        colours = [band.colour for band in b.bands]
        assert colours[0] == "white" and "pink" in colours[1:]
        assert b.bands[-1].z_max_mm == 400.0
        assert abs(b.centre_mm[1]) > g.spec.half_width_mm  # outside the side walls
    assert g.circles[0].radius_mm == 150.0
    assert all(line.width_mm == 25.0 for line in g.lines)
    assert set(g.colours) >= {"carpet", "white", "yellow", "sky_blue", "pink", "orange"}


def test_goal_mouth_is_open_and_walls_close_the_rest():
    f = Field()
    q = f.space.point_query_nearest((2250.0, 0.0), 0.0, pymunk.ShapeFilter())
    assert q is None  # the goal mouth in the end wall
    assert f.space.point_query_nearest((2250.0, 800.0), 0.0, pymunk.ShapeFilter()) is not None


def test_corner_cut_and_inside():
    g = FieldGeometry.build()
    assert g.inside(0.0, 0.0)
    assert not g.inside(2190.0, 1440.0)  # inside the corner triangle
    assert g.inside(2190.0, 0.0)
    assert not g.inside(2300.0, 0.0)


@pytest.mark.parametrize("dt", [0.008, 0.004, 0.002, 0.001])
def test_physics_dt_that_divides_the_tick_is_accepted(dt):
    assert check_physics_dt(dt) * dt == pytest.approx(0.008)


@pytest.mark.parametrize("dt", [0.003, 0.005, 0.016, 0.0, -0.004, math.nan, "0.004"])
def test_physics_dt_that_does_not_divide_the_tick_is_refused(dt):
    with pytest.raises(ConfigError, match="dt"):
        Field(physics_dt_s=dt)


@pytest.mark.parametrize("kw", [{"length_mm": -1.0}, {"goal_width_mm": 3000.0}, {"corner_leg_mm": 2000.0}])
def test_bad_field_spec_is_refused_naming_the_value(kw):
    with pytest.raises(ConfigError, match=list(kw)[0]):
        FieldSpec(**kw)


@pytest.mark.parametrize("kw", [{"mass_kg": 0.0}, {"wall_restitution": 1.5}, {"rolling_decel_mm_s2": -1.0}])
def test_bad_ball_params_are_refused(kw):
    with pytest.raises(ConfigError, match=list(kw)[0]):
        BallParams(**kw)


def _roll(f: Field, seconds: float):
    dt = f.physics_dt_s
    track = []
    for _ in range(round(seconds / dt)):
        f.step(dt)
        track.append((f.ball.position_mm, f.ball.velocity_mm_s))
    return track


def test_kicked_ball_rolls_a_few_metres_and_stops():
    f = Field()
    f.ball.body.position = (-1800.0, 0.0)
    f.ball.body.velocity = (1500.0, 0.0)  # a firm kick, 1.5 m/s
    track = _roll(f, 8.0)
    (x, y), (vx, vy) = track[-1]
    assert (vx, vy) == (0.0, 0.0)
    assert 2000.0 < x + 1800.0 < 4000.0  # a few metres, short of the far wall
    stopped_at = next(i for i, (_, v) in enumerate(track) if v == (0.0, 0.0)) * f.physics_dt_s
    assert 2.0 < stopped_at < 6.0


def test_ball_bounces_off_a_side_wall_with_the_wall_restitution():
    f = Field()
    f.ball.body.position = (0.0, 1200.0)
    f.ball.body.velocity = (0.0, 800.0)
    track = _roll(f, 1.0)
    vys = [v[1] for _, v in track]
    before = max(vys)
    after = -min(vys)
    assert max(p[1] for p, _ in track) <= 1450.0 - 42.0 + 2.0  # never inside the wall
    assert 0.5 < after / before < 0.7  # restitution 0.6 (less rolling loss)


def test_carpet_friction_is_a_smooth_seeded_field_with_the_stated_spread():
    from fieldsim.field import CarpetFriction

    a = CarpetFriction(np.random.default_rng(3))
    b = CarpetFriction(np.random.default_rng(3))
    pts = [(x, y) for x in range(-2000, 2001, 100) for y in range(-1400, 1401, 100)]
    mu = np.array([a.mu_at(x, y) for x, y in pts])
    assert list(mu) == [b.mu_at(x, y) for x, y in pts]
    assert 0.6 < mu.mean() < 0.8 and 0.03 < mu.std() < 0.12
    assert abs(a.mu_at(0.0, 0.0) - a.mu_at(10.0, 0.0)) < 0.01   # smooth over a footstep
    with pytest.raises(ConfigError):
        CarpetFriction(np.random.default_rng(0), sd=-0.1)
