"""Recording a run: the bus traffic as a python-can log, the camera frames beside it, and a meta file.

``ers7 run --record FILE`` writes ``FILE`` (``.log``, ``.asc`` or ``.blf``, python-can's writers),
``FILE.frames.npz`` (every frame a seeing robot's camera wrote, for replay) and ``FILE.meta.json``
(scenario, seed, gait, bus, clock), so ``ers7 replay FILE`` needs nothing else.  In lockstep it
also writes ``FILE.truth.jsonl.gz``, for people and ``ers7 export`` (replay never reads it): one
JSON line a command buffer, streamed as the run goes, with the world's ground truth, the behaviour
state and the ball filter's estimate (:class:`TruthRecorder`).

The meta file also vouches for the other two: ``log`` holds the log's frame count, a SHA-256 over
its frames (ID, flags, data and timestamp in µs, so it is the same whichever format python-can
wrote) and one digest per block of :data:`BLOCK_FRAMES` frames, so a replay can name the first
block that differs; ``frames_file`` holds the frames file's frame count and SHA-256; and
``sha256`` covers the meta file's own content, so an edited seed is seen; ``truth_file`` holds the
truth file's line count and SHA-256. These are checksums against damage and careless edits, not
signatures.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import struct
from collections.abc import Iterable
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ers7.contract.bus import open_bus
from ers7.errors import ConfigError
from ers7.files import AtomicFile, atomic_write

RECORD_SUFFIXES = (".log", ".asc", ".blf")
BLOCK_FRAMES = 256  # frames per block digest in meta.json
_FRAME_HEAD = struct.Struct("<IBBBq")  # id, extended, fd, length, timestamp µs


def open_recorder(stack: ExitStack, bus_url: str, path: str | Path):
    """A bus that hears all traffic and a python-can writer chosen by the file's extension, marking
    each frame Tx or Rx as the runtime sent or received it (:mod:`lab.media.buslog`)."""
    from ers7.contract import RUNTIME_NODE
    from lab.media.buslog import open_node_writer

    p = Path(path)
    if p.suffix not in RECORD_SUFFIXES:
        raise ConfigError(f"record file {str(p)!r}: extension {p.suffix!r} is not valid; "
                          f"valid: {', '.join(RECORD_SUFFIXES)}")
    p.parent.mkdir(parents=True, exist_ok=True)
    bus = stack.enter_context(open_bus(bus_url))
    writer = open_node_writer(p, bus_url, RUNTIME_NODE)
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
        """Write ``LOG.frames.npz`` atomically (an exclusive temporary file in its folder)."""
        with AtomicFile(path) as out:
            np.savez_compressed(out.file, seq=np.array(self.seqs, np.int64),
                                capture_time_us=np.array(self.times_us, np.int64),
                                images=np.array(self.images, np.uint8))


class TruthRecorder:
    """Streams one JSON line a command buffer to ``LOG.truth.jsonl.gz`` (:func:`truth_path`):
    ``t_s`` (sim time, s, the end of the buffer), ``truth`` (the world's ``ground_truth()``: field
    frame, mm, rad), ``state`` (the behaviour's ``state_path``) and, for a seeing robot,
    ``belief``: its ball filter's estimate (robot frame from the body centre, mm, mm/s, s).  Only
    reads the world and the controller.  Written to a temporary file renamed over the target on
    :meth:`close` (idempotent); gzip without a time stamp, so the same run gives the same bytes.
    A context manager; on an error the temporary file is removed."""

    def __init__(self, log: str | Path) -> None:
        self.path = truth_path(log)
        self.samples = 0  # lines written
        self._out = AtomicFile(self.path)
        self._gz = gzip.GzipFile(filename="", mode="wb", fileobj=self._out.file, mtime=0)
        self._closed = False

    def sample(self, t_s: float, truth: dict, controller) -> None:
        line = {"t_s": t_s, "truth": truth, "state": controller.state_path}
        if controller.perception is not None:
            b = controller.perception.world.ball.state
            line["belief"] = {"valid": b.valid, "x_mm": b.x_mm, "y_mm": b.y_mm, "vx_mm_s": b.vx_mm_s,
                              "vy_mm_s": b.vy_mm_s, "last_seen_s": b.last_seen_s}
        self._gz.write(json.dumps(line, separators=(",", ":"), default=_plain).encode() + b"\n")
        self.samples += 1

    def close(self, keep: bool = True) -> None:
        """Finish the file (``keep=False``: remove it, e.g. after a failed run)."""
        if self._closed:
            return
        self._closed = True
        self._gz.close()
        if keep:
            self._out.commit()
        else:
            self._out.discard()

    def __enter__(self) -> "TruthRecorder":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(keep=exc_type is None)


def _plain(value):
    """A numpy scalar as the Python value JSON knows (``json.dumps``'s ``default``)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def truth_path(log: str | Path) -> Path:
    return Path(str(log) + ".truth.jsonl.gz")


def frames_path(log: str | Path) -> Path:
    return Path(str(log) + ".frames.npz")


def meta_path(log: str | Path) -> Path:
    return Path(str(log) + ".meta.json")


class LogDigest:
    """Frame count, SHA-256 and per-block digests of a bus log's frames, fed one frame at a time."""

    def __init__(self) -> None:
        self.frames = 0
        self._all = hashlib.sha256()
        self._block = hashlib.sha256()
        self.blocks: list[str] = []

    def add(self, msg) -> None:
        data = bytes(msg.data or b"")
        blob = _FRAME_HEAD.pack(int(msg.arbitration_id), bool(msg.is_extended_id), bool(msg.is_fd), len(data),
                                round(float(msg.timestamp) * 1e6)) + data
        self._all.update(blob)
        self._block.update(blob)
        self.frames += 1
        if self.frames % BLOCK_FRAMES == 0:
            self.blocks.append(self._block.hexdigest()[:16])
            self._block = hashlib.sha256()

    def as_dict(self) -> dict:
        blocks = list(self.blocks)
        if self.frames % BLOCK_FRAMES:
            blocks.append(self._block.hexdigest()[:16])
        return {"frames": self.frames, "sha256": self._all.hexdigest(), "block_frames": BLOCK_FRAMES,
                "blocks": blocks}


def digest_frames(msgs: Iterable) -> dict:
    """:class:`LogDigest` of all ``msgs``, as meta.json stores it."""
    d = LogDigest()
    for m in msgs:
        d.add(m)
    return d.as_dict()


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def meta_digest(meta: dict) -> str:
    """SHA-256 of a meta document without its own ``sha256``."""
    body = {k: v for k, v in meta.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def write_meta(log: str | Path, **fields) -> None:
    """Write ``LOG.meta.json``: ``fields`` plus the log's and the frames file's counts and digests
    (read back from the finished files) and the meta file's own digest."""
    import can

    meta = dict(fields)
    with can.LogReader(str(log)) as reader:
        meta["log"] = digest_frames(reader)
    fp = frames_path(log)
    if fp.exists():
        with np.load(fp) as data:
            n = int(len(data["seq"]))
        meta["frames_file"] = {"frames": n, "sha256": file_sha256(fp)}
    tp = truth_path(log)
    if tp.exists():
        with gzip.open(tp, "rb") as f:
            n = sum(1 for _ in f)
        meta["truth_file"] = {"samples": n, "sha256": file_sha256(tp)}
    meta["sha256"] = meta_digest(meta)
    atomic_write(meta_path(log), json.dumps(meta, indent=2, sort_keys=True) + "\n")


