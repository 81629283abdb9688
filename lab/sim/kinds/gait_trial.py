"""The ``gait-trial`` kind: traversals between two landmarks, timed by the robot itself by vision
(seeds 002, 004), with the experimenter's stopwatch beside it.

Tables: ``[gait_trial]`` (:class:`GaitTrial`: the gait and the trial's
:class:`behaviors.gait_trial.GaitTrialConfig`, whose keys sit in the table beside ``gait``) and
``[experimenter]`` (:class:`fieldsim.drivers.ExperimenterSettings`).  The robot side is
:class:`behaviors.controllers.GaitTrialController`, seeing through the camera.  The world side
keeps the robot's true track (:class:`fieldsim.drivers.Stopwatch`), and the report gives each
traversal's true distance and speed over the interval the robot clocked (``truth_speed_mm_s``
beside its own ``speed_mm_s``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from behaviors.gait_trial import GaitTrialConfig
from ers7.validation import Integer, Number, Table, Text, located
from fieldsim.drivers import ExperimenterSettings
from lab.sim.kinds import ScenarioKind
from lab.sim.kinds.acquire import EXPERIMENTER_KEYS, experimenter_driver, seeing_percepts
from lab.sim.scenario import GaitRef, config_table, fields_spec, gait_table_value, pop_gait
from runtime.motion import FIG7_LEARNED

#: a trial of this many traversals walks until its time limit (recognition's runs: no traversal count)
UNLIMITED_TRAVERSALS = 10_000
GAIT_TRIAL_KEYS = {"gait": Text(),
                   **fields_spec(GaitTrialConfig, skip=("image_half_diagonal_px",),
                                 traversals=Integer(lo=1, hi=UNLIMITED_TRAVERSALS),
                                 start_dist_mm=Number(0.0, 1e5, lo_open=True),
                                 finish_dist_mm=Number(0.0, 1e5, lo_open=True))}
_SHOWN = ("landmark_a", "landmark_b", "traversals", "start_dist_mm", "finish_dist_mm")


@dataclass(frozen=True)
class GaitTrial:
    """The ``[gait_trial]`` table: walk ``gait`` in the trial ``config`` describes."""

    gait: GaitRef = FIG7_LEARNED
    config: GaitTrialConfig = GaitTrialConfig()


@dataclass(frozen=True)
class GaitTrialSettings:
    """A gait trial scenario's own tables."""

    gait_trial: GaitTrial = GaitTrial()
    experimenter: ExperimenterSettings = ExperimenterSettings()


class GaitTrialKind(ScenarioKind):
    name = "gait-trial"
    settings_type = GaitTrialSettings
    tables = {"gait_trial": Table(GAIT_TRIAL_KEYS), "experimenter": Table(EXPERIMENTER_KEYS)}
    needs_field = True
    needs_camera = True

    def read(self, data, where) -> GaitTrialSettings:
        t = dict(data.get("gait_trial", {}))
        gait = pop_gait(where.sub("gait_trial"), t, GaitTrial.gait)
        with located(where.sub("gait_trial")):
            trial = GaitTrial(gait, GaitTrialConfig(**t))
        with located(where.sub("experimenter")):
            experimenter = ExperimenterSettings(**data.get("experimenter", {}))
        return GaitTrialSettings(trial, experimenter)

    def to_tables(self, settings: GaitTrialSettings) -> dict:
        g = settings.gait_trial
        return {"gait_trial": {"gait": gait_table_value(g.gait), **config_table(g.config, always=_SHOWN)},
                "experimenter": dataclasses.asdict(settings.experimenter)}

    def gait(self, scenario, override):
        return scenario.gait(override if override is not None else scenario.settings.gait_trial.gait)

    def work(self, scenario):
        n = scenario.settings.gait_trial.config.traversals
        # a walk of a time, not of traversals: its bar is robot time
        return (n, "traversal", "traversals") if n < UNLIMITED_TRAVERSALS else None

    def driver(self, scenario, world, rng):
        from fieldsim.drivers import Stopwatch

        return Stopwatch(experimenter_driver(scenario, world, rng))

    def complete_report(self, report, driver, scenario) -> None:
        # the experimenter's stopwatch and tape over each interval the robot clocked by vision:
        # the robot believes it covered its course (start_dist - finish_dist from the landmark)
        truths = []
        for r in report.get("results") or []:
            m = driver.measure(r["start_s"], r["end_s"]) if "start_s" in r else None
            if m is not None:
                r["truth_distance_mm"], r["truth_speed_mm_s"] = m["distance_mm"], m["speed_mm_s"]
                truths.append(m["speed_mm_s"])
        report["truth_speed_mm_s"] = sum(truths) / len(truths) if truths else None

    def controller(self, scenario, gait, *, ring, seed, truth):
        from behaviors.controllers import GaitTrialController

        return GaitTrialController(self.gait(scenario, gait), seeing_percepts(ring, seed, colour_table=scenario.colour_table_path),
                                   config=scenario.settings.gait_trial.config)

    def headline(self, report) -> str:
        speeds = report.get("traversal_speeds_mm_s") or report.get("speeds_mm_s") or []
        return f"gait-trial: {len(speeds)} traversals timed by vision"


KIND = GaitTrialKind()
