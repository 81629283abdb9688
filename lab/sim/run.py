"""The run loops: both sides in one process (``ers7 run``), or each alone (``ers7 sim``, ``ers7 robot``).

``run_scenario`` plays a :class:`lab.sim.session.Session` to its end with the observers its
options ask for (progress, a tracer) and any others given (:mod:`lab.media.observers`: recording,
video).  ``run_body`` and ``run_robot`` are the
two halves for ``ers7 sim`` and ``ers7 robot`` as separate processes.  What they run is built by
:mod:`lab.sim.assembly` from the scenario's kind (:mod:`lab.sim.kinds`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path

from ers7.contract.bus import DEFAULT_BUS_URL
from lab.sim.reports import body_report, robot_report
from lab.sim.scenario import GaitRef, Scenario, as_scenario
from lab.sim.session import Observer, Session, Tracer, lockstep_buffer

__all__ = ["run_scenario", "run_body", "run_robot", "lockstep_buffer", "exit_status", "EXIT_ENDED_BY_PEER"]


def run_scenario(scenario: Scenario | str | Path, *, bus_url: str = DEFAULT_BUS_URL, seed: int = 0,
                 realtime: bool = False, max_ticks: int | None = None, gait: GaitRef | None = None,
                 observer: Callable | None = None, progress: bool = False,
                 observers: Iterable[Observer] = ()) -> dict:
    """Run a scenario (the object, or a scenario file read here) with both sides in this
    process; returns the JSON-ready report.

    ``gait`` overrides its gait (a shipped name, a file, or a :class:`runtime.motion.GaitParams`).
    ``observer(node, world, controller)``, if given, is called after every lockstep command
    buffer (a lab-side tracer; it may read ground truth, the robot never does).  ``progress``:
    a bar on stderr when it is a terminal (:class:`lab.sim.progress.RunProgress`; lockstep only).
    ``observers``: any more, called after those -- what ``--record``, ``--video`` and
    ``--snapshot`` keep are :func:`lab.media.observers.media_observers`."""
    sc = as_scenario(scenario)
    chosen: list[Observer] = []
    if observer is not None:
        chosen.append(Tracer(observer))
    if progress and not realtime:
        from lab.sim.progress import RunProgress

        chosen.append(RunProgress(sc.max_ticks if max_ticks is None else max_ticks, sc.name, work=sc.kind_spec.work(sc)))
    chosen.extend(observers)
    with Session(sc, bus_url=bus_url, seed=seed, gait=gait, realtime=realtime, max_ticks=max_ticks,
                 observers=chosen) as session:
        return session.run()


def run_body(*, bus_url: str, scenario: Scenario | str | Path, seed: int, realtime: bool,
             max_ticks: int | None, wait_s: float, lockstep_timeout_s: float = 2.0) -> dict:
    """``ers7 sim``: the body node alone (a :class:`~lab.sim.session.Session` of the body's side);
    waits up to ``wait_s`` for the runtime to appear.  Raises ``LinkTimeout`` when none does."""
    wall0 = time.perf_counter()
    with Session(scenario, bus_url=bus_url, seed=seed, realtime=realtime, max_ticks=max_ticks, side="body",
                 lockstep_timeout_s=lockstep_timeout_s) as session:
        session.serve_body(wait_s)
        node, sc = session.node, session.scenario
        out = body_report(node)
        out.update(_body_end(node, session.limit_ticks, max_ticks is not None, world_decides_end(sc)))
        out.update(node.driver.report())
        out["falls"] = node.world.ground_truth().get("falls", 0)
        if session.camera is not None:
            out["camera_frames"] = session.camera.frames
    out.update({"bus": bus_url, "wall_time_s": round(time.perf_counter() - wall0, 3),
                "clock": "realtime" if realtime else "lockstep", "runtime_done": node.peer_done})
    return out


def run_robot(*, bus_url: str, scenario: Scenario | str | Path, max_wall_s: float | None,
              gait: GaitRef | None = None, link_timeout_s: float | None = None) -> dict:
    """``ers7 robot``: the onboard software alone (a :class:`~lab.sim.session.Session` of the
    robot's side), serving the body over the bus until done.

    ``link_timeout_s``: wall seconds without a valid frame from the body before the link counts
    as lost (:class:`runtime.link.Link`'s watchdog, default ``LINK_TIMEOUT_S``; raise it on slow
    or emulated machines)."""
    wall0 = time.perf_counter()
    with Session(scenario, bus_url=bus_url, gait=gait, side="robot", link_timeout_s=link_timeout_s) as session:
        session.serve_robot(max_wall_s)
        link, controller, perception = session.link, session.controller, session.perception
        out = robot_report(link, controller)
        out.update(_robot_end(link, controller, world_decides_end(session.scenario)))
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
    return sc is not None and sc.kind_spec.world_decides_end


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
