"""Wiring both sides of the robot together: the only module that imports fieldsim *and* runtime.

``run_scenario`` puts the body node (fieldsim) and the runtime link on one bus in one process:
in lockstep it interleaves them on one thread (body publishes a tick, the runtime answers, the
body advances), which is deterministic; in real time the body ticks on its own thread against
the wall clock.  ``run_body`` and ``run_robot`` are the two halves for ``ers7 sim`` and
``ers7 robot`` as separate processes.
"""

from __future__ import annotations

import math
import threading
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ers7 import scenario as scenario_mod
from ers7.contract.bus import DEFAULT_BUS_URL, is_in_process, open_bus, parse_bus_url
from ers7.errors import ConfigError, LinkTimeout

RECORD_SUFFIXES = (".log", ".asc", ".blf")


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
    world.place_robot(float(r.get("x_mm", -1500.0)), float(r.get("y_mm", 0.0)),
                      math.radians(float(r.get("heading_deg", 0.0))))
    if "ball" in sc.world:
        world.place_ball(float(sc.world["ball"]["x_mm"]), float(sc.world["ball"]["y_mm"]))
    if sc.kind == "walk":
        return world, TraversalDriver(world, rng, **scenario_mod.timing_settings(sc))
    if sc.kind in ("acquire", "gait-trial"):
        from fieldsim.drivers import ExperimenterDriver

        return world, ExperimenterDriver(world, rng, **scenario_mod.experimenter_settings(sc))
    return world, WorldDriver()


def make_controller(sc: scenario_mod.Scenario, gait: str | Path | None = None, *, ring=None, seed: int = 0,
                    truth=None):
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
        percepts = WorldModelPercepts(Perception(ring))
        if sc.kind == "acquire":
            cfg = {k: t[k] for k in ("capture_sensor", "trials", "trial_timeout_s", "default_kick") if k in t}
            ctl = AcquisitionController(t["gait"], t["policy"], percepts, rng=np.random.default_rng([seed, 4]),
                                        config=AcquisitionConfig(**cfg), ground_truth_outcome=truth)
        else:
            cfg = {k: t[k] for k in ("landmark_a", "landmark_b", "traversals", "start_dist_mm", "finish_dist_mm")
                   if k in t}
            ctl = GaitTrialController(t["gait"], percepts, config=GaitTrialConfig(**cfg))
        ctl.perception = percepts.perception
        return ctl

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
    if pose is None and sc.kind in ("walk", "acquire", "gait-trial"):
        from runtime.motion import MotionEngine

        settings = scenario_mod.walk_settings if sc.kind == "walk" else scenario_mod.trial_settings
        return MotionEngine(settings(sc, gait)["gait"]).step(0.0)
    return pose


def open_recorder(stack: ExitStack, bus_url: str, path: str | Path):
    """A bus that hears all traffic and a python-can writer chosen by the file's extension."""
    import can

    p = Path(path)
    if p.suffix not in RECORD_SUFFIXES:
        raise ConfigError(f"record file {str(p)!r}: extension {p.suffix!r} is not valid; "
                          f"valid: {', '.join(RECORD_SUFFIXES)}")
    p.parent.mkdir(parents=True, exist_ok=True)
    bus = stack.enter_context(open_bus(bus_url))
    writer = can.Logger(str(p))
    stack.callback(writer.stop)
    return bus, writer, [0]


def _drain_to(bus, writer, count: list[int]) -> None:
    while (m := bus.recv(0.0)) is not None:
        writer(m)
        count[0] += 1


def lockstep_tick(node, link, poll_s: float = 0.0, recorder=None) -> None:
    """One deterministic lockstep tick with both sides on this thread.

    The body publishes, the runtime answers (``poll_s`` is how long one receive may wait: 0 on
    the in-process bus, where delivery is immediate), the body takes the answer and advances.
    A tick the runtime could not answer (frames lost) ends without a command, which the body
    counts as missing.
    """
    node.publish_tick()
    if poll_s == 0.0:
        # in process, delivery is immediate: one pass each way settles the tick, and a frame that
        # a fault lost is simply missing (the body counts the missing command)
        link.drain()
        node.drain()
    else:
        deadline = time.monotonic() + node.lockstep_timeout_s
        while link.last_done_tick != node.tick and time.monotonic() < deadline:
            link.poll(poll_s)
        node.wait_tick_done()
    if recorder:
        _drain_to(*recorder)
    node.advance()


