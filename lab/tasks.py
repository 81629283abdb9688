"""Learning tasks on the simulated robot: what ``ers7 learn --task gait-speed|acquisition`` scores.

Each evaluation is a whole scenario run through the stack -- bus, servos, body, field, and for
acquisition the camera, vision and the Fig 3 behaviour -- with the trial seed the learner derives
from (run seed, iteration, candidate, trial), so every evaluator back end gets the same numbers.
The learner knows nothing of the robot: importing this module registers both tasks with
:func:`learner.tasks.register_task` (the ``ers7`` CLI imports it before ``ers7 learn`` runs), and
worker processes find them again by the factory's import path, which the registry records.

* ``gait-speed`` (space ``gait12``, seed 002): mean forward speed in mm/s over ``traversals``
  walks between two lines, timed on ground truth (the experimenter's stopwatch); a fall or a
  timeout scores 0 for that traversal.  The learner's gait12 names map onto the gait engine's;
  values outside the gait engine's bounds are clamped to them (the engine refuses them otherwise).
* ``acquisition`` (space ``acquisition5`` for the head-tilt sensor, ``acquisition4`` for the chest
  IR; seeds 000/001): captures / trials, as the robot counts them from its own capture sensor.
"""

from __future__ import annotations

import itertools
import math
import tempfile
from collections.abc import Mapping
from pathlib import Path

from ers7.errors import ConfigError
from lab.paths import SCENARIOS_DIR
from lab.process import one_core_per_robot
from lab.run import run_scenario
from learner.space import get_space
from learner.tasks import register_task, task_names
from runtime.motion import PARAM_BOUNDS

_channels = itertools.count()

#: learner gait12 name -> gait engine (runtime.motion.GaitParams) name
GAIT_NAMES = {
    "front_locus_height_mm": "front_locus_height_mm",
    "front_locus_x_mm": "front_locus_x_mm",
    "front_locus_y_mm": "front_locus_y_mm",
    "rear_locus_height_mm": "rear_locus_height_mm",
    "rear_locus_x_mm": "rear_locus_x_mm",
    "rear_locus_y_mm": "rear_locus_y_mm",
    "locus_length_mm": "locus_length_mm",
    "locus_skew_multiplier": "skew_multiplier",
    "front_body_height_mm": "front_height_mm",
    "rear_body_height_mm": "rear_height_mm",
    "locus_time_s": "locus_time_s",
    "ground_fraction": "ground_fraction",
}


def gait_toml(policy: Mapping[str, float]) -> str:
    """A gait file for a learner gait12 policy, clamped to the gait engine's bounds."""
    lines = ["# written by lab.tasks for one learner evaluation", "[gait]"]
    for ours, theirs in GAIT_NAMES.items():
        if ours not in policy:
            raise ConfigError(f"gait policy has no {ours!r}")
        b = PARAM_BOUNDS[theirs]
        v = float(policy[ours])
        if not math.isfinite(v):
            raise ConfigError(f"gait policy {ours} = {v!r} is not finite")
        lines.append(f"{theirs} = {min(max(v, b.lo), b.hi)!r}")
    return "\n".join(lines) + "\n"


class _ScenarioTask:
    """Shared plumbing: a private temp folder and a fresh in-process bus channel per run (``local:``,
    the project's copy-light in-process bus: the same frames as ``virtual:``, ~35 % more ticks/s)."""

    def __init__(self) -> None:
        one_core_per_robot()  # a worker process is one robot on one core
        self._dir = tempfile.TemporaryDirectory(prefix="ers7-task-")
        self.dir = Path(self._dir.name)

    def _run(self, scenario_text: str, seed: int, **kw) -> dict:
        path = self.dir / "scenario.toml"
        path.write_text(scenario_text)
        return run_scenario(path, bus_url=f"local:task{next(_channels)}", seed=int(seed), **kw)

    def close(self) -> None:
        self._dir.cleanup()


