"""The ERS-7's 15 PID servos as one vectorised model: limits, speed caps, first-order lag, noise.

Each servo follows its setpoint with a first-order lag (time constant ``lag_s``), never faster
than Sony's recommended maximum speed for that joint, inside the joint's software limits.  A
command outside the limits is clamped and raises that joint's fault bit (it stays up while the
commands stay outside).  The world may block a joint (a ball under the chin stops the head-tilt
servo short of its command); a blocked or speed-capped joint raises its saturated bit.  The
measured angle carries Gaussian sensor noise from the generator passed in.

Modelling assumptions (no public source gives the ERS-7's servo dynamics): ``lag_s`` = 24 ms
(three motion frames; the seeds note real loci lag and deviate from commands), measurement noise
0.3 mrad (the position sensors resolve well under a milliradian).  An optional tracking
disturbance (``tracking_noise_rad``, off by default) moves the true joints a little off their
commands, slowly varying; the landscape benchmark turns it on for stride-to-stride variation.

>>> import numpy as np
>>> bank = ServoBank(np.random.default_rng(0))
>>> bank.command(np.zeros(15))
>>> bank.step(0.008)
>>> bank.measured_rad().shape
(15,)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7 import spec


@dataclass(frozen=True)
class ServoParams:
    """Servo dynamics shared by all joints (seconds, radians)."""

    lag_s: float = 0.024
    noise_rad: float = 0.0003
    #: Tracking disturbance (off by default): gear backlash and a load-dependent PID error make a
    #: real joint settle a little off its command, differently from one stride to the next.
    #: Modelled as a slowly varying offset of the setpoint each joint follows -- an AR(1) process
    #: per joint with this standard deviation and correlation time.
    tracking_noise_rad: float = 0.0
    tracking_corr_s: float = 0.1

    def __post_init__(self) -> None:
        if not self.tracking_noise_rad >= 0:
            raise ValueError(f"servo tracking_noise_rad must be >= 0, got {self.tracking_noise_rad!r}")
        if not self.tracking_corr_s > 0:
            raise ValueError(f"servo tracking_corr_s must be positive, got {self.tracking_corr_s!r}")
        if not self.lag_s > 0:
            raise ValueError(f"servo lag_s must be positive, got {self.lag_s!r}")
        if not self.noise_rad >= 0:
            raise ValueError(f"servo noise_rad must be >= 0, got {self.noise_rad!r}")


class ServoBank:
    """All 15 joints in :data:`ers7.spec.JOINT_NAMES` order."""

    def __init__(self, rng: np.random.Generator, params: ServoParams = ServoParams(),
                 initial_rad=None) -> None:
        self._rng = rng
        self.params = params
        self.min_rad = np.array(spec.JOINT_MIN_RAD)
        self.max_rad = np.array(spec.JOINT_MAX_RAD)
        self.max_speed_rad_s = np.array(spec.JOINT_MAX_SPEED_RAD_S)
        start = np.zeros(spec.JOINT_COUNT) if initial_rad is None else np.asarray(initial_rad, float)
        self.angle_rad = np.clip(start, self.min_rad, self.max_rad)
        self.setpoint_rad = self.angle_rad.copy()
        self.velocity_rad_s = np.zeros(spec.JOINT_COUNT)
        self.fault = np.zeros(spec.JOINT_COUNT, dtype=bool)
        self.saturated = np.zeros(spec.JOINT_COUNT, dtype=bool)
        self.clamped_commands = 0  # commands (per joint) clamped since start
        self._block_lo = np.full(spec.JOINT_COUNT, -np.inf)
        self._block_hi = np.full(spec.JOINT_COUNT, np.inf)
        self._track_rad = np.zeros(spec.JOINT_COUNT)

    def command(self, setpoint_rad) -> None:
        """Take new setpoints; out-of-limit values are clamped and flagged as faults."""
        sp = np.asarray(setpoint_rad, dtype=float)
        if sp.shape != (spec.JOINT_COUNT,):
            raise ValueError(f"expected {spec.JOINT_COUNT} setpoints, got shape {sp.shape}")
        clipped = np.clip(sp, self.min_rad, self.max_rad)
        self.fault = clipped != sp
        self.clamped_commands += int(self.fault.sum())
        self.setpoint_rad = clipped

    def block(self, joint: int, lo_rad: float = -np.inf, hi_rad: float = np.inf) -> None:
        """Stop a joint from moving outside [lo, hi] until :meth:`unblock` (a contact)."""
        self._block_lo[joint], self._block_hi[joint] = lo_rad, hi_rad

    def unblock(self, joint: int | None = None) -> None:
        if joint is None:
            self._block_lo[:], self._block_hi[:] = -np.inf, np.inf
        else:
            self._block_lo[joint], self._block_hi[joint] = -np.inf, np.inf

    def step(self, dt_s: float) -> None:
        """Advance the servos by ``dt_s`` seconds (exact first-order response, then the caps)."""
        p = self.params
        alpha = 1.0 - np.exp(-dt_s / p.lag_s)
        goal = self.setpoint_rad
        if p.tracking_noise_rad > 0:
            rho = math.exp(-dt_s / p.tracking_corr_s)
            self._track_rad = (rho * self._track_rad + math.sqrt(1.0 - rho * rho)
                               * p.tracking_noise_rad * self._rng.standard_normal(spec.JOINT_COUNT))
            goal = np.clip(goal + self._track_rad, self.min_rad, self.max_rad)
        want = (goal - self.angle_rad) * alpha
        cap = self.max_speed_rad_s * dt_s
        move = np.clip(want, -cap, cap)
        new = self.angle_rad + move
        blocked = np.clip(new, self._block_lo, self._block_hi)
        self.saturated = (np.abs(want) > cap) | (blocked != new)
        self.velocity_rad_s = (blocked - self.angle_rad) / dt_s
        self.angle_rad = blocked

    def measured_rad(self) -> np.ndarray:
        """What the joint position sensors read: the true angle plus sensor noise."""
        if self.params.noise_rad == 0:
            return self.angle_rad.copy()
        return self.angle_rad + self._rng.normal(0.0, self.params.noise_rad, spec.JOINT_COUNT)

    @staticmethod
    def bits(mask: np.ndarray) -> int:
        """Pack a per-joint boolean mask into the bus's bit field (bit i = joint i)."""
        return int(np.dot(mask.astype(np.int64), 1 << np.arange(spec.JOINT_COUNT)))
