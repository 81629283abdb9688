"""One simulation session: a scenario's whole stack built once, stepped a command buffer at a time.

A :class:`Session` puts the body node (``fieldsim``: world, servos, camera, the experimenter's
driver) and the runtime link (the robot's controller) on one bus, in one process.  In lockstep
(the default) :meth:`Session.step` plays one 32 ms command buffer with both sides on this
thread, which is deterministic; in real time :meth:`Session.run` ticks the body on its own thread
against the wall clock.  Every front end builds the same object: ``ers7 run``
(:func:`lab.sim.run.run_scenario`), the Gymnasium environments (a controller of their own), the
benches, and ``ers7 sim`` / ``ers7 robot``, each a session of one side (``side="body"``: the body
serves a runtime in another process, its camera ring named for it; ``side="robot"``: the runtime
serves a body in another process).  ``ers7 replay`` builds the robot side's controller the same
way (:func:`lab.sim.assembly.make_controller`) and feeds it a recorded log.

What a front end wants to see or keep comes in as :class:`Observer` objects -- the progress bar,
the video, the bus/camera/truth recordings, a tracer -- never as branches here.  Observers only
read: the world's ground truth never reaches the robot through them.

>>> from lab.sim.scenario import load_scenario, SCENARIOS_DIR
>>> with Session(load_scenario(SCENARIOS_DIR / "posture.toml"), bus_url="local:doc-session") as s:
...     s.step(); s.node.tick
4
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from contextlib import ExitStack
from typing import Any

from ers7.contract.bus import DEFAULT_BUS_URL, is_in_process, open_bus, parse_bus_url
from ers7.errors import ConfigError, LinkTimeout
from lab.sim.assembly import RingWhenAnnounced, make_camera, make_controller, make_world, ring_name, start_pose
from lab.sim.reports import body_report, robot_report
from lab.sim.scenario import GaitRef, Scenario, as_scenario
from lab.sim.streams import Stream, stream_rng, world_rng

__all__ = ["Session", "Observer", "Tracer", "lockstep_buffer", "SIDES"]

#: what a session builds: both sides in this process, or one of them (the other is another process's)
SIDES = ("both", "body", "robot")


class Observer:
    """What a session calls an observer at each stage; every hook is optional (these do nothing).

    * ``on_build(session)``: the world, driver, camera and controller exist, the body node and
      the link do not yet; an observer may wrap ``session.camera`` (a frame recorder does).
    * ``on_answer(session)``: inside a lockstep buffer, after the runtime answered and before the
      body plays it (a bus recorder drains its bus here).
    * ``on_buffer(session)``: after each lockstep buffer.
    * ``on_end(session, report)``: the run is over; add to its report.
    * ``on_close(session, ok)``: after the session's resources are closed (``ok``: no error).
    """

    def on_build(self, session: Session) -> None: ...
    def on_answer(self, session: Session) -> None: ...
    def on_buffer(self, session: Session) -> None: ...
    def on_end(self, session: Session, report: dict) -> None: ...
    def on_close(self, session: Session, ok: bool) -> None: ...


class Tracer(Observer):
    """A function ``fn(node, world, controller)`` called after every lockstep buffer (a lab-side
    tracer: it may read ground truth; the robot never does)."""

    def __init__(self, fn: Callable[[Any, Any, Any], None]) -> None:
        self.fn = fn

    def on_buffer(self, session: Session) -> None:
        self.fn(session.node, session.world, session.controller)


def lockstep_buffer(node, link, poll_s: float = 0.0, answered: Callable[[], None] | None = None) -> None:
    """One deterministic lockstep command buffer (four 8 ms frames) with both sides on this thread.

    The body publishes its Sync and samples, the runtime answers with a buffer of commands
    (``poll_s`` is how long one receive may wait: 0 on the in-process bus, where delivery is
    immediate), ``answered()`` runs, the body takes the answer and plays the buffer's frames.
    Frames a fault lost simply leave their commands missing, which the body counts.
    """
    node.publish_buffer()
    if poll_s == 0.0:
        # in process, delivery is immediate: one pass each way settles the buffer
        link.drain()
        node.drain()
    else:
        deadline = time.monotonic() + node.lockstep_timeout_s
        while link.last_done_tick != node.buffer_tick and time.monotonic() < deadline:
            link.poll(poll_s)
        node.wait_buffer_done()
    if answered is not None:
        answered()

    def hear() -> None:  # each 8 ms, what each side sent arrives, as on the robot
        link.drain()
        node.drain()

    node.advance_buffer(between=hear if poll_s == 0.0 else None)


class Session:
    """A scenario's body and runtime on one bus in this process (module docstring).

    ``scenario``: a :class:`~lab.sim.scenario.Scenario` (or a scenario file's path, read here);
    ``gait`` overrides its gait; ``max_ticks`` its time limit; ``controller(session)``, if given,
    builds the robot side instead of the scenario kind's (the Gymnasium environments' agent).
    A context manager; :meth:`close` is idempotent.  Raises ``ConfigError`` for a bad scenario or
    bus URL.
    """

    def __init__(self, scenario: Scenario | str, *, bus_url: str = DEFAULT_BUS_URL, seed: int = 0,
                 gait: GaitRef | None = None, realtime: bool = False, max_ticks: int | None = None,
                 observers: Iterable[Observer] = (), controller: Callable[[Session], Any] | None = None,
                 side: str = "both", lockstep_timeout_s: float | None = None,
                 link_timeout_s: float | None = None) -> None:
        if side not in SIDES:
            raise ConfigError(f"session side {side!r} is not valid; valid: {', '.join(SIDES)}")
        self.scenario = as_scenario(scenario)
        parse_bus_url(bus_url)
        self.side = side
        self._lockstep_timeout_s, self._link_timeout_s = lockstep_timeout_s, link_timeout_s
        self._ring = None
        self.bus_url, self.seed, self.gait, self.realtime = bus_url, int(seed), gait, bool(realtime)
        self.limit_ticks = self.scenario.max_ticks if max_ticks is None else int(max_ticks)
        self.observers = list(observers)
        self._make_controller = controller
        self._stack = ExitStack()
        self._closed = False
        self._wall0 = time.perf_counter()
        self.node = self.link = self.world = self.driver = self.camera = self.controller = None
        self.buffer_start_tick = 0
        try:
            self._build()
        except BaseException:
            self._close(ok=False)
            raise

    # --- building ------------------------------------------------------------------------------

    def _build(self) -> None:
        if self.side == "robot":
            return self._build_robot()
        from fieldsim.node import VirtualERS7
        from runtime.link import Link

        sc, stack, seed = self.scenario, self._stack, self.seed
        self.body_bus = stack.enter_context(open_bus(self.bus_url))
        if self.side == "both":
            self.robot_bus = stack.enter_context(open_bus(self.bus_url))
        self.rng = world_rng(seed)
        self.world, self.driver = make_world(sc, self.rng)
        # alone, the camera's ring is named, so that the runtime's process finds it
        self.camera = make_camera(sc, self.world, seed, stack, name=ring_name(self.bus_url) if self.side == "body"
                                  else None)
        if self.side == "body":
            pass  # the robot side is another process's
        elif self._make_controller is not None:
            self.controller = self._make_controller(self)
        else:
            truth = sc.kind_spec.truth(self.world)
            self.controller = make_controller(sc, self.gait, ring=self.camera.ring if self.camera else None,
                                              seed=seed, truth=truth)
        for o in self.observers:
            o.on_build(self)
        faults = self.faults = sc.faults
        if faults.any:
            from fieldsim.faults import FaultyBus

            # its own stream, so the world's noise is the same with and without faults
            self.body_bus = FaultyBus(self.body_bus, faults, stream_rng(seed, Stream.BUS_FAULTS))
        if faults.camera:
            from fieldsim.faults import FaultyCamera

            self.camera = FaultyCamera(self.camera, faults, stream_rng(seed, Stream.CAMERA_FAULTS))
        timeout = {} if self._lockstep_timeout_s is None else {"lockstep_timeout_s": self._lockstep_timeout_s}
        self.node = stack.enter_context(VirtualERS7(self.body_bus, self.rng, self.world, driver=self.driver,
                                                    camera=self.camera, clock=self.clock,
                                                    initial_rad=start_pose(sc, self.gait), **timeout))
        if self.side == "body":
            return
        # in lockstep the whole system runs on sim time, so the link's supervision does too
        link_clock = time.monotonic if self.realtime else (lambda: self.node.sim_time_s)
        self.perception = getattr(self.controller, "perception", None)
        self.link = stack.enter_context(Link(self.robot_bus, self.controller, clock=link_clock,
                                             on_frame_ready=self.perception.on_frame_ready if self.perception else None))
        self._poll_s = 0.0 if is_in_process(self.bus_url) else 0.05

    def _build_robot(self) -> None:
        """The runtime alone, serving a body in another process over the bus (``ers7 robot``):
        its camera frames come through that process's named ring, attached when first announced."""
        from runtime.link import LINK_TIMEOUT_S, Link

        sc = self.scenario
        self._ring = RingWhenAnnounced(ring_name(self.bus_url)) if sc.world.camera else None
        if self._ring is not None:
            self._stack.callback(self._ring.close)
        self.controller = make_controller(sc, self.gait, ring=self._ring, seed=self.seed)
        self.robot_bus = self._stack.enter_context(open_bus(self.bus_url))
        self.perception = getattr(self.controller, "perception", None)
        timeout = LINK_TIMEOUT_S if self._link_timeout_s is None else self._link_timeout_s
        self.link = self._stack.enter_context(Link(self.robot_bus, self.controller, link_timeout_s=timeout,
                                                   on_frame_ready=self.perception.on_frame_ready if self.perception
                                                   else None))

    @property
    def clock(self) -> str:
        return "realtime" if self.realtime else "lockstep"

    # --- stepping ------------------------------------------------------------------------------

    @property
    def done(self) -> bool:
        """The robot or the world has finished, or the time limit is reached."""
        return bool(self.controller.finished or self.driver.finished) or self.node.stats.ticks >= self.limit_ticks

    @property
    def finished(self) -> bool:
        """The scenario's job is done (not merely out of time)."""
        return bool(self.controller.finished or self.driver.finished)

    def step(self) -> None:
        """One lockstep command buffer, then every observer's ``on_buffer``."""
        self.buffer_start_tick = self.node.tick  # the tick this buffer starts at (observers read it)
        lockstep_buffer(self.node, self.link, self._poll_s, answered=self._answered if self.observers else None)
        for o in self.observers:
            o.on_buffer(self)

    def _answered(self) -> None:
        for o in self.observers:
            o.on_answer(self)

    def run(self) -> dict:
        """Play the scenario to its end (lockstep: buffer by buffer; real time: the body on its
        own thread against the wall clock) and return its report.  Both sides only."""
        if self.side != "both":
            raise ConfigError(f"Session.run plays both sides; this one is the {self.side}'s alone "
                              f"(serve_body / serve_robot)")
        if self.realtime:
            body = threading.Thread(target=self.node.run, kwargs={"max_ticks": self.limit_ticks}, name="ers7-body",
                                    daemon=True)
            body.start()
            self.link.run(max_wall_s=self.limit_ticks * 0.008 * 3 + 5)
            body.join(timeout=5)
        else:
            while not self.done:
                self.step()
        return self.report()

    def serve_body(self, wait_s: float) -> None:
        """The body alone (``ers7 sim``): wait up to ``wait_s`` wall seconds for a runtime on the
        bus, then play to the time limit or until the runtime says it is done.  Raises
        ``LinkTimeout`` when none appears."""
        if self.side != "body":
            raise ConfigError(f"serve_body: this session's side is {self.side!r}")
        if not self.node.wait_for_runtime(wait_s):
            raise LinkTimeout(f"no runtime on {self.bus_url} within {wait_s} s (start `ers7 robot --bus {self.bus_url}`)")
        self.node.run(max_ticks=self.limit_ticks)

    def serve_robot(self, max_wall_s: float | None) -> None:
        """The runtime alone (``ers7 robot``): serve the body until it or the runtime is done, or
        ``max_wall_s`` passes."""
        if self.side != "robot":
            raise ConfigError(f"serve_robot: this session's side is {self.side!r}")
        self.link.run(max_wall_s=max_wall_s)

    # --- the report ----------------------------------------------------------------------------

    def report(self) -> dict:
        """The JSON-ready report of the run so far: the robot's and the world's sides, the bus,
        the camera and perception, each observer's additions."""
        sc, link, controller, node = self.scenario, self.link, self.controller, self.node
        wall = time.perf_counter() - self._wall0
        report = {"scenario": sc.name, "kind": sc.kind, "bus": self.bus_url, "seed": self.seed, "clock": self.clock}
        report.update(robot_report(link, controller))
        report["finished"] = self.finished
        report.update(self.driver.report())
        sc.kind_spec.complete_report(report, self.driver, sc)
        report["falls"] = self.world.ground_truth().get("falls", 0)
        faults = self.faults
        if faults.any or faults.camera:
            report["faults"] = self.body_bus.stats.as_dict() if faults.any else {}
            if faults.camera:
                report["faults"].update(self.camera.as_dict())
        if self.perception is not None:
            ps = self.perception.stats
            report["perception"] = {"frames_announced": ps.announced, "frames_processed": ps.processed,
                                    "frames_dropped": ps.dropped,
                                    "errors": ps.errors, "ball_seen": ps.ball_seen, "frames_late": ps.late}
        if self.camera is not None:
            report["camera"] = {"frames": self.camera.frames,
                                "ring": {"written": self.camera.ring.stats.written,
                                         "dropped": dict(self.camera.ring.stats.dropped)}}
        for o in self.observers:
            o.on_end(self, report)
        body = body_report(node)
        report["rejected_frames"] += body["rejected_frames"]
        report.update({
            "robot_time_s": body["robot_time_s"],
            "wall_time_s": round(wall, 3),
            "realtime_factor": round(body["robot_time_s"] / wall, 2) if wall > 0 else None,
            "late_commands": body["late_commands"],
            "missing_commands": body["missing_commands"],
            "servo_clamped_commands": body["servo_clamped_commands"],
            "body": body,
        })
        return report

    # --- resources -----------------------------------------------------------------------------

    def _close(self, ok: bool) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._stack.close()
        finally:
            for o in self.observers:
                o.on_close(self, ok)

    def close(self) -> None:
        self._close(ok=True)

    def __enter__(self) -> Session:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self._close(ok=exc_type is None)