class GaitSpeedTask(_ScenarioTask):
    """Forward speed (mm/s) of a 12-D trot; see the module docstring."""

    def __init__(self, traversals: int = 1, start_line_x_mm: float = -1200.0, finish_line_x_mm: float = 300.0,
                 max_traversal_s: float = 25.0) -> None:
        super().__init__()
        self.space = get_space("gait12")
        self.scenario = f"""
[scenario]
name = "gait-speed-task"
kind = "walk"
max_robot_time_s = {traversals * (max_traversal_s + 5.0) + 10.0}
[world]
type = "field"
robot = {{ x_mm = {start_line_x_mm - 300.0}, y_mm = 0.0, heading_deg = 0.0 }}
[walk]
stand_s = 0.5
[timing]
start_line_x_mm = {start_line_x_mm}
finish_line_x_mm = {finish_line_x_mm}
traversals = {int(traversals)}
max_traversal_s = {max_traversal_s}
max_attempts = {int(traversals)}
"""

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        gait = self.dir / "gait.toml"
        gait.write_text(gait_toml(policy))
        r = self._run(self.scenario, seed, gait=gait)
        speeds = r["traversal_speeds_mm_s"]
        n = len(r["traversal_outcomes"]) or 1
        return float(sum(speeds) / n)  # failed traversals count as 0 mm/s


class AcquisitionTask(_ScenarioTask):
    """Captures / trials of an acquisition policy (seed 000 Fig 3); see the module docstring."""

    def __init__(self, trials: int = 12, capture_sensor: str = "head_tilt", gait: str = "kohl_stone_learned",
                 trial_timeout_s: float = 60.0) -> None:
        if capture_sensor not in ("head_tilt", "chest_ir"):
            raise ConfigError(f"capture_sensor {capture_sensor!r} is not valid; valid: head_tilt, chest_ir")
        super().__init__()
        self.space = get_space("acquisition5" if capture_sensor == "head_tilt" else "acquisition4")
        base = (SCENARIOS_DIR / "acquire.toml").read_text()
        self._head = base.split("[acquire]")[0]
        self._experimenter = "[experimenter]" + base.split("[experimenter]")[1]
        self.trials, self.capture_sensor, self.gait, self.timeout = int(trials), capture_sensor, gait, trial_timeout_s

    def report(self, policy: Mapping[str, float], seed: int) -> dict:
        """The whole ``ers7 run`` report of ``trials`` trials with ``policy`` (trial seed ``seed``)."""
        pol = ", ".join(f"{k} = {float(policy[k])!r}" for k in self.space.names)
        # room for every trial to run to its timeout, so the time limit never cuts a trial short
        head = self._head.replace("max_robot_time_s = 1200.0",
                                  f"max_robot_time_s = {max(1200.0, self.trials * (self.timeout + 10.0) + 60.0)}")
        text = (head + f'[acquire]\ngait = "{self.gait}"\ncapture_sensor = "{self.capture_sensor}"\n'
                f"trials = {self.trials}\ntrial_timeout_s = {self.timeout}\npolicy = {{ {pol} }}\n\n"
                + self._experimenter)
        return self._run(text, seed)

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        r = self.report(policy, seed)
        return float(r["captures"]) / float(r["trials"])


#: the robot tasks, registered with the learner from up here (it never names them itself)
ROBOT_TASKS = {
    "gait-speed": (GaitSpeedTask, "Forward speed (mm/s) of the seed 002 trot on the simulated ERS-7 "
                                  "(traversals, start/finish lines)"),
    "acquisition": (AcquisitionTask, "Ball acquisition success rate on the simulated ERS-7, seed 000 Fig 3 "
                                     "(trials, capture_sensor, gait)"),
}
for _name, (_factory, _description) in ROBOT_TASKS.items():
    if _name not in task_names():
        register_task(_name, _factory, _description)
