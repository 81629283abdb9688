"""The run loops: both sides in one process (``ers7 run``), or each alone (``ers7 sim``, ``ers7 robot``).

``run_scenario`` puts the body node (fieldsim) and the runtime link on one bus in one process:
in lockstep it interleaves them on one thread (body publishes a tick, the runtime answers, the
body advances), which is deterministic; in real time the body ticks on its own thread against
the wall clock.  ``run_body`` and ``run_robot`` are the two halves for ``ers7 sim`` and
``ers7 robot`` as separate processes.  What they run is built by :mod:`lab.sim.assembly`.
"""

from __future__ import annotations

import threading
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ers7.contract.bus import DEFAULT_BUS_URL, is_in_process, open_bus, parse_bus_url
from ers7.errors import ConfigError, LinkTimeout
from lab.sim import scenario as scenario_mod
from lab.sim.assembly import (RingWhenAnnounced, make_camera, make_controller, make_world, ring_name, start_pose,
                          truth_labeller)
from lab.sim.progress import RunProgress
from lab.media.recording import (FrameRecorder, TruthRecorder, drain_to, frames_path, open_recorder, truth_path,
                           write_meta)
from lab.sim.reports import body_report, robot_report


def lockstep_buffer(node, link, poll_s: float = 0.0, recorder=None) -> None:
    """One deterministic lockstep command buffer (four 8 ms frames) with both sides on this thread.

    The body publishes its Sync and samples, the runtime answers with a buffer of commands
    (``poll_s`` is how long one receive may wait: 0 on the in-process bus, where delivery is
    immediate), the body takes the answer and plays the buffer's frames.  Frames a fault lost
    simply leave their commands missing, which the body counts.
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
    if recorder:
        drain_to(*recorder)

    def hear() -> None:  # each 8 ms, what each side sent arrives, as on the robot
        link.drain()
        node.drain()

    node.advance_buffer(between=hear if poll_s == 0.0 else None)


def run_scenario(path: str | Path, *, bus_url: str = DEFAULT_BUS_URL, seed: int = 0, realtime: bool = False,
                 record: str | Path | None = None, max_ticks: int | None = None,
                 gait: str | Path | None = None, video: str | Path | None = None,
                 snapshot: str | Path | None = None, observer=None, progress: bool = False) -> dict:
    """Run a scenario with both sides in this process; returns the JSON-ready report.

    ``observer(node, world, controller)``, if given, is called after every lockstep command
    buffer (a lab-side tracer; it may read ground truth, the robot never does).  ``progress``:
    a bar on stderr when it is a terminal (:class:`lab.sim.progress.RunProgress`; lockstep only)."""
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
        truth_rec = None
        if record and not realtime:  # in real time the body runs on its own thread: no consistent samples
            truth_rec = stack.enter_context(TruthRecorder(record))
        elif record:
            truth_path(record).unlink(missing_ok=True)  # not this run's
        rng = np.random.default_rng(seed)
        world, driver = make_world(sc, rng)
        camera = make_camera(sc, world, seed, stack)
        controller = make_controller(sc, gait, ring=camera.ring if camera else None, seed=seed,
                                     truth=truth_labeller(world) if sc.kind == "acquire" else None)
        frame_recorder = None
        if record and camera is not None:
            camera = frame_recorder = FrameRecorder(camera)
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
            from lab.media.video import OwnCamera, RunRecorder, believed_ball_on_field, camera_on_field

            viewer = stack.enter_context(RunRecorder(world.field.geometry, video=video, snapshot=snapshot))
            own_camera = None if camera is not None else OwnCamera(world, np.random.default_rng([seed, 3]))
        # in lockstep the whole system runs on sim time, so the link's supervision does too
        link_clock = time.monotonic if realtime else (lambda: node.sim_time_s)
        perception = controller.perception
        link = stack.enter_context(Link(robot_bus, controller, clock=link_clock,
                                        on_frame_ready=perception.on_frame_ready if perception else None))
        if realtime:
            body = threading.Thread(target=node.run, kwargs={"max_ticks": limit}, name="ers7-body", daemon=True)
            body.start()
            link.run(max_wall_s=limit * 0.008 * 3 + 5)
            body.join(timeout=5)
            if rec:
                drain_to(*rec)
        else:
            poll_s = 0.0 if is_in_process(bus_url) else 0.05
            shown = stack.enter_context(RunProgress(limit, sc.name)) if progress else None
            while not (controller.finished or driver.finished) and node.stats.ticks < limit:
                tick = node.tick
                lockstep_buffer(node, link, poll_s, recorder=rec)
                if observer is not None:
                    observer(node, world, controller)
                if shown is not None:
                    shown(node, world, controller)
                if truth_rec is not None:
                    truth_rec.sample(node.sim_time_s, world.ground_truth(), controller)
                if viewer is not None:
                    if camera is not None:
                        yuv = camera.last.yuv if camera.last is not None and camera.frames else None
                    else:
                        yuv = own_camera.frame(node.servos.angle_rad) if tick % viewer.every_ticks == 0 else None
                    gt = world.ground_truth()
                    cam = believed = None
                    if tick % viewer.every_ticks == 0:  # only for a frame drawn; both only read
                        r = gt["robot"]
                        cam = camera_on_field(world, node.servos.angle_rad)
                        believed = believed_ball_on_field(controller, (r["x_mm"], r["y_mm"], r["heading_rad"]))
                    viewer.on_tick(tick, gt, yuv, controller.state_path, camera=cam, believed_ball=believed)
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
                                    "frames_dropped": ps.dropped,
                                    "errors": ps.errors, "ball_seen": ps.ball_seen, "frames_late": ps.late}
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
            frame_recorder.save(frames_path(record))
            report["recorded_camera_frames"] = len(frame_recorder.seqs)
        if truth_rec is not None:
            truth_rec.close()
            report["recorded_truth_samples"] = truth_rec.samples
    if record:
        write_meta(record, scenario=str(Path(path).resolve()), seed=seed,
                   gait=str(gait) if gait is not None else None, bus=bus_url,
                   clock="realtime" if realtime else "lockstep")
    return report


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
        out.update(_body_end(node, limit, max_ticks is not None, world_decides_end(sc)))
        out.update(node.driver.report())
        out["falls"] = node.world.ground_truth().get("falls", 0)
        if camera is not None:
            out["camera_frames"] = camera.frames
    out.update({"bus": bus_url, "wall_time_s": round(time.perf_counter() - wall0, 3),
                "clock": "realtime" if realtime else "lockstep", "runtime_done": node.peer_done})
    return out


def run_robot(*, bus_url: str, scenario: str | Path, max_wall_s: float | None,
              gait: str | Path | None = None, link_timeout_s: float | None = None) -> dict:
    """``ers7 robot``: the onboard software alone, serving the body over the bus until done.

    ``link_timeout_s``: wall seconds without a valid frame from the body before the link counts
    as lost (:class:`runtime.link.Link`'s watchdog, default ``LINK_TIMEOUT_S``; raise it on slow
    or emulated machines)."""
    from runtime.link import LINK_TIMEOUT_S, Link

    if link_timeout_s is None:
        link_timeout_s = LINK_TIMEOUT_S
    sc = scenario_mod.load_scenario(scenario)
    ring = RingWhenAnnounced(ring_name(bus_url)) if sc.world.get("camera", False) else None
    controller = make_controller(sc, gait, ring=ring)
    perception = controller.perception
    wall0 = time.perf_counter()
    with open_bus(bus_url) as bus, Link(bus, controller, link_timeout_s=link_timeout_s,
                                        on_frame_ready=perception.on_frame_ready if perception else None) as link:
        try:
            link.run(max_wall_s=max_wall_s)
        finally:
            if ring is not None:
                ring.close()
        out = robot_report(link, controller)
        out.update(_robot_end(link, controller, world_decides_end(sc)))
        if perception is not None:
            out["perception"] = {"frames_announced": perception.stats.announced,
                                 "frames_processed": perception.stats.processed,
                                 "frames_dropped": perception.stats.dropped}
    out.update({"bus": bus_url, "wall_time_s": round(time.perf_counter() - wall0, 3)})
    return out


#: ``ers7 sim`` / ``ers7 robot`` exit status of a run that ended on the peer's word ("done")
#: before this node's own side of the job was finished: not a success, and not a crash either.
EXIT_ENDED_BY_PEER = 3


def world_decides_end(sc) -> bool:
    """Whether the scenario's end is the world side's (a walk's driver counts the traversals)
    rather than the runtime's (its behaviour finishes: posture, acquisition trials)."""
    return sc is not None and sc.kind == "walk"


def _body_end(node, limit, asked: bool, world_ends: bool) -> dict:
    """``finished`` and ``ended_by`` of a body run.  The run's job is the world's (a walk) or
    the runtime's (everything else): a runtime's "done" finishes the second kind, and ends the
    first before its time.  ``asked``: the tick limit is the user's ``--ticks`` (``max_ticks``),
    not the scenario's time limit (``time_limit``)."""
    if node.driver.finished:
        return {"finished": True, "ended_by": "self"}
    if node.peer_done:
        return {"finished": not world_ends, "ended_by": "peer"}
    if limit is not None and node.stats.ticks >= limit:
        return {"finished": False, "ended_by": "max_ticks" if asked else "time_limit"}
    return {"finished": False, "ended_by": "stopped"}


def _robot_end(link, controller, world_ends: bool) -> dict:
    """``finished`` and ``ended_by`` of a runtime run: the body's "done" finishes a walk, whose
    end is the world's to decide, and ends anything else before the runtime's job was done."""
    if controller.finished:
        return {"finished": True, "ended_by": "self"}
    if link.body_done:
        return {"finished": world_ends, "ended_by": "peer"}
    return {"finished": False, "ended_by": "timeout"}


def exit_status(report: dict) -> int:
    """0 for a finished run, :data:`EXIT_ENDED_BY_PEER` (3) for one the peer ended before its
    time, 1 otherwise (``ers7 sim --ticks N`` that played its N ticks is finished as asked: 0)."""
    if report.get("finished") or report.get("ended_by") == "max_ticks":
        return 0
    return EXIT_ENDED_BY_PEER if report.get("ended_by") == "peer" else 1
