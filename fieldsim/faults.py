"""Bus faults injected on the body's side of the bus: lost, corrupted, late frames and silences.

:class:`FaultyBus` wraps the body node's python-can bus.  Every fault is drawn from the seeded
generator it is given and timed in sim time (ticks), so a faulty lockstep run is as reproducible
as a clean one.  It counts what it did, for the run report.

* ``drop_rate``: each frame, in either direction, is lost with this probability.
* ``corrupt_rate``: each frame the body sends gets a random byte changed, or its payload cut
  short, with this probability (the receiver's end-to-end CRC catches every changed byte:
  ``bad_crc``; before DBC ``ers7-3`` one that still decoded in range was a *silent* corruption).
* ``latency_ticks`` / ``jitter_ticks``: frames the body sends arrive this many ticks late
  (plus a uniform 0..jitter extra), in order per frame ID: a CAN sender's frames of one ID leave
  its queue in order, so jitter delays a frame but never lets a later one of its ID overtake it
  (it waits behind it); frames of different IDs may overtake each other.
* ``silences``: ``(start_s, duration_s)`` windows of sim time in which the bus carries nothing.

Camera faults (:class:`FaultyCamera`): ``camera_loss_rate`` -- a due frame is never captured
(nothing written, nothing announced); ``camera_corrupt_rate`` -- a frame's pixels are damaged in
shared memory after it was written, which the reader's CRC must catch.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import can
import numpy as np

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_fields, check_integer


@dataclass(frozen=True)
class BusFaults:
    drop_rate: float = 0.0
    corrupt_rate: float = 0.0
    latency_ticks: int = 0
    jitter_ticks: int = 0
    silences: tuple[tuple[float, float], ...] = ()
    camera_loss_rate: float = 0.0
    camera_corrupt_rate: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, ("drop_rate", "corrupt_rate", "camera_loss_rate", "camera_corrupt_rate"),
                     lo=0.0, hi=1.0)
        for name in ("latency_ticks", "jitter_ticks"):
            check_integer("BusFaults", name, getattr(self, name), lo=0, hi=1000)
        for s in self.silences:
            if len(s) != 2 or not all(math.isfinite(x) and x >= 0 for x in s):
                raise ConfigError(f"bus silence {s!r} must be (start_s, duration_s), both >= 0")

    @property
    def any(self) -> bool:
        return bool(self.drop_rate or self.corrupt_rate or self.latency_ticks or self.jitter_ticks
                    or self.silences)

    @property
    def camera(self) -> bool:
        return bool(self.camera_loss_rate or self.camera_corrupt_rate)


@dataclass
class FaultStats:
    dropped_tx: int = 0
    dropped_rx: int = 0
    corrupted: int = 0
    delayed: int = 0
    silenced_tx: int = 0
    silenced_rx: int = 0
    silence_ticks: int = 0
    by_frame: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict:
        return {"dropped_sent": self.dropped_tx, "dropped_received": self.dropped_rx,
                "corrupted": self.corrupted, "delayed": self.delayed,
                "silenced_sent": self.silenced_tx, "silenced_received": self.silenced_rx,
                "silence_ticks": self.silence_ticks,
                "faulted_frames_by_id": {f"0x{k:03X}": v for k, v in sorted(self.by_frame.items())}}


class FaultyBus:
    """A bus wrapper with the python-can ``send``/``recv``/``shutdown`` the body node uses.

    ``clock_tick()`` tells it the current tick (the node's); delayed frames are released when
    their tick comes.
    """

    def __init__(self, bus, faults: BusFaults, rng: np.random.Generator) -> None:
        self.bus = bus
        self.faults = faults
        self.rng = rng
        self.stats = FaultStats()
        self.tick = 0
        self._held: list[tuple[int, int, can.Message]] = []  # (release tick, order, frame)
        self._order = 0
        self._last_due: dict[int, int] = {}  # frame ID -> release tick of its last held frame

    def set_tick(self, tick: int) -> None:
        self.tick = tick
        if self.silent:
            self.stats.silence_ticks += 1
        if self._held:
            due = [h for h in self._held if h[0] <= tick]
            if due:
                self._held = [h for h in self._held if h[0] > tick]
                for _, _, m in sorted(due, key=lambda h: (h[0], h[1])):
                    self._emit(m)

    @property
    def silent(self) -> bool:
        t = self.tick * spec.TICK_S
        return any(start <= t < start + dur for start, dur in self.faults.silences)

    def _emit(self, msg) -> None:
        if self.silent:
            self.stats.silenced_tx += 1
            return
        self.bus.send(msg)

    def send(self, msg, timeout=None) -> None:
        f, st = self.faults, self.stats
        if self.silent:
            st.silenced_tx += 1
            return
        if f.drop_rate and self.rng.random() < f.drop_rate:
            st.dropped_tx += 1
            st.by_frame[msg.arbitration_id] += 1
            return
        if f.corrupt_rate and self.rng.random() < f.corrupt_rate:
            data = bytearray(msg.data)
            if self.rng.random() < 0.5 and len(data) > 1:
                data = data[: int(self.rng.integers(0, len(data)))]  # cut short
            elif data:
                i = int(self.rng.integers(0, len(data)))
                data[i] ^= int(self.rng.integers(1, 256))
            msg = can.Message(arbitration_id=msg.arbitration_id, data=bytes(data), is_fd=msg.is_fd,
                              is_extended_id=msg.is_extended_id, timestamp=msg.timestamp)
            st.corrupted += 1
            st.by_frame[msg.arbitration_id] += 1
        delay = f.latency_ticks + (int(self.rng.integers(0, f.jitter_ticks + 1)) if f.jitter_ticks else 0)
        # never before the frame of this ID still held (a sender's queue is FIFO per ID)
        due = max(self.tick + delay, self._last_due.get(msg.arbitration_id, -1))
        if due > self.tick:
            st.delayed += 1
            self._held.append((due, self._order, msg))
            self._last_due[msg.arbitration_id] = due
            self._order += 1
            return
        self.bus.send(msg)

    def recv(self, timeout=None):
        msg = self.bus.recv(timeout)
        if msg is None:
            return None
        if self.silent:
            self.stats.silenced_rx += 1
            return None
        if self.faults.drop_rate and self.rng.random() < self.faults.drop_rate:
            self.stats.dropped_rx += 1
            self.stats.by_frame[msg.arbitration_id] += 1
            return None
        return msg

    def shutdown(self) -> None:
        self.bus.shutdown()


class FaultyCamera:
    """Wraps a :class:`fieldsim.camera_node.CameraNode`: loses or damages frames (see module doc)."""

    def __init__(self, camera, faults: BusFaults, rng: np.random.Generator) -> None:
        self.camera = camera
        self.faults = faults
        self.rng = rng
        self.lost = 0
        self.corrupted = 0

    def __getattr__(self, name):  # ring, frames, last, ... of the real camera
        return getattr(self.camera, name)

    def on_tick(self, tick, sim_time_us, world, measured_rad, truth: bool = False) -> list[tuple]:
        f = self.faults
        out = self.camera.on_tick(tick, sim_time_us, world, measured_rad, truth)
        kept = []
        for seq, slot, t_us in out:
            if f.camera_loss_rate and self.rng.random() < f.camera_loss_rate:
                self.lost += 1  # as if never captured: the runtime sees a gap in the sequence
                continue
            if f.camera_corrupt_rate and self.rng.random() < f.camera_corrupt_rate:
                self.camera.ring.corrupt_payload(slot, int(self.rng.integers(0, 1 << 30)),
                                                 int(self.rng.integers(1, 256)))
                self.corrupted += 1
            kept.append((seq, slot, t_us))
        return kept

    def as_dict(self) -> dict:
        return {"camera_frames_lost": self.lost, "camera_frames_corrupted": self.corrupted}
