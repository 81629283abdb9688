"""Assembling a scenario's two sides: the world and its experimenter, the camera, the robot's controller.

The world side comes from ``fieldsim`` (field, body, camera), the robot side from ``runtime`` and
``behaviors``; this module only builds them from a scenario and hands each its collaborators.
Ground truth reaches the robot side only as the optional outcome labeller, which the trial
records beside the robot's own labels and never decides by.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from contextlib import ExitStack
from typing import TYPE_CHECKING

import numpy as np

from ers7.contract.bus import parse_bus_url
from ers7.errors import ConfigError
from ers7.validation import located
from lab.sim.scenario import GaitRef, RobotPlacement, Scenario
from lab.sim.streams import Stream, stream_rng

if TYPE_CHECKING:
    from runtime.controller import RobotController


def make_world(sc: Scenario, rng: np.random.Generator):
    """The world side of a scenario: (world, driver)."""
    from fieldsim.drivers import WorldDriver
    from fieldsim.world import EmptyWorld

    if not sc.world.field:
        return EmptyWorld(), WorldDriver()
    from fieldsim.field_world import FieldWorld
    from fieldsim.tolerances import BodyTolerances
    from fieldsim.world import Battery

    # the robot as built: its unit's true camera, neck, legs and joint sensors (the runtime stays nominal)
    world = FieldWorld(battery=Battery(capacity_s=float(sc.world.battery_s)),
                       tolerances=BodyTolerances.sample(sc.world.robot_unit))
    r = sc.world.robot if sc.world.robot is not None else RobotPlacement()
    try:  # the field refuses a place off it (ValueError): name the file
        world.place_robot(float(r.x_mm), float(r.y_mm), math.radians(float(r.heading_deg)))
    except ValueError as e:
        raise ConfigError(f"{sc.origin}: [world] robot = {dataclasses.asdict(r)!r}: {e}") from e
    if sc.world.ball is not None:
        b = sc.world.ball
        try:
            world.place_ball(float(b.x_mm), float(b.y_mm))
        except ValueError as e:
            raise ConfigError(f"{sc.origin}: [world] ball = {dataclasses.asdict(b)!r}: {e}") from e
    with located(sc.where()):
        return world, sc.kind_spec.driver(sc, world, rng)


def make_controller(sc: Scenario, gait: GaitRef | None = None, *, ring=None, seed: int = 0,
                    truth=None) -> RobotController:
    """The robot side of a scenario; ``gait`` overrides its gait.

    ``ring`` is the camera's frame ring (in process) for the robots that see; ``truth`` an
    optional ground-truth labeller of trial outcomes (recorded beside the robot's own labels).
    """
    if gait is not None and not sc.kind_spec.takes_gait:
        raise ConfigError(f"--gait applies to walk scenarios; {sc.origin} is a {sc.kind} scenario")
    return sc.kind_spec.controller(sc, gait, ring=ring, seed=seed, truth=truth)


def start_pose(sc: Scenario, gait: GaitRef | None = None):
    """Joint angles at tick 0: the scenario's start pose, or for a kind that walks the gait's stance."""
    pose = sc.start_pose_rad()
    if pose is None:
        g = sc.kind_spec.gait(sc, gait) if sc.kind_spec.takes_gait else None
        if g is not None:
            from runtime.motion import MotionEngine

            return MotionEngine(g).step(0.0)
    return pose


def ring_name(bus_url: str) -> str:
    """The camera ring's shared-memory name for a bus, so ``ers7 robot`` finds ``ers7 sim``'s."""
    u = parse_bus_url(bus_url)
    return f"ers7-{u.interface}-{u.channel}"


def make_camera(sc: Scenario, world, seed: int, stack: ExitStack, name: str | None = None):
    """The head camera and its shared-memory ring, if the scenario's robot has one.

    ``name`` names the ring for a runtime in another process; a stale ring of that name (left by
    a crashed run) is removed first, and a ring of that name that a live process owns is refused
    (:class:`~ers7.contract.frame_ring.FrameRingError`).
    """
    if not sc.world.camera:
        return None
    from ers7.contract.frame_ring import FrameRing
    from fieldsim.camera import CameraRenderer
    from fieldsim.camera_node import CameraNode

    if name is not None:
        dead = FrameRing.remove_stale(name)  # refuses, touching nothing, when a live process owns it
        if dead is not None:
            logging.getLogger(__name__).warning("removed stale frame ring %r of process %d", name, dead)
    ring = stack.enter_context(FrameRing.create(name=name, n_slots=4))
    # the scenario's robot's camera (its vignette, noise, colour response, true intrinsics), under
    # the run's light
    renderer = CameraRenderer(world.field.geometry, ball_radius_mm=world.ball.radius_mm,
                              unit=sc.world.robot_unit, lighting_rng=stream_rng(seed, Stream.LIGHTING),
                              tolerances=world.tolerances)
    return CameraNode(ring, renderer, stream_rng(seed, Stream.CAMERA))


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


