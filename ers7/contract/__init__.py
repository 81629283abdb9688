"""The bus contract both sides of the robot share: the DBC file, its codec and the bus URLs.

``ers7.dbc`` (CAN FD frames) is the contract; ``candump vcan0 | cantools decode ers7.dbc``
reads live traffic.  Frame IDs are ordered so the time-critical frames win arbitration:
Sync 0x010 < JointCommand 0x020 < BufferDone 0x028 < JointState 0x030 < Sensors 0x040 <
FrameReady 0x060 < heartbeats 0x701-0x703.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

DBC_PATH = Path(__file__).with_name("ers7.dbc")

# Frame IDs, duplicated from the DBC as constants for the hot path; tests check they agree.
SYNC_ID = 0x010
JOINT_COMMAND_ID = 0x020
BUFFER_DONE_ID = 0x028
JOINT_STATE_ID = 0x030
SENSORS_ID = 0x040
FRAME_READY_ID = 0x060
HEARTBEAT_BODY_ID = 0x701
HEARTBEAT_RUNTIME_ID = 0x702
HEARTBEAT_CAMERA_ID = 0x703

BODY_NODE = "ERS7_BODY"
RUNTIME_NODE = "ERS7_RUNTIME"
CAMERA_NODE = "ERS7_CAMERA"

#: Heartbeat ``state`` values.
NODE_STARTING, NODE_RUNNING, NODE_LINK_LOST, NODE_FAULT, NODE_DONE = 0, 1, 2, 3, 4
#: Heartbeats go out every this many 8 ms frames: 32 command buffers (1.024 s of robot time).
HEARTBEAT_PERIOD_TICKS = 128


@lru_cache(maxsize=1)
def load_database():
    """The contract as a cantools database (strict: overlapping signals are an error)."""
    import cantools

    return cantools.database.load_file(str(DBC_PATH), database_format="dbc", strict=True)


@lru_cache(maxsize=1)
def default_codec():
    """The precompiled codec for :func:`load_database` (immutable, so shared)."""
    from ers7.contract.codec import FrameCodec

    return FrameCodec(load_database())
