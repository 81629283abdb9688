"""The field map the robot's software is given: where the landmarks stand and what they look like.

The real robot's code carried such a map (rUNSWift's ``FieldDef.h``); the onboard software may not
read the simulator, so this is the robot's own copy of the field.  What a beacon *looks* like
(band height, radius) is the recogniser's (``vision.recognise.BEACON_BAND_MM``,
``BEACON_RADIUS_MM``); where the landmarks stand is here.  ``tests/runtime/
test_localisation.py`` proves it agrees with ``fieldsim.field.FieldGeometry`` (the simulator's
field), so the two cannot drift apart silently.

Field frame: origin at the field centre, x toward the yellow goal, y to the left seen from the
sky-blue goal (the side where pink is the beacons' upper band), mm.  Beacon layout is the
modelling choice of ``docs/field.md`` (2005 positions; the 2004 ones were not found).

>>> BEACONS["beacon_yellow_left"]
(1350.0, 1600.0)
>>> GOALS["goal_sky_blue"]
(-2350.0, 0.0)
"""

from __future__ import annotations

#: Inside the walls (mm): RoboCup 2004 pre-2005 values (REFERENCE, RU).
FIELD_LENGTH_MM = 4400.0
FIELD_WIDTH_MM = 2900.0
HALF_LENGTH_MM = FIELD_LENGTH_MM / 2
HALF_WIDTH_MM = FIELD_WIDTH_MM / 2
#: Corner triangles' legs along each wall (docs/field.md's reading of RU's "corner width").
CORNER_LEG_MM = 300.0
GOAL_WIDTH_MM = 600.0
GOAL_DEPTH_MM = 300.0

#: Beacons: colour-banded cylinders, 1350 mm either side of halfway, centred 150 mm beyond the
#: side walls' inside faces.
BEACON_X_MM = 1350.0
BEACON_OUTSIDE_MM = 150.0

#: Beacon axis positions (x, y) mm by name.
BEACONS: dict[str, tuple[float, float]] = {
    f"beacon_{goal}_{side}": (sx * BEACON_X_MM, sy * (HALF_WIDTH_MM + BEACON_OUTSIDE_MM))
    for sx, goal in ((1, "yellow"), (-1, "sky_blue")) for sy, side in ((1, "left"), (-1, "right"))
}
#: Goal centres (x, y) mm: the middle of each goal box behind the end wall's mouth (the point
#: the simulator's ground truth measures goals to).
GOALS: dict[str, tuple[float, float]] = {
    "goal_yellow": (HALF_LENGTH_MM + GOAL_DEPTH_MM / 2, 0.0),
    "goal_sky_blue": (-(HALF_LENGTH_MM + GOAL_DEPTH_MM / 2), 0.0),
}
#: Every landmark the recognisers name, (x, y) mm.
LANDMARKS: dict[str, tuple[float, float]] = {**BEACONS, **GOALS}


def inside(x_mm: float, y_mm: float, margin_mm: float = 0.0) -> bool:
    """True when (x, y) mm is on the carpet at least ``margin_mm`` from the walls and corners.

    >>> inside(0.0, 0.0), inside(2190.0, 1440.0)
    (True, False)
    """
    hl, hw = HALF_LENGTH_MM - margin_mm, HALF_WIDTH_MM - margin_mm
    if abs(x_mm) > hl or abs(y_mm) > hw:
        return False
    return abs(x_mm) + abs(y_mm) <= HALF_LENGTH_MM + HALF_WIDTH_MM - CORNER_LEG_MM - margin_mm * 2 ** 0.5
