"""The field world's sensors: the chest and head IR rays, the accelerometer and paws, sampled and held.

An IR sensor reads the distance along its ray to the floor, the ball or a wall (the ball's
sphere and the walls' heights in 3-D), with Gaussian noise; each updates at its own period and
holds its last reading in between.  The accelerometer reads the body model's specific force with
noise, clipped to the sensor's range; the paws read the body model's foot contacts.

>>> from fieldsim.field import Field
>>> from fieldsim.planar_body import BodyFrame
>>> frame = BodyFrame(-1000.0, 0.0, 1.0, 0.0, ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), 100.0)
>>> FieldSensors(Field()).ray_mm(frame, (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), 900.0)
100.0
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pymunk

from ers7 import spec
from ers7.validation import check_fields, check_integer

from . import chipmunk as cp
from .body import BodyStep, head_point, head_pose, true_head_pose
from .field import CAT_WALL, Field
from .planar_body import BodyFrame
from .world import Battery, SensorFrame

_WALLS_ONLY = pymunk.ShapeFilter(mask=CAT_WALL)


@dataclass(frozen=True)
class SensorParams:
    """IR noise and update periods (ticks of 8 ms).  Modelling assumptions; raises ConfigError.

    Periods follow Sony: chest IR about 40 ms (5 ticks); head near and far IR alternate, each
    about 50 ms (every 3 ticks one of them, so each every 48 ms).  Noise: Gaussian, ``a + b *
    distance``; the chest IR is the noisier one (seed 001).  A target nearer than a sensor's
    minimum range reads the minimum (the sensor saturates; assumption).
    """

    chest_period_ticks: int = 5
    head_period_ticks: int = 3
    chest_noise_mm: float = 4.0
    chest_noise_frac: float = 0.04
    head_noise_mm: float = 2.0
    head_noise_frac: float = 0.02
    accel_noise_m_s2: float = 0.05

    def __post_init__(self) -> None:
        for name in ("chest_period_ticks", "head_period_ticks"):
            check_integer("SensorParams", name, getattr(self, name), lo=1)
        check_fields(self, ("chest_noise_mm", "chest_noise_frac", "head_noise_mm", "head_noise_frac",
                            "accel_noise_m_s2"), lo=0.0)



class FieldSensors:
    """The IR sensors and the accelerometer of a robot in ``field`` (see the module docstring).

    Deterministic: noise comes from the generator passed to :meth:`sense`.  ``tolerances`` (a
    :class:`fieldsim.tolerances.BodyTolerances`; None: nominal) places the head IR, which looks
    along the head's axis from the camera's place, on the robot's true neck and camera offset.
    """

    def __init__(self, field: Field, params: SensorParams = SensorParams(), tolerances=None) -> None:
        self.params = params
        t = tolerances
        self._neck_mm = None if t is None else t.neck_length_mm
        self._head_ir_mm = (spec.CAMERA_FROM_TILT2_MM[0], 0.0, spec.CAMERA_FROM_TILT2_MM[1]) if t is None else (
            t.camera_forward_mm, 0.0, t.camera_up_mm)
        self._field = field
        self._ticks = 0
        self._chest_ir = self._head_near = self._head_far = None

    def ray_mm(self, frame: BodyFrame, origin_body, dir_body, max_mm: float) -> float | None:
        """Distance (mm) along a body-frame ray (the body at ``frame``) to the floor, the ball or
        a wall; None past ``max_mm``."""
        o = frame.to_world(origin_body)
        d = frame.dir_to_world(dir_body)
        best = math.inf
        if d[2] < -1e-9:
            best = -o[2] / d[2]
        # ball sphere
        ball = self._field.ball
        r = ball.radius_mm
        bx, by = cp.position(ball.body)
        lx, ly, lz = bx - o[0], by - o[1], r - o[2]
        tb = lx * d[0] + ly * d[1] + lz * d[2]
        disc = tb * tb - (lx * lx + ly * ly + lz * lz - r * r)
        if disc >= 0:
            t0 = tb - math.sqrt(disc)
            if 0 <= t0 < best:
                best = t0
        end = (o[0] + d[0] * max_mm, o[1] + d[1] * max_mm)
        if abs(d[0]) + abs(d[1]) > 1e-9:
            hit = self._field.space.segment_query_first((o[0], o[1]), end, 0.0, _WALLS_ONLY)
            if hit is not None:
                tw = hit.alpha * max_mm
                z = o[2] + d[2] * tw
                if 0 <= z <= self._field.wall_height_at(hit.shape) and tw < best:
                    best = tw
        return best if best <= max_mm else None

    def _ir(self, frame, origin, direction, rng_range, noise_mm, noise_frac, rng):
        lo, hi = rng_range
        d = self.ray_mm(frame, origin, direction, hi)
        if d is None:
            return None
        d = max(d, lo)
        d += rng.normal(0.0, noise_mm + noise_frac * d)
        return min(hi, max(lo, d))

    def sense(self, bs: BodyStep, frame: BodyFrame | Callable[[], BodyFrame], servos, battery: Battery,
              rng: np.random.Generator) -> SensorFrame:
        """Accelerometer, paws and the IR sensors (sample-and-hold at their own rates), once per
        8 ms tick: the body model's last step ``bs``, the body at ``frame`` (or a function that
        gives it, called only on a tick an IR sensor reads: about half of them), the true head
        angles from ``servos``."""
        p = self.params
        k = self._ticks
        self._ticks += 1
        if bs.fallen:
            self._chest_ir = self._head_near = self._head_far = None
        else:
            if callable(frame) and (k % p.chest_period_ticks == 0 or k % p.head_period_ticks == 0):
                frame = frame()
            if k % p.chest_period_ticks == 0:
                cd = spec.CHEST_IR_DOWN_RAD
                self._chest_ir = self._ir(frame, (spec.CHEST_IR_X_MM, 0.0, spec.CHEST_IR_Z_MM),
                                          (math.cos(cd), 0.0, -math.sin(cd)), spec.CHEST_IR_RANGE_MM,
                                          p.chest_noise_mm, p.chest_noise_frac, rng)
            if k % p.head_period_ticks == 0:
                q = servos.angle_rad
                head = (float(v) for v in q[spec.HEAD])
                pose = head_pose(*head) if self._neck_mm is None else true_head_pose(*head, self._neck_mm)
                cam = head_point(pose, self._head_ir_mm)
                near = (k // p.head_period_ticks) % 2 == 0
                rr = spec.HEAD_NEAR_IR_RANGE_MM if near else spec.HEAD_FAR_IR_RANGE_MM
                val = self._ir(frame, cam, pose[1][0], rr, p.head_noise_mm, p.head_noise_frac, rng)
                if near:
                    self._head_near = val
                else:
                    self._head_far = val
        ax, ay, az = bs.accel_m_s2
        noise = rng.normal(0.0, p.accel_noise_m_s2, 3).tolist()
        lim = spec.ACCEL_RANGE_M_S2
        accel = (min(lim, max(-lim, ax + noise[0])), min(lim, max(-lim, ay + noise[1])),
                 min(lim, max(-lim, az + noise[2])))  # unrolled: once a tick
        return SensorFrame.of(self._chest_ir, self._head_near, self._head_far, accel, bs.contacts, battery.pct,
                              battery.mv)
