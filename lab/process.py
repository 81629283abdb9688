"""One simulated robot per core: process-level settings for a process that runs robots.

OpenCV parallelises its own calls (the camera's floor warp, the labelling) over a thread pool
as wide as the machine.  A robot's frames are small (208x160), so waking a second thread costs
more than it saves (0.89 -> 0.77 ms a frame of render + vision in the acquisition trial,
measured 2026-12-15), and in a pool of robots that thread competes with the other robots for
their cores.  Every process that runs robots -- the ``ers7`` command and the learner's worker
processes (through :mod:`lab.experiments.tasks`) -- therefore keeps OpenCV to one thread.  Frames are
bit-identical either way.
"""

from __future__ import annotations


def one_core_per_robot() -> None:
    """Keep OpenCV to this thread (idempotent; a no-op without OpenCV)."""
    try:
        import cv2
    except ImportError:  # pragma: no cover -- OpenCV is a dependency; vision loads it lazily
        return
    if cv2.getNumThreads() != 1:
        cv2.setNumThreads(1)
