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
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path

from ers7.contract import BODY_NODE, CAMERA_NODE, FRAME_READY_ID, RUNTIME_NODE, default_codec
from ers7.contract.bus import open_bus
from ers7.errors import ConfigError
from lab.recording import frames_path, meta_path


_channels = itertools.count()


class _ReplayRing:
    """A frame ring fed from ``LOG.frames.npz``: frame ``seq`` is written when it is announced."""

    def __init__(self, path: Path) -> None:
        import numpy as np

        from ers7.contract.frame_ring import FrameRing

        data = np.load(path)
        self._seq = [int(v) for v in data["seq"]]
        self._t_us = [int(v) for v in data["capture_time_us"]]
        self._images = data["images"]
        self.ring = FrameRing.create(n_slots=4)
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


def replay(log: str | Path, *, scenario: str | Path | None = None, gait: str | Path | None = None) -> dict:
    """Replay ``log``; returns a report with ``reproduced`` (bool) and the first mismatch."""
    import can

    from lab import scenario as scenario_mod
    from lab.assembly import make_controller
    from runtime.link import Link

    log = Path(log)
    if not log.exists():
        raise ConfigError(f"log file {str(log)!r} does not exist")
    meta = {}
    if meta_path(log).exists():
        meta = json.loads(meta_path(log).read_text())
    scenario = scenario or meta.get("scenario")
    if scenario is None:
        raise ConfigError(f"no scenario for {log}: pass --scenario (no {meta_path(log).name} beside it)")
    gait = gait or meta.get("gait")
    sc = scenario_mod.load_scenario(scenario)
    codec = default_codec()
    try:
        msgs = list(can.LogReader(str(log)))
    except Exception as e:  # python-can raises various errors for unreadable logs
        raise ConfigError(f"cannot read bus log {str(log)!r}: {e}") from e

    wall0 = time.perf_counter()
    replay_ring = None
    if sc.world.get("camera", False):
        if not frames_path(log).exists():
            raise ConfigError(f"{log} is a seeing robot's run but {frames_path(log).name} (its camera frames) "
                              f"is missing")
        replay_ring = _ReplayRing(frames_path(log))
    controller = make_controller(sc, gait, ring=replay_ring, seed=int(meta.get("seed", 0)))
    perception = controller.perception
    produced: list = []
    recorded: list = []
    channel = f"replay{next(_channels)}"  # a private in-process bus per replay
    with open_bus(f"virtual:{channel}") as feeder, open_bus(f"virtual:{channel}") as robot_bus:
        link = Link(robot_bus, controller, clock=_FrozenClock(),
                    on_frame_ready=perception.on_frame_ready if perception else None)
        for m in msgs:
            who = _sender(codec, m.arbitration_id)
            if who == RUNTIME_NODE:
                recorded.append((m.arbitration_id, bytes(m.data)))
                continue
            if who not in (BODY_NODE, CAMERA_NODE) and who is not None:
                continue
            if replay_ring is not None and m.arbitration_id == FRAME_READY_ID and len(m.data) == 16:
                replay_ring.announce(int.from_bytes(bytes(m.data[:4]), "little"))
            feeder.send(can.Message(arbitration_id=m.arbitration_id, data=bytes(m.data), is_fd=m.is_fd,
                                    is_extended_id=m.is_extended_id, timestamp=m.timestamp))
            link.drain()
            while (out := feeder.recv(0.0)) is not None:
                produced.append((out.arbitration_id, bytes(out.data)))
    if replay_ring is not None:
        replay_ring.close()
    mismatch = next((i for i, (a, b) in enumerate(zip(produced, recorded)) if a != b), None)
    reproduced = mismatch is None and len(produced) == len(recorded)
    report = {
        "log": str(log),
        "scenario": str(scenario),
        "frames_in_log": len(msgs),
        "recorded_runtime_frames": len(recorded),
        "replayed_runtime_frames": len(produced),
        "reproduced": reproduced,
        "wall_time_s": round(time.perf_counter() - wall0, 3),
    }
    if mismatch is not None:
        fid, data = recorded[mismatch]
        got = produced[mismatch]
        report["first_mismatch"] = {
            "index": mismatch,
            "recorded": f"{codec.message(fid).name if codec.knows(fid) else hex(fid)} {data.hex()}",
            "replayed": f"{codec.message(got[0]).name if codec.knows(got[0]) else hex(got[0])} {got[1].hex()}",
        }
    return report
