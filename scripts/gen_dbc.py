"""Generate ``ers7/contract/ers7.dbc``, the bus contract, with cantools.

The DBC file is the contract and is committed; this script is how it was written, so that the
fifteen near-identical joint signals are not typed by hand.  ``tests/ers7/test_contract.py`` checks
the committed file equals this script's output.

    python scripts/gen_dbc.py            # rewrite the DBC
    python scripts/gen_dbc.py --check    # exit 1 if the committed file differs
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cantools
from cantools.database.can import Message, Node, Signal
from cantools.database.conversion import BaseConversion

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from ers7 import spec  # noqa: E402

DBC_PATH = ROOT / "ers7" / "contract" / "ers7.dbc"

BODY, RUNTIME, CAMERA = "ERS7_BODY", "ERS7_RUNTIME", "ERS7_CAMERA"


def sig(name, start, length, *, signed=False, scale=1, offset=0, lo=None, hi=None, unit=None,
        receivers=(), comment=None, choices=None):
    # Float signals are not used: every signal is a byte-aligned little-endian integer, which is
    # what the precompiled codec relies on (value tables only name some of those integers).
    return Signal(
        name=name,
        start=start,
        length=length,
        byte_order="little_endian",
        is_signed=signed,
        conversion=BaseConversion.factory(scale=scale, offset=offset, choices=choices, is_float=False),
        minimum=lo,
        maximum=hi,
        unit=unit,
        receivers=list(receivers),
        comment=comment,
    )


def msg(frame_id, name, length, sender, signals, comment, cycle_time_ms):
    """A message with the end-to-end protection every frame carries in its last four bytes:
    ``e2e_counter`` (16 bits, +1 per frame of this ID, wrapping) and ``e2e_crc``
    (CRC-16/CCITT-FALSE over the frame ID and every byte before it; ``ers7.contract.e2e``)."""
    receivers = sorted({r for s in signals for r in s.receivers})
    signals = [*signals,
               sig("e2e_counter", (length - 4) * 8, 16, lo=0, hi=65535, receivers=receivers,
                   comment="end-to-end counter: +1 per frame of this message, wraps 65535 -> 0"),
               sig("e2e_crc", (length - 2) * 8, 16, lo=0, hi=65535, receivers=receivers,
                   comment="end-to-end CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over the frame ID "
                           "(2 bytes, little-endian) and the payload before this signal")]
    return Message(
        frame_id=frame_id,
        name=name,
        length=length,
        signals=signals,
        senders=[sender],
        comment=comment,
        is_fd=True,
        strict=True,
        cycle_time=cycle_time_ms,
    )


#: Heartbeat ``state`` value table (``ers7.contract.NODE_*``).
NODE_STATES = {0: "starting", 1: "running", 2: "link_lost", 3: "fault", 4: "done"}


VFRAME_CHOICES = ["StandardCAN", "ExtendedCAN", "reserved", "J1939PG", *["reserved"] * 10,
                  "StandardCAN_FD", "ExtendedCAN_FD"]
# cantools scales through floats: above 2^53 a 64-bit value loses its last bits, so the contract
# caps times at 2^53 - 1 us (285 years) and stays exact in every decoder.
MAX_TIME_US = 2**53 - 1
ANGLE_SCALE = 0.0001  # rad per bit (0.1 mrad); int16 covers +-3.2767 rad
# Valid range +-135 deg: wider than every joint's limits (the servo clamps and flags those), so an
# angle outside it is a corrupt frame, not a command to clamp.
ANGLE_LIMIT = 2.3562
# GenMsgCycleTime (ms, an integer): a frame's nominal period.  JointState, Sensors and
# JointCommand describe one 8 ms frame each and go out in bursts of four per 32 ms buffer, so
# their cycle time is the frame's, 8 ms (four per 32 ms on average); FrameReady is 30 Hz (33 ms).
FRAME_MS = round(spec.TICK_S * 1e3)
BUFFER_MS = round(spec.BUFFER_S * 1e3)
CAMERA_MS = 33
HEARTBEAT_MS = 1024


def joint_signals(prefix_byte, receivers, what):
    out = []
    for i, name in enumerate(spec.JOINT_NAMES):
        out.append(sig(f"{name}_rad", (prefix_byte + 2 * i) * 8, 16, signed=True, scale=ANGLE_SCALE,
                       lo=-ANGLE_LIMIT, hi=ANGLE_LIMIT, unit="rad", receivers=receivers,
                       comment=f"{what} of {name}, 0.1 mrad per bit"))
    return out


def build():
    msgs = [
        msg(0x010, "Sync", 20, BODY, [
            sig("tick", 0, 32, lo=0, hi=4294967295, receivers=[RUNTIME, CAMERA],
                comment="first 8 ms motion frame of the command buffer starting now (a multiple of 4)"),
            sig("sim_time_us", 32, 64, lo=0, hi=MAX_TIME_US, unit="us", receivers=[RUNTIME],
                comment="simulated time at the start of this buffer (< 2^53 us, 285 years)"),
            sig("fill_tick", 96, 32, lo=0, hi=4294967295, receivers=[RUNTIME],
                comment="first frame of the buffer the runtime is to fill now (double-buffered: tick + 4)"),
        ], f"Start of a {spec.FRAMES_PER_BUFFER}-frame ({spec.BUFFER_S * 1e3:g} ms) command buffer; "
           "the body node is the clock master.", BUFFER_MS),
        msg(0x020, "JointCommand", 48, RUNTIME, [
            sig("tick", 0, 32, lo=0, hi=4294967295, receivers=[BODY],
                comment="the 8 ms frame this setpoint is for; a buffer is four consecutive frames"),
            *joint_signals(4, [BODY], "commanded angle"),
        ], "Joint setpoints of one 8 ms frame for the 12 leg and 3 head joints, radians, 0.1 mrad per bit; "
           "sent four at a time, one command buffer (cycle time: one per 8 ms frame, in bursts of four "
           "every 32 ms).", FRAME_MS),
        msg(0x028, "BufferDone", 8, RUNTIME, [
            sig("tick", 0, 32, lo=0, hi=4294967295, receivers=[BODY],
                comment="the Sync tick whose buffer the runtime has finished filling"),
        ], "The runtime finished a command buffer; in lockstep the body waits for it.", BUFFER_MS),
        msg(0x030, "JointState", 48, BODY, [
            sig("tick", 0, 32, lo=0, hi=4294967295, receivers=[RUNTIME],
                comment="the 8 ms frame this sample was taken at; sent batched with each Sync"),
            *joint_signals(4, [RUNTIME], "measured angle"),
            sig("fault_bits", 34 * 8, 16, lo=0, hi=32767, receivers=[RUNTIME],
                comment="bit i set: joint i received a command outside its limits (clamped)"),
            sig("saturated_bits", 36 * 8, 16, lo=0, hi=32767, receivers=[RUNTIME],
                comment="bit i set: joint i is moving at its maximum speed or is blocked"),
        ], "Measured joint angles (radians, 0.1 mrad per bit) and servo status bits of one 8 ms frame "
           "(cycle time: one per frame, sent in bursts of four after each Sync).", FRAME_MS),
        msg(0x040, "Sensors", 32, BODY, [
            sig("tick", 0, 32, lo=0, hi=4294967295, receivers=[RUNTIME],
                comment="the 8 ms frame this sample was taken at; sent batched with each Sync"),
            sig("chest_ir_mm", 32, 16, lo=0, hi=2000, unit="mm", receivers=[RUNTIME],
                comment="chest IR distance, valid range 100-900 mm; see range_flags"),
            sig("head_near_ir_mm", 48, 16, lo=0, hi=2000, unit="mm", receivers=[RUNTIME],
                comment="head near IR distance, valid range 50-500 mm"),
            sig("head_far_ir_mm", 64, 16, lo=0, hi=2000, unit="mm", receivers=[RUNTIME],
                comment="head far IR distance, valid range 200-1500 mm"),
            sig("accel_x_m_s2", 80, 16, signed=True, scale=0.001, lo=-19.62, hi=19.62, unit="m/s^2",
                receivers=[RUNTIME], comment="accelerometer, body x (forward), +-2 g"),
            sig("accel_y_m_s2", 96, 16, signed=True, scale=0.001, lo=-19.62, hi=19.62, unit="m/s^2",
                receivers=[RUNTIME], comment="accelerometer, body y (left)"),
            sig("accel_z_m_s2", 112, 16, signed=True, scale=0.001, lo=-19.62, hi=19.62, unit="m/s^2",
                receivers=[RUNTIME], comment="accelerometer, body z (up); reads +g standing"),
            sig("switch_bits", 128, 8, lo=0, hi=63, receivers=[RUNTIME],
                comment="bit 0-3 paw lf, rf, lh, rh pressed; bit 4 chin; bit 5 back"),
            sig("range_flags", 136, 8, lo=0, hi=7, receivers=[RUNTIME],
                comment="bit set: that IR saw nothing in range (0 chest, 1 head near, 2 head far)"),
            sig("battery_pct", 144, 8, scale=0.5, lo=0, hi=100, unit="%", receivers=[RUNTIME],
                comment="battery charge, 0.5 % per bit"),
            sig("battery_mv", 152, 16, lo=0, hi=9000, unit="mV", receivers=[RUNTIME]),
        ], "Body sensors sampled at this 8 ms frame (cycle time: one per frame, sent in bursts of four "
           "after each Sync).", FRAME_MS),
        msg(0x060, "FrameReady", 20, CAMERA, [
            sig("seq", 0, 32, lo=0, hi=4294967295, receivers=[RUNTIME],
                comment="camera frame sequence number"),
            sig("slot", 32, 8, lo=0, hi=63, receivers=[RUNTIME],
                comment="shared-memory ring slot holding the frame"),
            sig("capture_time_us", 40, 64, lo=0, hi=MAX_TIME_US, unit="us", receivers=[RUNTIME],
                comment="simulated time the exposure started"),
        ], "A 208x160 YUV camera frame is ready in a shared-memory slot (30 Hz of sim time, 4 or 5 "
           "frames apart).", CAMERA_MS),
    ]
    for node_id, (node, receivers) in enumerate(
            [(BODY, [RUNTIME]), (RUNTIME, [BODY]), (CAMERA, [RUNTIME])], start=1):
        short = node.split("_", 1)[1].title()
        msgs.append(msg(0x700 + node_id, f"Heartbeat{short}", 20, node, [
            sig("counter", 0, 32, lo=0, hi=4294967295, receivers=receivers,
                comment="heartbeats sent since start"),
            sig("state", 32, 8, lo=0, hi=4, receivers=receivers, choices=NODE_STATES,
                comment="0 starting, 1 running, 2 link lost, 3 fault, 4 done (job finished)"),
            sig("rx_frames", 40, 32, lo=0, hi=4294967295, receivers=receivers,
                comment="frames received since start"),
            sig("rx_rejected", 72, 16, lo=0, hi=65535, receivers=receivers,
                comment="received frames rejected by validation (saturates)"),
            sig("late_commands", 88, 16, lo=0, hi=65535, receivers=receivers,
                comment="body: frames whose command came late or never; runtime: incomplete buffers; camera: ring frames dropped"),
            sig("tx_errors", 104, 16, lo=0, hi=65535, receivers=receivers,
                comment="frames that failed to send"),
        ], f"Status of the {short.lower()} node, sent every 128 frames (32 buffers, 1.024 s).", HEARTBEAT_MS))
    nodes = [Node(BODY, comment="fieldsim VirtualERS7: servos, sensors, clock master"),
             Node(RUNTIME, comment="onboard software: motion, perception, behaviour"),
             Node(CAMERA, comment="fieldsim head camera: announces shared-memory frames")]
    draft = cantools.database.can.Database(messages=msgs, nodes=nodes, version="ers7-3").as_dbc_string()
    # cantools marks frames FD through the BusType and VFrameFormat attributes; declaring them in
    # the text and loading it back lets cantools write the canonical form itself.
    fd_attrs = "\n".join([
        'BA_DEF_  "BusType" STRING ;',
        'BA_DEF_ BO_  "VFrameFormat" ENUM  ' + ",".join(f'"{c}"' for c in VFRAME_CHOICES) + ";",
        'BA_DEF_DEF_  "BusType" "CAN FD";',
        'BA_DEF_DEF_  "VFrameFormat" "StandardCAN";',
        'BA_ "BusType" "CAN FD";',
        *(f'BA_ "VFrameFormat" BO_ {m.frame_id} {VFRAME_CHOICES.index("StandardCAN_FD")};' for m in msgs),
    ])
    return cantools.database.load_string(draft + "\n" + fd_attrs + "\n", database_format="dbc", strict=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    text = build().as_dbc_string().replace("\r\n", "\n")  # cantools writes CRLF; keep git diffs plain
    if args.check:
        same = DBC_PATH.exists() and DBC_PATH.read_text() == text
        print("ers7.dbc is up to date" if same else "ers7.dbc differs from scripts/gen_dbc.py")
        return 0 if same else 1
    DBC_PATH.write_text(text)
    print(f"wrote {DBC_PATH}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
