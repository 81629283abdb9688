"""Assembling a scenario's two sides: the world and its experimenter, the camera, the robot's controller.

The world side comes from ``fieldsim`` (field, body, camera), the robot side from ``runtime`` and
``behaviors``; this module only builds them from a scenario and hands each its collaborators.
Ground truth reaches the robot side only as the optional outcome labeller, which the trial
records beside the robot's own labels and never decides by.
"""

from __future__ import annotations

import logging
import math
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ers7.contract.bus import parse_bus_url
from ers7.errors import ConfigError
from ers7.validation import located
from lab.sim import scenario as scenario_mod

if TYPE_CHECKING:
    from runtime.controller import RobotController


def make_world(sc: scenario_mod.Scenario, rng: np.random.Generator):
    """The world side of a scenario: (world, driver)."""
    from fieldsim.drivers import TraversalDriver, WorldDriver
    from fieldsim.world import EmptyWorld

    if sc.world.get("type", "empty") == "empty":
        return EmptyWorld(), WorldDriver()
    from fieldsim.field_world import FieldWorld

    from fieldsim.world import Battery

    world = FieldWorld(battery=Battery(capacity_s=float(sc.world.get("battery_s", 3600.0))))
    r = sc.world.get("robot", {})
    try:  # the field refuses a place off it (ValueError): name the file
        world.place_robot(float(r.get("x_mm", -1500.0)), float(r.get("y_mm", 0.0)),
                          math.radians(float(r.get("heading_deg", 0.0))))
    except ValueError as e:
        raise ConfigError(f"{sc.path}: [world] robot = {r!r}: {e}") from e
    if "ball" in sc.world:
        try:
            world.place_ball(float(sc.world["ball"]["x_mm"]), float(sc.world["ball"]["y_mm"]))
        except ValueError as e:
            raise ConfigError(f"{sc.path}: [world] ball = {sc.world['ball']!r}: {e}") from e
    if sc.kind == "walk":
        with located(sc.where("timing")):
            return world, TraversalDriver(world, rng, **scenario_mod.timing_settings(sc))
    if sc.kind == "steer-walk":
        from lab.sim import steer

        return world, steer.make_driver(sc, world, rng)
    if sc.kind in ("acquire", "gait-trial"):
        from fieldsim.drivers import ExperimenterDriver

        with located(sc.where("experimenter")):
            return world, ExperimenterDriver(world, rng, **scenario_mod.experimenter_settings(sc))
    return world, WorldDriver()


def make_controller(sc: scenario_mod.Scenario, gait: str | Path | None = None, *, ring=None, seed: int = 0,
                    truth=None) -> RobotController:
    """The robot side of a scenario; ``gait`` overrides its gait file.

    ``ring`` is the camera's frame ring (in process) for the robots that see; ``truth`` an
    optional ground-truth labeller of trial outcomes (recorded beside the robot's own labels).
    """
    from runtime.posture import PostureController
    from runtime.walk import WalkController

    if sc.kind in ("acquire", "gait-trial"):
        from behaviors.acquire import AcquisitionConfig
        from behaviors.controllers import AcquisitionController, GaitTrialController
        from behaviors.gait_trial import GaitTrialConfig
        from runtime.percept_source import WorldModelPercepts
        from runtime.perception import Perception

        if ring is None:
            raise ConfigError(f"a {sc.kind} scenario needs the camera's frame ring")
        t = scenario_mod.trial_settings(sc, gait)
        from runtime.localisation import Localiser

        percepts = WorldModelPercepts(Perception(ring), localiser=Localiser(np.random.default_rng([seed, 6])))
        if sc.kind == "acquire":
            cfg = {k: t[k] for k in ("capture_sensor", "trials", "trial_timeout_s", "default_kick") if k in t}
            ctl = AcquisitionController(t["gait"], t["policy"], percepts, rng=np.random.default_rng([seed, 4]),
                                        config=AcquisitionConfig(**cfg), ground_truth_outcome=truth)
        else:
            cfg = {k: t[k] for k in ("landmark_a", "landmark_b", "traversals", "start_dist_mm", "finish_dist_mm")
                   if k in t}
            ctl = GaitTrialController(t["gait"], percepts, config=GaitTrialConfig(**cfg))
        return ctl

    if sc.kind == "steer-walk":
        from lab.sim import steer

        return steer.make_controller(sc, gait, ring)
    if sc.kind == "posture":
        if gait is not None:
            raise ConfigError(f"--gait applies to walk scenarios; {sc.path} is a {sc.kind} scenario")
        return PostureController(scenario_mod.posture_script(sc))
    if sc.kind == "walk":
        w = scenario_mod.walk_settings(sc, gait)
        return WalkController(w["gait"], speed_fraction=w["speed_fraction"], turn_deg=w["turn_deg"],
                              stand_s=w["stand_s"])
    raise ConfigError(f"scenario kind {sc.kind!r} has no robot behaviour")


