"""The ERS-7's outer shape as the field simulation needs it: collision volumes, mass centre, IR mount.

These are robot numbers that ``ers7.spec`` does not hold: the simulated world's collision
shapes.  Each says where it comes from -- Sony's model information drawings (the side and front
views, p.3, read off the PDF's vector paths at 0.6415 pt/mm, scaled by its 130 mm J1-to-J1
dimension) where they give it, else a modelling assumption with its range (``docs/sensing.md``,
"Contact geometry and the chest IR").  They live in ``fieldsim`` (not ``ers7.spec``) because only the simulated world uses
them -- the runtime must never depend on them.  Body frame as in :mod:`ers7.kinematics` (mm;
x forward, y left, z up, origin at the body centre); head frame: origin on the neck tilt2 (nod)
axis, x along the camera axis, z up through the top of the head.
"""

from __future__ import annotations

from dataclasses import dataclass

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_fields

#: Centre of mass in the body frame: a little ahead of the centre because of the head.
COM_BODY_MM = (10.0, 0.0, 0.0)

#: The torso's footprint in the robot's horizontal frame (x forward, y left): the chest face
#: is the front edge.  It sits low enough to meet the 84 mm ball (the chest bump).  The front
#: edge is where an 84 mm ball's centre stops, less its radius: Sony's side view (p.3) puts the
#: chest's front 115 mm ahead of the centre at the body axis, sweeping back to 99 mm 35 mm below
#: it and 82 mm 50 mm below; on the five gaits' stances (pitch 11-16 deg nose down, centre
#: 92-100 mm up) a ball touching that profile has its centre 143.5-148.5 mm ahead, so 101.5-106.5.
TORSO_FRONT_MM = 105.0
TORSO_REAR_MM = -125.0
TORSO_HALF_WIDTH_MM = 55.0

#: Head collision volume: a capsule (segment + radius) in the head frame.  Its underside is the
#: chin; the nose end holds the camera (spec.CAMERA_FROM_TILT2_MM lies inside the front cap).
HEAD_CAPSULE_A_MM = (10.0, 0.0, -5.0)
HEAD_CAPSULE_B_MM = (70.0, 0.0, -5.0)
HEAD_RADIUS_MM = 28.0
#: Radius of the head's planar circle that walls stop (centred on the capsule's midpoint).
HEAD_WALL_RADIUS_MM = 40.0

#: Front feet with the lower leg's thickness, as spheres that push the ball.
FRONT_FOOT_PUSH_RADIUS_MM = spec.FOOT_DIAMETER_MM / 2 + 6.0

#: The capture pocket under the chin, for the ball's centre in the robot's horizontal frame:
#: forward of the chest face by [min, max] (0 = ball touching the chest), laterally within
#: +-half width.  Assumptions, each with a sensitivity sweep (``lab/bench/contact_sweep.py``):
#: min -10 (the chest's curvature and pymunk's overlap let the centre sit up to ~5-10 mm inside
#: the planar edge; range -15..0); max 30 (held = wedged against the chest under the chin; the
#: chin's lowest point is over the ball's top at gaps 45-55 mm on the gaits' stances, so a hold
#: farther out has nothing behind the ball; range 10..45); half width 25 (Sony's front view puts
#: the front legs' inner faces +-45 mm from the midline, so a centred 84 mm ball has 3 mm either
#: side there, more with the gaits' feet spread 30-50 mm outward; range 15..35).
POCKET_GAP_MIN_MM = -10.0
POCKET_GAP_MAX_MM = 30.0
POCKET_HALF_WIDTH_MM = 25.0
#: The chin holds the ball when it lands within this angle of the ball's top (deg from vertical).
POCKET_TOP_CONE_DEG = 45.0
#: The pinch: a chin that lands on the ball's top *beyond* its centre presses it down and back
#: towards the chest.  Up to this far in front of the chest face (gap, as for the pocket) the
#: ball is dragged back into the pocket, wedged between chin, floor and chest, instead of
#: squirting; farther out the chin cannot reach behind it and it squirts back free.  An
#: assumption (range 30..90): the capture's descent first touches the ball ahead of its centre
#: only for gaps below 45-55 mm on the gaits' stances, so values above ~55 act as ~55.
PINCH_REACH_MM = 70.0


@dataclass(frozen=True)
class ContactGeometry:
    """The contact values above as one value (mm, robot's horizontal frame), so a world can be
    built -- or a sensitivity sweep run -- with one of them changed.  Defaults: the module's
    constants.  Raises ``ConfigError`` naming a bad value."""

    torso_front_mm: float = TORSO_FRONT_MM
    pocket_gap_min_mm: float = POCKET_GAP_MIN_MM
    pocket_gap_max_mm: float = POCKET_GAP_MAX_MM
    pocket_half_width_mm: float = POCKET_HALF_WIDTH_MM
    pinch_reach_mm: float = PINCH_REACH_MM

    def __post_init__(self) -> None:
        check_fields(self, ("torso_front_mm",), lo=60.0, hi=160.0)
        check_fields(self, ("pocket_gap_min_mm", "pocket_gap_max_mm", "pinch_reach_mm"), lo=-40.0, hi=150.0)
        check_fields(self, ("pocket_half_width_mm",), lo=0.0, hi=80.0)
        if not self.pocket_gap_min_mm < self.pocket_gap_max_mm:
            raise ConfigError(f"ContactGeometry.pocket_gap_min_mm = {self.pocket_gap_min_mm!r} must be below "
                              f"pocket_gap_max_mm = {self.pocket_gap_max_mm!r}")
