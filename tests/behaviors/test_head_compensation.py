"""Seed 004's compensatory head motion: the triangle sweeps, the ellipse they trace, its bounds,
and the gait trial commanding it to the head joints (what goes on the bus) only when asked."""

from __future__ import annotations

import math

import numpy as np
import pytest

from behaviors.controllers import GaitTrialController
from behaviors.gait_trial import GaitTrialConfig
from behaviors.head_compensation import HeadMotion, STEP_HZ, triangle
from behaviors.testing import StaticPercepts
from ers7 import spec
from ers7.errors import ConfigError
from runtime.world_model import LandmarkObservation

from .helpers import GAIT, Driver


def test_the_triangle_sweep_turns_at_its_limit_and_is_zero_without_amplitude():
    a = 3.0
    vals = [triangle(s, a) for s in np.arange(0.0, 24.0, 0.5)]
    assert max(vals) == pytest.approx(a) and min(vals) == pytest.approx(-a)
    assert triangle(0.0, a) == 0.0 and triangle(a, a) == pytest.approx(a) and triangle(3 * a, a) == pytest.approx(-a)
    assert triangle(4 * a + 1.0, a) == pytest.approx(triangle(1.0, a))  # period 4 amplitude
    # each step moves by the increment, never more
    assert max(abs(x - y) for x, y in zip(vals, vals[1:])) == pytest.approx(0.5)
    assert triangle(7.0, 0.0) == 0.0


def test_equal_rates_go_round_the_ellipse_and_a_negative_limit_reverses_the_sense():
    h = HeadMotion(4.0, 1.0, 2.0, 0.5)  # both half-periods 8 frames
    pts = [h.offsets_deg(k) for k in range(16)]
    tilts, pans = zip(*pts)
    assert max(tilts) == 4.0 and min(tilts) == -4.0 and max(pans) == 2.0 and min(pans) == -2.0
    # a quarter cycle apart: when one axis is at its limit the other is at the centre
    for tilt, pan in pts:
        if abs(tilt) == 4.0:
            assert pan == 0.0
    # inside the ellipse of semi-axes 2 (pan), 4 (tilt): the inscribed diamond
    assert all(abs(t) / 4.0 + abs(p) / 2.0 <= 1.0 + 1e-12 for t, p in pts)
    rev = HeadMotion(-4.0, 1.0, -2.0, 0.5)
    assert [rev.offsets_deg(k) for k in range(16)] == [(-t, -p) for t, p in pts]
    assert not HeadMotion().moves and not HeadMotion(5.0, 0.0, 0.0, 0.0).moves and HeadMotion(0, 0, 5, 1).moves
    # one step per camera frame
    assert h.offsets_rad(1.0 / STEP_HZ, 0.0) == pytest.approx(tuple(math.radians(x) for x in h.offsets_deg(1)))


@pytest.mark.parametrize("field,value", [("tilt_limit_deg", 10.5), ("pan_limit_deg", -11.0),
                                         ("tilt_increment_deg", -0.1), ("pan_increment_deg", float("nan"))])
def test_values_outside_the_seed_bounds_are_refused_by_name(field, value):
    with pytest.raises(ConfigError, match=field):
        HeadMotion(**{field: value})
    with pytest.raises(ConfigError, match=field):
        GaitTrialConfig(**{"head_" + field: value})


def _head_targets(config):
    """The head joints the trial commands over 2 s of walking at a beacon 5 deg to the left."""
    p = StaticPercepts()
    c = GaitTrialController(GAIT, p, config=config)
    d = Driver(c)
    bearing = math.radians(5.0)
    out = []
    for _ in range(70):
        p.set_landmark(LandmarkObservation("beacon_b", d.t_s, 3000.0, bearing))
        d.buffers(1)
        if c.state_path == "supervise/gait/walk":
            out.append(d.targets[spec.HEAD].copy())
    return np.array(out)


def test_the_trial_sweeps_the_head_about_the_landmark_only_when_asked():
    steady = _head_targets(GaitTrialConfig())
    assert len(steady) > 40
    assert np.ptp(steady[10:], axis=0) == pytest.approx(np.zeros(3), abs=1e-9)   # held level and centred
    assert steady[-1, 1] == pytest.approx(0.0, abs=1e-9)
    moving = _head_targets(GaitTrialConfig(head_tilt_limit_deg=4.0, head_tilt_increment_deg=1.0,
                                           head_pan_limit_deg=6.0, head_pan_increment_deg=1.5))
    pan, tilt2 = np.degrees(moving[10:, 1]), np.degrees(moving[10:, 2] - GaitTrialConfig().head_nod_up_rad)
    # the pan joint sweeps about the landmark's bearing (5 deg), the nod about the trial's fixed nod
    assert pan.max() > 5.0 + 4.0 and pan.min() < 5.0 - 4.0 and pan.max() <= 5.0 + 6.0 + 1e-6
    assert abs(pan.mean() - 5.0) < 1.5
    assert tilt2.max() > 2.5 and tilt2.min() < -2.5 and np.abs(tilt2).max() <= 4.0 + 1e-6
