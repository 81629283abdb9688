"""What the onboard software receives each command buffer, as plain data (B-Human style representations).

Built from validated frame values (payload order of ``ers7.dbc``); units are in the names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ers7 import spec

# The link builds eight of these a buffer.  A frozen dataclass's __init__ sets each field through
# object.__setattr__; filling the new instance's __dict__ makes the same object (these classes
# have no __post_init__, slots or default factories) in about half the time.
_new = object.__new__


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

    @classmethod
    def from_array(cls, a: np.ndarray) -> "JointState":
        """From the values as a float array (the link's path): the angles are a slice of it."""
        j = _new(cls)
        j.__dict__.update(tick=int(a[0]), angles_rad=a[1:16], fault_bits=int(a[16]),
                          saturated_bits=int(a[17]))
        return j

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
        s = _new(cls)
        s.__dict__.update(tick=int(tick),
                          chest_ir_mm=None if flags & 1 else float(chest),
                          head_near_ir_mm=None if flags & 2 else float(near),
                          head_far_ir_mm=None if flags & 4 else float(far),
                          accel_m_s2=(float(ax), float(ay), float(az)),
                          # unrolled: a frame a tick
                          paws=(bool(sw & 1), bool(sw & 2), bool(sw & 4), bool(sw & 8)),
                          chin=bool(sw & 16), back=bool(sw & 32), battery_pct=float(pct),
                          battery_mv=float(mv))
        return s


@dataclass(frozen=True)
class BufferInput:
    """Everything the runtime knows at a command-buffer boundary (every 32 ms).

    ``tick``/``sim_time_s``/``joints``/``sensors`` are the newest sample, taken at the Sync
    tick; ``samples`` are all (joints, sensors) taken since the previous buffer, oldest first,
    ending with the newest.  The runtime answers with one setpoint for each of the frames
    ``fill_tick .. fill_tick + 3`` (at ``frame_times_s``).
    """

    tick: int
    sim_time_s: float
    joints: JointState
    sensors: Sensors
    fill_tick: int = -1  # -1: the buffer starting at ``tick`` (a caller that builds one by hand)
    samples: tuple[tuple[JointState, Sensors], ...] = ()

    @property
    def frame_ticks(self) -> range:
        """The 8 ms frames this buffer's answer fills."""
        first = self.tick if self.fill_tick < 0 else self.fill_tick
        return range(first, first + spec.FRAMES_PER_BUFFER)

    @property
    def frame_times_s(self) -> tuple[float, ...]:
        """Sim time (s) at the start of each frame to fill, counted from the Sync's time (the
        body is the clock master)."""
        return tuple(self.sim_time_s + (k - self.tick) * spec.TICK_S for k in self.frame_ticks)
