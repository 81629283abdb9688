"""The VirtualERS7 bus node: the robot's hardware on the far side of the bus, and the clock master.

Every 8 ms tick the node sends ``Sync(tick, sim_time)``, ``JointState`` (measured angles, fault
and saturated bits) and ``Sensors``, then takes the runtime's ``JointCommand`` for that tick and
its ``TickDone``, and advances servos and world to the next tick.

* **lockstep**: the node waits for ``TickDone(tick)`` (up to ``lockstep_timeout_s`` of wall time,
  then it counts the command as missing and goes on) -- deterministic, as fast as the CPU allows.
* **real time**: ticks follow the wall clock every 8 ms; the latest command is used, and
  commands that arrive for an old tick or not at all are counted (``late_commands``,
  ``missing_commands``), as are ticks the node itself overran.

The node never raises on a bad frame: it is counted (see :mod:`ers7.contract.validate`) and
dropped.  Physics always advances in sim time; the wall clock only paces real-time mode.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from ers7 import spec
from ers7.contract import (BODY_NODE, HEARTBEAT_RUNTIME_ID, HEARTBEAT_PERIOD_TICKS, JOINT_COMMAND_ID,
                           NODE_DONE, NODE_RUNNING, TICK_DONE_ID, default_codec)
from ers7.contract.endpoint import Endpoint, joint_bounds_rad
from ers7.contract.validate import FrameValidator
from ers7.errors import ConfigError
from ers7.validation import check_number
from fieldsim.drivers import WorldDriver
from fieldsim.field import check_physics_dt
from fieldsim.servo import ServoBank, ServoParams, _clip
from fieldsim.world import EmptyWorld, SensorFrame, World

_log = logging.getLogger("ers7.body")

CLOCK_MODES = ("lockstep", "realtime")
_U16_MAX = 65535
_MEASURED_LO_RAD, _MEASURED_HI_RAD = joint_bounds_rad("JointState")


@dataclass
class BodyStats:
    """What the body node counted (reported by ``ers7 sim`` and ``ers7 run``)."""

    ticks: int = 0
    commands: int = 0
    late_commands: int = 0  # a command for an earlier tick (real time), or after TickDone
    missing_commands: int = 0  # a tick that ended with no command for it
    overruns: int = 0  # real time: the node itself finished a tick after its deadline
    lockstep_timeouts: int = 0  # lockstep: no TickDone within lockstep_timeout_s of wall time
    tx_errors: int = 0
    rejected: dict = field(default_factory=dict)
    #: real time only: wall ms from a tick's Sync to its JointCommand, per answered tick -- on
    #: time or late (a late one is timed from its own tick's Sync, up to _LATENCY_HISTORY ticks back)
    command_latency_ms: list = field(default_factory=list)

    def latency_summary(self) -> dict:
        """Command latency and jitter (ms) over the answered ticks; empty in lockstep."""
        lat = np.array(self.command_latency_ms)
        if lat.size == 0:
            return {}
        return {"command_latency_ms_mean": round(float(lat.mean()), 3),
                "command_latency_ms_p99": round(float(np.percentile(lat, 99)), 3),
                "command_latency_ms_max": round(float(lat.max()), 3),
                "command_jitter_ms_sd": round(float(lat.std()), 3)}


#: Real time: how many ticks back a late command is still timed from its own Sync.
_LATENCY_HISTORY = 64


class VirtualERS7:
    """The simulated ERS-7's hardware as a bus node.  A context manager; ``close()`` is idempotent.

    ``bus`` is a python-can bus (the node does not own it unless ``own_bus``); ``world`` defaults
    to :class:`~fieldsim.world.EmptyWorld`; ``rng`` drives servo and sensor noise.
    """

    def __init__(self, bus, rng: np.random.Generator, world: World | None = None, *,
                 clock: str = "lockstep", servo_params: ServoParams = ServoParams(),
                 initial_rad=None, lockstep_timeout_s: float = 2.0, own_bus: bool = False,
                 driver: WorldDriver | None = None, camera=None) -> None:
        if clock not in CLOCK_MODES:
            raise ConfigError(f"clock mode {clock!r} is not valid; valid: {', '.join(CLOCK_MODES)}")
        check_number("VirtualERS7", "lockstep_timeout_s", lockstep_timeout_s, lo=0.0, lo_open=True)
        self.bus = bus
        self.rng = rng
        self.world = world if world is not None else EmptyWorld()
        self.driver = driver if driver is not None else WorldDriver()
        self.camera = camera  # a fieldsim.camera_node.CameraNode, or None for a blind robot
        self.substeps = check_physics_dt(self.world.physics_dt_s)
        self.clock = clock
        self.servos = ServoBank(rng, servo_params, initial_rad)
        self.lockstep_timeout_s = lockstep_timeout_s
        self.codec = default_codec()
        self.validator = FrameValidator(self.codec, BODY_NODE)
        self.stats = BodyStats()
        self.endpoint = Endpoint(bus, self.stats, _log, "body")
        self.tick = 0
        self.peer_done = False  # the runtime said its job is finished
        self.peer_seen = False  # any valid frame from the runtime yet
        self._own_bus = own_bus
        self._closed = False
        self._have_command = False
        self._tick_done = False
        self._published_wall = 0.0
        self._published_walls: dict[int, float] = {}  # real time: tick -> wall time of its Sync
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

    def publish_tick(self) -> None:
        """Send this tick's Sync, JointState and Sensors (and a heartbeat every second)."""
        self._have_command = False
        self._tick_done = False
        self._published_wall = time.monotonic() if self.clock == "realtime" else 0.0
        if self.clock == "realtime":
            self._published_walls[self.tick] = self._published_wall
            self._published_walls.pop(self.tick - _LATENCY_HISTORY, None)
        if hasattr(self.bus, "set_tick"):  # a fault injector times its faults in ticks
            self.bus.set_tick(self.tick)
        s = self.servos
        self._send(self._m_sync, (self.tick, self.sim_time_us))
        measured = _clip(s.measured_rad(), _MEASURED_LO_RAD, _MEASURED_HI_RAD)
        self._send(self._m_state, (self.tick, *measured.tolist(), s.bits(s.fault), s.bits(s.saturated)))
        if self.camera is not None:
            # the camera node shares this node's bus connection; its frames are its own
            for values in self.camera.on_tick(self.tick, self.sim_time_us, self.world, measured):
                self._send(self._m_frame, values)
        sf = self.world.sense(s, self.rng)
        self.last_sensors = sf
        self._send(self._m_sensors, encode_sensor_values(self.tick, sf))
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
        fid, values = ok
        self.peer_seen = True
        if fid == JOINT_COMMAND_ID:
            tick = int(values[0])
            if tick == self.tick and not self._tick_done:
                self.servos.command(values[1:])
                self._have_command = True
                self.stats.commands += 1
                if self.clock == "realtime":
                    self.stats.command_latency_ms.append((time.monotonic() - self._published_wall) * 1e3)
            elif self.clock == "realtime" and tick < self.tick:
                # real time uses the latest command even if it is late; count it, and time it
                self.servos.command(values[1:])
                self.stats.late_commands += 1
                sent = self._published_walls.get(tick)
                if sent is not None:
                    self.stats.command_latency_ms.append((time.monotonic() - sent) * 1e3)
            else:
                self.stats.late_commands += 1
        elif fid == TICK_DONE_ID:
            if int(values[0]) == self.tick:
                self._tick_done = True
        elif fid == HEARTBEAT_RUNTIME_ID:
            if int(values[1]) == NODE_DONE:
                self.peer_done = True

    def poll(self, timeout_s: float = 0.0) -> bool:
        """Handle one frame if one arrives within ``timeout_s``; True if one did."""
        msg = self.bus.recv(timeout_s)
        if msg is None:
            return False
        self.handle(msg)
        return True

    def drain(self) -> None:
        while self.poll(0.0):
            pass

    @property
    def tick_done(self) -> bool:
        return self._tick_done

    # --- advancing ---------------------------------------------------------------------------
    def advance(self) -> None:
        """End the tick: count a missing command, step servos and world to the next tick."""
        if not self._have_command:
            self.stats.missing_commands += 1
        dt = self.world.physics_dt_s
        for _ in range(self.substeps):
            self.servos.step(dt)
            self.world.step(dt, self.servos)
        self.driver.after_tick(self.world, self.tick)
        self.tick += 1
        self.stats.ticks += 1
        self.stats.rejected = dict(self.validator.rejected)

    @property
    def finished(self) -> bool:
        """The runtime or the world-side driver has declared the job done."""
        return self.peer_done or self.driver.finished

    def wait_tick_done(self) -> bool:
        """Lockstep: handle frames until ``TickDone(tick)`` or the timeout; False on timeout."""
        deadline = time.monotonic() + self.lockstep_timeout_s
        while not (self._tick_done or self.peer_done):
            left = deadline - time.monotonic()
            if left <= 0:
                _log.warning("body: no TickDone for tick %d within %.2f s", self.tick,
                             self.lockstep_timeout_s)
                self.stats.lockstep_timeouts += 1
                return False
            self.poll(left)
        return self._tick_done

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
        """Tick until the runtime reports done, ``max_ticks`` ticks, or ``stop()`` is true."""
        if self.clock == "lockstep":
            while not self.finished and (max_ticks is None or self.stats.ticks < max_ticks):
                if stop is not None and stop():
                    break
                self.publish_tick()
                if not self.wait_tick_done() and self.peer_done:
                    break  # the runtime finished before this tick: it never happened
                self.advance()
        else:
            self._run_realtime(max_ticks, stop)
        for _ in range(3 if self.driver.finished else 1):  # a frame may be lost; say it thrice
            self._heartbeat()
        return self.stats

    def _run_realtime(self, max_ticks, stop) -> None:
        start = time.monotonic()
        while not self.finished and (max_ticks is None or self.stats.ticks < max_ticks):
            if stop is not None and stop():
                break
            deadline = start + (self.stats.ticks + 1) * spec.TICK_S
            self.publish_tick()
            # what arrived while this node was busy: an overrunning body must still hear the
            # runtime (without this, a body behind its deadline never read a command at all)
            self.drain()
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self.poll(left)
            if time.monotonic() - deadline > spec.TICK_S:
                self.stats.overruns += 1
            if self.peer_done and not self._have_command:
                break  # the runtime finished before this tick
            self.advance()


