"""Monte Carlo localisation (runtime.localisation), the robot's field map and the pose it gives
the acquisition trial's kick."""

from __future__ import annotations

import math

import numpy as np
import pytest

from behaviors.acquire import field_centre_side
from ers7 import kinematics, spec
from ers7.errors import ConfigError
from fieldsim.field import FieldGeometry, FieldSpec
from runtime import field_map
from runtime.frames import BufferInput, JointState, Sensors
from runtime.localisation import LegOdometry, LocalisationParams, Localiser, Pose2D, compose
from runtime.percept_source import WorldModelPercepts
from runtime.perception import WorldModel
from runtime.world_model import LandmarkObservation
from vision import recognise


def sighting(pose: Pose2D, name: str) -> tuple[float, float]:
    """(distance mm, bearing rad) of a landmark seen from ``pose`` -- what a perfect eye reports."""
    x, y = field_map.LANDMARKS[name]
    return math.hypot(x - pose.x_mm, y - pose.y_mm), pose.bearing_to_rad(x, y)


def see(loc: Localiser, pose: Pose2D, names, frames: int = 20) -> None:
    for _ in range(frames):
        for n in names:
            d, b = sighting(pose, n)
            loc.observe(n, None if n.startswith("goal") else d, b)


def close(est: Pose2D, truth: Pose2D, mm: float, deg: float) -> bool:
    e = math.hypot(est.x_mm - truth.x_mm, est.y_mm - truth.y_mm)
    h = abs(math.degrees(math.remainder(est.heading_rad - truth.heading_rad, math.tau)))
    return e <= mm and h <= deg


# --- the map ------------------------------------------------------------------------------------

def test_the_robots_field_map_agrees_with_the_simulated_field():
    g = FieldGeometry.build(FieldSpec())
    s = g.spec
    assert {b.name: b.centre_mm for b in g.beacons} == field_map.BEACONS
    assert field_map.GOALS == {"goal_yellow": (s.half_length_mm + s.goal_depth_mm / 2, 0.0),
                               "goal_sky_blue": (-(s.half_length_mm + s.goal_depth_mm / 2), 0.0)}
    assert (field_map.FIELD_LENGTH_MM, field_map.FIELD_WIDTH_MM, field_map.CORNER_LEG_MM) == \
        (s.length_mm, s.width_mm, s.corner_leg_mm)
    for b in g.beacons:  # what the recogniser assumes a beacon looks like
        assert b.radius_mm == recognise.BEACON_RADIUS_MM
        assert [bd.z_max_mm - bd.z_min_mm for bd in b.bands[1:]] == [recognise.BEACON_BAND_MM] * 2
    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-2400, 2400, (400, 2)):
        assert field_map.inside(x, y, 100.0) == g.inside(x, y, 100.0)


# --- the filter ---------------------------------------------------------------------------------

def test_no_information_gives_no_pose():
    loc = Localiser(np.random.default_rng(0))
    assert loc.pose() is None
    loc.predict(100.0, 0.0, 0.1, dt_s=0.032)
    assert loc.pose() is None


@pytest.mark.parametrize("truth,names", [
    (Pose2D(0.0, 0.0, 0.0), ("beacon_yellow_left", "beacon_yellow_right")),
    (Pose2D(-1200.0, 500.0, 2.5), ("beacon_sky_blue_left", "beacon_sky_blue_right", "goal_sky_blue")),
    (Pose2D(1500.0, -900.0, -1.0), ("beacon_yellow_right", "goal_yellow")),
])
def test_converges_on_a_known_pose_from_synthetic_sightings(truth, names):
    loc = Localiser(np.random.default_rng(1))
    see(loc, truth, names)
    est = loc.pose()
    assert est is not None and close(est, truth, 100.0, 4.0), (est, truth)


def test_tracks_odometry_between_sightings():
    loc = Localiser(np.random.default_rng(2))
    truth = Pose2D(-500.0, -300.0, 0.3)
    see(loc, truth, ("beacon_yellow_left", "beacon_yellow_right", "goal_yellow"))
    t = (truth.x_mm, truth.y_mm, truth.heading_rad)
    for k in range(150):  # 4.8 s: walk ahead and curve left, no sightings
        step = (4.8, 0.0, 0.004)
        loc.predict(*step, dt_s=0.032)
        t = compose(t, step)
    est = loc.pose()
    assert est is not None and close(est, Pose2D(*t), 120.0, 5.0), (est, t)


def test_two_runs_with_one_seed_are_equal_and_seeds_differ():
    def run(seed):
        loc = Localiser(np.random.default_rng(seed))
        see(loc, Pose2D(300.0, 200.0, 1.0), ("beacon_yellow_left", "goal_yellow"), frames=5)
        loc.predict(30.0, 5.0, 0.05, dt_s=0.1)
        return loc.p.copy()
    assert np.array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


def test_certainty_fades_without_sightings():
    loc = Localiser(np.random.default_rng(4), LocalisationParams(odo_trans_mm_per_s=200.0))
    see(loc, Pose2D(0.0, 0.0, 0.0), ("beacon_yellow_left", "beacon_yellow_right"))
    assert loc.pose() is not None
    for _ in range(200):
        loc.predict(0.0, 0.0, 0.0, dt_s=0.1)
    assert loc.pose() is None


