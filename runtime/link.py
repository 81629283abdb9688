"""The runtime's link to the body: read -> update -> write, once per 32 ms command buffer.

As OPEN-R does, the body exchanges joint data in buffers of four 8 ms frames: each buffer it
sends ``Sync(tick, fill_tick)`` and then the ``JointState`` and ``Sensors`` samples taken since
the previous buffer, ending with the one taken at ``tick``.  Once that newest pair has arrived,
the link asks its :class:`Controller` for one buffer of joint targets -- four frames, for the
ticks ``fill_tick .. fill_tick + 3`` -- and answers with four ``JointCommand(frame)`` and
``BufferDone(tick)``.  Every received frame is validated (:mod:`ers7.contract.validate`); bad
ones are counted per reason and dropped.

Heartbeat supervision: if nothing valid arrives from the body for ``link_timeout_s`` of wall time
(default 0.5 s; the body sends every 32 ms and a heartbeat every second), the link reports link
loss, tells the controller, and stops commanding motion; the first valid body frame afterwards
restores the link and the controller resumes from the measured posture.  Wall time is used here
only because a silent peer has no sim time; nothing in motion or behaviour reads it.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from ers7 import spec
from ers7.contract import (FRAME_READY_ID, HEARTBEAT_BODY_ID, HEARTBEAT_PERIOD_TICKS, JOINT_STATE_ID,
                           NODE_DONE, NODE_LINK_LOST, NODE_RUNNING, NODE_STARTING, RUNTIME_NODE, SENSORS_ID,
                           SYNC_ID, default_codec)
from ers7.contract.bus import local_bus_class
from ers7.contract.endpoint import Endpoint, joint_bounds_rad
from ers7.contract.validate import FrameValidator
from ers7.validation import check_number
from runtime.frames import JointState, Sensors, BufferInput

try:  # np.clip's own ufunc: its Python wrapper costs ~1.5 us, once a buffer
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover -- numpy < 2
    _clip = np.clip

_log = logging.getLogger("ers7.link")
_COMMAND_LO_RAD, _COMMAND_HI_RAD = joint_bounds_rad("JointCommand")


class Controller(Protocol):
    """What the link drives: the robot's onboard software above the bus."""

    finished: bool

    def update(self, inp: BufferInput) -> np.ndarray | None:
        """One command buffer: joint targets of shape (4, 15) (rad, JOINT_NAMES order), one row
        per frame of ``inp.frame_ticks``, or None to send none."""

    def on_link_lost(self) -> None: ...

    def on_link_restored(self) -> None: ...


#: Wall seconds without a valid frame from the body before the link counts as lost (the default).
LINK_TIMEOUT_S = 0.5


@dataclass
class LinkStats:
    buffers: int = 0  # command buffers answered with BufferDone
    commands: int = 0  # frames commanded (four a buffer)
    incomplete_buffers: int = 0  # a Sync came before the previous buffer's newest samples did
    link_losses: int = 0
    link_restores: int = 0
    tx_errors: int = 0
    rejected: dict = field(default_factory=dict)
    body_heartbeats: int = 0
    frames_ready: int = 0
    stale_samples: int = 0  # a joint or sensor sample of a buffer already past (late on a jittery bus): dropped
    late_answers: int = 0  # buffers answered at the next Sync from an older sample: their newest never came


