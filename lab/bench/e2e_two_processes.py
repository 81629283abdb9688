"""Random and stale frames injected into a two-process run (`ers7 sim` + `ers7 robot` over
``udp_multicast:``), counted and not obeyed: the two-process half of issue 13 item 2.

The scenario runs twice as two processes in lockstep: clean, then with this process injecting.
A third connection listens; for every ``Sync`` the body sends, it sends ``per_buffer_random``
random frames (:func:`lab.bench.e2e.random_frames`: half with a random ID and FD length, half
forged on a contract ID with its length) and ``per_buffer_stale`` replays of genuine frames it
heard at least two buffers earlier.  Injecting per buffer keeps the flood to what the two nodes
can read between buffers: a faster flood would fill the receivers' socket buffers and the kernel
would drop genuine frames too -- a denial of service, which no CRC prevents.  For the same reason
the injector never sends a backlog: when it was descheduled and finds several ``Sync`` frames
queued, it injects once, for the latest (``syncs_heard`` counts them all, ``buffers_injected_into``
those it answered), and its random frames are all built before the run starts.  The result is each
node's rejections by reason and whether both reports equal the clean run's apart from the
rejection counts and the wall clock.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from lab.bench.e2e import PROTOCOL_KEYS, random_frames
from lab.bench.machine import machine

_ROOT = Path(__file__).resolve().parents[2]
_ERS7 = [sys.executable, "-m", "lab.cli"]
#: fields of a two-process report that measure the wall clock or the protocol's rejections
_VARYING = set(PROTOCOL_KEYS) | {"wall_time_s", "command_latency_ms_mean", "command_latency_ms_p99",
                                 "command_jitter_ms_sd", "overruns"}


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k not in _VARYING}
    return x


def _pair(bus: str, scenario: str, seed: int):
    # the runtime's link watchdog (wall clock, 0.5 s by default) at the sim's lockstep timeout: a
    # host that stalls one process for half a second would count a link loss, and the run would
    # differ from the clean one for a reason that is not the injection (three processes share the
    # machine's two cores here); the watchdog has its own tests
    robot = subprocess.Popen(_ERS7 + ["robot", "--bus", bus, "--scenario", scenario, "--json", "--max-wall-s", "900",
                                      "--link-timeout-s", "30"],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=_ROOT)
    sim = subprocess.Popen(_ERS7 + ["sim", "--bus", bus, "--scenario", scenario, "--json", "--seed", str(seed),
                                    "--wait-s", "120", "--lockstep-timeout-s", "30"],
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=_ROOT)
    return sim, robot


def _reports(sim, robot) -> tuple[dict, dict]:
    sim_out, _ = sim.communicate(timeout=1800)
    robot_out, _ = robot.communicate(timeout=300)
    return (json.loads(sim_out.strip().splitlines()[-1]), json.loads(robot_out.strip().splitlines()[-1]))


def bench_e2e_two_processes(scenario: str = "scenarios/walk.toml", *, per_buffer_random: int = 600,
                            per_buffer_stale: int = 6, seed: int = 0, group_base: str = "239.76.0") -> dict:
    """Run ``scenario`` as two processes over UDP multicast, clean and under injection."""
    import can

    from ers7.contract import SYNC_ID
    from ers7.contract.bus import open_bus

    t0 = time.perf_counter()
    pid = os.getpid() % 120
    clean_bus, dirty_bus = f"udp_multicast:{group_base}.{2 * pid + 1}", f"udp_multicast:{group_base}.{2 * pid + 2}"
    clean = _reports(*_pair(clean_bus, scenario, seed))
    rng = np.random.default_rng([seed, 17])
    counts = {"random": 0, "stale": 0, "buffers": 0, "syncs_heard": 0}
    # every random frame is built before the run starts: building one takes ~130 us (python-can's
    # Message checks), and an injector that pauses to build a batch falls buffers behind, then
    # floods the nodes with the backlog in one burst and overflows their receive queues
    batch = random_frames(rng, per_buffer_random * (int(clean[0]["buffers"]) + 64))
    k = 0
    with open_bus(dirty_bus) as evil:
        sim, robot = _pair(dirty_bus, scenario, seed)
        heard: list[list] = [[]]  # genuine frames, buffer by buffer
        while sim.poll() is None:
            m = evil.recv(0.2)
            syncs = 0
            while m is not None:  # read all that is queued: an injector that fell behind injects once
                heard[-1].append(m)
                if m.arbitration_id == SYNC_ID:
                    heard.append([])
                    syncs += 1
                    if len(heard) > 8:
                        heard.pop(0)
                m = evil.recv(0.0)
            if not syncs:
                continue
            counts["syncs_heard"] += syncs
            counts["buffers"] += 1
            for _ in range(per_buffer_random):
                if k == len(batch):
                    batch, k = random_frames(rng, per_buffer_random * 64), 0
                evil.send(batch[k])
                k += 1
            counts["random"] += per_buffer_random
            old = [f for frames in heard[:-3] for f in frames[-20:]] if len(heard) > 3 else []
            for j in (rng.integers(0, len(old), per_buffer_stale) if old else ()):
                f = old[j]
                evil.send(can.Message(arbitration_id=f.arbitration_id, data=bytes(f.data), is_fd=True,
                                      is_extended_id=False))
                counts["stale"] += 1
        dirty = _reports(sim, robot)
    (cb, cr), (db, dr) = clean, dirty
    injected = counts["random"] + counts["stale"]
    return {
        "scenario": scenario, "seed": seed, "bus": "udp_multicast (two processes)", "machine": machine(),
        "robot_time_s": cb["robot_time_s"], "clean_wall_time_s": cb["wall_time_s"],
        "injected_wall_time_s": db["wall_time_s"],
        "syncs_heard": counts["syncs_heard"], "buffers_injected_into": counts["buffers"], "random_injected": counts["random"],
        "stale_injected": counts["stale"],
        "runtime_rejected_by_reason": dr["rejected_by_reason"], "body_rejected_by_reason": db["rejected_by_reason"],
        "runtime_rejected": dr["rejected_frames"], "body_rejected": db["rejected_frames"],
        "runtime_rejected_fraction": round(dr["rejected_frames"] / injected, 6) if injected else None,
        "body_rejected_fraction": round(db["rejected_frames"] / injected, 6) if injected else None,
        "clean_rejected": {"runtime": cr["rejected_frames"], "body": cb["rejected_frames"]},
        "reports_identical_apart_from_rejections": _strip(cb) == _strip(db) and _strip(cr) == _strip(dr),
        "differences": sorted({k for k in set(_strip(cb)) | set(_strip(db)) if _strip(cb).get(k) != _strip(db).get(k)}
                              | {"robot." + k for k in set(_strip(cr)) | set(_strip(dr))
                                 if _strip(cr).get(k) != _strip(dr).get(k)}),
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="scenarios/walk.toml")
    ap.add_argument("--random-per-buffer", type=int, default=600)
    ap.add_argument("--stale-per-buffer", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    r = bench_e2e_two_processes(a.scenario, per_buffer_random=a.random_per_buffer,
                                per_buffer_stale=a.stale_per_buffer, seed=a.seed)
    print(json.dumps(r, indent=2))
    raise SystemExit(0 if r["reports_identical_apart_from_rejections"] else 1)
