"""What a run keeps, as session observers (:class:`lab.sim.session.Observer`): the recording of
``--record`` and the pictures of ``--video`` / ``--snapshot``.

:class:`Recording` writes the bus log, the camera frames (``LOG.frames.npz``), ground truth
(``LOG.truth.jsonl.gz``, lockstep only: in real time the body runs on its own thread, so no
sample would be consistent) and, once every file is closed, ``LOG.meta.json`` with the scenario
the run ran, serialised from the object (:meth:`lab.sim.scenario.Scenario.to_tables`), beside
its path.  :class:`Video` draws the camera beside a top-down field view.  Both only read.
"""

from __future__ import annotations

from pathlib import Path

from ers7.errors import ConfigError
from lab.media.recording import FrameRecorder, TruthRecorder, drain_to, frames_path, open_recorder, truth_path, write_meta
from lab.sim.session import Observer
from lab.sim.streams import Stream, stream_rng

__all__ = ["Recording", "Video", "media_observers"]


def media_observers(*, record: str | Path | None = None, video: str | Path | None = None,
                    snapshot: str | Path | None = None) -> list[Observer]:
    """The observers of ``ers7 run --record LOG --video FILE --snapshot FILE.png`` (none for None);
    raises ``ConfigError`` for a file type they cannot write."""
    out: list[Observer] = []
    if record:
        out.append(Recording(record))
    if video or snapshot:
        out.append(Video(video, snapshot))
    return out


class Recording(Observer):
    """``--record LOG``: the bus traffic as a python-can log, the camera's frames and ground truth
    beside it, and the run's meta (module docstring)."""

    def __init__(self, log: str | Path) -> None:
        self.log = log
        self._bus = self._frames = self._truth = None

    def on_build(self, session) -> None:
        self._bus = open_recorder(session._stack, session.bus_url, self.log)
        if not session.realtime:
            self._truth = session._stack.enter_context(TruthRecorder(self.log))
        else:
            truth_path(self.log).unlink(missing_ok=True)  # not this run's
        if session.camera is not None:
            session.camera = self._frames = FrameRecorder(session.camera)

    def on_answer(self, session) -> None:
        drain_to(*self._bus)

    def on_buffer(self, session) -> None:
        if self._truth is not None:
            self._truth.sample(session.node.sim_time_s, session.world.ground_truth(), session.controller)

    def on_end(self, session, report: dict) -> None:
        if session.realtime:
            drain_to(*self._bus)
        report["recorded_frames"] = self._bus[2][0]
        report["record"] = str(self.log)
        if self._frames is not None:
            self._frames.save(frames_path(self.log))
            report["recorded_camera_frames"] = len(self._frames.seqs)
        if self._truth is not None:
            self._truth.close()
            report["recorded_truth_samples"] = self._truth.samples

    def on_close(self, session, ok: bool) -> None:
        if ok and self._bus is not None:
            sc = session.scenario
            write_meta(self.log, scenario=str(sc.source.resolve()) if sc.source is not None else None,
                       scenario_tables=sc.to_tables(), seed=session.seed,
                       gait=_gait_text(session.gait), bus=session.bus_url, clock=session.clock)


def _gait_text(gait) -> str | dict | None:
    from runtime.motion import GaitParams

    if gait is None:
        return None
    return gait.as_dict() if isinstance(gait, GaitParams) else str(gait)


class Video(Observer):
    """``--video FILE`` (.mp4 or .gif) and ``--snapshot FILE.png`` (:class:`lab.media.video.RunRecorder`).
    Without the robot's own camera the panel shows a camera of the video's own (its own stream)."""

    def __init__(self, video: str | Path | None = None, snapshot: str | Path | None = None) -> None:
        from lab.media.video import check_video_path

        if video is not None:
            check_video_path(video)  # refused now, not after the world is built
        if snapshot is not None and Path(snapshot).suffix.lower() != ".png":
            raise ConfigError(f"snapshot file {str(snapshot)!r} must end in .png")
        self.video, self.snapshot = video, snapshot
        self.viewer = None
        self._work, self._work_tick = None, 0

    def on_build(self, session) -> None:
        from lab.media.video import OwnCamera, RunRecorder, believed_ball_on_field, camera_on_field

        self._camera_on_field, self._believed_ball = camera_on_field, believed_ball_on_field  # once, not a buffer

        world = session.world
        if not hasattr(world, "field"):
            raise ConfigError("--video and --snapshot need a field world ([world] type = \"field\")")
        self.viewer = session._stack.enter_context(RunRecorder(world.field.geometry, video=self.video,
                                                               snapshot=self.snapshot))
        self._own = None if session.camera is not None else OwnCamera(world, stream_rng(session.seed,
                                                                                         Stream.VIDEO_CAMERA))

    def on_buffer(self, session) -> None:
        viewer, node, camera, world = self.viewer, session.node, session.camera, session.world
        tick = session.buffer_start_tick
        if camera is not None:
            yuv = camera.last.yuv if camera.last is not None and camera.frames else None
        else:
            yuv = self._own.frame(node.servos.angle_rad) if tick % viewer.every_ticks == 0 else None
        gt = world.ground_truth()
        cam = believed = None
        if tick % viewer.every_ticks == 0:  # only for a frame drawn; both only read
            r = gt["robot"]
            cam = self._camera_on_field(world, node.servos.angle_rad)
            believed = self._believed_ball(session.controller, (r["x_mm"], r["y_mm"], r["heading_rad"]))
        label = session.controller.state_path
        if tick % viewer.every_ticks == 0:
            label = f"{self._progress(session, tick)}  {label}"
        perception = getattr(session.controller, "perception", None)
        viewer.on_tick(tick, gt, yuv, label, camera=cam, believed_ball=believed,
                       percepts=getattr(perception, "last", None))

    def _progress(self, session, tick: int) -> str:
        """'trial k/N, captures c' (or the kind's own unit) for the frame's label, refreshed once a
        second of robot time (the controller's report is not free to build)."""
        if self._work is None or tick - self._work_tick >= 128:
            self._work_tick = tick
            from lab.sim.progress import work_done

            work = session.scenario.kind_spec.work(session.scenario)
            counts = session.controller.report_dict() if hasattr(session.controller, "report_dict") else {}
            if work is None:
                self._work = ""
            else:
                total, unit, _ = work
                text = f"{unit} {min(work_done(counts, work) + 1, total)}/{total}"
                if counts.get("captures") is not None:
                    text += f", captures {counts['captures']}"
                self._work = text
        return self._work

    def on_end(self, session, report: dict) -> None:
        report.update(self.viewer.close())
