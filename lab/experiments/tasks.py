"""Learning tasks on the simulated robot: what ``ers7 learn --task gait-speed|gait-trial|stable-gait|acquisition`` scores.

Each evaluation is a whole scenario run through the stack -- bus, servos, body, field, and where
the robot sees, the camera and vision -- with the trial seed the learner derives from (run seed,
iteration, candidate, trial), so every evaluator back end gets the same numbers.  The learner
knows nothing of the robot: importing this module registers both tasks with
:func:`learner.tasks.register_task` (the ``ers7`` CLI imports it before ``ers7 learn`` runs), and
worker processes find them again by the factory's import path, which the registry records.

* ``gait-speed`` (space ``gait12``, seed 002), in mm/s, timed on ground truth (the
  experimenter's stopwatch); a fall, a timeout or a missed gate scores 0 for that traversal.

  - ``steer = true`` (the default, the L1 task of issue 11): each traversal starts with the
    robot put down on the start line turned ``heading_offset_deg`` off the course axis (left and
    right in turn); it steers itself back at ``target`` by vision with a plain heading
    law (``Walk.turn_deg`` = target bearing), and the watch stops at the finish line if it
    passes the gate.  Score: course / time.  Why: ``docs/learner.md``, "how L1 keeps the gait
    steerable" (scenario kind ``steer-walk``, :mod:`lab.sim.steer`).
  - ``steer = false``: seed 002's plain straight-line speed between two lines, blind (kind
    ``walk``), exactly the task the seed 002 reproduction used.

  The learner's gait12 space has the gait engine's units and bounds (a test checks), so a policy
  becomes a :class:`runtime.motion.GaitParams` unchanged (:func:`gait_params`); values outside
  the engine's bounds (possible only with ``[space.bounds]`` overrides) are clamped to them.
* ``gait-trial`` (space ``gait12``, seed 002's own score): the robot times itself by vision
  between two landmarks (the ``gait-trial`` scenario), the experimenter's stopwatch in the trial
  log beside it (:class:`GaitTrialTask`).
* ``stable-gait`` (spaces ``stable_gait11`` and, with ``head = true``, ``stable_gait15``; seed
  004): its Eq. 1, F, from the robot's own timing and stability measures on the gait trial's
  course (:class:`StableGaitTask`, :mod:`lab.sim.kinds.stable_gait`).
* ``acquisition`` (space ``acquisition5`` for the head-tilt sensor, ``acquisition4`` for the chest
  IR; seeds 000/001): captures / trials, as the robot counts them from its own capture sensor.
  Bus faults while learning (issue 13 item 5): ``drop_rate``, ``latency_ticks``, ``jitter_ticks``
  as in a scenario's ``[faults]`` table, and ``silence_s`` every ``silence_every_s`` of robot time
  (a bus that carries nothing for that long, again and again through every evaluation).

:func:`export_gait_file` writes a gait-speed run's incumbent as a gait file that ``--gait``
accepts (``ers7 learn export RUN_DIR --gait out.toml``).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from behaviors.acquire import AcquisitionConfig
from behaviors.steer_walk import SteerWalkConfig
from ers7.errors import ConfigError
from ers7.files import AtomicFile
from ers7.validation import Where, check_bool, check_integer, check_number, check_text
from fieldsim.drivers import TraversalTiming
from fieldsim.faults import BusFaults
from fieldsim.steering import SteeredTiming
import lab.experiments.spaces  # noqa: F401  (registers gait12, acquisition4 and acquisition5, the tasks' spaces)
from lab.paths import SCENARIOS_DIR
from lab.process import one_core_per_robot
from lab.sim.kinds.acquire import read_policy
from lab.sim.kinds.steer_walk import Steer, SteerWalkSettings
from lab.sim.kinds.walk import Walk, WalkSettings
from lab.sim.run import run_scenario
from lab.sim.scenario import GaitRef, RobotPlacement, Scenario, World, load_scenario
from learner.cli import register_exporter
from learner.folder import RunFolder
from learner.space import get_space
from learner.tasks import register_task, task_names
from runtime.motion import FIG7_LEARNED, GaitParams, PARAM_BOUNDS, gait_file_text

_channels = itertools.count()

#: learner gait12 name -> gait engine (runtime.motion.GaitParams) name; units are the same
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


# --- policies, gaits and gait files ----------------------------------------------------------


def gait_params(policy: Mapping[str, float]) -> GaitParams:
    """The gait of a learner gait12 policy (same units), clamped to the gait engine's bounds.

    Raises ``ConfigError`` naming a missing or non-finite parameter.
    """
    values = {}
    for ours, theirs in GAIT_NAMES.items():
        if ours not in policy:
            raise ConfigError(f"gait policy has no {ours!r}")
        v = float(policy[ours])
        if not math.isfinite(v):
            raise ConfigError(f"gait policy {ours} = {v!r} is not finite")
        b = PARAM_BOUNDS[theirs]
        values[theirs] = min(max(v, b.lo), b.hi)
    return GaitParams(**values)


def stable_gait_params(policy: Mapping[str, float], skew_multiplier: float) -> GaitParams:
    """The trot of a seed 004 policy (``stable_gait11`` / ``stable_gait15``: the legs without the
    skew multiplier, which seed 004's space lacks) with the skew held at ``skew_multiplier``."""
    legs = {k: policy[k] for k in GAIT_NAMES if k != "locus_skew_multiplier"}
    return gait_params({**legs, "locus_skew_multiplier": skew_multiplier})


def gait_policy(gait: GaitParams) -> dict[str, float]:
    """The learner gait12 policy of a gait (the inverse of :func:`gait_params` inside the bounds)."""
    return {ours: float(getattr(gait, theirs)) for ours, theirs in GAIT_NAMES.items()}


# --- the tasks ---------------------------------------------------------------------------------


class _ScenarioTask:
    """Shared plumbing: each trial a scenario object run whole, on a fresh in-process bus channel
    (``local:``, the project's copy-light in-process bus: the same frames as ``virtual:``, ~35 %
    more ticks/s).  The scenario is built and validated once, at construction; an evaluation is a
    ``dataclasses.replace`` of it.

    ``trial_log``, if given, is a JSON-lines file each trial appends ``{seed, score, robot_time_s,
    wall_time_s}`` and the task's ground truth (:meth:`truth`) to -- the run's cost and what the
    experimenter saw, for its report; it never reaches a score.
    """

    def __init__(self, trial_log: str = "") -> None:
        one_core_per_robot()  # a worker process is one robot on one core
        self.trial_log = str(trial_log)

    def _run(self, scenario: Scenario, seed: int, **kw) -> dict:
        return run_scenario(scenario, bus_url=f"local:task{next(_channels)}", seed=int(seed), **kw)

    def truth(self, report: Mapping[str, Any]) -> dict[str, Any]:
        """Ground truth's figures beside the score, for the trial log (never for the score)."""
        return {}

    def _log(self, seed: int, score: float, report: Mapping[str, Any]) -> None:
        if not self.trial_log:
            return
        line = json.dumps({"seed": int(seed), "score": score, "robot_time_s": report.get("robot_time_s"),
                           "wall_time_s": report.get("wall_time_s"), **self.truth(report)}) + "\n"
        # one short O_APPEND write per trial: lines from several robots do not interleave
        fd = os.open(self.trial_log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)

    def close(self) -> None:
        """Nothing to release (the interface every task has)."""


class GaitSpeedTask(_ScenarioTask):
    """Speed (mm/s) of a 12-D trot, steered (default) or straight; see the module docstring.

    Options (units in the names): ``traversals`` per trial; ``start_line_x_mm`` /
    ``finish_line_x_mm`` (the course); ``max_traversal_s``; with ``steer``: ``heading_offset_deg``
    (the put-down's turn off the axis), ``gate_half_width_mm``, ``target`` (what the robot steers
    at).  Raises ``ConfigError`` naming a bad option.
    """

    def __init__(self, traversals: int = 1, start_line_x_mm: float = -1200.0, finish_line_x_mm: float = 300.0,
                 max_traversal_s: float = 25.0, steer: bool = True, heading_offset_deg: float = 45.0,
                 gate_half_width_mm: float = 400.0, target: str = "goal_yellow", trial_log: str = "") -> None:
        check_bool("task", "steer", steer)
        check_integer("task", "traversals", traversals, lo=1, hi=10_000)
        check_number("task", "max_traversal_s", max_traversal_s, lo=0.0, hi=1e4, lo_open=True)
        for name, v in (("start_line_x_mm", start_line_x_mm), ("finish_line_x_mm", finish_line_x_mm)):
            check_number("task", name, v, lo=-1e4, hi=1e4)
        check_number("task", "heading_offset_deg", heading_offset_deg, lo=0.0, hi=90.0)
        check_number("task", "gate_half_width_mm", gate_half_width_mm, lo=0.0, hi=1e5, lo_open=True)
        check_text("task", "target", target)
        check_text("task", "trial_log", trial_log, empty=True)
        super().__init__(trial_log)
        self.space = get_space("gait12")
        self.steer = steer
        n = int(traversals)
        start, finish, limit = float(start_line_x_mm), float(finish_line_x_mm), float(max_traversal_s)
        if not steer:
            # seed 002's straight walk, value for value the task the seed 002 reproduction ran
            self.scenario = Scenario(
                kind="walk", name="gait-speed-task", max_robot_time_s=n * (limit + 5.0) + 10.0,
                world=World(type="field", robot=RobotPlacement(start - 300.0, 0.0, 0.0)),
                settings=WalkSettings(walk=Walk(stand_s=0.5),
                                      timing=TraversalTiming(start_line_x_mm=start, finish_line_x_mm=finish,
                                                             traversals=n, max_traversal_s=limit, max_attempts=n)))
        else:
            # room for the warm-up, every traversal to its timeout and a get-up after a fall
            self.scenario = Scenario(
                kind="steer-walk", name="gait-speed-steer-task", max_robot_time_s=(n + 1) * (limit + 20.0) + 10.0,
                world=World(type="field", camera=True),
                settings=SteerWalkSettings(
                    steer=Steer(config=SteerWalkConfig(target=target, stand_s=0.5)),
                    steer_timing=SteeredTiming(start_line_x_mm=start, finish_line_x_mm=finish,
                                               heading_offset_deg=float(heading_offset_deg),
                                               gate_half_width_mm=float(gate_half_width_mm), traversals=n,
                                               max_traversal_s=limit, max_attempts=n)))

    def report(self, policy: Mapping[str, float], seed: int) -> dict:
        """The whole ``ers7 run`` report of one trial of ``policy`` (trial seed ``seed``)."""
        t0 = time.perf_counter()  # cost bookkeeping only; never reaches a score
        r = self._run(self.scenario, seed, gait=gait_params(policy))
        r.setdefault("wall_time_s", round(time.perf_counter() - t0, 3))
        return r

    def truth(self, report: Mapping[str, Any]) -> dict[str, Any]:
        return {"traversal_speeds_mm_s": list(report["traversal_speeds_mm_s"])}

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        r = self.report(policy, seed)
        speeds = r["traversal_speeds_mm_s"]
        n = len(r["traversal_outcomes"]) or 1
        score = float(sum(speeds) / n)  # failed traversals count as 0 mm/s
        self._log(seed, score, r)
        return score


class GaitTrialTask(_ScenarioTask):
    """Speed (mm/s) of a 12-D trot as the robot times itself, by vision, walking back and forth
    between two landmarks (seed 002 Fig 5: the shipped ``gait-trial`` scenario, its course and
    experimenter): the mean of ``traversals`` timed traversals, one the robot did not time before
    the trial's time limit (fallen, lost) counting 0 mm/s.  Seed 002's own score: "instructing
    it to time itself as it walked between two fixed landmarks".  The trial log keeps the
    experimenter's stopwatch beside it (``truth_speed_mm_s`` per traversal).  Raises
    ``ConfigError`` naming a bad option."""

    def __init__(self, traversals: int = 3, max_robot_time_s: float | None = None, trial_log: str = "") -> None:
        check_integer("task", "traversals", traversals, lo=1, hi=1000)
        if max_robot_time_s is not None:
            check_number("task", "max_robot_time_s", max_robot_time_s, lo=0.0, hi=1e6, lo_open=True)
        check_text("task", "trial_log", trial_log, empty=True)
        super().__init__(trial_log)
        self.space = get_space("gait12")
        self.traversals = int(traversals)
        base = load_scenario(SCENARIOS_DIR / "gait-trial.toml")
        g = base.settings.gait_trial
        # the shipped limit (300 s for its 3 traversals), scaled with the traversals asked
        limit = base.max_robot_time_s * self.traversals / g.config.traversals if max_robot_time_s is None \
            else float(max_robot_time_s)
        self.scenario = dataclasses.replace(base, source=None, max_robot_time_s=limit, settings=dataclasses.replace(
            base.settings, gait_trial=dataclasses.replace(g, config=dataclasses.replace(
                g.config, traversals=self.traversals))))

    def report(self, policy: Mapping[str, float], seed: int) -> dict:
        """The whole ``ers7 run`` report of one trial of ``policy`` (trial seed ``seed``)."""
        return self._run(self.scenario, seed, gait=gait_params(policy))

    def truth(self, report: Mapping[str, Any]) -> dict[str, Any]:
        rs = report.get("results") or []
        return {"traversal_speeds_mm_s": [r["speed_mm_s"] for r in rs],
                "truth_speeds_mm_s": [r.get("truth_speed_mm_s") for r in rs]}

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        r = self.report(policy, seed)
        speeds = [x["speed_mm_s"] for x in (r.get("results") or [])][: self.traversals]
        score = float(sum(v for v in speeds if math.isfinite(v)) / self.traversals)
        self._log(seed, score, r)
        return score


#: the spaces whose policies are (or hold) a trot, so export as a gait file
GAIT_SPACES = ("gait12", "stable_gait11", "stable_gait15")
#: the head parameters of the ``stable_gait15`` space, by the gait trial's config names (the same)
HEAD_NAMES = ("head_tilt_limit_deg", "head_tilt_increment_deg", "head_pan_limit_deg", "head_pan_increment_deg")


class StableGaitTask(_ScenarioTask):
    """Seed 004's fast-and-stable score (its Eq. 1) of a gait, the robot timing itself and
    measuring its stability by its own sensors on the gait trial's course (the shipped
    ``stable-gait`` scenario, :mod:`lab.sim.kinds.stable_gait`, which says how each M is
    normalised): the mean F of ``traversals`` traversals, one it did not time scoring 0.

    ``weights``: seed 004's weighting ``"p1"`` (0.4, 0.1, 0.4, 0.1), ``"p2"`` (0.3, 0.3, 0.2, 0.2) or
    four numbers summing to 1.  ``head``: learn seed 004's four head parameters too (space
    ``stable_gait15``) or not (``stable_gait11``, the head held steady).  Seed 004's space has no
    skew multiplier; the trot needs one to steer at the beacon, so it is held at
    ``skew_multiplier`` (mm/deg; default Fig 7's initial 0.35).  Raises ``ConfigError`` naming a
    bad option."""

    def __init__(self, weights: str | Sequence[float] = "p2", head: bool = False, traversals: int = 3,
                 skew_multiplier: float = 0.35, max_robot_time_s: float | None = None, trial_log: str = "") -> None:
        from lab.sim.kinds.stable_gait import StabilityObjective

        check_bool("task", "head", head)
        check_integer("task", "traversals", traversals, lo=1, hi=1000)
        b = PARAM_BOUNDS["skew_multiplier"]
        check_number("task", "skew_multiplier", skew_multiplier, lo=b.lo, hi=b.hi)
        if max_robot_time_s is not None:
            check_number("task", "max_robot_time_s", max_robot_time_s, lo=0.0, hi=1e6, lo_open=True)
        check_text("task", "trial_log", trial_log, empty=True)
        try:
            objective = StabilityObjective.of(weights)
        except ConfigError as e:
            raise ConfigError(f"task.{e}") from e
        super().__init__(trial_log)
        self.head = bool(head)
        self.space = get_space("stable_gait15" if head else "stable_gait11")
        self.traversals, self.skew = int(traversals), float(skew_multiplier)
        base = load_scenario(SCENARIOS_DIR / "stable-gait.toml")
        g = base.settings.gait_trial
        limit = base.max_robot_time_s * self.traversals / g.config.traversals if max_robot_time_s is None \
            else float(max_robot_time_s)
        self.scenario = dataclasses.replace(base, source=None, max_robot_time_s=limit, settings=dataclasses.replace(
            base.settings, objective=objective, gait_trial=dataclasses.replace(g, config=dataclasses.replace(
                g.config, traversals=self.traversals))))

    def gait(self, policy: Mapping[str, float]) -> GaitParams:
        """The trot of a policy's eleven leg parameters, the skew held at the task's."""
        return stable_gait_params(policy, self.skew)

    def scenario_for(self, policy: Mapping[str, float]) -> Scenario:
        """The task's scenario with the policy's head motion (none without ``head``)."""
        if not self.head:
            return self.scenario
        for k in HEAD_NAMES:
            v = float(policy[k])
            if not math.isfinite(v):
                raise ConfigError(f"stable gait policy {k} = {v!r} is not finite")
        s = self.scenario.settings
        g = s.gait_trial
        config = dataclasses.replace(g.config, **{k: float(policy[k]) for k in HEAD_NAMES})
        return dataclasses.replace(self.scenario, settings=dataclasses.replace(
            s, gait_trial=dataclasses.replace(g, config=config)))

    def report(self, policy: Mapping[str, float], seed: int) -> dict:
        """The whole ``ers7 run`` report of one trial of ``policy`` (trial seed ``seed``)."""
        return self._run(self.scenario_for(policy), seed, gait=self.gait(policy))

    def truth(self, report: Mapping[str, Any]) -> dict[str, Any]:
        # the speeds beside F: the robot's clock and the stopwatch; F with the stopwatch's time
        rs = report.get("results") or []
        return {"objective_truth": report.get("objective_truth"), "components": report.get("components"),
                "components_truth": report.get("components_truth"),
                "robot_speeds_mm_s": [r["speed_mm_s"] for r in rs],
                "stopwatch_speeds_mm_s": [r.get("truth_speed_mm_s") for r in rs],
                "accel_std_m_s2": report.get("accel_std_m_s2"), "m_d": report.get("m_d"),
                "m_theta": report.get("m_theta")}

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        r = self.report(policy, seed)
        score = float(r["objective"])
        self._log(seed, score, r)
        return score


def silences(every_s: float, length_s: float, horizon_s: float) -> tuple[tuple[float, float], ...]:
    """A bus silence of ``length_s`` every ``every_s`` of robot time, up to ``horizon_s``."""
    if length_s <= 0:
        return ()
    return tuple((every_s * k, length_s) for k in range(1, int(horizon_s // every_s) + 1))


def acquisition_scenario(*, gait: GaitRef = FIG7_LEARNED, trials: int = 12, capture_sensor: str = "head_tilt",
                         trial_timeout_s: float = 60.0, faults: BusFaults = BusFaults(),
                         policy: Mapping[str, float] | None = None, unit: int | None = None,
                         error_scale: float | None = None, colour_table: str | None = None) -> Scenario:
    """The shipped ``acquire`` scenario (its world and experimenter) with this gait, sensor,
    trial count, timeout, bus faults and policy (default: the scenario's), robot ``unit`` and
    sensing ``error_scale`` (default: the world's), the robot's ``colour_table`` (a ``.ctab`` path;
    default the shipped one), and a time limit that lets every trial run to its timeout.  Raises
    ``ConfigError`` naming a bad value."""
    base = load_scenario(SCENARIOS_DIR / "acquire.toml")
    w = base.world
    base = dataclasses.replace(base, world=dataclasses.replace(
        w, unit=w.unit if unit is None else unit, error_scale=w.error_scale if error_scale is None else error_scale))
    acquire = dataclasses.replace(base.settings.acquire, gait=gait, config=dataclasses.replace(
        AcquisitionConfig(), capture_sensor=capture_sensor, trials=int(trials), trial_timeout_s=trial_timeout_s))
    sc = dataclasses.replace(
        base, source=None,
        # room for every trial to run to its timeout, so the time limit never cuts a trial short
        max_robot_time_s=max(1200.0, int(trials) * (trial_timeout_s + 10.0) + 60.0),
        settings=dataclasses.replace(base.settings, acquire=acquire), faults=faults,
        colour_table=None if colour_table is None else str(colour_table))
    return sc if policy is None else with_policy(sc, policy)


def with_policy(scenario: Scenario, policy: Mapping[str, float]) -> Scenario:
    """An acquisition scenario with ``policy`` (five parameters: seed 000's; four: seed 001's)."""
    pol = read_policy(Where("task", "policy"), {k: float(v) for k, v in policy.items()})
    s = scenario.settings
    return dataclasses.replace(scenario, settings=dataclasses.replace(
        s, acquire=dataclasses.replace(s.acquire, policy=pol)))


class AcquisitionTask(_ScenarioTask):
    """Captures / trials of an acquisition policy (seed 000 Fig 3); see the module docstring.

    The trials are the shipped ``acquire`` scenario's (its world and experimenter) with the task's
    gait, sensor, trial count and timeout, and a time limit that lets every trial run to its
    timeout, on robot ``unit`` at sensing ``error_scale`` (None: the world's defaults,
    :class:`lab.sim.scenario.World`) seeing with ``colour_table`` (None: the shipped table); each
    evaluation replaces its policy."""

    def __init__(self, trials: int = 12, capture_sensor: str = "head_tilt", gait: str = FIG7_LEARNED,
                 trial_timeout_s: float = 60.0, trial_log: str = "", drop_rate: float = 0.0,
                 latency_ticks: int = 0, jitter_ticks: int = 0, silence_s: float = 0.0,
                 silence_every_s: float = 0.0, unit: int | None = None, error_scale: float | None = None,
                 colour_table: str | None = None) -> None:
        check_text("task", "capture_sensor", capture_sensor, choices=("head_tilt", "chest_ir"))
        check_integer("task", "trials", trials, lo=1, hi=100_000)
        check_text("task", "gait", gait)
        check_number("task", "trial_timeout_s", trial_timeout_s, lo=0.0, hi=1e6, lo_open=True)
        check_text("task", "trial_log", trial_log, empty=True)
        check_number("task", "drop_rate", drop_rate, lo=0.0, hi=1.0)
        check_integer("task", "latency_ticks", latency_ticks, lo=0, hi=1000)
        check_integer("task", "jitter_ticks", jitter_ticks, lo=0, hi=1000)
        check_number("task", "silence_s", silence_s, lo=0.0, hi=60.0)
        check_number("task", "silence_every_s", silence_every_s, lo=0.0, hi=1e6)
        if silence_s > 0 and not silence_every_s > silence_s:
            raise ConfigError(f"task.silence_every_s = {silence_every_s!r}: must exceed silence_s = {silence_s!r} "
                              f"(a silence every so many seconds of robot time)")
        super().__init__(trial_log)
        self.space = get_space("acquisition5" if capture_sensor == "head_tilt" else "acquisition4")
        self.trials, self.capture_sensor, self.gait, self.timeout = int(trials), capture_sensor, gait, trial_timeout_s
        horizon_s = self.trials * (self.timeout + 10.0) + 60.0
        # The gait is named, not loaded: a layered run names L1's gait file before L1 has written it.
        self.scenario = acquisition_scenario(
            gait=gait, trials=self.trials, capture_sensor=capture_sensor, trial_timeout_s=self.timeout,
            faults=BusFaults(drop_rate=float(drop_rate), latency_ticks=int(latency_ticks),
                             jitter_ticks=int(jitter_ticks),
                             silences=silences(float(silence_every_s), float(silence_s), horizon_s)),
            unit=unit, error_scale=error_scale, colour_table=colour_table)

    def scenario_for(self, policy: Mapping[str, float]) -> Scenario:
        """The task's scenario with ``policy`` (every parameter of the task's space)."""
        return with_policy(self.scenario, {k: policy[k] for k in self.space.names})

    def report(self, policy: Mapping[str, float], seed: int) -> dict:
        """The whole ``ers7 run`` report of ``trials`` trials with ``policy`` (trial seed ``seed``)."""
        return self._run(self.scenario_for(policy), seed)

    def truth(self, report: Mapping[str, Any]) -> dict[str, Any]:
        # the robot's own count is the score; the world's is recorded beside it
        return {"trials": report["trials"], "captures": report["captures"],
                "captures_truth": report.get("captures_truth")}

    def __call__(self, policy: Mapping[str, float], seed: int) -> float:
        r = self.report(policy, seed)
        score = float(r["captures"]) / float(r["trials"])
        self._log(seed, score, r)
        return score


# --- export ------------------------------------------------------------------------------------


def _command(config: Mapping[str, Any]) -> str:
    """The ``ers7 learn`` command line that makes a run with this ``config.json`` configuration."""
    task, opt = dict(config["task"]), dict(config["optimiser"])
    parts = ["ers7 learn", "--task", str(task.pop("name"))]
    for k, v in task.items():
        parts += ["--task-option", f"{k}={json.dumps(v)}"]
    parts += ["--optimiser", str(opt.pop("name"))]
    for k, v in opt.items():
        parts += ["--optimiser-option", f"{k}={json.dumps(v)}"]
    parts += ["--budget", str(config["budget_evaluations"]), "--seed", str(config["seed"]),
              "--trials", str(config["trials_per_policy"])]
    return " ".join(parts)


def _trial_costs(config: Mapping[str, Any]) -> tuple[float, float] | None:
    """(robot time, wall time) in s summed over the trials of the task's ``trial_log``, when the
    run's task kept one (a trial re-run after a crash counts once); None without one."""
    log = (config.get("task") or {}).get("trial_log")
    if not log or not Path(log).exists():
        return None
    rows = {}
    for line in Path(log).read_text(encoding="utf-8").splitlines():
        try:
            r = json.loads(line)
            rows[r["seed"]] = r
        except (ValueError, KeyError, TypeError):
            continue  # a line cut by a crash
    return (sum(float(r.get("robot_time_s") or 0.0) for r in rows.values()),
            sum(float(r.get("wall_time_s") or 0.0) for r in rows.values()))


def export_gait_file(out: Path, folder: RunFolder, which: str = "incumbent", comments: Sequence[str] = ()) -> str:
    """Write the ``which`` policy (``incumbent`` or ``best``) of the gait run ``folder`` (gait12, or
    a stable-gait run's legs with its task's skew) to the gait file ``out``, its header naming the
    run, its command line and the ``comments``.

    Raises ``ConfigError`` when the run's space is not a gait's, it has no such policy yet, or
    ``out`` is not a ``.toml`` path.  Returns a one-line message.
    """
    from runtime.motion import expected_speed_mm_s, load_gait

    out = Path(out)
    if out.suffix != ".toml":
        raise ConfigError(f"--gait {out}: a gait file must end in .toml (--gait takes a path to one)")
    if folder.space.name not in GAIT_SPACES:
        raise ConfigError(f"run {folder.path}: its policy space is {folder.space.name!r}, not one of "
                          f"{', '.join(GAIT_SPACES)}; only gait runs export as a gait file")
    policy, score = folder.policy(which)
    cfg = folder.config
    extra: list[str] = []
    if folder.space.name == "gait12":
        gait = gait_params(policy)
    else:
        # seed 004's space: the legs, with the skew its task held (a gait file has no head motion)
        skew = float((cfg.get("task") or {}).get("skew_multiplier", 0.35))
        gait = stable_gait_params(policy, skew)
        extra.append(f"seed 004 space {folder.space.name}: skew multiplier held at {skew:g} mm/deg by the task")
        head = {k: policy[k] for k in HEAD_NAMES if k in policy}
        if head:
            extra.append("head motion learned with it (not part of a gait file): "
                         + ", ".join(f"{k} = {v:.3f}" for k, v in head.items()))
    lines = [f"Exported by `ers7 learn export {folder.path} --gait {out}`: the run's {which} policy.",
             f"  {_command(cfg)}",
             f"seed {cfg['seed']}; {len(folder.evaluations)} evaluations in {folder.iterations} iterations",
             ]
    costs = _trial_costs(cfg)
    if costs is not None:
        lines.append(f"robot time {costs[0]:.0f} s; wall time (sum over trials) {costs[1]:.0f} s")
    if score is not None:
        lines.append(f"score in the run (noisy): {score:.1f}")
    lines.append(f"no-slip speed of the straight trot: {expected_speed_mm_s(gait):.0f} mm/s")
    lines += extra + list(comments)
    text = gait_file_text(gait, name=out.stem, source=f"ers7 learn run {folder.path}", comments=lines)
    out.parent.mkdir(parents=True, exist_ok=True)
    with AtomicFile(out) as f:  # an exclusive temporary file beside the target, renamed over it
        f.write(text.encode("utf-8"))
        f.file.flush()
        load_gait(f.temp_path)  # what --gait will read: refuse to leave a file it cannot
    return f"wrote {out} ({which} of {folder.path})"


#: the robot tasks, registered with the learner from up here (it never names them itself)
ROBOT_TASKS = {
    "gait-speed": (GaitSpeedTask, "Speed (mm/s) of the seed 002 trot on the simulated ERS-7, steered from a "
                                  "45 deg off-axis start (steer=false: straight; traversals, start/finish lines)",
                   "mean traversal speed (mm/s)"),
    "gait-trial": (GaitTrialTask, "Speed (mm/s) of the seed 002 trot as the robot times itself by vision between "
                                  "two landmarks (seed 002 Fig 5; traversals)",
                   "mean traversal speed, timed by the robot (mm/s)"),
    "stable-gait": (StableGaitTask, "Seed 004's fast-and-stable objective F of a trot (weights p1 / p2, head motion "
                                    "or none), the robot timing and measuring itself by its own sensors",
                    "F = 1 - weighted normalised time, acceleration s.d., landmark offset and slope error"),
    "acquisition": (AcquisitionTask, "Ball acquisition success rate on the simulated ERS-7, seed 000 Fig 3 "
                                     "(trials, capture_sensor, gait)",
                    "capture rate (captures / trials)"),
}
for _name, (_factory, _description, _unit) in ROBOT_TASKS.items():
    if _name not in task_names():
        register_task(_name, _factory, _description, unit=_unit)
register_exporter("gait", export_gait_file, "write the policy as a gait file that --gait accepts "
                                            "(gait12 and stable-gait runs)")