def body_report(node) -> dict:
    st = node.stats
    return {
        "ticks": st.ticks,
        "robot_time_s": round(node.sim_time_s, 3),
        "commands": st.commands,
        "late_commands": st.late_commands,
        "missing_commands": st.missing_commands,
        "overruns": st.overruns,
        "lockstep_timeouts": st.lockstep_timeouts,
        "servo_clamped_commands": node.servos.clamped_commands,
        "rejected_frames": node.validator.rejected_total,
        "rejected_by_reason": dict(node.validator.rejected),
        "tx_errors": st.tx_errors,
        **st.latency_summary(),
    }


def robot_report(link, controller) -> dict:
    out = dict(controller.report_dict()) if hasattr(controller, "report_dict") else {}
    st = link.stats
    out.update({
        "finished": bool(controller.finished),
        "rejected_frames": link.validator.rejected_total,
        "rejected_by_reason": dict(link.validator.rejected),
        "link_losses": st.link_losses,
        "link_restores": st.link_restores,
        "incomplete_ticks": st.incomplete_ticks,
        "tx_errors": st.tx_errors,
    })
    return out


def ring_name(bus_url: str) -> str:
    """The camera ring's shared-memory name for a bus, so ``ers7 robot`` finds ``ers7 sim``'s."""
    u = parse_bus_url(bus_url)
    return f"ers7-{u.interface}-{u.channel}"


def make_camera(sc: scenario_mod.Scenario, world, seed: int, stack: ExitStack, name: str | None = None):
    """The head camera and its shared-memory ring, if the scenario's robot has one.

    ``name`` names the ring for a runtime in another process; a stale ring of that name (left by
    a crashed run) is removed first.
    """
    if not sc.world.get("camera", False):
        return None
    from multiprocessing import shared_memory

    from ers7.contract.frame_ring import FrameRing
    from fieldsim.camera import CameraRenderer
    from fieldsim.camera_node import CameraNode

    if name is not None:
        try:
            stale = shared_memory.SharedMemory(name=name, create=False)
        except FileNotFoundError:
            pass
        else:
            stale.close()
            stale.unlink()
    ring = stack.enter_context(FrameRing.create(name=name, n_slots=4))
    renderer = CameraRenderer(world.field.geometry, ball_radius_mm=world.ball.radius_mm)
    return CameraNode(ring, renderer, np.random.default_rng([seed, 2]))


class _FrameRecorder:
    """Keeps every frame the camera writes, for ``--record`` (``LOG.frames.npz``, used by replay)."""

    def __init__(self, camera) -> None:
        self.camera = camera
        self.seqs: list[int] = []
        self.times_us: list[int] = []
        self.images: list[np.ndarray] = []

    def __getattr__(self, name):
        return getattr(self.camera, name)

    def on_tick(self, tick, sim_time_us, world, measured_rad, truth: bool = False):
        out = self.camera.on_tick(tick, sim_time_us, world, measured_rad, truth)
        for seq, _slot, t_us in out:
            self.seqs.append(int(seq))
            self.times_us.append(int(t_us))
            self.images.append(self.camera.last.yuv.copy())
        return out

    def save(self, path: Path) -> None:
        np.savez_compressed(path, seq=np.array(self.seqs, np.int64), capture_time_us=np.array(self.times_us, np.int64),
                            images=np.array(self.images, np.uint8))


def _truth_labeller(world):
    """Ground truth's verdict on a finished acquisition trial: was the ball really held?"""
    def label(trial_index: int, robot_outcome: str) -> str | None:
        gt = world.ground_truth()
        if robot_outcome == "captured":
            return "captured" if gt["ball_held"] else "not_held"
        return "held_but_missed" if gt["ball_held"] else None
    return label


