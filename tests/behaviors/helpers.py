"""Shared test plumbing: build controllers, drive them with fake ticks."""

from __future__ import annotations

import numpy as np

from behaviors.acquire import AcquisitionConfig
from behaviors.acquisition_policy import AcquisitionPolicy5
from behaviors.controllers import AcquisitionController
from behaviors.testing import StaticPercepts, tick_input, tick_sample
from ers7 import spec
from runtime.motion import GaitParams

GAIT = GaitParams.kohl_stone_learned()


class Driver:
    """Plays 8 ms ticks to a controller whose measured joints are its own last targets (a perfect
    servo), optionally overridden per joint, with the given sensor values.  The controller is
    asked for a command buffer at every fourth tick, for the four frames starting then."""

    def __init__(self, controller):
        self.c = controller
        self.tick = 0
        self.targets = np.zeros(15)
        self._buffer = np.zeros((spec.FRAMES_PER_BUFFER, 15))
        self._samples: list = []  # this buffer's samples before its boundary

    def step(self, n=1, *, joint_override=None, **sensors):
        """Play ``n`` ticks; every fourth is a buffer boundary, where the controller decides on the
        samples taken since the last one."""
        for _ in range(n):
            frame = self.tick % spec.FRAMES_PER_BUFFER
            angles = self.targets.copy()
            if joint_override:
                for j, v in joint_override.items():
                    angles[j] = v
            if frame == 0:
                self._buffer = self.c.update(tick_input(self.tick, angles_rad=angles, earlier=self._samples,
                                                        **sensors))
                self._samples = []
            else:
                self._samples.append(tick_sample(self.tick, angles_rad=angles, **sensors))
            self.targets = self._buffer[frame]
            self.tick += 1

    def buffers(self, n=1, **kw):
        """Play ``n`` whole command buffers from the next boundary: ``n`` decisions."""
        self.step((-self.tick) % spec.FRAMES_PER_BUFFER + n * spec.FRAMES_PER_BUFFER, **kw)

    @property
    def t_s(self):
        return self.tick * 0.008


def acquisition(policy=None, percepts=None, seed=0, **cfg):
    p = percepts if percepts is not None else StaticPercepts()
    c = AcquisitionController(GAIT, policy or AcquisitionPolicy5.seed000_initial(), p,
                              rng=np.random.default_rng(seed), config=AcquisitionConfig(**cfg))
    return c, p, Driver(c)
