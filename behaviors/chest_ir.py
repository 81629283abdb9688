"""Where the chest IR's ray meets the floor, and the body's pitch, from the robot's own leg angles.

The acquisition trial's ``chest_ir`` capture sensor reads "near" below a threshold; from some
stances the floor itself lies nearer than that along the ray, and then a near reading is no
evidence of a ball.  :func:`chest_ir_floor_mm` is the robot's estimate of that floor distance.
"""

from __future__ import annotations

import math

from ers7 import kinematics, spec


def body_pitch_rad(leg_angles_rad) -> float:
    """The body's pitch (rad, positive nose down) over the plane of the feet, from the measured
    leg angles (the robot's own estimate: forward kinematics on nominal geometry)."""
    _, a, _ = kinematics.ground_plane(kinematics.foot_positions_mm(leg_angles_rad))
    return math.atan(a)


def chest_ir_floor_mm(leg_angles_rad) -> float | None:
    """Where the chest IR's ray meets the floor (mm along the ray), from the measured leg angles.

    The robot's own estimate: the feet (forward kinematics) define the floor; the sensor sits at
    (``spec.CHEST_IR_X_MM``, ``spec.CHEST_IR_Z_MM``) in the body frame, aimed
    ``CHEST_IR_DOWN_RAD`` below the body's x axis (Sony's model information p.18, Tekkotsu's
    ``ERS-7.kin``).  None when the ray does not reach the floor.
    """
    feet = kinematics.foot_positions_mm(leg_angles_rad)
    c, a, _ = kinematics.ground_plane(feet)
    floor_c = c - spec.FOOT_DIAMETER_MM / 2  # pad centres sit a pad radius above the floor
    dx, dz = math.cos(spec.CHEST_IR_DOWN_RAD), -math.sin(spec.CHEST_IR_DOWN_RAD)
    den = dz - a * dx
    if den >= 0:
        return None
    t = (floor_c + a * spec.CHEST_IR_X_MM - spec.CHEST_IR_Z_MM) / den
    return t if t > 0 else None