class Link:
    """The runtime's bus client.  A context manager; ``close()`` is idempotent.

    ``clock`` (wall seconds, monotonic) is injectable so tests can age the link without sleeping.
    """

    def __init__(self, bus, controller: Controller, *, link_timeout_s: float = LINK_TIMEOUT_S,
                 clock: Callable[[], float] = time.monotonic, own_bus: bool = False,
                 on_frame_ready: Callable[[tuple], None] | None = None) -> None:
        check_number("Link", "link_timeout_s", link_timeout_s, lo=0.0, lo_open=True)
        self.bus = bus
        self.controller = controller
        self.link_timeout_s = link_timeout_s
        self.clock = clock
        self.codec = default_codec()
        # a JointState's values come as an array: its angles are one slice of it
        # and the body's samples may come as one burst a buffer (checked together)
        self.validator = FrameValidator(self.codec, RUNTIME_NODE, arrays=(JOINT_STATE_ID,),
                                        bursts=(JOINT_STATE_ID, SENSORS_ID))
        self.stats = LinkStats()
        self.endpoint = Endpoint(bus, self.stats, _log, "runtime")
        self._recv = self.endpoint.receiver(takes_bursts=True)
        self._burst_type = local_bus_class().Burst
        self.state = NODE_STARTING
        self.on_frame_ready = on_frame_ready
        self._own_bus = own_bus
        self._closed = False
        self._last_body_rx = clock()
        self._sync: tuple[int, float, int] | None = None  # (tick, sim time s, fill tick)
        self._joints: dict[int, JointState] = {}  # this buffer's samples, by tick
        self._sensors: dict[int, Sensors] = {}
        self.last_done_tick = -1
        self.body_done = False
        self._m_cmd = self.codec.message("JointCommand")
        self._cmd_rows = np.zeros((spec.FRAMES_PER_BUFFER, self._m_cmd.rows().n))
        self._cmd_ticks, self._cmd_targets = self._cmd_rows[:, 0], self._cmd_rows[:, 1:]  # views of it
        self._cmd_shape = self._cmd_targets.shape  # a controller's buffer of targets
        self._m_done = self.codec.message("BufferDone")
        self._done_row = np.zeros((1, self._m_done.rows().n))  # BufferDone's tick, sealed as a row
        # a buffer's burst: its four commands, then BufferDone
        self._burst_order = {spec.FRAMES_PER_BUFFER: tuple((0, r) for r in range(spec.FRAMES_PER_BUFFER))
                             + ((1, 0),)}
        self._m_hb = self.codec.message("HeartbeatRuntime")

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._own_bus:
            self.bus.shutdown()

    # --- sending -----------------------------------------------------------------------------
    def send_heartbeat(self, t_s: float = 0.0) -> None:
        self.endpoint.heartbeat(self._m_hb, NODE_DONE if self.controller.finished else self.state,
                                self.validator, self.stats.incomplete_buffers, t_s)

    # --- receiving ---------------------------------------------------------------------------
    def handle(self, msg) -> None:
        ok = self.validator.check(msg)
        if ok is None:
            self.stats.rejected = dict(self.validator.rejected)  # only a rejection changes it
            return
        self._take(ok[0], ok[1], msg)

    def handle_burst(self, burst) -> None:
        """Take a burst of the body's frames (:class:`ers7.contract.bus.LocalBus.Burst`) as its
        frames one by one, as :meth:`poll` would take each: checked together
        (:meth:`FrameValidator.burst_frames`) when it is the plain case, else each alone."""
        frames = self.validator.burst_frames(burst)
        if frames is None:
            for msg in burst.messages():
                self.handle(msg)
                self.supervise()
            return
        for fid, values in frames:
            self._take(fid, values, None)
        # once for the burst: each of its frames (the body's samples) has just proved the body alive
        self.supervise()

    def _take(self, fid: int, v, msg) -> None:
        """Act on one valid frame's values ``v``; ``msg``, the frame, is needed only for a
        heartbeat (never part of a burst)."""
        if fid == FRAME_READY_ID:
            self.stats.frames_ready += 1
            if self.on_frame_ready is not None:
                self.on_frame_ready(v)
            return
        if fid == HEARTBEAT_BODY_ID and int(v[1]) == NODE_DONE and self._sync is None:
            # protocol state: a body is done only after it has run (sent a Sync); before that a
            # "done" is a forgery or a stale frame of an earlier run, however good its CRC
            self.validator.reject("unexpected_state", msg, "HeartbeatBody says done before any Sync")
            self.stats.rejected = dict(self.validator.rejected)
            return
        # any valid body frame proves the body alive
        self._last_body_rx = self.clock()
        if self.state != NODE_RUNNING:
            if self.state == NODE_LINK_LOST:
                self.stats.link_restores += 1
                _log.warning("runtime: link to the body restored")
                self.controller.on_link_restored()
            self.state = NODE_RUNNING
        if fid == SYNC_ID:
            if self._sync is not None and self.last_done_tick != self._sync[0]:
                self.stats.incomplete_buffers += 1
                # the previous buffer's newest sample never came (lost, or late on the bus): its
                # frames still need commands, so it is answered now from the newest sample it has
                # -- one buffer late, still before its frames play (the body plays a buffer one
                # buffer after its Sync) -- rather than left without any
                self._answer_from_newest()
            self._sync = (int(v[0]), v[1] * 1e-6, int(v[2]))
            # this buffer's samples are frames tick-3 .. tick; one that came before its Sync (a
            # Sync delayed on the bus) is kept, the older ones go
            first = self._sync[0] - spec.FRAMES_PER_BUFFER
            self._joints = {k: x for k, x in self._joints.items() if k > first}
            self._sensors = {k: x for k, x in self._sensors.items() if k > first}
        elif fid == JOINT_STATE_ID:
            j = JointState.from_array(v)
            if self._fresh(j.tick):
                self._joints[j.tick] = j
        elif fid == SENSORS_ID:
            se = Sensors.from_values(v)
            if self._fresh(se.tick):
                self._sensors[se.tick] = se
        elif fid == HEARTBEAT_BODY_ID:
            self.stats.body_heartbeats += 1
            if int(v[1]) == NODE_DONE:
                self.body_done = True  # the world side ended the scenario
        self._maybe_update()

    def _fresh(self, tick: int) -> bool:
        """False (counted) for a sample of a buffer already past: it arrived after the next Sync."""
        if self._sync is not None and tick <= self._sync[0] - spec.FRAMES_PER_BUFFER:
            self.stats.stale_samples += 1
            return False
        return True

    def _maybe_update(self) -> None:
        s = self._sync
        if s is None or self.last_done_tick == s[0]:
            return
        tick = s[0]
        if self._joints.get(tick) is None or self._sensors.get(tick) is None:
            return  # the buffer is complete with its newest sample, the one taken at its Sync tick
        self._answer(tick)

    def _answer_from_newest(self) -> None:
        """Answer the current buffer from its newest (joints, sensors) pair, if it has one."""
        tick = self._sync[0]
        have = [k for k in self._joints if k in self._sensors and tick - spec.FRAMES_PER_BUFFER < k <= tick]
        if have:
            self.stats.late_answers += 1
            self._answer(max(have))

    def _answer(self, newest: int) -> None:
        """Decide the current buffer on its samples up to frame ``newest``, send its commands and
        BufferDone (and a heartbeat every 32 buffers)."""
        tick, sync_t_s, fill_tick = self._sync
        t_s = sync_t_s - (tick - newest) * spec.TICK_S  # when the newest sample was taken
        j, se = self._joints[newest], self._sensors[newest]
        joints, sensors = self._joints, self._sensors
        samples = tuple([(joints[k], sensors[k]) for k in sorted(joints) if k <= newest and k in sensors])
        targets = self.controller.update(BufferInput(newest, t_s, j, se, fill_tick, samples))
        if targets is not None:
            # each row of the buffer's JointCommands: its frame, then the clipped setpoints
            if getattr(targets, "shape", None) == self._cmd_shape:
                rows = self._cmd_rows  # the buffer's four frames (sealed before it is reused)
                _clip(targets, _COMMAND_LO_RAD, _COMMAND_HI_RAD, out=self._cmd_targets)
            else:  # another number of frames
                t = np.asarray(targets, dtype=float)
                if t.ndim != 2 or t.shape[1] != spec.JOINT_COUNT:
                    raise ValueError(f"controller targets of shape {t.shape}: expected "
                                     f"(frames, {spec.JOINT_COUNT})")
                rows = np.empty((len(t), 1 + spec.JOINT_COUNT))
                _clip(t, _COMMAND_LO_RAD, _COMMAND_HI_RAD, out=rows[:, 1:])
            n = len(rows)
            if rows is self._cmd_rows:  # the frames' ticks one by one: a third of np.add's call
                ticks = self._cmd_ticks
                for k in range(n):
                    ticks[k] = fill_tick + k
            else:
                np.add(np.arange(float(n)), fill_tick, out=rows[:, 0])
            ep = self.endpoint
            # the commands, then BufferDone, as one burst
            self._done_row[0, 0] = tick
            parts = ((self._m_cmd, ep.seal_rows(self._m_cmd, rows)),
                     (self._m_done, ep.seal_rows(self._m_done, self._done_row)))
            order = self._burst_order.get(n) or tuple((0, r) for r in range(n)) + ((1, 0),)
            ep.send_burst(parts, order, sync_t_s)
            self.stats.commands += n
        else:
            self.endpoint.send(self._m_done, (tick,), sync_t_s)
        self.last_done_tick = tick
        self.stats.buffers += 1
        if tick % HEARTBEAT_PERIOD_TICKS == 0:
            self.send_heartbeat(sync_t_s)

    def supervise(self) -> None:
        """Declare link loss if the body has been silent longer than the timeout."""
        if self.state == NODE_RUNNING and self.clock() - self._last_body_rx > self.link_timeout_s:
            self.state = NODE_LINK_LOST
            self.stats.link_losses += 1
            self.validator.counters.forget()  # a restarted body is heard from its first frame
            _log.warning("runtime: body silent for more than %.3f s: link lost, motion stopped",
                         self.link_timeout_s)
            self.controller.on_link_lost()

    def poll(self, timeout_s: float = 0.0) -> bool:
        """Handle one frame (or one burst of frames) if one arrives within ``timeout_s``; then
        supervise the link."""
        msg = self._recv(timeout_s)
        if msg is not None:
            if type(msg) is self._burst_type:
                self.handle_burst(msg)
            else:
                self.handle(msg)
        self.supervise()
        return msg is not None

    def drain(self) -> None:
        while self.poll(0.0):
            pass

    def run(self, *, max_wall_s: float | None = None, startup_heartbeat_s: float = 0.1,
            stop: Callable[[], bool] | None = None) -> LinkStats:
        """Serve ticks until the controller is finished (then announce it), ``stop()`` or timeout.

        Until the body's first frame arrives, a STARTING heartbeat goes out every
        ``startup_heartbeat_s`` so a waiting body node knows the runtime is up.
        """
        start = self.clock()
        last_hb = -1e9
        while not (self.controller.finished or self.body_done):
            if stop is not None and stop():
                break
            now = self.clock()
            if max_wall_s is not None and now - start > max_wall_s:
                break
            if self.state == NODE_STARTING and now - last_hb >= startup_heartbeat_s:
                self.send_heartbeat()
                last_hb = now
            self.poll(0.02)
        if self.controller.finished:
            for _ in range(3):  # a frame may be lost; the body stops on the first it sees
                self.send_heartbeat()
        return self.stats


def hold_targets(measured_rad: np.ndarray) -> np.ndarray:
    """Targets that hold the measured posture (used after a link restore)."""
    return np.clip(measured_rad, spec.JOINT_MIN_RAD, spec.JOINT_MAX_RAD)