def run_scenario(path: str | Path, *, bus_url: str = DEFAULT_BUS_URL, seed: int = 0, realtime: bool = False,
                 record: str | Path | None = None, max_ticks: int | None = None,
                 gait: str | Path | None = None, video: str | Path | None = None,
                 snapshot: str | Path | None = None) -> dict:
    """Run a scenario with both sides in this process; returns the JSON-ready report."""
    from fieldsim.node import VirtualERS7
    from runtime.link import Link

    sc = scenario_mod.load_scenario(path)
    parse_bus_url(bus_url)
    limit = sc.max_ticks if max_ticks is None else max_ticks
    wall0 = time.perf_counter()
    with ExitStack() as stack:
        body_bus = stack.enter_context(open_bus(bus_url))
        robot_bus = stack.enter_context(open_bus(bus_url))
        rec = open_recorder(stack, bus_url, record) if record else None
        rng = np.random.default_rng(seed)
        world, driver = make_world(sc, rng)
        camera = make_camera(sc, world, seed, stack)
        controller = make_controller(sc, gait, ring=camera.ring if camera else None, seed=seed,
                                     truth=_truth_labeller(world) if sc.kind == "acquire" else None)
        frame_recorder = None
        if record and camera is not None:
            camera = frame_recorder = _FrameRecorder(camera)
        faults = scenario_mod.bus_faults(sc)
        if faults.any:
            from fieldsim.faults import FaultyBus

            # its own stream, so the world's noise is the same with and without faults
            body_bus = FaultyBus(body_bus, faults, np.random.default_rng([seed, 1]))
        if faults.camera:
            if camera is None:
                raise ConfigError(f"{sc.path} [faults]: camera faults need [world] camera = true")
            from fieldsim.faults import FaultyCamera

            camera = FaultyCamera(camera, faults, np.random.default_rng([seed, 5]))
        node = stack.enter_context(VirtualERS7(body_bus, rng, world, driver=driver, camera=camera,
                                               clock="realtime" if realtime else "lockstep",
                                               initial_rad=start_pose(sc, gait)))
        viewer = None
        if video or snapshot:
            if not hasattr(world, "field"):
                raise ConfigError("--video and --snapshot need a field world ([world] type = \"field\")")
            from ers7.video import OwnCamera, RunRecorder

            viewer = RunRecorder(world.field.geometry, video=video, snapshot=snapshot)
            own_camera = None if camera is not None else OwnCamera(world, np.random.default_rng([seed, 3]))
        # in lockstep the whole system runs on sim time, so the link's supervision does too
        link_clock = time.monotonic if realtime else (lambda: node.sim_time_s)
        perception = getattr(controller, "perception", None)
        link = stack.enter_context(Link(robot_bus, controller, clock=link_clock,
                                        on_frame_ready=perception.on_frame_ready if perception else None))
        if realtime:
            body = threading.Thread(target=node.run, kwargs={"max_ticks": limit}, name="ers7-body", daemon=True)
            body.start()
            link.run(max_wall_s=limit * 0.008 * 3 + 5)
            body.join(timeout=5)
            if rec:
                _drain_to(*rec)
        else:
            poll_s = 0.0 if is_in_process(bus_url) else 0.05
            while not (controller.finished or driver.finished) and node.stats.ticks < limit:
                tick = node.tick
                lockstep_tick(node, link, poll_s, recorder=rec)
                if viewer is not None:
                    label = getattr(controller, "state_path", sc.kind)
                    if camera is not None:
                        yuv = camera.last.yuv if camera.last is not None and camera.frames else None
                    else:
                        yuv = own_camera.frame(node.servos.angle_rad) if tick % viewer.every_ticks == 0 else None
                    viewer.on_tick(tick, world.ground_truth(), yuv, label() if callable(label) else str(label))
        wall = time.perf_counter() - wall0
        report = {"scenario": sc.name, "kind": sc.kind, "bus": bus_url, "seed": seed,
                  "clock": "realtime" if realtime else "lockstep"}
        report.update(robot_report(link, controller))
        report["finished"] = bool(controller.finished or driver.finished)
        report.update(driver.report())
        report["falls"] = world.ground_truth().get("falls", 0)
        if faults.any or faults.camera:
            report["faults"] = body_bus.stats.as_dict() if faults.any else {}
            if faults.camera:
                report["faults"].update(camera.as_dict())
        if perception is not None:
            ps = perception.stats
            report["perception"] = {"frames_announced": ps.announced, "frames_processed": ps.processed,
                                    "frames_skipped": ps.skipped, "frames_dropped": ps.dropped,
                                    "errors": ps.errors, "ball_seen": ps.ball_seen}
        if camera is not None:
            report["camera"] = {"frames": camera.frames, "ring": {"written": camera.ring.stats.written,
                                                                   "dropped": dict(camera.ring.stats.dropped)}}
        if viewer is not None:
            report.update(viewer.close())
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
        if rec:
            report["recorded_frames"] = rec[2][0]
            report["record"] = str(record)
        if frame_recorder is not None:
            from ers7.replay import frames_path

            frame_recorder.save(frames_path(record))
            report["recorded_camera_frames"] = len(frame_recorder.seqs)
    if record:
        from ers7.replay import write_meta

        write_meta(record, scenario=str(Path(path).resolve()), seed=seed,
                   gait=str(gait) if gait is not None else None, bus=bus_url,
                   clock="realtime" if realtime else "lockstep")
    return report


