"""The published ERS-7 specification both sides of the bus agree on.

Numbers come from ``shared/REFERENCE.md`` (Sony's model information, Tekkotsu, rUNSWift).
Where the sources disagree, the choice made here is stated next to the value; this module is
the one place those choices live.  Angles are radians, lengths millimetres, times seconds.

>>> JOINT_NAMES[0], JOINT_COUNT
('lf_rotator', 15)
>>> joint_index("neck_tilt1")
12
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Motion frame of the ERS-7 (Sony, Tekkotsu, rUNSWift): one joint command per 8 ms.
TICK_S = 0.008
TICK_US = 8000
TICKS_PER_S = 125
#: OPEN-R hands the motion software a command buffer of 4 frames (32 ms), double-buffered, and
#: returns joint and sensor readings batched the same way (Sony, Tekkotsu, rUNSWift).
FRAMES_PER_BUFFER = 4
BUFFER_S = FRAMES_PER_BUFFER * TICK_S
#: Double buffering: while one buffer plays, the runtime fills the next, so the commands it
#: computes at a buffer boundary start playing one buffer (32 ms) later.
COMMAND_LEAD_BUFFERS = 1

LEGS = ("lf", "rf", "lh", "rh")  # left front, right front, left hind, right hind
LEG_JOINTS = ("rotator", "abductor", "knee")  # J1, J2, J3
HEAD_JOINTS = ("neck_tilt1", "neck_pan", "neck_tilt2")

#: Joint order used everywhere: on the bus, in arrays, in logs.
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS) + HEAD_JOINTS
JOINT_COUNT = len(JOINT_NAMES)
LEG_JOINT_COUNT = 12


def joint_index(name: str) -> int:
    """Index of a joint in :data:`JOINT_NAMES`; raises ``ValueError`` naming the valid joints."""
    try:
        return JOINT_NAMES.index(name)
    except ValueError:
        raise ValueError(f"unknown joint {name!r}; valid joints: {', '.join(JOINT_NAMES)}") from None


#: The head's joints in :data:`JOINT_NAMES` (12, 13, 14): the one home of these indices
NECK_TILT1, NECK_PAN, NECK_TILT2 = (JOINT_NAMES.index(n) for n in HEAD_JOINTS)
#: the three head joints as one slice of a 15-joint array: ``q[HEAD]`` is (tilt1, pan, tilt2)
HEAD = slice(NECK_TILT1, NECK_TILT2 + 1)


@dataclass(frozen=True)
class JointSpec:
    """Software limits and Sony's recommended maximum speed of one joint."""

    name: str
    min_rad: float
    max_rad: float
    max_speed_rad_s: float

    def __post_init__(self) -> None:
        if not self.min_rad < self.max_rad:
            raise ValueError(f"joint {self.name}: min {self.min_rad} must be below max {self.max_rad}")
        if self.max_speed_rad_s <= 0:
            raise ValueError(f"joint {self.name}: max speed {self.max_speed_rad_s} must be positive")


def _deg(lo: float, hi: float) -> tuple[float, float]:
    return math.radians(lo), math.radians(hi)


def _leg_specs(leg: str) -> list[JointSpec]:
    # J1 limits: Tekkotsu and rUNSWift split by front/rear (Sony splits by left/right); we
    # follow TK/RU: front (-115, 130), hind (-130, 115) degrees.
    j1 = _deg(-115, 130) if leg.endswith("f") else _deg(-130, 115)
    return [
        JointSpec(f"{leg}_rotator", *j1, 4.865),
        # J2: Sony tightens the lower bound to about 0 as |J1| grows; modelled as the fixed range.
        JointSpec(f"{leg}_abductor", *_deg(-10, 88), 5.280),
        # J3: Sony/TK (-25, 122); rUNSWift allows 125.
        JointSpec(f"{leg}_knee", *_deg(-25, 122), 5.280),
    ]