def start_pose(sc: scenario_mod.Scenario, gait: str | Path | None = None):
    """Joint angles at tick 0: the scenario's start pose, or for a walk the gait's stance."""
    pose = scenario_mod.start_pose_rad(sc)
    if pose is None and sc.kind in ("walk", "acquire", "gait-trial", "steer-walk"):
        from lab.sim import steer
        from runtime.motion import MotionEngine

        settings = {"walk": scenario_mod.walk_settings, "steer-walk": steer.steer_settings}.get(
            sc.kind, scenario_mod.trial_settings)
        return MotionEngine(settings(sc, gait)["gait"]).step(0.0)
    return pose


def ring_name(bus_url: str) -> str:
    """The camera ring's shared-memory name for a bus, so ``ers7 robot`` finds ``ers7 sim``'s."""
    u = parse_bus_url(bus_url)
    return f"ers7-{u.interface}-{u.channel}"


def make_camera(sc: scenario_mod.Scenario, world, seed: int, stack: ExitStack, name: str | None = None):
    """The head camera and its shared-memory ring, if the scenario's robot has one.

    ``name`` names the ring for a runtime in another process; a stale ring of that name (left by
    a crashed run) is removed first, and a ring of that name that a live process owns is refused
    (:class:`~ers7.contract.frame_ring.FrameRingError`).
    """
    if not sc.world.get("camera", False):
        return None
    from ers7.contract.frame_ring import FrameRing
    from fieldsim.camera import CameraRenderer
    from fieldsim.camera_node import CameraNode

    if name is not None:
        dead = FrameRing.remove_stale(name)  # refuses, touching nothing, when a live process owns it
        if dead is not None:
            logging.getLogger(__name__).warning("removed stale frame ring %r of process %d", name, dead)
    ring = stack.enter_context(FrameRing.create(name=name, n_slots=4))
    renderer = CameraRenderer(world.field.geometry, ball_radius_mm=world.ball.radius_mm)
    return CameraNode(ring, renderer, np.random.default_rng([seed, 2]))


def truth_labeller(world):
    """Ground truth's verdict on a finished acquisition trial: was the ball really held?"""
    def label(trial_index: int, robot_outcome: str) -> str | None:
        gt = world.ground_truth()
        if robot_outcome == "captured":
            return "captured" if gt["ball_held"] else "not_held"
        return "held_but_missed" if gt["ball_held"] else None
    return label


class RingWhenAnnounced:
    """The camera ring of another process, attached by name on the first frame announced (the
    robot may start before the simulator has created it)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._ring = None

    def read(self, seq: int, slot: int, capture_time_us=None):
        if self._ring is None:
            from ers7.contract.frame_ring import FrameRing

            self._ring = FrameRing.attach(self.name)
        return self._ring.read(seq, slot, capture_time_us)

    def close(self) -> None:
        if self._ring is not None:
            self._ring.close()


