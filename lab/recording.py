"""Recording a run: the bus traffic as a python-can log, the camera frames beside it, and a meta file.

``ers7 run --record FILE`` writes ``FILE`` (``.log``, ``.asc`` or ``.blf``, python-can's writers),
``FILE.frames.npz`` (every frame a seeing robot's camera wrote, for replay) and ``FILE.meta.json``
(scenario, seed, gait, bus, clock), so ``ers7 replay FILE`` needs nothing else.
"""

from __future__ import annotations

import json
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ers7.contract.bus import open_bus
from ers7.errors import ConfigError

RECORD_SUFFIXES = (".log", ".asc", ".blf")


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


def drain_to(bus, writer, count: list[int]) -> None:
    while (m := bus.recv(0.0)) is not None:
        writer(m)
        count[0] += 1


class FrameRecorder:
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


def frames_path(log: str | Path) -> Path:
    return Path(str(log) + ".frames.npz")


def meta_path(log: str | Path) -> Path:
    return Path(str(log) + ".meta.json")


def write_meta(log: str | Path, **fields) -> None:
    meta_path(log).write_text(json.dumps(fields, indent=2, sort_keys=True) + "\n")


