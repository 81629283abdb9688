"""What the body node asks of the world: step the physics, read the sensors.

:class:`World` is the interface the bus node (:mod:`fieldsim.node`) drives; :class:`EmptyWorld`
is the honest no-field model (flat ground, nothing in IR range); the field of issue 3 plugs in
behind the same interface.  Sensor values are physical units (mm, m/s^2); the node encodes them.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from ers7 import kinematics, spec

_new = object.__new__


@dataclass(frozen=True)
class SensorFrame:
    """One tick's body sensors.  ``None`` for an IR distance means nothing in range."""

    chest_ir_mm: float | None = None
    head_near_ir_mm: float | None = None
    head_far_ir_mm: float | None = None
    accel_m_s2: tuple[float, float, float] = (0.0, 0.0, spec.GRAVITY_M_S2)
    paws: tuple[bool, bool, bool, bool] = (False, False, False, False)  # lf, rf, lh, rh
    chin: bool = False
    back: bool = False
    battery_pct: float = 100.0
    battery_mv: float = 8400.0

    @classmethod
    def of(cls, chest_ir_mm, head_near_ir_mm, head_far_ir_mm, accel_m_s2, paws, battery_pct,
           battery_mv) -> "SensorFrame":
        """The same frame as the constructor's (chin and back switches up), without the frozen
        dataclass's per-field ``object.__setattr__``: the body builds one every 8 ms."""
        f = _new(cls)
        f.__dict__.update(chest_ir_mm=chest_ir_mm, head_near_ir_mm=head_near_ir_mm, head_far_ir_mm=head_far_ir_mm,
                          accel_m_s2=accel_m_s2, paws=paws, chin=False, back=False, battery_pct=battery_pct,
                          battery_mv=battery_mv)
        return f


@dataclass
class Battery:
    """A battery that lasts ``capacity_s`` of robot time (seed 000: about an hour).

    Modelling assumption: linear discharge, 8.4 V full to 7.0 V empty (ERS-7 pack is 7.4 V
    nominal Li-ion).
    """

    capacity_s: float = 3600.0
    used_s: float = 0.0

    def drain(self, dt_s: float) -> None:
        self.used_s = min(self.capacity_s, self.used_s + dt_s)

    def swap(self) -> None:
        self.used_s = 0.0

    @property
    def pct(self) -> float:
        return 100.0 * (1.0 - self.used_s / self.capacity_s)

    @property
    def mv(self) -> float:
        return 7000.0 + 1400.0 * (self.pct / 100.0)

    @property
    def empty(self) -> bool:
        return self.used_s >= self.capacity_s


class World(abc.ABC):
    """The world and the robot's body as the bus node sees them.

    The node calls :meth:`step` once per physics step with the servos (whose *true* angles the
    world may read, and whose joints it may block), and :meth:`sense` once per tick.
    :meth:`ground_truth` is the explicit channel for tests, benchmarks and scenario reports;
    nothing in it reaches the runtime.
    """

    #: Physics step; must divide the 8 ms motion tick (checked by the node).
    physics_dt_s: float = spec.TICK_S
    #: Every world has a battery the scenario can swap.
    battery: Battery

    @abc.abstractmethod
    def step(self, dt_s: float, servos) -> None:
        """Advance the world by ``dt_s`` seconds given the servos' true state."""

    @abc.abstractmethod
    def sense(self, servos, rng: np.random.Generator) -> SensorFrame:
        """The body sensors now."""

    def ground_truth(self) -> dict:
        return {}

    def close(self) -> None:
        """Release resources; idempotent."""


@dataclass
class EmptyWorld(World):
    """No field, no objects: the robot stands on flat, level ground in an empty room.

    Body attitude comes from the feet: a plane is fitted through the four feet (forward
    kinematics of the true leg angles) and taken as the ground, so the accelerometer reads
    gravity along that plane's normal in the body frame.  A paw switch reads pressed when its
    foot is within ``contact_mm`` of the plane.  No IR sees anything.
    """

    accel_noise_m_s2: float = 0.02
    contact_mm: float = 4.0
    battery: Battery = field(default_factory=Battery)
    physics_dt_s: float = spec.TICK_S

    def __post_init__(self) -> None:
        self._time_s = 0.0

    def step(self, dt_s: float, servos) -> None:
        self._time_s += dt_s
        self.battery.drain(dt_s)

    def _attitude(self, servos):
        feet = kinematics.foot_positions_mm(servos.angle_rad[: spec.LEG_JOINT_COUNT])
        c, a, b = kinematics.ground_plane(feet)
        return feet, (c, a, b)

    def sense(self, servos, rng: np.random.Generator) -> SensorFrame:
        feet, (c, a, b) = self._attitude(servos)
        up = kinematics.up_vector_in_body(a, b)
        accel = up * spec.GRAVITY_M_S2 + rng.normal(0.0, self.accel_noise_m_s2, 3)
        accel = np.clip(accel, -spec.ACCEL_RANGE_M_S2, spec.ACCEL_RANGE_M_S2)
        # distance of each foot from the fitted ground plane, along z (small slopes)
        gap = feet[:, 2] - (c + a * feet[:, 0] + b * feet[:, 1])
        paws = tuple(bool(abs(g) <= self.contact_mm) for g in gap)
        return SensorFrame(accel_m_s2=tuple(float(v) for v in accel), paws=paws,
                           battery_pct=self.battery.pct, battery_mv=self.battery.mv)

    def ground_truth(self) -> dict:
        return {"time_s": self._time_s, "battery_pct": self.battery.pct}
