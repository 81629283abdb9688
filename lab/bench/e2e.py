"""``ers7 bench e2e``: random and replayed-but-stale frames injected into a run, counted, not obeyed.

A scenario runs twice in one process on the in-process ``local`` bus, in lockstep: clean, then
with a third connection injecting, between command buffers, ``random`` random frames and ``stale``
replays of genuine frames the run sent at least one buffer earlier.  Random frames are standard
11-bit CAN FD frames: half with a uniform random ID and FD length, half forged on a contract ID
with its contract length, all with random payloads.  The result gives every injected frame's fate
per node and reason, and whether the injected run's report equals the clean run's apart from the
counts of rejected frames (``rejected_frames``, ``rejected_by_reason``) and the wall clock.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ers7.contract import default_codec
from lab.bench.machine import machine

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
#: report fields that count protocol rejections or measure the wall clock: what may differ
PROTOCOL_KEYS = ("rejected_frames", "rejected_by_reason", "wall_time_s", "realtime_factor", "bus")


def _strip(report):
    if isinstance(report, dict):
        return {k: _strip(v) for k, v in report.items() if k not in PROTOCOL_KEYS}
    return report


def random_frames(rng: np.random.Generator, n: int) -> list:
    """``n`` random standard-ID CAN FD frames, half on contract IDs with the contract's length."""
    import can

    codec = default_codec()
    known = [(m.frame_id, m.length) for m in codec.messages]
    out = []
    ids = rng.integers(0, 0x800, n)
    lens = rng.integers(0, len(FD_LENGTHS), n)
    forged = rng.random(n) < 0.5
    which = rng.integers(0, len(known), n)
    payload = rng.integers(0, 256, (n, 64), dtype=np.uint8)
    for i in range(n):
        fid, length = known[which[i]] if forged[i] else (int(ids[i]), FD_LENGTHS[lens[i]])
        out.append(can.Message(arbitration_id=fid, data=payload[i, :length].tobytes(), is_fd=True,
                               is_extended_id=False))
    return out


def bench_e2e(scenario: str | Path, *, random: int = 1_000_000, stale: int = 10_000, seed: int = 0,
              bus: str = "local:e2e") -> dict:
    """Run ``scenario`` clean and under injection; see the module docstring."""
    import can

    from ers7.contract.bus import open_bus
    from lab.sim.run import run_scenario

    t0 = time.perf_counter()
    # the clean run's own traffic, buffer by buffer: lockstep is deterministic, so the injected
    # run sends the same frames, and a frame from buffer k is stale from buffer k + 2 on
    sent: list[list] = []
    with open_bus(bus + "-clean") as spy:
        def keep(node, world, controller):
            sent.append([m for m in iter(lambda: spy.recv(0.0), None)])

        clean = run_scenario(scenario, bus_url=bus + "-clean", seed=seed, observer=keep)
    buffers = max(1, len(sent) - 1)  # the last buffer's injection is never heard
    rng = np.random.default_rng([seed, 13])
    rand = random_frames(rng, random)
    per_buffer_random = -(-random // buffers)
    per_buffer_stale = -(-stale // max(1, buffers - 1))
    state = {"random": 0, "stale": 0, "buffer": 0, "history": []}
    url = bus + "-inject"
    with open_bus(url) as evil:
        def inject(node, world, controller):
            b = state["buffer"]
            state["buffer"] += 1
            history = state["history"]
            if b >= 1:
                history.extend(sent[b - 1])  # sent a buffer before this one: stale now
            k = min(per_buffer_random, random - state["random"])
            for m in rand[state["random"]:state["random"] + k]:
                evil.send(m)
            state["random"] += k
            k = min(per_buffer_stale, stale - state["stale"]) if history else 0
            for j in rng.integers(0, len(history), k) if k else ():
                old = history[j]
                evil.send(can.Message(arbitration_id=old.arbitration_id, data=bytes(old.data), is_fd=True,
                                      is_extended_id=False))
            state["stale"] += k

        injected = run_scenario(scenario, bus_url=url, seed=seed, observer=inject)
    same = _strip(clean) == _strip(injected)
    body = injected["body"]["rejected_by_reason"]
    robot = injected["rejected_by_reason"]
    total_robot = injected["rejected_frames"] - injected["body"]["rejected_frames"]
    return {
        "scenario": str(scenario), "seed": seed, "bus": bus, "machine": machine(),
        "random_injected": state["random"], "stale_injected": state["stale"],
        "runtime_rejected": total_robot, "body_rejected": injected["body"]["rejected_frames"],
        "runtime_accepted_injected": state["random"] + state["stale"] - total_robot,
        "body_accepted_injected": state["random"] + state["stale"] - injected["body"]["rejected_frames"],
        "runtime_rejected_by_reason": robot, "body_rejected_by_reason": body,
        "runtime_rejected_fraction": {k: round(v / (state["random"] + state["stale"]), 6) for k, v in robot.items()},
        "clean_rejected_frames": clean["rejected_frames"],
        "report_identical_apart_from_rejections": same,
        "finished": injected["finished"], "ticks": injected["ticks"],
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
