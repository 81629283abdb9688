"""The learned acquisition policies: seed 001's four parameters and seed 000's five.

Plain frozen values (units in the names) with the seeds' tables as constructors and
``to_dict`` / ``from_dict`` for the learner and the scenario files; the trial that uses them is
:mod:`behaviors.acquire`.  Each checks itself on construction and raises ``ConfigError``
naming a bad value.

>>> AcquisitionPolicy5.seed000_initial().turn_cutoff_or(45.0)
90.0
>>> AcquisitionPolicy4.seed001_initial().turn_cutoff_or(45.0)
45.0
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from ers7.errors import ConfigError
from ers7.validation import check_fields


@dataclass(frozen=True)
class AcquisitionPolicy4:
    """Seed 001's four acquisition parameters (no ``turn_cutoff``).

    ``slowdown_dist_mm``: ball distance where slowing down begins; ``slowdown_factor`` in [0, 1]
    multiplies the max speed inside it; ``capture_angle_deg``: largest |ball bearing| at which the
    capture may begin; ``capture_dist_mm``: ball distance at which it begins.  Bounds are ours
    (wide enough for every value in the seeds' tables).  Raises ``ConfigError`` naming a bad value.
    """

    slowdown_dist_mm: float
    slowdown_factor: float
    capture_angle_deg: float
    capture_dist_mm: float

    def __post_init__(self) -> None:
        # 0 is a valid (if useless) value of each: never slow down to a crawl, never capture, ...;
        # the learner's spaces include it, and a learning run may try it (it scores 0)
        check_fields(self, ("slowdown_dist_mm",), lo=0.0, hi=2000.0)
        check_fields(self, ("slowdown_factor",), lo=0.0, hi=1.0)
        check_fields(self, ("capture_angle_deg",), lo=0.0, hi=90.0)
        check_fields(self, ("capture_dist_mm",), lo=0.0, hi=1000.0)

    @classmethod
    def seed001_initial(cls) -> "AcquisitionPolicy4":
        """Seed 001 Table II, "Initial": 200 mm, 0.7, 15 deg, 110 mm."""
        return cls(200.0, 0.7, 15.0, 110.0)

    def turn_cutoff_or(self, default_deg: float) -> float:
        return default_deg

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "AcquisitionPolicy4":
        names = [f.name for f in fields(cls)]
        if set(d) != set(names):
            raise ConfigError(f"{cls.__name__}.from_dict: keys {sorted(d)}; expected {names}")
        return cls(**d)


@dataclass(frozen=True)
class AcquisitionPolicy5:
    """Seed 000's five acquisition parameters: seed 001's four plus ``turn_cutoff_deg``, the
    |ball bearing| above which the robot turns in place instead of walking to the ball."""

    slowdown_dist_mm: float
    slowdown_factor: float
    capture_angle_deg: float
    capture_dist_mm: float
    turn_cutoff_deg: float

    def __post_init__(self) -> None:
        AcquisitionPolicy4.__post_init__(self)
        check_fields(self, ("turn_cutoff_deg",), lo=0.0, hi=180.0)

    @classmethod
    def seed000_initial(cls) -> "AcquisitionPolicy5":
        """Seed 000 Table 3, "Initial": 200 mm, 0.8, 15 deg, 110 mm, 90 deg (:data:`SEED000_INITIAL`)."""
        return SEED000_INITIAL

    @classmethod
    def seed000_learned_gait_a(cls) -> "AcquisitionPolicy5":
        """A seed 000 Table 3 learned policy (the one issue 5 quotes): 193, 1, 32, 155, 80."""
        return cls(193.0, 1.0, 32.0, 155.0, 80.0)

    def turn_cutoff_or(self, default_deg: float) -> float:
        return self.turn_cutoff_deg

    to_dict = AcquisitionPolicy4.to_dict
    from_dict = classmethod(AcquisitionPolicy4.from_dict.__func__)


AcquisitionPolicy = AcquisitionPolicy4 | AcquisitionPolicy5

#: Seed 000 Table 3, "Initial": the hand-tuned policy every acquisition run starts from (the one home
#: of these five numbers; scenarios, tasks, benches and spaces take them from here)
SEED000_INITIAL = AcquisitionPolicy5(slowdown_dist_mm=200.0, slowdown_factor=0.8, capture_angle_deg=15.0,
                                     capture_dist_mm=110.0, turn_cutoff_deg=90.0)
