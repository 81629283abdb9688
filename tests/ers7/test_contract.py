"""The DBC file is the contract: generated, FD, ordered by priority, and agreeing with the code."""

from __future__ import annotations

import subprocess
import sys

import cantools

from ers7 import contract, spec
from ers7.contract import DBC_PATH

from tests.conftest import ROOT

DB = cantools.database.load_file(str(DBC_PATH))


def test_committed_dbc_is_what_the_generator_writes():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "gen_dbc.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_frame_is_can_fd_with_a_standard_id_and_a_valid_fd_length():
    for m in DB.messages:
        assert m.is_fd, m.name
        assert not m.is_extended_frame, m.name
        assert m.length in (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64), m.name


def test_time_critical_frames_win_arbitration():
    order = ["Sync", "JointCommand", "BufferDone", "JointState", "Sensors", "FrameReady",
             "HeartbeatBody", "HeartbeatRuntime", "HeartbeatCamera"]
    ids = [DB.get_message_by_name(n).frame_id for n in order]
    assert ids == sorted(ids)


def test_id_constants_agree_with_the_dbc():
    for const, name in [("SYNC_ID", "Sync"), ("JOINT_COMMAND_ID", "JointCommand"), ("BUFFER_DONE_ID", "BufferDone"),
                        ("JOINT_STATE_ID", "JointState"), ("SENSORS_ID", "Sensors"),
                        ("FRAME_READY_ID", "FrameReady"), ("HEARTBEAT_BODY_ID", "HeartbeatBody"),
                        ("HEARTBEAT_RUNTIME_ID", "HeartbeatRuntime"), ("HEARTBEAT_CAMERA_ID", "HeartbeatCamera")]:
        assert getattr(contract, const) == DB.get_message_by_name(name).frame_id, name


def test_joint_frames_carry_all_fifteen_joints_in_spec_order_at_0p1_mrad():
    for name in ("JointCommand", "JointState"):
        m = DB.get_message_by_name(name)
        joint_sigs = sorted((s for s in m.signals if s.name.endswith("_rad")), key=lambda s: s.start)
        assert [s.name[:-4] for s in joint_sigs] == list(spec.JOINT_NAMES)
        for s in joint_sigs:
            assert s.scale == 0.0001 and s.unit == "rad" and s.is_signed
            # the valid range covers every joint's limits, so limits are the servo's business
            j = spec.JOINTS[spec.joint_index(s.name[:-4])]
            assert s.minimum < j.min_rad and j.max_rad < s.maximum


def test_sensors_frame_has_the_issue_s_sensors_with_units():
    m = DB.get_message_by_name("Sensors")
    units = {s.name: s.unit for s in m.signals}
    for name in ("chest_ir_mm", "head_near_ir_mm", "head_far_ir_mm"):
        assert units[name] == "mm"
    for axis in "xyz":
        assert units[f"accel_{axis}_m_s2"] == "m/s^2"
    assert {"switch_bits", "battery_pct", "battery_mv", "range_flags", "tick"} <= set(units)


def test_senders_are_the_three_nodes():
    senders = {m.name: m.senders for m in DB.messages}
    assert senders["Sync"] == ["ERS7_BODY"] and senders["JointCommand"] == ["ERS7_RUNTIME"]
    assert senders["FrameReady"] == ["ERS7_CAMERA"]
    assert {n.name for n in DB.nodes} == {"ERS7_BODY", "ERS7_RUNTIME", "ERS7_CAMERA"}


def test_cli_prints_the_dbc_path():
    r = subprocess.run([sys.executable, "-m", "lab.cli", "bus", "dbc"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0
    assert r.stdout.strip() == str(DBC_PATH)
    assert DBC_PATH.is_file()
