"""Where a 32 ms command buffer's wall time goes in the acquisition trial, part by part.

``ers7 bench trial`` gives the whole and py-spy gives shares of functions; this gives
milliseconds a buffer for the parts a 30x budget is argued in (``benchmarks/RESULTS.md``,
seventh session). Each part's method is wrapped by a ``perf_counter`` timer for the run (and
restored after), the trial runs lockstep in this process, and the fastest of ``repeat`` runs
is kept. Parts nest as their names say: the render is inside the camera node, vision inside
perception. A wrapper adds ~1 us a call, so the figures sit a little above an unwrapped run's.
``scripts/trial_budget.py`` prints it.
"""

from __future__ import annotations

import collections
import time

from ers7.spec import BUFFER_S
from fieldsim.camera import CameraRenderer
from fieldsim.camera_node import CameraNode
from fieldsim.field_world import FieldWorld
from lab.bench.trial import acquisition_scenario
from lab.process import one_core_per_robot
from lab.sim.run import run_scenario
from runtime.percept_source import WorldModelPercepts
from runtime.perception import Perception
from vision.recognise import Recogniser

#: (class, method, part, the outer part it is inside or None)
PARTS = ((CameraNode, "on_tick", "camera node", None),
         (CameraRenderer, "render", "render", "camera node"),
         (Perception, "update", "perception", None),
         (Recogniser, "process", "vision", "perception"),
         (FieldWorld, "step", "field steps", None),
         (WorldModelPercepts, "_localise", "localiser", None))

#: what each part holds, for a printed table
HOLDS = {"camera node": "the render, the camera's pose, the frame ring's write",
         "render": "object ids, palette, vignette, blur, noise",
         "perception": "vision, the camera pose, the ball filter, the ring's read",
         "vision": "classify, segment, recognisers",
         "field steps": "four a buffer: body model, servos, pymunk, ball contact",
         "localiser": "the particle filter's predict and sightings",
         "everything else": "bus, link, codec, validators, sensors, odometry, gait, behaviour"}


def _timed(spent: collections.Counter, part: str, f):
    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            spent[part] += time.perf_counter() - t0
    return timed


def trial_budget(trials: int = 4, repeat: int = 3, seed: int = 0) -> dict:
    """ms a buffer of each part of ``trials`` acquisition trials, the fastest of ``repeat`` runs
    after one warm-up run. Raises ``ValueError`` for a count below 1."""
    for name, v in (("trials", trials), ("repeat", repeat)):
        if not (isinstance(v, int) and v >= 1):
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    one_core_per_robot()
    spent: collections.Counter = collections.Counter()
    originals = [(cls, name, cls.__dict__[name]) for cls, name, _, _ in PARTS]
    try:
        for cls, name, part, _ in PARTS:
            setattr(cls, name, _timed(spent, part, getattr(cls, name)))
        with acquisition_scenario(trials) as sc:
            run_scenario(sc, bus_url="local:budget-warm", seed=seed)  # kernels and caches warm
            best = None
            for i in range(repeat):
                spent.clear()
                t0 = time.perf_counter()
                report = run_scenario(sc, bus_url=f"local:budget-{i}", seed=seed)
                wall_s = time.perf_counter() - t0
                if best is None or wall_s < best[0]:
                    best = (wall_s, dict(spent), report)
    finally:
        for cls, name, f in originals:
            setattr(cls, name, f)
    wall_s, parts, report = best
    buffers = report["robot_time_s"] / BUFFER_S
    ms = {part: 1e3 * parts.get(part, 0.0) / buffers for _, _, part, _ in PARTS}
    ms["everything else"] = 1e3 * wall_s / buffers - sum(ms[p] for _, _, p, outer in PARTS if outer is None)
    return {"trials": trials, "robot_time_s": report["robot_time_s"], "buffers": round(buffers),
            "camera_frames": report["camera"]["frames"], "wall_time_s": wall_s,
            "realtime_factor": report["robot_time_s"] / wall_s, "ms_per_buffer": 1e3 * wall_s / buffers,
            "parts_ms_per_buffer": ms, "inside": {p: outer for _, _, p, outer in PARTS if outer}}


def format_budget(b: dict) -> str:
    lines = [f"{b['trials']} trials: {b['robot_time_s']:.1f} s of robot time, {b['buffers']} buffers, "
             f"{b['camera_frames']} frames; fastest run {b['wall_time_s']:.2f} s, "
             f"{b['realtime_factor']:.2f}x real time, {b['ms_per_buffer']:.3f} ms a buffer"]
    for part, v in b["parts_ms_per_buffer"].items():
        label = ("  of which " if part in b["inside"] else "") + f"{part} ({HOLDS[part]})"
        lines.append(f"  {label:92s} {v:6.3f} ms  {100 * v / b['ms_per_buffer']:5.1f} %")
    return "\n".join(lines)
