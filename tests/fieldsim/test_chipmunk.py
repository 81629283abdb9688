"""fieldsim.chipmunk: Chipmunk's own calls give exactly the values pymunk's properties give."""

import math

import numpy as np
import pymunk
import pytest

from fieldsim import chipmunk as cp


def _bodies(seed: int = 3):
    rng = np.random.default_rng(seed)
    space = pymunk.Space()
    out = []
    for _ in range(20):
        b = pymunk.Body(1.0, 10.0)
        b.position = tuple(rng.normal(0.0, 1e3, 2))
        b.angle = float(rng.uniform(-10.0, 10.0))
        b.velocity = tuple(rng.normal(0.0, 300.0, 2))
        b.angular_velocity = float(rng.normal(0.0, 2.0))
        space.add(b, pymunk.Circle(b, 5.0))
        out.append(b)
    for _ in range(7):  # values moved by the solver, not only as set
        space.step(0.008)
    return out


def test_the_direct_path_is_taken_on_this_pymunk():
    assert cp.DIRECT, f"pymunk {pymunk.version}: fieldsim.chipmunk fell back to the properties"


@pytest.mark.parametrize("api", [cp, cp.Public], ids=["direct", "public"])
def test_getters_equal_the_properties_bit_for_bit(api):
    for b in _bodies():
        assert api.position(b) == tuple(b.position)
        assert api.velocity(b) == tuple(b.velocity)
        assert api.angle(b) == b.angle
        assert all(type(v) is float for v in api.position(b) + api.velocity(b) + (api.angle(b),))


@pytest.mark.parametrize("api", [cp, cp.Public], ids=["direct", "public"])
def test_setters_do_what_the_properties_do(api):
    a, b = _bodies(5)[:2]
    for x, y in ((1.25, -3.5), (-0.0, 1e-300), (math.pi, -1e9)):
        api.set_position(a, x, y)
        b.position = (x, y)
        api.set_velocity(a, y, x)
        b.velocity = (y, x)
        api.set_angular_velocity(a, x)
        b.angular_velocity = x
        assert tuple(a.position) == tuple(b.position) == (x, y)
        assert tuple(a.velocity) == tuple(b.velocity) == (y, x)
        assert a.angular_velocity == b.angular_velocity == x


@pytest.mark.parametrize("api", [cp, cp.Public], ids=["direct", "public"])
def test_circle_offset(api):
    body = pymunk.Body(1.0, 1.0)
    c1, c2 = pymunk.Circle(body, 3.0, (0.0, 0.0)), pymunk.Circle(body, 3.0, (0.0, 0.0))
    api.set_circle_offset(c1, 150.25, -2.5)
    c2.unsafe_set_offset((150.25, -2.5))
    assert tuple(c1.offset) == tuple(c2.offset) == (150.25, -2.5)
