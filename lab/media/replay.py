"""``ers7 replay LOG``: run the runtime against a recorded bus log and check it says the same.

The body's and camera's frames from the log are fed, in order, to a fresh runtime (the same
scenario's controller) over an in-process bus; every frame the runtime sends is compared with
the runtime frames recorded at that point.  Because nothing in the runtime reads the wall clock
or unseeded randomness, a lockstep recording replays exactly; the first difference is reported.

``ers7 run --record FILE`` writes ``FILE.meta.json`` beside the log (scenario, seed, gait), so
``ers7 replay FILE`` needs no other arguments.  Camera frames live in shared memory, not on the
bus, so for a seeing robot ``--record`` also keeps every frame the camera wrote in
``FILE.frames.npz``; the replay writes each one into its own ring just before the log's
``FrameReady`` announces it.  Limitation: frames damaged by an injected camera fault are kept as
rendered, so such runs do not replay exactly.

**What counts as reproduced.** The meta file carries its own digest and the log's and frames
file's frame counts and digests (:mod:`lab.media.recording`).  A replay is ``reproduced`` only when the
meta file is unedited, the log and the frames file are the ones it describes, the log holds at
least one runtime frame, and every runtime frame is replayed identically; otherwise
``differences`` lists each finding, first the first (``first_difference``): an edited meta file,
a log cut or extended (its frame count), the first block of frames that differs, a changed frames
file, then the first runtime frame that differs (``first_mismatch``).  A meta file written before
these digests replays as before, and the report says it could not check the files
(``verified: false``).  A meta file or frames file that cannot be read is a :class:`ConfigError`;
the replay's shared-memory ring is released on every path.
"""

from __future__ import annotations

import itertools
import json
import time
import zipfile
from contextlib import ExitStack
from pathlib import Path

from ers7.contract import BODY_NODE, CAMERA_NODE, FRAME_READY_ID, RUNTIME_NODE, default_codec
from ers7.contract.bus import open_bus
from ers7.errors import ConfigError
from lab.media.recording import LogDigest, file_sha256, frames_path, meta_digest, meta_path

_channels = itertools.count()


def _load_frames(path: Path) -> tuple[list[int], list[int], "object"]:
    """(seq, capture_time_us, images) of a frames file; raises :class:`ConfigError` naming it."""
    import numpy as np

    try:
        with np.load(path) as data:
            seq, t_us, images = data["seq"], data["capture_time_us"], data["images"]
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as e:
        raise ConfigError(f"{path}: not a readable frames file ({type(e).__name__}: {e})") from e
    if seq.ndim != 1 or t_us.shape != seq.shape or images.dtype != np.uint8 or images.ndim != 4 \
            or len(images) != len(seq):
        raise ConfigError(f"{path}: malformed frames file (seq {seq.shape}, capture_time_us {t_us.shape}, "
                          f"images {images.dtype} {images.shape})")
    return [int(v) for v in seq], [int(v) for v in t_us], images


class _ReplayRing:
    """A frame ring fed from ``LOG.frames.npz``: frame ``seq`` is written when it is announced.
    Close it (or enter it in an ExitStack): it owns a shared-memory block."""

    def __init__(self, path: Path) -> None:
        from ers7.contract.frame_ring import FrameRing

        self._seq, self._t_us, self._images = _load_frames(path)
        shape = tuple(int(v) for v in self._images.shape[1:])
        self.ring = FrameRing.create(n_slots=4, frame_shape=shape)
        self._next = 0

    def announce(self, seq: int) -> None:
        while self._next < len(self._seq) and self._seq[self._next] <= seq:
            got, _ = self.ring.write(self._images[self._next], self._t_us[self._next])
            if got != self._seq[self._next]:
                raise ConfigError(f"recorded camera frames are not consecutive at seq {self._seq[self._next]}")
            self._next += 1

    def read(self, seq: int, slot: int, capture_time_us=None):
        return self.ring.read(seq, slot, capture_time_us)

    def close(self) -> None:
        self.ring.close()


def _sender(codec, frame_id: int) -> str | None:
    if not codec.knows(frame_id):
        return None
    senders = codec.message(frame_id).senders
    return senders[0] if senders else None


class _FrozenClock:
    """Link supervision needs a clock; a replay is instantaneous, so the link never times out."""

    def __call__(self) -> float:
        return 0.0