def test_a_run_of_contradicting_sightings_relocalises_a_confident_belief():
    loc = Localiser(np.random.default_rng(5))
    see(loc, Pose2D(-1000.0, 0.0, 0.0), ("beacon_sky_blue_left", "beacon_sky_blue_right"))
    moved = Pose2D(1000.0, -500.0, 1.2)  # kidnapped
    see(loc, moved, ("beacon_yellow_left", "beacon_yellow_right"), frames=40)
    est = loc.pose()
    assert loc.gated > 0 and est is not None and close(est, moved, 150.0, 5.0), est


def test_one_wild_sighting_does_not_move_a_confident_belief():
    loc = Localiser(np.random.default_rng(6))
    truth = Pose2D(0.0, -500.0, 0.5)
    see(loc, truth, ("beacon_yellow_left", "beacon_yellow_right", "goal_yellow"))
    before = loc.pose()
    assert before is not None
    loc.observe("beacon_sky_blue_left", 400.0, 0.0)  # a blurred frame's misread
    assert loc.gated == 1 and loc.pose() == before


@pytest.mark.parametrize("kw", [{"particles": 3}, {"beacon_bearing_sd_rad": 0.0}, {"outlier_floor": 1.5},
                                {"odo_trans_frac": math.nan}, {"gate_patience": -1}])
def test_bad_params_are_refused_naming_the_value(kw):
    with pytest.raises(ConfigError, match=next(iter(kw))):
        LocalisationParams(**kw)


def test_bad_sightings_are_refused():
    loc = Localiser(np.random.default_rng(0))
    with pytest.raises(ConfigError, match="beacon_pink"):
        loc.observe_beacon("beacon_pink", 1000.0, 0.0)
    with pytest.raises(ConfigError, match="nan"):
        loc.observe("beacon_yellow_left", math.nan, 0.0)
    with pytest.raises(ConfigError, match="dx_mm"):
        loc.predict(math.inf, 0.0, 0.0)
    with pytest.raises(ConfigError, match="Generator"):
        Localiser(0)


# --- leg odometry -------------------------------------------------------------------------------

STANCE = np.array([[80.0, 62.5, -110.0], [80.0, -62.5, -110.0], [-75.0, 62.5, -120.0], [-75.0, -62.5, -120.0]])


def _joints(feet):
    legs, _ = kinematics.leg_ik(feet)
    return np.concatenate([legs, np.zeros(3)])


def test_leg_odometry_reads_the_motion_that_keeps_the_stance_feet_still():
    # the body moves 6 mm ahead, 1 mm left and turns 0.01 rad; the feet stay on the carpet, so
    # in the body frame they move by the inverse motion
    dx, dy, dth = 6.0, 1.0, 0.01
    c, s = math.cos(dth), math.sin(dth)
    moved = STANCE.copy()
    for i, (x, y, _) in enumerate(STANCE):
        px, py = x - dx, y - dy
        moved[i, 0], moved[i, 1] = c * px + s * py, -s * px + c * py
    odo = LegOdometry()
    paws = (True, True, True, True)
    assert odo.step(_joints(STANCE), paws) == (0.0, 0.0, 0.0)
    mx, my, mth = odo.step(_joints(moved), paws)
    # the ground plane tilts by the body's 14-ish degree pitch, so x shrinks by its cosine
    assert mth == pytest.approx(dth, abs=2e-3)
    assert math.hypot(mx, my) == pytest.approx(math.hypot(dx, dy), rel=0.05)
    # no foot down in both samples: the body coasts on its last motion
    assert odo.step(_joints(STANCE), (False,) * 4) == (mx, my, mth) and odo.coasted == 1


# --- the percept source and the kick ------------------------------------------------------------

class _Perception:
    """Perception without a camera: the test writes landmark sightings into its world model."""

    def __init__(self) -> None:
        self.world = WorldModel()

    def update(self, sim_time_s, joints_rad, samples=(), **kw) -> None:
        pass


def _inp(tick: int) -> BufferInput:
    j = JointState(tick, _joints(STANCE), 0, 0)
    sn = Sensors(tick, None, None, None, (0.0, 0.0, 9.8), (True,) * 4, False, False, 100.0, 8000.0)
    return BufferInput(tick, tick * spec.TICK_S, j, sn, samples=((j, sn),))


@pytest.mark.parametrize("truth,side", [(Pose2D(-1500.0, 0.0, math.pi / 2), "right"),
                                        (Pose2D(1200.0, -600.0, 0.0), "left")])
def test_world_model_percepts_pose_gives_the_kick_side(truth, side):
    perception = _Perception()
    src = WorldModelPercepts(perception, localiser=Localiser(np.random.default_rng(0)))
    assert WorldModelPercepts(_Perception()).pose() is None  # no localiser, no pose
    src.update(_inp(0))
    assert src.pose() is None
    names = list(field_map.BEACONS)  # the wiring under test, not the field of view
    for k in range(1, 30):
        for n in names:
            d, b = sighting(truth, n)
            perception.world.landmarks.observe(LandmarkObservation(n, k * 0.033, d, b))
        src.update(_inp(4 * k))
    est = src.pose()
    assert est is not None and close(est, truth, 150.0, 5.0)
    assert field_centre_side(est) == side
