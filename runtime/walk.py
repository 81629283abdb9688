"""The robot side of a walk scenario: stand, then trot with a gait, through the motion engine.

>>> from runtime.motion import GaitParams
>>> c = WalkController(GaitParams.kohl_stone_initial(), stand_s=0.5)
>>> c.finished
False
"""

from __future__ import annotations

import numpy as np

from runtime.frames import BufferInput
from runtime.motion import GaitParams, MotionEngine, Stand, Walk


class WalkController:
    """Stand for ``stand_s`` seconds of sim time, then walk with ``speed_fraction`` and ``turn_deg``.

    It never finishes by itself: the world side (the experimenter) ends a walk scenario.  After
    a link loss it stands, and walks again once the link is back.
    """

    perception = None  # a walk is blind
    state_path = "walk"

    def __init__(self, gait: GaitParams, *, speed_fraction: float = 1.0, turn_deg: float = 0.0,
                 stand_s: float = 1.0) -> None:
        self.engine = MotionEngine(gait)
        self.walk = Walk(speed_fraction=speed_fraction, turn_deg=turn_deg)
        self.stand_s = stand_s
        self.finished = False
        self.walking = False
        self.ik_clamped_total = 0
        self.buffers = 0  # command buffers filled (decisions made)
        self._t0: float | None = None

    def update(self, inp: BufferInput) -> np.ndarray:
        t = inp.sim_time_s
        if self._t0 is None:
            self._t0 = t
        if not self.walking and t - self._t0 >= self.stand_s:
            self.engine.request(self.walk)
            self.walking = True
        self.buffers += 1
        return self.engine.step_buffer(inp.frame_times_s)

    def on_link_lost(self) -> None:
        self.engine.request(Stand())
        self.walking = False

    def on_link_restored(self) -> None:
        self._t0 = None  # stand again for stand_s, then walk

    def report_dict(self) -> dict:
        st = self.engine.status
        return {"buffers": self.buffers, "ik_clamped_total": st.ik_clamped_total, "walking": self.walking}
