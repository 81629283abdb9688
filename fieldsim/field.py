"""The RoboCup 2004 four-legged field: geometry as data, and its pymunk static shapes plus the ball.

Field frame (mm): origin at the centre spot, x along the long axis towards the **yellow** goal,
y to the left when looking towards it, z up from the carpet.  Everything a camera renderer needs
(colours, heights, line widths) is in :class:`FieldGeometry`; :class:`Field` turns the solid
parts into pymunk static shapes and owns the ball.  The layout choices and the values that are
modelling assumptions are listed in ``docs/field.md``.

>>> f = Field()
>>> round(f.ball.radius_mm), f.physics_dt_s
(42, 0.008)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_fields, check_integer, check_number

from . import chipmunk as cp

#: RGB colours (0-255) of the field's colour classes, for the renderer.
COLOURS: dict[str, tuple[int, int, int]] = {
    "carpet": (30, 130, 60),
    "white": (245, 245, 245),
    "yellow": (245, 210, 20),
    "sky_blue": (90, 175, 230),
    "pink": (250, 100, 180),
    "orange": (255, 120, 20),
}

# pymunk collision categories (bit masks): what collides with what.
CAT_WALL = 0b0001
CAT_BALL = 0b0010
CAT_ROBOT = 0b0100
CAT_HEAD = 0b1000


#: How far (s) a physics step may be off the rate it names and still be that rate (float rounding).
DT_TOLERANCE_S = 1e-9


def check_physics_dt(dt_s: float, tick_s: float = spec.TICK_S) -> int:
    """Physics steps per motion tick (both in s); raises ``ConfigError`` naming ``dt_s`` unless
    it divides the tick to within ``DT_TOLERANCE_S``."""
    check_number("physics", "dt_s", dt_s, lo=0.0, lo_open=True)
    n = round(tick_s / dt_s)
    if n < 1 or abs(n * dt_s - tick_s) > DT_TOLERANCE_S:
        raise ConfigError(f"physics.dt_s = {dt_s!r}: must divide the {tick_s} s motion tick exactly")
    return n


# --- geometry as data -------------------------------------------------------------------------

@dataclass(frozen=True)
class Prism:
    """A vertical solid: a convex floor polygon (mm, counter-clockwise) from z_min to z_max."""

    name: str
    colour: str
    polygon_mm: tuple[tuple[float, float], ...]
    z_min_mm: float
    z_max_mm: float


@dataclass(frozen=True)
class Band:
    colour: str
    z_min_mm: float
    z_max_mm: float


@dataclass(frozen=True)
class Beacon:
    """A colour-banded cylinder standing on the floor; bands listed bottom to top."""

    name: str
    centre_mm: tuple[float, float]
    radius_mm: float
    bands: tuple[Band, ...]


@dataclass(frozen=True)
class FloorSegment:
    """A painted straight line on the carpet (centre line from a to b)."""

    a_mm: tuple[float, float]
    b_mm: tuple[float, float]
    width_mm: float
    colour: str = "white"


@dataclass(frozen=True)
class FloorCircle:
    """A painted circle on the carpet (radius to the line's centre)."""

    centre_mm: tuple[float, float]
    radius_mm: float
    width_mm: float
    colour: str = "white"


@dataclass(frozen=True)
class FieldSpec:
    """The field's dimensions (mm).  Defaults: RoboCup 2004 (RU pre-2005 values, R04 lines).

    Raises ``ConfigError`` for non-positive sizes or a goal wider than the end wall.
    """

    length_mm: float = 4400.0  # inside the end walls
    width_mm: float = 2900.0  # inside the side walls
    wall_thickness_mm: float = 100.0
    # REFERENCE (R04, RU): "walls 10 cm thick; the outer wall 30 cm high".  We read the 30 cm as
    # the outer barrier and model the field border at 10 cm: behind 30 cm walls the lower band of
    # every beacon (200-300 mm) is hidden from a camera that never rises above ~250 mm, yet the
    # seeds' robots told beacons apart by which band is on top.  A modelling choice.
    wall_height_mm: float = 100.0
    #: Corner triangles: legs along each wall.  RU gives "corner width 50 cm incl. 2 x wall";
    #: we read that as 50 cm less two 10 cm walls = 300 mm legs (a modelling assumption).
    corner_leg_mm: float = 300.0
    goal_width_mm: float = 600.0
    goal_depth_mm: float = 300.0
    goal_height_mm: float = 300.0
    goal_wall_mm: float = 20.0  # thickness of the goal's side and back walls (assumption)
    goal_box_width_mm: float = 1000.0  # across the field (y)
    goal_box_depth_mm: float = 500.0  # into the field from the end wall (x)
    line_width_mm: float = 25.0
    centre_circle_diameter_mm: float = 300.0
    beacon_x_mm: float = 1350.0  # from the halfway line (2005 value; 2004 not found)
    beacon_outside_mm: float = 150.0  # beacon centre beyond the side wall's inside face
    beacon_radius_mm: float = 50.0
    beacon_band_mm: float = 100.0  # two bands, the upper one's top at 400 mm
    beacon_top_mm: float = 400.0

    def __post_init__(self) -> None:
        check_fields(self, ("length_mm", "width_mm", "wall_thickness_mm", "wall_height_mm",
                            "goal_width_mm", "goal_depth_mm", "goal_height_mm", "goal_wall_mm",
                            "line_width_mm", "centre_circle_diameter_mm", "beacon_radius_mm",
                            "beacon_band_mm", "beacon_top_mm"), lo=0.0, lo_open=True)
        # two corners' legs must fit along the shorter wall
        check_fields(self, ("corner_leg_mm",), lo=0.0, hi=min(self.length_mm, self.width_mm) / 2,
                     hi_open=True)
        if self.goal_width_mm >= self.width_mm - 2 * self.corner_leg_mm:
            raise ConfigError(f"FieldSpec.goal_width_mm = {self.goal_width_mm!r}: does not fit the end wall "
                              f"(must be < {self.width_mm - 2 * self.corner_leg_mm:g})")
        if 2 * self.beacon_band_mm > self.beacon_top_mm:
            raise ConfigError(f"FieldSpec.beacon_band_mm = {self.beacon_band_mm!r}: two bands do not fit "
                              f"under beacon_top_mm = {self.beacon_top_mm!r}")

    @property
    def half_length_mm(self) -> float:
        return self.length_mm / 2

    @property
    def half_width_mm(self) -> float:
        return self.width_mm / 2


def _box(x0: float, y0: float, x1: float, y1: float) -> tuple[tuple[float, float], ...]:
    xa, xb, ya, yb = min(x0, x1), max(x0, x1), min(y0, y1), max(y0, y1)
    return ((xa, ya), (xb, ya), (xb, yb), (xa, yb))


@dataclass(frozen=True)
class FieldGeometry:
    """Everything on the field as data: solids, beacons, painted lines, carpet and colours.

    Beacon layout (our choice; the 2004 positions were not found): four beacons, 1350 mm either
    side of the halfway line, centred 150 mm beyond the side walls' inside faces (so they stand
    just outside the walls).  On the yellow half the bands are pink and yellow, on the sky-blue
    half pink and sky blue; on the left side (+y) pink is on top, on the right side it is below.
    """

    spec: FieldSpec
    solids: tuple[Prism, ...]
    beacons: tuple[Beacon, ...]
    lines: tuple[FloorSegment, ...]
    circles: tuple[FloorCircle, ...]
    carpet_mm: tuple[tuple[float, float], ...]
    colours: dict = field(default_factory=lambda: dict(COLOURS))

    @classmethod
    def build(cls, s: FieldSpec = FieldSpec()) -> "FieldGeometry":
        hl, hw, t, h = s.half_length_mm, s.half_width_mm, s.wall_thickness_mm, s.wall_height_mm
        gw = s.goal_width_mm / 2
        solids: list[Prism] = [
            Prism("wall_left", "white", _box(-hl - t, hw, hl + t, hw + t), 0.0, h),
            Prism("wall_right", "white", _box(-hl - t, -hw - t, hl + t, -hw), 0.0, h),
        ]
        for sx, end in ((1, "yellow"), (-1, "sky_blue")):
            x_in, x_out = sx * hl, sx * (hl + t)
            solids.append(Prism(f"wall_end_{end}_left", "white", _box(x_in, gw, x_out, hw), 0.0, h))
            solids.append(Prism(f"wall_end_{end}_right", "white", _box(x_in, -hw, x_out, -gw), 0.0, h))
            # the goal sits behind the end wall's mouth: two side walls and a back wall
            back_in, back_out = sx * (hl + s.goal_depth_mm), sx * (hl + s.goal_depth_mm + s.goal_wall_mm)
            g = s.goal_wall_mm
            solids.append(Prism(f"goal_{end}_left", end, _box(x_in, gw, back_in, gw + g), 0.0, s.goal_height_mm))
            solids.append(Prism(f"goal_{end}_right", end, _box(x_in, -gw - g, back_in, -gw), 0.0, s.goal_height_mm))
            solids.append(Prism(f"goal_{end}_back", end, _box(back_in, -gw - g, back_out, gw + g), 0.0,
                                s.goal_height_mm))
        c = s.corner_leg_mm
        if c > 0:
            for sx in (1, -1):
                for sy in (1, -1):
                    tri = [(sx * hl, sy * hw), (sx * (hl - c), sy * hw), (sx * hl, sy * (hw - c))]
                    if sx * sy < 0:  # keep counter-clockwise winding
                        tri.reverse()
                    solids.append(Prism(f"corner_{'+' if sx > 0 else '-'}x{'+' if sy > 0 else '-'}y",
                                        "white", tuple(tri), 0.0, h))
        beacons = []
        b, top = s.beacon_band_mm, s.beacon_top_mm
        for sx, goal in ((1, "yellow"), (-1, "sky_blue")):
            for sy, side in ((1, "left"), (-1, "right")):
                upper, lower = ("pink", goal) if sy > 0 else (goal, "pink")
                beacons.append(Beacon(
                    f"beacon_{goal}_{side}",
                    (sx * s.beacon_x_mm, sy * (hw + s.beacon_outside_mm)), s.beacon_radius_mm,
                    (Band("white", 0.0, top - 2 * b), Band(lower, top - 2 * b, top - b),
                     Band(upper, top - b, top))))
        bx, by = hl - s.goal_box_depth_mm, s.goal_box_width_mm / 2
        lines = [FloorSegment((0.0, -hw), (0.0, hw), s.line_width_mm)]
        for sx in (1, -1):
            lines += [FloorSegment((sx * bx, -by), (sx * bx, by), s.line_width_mm),
                      FloorSegment((sx * bx, by), (sx * hl, by), s.line_width_mm),
                      FloorSegment((sx * bx, -by), (sx * hl, -by), s.line_width_mm)]
        circles = (FloorCircle((0.0, 0.0), s.centre_circle_diameter_mm / 2, s.line_width_mm),)
        carpet = _box(-hl, -hw, hl, hw)
        return cls(s, tuple(solids), tuple(beacons), tuple(lines), circles, carpet)

    def inside(self, x_mm: float, y_mm: float, margin_mm: float = 0.0) -> bool:
        """True when (x, y) is on the carpet, at least ``margin_mm`` from walls and corners."""
        s = self.spec
        hl, hw = s.half_length_mm - margin_mm, s.half_width_mm - margin_mm
        if abs(x_mm) > hl or abs(y_mm) > hw:
            return False
        # corner cut: the line |x| + |y| = hl + hw - corner_leg, moved in by the margin
        return abs(x_mm) + abs(y_mm) <= (s.half_length_mm + s.half_width_mm - s.corner_leg_mm
                                         - margin_mm * math.sqrt(2))


# --- the ball ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class BallParams:
    """The ball (mm, kg, s).  Raises ``ConfigError`` for non-physical values.

    Modelling assumptions (no measured values found): mass 50 g (a hollow plastic ball of 84 mm);
    carpet rolling resistance as a constant deceleration of 300 mm/s^2 (rolling coefficient
    about 0.03) plus a velocity-proportional loss of 0.1 /s, so a ball kicked at 1.5 m/s rolls
    about 3 m and stops in about 4 s; restitution 0.6 off the padded walls and goals, 0.8 off
    the robot's chest.  The ball slides without spin in the plane (walls are frictionless to
    it), which is what a rolling ball does when it glances off a smooth wall.
    """

    diameter_mm: float = 84.0
    mass_kg: float = 0.05
    rolling_decel_mm_s2: float = 300.0
    drag_per_s: float = 0.1
    wall_restitution: float = 0.6
    robot_restitution: float = 0.8

    def __post_init__(self) -> None:
        check_fields(self, ("diameter_mm", "mass_kg"), lo=0.0, lo_open=True)
        check_fields(self, ("rolling_decel_mm_s2", "drag_per_s"), lo=0.0)
        check_fields(self, ("wall_restitution", "robot_restitution"), lo=0.0, hi=1.0)


class Ball:
    """The ball's pymunk body and its rolling resistance (applied after each physics step)."""

    def __init__(self, space: pymunk.Space, params: BallParams) -> None:
        self.params = params
        self.radius_mm = params.diameter_mm / 2
        # infinite moment: the planar model has no spin (see BallParams)
        self.body = pymunk.Body(params.mass_kg, math.inf)
        self.shape = pymunk.Circle(self.body, self.radius_mm)
        self.shape.elasticity = 1.0  # pymunk multiplies; the partner shape carries the value
        self.shape.friction = 0.0
        self.shape.filter = pymunk.ShapeFilter(categories=CAT_BALL, mask=CAT_WALL | CAT_ROBOT)
        space.add(self.body, self.shape)

    def roll(self, dt_s: float) -> None:
        """Slow the ball by rolling resistance over ``dt_s``; it stops rather than reverses."""
        vx, vy = cp.velocity(self.body)
        speed = math.hypot(vx, vy)
        if speed == 0.0:
            return
        loss = (self.params.rolling_decel_mm_s2 + self.params.drag_per_s * speed) * dt_s
        k = 0.0 if loss >= speed else (speed - loss) / speed
        cp.set_velocity(self.body, vx * k, vy * k)

    @property
    def position_mm(self) -> tuple[float, float]:
        return cp.position(self.body)

    @property
    def velocity_mm_s(self) -> tuple[float, float]:
        return cp.velocity(self.body)


class CarpetFriction:
    """The carpet's friction coefficient across the field: a smooth random field, fixed by a seed.

    Real carpet is not uniform (pile direction, wear along the robots' usual paths, seams): the
    value here is ``mean + sd * sqrt(2 / modes) * sum(cos(k_i . p + phi_i))``, a sum of random
    plane waves whose wave vectors are Gaussian with scale ``1 / corr_mm`` -- a stationary field
    with standard deviation ``sd`` and a Gaussian correlation of length ``corr_mm``.  Modelling
    assumption: sd 0.07 (10 % of the 0.7 carpet-rubber mean), correlation 400 mm.  Clipped to
    [0.2, 1.5].  Plain floats: the world asks once per physics step.  Raises ``ConfigError`` for
    a mean, sd, length or mode count out of range.

    >>> import numpy as np
    >>> c = CarpetFriction(np.random.default_rng(0))
    >>> 0.4 < c.mu_at(0.0, 0.0) < 1.0, c.mu_at(0.0, 0.0) == c.mu_at(0.0, 0.0)
    (True, True)
    """

    def __init__(self, rng: np.random.Generator, mean: float = 0.7, sd: float = 0.07,
                 corr_mm: float = 400.0, modes: int = 16) -> None:
        check_number("CarpetFriction", "mean", mean, lo=0.0, lo_open=True)
        check_number("CarpetFriction", "sd", sd, lo=0.0)
        check_number("CarpetFriction", "corr_mm", corr_mm, lo=0.0, lo_open=True)
        check_integer("CarpetFriction", "modes", modes, lo=1)
        self.mean, self.sd, self.corr_mm = float(mean), float(sd), float(corr_mm)
        k = rng.normal(0.0, 1.0 / corr_mm, (modes, 2))
        phi = rng.uniform(0.0, 2.0 * math.pi, modes)
        self._modes = tuple((float(a), float(b), float(c)) for (a, b), c in zip(k, phi))
        self._amp = sd * math.sqrt(2.0 / modes)

    def mu_at(self, x_mm: float, y_mm: float) -> float:
        """Friction coefficient at field point (x, y) mm."""
        cos = math.cos
        v = self.mean + self._amp * sum(cos(kx * x_mm + ky * y_mm + ph) for kx, ky, ph in self._modes)
        return 0.2 if v < 0.2 else (1.5 if v > 1.5 else v)


class Field:
    """The field's pymunk space: static walls, corners and goals, and the ball.

    pymunk units: mm, kg, s (forces in kg*mm/s^2 = mN).  ``physics_dt_s`` must divide the 8 ms
    motion tick (raises ``ConfigError``).
    """

    def __init__(self, spec_: FieldSpec = FieldSpec(), ball: BallParams = BallParams(),
                 physics_dt_s: float = spec.TICK_S) -> None:
        self.steps_per_tick = check_physics_dt(physics_dt_s)
        self.physics_dt_s = physics_dt_s
        self.geometry = FieldGeometry.build(spec_)
        self.spec = spec_
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)  # top-down plane; gravity acts in the body model
        self.space.iterations = 10
        self.wall_shapes: list[pymunk.Shape] = []
        for solid in self.geometry.solids:
            shape = pymunk.Poly(self.space.static_body, solid.polygon_mm)
            shape.elasticity = ball.wall_restitution
            shape.friction = 0.5
            shape.filter = pymunk.ShapeFilter(categories=CAT_WALL)
            self.wall_shapes.append(shape)
        self.space.add(*self.wall_shapes)
        self._height_of = {id(sh): so.z_max_mm for sh, so in zip(self.wall_shapes, self.geometry.solids)}
        self.ball = Ball(self.space, ball)
        self.ball.body.position = (0.0, 0.0)

    def step(self, dt_s: float) -> None:
        """One physics step of the space, then the ball's rolling resistance."""
        self.space.step(dt_s)
        self.ball.roll(dt_s)

    def wall_height_at(self, shape: pymunk.Shape) -> float:
        """Height (mm) of the solid a static shape belongs to."""
        return self._height_of[id(shape)]
