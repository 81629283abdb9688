"""What the onboard software receives each tick, as plain data (B-Human style representations).

Built from validated frame values (payload order of ``ers7.dbc``); units are in the names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np



@dataclass(frozen=True)
class JointState:
    """Measured joint angles (rad, :data:`ers7.spec.JOINT_NAMES` order) and servo status bits."""

    tick: int
    angles_rad: np.ndarray
    fault_bits: int
    saturated_bits: int

    @classmethod
    def from_values(cls, v) -> "JointState":
        return cls(int(v[0]), np.array(v[1:16], dtype=float), int(v[16]), int(v[17]))

    def fault(self, joint: int) -> bool:
        return bool(self.fault_bits >> joint & 1)

    def saturated(self, joint: int) -> bool:
        return bool(self.saturated_bits >> joint & 1)


@dataclass(frozen=True)
class Sensors:
    """Body sensors of one tick.  An IR distance is ``None`` when nothing was in range."""

    tick: int
    chest_ir_mm: float | None
    head_near_ir_mm: float | None
    head_far_ir_mm: float | None
    accel_m_s2: tuple[float, float, float]
    paws: tuple[bool, bool, bool, bool]  # lf, rf, lh, rh
    chin: bool
    back: bool
    battery_pct: float
    battery_mv: float

    @classmethod
    def from_values(cls, v) -> "Sensors":
        tick, chest, near, far, ax, ay, az, sw, flags, pct, mv = v
        sw, flags = int(sw), int(flags)
        return cls(int(tick),
                   None if flags & 1 else float(chest),
                   None if flags & 2 else float(near),
                   None if flags & 4 else float(far),
                   (float(ax), float(ay), float(az)),
                   tuple(bool(sw >> i & 1) for i in range(4)),
                   bool(sw & 16), bool(sw & 32), float(pct), float(mv))


@dataclass(frozen=True)
class TickInput:
    """Everything the runtime knows at the start of a tick."""

    tick: int
    sim_time_s: float
    joints: JointState
    sensors: Sensors

