"""One robot's body as built: how far its camera, head and legs depart from the nominal drawing.

The onboard software runs on ``ers7.spec``'s nominal geometry (the camera's intrinsics, its offset
from the tilt2 axis, the neck, the legs) and reads the joint sensors as they are; the world renders
and moves with a :class:`BodyTolerances`, the robot's *true* values.  The gap between the two is
the calibration error a real Aibo lived with (``docs/sensing.md``, "The robot's calibration apart
from the truth").

Each deviation is a Gaussian draw with the sigma below, clipped at ``CLIP_SIGMA`` sigmas, times the
unit's ``error_scale`` (:class:`fieldsim.unit.RobotUnit`: 0 is the nominal robot exactly, 1 the
sourced magnitudes).  Sources and assumptions, every value (95 % = 1.96 sigma):

* focal length (both axes, one lens): the teams' pinhole constants for the 208x160 image span
  184-200 px against the 192 px of Sony's field of view (REFERENCE "lens, sensor": SONY p.12,
  rUNSWift ``VisionDef.h``).  Taken as the 95 % range of one robot's true focal length:
  sigma 2 % (~4 px).  Assumption: the span mixes teams' conventions with robot scatter; range
  1-3 %.
* principal point: no source; a lens seated off the sensor's centre, sigma 2 px each axis
  (assumption, range 1-4 px).
* camera offset from the tilt2 axis (81.06 mm forward, 14.6 mm up: Sony, rUNSWift ``RobotDef.h``
  ``FACE_LENGTH``, ``CAMERA_OFFSET``): moulding and assembly, sigma 0.5 mm each (assumption,
  range 0.2-1 mm).
* camera mount angle (the module's pitch, yaw and roll in the head): no source, sigma 0.5 deg each
  (assumption, range 0.25-1 deg).
* neck length (80 mm: Sony, rUNSWift ``NECK_LENGTH``): sigma 0.5 mm (assumption, range 0.2-1 mm).
* head joint sensors: rUNSWift's "95 % confidence intervals for pan and tilt", 4 deg and 3 deg
  (``RobotDef.h`` ``PAN_95CF``, ``TILT_95CF``, "a rough estimation made on 27/05/03", ERS-210 era;
  REFERENCE "assumed ball-estimate noise"): pan sigma 4/1.96 deg, and each of the ERS-7's two tilt
  joints sigma 3/1.96 deg (assumption: the ERS-210's one tilt stands for each).  Taken as a fixed
  offset per robot (assumption: the source does not say whether it drifts per reading).  The
  servo closes its loop on its sensor, so the joint settles at the command less the offset while
  the reading shows the command (:class:`fieldsim.servo.ServoBank`'s ``sensor_offset_rad``).
* legs: the body height the robot assumes from its leg kinematics against its true stance.  No
  per-robot figure found; rUNSWift's own drawings differ from the pad vectors we use by 0.5 mm
  (front, ``KNEE_TO_PAW_FRONT`` 77.36 mm) and 3.7 mm (hind, ``KNEE_TO_PAW_REAR`` 83.14 mm), which
  is a difference of definition, not of robots.  Modelled as each lower leg's knee-to-pad length
  off by sigma 1 mm (pad rubber wear and compression; assumption, range 0.5-2 mm); the world's
  body model stands on the true legs, the robot's kinematics on the nominal ones.  The leg joints'
  sensors are taken as exact (assumption: no source, and an offset there would change the gait
  itself, not only the robot's belief).

>>> from fieldsim.unit import RobotUnit
>>> BodyTolerances.sample(RobotUnit(3, error_scale=0.0)) == BodyTolerances()
True
>>> BodyTolerances.sample(RobotUnit(3)) == BodyTolerances.sample(RobotUnit(3))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_fields

from .unit import RobotUnit

#: draws are clipped here (sigmas): no robot of the pool is wilder than this (assumption)
CLIP_SIGMA = 3.0
#: one robot's sigmas, in :meth:`BodyTolerances.sample`'s draw order (module docstring)
FOCAL_REL_SIGMA = 0.02
PRINCIPAL_PX_SIGMA = 2.0
CAMERA_OFFSET_MM_SIGMA = 0.5
MOUNT_RAD_SIGMA = math.radians(0.5)
NECK_MM_SIGMA = 0.5
HEAD_TILT_RAD_SIGMA = math.radians(3.0 / 1.96)  # rUNSWift TILT_95CF
HEAD_PAN_RAD_SIGMA = math.radians(4.0 / 1.96)  # rUNSWift PAN_95CF
LOWER_LEG_MM_SIGMA = 1.0

@dataclass(frozen=True)
class BodyTolerances:
    """A robot's true camera and body (defaults: the nominal ERS-7).  Units: px at the 208x160
    image, mm, rad; raises ``ConfigError`` naming a value out of its bounds.

    * ``focal_rel``: the true focal length is the nominal one times ``1 + focal_rel``;
    * ``cx_offset_px``, ``cy_offset_px``: the principal point off the image centre;
    * ``camera_forward_mm``, ``camera_up_mm``: the camera's offset from the tilt2 axis;
    * ``camera_pitch_rad`` (up positive), ``camera_yaw_rad`` (left positive), ``camera_roll_rad``
      (about the optical axis, right side down positive): the camera module in the head;
    * ``neck_length_mm``: tilt1 axis to tilt2 axis;
    * ``head_sensor_offset_rad``: (tilt1, pan, tilt2) reading less true angle;
    * ``lower_leg_delta_mm``: each leg's knee-to-pad length less nominal (``spec.LEGS`` order).
    """

    focal_rel: float = 0.0
    cx_offset_px: float = 0.0
    cy_offset_px: float = 0.0
    camera_forward_mm: float = spec.CAMERA_FROM_TILT2_MM[0]
    camera_up_mm: float = spec.CAMERA_FROM_TILT2_MM[1]
    camera_pitch_rad: float = 0.0
    camera_yaw_rad: float = 0.0
    camera_roll_rad: float = 0.0
    neck_length_mm: float = spec.NECK_LENGTH_MM
    head_sensor_offset_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lower_leg_delta_mm: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        check_fields(self, ("focal_rel",), lo=-0.5, hi=0.5)
        check_fields(self, ("cx_offset_px", "cy_offset_px"), lo=-40.0, hi=40.0)
        check_fields(self, ("camera_forward_mm", "neck_length_mm"), lo=0.0, lo_open=True)
        check_fields(self, ("camera_up_mm",), lo=-100.0, hi=100.0)
        check_fields(self, ("camera_pitch_rad", "camera_yaw_rad", "camera_roll_rad"), lo=-0.5, hi=0.5)
        for name, n, lim in (("head_sensor_offset_rad", 3, 0.5), ("lower_leg_delta_mm", 4, 20.0)):
            v = getattr(self, name)
            if (not isinstance(v, tuple) or len(v) != n
                    or not all(isinstance(x, (int, float)) and math.isfinite(x) and abs(x) <= lim for x in v)):
                raise ConfigError(f"BodyTolerances.{name} must be {n} finite numbers within +-{lim}, got {v!r}")

    @classmethod
    def sample(cls, unit: RobotUnit) -> "BodyTolerances":
        """This robot's true body: drawn from ``unit.unit_rng("body")`` (the same robot every run),
        every deviation times ``unit.error_scale`` (0: the nominal robot exactly)."""
        if not isinstance(unit, RobotUnit):
            raise TypeError(f"BodyTolerances.sample needs a fieldsim.unit.RobotUnit, got {type(unit).__name__}")
        if unit.error_scale == 0:
            return cls()
        z = np.clip(unit.unit_rng("body").standard_normal(16), -CLIP_SIGMA, CLIP_SIGMA) * unit.error_scale
        z = z.tolist()
        return cls(
            focal_rel=FOCAL_REL_SIGMA * z[0],
            cx_offset_px=PRINCIPAL_PX_SIGMA * z[1],
            cy_offset_px=PRINCIPAL_PX_SIGMA * z[2],
            camera_forward_mm=spec.CAMERA_FROM_TILT2_MM[0] + CAMERA_OFFSET_MM_SIGMA * z[3],
            camera_up_mm=spec.CAMERA_FROM_TILT2_MM[1] + CAMERA_OFFSET_MM_SIGMA * z[4],
            camera_pitch_rad=MOUNT_RAD_SIGMA * z[5],
            camera_yaw_rad=MOUNT_RAD_SIGMA * z[6],
            camera_roll_rad=MOUNT_RAD_SIGMA * z[7],
            neck_length_mm=spec.NECK_LENGTH_MM + NECK_MM_SIGMA * z[8],
            head_sensor_offset_rad=(HEAD_TILT_RAD_SIGMA * z[9], HEAD_PAN_RAD_SIGMA * z[10],
                                    HEAD_TILT_RAD_SIGMA * z[11]),
            lower_leg_delta_mm=tuple(LOWER_LEG_MM_SIGMA * v for v in z[12:16]),
        )

    # --- what the world's parts read -------------------------------------------------------------
    @property
    def nominal(self) -> bool:
        """Whether this is the nominal robot (the world then takes its exact old paths)."""
        return self == BodyTolerances()

    def intrinsics(self, width_px: int = spec.CAMERA_WIDTH_PX,
                   height_px: int = spec.CAMERA_HEIGHT_PX) -> tuple[float, float, float, float]:
        """The true camera's (fx, fy, cx, cy) in px for an image of this size (the principal
        point's offsets scale with it)."""
        k = 1.0 + self.focal_rel
        fx = (width_px / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
        fy = (height_px / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
        if k != 1.0:
            fx, fy = fx * k, fy * k
        return (fx, fy, width_px / 2 + self.cx_offset_px * width_px / spec.CAMERA_WIDTH_PX,
                height_px / 2 + self.cy_offset_px * height_px / spec.CAMERA_HEIGHT_PX)

    def head_constants(self) -> np.ndarray:
        """The camera pose kernel's constants (:data:`fieldsim.camera_pose_kernel.CONSTANTS`'
        layout: the neck, the tilt1 axis, the camera's offset from tilt2) of this robot."""
        return np.concatenate([[self.neck_length_mm], np.asarray(spec.NECK_TILT1_AXIS_MM, float),
                               [self.camera_forward_mm, self.camera_up_mm]])

    def camera_mount(self) -> np.ndarray | None:
        """The camera's axes as columns in the head frame (3 x 3), or None when it sits exactly
        along the head's axes.  Pitch turns about the head's y (left) axis, nose up positive;
        yaw about its z, left positive; roll about the optical axis x, right side down positive;
        applied roll, then pitch, then yaw."""
        p, y, r = self.camera_pitch_rad, self.camera_yaw_rad, self.camera_roll_rad
        if p == 0 and y == 0 and r == 0:
            return None
        cp, sp, cy, sy, cr, sr = math.cos(p), math.sin(p), math.cos(y), math.sin(y), math.cos(r), math.sin(r)
        rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        ry = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])  # x tips up for p > 0
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])  # y (left) tips up: right down
        return rz @ ry @ rx

    def joint_sensor_offset_rad(self) -> np.ndarray | None:
        """The 15 joint sensors' offsets (reading less true, rad), or None when all are zero."""
        if not any(self.head_sensor_offset_rad):
            return None
        off = np.zeros(spec.JOINT_COUNT)
        off[spec.HEAD] = self.head_sensor_offset_rad
        return off

    def leg_constants(self, cst: np.ndarray) -> np.ndarray:
        """``cst`` (the leg kinematics' constants, :func:`ers7.kinematics_kernel.constants`
        layout, possibly longer) with each lower leg's pad vector lengthened by its delta."""
        out = np.array(cst, dtype=np.float64)
        for leg, d in enumerate(self.lower_leg_delta_mm):
            if d:
                i = 6 * leg + 4  # FK_LEGS' pad vector (forward, down)
                a, b = out[i], out[i + 1]
                k = (math.hypot(a, b) + d) / math.hypot(a, b)
                out[i], out[i + 1] = a * k, b * k
        return out
