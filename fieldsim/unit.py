"""One ERS-7 of a team's pool, as the world knows it: how its camera renders colour and how its
body departs from the nominal drawings.

Real Aibos differed robot to robot: rUNSWift kept a linear colour shift per robot (by MAC
address) and calibrated one colour table for all of them, and every robot's camera sat a little
off its drawing.  The onboard software (``runtime``, ``vision``, ``behaviors``) never sees a
:class:`RobotUnit`: it runs on ``ers7.spec``'s nominal values and its own calibration.  Only the
world side (``fieldsim``) renders and moves with the unit's true values.

A unit is drawn from its id alone, never from a run's seed: robot 3 is the same robot in every
trial and every run.  ``error_scale`` multiplies every departure from the ideal (the sourced
magnitudes are scale 1; 0 is the ideal robot); it is the one free scale of the sensing
mechanism, fitted once (:data:`FITTED_ERROR_SCALE`, the default; ``docs/sensing.md``, "The one
fit").

>>> int(RobotUnit(unit_id=2).unit_rng("colour").integers(1000)) == int(RobotUnit(2).unit_rng("colour").integers(1000))
True
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from ers7.validation import check_fields, check_integer

#: the robot the shipped colour table was calibrated on (``vision/default.ctab``)
CALIBRATION_UNIT = 0
#: The one fitted scale of the sensing errors (issue 28 item 6, ``ers7 fit-sensing``): seed 000's
#: initial policy on its hand-tuned gait (ours: ``kohl_stone_initial``) captured 36 % (its
#: footnote 2).  Grid 0, 0.5, 1, 1.25, 1.5, 1.75, 2, 2.5, 3 on unit 1, 96 trials each, a colour
#: table calibrated on unit 0 at each scale: 96, 90, 93, 65, 55, 41, 38, 59, 0 %; 2 is the grid
#: value nearest 36 % (38 %, Wilson 28-47 %).  Record: ``benchmarks/sensing_fit/``, ``docs/sensing.md``.
FITTED_ERROR_SCALE = 2.0
#: the robot a scenario runs on unless it names one: not the calibration robot, as on a team
#: whose one table served four robots (assumption: the typical robot is not the table's)
DEFAULT_UNIT = 1


@dataclass(frozen=True)
class RobotUnit:
    """Which robot (``unit_id`` >= 0) and how far every error is scaled (``error_scale`` >= 0).
    Raises ``ConfigError`` naming a bad value."""

    unit_id: int = DEFAULT_UNIT
    error_scale: float = FITTED_ERROR_SCALE

    def __post_init__(self) -> None:
        check_integer("RobotUnit", "unit_id", self.unit_id, lo=0)
        check_fields(self, ("error_scale",), lo=0.0, hi=5.0)

    def unit_rng(self, part: str) -> np.random.Generator:
        """The generator of one part of this robot (``"colour"``, ``"body"``, ...): fixed by the
        unit's id and the part's name, independent of every run seed and of the other parts."""
        return np.random.default_rng([0xE857, int(self.unit_id), zlib.crc32(part.encode())])
