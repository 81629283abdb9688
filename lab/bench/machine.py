"""The machine a benchmark ran on, recorded beside every figure.

The machines this project runs on are shared virtual machines whose speed differs from one day to
the next by 2x or more with the same CPU model name, so the model name alone cannot say whether
two figures are comparable.  :func:`machine` also records the load average and the time of a
plain Python loop (:func:`python_loop_ns`): a figure from a host whose loop is 2x slower is not
comparable with one from a fast host, whatever the code did (benchmarks/RESULTS.md, "Hosts").
"""

from __future__ import annotations

import os
import platform
import time

#: Iterations of the reference loop: ~0.1 s on the project's hosts (45-120 ns an iteration).
_LOOP_ITERATIONS = 1_000_000


def python_loop_ns(iterations: int = _LOOP_ITERATIONS, repeats: int = 3) -> float:
    """Nanoseconds per iteration of ``for i in range(n): s += i``, the best of ``repeats``.

    The host's speed for plain interpreted Python -- what most of a simulated tick is.  A wall-clock
    reading about the host, never fed to a simulation.
    """
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        s = 0
        for i in range(iterations):
            s += i
        best = min(best, time.perf_counter() - t0)
    return round(best / iterations * 1e9, 1)


def _cpuinfo() -> dict[str, str]:
    """The first processor's ``key: value`` lines of /proc/cpuinfo ({} where there is none)."""
    fields: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if not line.strip():
                    break  # the first processor's block ends at its blank line
                key, _, value = line.partition(":")
                fields[key.strip()] = value.strip()
    except OSError:
        pass
    return fields


def machine() -> dict:
    """CPU model, cores, Python, architecture, the 1-minute load average when it was called and
    :func:`python_loop_ns` (~0.3 s to measure).

    ``cpu_generation`` is the CPU's family/model/stepping: hosts named only "AMD EPYC" have been
    two generations apart (family 26 is Zen 5), and a figure moves with the generation.
    """
    info = _cpuinfo()
    cpu = info.get("model name") or platform.processor() or ""
    generation = "/".join(info[k] for k in ("cpu family", "model", "stepping") if k in info) or None
    try:
        load = round(os.getloadavg()[0], 2)
    except OSError:  # not every platform has one
        load = None
    return {"cpu": cpu, "cpu_generation": generation, "cores": os.cpu_count(), "python": platform.python_version(),
            "machine": platform.machine(), "load_average_1min": load,
            "python_loop_ns": python_loop_ns()}


def compiled_kernels() -> dict:
    """The compiled kernels' first calls in this process, each ``{"first_call_s", "cached"}``
    (``{"compiled": False}`` under ``ERS7_COMPILED=0``)
    (compiling takes ~15 s once a machine; loading the cache ~0.5 s a process).  Called before a
    timed run, it keeps the compile out of the timing."""
    from ers7 import compiled  # noqa: PLC0415 -- only benchmarks that step a body need it

    if not compiled.ENABLED:
        return {"compiled": False}  # ERS7_COMPILED=0: the interpreted models
    from ers7.contract import codec_kernel  # noqa: PLC0415
    from fieldsim import body_kernel, camera_pose_kernel, raster_kernel, servo_kernel  # noqa: PLC0415
    from runtime import ball_filter_kernel, odometry_kernel, particles_kernel  # noqa: PLC0415
    from runtime.motion import gait_kernel  # noqa: PLC0415
    from vision import colour_kernel, pose_kernel, segment_kernel  # noqa: PLC0415

    return {"body_step": body_kernel.warm(), "servos": servo_kernel.warm(), "raster": raster_kernel.warm(),
            "camera_pose": camera_pose_kernel.warm(), "odometry": odometry_kernel.warm(),
            "vision_pose": pose_kernel.warm(), "vision_segment": segment_kernel.warm(),
            "vision_colour": colour_kernel.warm(), "codec": codec_kernel.warm(),
            "particles": particles_kernel.warm(), "ball_filter": ball_filter_kernel.warm(),
            "gait": gait_kernel.warm()}