def _read_meta(log: Path) -> dict:
    p = meta_path(log)
    if not p.exists():
        return {}
    try:
        meta = json.loads(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise ConfigError(f"{p}: cannot read ({e.strerror})") from e
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ConfigError(f"{p}: not JSON ({e})") from e
    if not isinstance(meta, dict):
        raise ConfigError(f"{p}: a JSON {type(meta).__name__}, not a meta object")
    for key, types, what in (("scenario", (str, type(None)), "a string"), ("gait", (str, dict, type(None)), "a string"),
                             ("sha256", (str,), "a string"), ("scenario_tables", (dict,), "a table")):
        if key in meta and not isinstance(meta[key], types):
            raise ConfigError(f"{p}: {key} = {meta[key]!r} is not {what}")
    seed = meta.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{p}: seed = {seed!r} is not an integer ≥ 0")
    for key in ("log", "frames_file"):
        if key in meta and not (isinstance(meta[key], dict) and isinstance(meta[key].get("frames"), int)
                                and isinstance(meta[key].get("sha256"), str)):
            raise ConfigError(f"{p}: {key} = {meta[key]!r} is not a frame count and digest")
    return meta


def _read_log(log: Path) -> tuple[list, str | None]:
    """The log's frames, and why reading stopped early (a cut or damaged line), if it did."""
    import can

    msgs: list = []
    try:
        reader = can.LogReader(str(log))
    except Exception as e:  # python-can raises various errors for unreadable logs
        raise ConfigError(f"cannot read bus log {str(log)!r}: {e}") from e
    try:
        for m in reader:
            msgs.append(m)
    except Exception as e:  # noqa: BLE001 -- a damaged line: report where, replay what came before
        if not msgs:
            raise ConfigError(f"cannot read bus log {str(log)!r}: {e}") from e
        return msgs, f"the log is unreadable after frame {len(msgs)} ({type(e).__name__}: {e})"
    finally:
        reader.stop()
    return msgs, None


def _check_log(meta: dict, msgs: list) -> list[str]:
    """Differences between the log's frames and what meta.json says about them."""
    want = meta["log"]
    digest = LogDigest()
    for m in msgs:
        digest.add(m)
    got = digest.as_dict()
    out = []
    if got["frames"] != want["frames"]:
        kind = "cut" if got["frames"] < want["frames"] else "extended"
        out.append(f"the log holds {got['frames']} frames, meta.json says {want['frames']} ({kind})")
    if got["sha256"] != want["sha256"]:
        n = int(want.get("block_frames", got["block_frames"]))
        blocks = want.get("blocks") or []
        first = next((k for k, (a, b) in enumerate(zip(got["blocks"], blocks)) if a != b), None)
        if first is not None:
            out.append(f"frames {first * n}–{min((first + 1) * n, got['frames']) - 1} of the log differ from the "
                       f"recording (first differing block of {n})")
        elif got["frames"] == want["frames"]:
            out.append("the log's frames differ from the recording's digest")
    return out


def replay(log: str | Path, *, scenario: str | Path | None = None, gait: str | Path | None = None) -> dict:
    """Replay ``log``; returns a report with ``reproduced`` (bool), ``differences`` and the first
    mismatch.  Raises :class:`ConfigError` for a missing log or scenario, or a meta or frames file
    that cannot be read."""
    from lab.sim.assembly import make_controller
    from lab.sim.scenario import load_scenario, scenario_from_tables
    from runtime.motion import GaitParams

    log = Path(log)
    if not log.exists():
        raise ConfigError(f"log file {str(log)!r} does not exist")
    meta = _read_meta(log)
    if scenario is not None:
        sc = load_scenario(scenario)
    elif "scenario_tables" in meta:  # the scenario the run ran, serialised from the object
        where = meta.get("scenario")
        sc = scenario_from_tables(meta["scenario_tables"], Path(where) if where else None)
    elif meta.get("scenario"):
        sc = load_scenario(meta["scenario"])
    else:
        raise ConfigError(f"no scenario for {log}: pass --scenario (no {meta_path(log).name} beside it)")
    gait = gait or meta.get("gait")
    if isinstance(gait, dict):
        gait = GaitParams.from_mapping(gait, where=f"{meta_path(log)}: gait")
    codec = default_codec()
    msgs, read_error = _read_log(log)

    differences: list[str] = []
    verified = "sha256" in meta and "log" in meta
    if meta and "sha256" in meta and meta["sha256"] != meta_digest(meta):
        differences.append(f"{meta_path(log).name} was edited (its digest does not match its content)")
    if read_error:
        differences.append(read_error)
    if "log" in meta:
        differences += _check_log(meta, msgs)
    seeing = sc.world.camera
    if seeing and not frames_path(log).exists():
        raise ConfigError(f"{log} is a seeing robot's run but {frames_path(log).name} (its camera frames) "
                          f"is missing")
    if seeing and "frames_file" in meta and file_sha256(frames_path(log)) != meta["frames_file"]["sha256"]:
        differences.append(f"{frames_path(log).name} differs from the one recorded (digest)")

    wall0 = time.perf_counter()
    produced: list = []
    recorded: list = []
    with ExitStack() as stack:
        replay_ring = None
        if seeing:
            replay_ring = _ReplayRing(frames_path(log))
            stack.callback(replay_ring.close)
            if "frames_file" in meta and len(replay_ring._seq) != meta["frames_file"]["frames"]:
                differences.append(f"{frames_path(log).name} holds {len(replay_ring._seq)} frames, meta.json says "
                                   f"{meta['frames_file']['frames']}")
        controller = make_controller(sc, gait, ring=replay_ring, seed=int(meta.get("seed", 0)))
        produced, recorded = _feed(stack, codec, msgs, controller, replay_ring)

    mismatch = next((i for i, (a, b) in enumerate(zip(produced, recorded)) if a != b), None)
    if not recorded:
        differences.append("the log holds no runtime frames: nothing was compared")
    if mismatch is not None:
        differences.append(f"runtime frame {mismatch} differs from the recorded one")
    elif len(produced) != len(recorded):
        differences.append(f"the runtime sent {len(produced)} frames, the log recorded {len(recorded)}")
    report = {
        "log": str(log),
        "scenario": str(scenario),
        "frames_in_log": len(msgs),
        "recorded_runtime_frames": len(recorded),
        "replayed_runtime_frames": len(produced),
        "reproduced": not differences,
        "verified": verified,
        "differences": differences,
        "wall_time_s": round(time.perf_counter() - wall0, 3),
    }
    if differences:
        report["first_difference"] = differences[0]
    if mismatch is not None:
        fid, data = recorded[mismatch]
        got = produced[mismatch]
        report["first_mismatch"] = {
            "index": mismatch,
            "recorded": f"{codec.message(fid).name if codec.knows(fid) else hex(fid)} {data.hex()}",
            "replayed": f"{codec.message(got[0]).name if codec.knows(got[0]) else hex(got[0])} {got[1].hex()}",
        }
    return report


def _feed(stack: ExitStack, codec, msgs: list, controller, replay_ring) -> tuple[list, list]:
    """Feed the body's and camera's frames to ``controller`` over a private in-process bus;
    returns (runtime frames it sent, runtime frames the log recorded) as (id, data) pairs."""
    import can

    from runtime.link import Link

    perception = controller.perception
    produced: list = []
    recorded: list = []
    channel = f"replay{next(_channels)}"  # a private in-process bus per replay
    feeder = stack.enter_context(open_bus(f"virtual:{channel}"))
    robot_bus = stack.enter_context(open_bus(f"virtual:{channel}"))
    link = Link(robot_bus, controller, clock=_FrozenClock(),
                on_frame_ready=perception.on_frame_ready if perception else None)
    for m in msgs:
        who = _sender(codec, m.arbitration_id)
        if who == RUNTIME_NODE:
            recorded.append((m.arbitration_id, bytes(m.data)))
            continue
        if who not in (BODY_NODE, CAMERA_NODE) and who is not None:
            continue
        if (replay_ring is not None and m.arbitration_id == FRAME_READY_ID
                and len(m.data) == codec.message(FRAME_READY_ID).length):
            replay_ring.announce(int.from_bytes(bytes(m.data[:4]), "little"))
        feeder.send(can.Message(arbitration_id=m.arbitration_id, data=bytes(m.data), is_fd=m.is_fd,
                                is_extended_id=m.is_extended_id, timestamp=m.timestamp))
        link.drain()
        while (out := feeder.recv(0.0)) is not None:
            produced.append((out.arbitration_id, bytes(out.data)))
    return produced, recorded
