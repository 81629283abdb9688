"""The contact geometry as a value: it validates, and a world built or changed with one value
different behaves differently (the sensitivity sweeps of issue 28 item 4 rest on this)."""

from __future__ import annotations


import numpy as np
import pytest

from ers7.errors import ConfigError
from fieldsim import ers7_shape as shape
from fieldsim.ers7_shape import ContactGeometry
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank, ServoParams

from .helpers import HEAD_DOWN_RAD, STAND, Driver


def test_the_default_geometry_is_the_modules_constants_and_bad_values_are_named():
    g = ContactGeometry()
    assert (g.torso_front_mm, g.pocket_gap_min_mm, g.pocket_gap_max_mm, g.pocket_half_width_mm,
            g.pinch_reach_mm) == (shape.TORSO_FRONT_MM, shape.POCKET_GAP_MIN_MM, shape.POCKET_GAP_MAX_MM,
                                  shape.POCKET_HALF_WIDTH_MM, shape.PINCH_REACH_MM)
    with pytest.raises(ConfigError, match="pocket_gap_min_mm = 30.0 must be below"):
        ContactGeometry(pocket_gap_min_mm=30.0, pocket_gap_max_mm=20.0)
    with pytest.raises(ConfigError, match="torso_front_mm"):
        ContactGeometry(torso_front_mm=500.0)
    with pytest.raises(ConfigError, match="robot_restitution"):
        FieldWorld().set_contact(robot_restitution=1.5)


def _held_with(geometry: ContactGeometry, lateral_mm: float) -> bool:
    d = Driver(FieldWorld(contact=geometry))
    d.world.place_robot(0.0, 0.0, 0.0)
    d.stand(20)
    d.ball_ahead(5.0, lateral_mm)
    d.stand(60, HEAD_DOWN_RAD)
    return d.world.ball_held


def test_a_narrower_pocket_does_not_hold_a_ball_the_default_holds():
    assert _held_with(ContactGeometry(), 18.0)
    assert not _held_with(ContactGeometry(pocket_half_width_mm=12.0), 18.0)


def test_set_contact_moves_the_chest_face_and_changes_the_bounce():
    def bounce(world: FieldWorld) -> float:
        q = STAND.copy()
        servos = ServoBank(np.random.default_rng(0), ServoParams(noise_rad=0.0), initial_rad=q)
        servos.command(q)
        world.place_robot(0.0, 0.0, 0.0)
        front = world.contact.geometry.torso_front_mm
        world.place_ball(front + 42.0 + 60.0, 0.0, -400.0, 0.0)  # rolling at the chest
        for _ in range(120):
            world.step(world.physics_dt_s, servos)
        return world.ball.body.velocity.x, world.ball.body.position.x

    stiff = FieldWorld()
    v_stiff, _ = bounce(stiff)
    soft = FieldWorld()
    soft.set_contact(robot_restitution=0.2)
    v_soft, _ = bounce(soft)
    assert v_stiff > 0 and v_soft < v_stiff * 0.6  # bounced back, the softer chest less
    moved = FieldWorld()
    moved.set_contact(ContactGeometry(torso_front_mm=90.0))
    assert moved.contact.geometry.torso_front_mm == 90.0
    assert max(v[0] for v in moved.planar.torso.get_vertices()) == pytest.approx(90.0)
    with pytest.raises(ValueError, match="held"):
        w = FieldWorld()
        w.contact._hold_joint = object()  # as if held
        w.set_contact(robot_restitution=0.5)
