"""The run's random streams: one seeded generator per part, so adding noise to one part leaves
every other part's draws the same (the world's noise is the same with and without bus faults).

The world (body, field, drivers) draws from ``default_rng(seed)`` itself; every other part from
``default_rng([seed, stream])`` with its stream id here.  The ids are part of every recorded
result: renumbering one changes the runs that use it.

>>> int(stream_rng(3, Stream.CAMERA).integers(1000)) == int(np.random.default_rng([3, 2]).integers(1000))
True
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Stream(IntEnum):
    """Stream ids of :func:`stream_rng` (0 is the world's own ``default_rng(seed)``)."""

    BUS_FAULTS = 1      # fieldsim.faults.FaultyBus: lost, corrupted and late frames
    CAMERA = 2          # fieldsim.camera_node.CameraNode: the image's noise and shake
    VIDEO_CAMERA = 3    # lab.media.video.OwnCamera: the video's camera panel when the robot has none
    BEHAVIOUR = 4       # behaviors: the acquisition controller's own choices
    CAMERA_FAULTS = 5   # fieldsim.faults.FaultyCamera: lost and corrupted frames
    LOCALISER = 6       # runtime.localisation.Localiser: the particle filter
    E2E_INJECT = 13     # lab.bench.e2e: the frames injected into a running stack
    E2E_TWO_PROCESSES = 17  # lab.bench.e2e_two_processes: the same across two processes
    LIGHTING = 21       # fieldsim.camera_response.LightingField: the run's lighting across the field


def world_rng(seed: int) -> np.random.Generator:
    """The world's generator (stream 0: ``default_rng(seed)``)."""
    return np.random.default_rng(seed)


def stream_rng(seed: int, stream: Stream) -> np.random.Generator:
    """The generator of ``stream`` in a run seeded ``seed``."""
    return np.random.default_rng([int(seed), int(stream)])
