"""Fakes for exercising behaviours without perception or a body: a settable percept source and
a :class:`~runtime.frames.BufferInput` builder.  Plain data, no randomness, no clock.

>>> p = StaticPercepts()
>>> p.set_ball(400.0, 0.2, t_s=1.0)
>>> p.ball().valid, round(p.ball().distance_mm)
(True, 400)
>>> tick_input(3).sim_time_s
0.024
"""

from __future__ import annotations

import numpy as np

from ers7 import spec
from runtime.frames import JointState, Sensors, BufferInput
from runtime.percept_source import BallSighting, Pose2D
from runtime.world_model import LandmarkObservation

STANDING_ACCEL_M_S2 = (0.0, 0.0, 9.81)


class StaticPercepts:
    """A :class:`~runtime.percept_source.PerceptSource` whose answers a test sets directly."""

    perception = None  # no camera frames feed a fake

    def __init__(self) -> None:
        self._ball = BallSighting()
        self._landmarks: dict[str, LandmarkObservation] = {}
        self._pose: Pose2D | None = None
        self.updates = 0

    def update(self, inp: BufferInput) -> None:
        self.updates += 1

    def ball(self) -> BallSighting:
        return self._ball

    def landmark(self, name: str) -> LandmarkObservation | None:
        return self._landmarks.get(name)

    def pose(self) -> Pose2D | None:
        return self._pose

    def set_ball(self, distance_mm: float, bearing_rad: float, *, t_s: float,
                 valid: bool = True) -> None:
        self._ball = BallSighting(valid, distance_mm, bearing_rad, t_s)

    def lose_ball(self) -> None:
        self._ball = BallSighting(False, self._ball.distance_mm, self._ball.bearing_rad,
                                  self._ball.last_seen_s)

    def set_landmark(self, sighting: LandmarkObservation | None, name: str | None = None) -> None:
        if sighting is None:
            self._landmarks.pop(name, None)
        else:
            self._landmarks[sighting.name] = sighting

    def set_pose(self, pose: Pose2D | None) -> None:
        self._pose = pose


def tick_input(tick: int, *, angles_rad=None, chest_ir_mm: float | None = None,
               accel_m_s2: tuple[float, float, float] = STANDING_ACCEL_M_S2,
               paws: tuple[bool, bool, bool, bool] = (True, True, True, True),
               battery_pct: float = 100.0, earlier=()) -> BufferInput:
    """A BufferInput at ``tick`` (sim time = tick x 8 ms) with the given sensor values, to fill the
    buffer starting at ``tick``; ``earlier`` are the buffer's older (JointState, Sensors) samples."""
    joints, sensors = tick_sample(tick, angles_rad=angles_rad, chest_ir_mm=chest_ir_mm,
                                  accel_m_s2=accel_m_s2, paws=paws, battery_pct=battery_pct)
    return BufferInput(tick, round(tick * spec.TICK_S, 9), joints, sensors, tick,
                       (*earlier, (joints, sensors)))


def tick_sample(tick: int, *, angles_rad=None, chest_ir_mm: float | None = None,
                accel_m_s2: tuple[float, float, float] = STANDING_ACCEL_M_S2,
                paws: tuple[bool, bool, bool, bool] = (True, True, True, True),
                battery_pct: float = 100.0) -> tuple[JointState, Sensors]:
    """One 8 ms sample (JointState, Sensors) with the given values."""
    angles = np.zeros(spec.JOINT_COUNT) if angles_rad is None else np.asarray(angles_rad, float)
    return (JointState(tick, angles, 0, 0),
            Sensors(tick, chest_ir_mm, None, None, tuple(accel_m_s2), tuple(paws), False, False,
                    battery_pct, 7000.0 + 14.0 * battery_pct))


def lying_accel_m_s2() -> tuple[float, float, float]:
    """The accelerometer of a robot lying on its left side (gravity along body y)."""
    return (0.0, 9.81, 0.0)
