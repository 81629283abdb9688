"""``ers7 export RUN.log --mcap``: a short recorded run written as MCAP and read back with the
``mcap`` library: channels, message counts, decoded values; the truth file leaves replay alone."""

from __future__ import annotations

import base64
import gzip
import json

import can
import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from lab.media import export, recording
from lab.media.export import iter_frames, main
from lab.media.recording import frames_path, meta_path, truth_path
from lab.media.replay import replay
from lab.media.observers import media_observers
from lab.sim.run import run_scenario
from lab.media.video import yuv_to_bgr

from tests.conftest import ROOT

SCENARIO = ROOT / "scenarios" / "acquire-one.toml"
TICKS = 320  # 2.6 s of robot time: 80 buffers, the ball seen from the start


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    log = tmp_path_factory.mktemp("rec") / "run.log"
    report = run_scenario(SCENARIO, bus_url="virtual:export_rec", max_ticks=TICKS, observers=media_observers(record=log))
    return log, report


def read_mcap(path):
    """(topic -> schema name, topic -> count, topic -> decoded messages in log-time order, metadata)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        msgs: dict[str, list] = {}
        last = -1
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            assert message.log_time >= last  # written in time order
            last = message.log_time
            msgs.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return schemas, counts, msgs, metadata


def test_export_holds_bus_camera_truth_and_behaviour(recorded, tmp_path, capsys):
    log, report = recorded
    out = tmp_path / "run.mcap"
    assert main([str(log), "--mcap", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rep["warnings"] == [] and rep["mcap"] == str(out)
    schemas, counts, msgs, metadata = read_mcap(out)
    assert counts == rep["messages"] and {t: len(m) for t, m in msgs.items()} == counts
    assert schemas["/camera/image"] == "foxglove.CompressedImage"
    assert schemas["/truth/robot_pose"] == schemas["/truth/ball_pose"] == "foxglove.PoseInFrame"
    assert schemas["/joint_state"] == "ers7.JointState" and schemas["/behavior/state"] == "ers7.BehaviorState"

    # every bus frame of the log, decoded, on its message's topic
    with can.LogReader(str(log)) as r:
        ids = [m.arbitration_id for m in r]
    assert counts["/joint_state"] == ids.count(0x030) and counts["/joint_command"] == ids.count(0x020)
    assert counts["/sensors"] == ids.count(0x040) and counts["/sync"] == ids.count(0x010) == TICKS // 4
    assert sum(v for k, v in counts.items() if not k.startswith(("/camera", "/truth", "/belief", "/behavior"))) \
        == len(ids) == report["recorded_frames"]
    t_ns, js = msgs["/joint_state"][-1]  # the last Sync, at tick 316, carries samples 313-316
    assert js["tick"] == TICKS - 4 and -1.0 < js["neck_pan_rad"] < 1.0
    assert msgs["/heartbeat_body"][0][1]["state_name"] in ("starting", "running")
    # camera frames: one per recorded frame, at its capture time, the camera's picture in JPEG
    assert counts["/camera/image"] == report["recorded_camera_frames"] > 50
    (seq0, t0_us, yuv0), = [next(iter_frames(frames_path(log)))]
    t_ns, img = msgs["/camera/image"][0]
    assert t_ns == t0_us * 1000 and img["format"] == "jpeg" and img["timestamp"]["nsec"] == t_ns % 10**9
    jpeg = cv2.imdecode(np.frombuffer(base64.b64decode(img["data"]), np.uint8), cv2.IMREAD_COLOR)
    bgr0 = yuv_to_bgr(yuv0).astype(int)  # JPEG at quality 90 keeps the picture, not the sensor noise
    assert jpeg.shape == (160, 208, 3) and np.abs(jpeg - bgr0).mean() < 8
    assert np.abs(jpeg.reshape(-1, 3).mean(axis=0) - bgr0.reshape(-1, 3).mean(axis=0)).max() < 1.5
    # ground truth, behaviour state and the ball belief, one a command buffer
    assert counts["/truth"] == counts["/truth/robot_pose"] == report["recorded_truth_samples"] == TICKS // 4
    truth0 = msgs["/truth"][0][1]
    assert abs(truth0["robot"]["x_mm"] + 600) < 20 and abs(truth0["ball"]["x_mm"] + 100) < 5
    pose0 = msgs["/truth/robot_pose"][0][1]["pose"]
    assert abs(pose0["position"]["x"] + 0.6) < 0.02 and pose0["orientation"]["w"] > 0.99
    states = [m["state"] for _, m in msgs["/behavior/state"]]
    assert states[0].startswith("supervise/") and len(set(states)) == len(states)  # on change only
    beliefs = [m for _, m in msgs["/belief/ball"] if m["valid"]]
    assert len(beliefs) > 40 and max(m["error_mm"] for m in beliefs) < 250
    assert counts["/belief/ball_pose"] == len(beliefs)
    assert json.loads(metadata["ers7.recording"]["seed"]) == 0 and "acquire-one" in metadata["ers7.recording"]["scenario"]


def test_raw_images_are_the_camera_s_rgb(recorded, tmp_path):
    log, _ = recorded
    rep = export.export_mcap(log, tmp_path / "raw.mcap", images="raw")
    schemas, counts, msgs, _ = read_mcap(tmp_path / "raw.mcap")
    assert schemas["/camera/image"] == "foxglove.RawImage" and counts == rep["messages"]
    with np.load(frames_path(log)) as data:
        images = data["images"]
    for (_, m), yuv in zip(msgs["/camera/image"][:5], images):
        assert (m["width"], m["height"], m["encoding"], m["step"]) == (208, 160, "rgb8", 624)
        rgb = np.frombuffer(base64.b64decode(m["data"]), np.uint8).reshape(160, 208, 3)
        assert np.array_equal(rgb, yuv_to_bgr(yuv)[..., ::-1])
    # the frames file read a frame at a time gives what numpy loads whole
    assert all(np.array_equal(a, b) for (_, _, a), b in zip(iter_frames(frames_path(log)), images))


def test_truth_recording_leaves_the_log_and_replay_alone(recorded, tmp_path, monkeypatch, channel_name):
    log, _ = recorded
    monkeypatch.setattr(recording.TruthRecorder, "sample", lambda *a, **k: None)
    bare = tmp_path / "bare.log"
    run_scenario(SCENARIO, bus_url=f"virtual:{channel_name}", max_ticks=TICKS, observers=media_observers(record=bare))
    a, b = (json.loads(meta_path(p).read_text()) for p in (log, bare))
    assert a["log"] == b["log"] and a["frames_file"] == b["frames_file"]  # bit for bit
    assert a["truth_file"]["samples"] == TICKS // 4 and b["truth_file"]["samples"] == 0
    with_truth = replay(log)
    truth_path(bare).unlink()
    b.pop("truth_file")
    b["sha256"] = recording.meta_digest(b)
    meta_path(bare).write_text(json.dumps(b))
    without = replay(bare)
    drop = {"log", "wall_time_s"}
    assert {k: v for k, v in with_truth.items() if k not in drop} == {k: v for k, v in without.items() if k not in drop}


def test_missing_or_changed_truth_is_said_and_bad_input_refused(recorded, tmp_path, capsys):
    log, _ = recorded
    copy = tmp_path / "copy.log"
    for src, dst in ((log, copy), (frames_path(log), frames_path(copy)), (meta_path(log), meta_path(copy))):
        dst.write_bytes(src.read_bytes())
    rep = export.export_mcap(copy, tmp_path / "a.mcap")
    assert rep["warnings"] == ["copy.log.truth.jsonl.gz is missing (copy.log.meta.json lists it)"]
    assert not any(t.startswith(("/truth", "/behavior", "/belief")) for t in rep["messages"])
    assert rep["messages"]["/camera/image"] > 50
    with gzip.open(truth_path(copy), "wt") as f:  # a truth file other than the one recorded
        f.write(json.dumps({"t_s": 0.0, "truth": {}, "state": "x"}) + "\n")
    rep = export.export_mcap(copy, tmp_path / "b.mcap")
    assert rep["warnings"] == ["copy.log.truth.jsonl.gz differs from the one recorded (digest)"]
    assert rep["messages"]["/behavior/state"] == 1 and rep["messages"]["/truth"] == 1
    meta_path(copy).unlink()  # a bare log: exported, unchecked
    rep = export.export_mcap(copy, tmp_path / "c.mcap")
    assert rep["warnings"][0].startswith("no copy.log.meta.json") and rep["messages"]["/sync"] == TICKS // 4
    assert main([str(tmp_path / "nope.log"), "--mcap", str(tmp_path / "n.mcap")]) == 2
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main([str(log), "--mcap", str(tmp_path / "d.mcap"), "--images", "bmp"])
    assert e.value.code == 2


def test_the_command_registers_under_a_cli_s_subparsers(recorded, tmp_path, capsys):
    import argparse

    ap = argparse.ArgumentParser(prog="ers7")
    export.add_export_command(ap.add_subparsers(dest="command", required=True))
    a = ap.parse_args(["export", str(recorded[0]), "--mcap", str(tmp_path / "e.mcap"), "--images", "png"])
    assert a.func(a) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"mcap: {tmp_path / 'e.mcap'}\nmessages:\n") and "warnings: none" in out
    assert read_mcap(tmp_path / "e.mcap")[2]["/camera/image"][0][1]["format"] == "png"