def encode_sensor_values(tick: int, sf: SensorFrame) -> tuple:
    """A :class:`SensorFrame` as the ``Sensors`` message's values in payload order."""
    flags = 0
    ir = []
    for bit, (v, (lo, hi)) in enumerate(((sf.chest_ir_mm, spec.CHEST_IR_RANGE_MM),
                                         (sf.head_near_ir_mm, spec.HEAD_NEAR_IR_RANGE_MM),
                                         (sf.head_far_ir_mm, spec.HEAD_FAR_IR_RANGE_MM))):
        if v is None:
            flags |= 1 << bit
            ir.append(int(hi))  # nothing in range reads as the far end of the range
        else:
            ir.append(int(round(min(max(v, lo), hi))))
    switches = sum(1 << i for i, p in enumerate(sf.paws) if p) | (16 if sf.chin else 0) | (32 if sf.back else 0)
    ax, ay, az = (round(min(max(a, -spec.ACCEL_RANGE_M_S2), spec.ACCEL_RANGE_M_S2), 3) for a in sf.accel_m_s2)
    pct = round(min(max(sf.battery_pct, 0.0), 100.0) * 2) / 2
    return (tick, ir[0], ir[1], ir[2], ax, ay, az, switches, flags, pct, int(round(sf.battery_mv)))
