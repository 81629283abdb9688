"""The ``acquire`` kind: acquisition trials, ball found by vision and caught under the chin
(seeds 000, 001).

Tables: ``[acquire]`` (:class:`Acquire`: the gait, the learned policy and the trial's
:class:`behaviors.acquire.AcquisitionConfig`, whose keys sit in the table beside ``gait`` and
``policy``) and ``[experimenter]`` (:class:`fieldsim.drivers.ExperimenterSettings`).  The robot
side is :class:`behaviors.controllers.AcquisitionController`, seeing through the camera;
ground truth labels each trial's outcome beside the robot's own label (recorded, never decided by).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

from behaviors.acquire import AcquisitionConfig
from behaviors.acquisition_policy import SEED000_INITIAL, AcquisitionPolicy, AcquisitionPolicy4, AcquisitionPolicy5
from ers7.errors import ConfigError
from ers7.validation import Bool, Integer, Number, Table, Text, located
from fieldsim.drivers import ExperimenterSettings
from lab.sim.kinds import ScenarioKind
from lab.sim.scenario import SECONDS, GaitRef, config_table, fields_spec, gait_table_value, pop_gait
from lab.sim.streams import Stream, stream_rng
from runtime.motion import FIG7_LEARNED

POLICY4_KEYS = ("slowdown_dist_mm", "slowdown_factor", "capture_angle_deg", "capture_dist_mm")
POLICY_SPEC = Table({k: Number() for k in (*POLICY4_KEYS, "turn_cutoff_deg")}, required=POLICY4_KEYS)
ACQUIRE_KEYS = {"gait": Text(), "policy": POLICY_SPEC,
                **fields_spec(AcquisitionConfig, capture_sensor=Text(("head_tilt", "chest_ir")),
                              trials=Integer(lo=1, hi=100_000), trial_timeout_s=SECONDS,
                              default_kick=Text(("left", "right")))}
EXPERIMENTER_KEYS = {"random_start": Bool(), "margin_mm": Number(0.0, 1e4), "stuck_ball_s": SECONDS,
                     "swap_after_s": Number(0.0, 1e7), "wall_mm": Number(0.0, 1e4)}
#: the [acquire] keys a table always shows, default or not
_SHOWN = ("capture_sensor", "trials", "trial_timeout_s")


@dataclass(frozen=True)
class Acquire:
    """The ``[acquire]`` table: walk ``gait``, act by ``policy`` (4 parameters for the chest IR,
    seed 001; 5 for the head tilt, seed 000), run the trials ``config`` describes."""

    gait: GaitRef = FIG7_LEARNED
    policy: AcquisitionPolicy = SEED000_INITIAL
    config: AcquisitionConfig = AcquisitionConfig()

    def __post_init__(self) -> None:
        if not isinstance(self.policy, (AcquisitionPolicy4, AcquisitionPolicy5)):
            raise ConfigError(f"[acquire] policy = {self.policy!r}: not an AcquisitionPolicy4 or 5")


@dataclass(frozen=True)
class AcquireSettings:
    """An acquisition scenario's own tables."""

    acquire: Acquire = Acquire()
    experimenter: ExperimenterSettings = ExperimenterSettings()

    def replace_trials(self, **config) -> "AcquireSettings":
        """These settings with the trial config's ``config`` fields replaced (``trials=3``)."""
        a = self.acquire
        return dataclasses.replace(self, acquire=dataclasses.replace(a, config=dataclasses.replace(a.config, **config)))


def read_policy(where, table) -> AcquisitionPolicy:
    """A policy table: five parameters make seed 000's policy, four (no ``turn_cutoff_deg``) seed 001's."""
    vals = {k: float(v) for k, v in table.items()}
    with located(where):
        return AcquisitionPolicy5(**vals) if "turn_cutoff_deg" in vals else AcquisitionPolicy4(**vals)


def experimenter_driver(scenario, world, rng):
    """The person by the field of a trial kind (``settings.experimenter``: acquisition, gait trial)."""
    from fieldsim.drivers import ExperimenterDriver

    return ExperimenterDriver(world, rng, scenario.settings.experimenter)


def seeing_percepts(ring, seed: int, *, localiser: bool = True, colour_table=None):
    """What a seeing robot perceives through the camera ``ring``: vision (with ``colour_table``,
    a ``.ctab`` path, or the shipped table) and the world model, with the particle localiser on
    its own stream (the acquisition and gait trials)."""
    from runtime.localisation import Localiser
    from runtime.percept_source import WorldModelPercepts
    from runtime.perception import Perception

    if ring is None:
        raise ConfigError("a scenario whose robot sees needs the camera's frame ring")
    perception = Perception(ring, table=None if colour_table is None else _load_table(str(colour_table)))
    if not localiser:
        return WorldModelPercepts(perception)
    return WorldModelPercepts(perception, localiser=Localiser(stream_rng(seed, Stream.LOCALISER)))


@functools.lru_cache(maxsize=8)
def _load_table(path: str):
    """A colour table read once per process (a learning run reads the same one every evaluation)."""
    from vision.colour_table import ColourTable

    return ColourTable.load(path)


class AcquireKind(ScenarioKind):
    name = "acquire"
    settings_type = AcquireSettings
    tables = {"acquire": Table(ACQUIRE_KEYS), "experimenter": Table(EXPERIMENTER_KEYS)}
    needs_field = True
    needs_camera = True

    def read(self, data, where) -> AcquireSettings:
        t = dict(data.get("acquire", {}))
        gait = pop_gait(where.sub("acquire"), t, Acquire.gait)
        policy = read_policy(where.sub("acquire.policy"), t.pop("policy")) if "policy" in t else SEED000_INITIAL
        with located(where.sub("acquire")):  # fail now, not when the robot side is built
            acquire = Acquire(gait, policy, AcquisitionConfig(**t))
        with located(where.sub("experimenter")):
            experimenter = ExperimenterSettings(**data.get("experimenter", {}))
        return AcquireSettings(acquire, experimenter)

    def to_tables(self, settings: AcquireSettings) -> dict:
        a = settings.acquire
        return {"acquire": {"gait": gait_table_value(a.gait), "policy": a.policy.to_dict(),
                            **config_table(a.config, always=_SHOWN)},
                "experimenter": dataclasses.asdict(settings.experimenter)}

    def gait(self, scenario, override):
        return scenario.gait(override if override is not None else scenario.settings.acquire.gait)

    def driver(self, scenario, world, rng):
        return experimenter_driver(scenario, world, rng)

    def work(self, scenario):
        return (scenario.settings.acquire.config.trials, "trial", "trials")

    def controller(self, scenario, gait, *, ring, seed, truth):
        from behaviors.controllers import AcquisitionController

        percepts = seeing_percepts(ring, seed, colour_table=scenario.colour_table_path)
        a = scenario.settings.acquire
        return AcquisitionController(self.gait(scenario, gait), a.policy, percepts,
                                     rng=stream_rng(seed, Stream.BEHAVIOUR), config=a.config,
                                     ground_truth_outcome=truth)

    def truth(self, world):
        def label(trial_index: int, robot_outcome: str) -> str | None:
            gt = world.ground_truth()
            if robot_outcome == "captured":
                return "captured" if gt["ball_held"] else "not_held"
            return "held_but_missed" if gt["ball_held"] else None
        return label

    def headline(self, report) -> str:
        return f"acquire: {report.get('captures')}/{report.get('trials')} captured (the robot's own count)"


KIND = AcquireKind()