class _RingWhenAnnounced:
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


def run_body(*, bus_url: str, scenario: str | Path | None, seed: int, realtime: bool,
             max_ticks: int | None, wait_s: float, lockstep_timeout_s: float = 2.0) -> dict:
    """``ers7 sim``: the body node alone; waits up to ``wait_s`` for the runtime to appear."""
    from fieldsim.node import VirtualERS7

    sc = scenario_mod.load_scenario(scenario) if scenario else None
    rng = np.random.default_rng(seed)
    world, driver = make_world(sc, rng) if sc else (None, None)
    start = start_pose(sc) if sc else None
    limit = max_ticks if max_ticks is not None else (sc.max_ticks if sc else None)
    wall0 = time.perf_counter()
    with ExitStack() as stack:
        camera = make_camera(sc, world, seed, stack, name=ring_name(bus_url)) if sc else None
        bus = stack.enter_context(open_bus(bus_url))
        node = stack.enter_context(VirtualERS7(bus, rng, world, driver=driver, camera=camera,
                                               clock="realtime" if realtime else "lockstep",
                                               initial_rad=start, lockstep_timeout_s=lockstep_timeout_s))
        if not node.wait_for_runtime(wait_s):
            raise LinkTimeout(f"no runtime on {bus_url} within {wait_s} s (start `ers7 robot --bus {bus_url}`)")
        node.run(max_ticks=limit)
        out = body_report(node)
        out.update(node.driver.report())
        out["falls"] = node.world.ground_truth().get("falls", 0)
        if camera is not None:
            out["camera_frames"] = camera.frames
    out.update({"bus": bus_url, "wall_time_s": round(time.perf_counter() - wall0, 3),
                "clock": "realtime" if realtime else "lockstep", "runtime_done": node.peer_done})
    return out


def run_robot(*, bus_url: str, scenario: str | Path, max_wall_s: float | None,
              gait: str | Path | None = None) -> dict:
    """``ers7 robot``: the onboard software alone, serving the body over the bus until done."""
    from runtime.link import Link

    sc = scenario_mod.load_scenario(scenario)
    ring = _RingWhenAnnounced(ring_name(bus_url)) if sc.world.get("camera", False) else None
    controller = make_controller(sc, gait, ring=ring)
    perception = getattr(controller, "perception", None)
    wall0 = time.perf_counter()
    with open_bus(bus_url) as bus, Link(bus, controller,
                                        on_frame_ready=perception.on_frame_ready if perception else None) as link:
        try:
            link.run(max_wall_s=max_wall_s)
        finally:
            if ring is not None:
                ring.close()
        out = robot_report(link, controller)
        out["finished"] = bool(controller.finished or link.body_done)
        if perception is not None:
            out["perception"] = {"frames_processed": perception.stats.processed,
                                 "frames_dropped": perception.stats.dropped}
    out.update({"bus": bus_url, "wall_time_s": round(time.perf_counter() - wall0, 3)})
    return out