JOINTS: tuple[JointSpec, ...] = tuple(
    [s for leg in LEGS for s in _leg_specs(leg)]
    + [
        JointSpec("neck_tilt1", *_deg(-75, 0), 3.185),
        JointSpec("neck_pan", *_deg(-88, 88), 10.057),
        # tilt2 is (5, 45) while tilt1 is in (-75, -39); modelled as the wider fixed range.
        JointSpec("neck_tilt2", *_deg(-15, 45), 5.781),
    ]
)
assert tuple(j.name for j in JOINTS) == JOINT_NAMES

JOINT_MIN_RAD = tuple(j.min_rad for j in JOINTS)
JOINT_MAX_RAD = tuple(j.max_rad for j in JOINTS)
JOINT_MAX_SPEED_RAD_S = tuple(j.max_speed_rad_s for j in JOINTS)

# --- geometry (mm, body frame: x forward, y left, z up, origin at the body centre) ---------
#: Shoulder/hip J1 axes are +-65 mm fore and aft of the centre (TK, RU, Sony agree).
HIP_X_MM = 65.0
#: Left-right spacing of the leg joints: TK 125, RU 134.4 -- we use Tekkotsu's 125.
HIP_Y_MM = 62.5
UPPER_LEG_MM = 69.5
KNEE_OFFSET_MM = 9.0
#: Lower legs: the rUNSWift pad vectors (knee to foot pad centre), the geometry its walk used.
FRONT_LOWER_LEG_MM = (28.3, 71.5)  # (forward, down) at knee = 0, length 76.9
HIND_LOWER_LEG_MM = (21.3, 76.5)  # length 79.4
FOOT_DIAMETER_MM = 23.4
NECK_TILT1_AXIS_MM = (67.5, 0.0, 19.5)
NECK_LENGTH_MM = 80.0
CAMERA_FROM_TILT2_MM = (81.06, 14.6)  # forward, up
#: The chest IR's acceptance point and beam (body frame).  Sony's model information, A.3
#: "Direction of distance sensors" (p.18, chest side view): the beam points 30 deg below the body's
#: horizontal, the acceptance point 35.5 + 12 = 47.5 mm along the beam from the neck tilt1 axis
#: and 1 mm above it.  From the tilt1 axis at (67.5, 19.5): x = 67.5 + 47.5 cos 30 + 1 sin 30 =
#: 109.14, z = 19.5 - 47.5 sin 30 + 1 cos 30 = -3.38 -- exactly Tekkotsu's ``ERS-7.kin`` chest
#: chain (d = -3.38397, r = 109.13621, alpha 90 deg, then theta 60 deg and alpha 90 deg: the
#: final z axis, the range axis, is (cos 30, 0, -sin 30)).  Until issue 28 this said 60 deg, the
#: kin file's theta read as the beam's angle.
CHEST_IR_X_MM = 109.136
CHEST_IR_Z_MM = -3.384
CHEST_IR_DOWN_RAD = math.radians(30.0)
#: Body mass: no public source; the commonly quoted 1.6 kg is a modelling assumption.
BODY_MASS_KG = 1.6

# --- sensors -------------------------------------------------------------------------------
GRAVITY_M_S2 = 9.80665
GRAVITY_MM_S2 = GRAVITY_M_S2 * 1000.0  # the field world's unit system (mm, s)
ACCEL_RANGE_M_S2 = 2.0 * GRAVITY_M_S2  # +-2 g (Sony)
HEAD_NEAR_IR_RANGE_MM = (50.0, 500.0)
HEAD_FAR_IR_RANGE_MM = (200.0, 1500.0)
CHEST_IR_RANGE_MM = (100.0, 900.0)
CAMERA_WIDTH_PX = 208
CAMERA_HEIGHT_PX = 160
CAMERA_FOV_H_RAD = math.radians(56.9)
CAMERA_FOV_V_RAD = math.radians(45.2)
CAMERA_FPS = 30
