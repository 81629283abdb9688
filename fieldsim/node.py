"""The VirtualERS7 bus node: the robot's hardware on the far side of the bus, and the clock master.

As OPEN-R does, the node exchanges joint data in command buffers of four 8 ms frames (32 ms).
It samples every frame -- measured angles with fault and saturated bits (``JointState``) and the
body sensors (``Sensors``) -- and at each buffer boundary sends ``Sync(tick, sim_time,
fill_tick)`` followed by the samples taken since the previous boundary, the newest taken at
``tick``.  The runtime answers with four ``JointCommand(frame)`` for the buffer starting at
``fill_tick`` and ``BufferDone(tick)``.  Double buffering: ``fill_tick = tick + 4``, so a
command computed at a boundary plays one buffer later, while the buffer sent at the previous
boundary plays now (``command_lead_buffers``; 0 plays it at once).  The node applies the
commands frame by frame and steps servos and world at the physics rate.

* **lockstep**: the node waits for ``BufferDone(tick)`` (up to ``lockstep_timeout_s`` of wall
  time, then it counts the buffer's frames as missing and goes on) -- deterministic, as fast as
  the CPU allows.
* **real time**: frames follow the wall clock every 8 ms; a command that arrives after its frame
  began is counted (``late_commands``, and its buffer in ``late_buffers``), a frame with no
  command keeps the last setpoint and is counted (``missing_commands``), as are frames the node
  itself overran.  Supervision: after ``runtime_timeout_s`` of wall time with no valid frame from
  the runtime, the node counts it lost (``runtime_losses``) and forgets its end-to-end counters,
  so a runtime restarted mid-run is heard from its first frame (as the runtime does for the body
  on link loss; in lockstep a lockstep timeout does it).

The node never raises on a bad frame: it is counted (see :mod:`ers7.contract.validate`) and
dropped.  Physics always advances in sim time; the wall clock only paces real-time mode.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ers7 import spec
from ers7.contract import (BODY_NODE, BUFFER_DONE_ID, HEARTBEAT_PERIOD_TICKS, HEARTBEAT_RUNTIME_ID,
                           JOINT_COMMAND_ID, NODE_DONE, NODE_RUNNING, default_codec)
from ers7.contract.bus import local_bus_class
from ers7.contract.endpoint import Endpoint, joint_bounds_rad
from ers7.contract.validate import FrameValidator
from ers7.errors import ConfigError
from ers7.validation import check_integer, check_number
from fieldsim.drivers import WorldDriver
from fieldsim.field import check_physics_dt
from fieldsim.servo import ServoBank, ServoParams
from fieldsim.world import EmptyWorld, SensorFrame, World

_log = logging.getLogger("ers7.body")

CLOCK_MODES = ("lockstep", "realtime")
#: a burst of n (JointState, Sensors) pairs: the (part, row) of each frame, pair by pair
_PAIRS_ORDER = tuple(tuple((p, k) for k in range(n) for p in (0, 1)) for n in range(2 * spec.FRAMES_PER_BUFFER))
_U16_MAX = 65535
# writable copies: a read-only array is another type to the servos' compiled read_state
_MEASURED_LO_RAD, _MEASURED_HI_RAD = (a.copy() for a in joint_bounds_rad("JointState"))


@dataclass
class BodyStats:
    """What the body node counted (reported by ``ers7 sim`` and ``ers7 run``)."""

    ticks: int = 0  # 8 ms frames played
    buffers: int = 0  # command buffers begun (a Sync sent)
    commands: int = 0  # frames that got their command in time
    late_commands: int = 0  # a frame's command that came after the frame began playing
    late_buffers: int = 0  # buffers with at least one late command
    missing_commands: int = 0  # a frame that played with no command for it (after the startup buffer)
    overruns: int = 0  # real time: the node itself finished a frame after its deadline
    lockstep_timeouts: int = 0  # lockstep: no BufferDone within lockstep_timeout_s of wall time
    runtime_losses: int = 0  # real time: no valid runtime frame for runtime_timeout_s of wall time
    tx_errors: int = 0
    rejected: dict = field(default_factory=dict)
    #: real time only: wall ms from a buffer's Sync to its BufferDone, per answered buffer -- on
    #: time or late (timed from its own Sync, up to _LATENCY_HISTORY buffers back)
    command_latency_ms: list = field(default_factory=list)

    def latency_summary(self) -> dict:
        """Buffer latency and jitter (ms) over the answered buffers; empty in lockstep."""
        lat = np.array(self.command_latency_ms)
        if lat.size == 0:
            return {}
        return {"command_latency_ms_mean": round(float(lat.mean()), 3),
                "command_latency_ms_p99": round(float(np.percentile(lat, 99)), 3),
                "command_latency_ms_max": round(float(lat.max()), 3),
                "command_jitter_ms_sd": round(float(lat.std()), 3)}


#: Real time: how many buffers back a late answer is still timed from its own Sync.
_LATENCY_HISTORY = 64


class VirtualERS7:
    """The simulated ERS-7's hardware as a bus node.  A context manager; ``close()`` is idempotent.

    ``bus`` is a python-can bus (the node does not own it unless ``own_bus``); ``world`` defaults
    to :class:`~fieldsim.world.EmptyWorld`; ``rng`` drives servo and sensor noise;
    ``command_lead_buffers`` is how many buffers after its Sync a command buffer plays (1:
    OPEN-R's double buffering; until the first commanded buffer the servos hold ``initial_rad``).
    """

    def __init__(self, bus, rng: np.random.Generator, world: World | None = None, *,
                 clock: str = "lockstep", servo_params: ServoParams = ServoParams(),
                 initial_rad=None, lockstep_timeout_s: float = 2.0, runtime_timeout_s: float = 0.5,
                 own_bus: bool = False,
                 driver: WorldDriver | None = None, camera=None,
                 command_lead_buffers: int = spec.COMMAND_LEAD_BUFFERS) -> None:
        if clock not in CLOCK_MODES:
            raise ConfigError(f"clock mode {clock!r} is not valid; valid: {', '.join(CLOCK_MODES)}")
        check_number("VirtualERS7", "lockstep_timeout_s", lockstep_timeout_s, lo=0.0, lo_open=True)
        check_number("VirtualERS7", "runtime_timeout_s", runtime_timeout_s, lo=0.0, lo_open=True)
        check_integer("VirtualERS7", "command_lead_buffers", command_lead_buffers, lo=0, hi=2)
        self.bus = bus
        self._set_bus_tick = getattr(bus, "set_tick", None)  # a fault injector's clock, if it is one
        self.rng = rng
        self.world = world if world is not None else EmptyWorld()
        self.driver = driver if driver is not None else WorldDriver()
        self.camera = camera  # a fieldsim.camera_node.CameraNode, or None for a blind robot
        self.substeps = check_physics_dt(self.world.physics_dt_s)
        self.clock = clock
        # the robot's joint sensors as built (fieldsim.tolerances; None: exact)
        self.servos = ServoBank(rng, servo_params, initial_rad, getattr(self.world, "joint_sensor_offset_rad", None))
        self.lockstep_timeout_s = lockstep_timeout_s
        self.runtime_timeout_s = runtime_timeout_s  # real time: the runtime's link_timeout_s twin
        self.codec = default_codec()
        # a JointCommand's values come as an array: its setpoints go to the servos as one
        # and the runtime's answer may come as one burst (checked together)
        self.validator = FrameValidator(self.codec, BODY_NODE, arrays=(JOINT_COMMAND_ID,),
                                        bursts=(JOINT_COMMAND_ID, BUFFER_DONE_ID))
        self.stats = BodyStats()
        self._rejections_seen = 0  # the validator's rejections when stats.rejected was last copied
        self.endpoint = Endpoint(bus, self.stats, _log, "body")
        self._recv = self.endpoint.receiver(takes_bursts=True)
        self._burst_type = local_bus_class().Burst
        self.tick = 0  # the 8 ms frame playing next
        self.buffer_tick = 0  # the first frame of the current command buffer
        self.lead_frames = command_lead_buffers * spec.FRAMES_PER_BUFFER
        self.peer_done = False  # the runtime said its job is finished
        self.peer_seen = False  # any valid frame from the runtime yet
        self.runtime_answered = False  # a BufferDone yet: the runtime has run, so it may be done
        self._heard_runtime = False  # a valid runtime frame since the real-time loop last looked
        self._own_bus = own_bus
        self._closed = False
        self._commands: dict[int, np.ndarray] = {}  # frame tick -> setpoints received for it
        self._last_late_buffer = -1  # first frame of the last buffer counted late (frames come in order)
        # the samples since the last Sync, a row each (each message's rows sealed together at the
        # Sync); ``_samples`` counts the rows in use
        self._state_rows = np.zeros((spec.FRAMES_PER_BUFFER, self.codec.message("JointState").rows().n))
        self._sensor_rows = np.zeros((spec.FRAMES_PER_BUFFER, self.codec.message("Sensors").rows().n))
        self._samples = 0
        self._buffer_done = False
        self._published_walls: dict[int, float] = {}  # real time: Sync tick -> wall time it was sent
        self._m_sync = self.codec.message("Sync")
        self._m_state = self.codec.message("JointState")
        self._m_sensors = self.codec.message("Sensors")
        self._m_hb = self.codec.message("HeartbeatBody")
        self._m_frame = self.codec.message("FrameReady")
        self._m_hb_cam = self.codec.message("HeartbeatCamera")
        self.last_sensors: SensorFrame | None = None

    # --- resource ----------------------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.world.close()
        if self._own_bus:
            self.bus.shutdown()

    # --- time --------------------------------------------------------------------------------
    @property
    def sim_time_us(self) -> int:
        return self.tick * spec.TICK_US

    @property
    def sim_time_s(self) -> float:
        return self.tick * spec.TICK_S

    # --- sending -----------------------------------------------------------------------------
    def _send(self, m, values) -> None:
        self.endpoint.send(m, values, self.sim_time_s)

    def _sample(self) -> None:
        """Sample this frame: measured joints and status bits, the camera, the body sensors."""
        if self._set_bus_tick is not None:  # a fault injector times its faults in ticks
            self._set_bus_tick(self.tick)
        k = self._samples
        if k == len(self._state_rows):  # more frames than a buffer's since the last Sync
            self._state_rows = np.concatenate([self._state_rows, np.zeros_like(self._state_rows)])
            self._sensor_rows = np.concatenate([self._sensor_rows, np.zeros_like(self._sensor_rows)])
        self._samples = k + 1
        row = self._state_rows[k]
        row[0] = self.tick
        s = self.servos
        s.read_state(row, _MEASURED_LO_RAD, _MEASURED_HI_RAD)  # the angles clipped, the status bits
        if self.camera is not None:
            # the camera sees from the true head: the readings less the sensors' offsets (the
            # sensors' noise kept, so at zero offsets camera and runtime share the same angles)
            head = row[1:16] - s.sensor_offset_rad
            # the camera node shares this node's bus connection; its frames are its own, at 30 Hz
            for values in self.camera.on_tick(self.tick, self.sim_time_us, self.world, head):
                self._send(self._m_frame, values)
        sf = self.world.sense(s, self.rng)
        self.last_sensors = sf
        self._sensor_rows[k] = encode_sensor_values(self.tick, sf)

    def publish_buffer(self) -> None:
        """At a buffer boundary: sample this frame, then send Sync and the samples since the last
        one (and a heartbeat every 32 buffers)."""
        if self.tick % spec.FRAMES_PER_BUFFER:
            raise RuntimeError(f"publish_buffer at frame {self.tick}: buffers start every "
                               f"{spec.FRAMES_PER_BUFFER} frames")
        self.buffer_tick = self.tick
        self._buffer_done = False
        self._sample()
        if self.clock == "realtime":
            self._published_walls[self.tick] = time.monotonic()
            self._published_walls.pop(self.tick - _LATENCY_HISTORY * spec.FRAMES_PER_BUFFER, None)
        t_s = self.sim_time_s
        self._send(self._m_sync, (self.tick, self.sim_time_us, self.tick + self.lead_frames))
        n, ep = self._samples, self.endpoint
        states = ep.seal_rows(self._m_state, self._state_rows[:n])
        sensors = ep.seal_rows(self._m_sensors, self._sensor_rows[:n])
        # each frame's JointState, then its Sensors, as one burst
        order = _PAIRS_ORDER[n] if n < len(_PAIRS_ORDER) else tuple((p, k) for k in range(n) for p in (0, 1))
        ep.send_burst(((self._m_state, states), (self._m_sensors, sensors)), order, t_s)
        self._samples = 0
        self.stats.buffers += 1
        if self.tick % HEARTBEAT_PERIOD_TICKS == 0:
            self._heartbeat()

    def _heartbeat(self) -> None:
        if self.camera is not None:
            ring = self.camera.ring.stats
            self._send(self._m_hb_cam, (self.endpoint.heartbeats, NODE_RUNNING, 0, 0,
                                        min(ring.dropped_total, _U16_MAX), 0))
        st = self.stats
        self.endpoint.heartbeat(self._m_hb, NODE_DONE if self.driver.finished else NODE_RUNNING, self.validator,
                                st.late_commands + st.missing_commands, self.sim_time_s)

    # --- receiving ---------------------------------------------------------------------------
    def handle(self, msg) -> None:
        """Take one received frame (validated; bad ones are counted and dropped)."""
        ok = self.validator.check(msg)
        if ok is None:
            return
        self._take(ok[0], ok[1], msg)

    def handle_burst(self, burst) -> None:
        """Take a burst of the runtime's frames as its frames one by one, as :meth:`poll` would
        take each: checked together (:meth:`FrameValidator.burst_frames`) when it is the plain
        case, else each alone."""
        frames = self.validator.burst_frames(burst)
        if frames is None:
            for msg in burst.messages():
                self.handle(msg)
            return
        for fid, values in frames:
            self._take(fid, values, None)

    def _take(self, fid: int, values, msg) -> None:
        """Act on one valid frame's values; ``msg``, the frame, is needed only for a heartbeat
        (never part of a burst)."""
        self.peer_seen = self._heard_runtime = True
        if fid == JOINT_COMMAND_ID:
            frame = int(values[0])
            if frame >= self.tick:
                self._commands[frame] = values[1:]
            else:
                # its frame has played: count it (and its buffer once); real time still uses the
                # newest setpoint if the frame playing now has none of its own
                self.stats.late_commands += 1
                first = frame - frame % spec.FRAMES_PER_BUFFER
                if first != self._last_late_buffer:
                    self._last_late_buffer = first
                    self.stats.late_buffers += 1
                if self.clock == "realtime" and self.tick not in self._commands:
                    self._commands[self.tick] = values[1:]
        elif fid == BUFFER_DONE_ID:
            tick = int(values[0])
            self.runtime_answered = True
            if tick == self.buffer_tick:
                self._buffer_done = True
            if self.clock == "realtime":
                sent = self._published_walls.pop(tick, None)
                if sent is not None:
                    self.stats.command_latency_ms.append((time.monotonic() - sent) * 1e3)
        elif fid == HEARTBEAT_RUNTIME_ID:
            if int(values[1]) == NODE_DONE:
                if self.runtime_answered:
                    self.peer_done = True
                else:
                    # protocol state: a runtime is done only after it has run (answered a
                    # buffer); before that a "done" is forged or stale, however good its CRC
                    self.validator.reject("unexpected_state", msg,
                                          "HeartbeatRuntime says done before any BufferDone")

    def poll(self, timeout_s: float = 0.0) -> bool:
        """Handle one frame (or one burst of frames) if one arrives within ``timeout_s``; True if
        one did."""
        msg = self._recv(timeout_s)
        if msg is None:
            return False
        if type(msg) is self._burst_type:
            self.handle_burst(msg)
        else:
            self.handle(msg)
        return True

    def drain(self) -> None:
        while self.poll(0.0):
            pass

    @property
    def buffer_done(self) -> bool:
        return self._buffer_done

    # --- advancing ---------------------------------------------------------------------------
    def play_frame(self) -> None:
        """Play one 8 ms frame: apply its command (or count it missing), step servos and world."""
        cmd = self._commands.pop(self.tick, None)
        if cmd is not None:
            self.servos.command(cmd)
            self.stats.commands += 1
        elif self.tick >= self.lead_frames:  # before that, the startup buffer holds initial_rad
            self.stats.missing_commands += 1
        dt = self.world.physics_dt_s
        for _ in range(self.substeps):
            self.servos.step(dt)
            self.world.step(dt, self.servos)
        self.driver.after_tick(self.world, self.tick)
        self.tick += 1
        self.stats.ticks += 1
        if self.validator.rejections != self._rejections_seen:  # only a rejection changes them
            self._rejections_seen = self.validator.rejections
            self.stats.rejected = dict(self.validator.rejected)

    def advance_buffer(self, between: Callable[[], None] | None = None) -> None:
        """Play the buffer's four frames, sampling each after the first (its sample went with Sync).
        ``between``, if given, runs after each of the first three frames: in a lockstep run on one
        thread, the runtime's chance to hear what the body sent during the buffer, as a robot's
        software hears frames as they arrive rather than once a buffer."""
        for k in range(spec.FRAMES_PER_BUFFER):
            if k:
                self._sample()
            self.play_frame()
            if between is not None and k < spec.FRAMES_PER_BUFFER - 1:
                between()

    @property
    def finished(self) -> bool:
        """The runtime or the world-side driver has declared the job done."""
        return self.peer_done or self.driver.finished

    def wait_buffer_done(self) -> bool:
        """Lockstep: handle frames until ``BufferDone(tick)`` or the timeout; False on timeout."""
        deadline = time.monotonic() + self.lockstep_timeout_s
        while not (self._buffer_done or self.peer_done):
            left = deadline - time.monotonic()
            if left <= 0:
                _log.warning("body: no BufferDone for the buffer at frame %d within %.2f s", self.tick,
                             self.lockstep_timeout_s)
                self.stats.lockstep_timeouts += 1
                self.validator.counters.forget()  # a restarted runtime is heard from its first frame
                return False
            self.poll(left)
        return self._buffer_done

    def wait_for_runtime(self, timeout_s: float) -> bool:
        """Before tick 0: wait until any valid frame (its heartbeat) arrives from the runtime."""
        deadline = time.monotonic() + timeout_s
        while not self.peer_seen:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.poll(min(left, 0.1))
        return True

    def run(self, max_ticks: int | None = None, stop=None) -> BodyStats:
        """Play buffers until the runtime reports done, ``max_ticks`` frames (rounded up to whole
        buffers), or ``stop()`` is true."""
        if self.clock == "lockstep":
            while not self.finished and (max_ticks is None or self.stats.ticks < max_ticks):
                if stop is not None and stop():
                    break
                self.publish_buffer()
                if not self.wait_buffer_done() and self.peer_done:
                    break  # the runtime finished before this buffer: it never happened
                self.advance_buffer()
        else:
            self._run_realtime(max_ticks, stop)
        for _ in range(3 if self.driver.finished else 1):  # a frame may be lost; say it thrice
            self._heartbeat()
        return self.stats

    def _supervise_runtime(self, now: float) -> None:
        """Real time: count the runtime lost after ``runtime_timeout_s`` of silence, and forget its
        counters then (a restarted runtime's counters start again, which would read as stale)."""
        if self._heard_runtime:
            self._heard_runtime, self._runtime_lost = False, False
            self._last_runtime_wall = now
        elif (self.peer_seen and not self._runtime_lost
              and now - self._last_runtime_wall > self.runtime_timeout_s):
            self._runtime_lost = True
            self.stats.runtime_losses += 1
            self.validator.counters.forget()
            _log.warning("body: no valid frame from the runtime for %.2f s: counted lost; its next "
                         "frames are heard as first frames", self.runtime_timeout_s)

    def _run_realtime(self, max_ticks, stop) -> None:
        start = time.monotonic()
        self._last_runtime_wall, self._runtime_lost = start, False
        while not self.finished and (max_ticks is None or self.stats.ticks < max_ticks
                                     or self.tick % spec.FRAMES_PER_BUFFER):
            if stop is not None and stop():
                break
            deadline = start + (self.stats.ticks + 1) * spec.TICK_S
            if self.tick % spec.FRAMES_PER_BUFFER == 0:
                self.publish_buffer()
            else:
                self._sample()
            # what arrived while this node was busy: an overrunning body must still hear the
            # runtime (without this, a body behind its deadline never read a command at all)
            self.drain()
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self.poll(left)
            now = time.monotonic()
            if now - deadline > spec.TICK_S:
                self.stats.overruns += 1
            self._supervise_runtime(now)
            if self.peer_done and self.tick not in self._commands:
                break  # the runtime finished before this frame
            self.play_frame()


_CHEST_LO_MM, _CHEST_HI_MM = spec.CHEST_IR_RANGE_MM
_NEAR_LO_MM, _NEAR_HI_MM = spec.HEAD_NEAR_IR_RANGE_MM
_FAR_LO_MM, _FAR_HI_MM = spec.HEAD_FAR_IR_RANGE_MM
_ACCEL_MAX_M_S2 = spec.ACCEL_RANGE_M_S2


def encode_sensor_values(tick: int, sf: SensorFrame) -> tuple:
    """A :class:`SensorFrame` as the ``Sensors`` message's values in payload order.  An IR that
    sees nothing in range reads as the far end of its range, with its bit in the range flags.

    Every clip is ``min(max(v, lo), hi)`` written out as comparisons (``lo if v < lo else (hi if
    v > hi else v)`` is the same value, a NaN passing through as it does there; this runs every
    8 ms frame)."""
    flags = 0
    v = sf.chest_ir_mm
    if v is None:
        flags, chest = 1, int(_CHEST_HI_MM)
    else:
        chest = int(round(_CHEST_LO_MM if v < _CHEST_LO_MM else (_CHEST_HI_MM if v > _CHEST_HI_MM else v)))
    v = sf.head_near_ir_mm
    if v is None:
        flags, near = flags | 2, int(_NEAR_HI_MM)
    else:
        near = int(round(_NEAR_LO_MM if v < _NEAR_LO_MM else (_NEAR_HI_MM if v > _NEAR_HI_MM else v)))
    v = sf.head_far_ir_mm
    if v is None:
        flags, far = flags | 4, int(_FAR_HI_MM)
    else:
        far = int(round(_FAR_LO_MM if v < _FAR_LO_MM else (_FAR_HI_MM if v > _FAR_HI_MM else v)))
    p = sf.paws
    switches = ((1 if p[0] else 0) | (2 if p[1] else 0) | (4 if p[2] else 0) | (8 if p[3] else 0)
                | (16 if sf.chin else 0) | (32 if sf.back else 0))
    r = _ACCEL_MAX_M_S2
    ax, ay, az = sf.accel_m_s2
    pct = sf.battery_pct
    pct = round((0.0 if pct < 0.0 else (100.0 if pct > 100.0 else pct)) * 2) / 2
    return (tick, chest, near, far,
            round(-r if ax < -r else (r if ax > r else ax), 3),
            round(-r if ay < -r else (r if ay > r else ay), 3),
            round(-r if az < -r else (r if az > r else az), 3),
            switches, flags, pct, int(round(sf.battery_mv)))
