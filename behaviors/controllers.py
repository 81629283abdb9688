"""Controllers for :class:`runtime.link.Link`: the acquisition and gait trials, supervised.

Each owns a :class:`~runtime.motion.MotionEngine` (behind a :class:`MotionPort`), a trial
behaviour and a :class:`~behaviors.supervisor.Supervisor`.  Per 32 ms buffer: ``percepts.update(inp)``,
supervisor and behaviour (transitions, then actions -> motion requests), then the engine fills
the command buffer: four frames of 15 joint targets.  ``finished`` goes True when all trials are done; the robot then stands.

>>> import numpy as np
>>> from runtime.motion import GaitParams
>>> from behaviors.acquisition_policy import AcquisitionPolicy5
>>> from behaviors.testing import StaticPercepts
>>> c = AcquisitionController(GaitParams.kohl_stone_learned(), AcquisitionPolicy5.seed000_initial(),
...                           StaticPercepts(), rng=np.random.default_rng(0))
>>> c.finished, c.state_path
(False, 'supervise/acquire')
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from runtime.frames import BufferInput
from runtime.motion import GaitParams, MotionEngine
from runtime.percept_source import PerceptSource

from .acquire import AcquisitionConfig, AcquisitionTrials, GroundTruthHook
from .acquisition_policy import AcquisitionPolicy
from .gait_trial import GaitTrialConfig, GaitTrials
from .motion_port import MotionPort
from .results import ResultLog
from .supervisor import SupervisionConfig, Supervisor

if TYPE_CHECKING:
    from runtime.perception import Perception


class _SupervisedController:
    """Shared plumbing of the two controllers (a :class:`runtime.controller.RobotController`)."""

    def __init__(self, gait: GaitParams, percepts: PerceptSource) -> None:
        self.engine = MotionEngine(gait)
        self.motion = MotionPort(self.engine)
        self.percepts = percepts
        self.results = ResultLog()
        self.buffers = 0  # command buffers filled (decisions made)
        self.last_sim_time_s: float | None = None
        self.supervisor: Supervisor  # set by the subclass
        self.behavior = None

    @property
    def finished(self) -> bool:
        return self.supervisor.finished

    @property
    def perception(self) -> Perception | None:
        """The perception loop feeding the percept source (None for a fake source)."""
        return self.percepts.perception

    @property
    def state_path(self) -> str:
        """The current state path, e.g. ``"supervise/acquire/approach/slow"``."""
        return self.supervisor.machine.path

    @property
    def transitions(self):
        return self.supervisor.machine.log

    def update(self, inp: BufferInput) -> np.ndarray:
        # decide once a buffer, on its newest sample; the gait engine fills the buffer's frames
        self.percepts.update(inp)
        self.supervisor.tick(inp)
        self.buffers += 1
        self.last_sim_time_s = inp.sim_time_s
        return self.engine.step_buffer(inp.frame_times_s)

    def on_link_lost(self) -> None:
        self.supervisor.on_link_lost()

    def on_link_restored(self) -> None:
        self.supervisor.on_link_restored()

    def results_json(self) -> str:
        """Every finished result and event so far, as JSON (append-only; safe to call any time)."""
        return self.results.to_json()

    def report_dict(self) -> dict:
        d = {"buffers": self.buffers, "robot_time_s": self.last_sim_time_s, "state": self.state_path,
             "transitions": len(self.transitions), "finished": self.finished,
             "ik_clamped_total": self.engine.status.ik_clamped_total}
        d.update(self.behavior.report_dict())
        d["supervision"] = self.supervisor.report_dict()
        d["results"] = self.results.to_json_dict()["results"]
        return d


class AcquisitionController(_SupervisedController):
    """The seed 000 / 001 Fig 3 acquisition trials (see :mod:`behaviors.acquire`).

    ``gait``: the walk to approach with (the layered-learning h1); ``policy``: an
    :class:`~behaviors.acquisition_policy.AcquisitionPolicy4` or ``5``; ``percepts``: a
    :class:`~runtime.percept_source.PerceptSource`; ``rng``: the only randomness (search directions);
    ``ground_truth_outcome``: optional scenario hook ``(trial index, robot outcome) -> world
    outcome | None``, recorded beside the robot's label, never used for decisions.
    """

    def __init__(self, gait: GaitParams, policy: AcquisitionPolicy, percepts: PerceptSource, *,
                 rng: np.random.Generator, config: AcquisitionConfig = AcquisitionConfig(),
                 supervision: SupervisionConfig = SupervisionConfig(),
                 ground_truth_outcome: GroundTruthHook | None = None) -> None:
        super().__init__(gait, percepts)
        self.behavior = AcquisitionTrials(policy, percepts, self.motion, rng, config,
                                          ground_truth_outcome=ground_truth_outcome,
                                          log=self.results)
        self.supervisor = Supervisor(self.behavior, self.motion, supervision)


class GaitTrialController(_SupervisedController):
    """The seed 002 Fig 5 / seed 004 landmark-timed gait trial (see :mod:`behaviors.gait_trial`)."""

    def __init__(self, gait: GaitParams, percepts: PerceptSource, *,
                 config: GaitTrialConfig = GaitTrialConfig(),
                 supervision: SupervisionConfig = SupervisionConfig()) -> None:
        super().__init__(gait, percepts)
        self.behavior = GaitTrials(percepts, self.motion, config, log=self.results)
        self.supervisor = Supervisor(self.behavior, self.motion, supervision)
