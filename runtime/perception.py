"""The perception loop: frames from the camera ring -> percepts -> the world model, at 30 Hz of
sim time (one pass per ``FrameReady``).

Hook-up in the runtime (``lab.sim.assembly`` and ``lab.sim.run`` do this)::

    ring = FrameRing.attach(name)                 # or the body's own FrameRing in process
    perception = Perception(ring)
    controller = GaitTrialController(gait, WorldModelPercepts(perception))
    link = Link(bus, controller, on_frame_ready=controller.perception.on_frame_ready)
    ...
    # the percept source, every command buffer, with the buffer's measured joints:
    percepts = perception.update(sim_time_s, joints_rad, samples)   # None unless a frame was processed
    perception.world.ball.state, perception.world.landmarks.m_d, ...

(``Link`` is :class:`runtime.link.Link`, ``WorldModelPercepts`` :mod:`runtime.percept_source`,
the controller any :class:`runtime.controller.RobotController` that sees.)

``on_frame_ready`` only queues the announcement (it runs inside the link's receive path);
``update`` (once a 32 ms command buffer) reads every queued frame from the ring, oldest first,
computes each one's camera pose from the joints measured when it was captured (the buffer's
8 ms samples; ``vision.geometry.CameraPose.from_joints``), recognises, and feeds the world model
at the frame's *capture* time.  Frames the ring overwrote before they were read are counted
(``stats.dropped``; the ring counts them too).  A frame whose
processing raises is counted (``stats.errors``) and the loop goes on.  No wall clock, no
fieldsim; OpenCV is loaded on the first frame only.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ers7.contract.frame_ring import FrameRing
from vision.colour_table import ColourTable, default_table
from vision import pose_kernel
from vision.geometry import CameraPose
from vision.recognise import Percepts, Recogniser
from vision.segment import warm_segment_kernel

from .world_model import BallFilter, LandmarkObservation, LandmarkTracker

_log = logging.getLogger(__name__)


@dataclass
class PerceptionStats:
    announced: int = 0
    processed: int = 0
    dropped: int = 0
    errors: int = 0
    ball_seen: int = 0
    late: int = 0  # frames announced after the ball filter had moved past their capture (a late FrameReady)
    errors_by_type: dict = field(default_factory=dict)


class WorldModel:
    """The ball filter and the landmark tracker together."""

    def __init__(self) -> None:
        self.ball = BallFilter()
        self.landmarks = LandmarkTracker()


def ball_at_lower_edge(ball, height_px: int) -> bool:
    """Does the recognised ball's disc reach the image's last row (a ball the robot is walking
    over leaves the view there)?  ``ball`` a :class:`vision.recognise.BallPercept`."""
    return ball.centre_px[1] + ball.radius_px >= height_px - 1


class Perception:
    """The runtime's perception loop (see the module docstring).  A ball that leaves the image
    through its lower edge is held at rest over the carpet from then on
    (:meth:`runtime.world_model.BallFilter.hold_still`)."""

    def __init__(self, ring: FrameRing, table: ColourTable | None = None,
                 world: WorldModel | None = None) -> None:
        self.ring = ring
        self.recogniser = Recogniser(table if table is not None else default_table())
        self.world = world if world is not None else WorldModel()
        self.stats = PerceptionStats()
        self._pending: list[tuple[int, int, int]] = []
        self.last: Percepts | None = None
        self.last_capture_s: float | None = None
        #: lab-side listeners ``fn(seq, capture_time_us, percepts)``, called with every frame
        #: recognised (late ones too): a recorder of what vision reported; nothing the robot
        #: decides reads them (``lab.bench.recognition`` counts seed 004's Table 3 with one)
        self.listeners: list = []
        #: the last ball recognised touched the image's lower edge (``_process``)
        self._ball_at_bottom = False
        # the kernels loaded now, not inside the first frame, where a real-time link would time out
        pose_kernel.warm()
        warm_segment_kernel()

    def on_frame_ready(self, values) -> None:
        """The :class:`runtime.link.Link`'s ``FrameReady`` callback: ``values`` = (seq, slot,
        capture_time_us); only queues it (it runs inside the link's receive path)."""
        seq, slot, t_us = (int(v) for v in values)
        self.stats.announced += 1
        self._pending.append((seq, slot, t_us))

    def update(self, sim_time_s: float, joints_rad, samples=(), odometry=()) -> Percepts | None:
        """Process every announced frame, oldest first, each with the measured joints of the
        newest sample taken at or before its capture (``samples``: (t_s, joints_rad) pairs or
        (t_s, joints_rad, ground) triples, ``ground`` a :meth:`vision.geometry.GroundFeet.update`
        answer, oldest first; without them, ``joints_rad``).  ``odometry``: the robot's motion since the
        last update as (t_s, dx_mm, dy_mm, dtheta_rad) steps, oldest first, each applied to the
        ball filter in time order between the frames.  Returns the last frame's percepts, or None."""
        ball = self.world.ball
        steps = iter(odometry)
        step = next(steps, None)
        # a frame captured after this buffer's newest sample (its FrameReady overtook a sample
        # delayed on the bus) waits for the next buffer, which has the joints of its moment
        pending = [f for f in self._pending if f[2] * 1e-6 <= sim_time_s + 1e-9]
        self._pending = [f for f in self._pending if f[2] * 1e-6 > sim_time_s + 1e-9]
        out = None
        for seq, slot, t_us in pending:
            while step is not None and step[0] <= t_us * 1e-6 + 1e-9:
                ball.move(*step)
                step = next(steps, None)
            joints, ground = joints_rad, None
            for sample in samples:
                if sample[0] <= t_us * 1e-6 + 1e-9:
                    joints, ground = sample[1], (sample[2] if len(sample) > 2 else None)
            p = self._process(seq, slot, t_us, joints, ground)
            if p is not None:
                out = p
        while step is not None:
            ball.move(*step)
            step = next(steps, None)
        if not pending:
            if ball.t_s is not None:
                ball.predict(sim_time_s)
            return None
        if self.world.ball.t_s is not None and self.world.ball.t_s < sim_time_s:
            self.world.ball.predict(sim_time_s)  # the decision is made now, up to a buffer after capture
        return out

    def _process(self, seq: int, slot: int, t_us: int, joints_rad, ground=None) -> Percepts | None:
        frame = self.ring.read(seq, slot, t_us)
        if frame is None:
            self.stats.dropped += 1
            return None
        t_s = t_us * 1e-6
        try:
            pose = CameraPose.from_joints(np.asarray(joints_rad, dtype=float), ground)
            p = self.recogniser.process(frame.image, pose)
        except (ValueError, ArithmeticError) as e:
            self.stats.errors += 1
            k = type(e).__name__
            self.stats.errors_by_type[k] = self.stats.errors_by_type.get(k, 0) + 1
            _log.warning("perception: frame %d failed: %s", seq, e)
            return None
        self.stats.processed += 1
        for listen in self.listeners:
            listen(seq, t_us, p)
        w = self.world
        if w.ball.t_s is not None and t_s < w.ball.t_s - 1e-9:
            # announced after the filter moved past its capture time (a FrameReady delayed on a
            # jittery bus): fusing it would take the filter back in time, which would need
            # retrodiction; its percepts are counted and set aside, the newer state kept
            self.stats.late += 1
            return None
        self.last, self.last_capture_s = p, t_s
        if p.ball is not None:
            self.stats.ball_seen += 1
            w.ball.update(t_s, p.ball.x_mm, p.ball.y_mm)
            self._ball_at_bottom = ball_at_lower_edge(p.ball, self.recogniser.intr.height_px)
        else:
            w.ball.predict(t_s)
            if self._ball_at_bottom:
                # It left through the lower edge: the robot walked over it (the view's lower
                # edge meets the carpet ~150 mm ahead of the neck).  From here on the ball is
                # dead-reckoned by odometry alone, at rest over the carpet -- not carried on at
                # the filter's velocity, which a distance-dependent percept bias makes up on the
                # approach (BallFilter.hold_still; docs/sensing.md, "Seed 001's stance").
                w.ball.hold_still()
                self._ball_at_bottom = False
        for b in p.beacons:
            w.landmarks.observe(LandmarkObservation(b.name, t_s, b.distance_mm, b.bearing_rad,
                                                    b.centroid_offset_px, b.slope_deg))
        for g in p.goals:
            w.landmarks.observe(LandmarkObservation(f"goal_{g.colour}", t_s, g.distance_mm, g.bearing_rad))
        return p
