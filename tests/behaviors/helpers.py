"""Shared test plumbing: build controllers, drive them with fake ticks."""

from __future__ import annotations

import numpy as np

from behaviors.acquire import AcquisitionConfig
from behaviors.acquisition_policy import AcquisitionPolicy5
from behaviors.controllers import AcquisitionController
from behaviors.testing import StaticPercepts, tick_input
from runtime.motion import GaitParams

GAIT = GaitParams.kohl_stone_learned()


class Driver:
    """Feeds a controller ticks whose measured joints are its own last targets (a perfect
    servo), optionally overridden per joint, with the given sensor values."""

    def __init__(self, controller):
        self.c = controller
        self.tick = 0
        self.targets = np.zeros(15)

    def step(self, n=1, *, joint_override=None, **sensors):
        for _ in range(n):
            angles = self.targets.copy()
            if joint_override:
                for j, v in joint_override.items():
                    angles[j] = v
            self.targets = self.c.update(tick_input(self.tick, angles_rad=angles, **sensors))
            self.tick += 1

    @property
    def t_s(self):
        return self.tick * 0.008


def acquisition(policy=None, percepts=None, seed=0, **cfg):
    p = percepts if percepts is not None else StaticPercepts()
    c = AcquisitionController(GAIT, policy or AcquisitionPolicy5.seed000_initial(), p,
                              rng=np.random.default_rng(seed), config=AcquisitionConfig(**cfg))
    return c, p, Driver(c)
