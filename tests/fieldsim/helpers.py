"""Scripted drivers for the field tests: a robot that trots, stands, lowers its head, turns; and
``settle``, which holds a head posture through the motion engine."""

from __future__ import annotations

import math

import numpy as np

from ers7 import spec
from fieldsim import ers7_shape as shape
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank, ServoParams
from runtime.motion import HeadPosture

from .trot import Trot, cycle_table, stand_angles

#: the scripted trot's pad centres stand a pad radius less below the body than ``Trot()``'s, so its
#: body stands 120 / 130 mm above the floor, the geometry the chin-pinch scenes were built for
#: (before issue 31 the body model stood the pad centres, not the pads, on the floor)
TROT = Trot(front_height_mm=120.0 - spec.FOOT_DIAMETER_MM / 2, rear_height_mm=130.0 - spec.FOOT_DIAMETER_MM / 2)
TABLE = np.c_[cycle_table(TROT), np.zeros((len(cycle_table(TROT)), 3))]
STAND = np.r_[stand_angles(TROT), 0.0, 0.0, 0.0]
HEAD_DOWN_RAD = math.radians(-75.0)


class Driver:
    """Runs a FieldWorld with a servo bank the way the bus node does: servos, then world, per tick."""

    def __init__(self, world: FieldWorld | None = None, seed: int = 0, noise: bool = False) -> None:
        self.world = world if world is not None else FieldWorld()
        params = ServoParams() if noise else ServoParams(noise_rad=0.0)
        self.servos = ServoBank(np.random.default_rng(seed), params, initial_rad=STAND)
        self.rng = np.random.default_rng(seed + 1)
        self.k = 0
        self.frames = []

    def tick(self, command) -> None:
        self.servos.command(command)
        for _ in range(self.world.field.steps_per_tick):
            self.servos.step(self.world.physics_dt_s)
            self.world.step(self.world.physics_dt_s, self.servos)
        self.frames.append(self.world.sense(self.servos, self.rng))
        self.k += 1

    def trot(self, ticks: int, head_rad: float = 0.0, table=TABLE) -> None:
        for _ in range(ticks):
            cmd = table[self.k % len(table)].copy()
            cmd[12] = head_rad
            self.tick(cmd)

    def stand(self, ticks: int, head_rad: float = 0.0) -> None:
        cmd = STAND.copy()
        cmd[12] = head_rad
        for _ in range(ticks):
            self.tick(cmd)

    def ball_ahead(self, gap_mm: float, lateral_mm: float = 0.0) -> None:
        """Place the ball ``gap_mm`` in front of the chest face along the robot's heading."""
        r = self.world.ground_truth()["robot"]
        d = shape.TORSO_FRONT_MM + self.world.ball.radius_mm + gap_mm
        c, s = math.cos(r["heading_rad"]), math.sin(r["heading_rad"])
        self.world.place_ball(r["x_mm"] + d * c - lateral_mm * s, r["y_mm"] + d * s + lateral_mm * c)

    def ball_distance_mm(self) -> float:
        gt = self.world.ground_truth()
        return math.hypot(gt["ball"]["x_mm"] - gt["robot"]["x_mm"], gt["ball"]["y_mm"] - gt["robot"]["y_mm"])


def approach(lower_at_tick: int, gap_mm: float = 150.0, ticks: int = 250, journal: bool = False):
    """Walk two cycles, place the ball ``gap_mm`` ahead, keep walking and, at ``lower_at_tick``,
    stop and lower the head fully.  Returns the driver and the first tick the chest touched.
    ``journal``: the ball contact journals its contacts (``d.world.contact.events``)."""
    d = Driver()
    d.world.contact.journal = journal
    d.world.place_robot(-1000.0, 0.0, 0.0)
    d.trot(2 * len(TABLE))
    d.ball_ahead(gap_mm)
    chest_tick = None
    for k in range(ticks):
        if k < lower_at_tick:
            d.trot(1)
        else:
            d.stand(1, HEAD_DOWN_RAD)
        if chest_tick is None and "ball" in d.world.ground_truth()["contacts"]:
            chest_tick = k
    return d, chest_tick


def settle(world, servos, engine, head, ticks=40, t0=0.0):
    """Hold the head at ``head`` (tilt1, pan, tilt2 rad) for ``ticks`` motion ticks of the engine."""
    engine.request(HeadPosture(*head))
    for k in range(ticks):
        servos.command(engine.step(t0 + k * spec.TICK_S))
        for _ in range(world.field.steps_per_tick):
            servos.step(world.physics_dt_s)
            world.step(world.physics_dt_s, servos)
