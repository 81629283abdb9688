"""The body-model correction behind the landscape: feet push on the floor but cannot pull on it."""

from __future__ import annotations

from ers7 import spec
from fieldsim.body import BodyModel
from tests.fieldsim.trot import Trot, stand_angles

DT = spec.TICK_S


def _retracted(drop_mm: float):
    """The test trot's stand posture with every foot ``drop_mm`` closer to the body."""
    t = Trot()
    return stand_angles(Trot(front_height_mm=t.front_height_mm - drop_mm,
                             rear_height_mm=t.rear_height_mm - drop_mm))


def test_retracting_legs_never_pull_the_body_down_faster_than_gravity_and_bear_no_weight():
    body = BodyModel()
    body.step(_retracted(0.0), DT)
    h = [body.height_mm]
    # retract all four legs by 3 mm per tick (375 mm/s, the Fig 7 swing's lift-off rate)
    for k in range(1, 6):
        s = body.step(_retracted(3.0 * k), DT)
        h.append(s.height_mm)
        assert s.airborne and s.contacts == (False, False, False, False)
    # second differences of the height: never more downward than free fall
    for a, b, c in zip(h, h[1:], h[2:]):
        assert (c - 2 * b + a) / DT ** 2 >= -spec.GRAVITY_MM_S2 * 1.001
    for _ in range(40):  # it falls onto the retracted legs and stands on all four again
        s = body.step(_retracted(15.0), DT)
    assert not s.airborne and all(s.contacts)
    assert s.accel_m_s2[2] > 0.9 * spec.GRAVITY_M_S2   # standing: the accelerometer reads 1 g up


def test_slowly_lowered_body_stays_supported():
    body = BodyModel()
    body.step(_retracted(0.0), DT)
    for k in range(1, 30):  # 0.1 mm per tick (12 mm/s): much slower than free fall
        s = body.step(_retracted(0.1 * k), DT)
        assert not s.airborne and all(s.contacts)
