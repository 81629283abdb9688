"""The ERS-7's outer shape as the field simulation needs it: collision volumes, mass centre, IR mount.

These are robot numbers that ``ers7.spec`` does not hold because no public source gives them;
every value here is a modelling assumption, sized from photographs and the published joint
geometry.  They live in ``fieldsim`` (not ``ers7.spec``) because only the simulated world uses
them -- the runtime must never depend on them.  Body frame as in :mod:`ers7.kinematics` (mm;
x forward, y left, z up, origin at the body centre); head frame: origin on the neck tilt2 (nod)
axis, x along the camera axis, z up through the top of the head.
"""

from __future__ import annotations

from ers7 import spec

#: Centre of mass in the body frame: a little ahead of the centre because of the head.
COM_BODY_MM = (10.0, 0.0, 0.0)

#: The torso's footprint in the robot's horizontal frame (x forward, y left): the chest face
#: is the front edge.  It sits low enough to meet the 84 mm ball (the chest bump).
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
#: +-half width (the front legs stand 125 mm apart; an 84 mm ball has ~20 mm either side).
POCKET_GAP_MIN_MM = -10.0
POCKET_GAP_MAX_MM = 30.0
POCKET_HALF_WIDTH_MM = 25.0
#: The chin holds the ball when it lands within this angle of the ball's top (deg from vertical).
POCKET_TOP_CONE_DEG = 45.0
#: The pinch: a chin that lands on the ball's top *beyond* its centre presses it down and back
#: towards the chest.  Up to this far in front of the chest face (gap, as for the pocket) the
#: ball is dragged back into the pocket, wedged between chin, floor and chest, instead of
#: squirting; farther out the chin cannot reach behind it and it squirts back free.
PINCH_REACH_MM = 70.0
