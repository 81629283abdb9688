"""A pymunk body's pose and velocity read and set by Chipmunk's own calls, for the physics step.

pymunk's ``Body.position``, ``velocity``, ``angle`` and their setters each pass through two or
three Python layers (its typing mixin's ``__setattr__``, the property, an ``assert``, a
``Vec2d`` named tuple) around one C call: ~1 us each, ~80 of them a 32 ms command buffer in the
acquisition trial (issue 10).  These functions make the same C call (``cpBodyGetPosition`` and
the rest, on the body's ``_body`` handle) and return plain tuples and floats, so every value is
the one pymunk's property gives (``tests/fieldsim/test_chipmunk.py`` holds them equal).

``_body`` and ``pymunk._chipmunk_cffi.lib`` are pymunk's internals (stable from pymunk 6 to 7);
where they are missing the functions fall back to the public properties (``DIRECT`` False).
"""

from __future__ import annotations

import pymunk

try:
    from pymunk._chipmunk_cffi import lib as _lib

    _probe = pymunk.Body(1.0, 1.0)
    _lib.cpBodySetPosition(_probe._body, (1.5, -2.0))
    DIRECT = tuple(_probe.position) == (1.5, -2.0)
    del _probe
except (ImportError, AttributeError, TypeError):  # pragma: no cover -- another pymunk's layout
    DIRECT = False



class Public:
    """The same functions through pymunk's public properties: the fallback (and the tests'
    reference)."""

    @staticmethod
    def position(body):
        return tuple(body.position)

    @staticmethod
    def set_position(body, x, y):
        body.position = (x, y)

    @staticmethod
    def velocity(body):
        return tuple(body.velocity)

    @staticmethod
    def set_velocity(body, vx, vy):
        body.velocity = (vx, vy)

    @staticmethod
    def angle(body):
        return body.angle

    @staticmethod
    def set_angular_velocity(body, w):
        body.angular_velocity = w

    @staticmethod
    def set_circle_offset(circle, x, y):
        circle.unsafe_set_offset((x, y))


if DIRECT:
    _get_position, _set_position = _lib.cpBodyGetPosition, _lib.cpBodySetPosition
    _get_velocity, _set_velocity = _lib.cpBodyGetVelocity, _lib.cpBodySetVelocity
    _get_angle, _set_angular_velocity = _lib.cpBodyGetAngle, _lib.cpBodySetAngularVelocity
    _set_circle_offset = _lib.cpCircleShapeSetOffset

    def position(body: pymunk.Body) -> tuple[float, float]:
        """``body.position`` (mm) as a plain tuple."""
        v = _get_position(body._body)
        return (v.x, v.y)

    def set_position(body: pymunk.Body, x: float, y: float) -> None:
        _set_position(body._body, (x, y))

    def velocity(body: pymunk.Body) -> tuple[float, float]:
        """``body.velocity`` (mm/s) as a plain tuple."""
        v = _get_velocity(body._body)
        return (v.x, v.y)

    def set_velocity(body: pymunk.Body, vx: float, vy: float) -> None:
        _set_velocity(body._body, (vx, vy))

    def angle(body: pymunk.Body) -> float:
        """``body.angle`` (rad)."""
        return _get_angle(body._body)

    def set_angular_velocity(body: pymunk.Body, w: float) -> None:
        _set_angular_velocity(body._body, w)

    def set_circle_offset(circle: pymunk.Circle, x: float, y: float) -> None:
        """``circle.unsafe_set_offset((x, y))``."""
        _set_circle_offset(circle._shape, (x, y))
else:  # pragma: no cover -- another pymunk's layout
    position, set_position, velocity, set_velocity = (Public.position, Public.set_position, Public.velocity,
                                                      Public.set_velocity)
    angle, set_angular_velocity, set_circle_offset = Public.angle, Public.set_angular_velocity, Public.set_circle_offset
