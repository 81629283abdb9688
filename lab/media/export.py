"""``ers7 export RUN.log --mcap run.mcap``: a recorded run as MCAP, the log format Foxglove opens.

A recording (``ers7 run SCENARIO --record RUN.log``, :mod:`lab.media.recording`) is the bus log, the
camera frames (``RUN.log.frames.npz``), the meta file and, for a lockstep run, the ground truth
(``RUN.log.truth.jsonl.gz``).  The MCAP file holds, on JSON-schema channels (``jsonschema``
schemas, ``json`` messages: no ROS install needed), every message time-stamped with the run's sim
time in nanoseconds:

* one topic per bus message, decoded with the DBC (``/joint_state``, ``/joint_command``,
  ``/sensors``, ``/sync``, ``/buffer_done``, ``/frame_ready``, ``/heartbeat_body``, …): the
  signals under their DBC names, units in the schema, ``<signal>_name`` beside a signal that has
  a value table;
* ``/camera/image``: each camera frame as ``foxglove.CompressedImage`` (JPEG or PNG) or
  ``foxglove.RawImage`` (``rgb8``), converted from the camera's YUV by :func:`lab.media.video.yuv_to_bgr`,
  stamped with its capture time;
* from the truth file, one a command buffer: ``/truth`` (the world's ground truth as recorded:
  field frame, mm, rad), ``/truth/robot_pose`` and ``/truth/ball_pose`` (``foxglove.PoseInFrame``
  in frame ``field``, metres, for the 3D panel), ``/behavior/state`` (the behaviour's state path,
  on each change), ``/belief/ball`` (the ball filter's estimate, robot frame, and placed on the
  field with the true pose) and ``/belief/ball_pose`` (that field position, while the filter
  holds the ball);
* the meta file as MCAP metadata ``ers7.recording``.

Everything is streamed: the log, the frames file (read a frame at a time from its zip member) and
the truth file are merged by time, so memory stays flat whatever the run's length.  A frames or
truth file that its meta file does not vouch for is exported all the same, with a warning.
"""

from __future__ import annotations

import argparse
import base64
import gzip
import heapq
import json
import math
import re
import sys
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ers7.errors import ConfigError
from ers7.files import AtomicFile
from ers7.validation import check_output_path
from lab.media.recording import LogDigest, file_sha256, frames_path, meta_digest, meta_path, truth_path

IMAGE_FORMATS = ("jpeg", "png", "raw")
JPEG_QUALITY = 90  # 208x160 camera frames: ~6 kB each, the noise and the colour edges intact
_TIME = {"type": "object", "title": "time",
         "properties": {"sec": {"type": "integer", "minimum": 0},
                        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_VEC3 = {"type": "object", "title": "foxglove.Vector3",
         "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "title": "foxglove.Quaternion",
         "properties": {k: {"type": "number"} for k in "xyzw"}}
#: the Foxglove schemas used, as JSON schemas (the fields of foxglove/schemas' jsonschema files)
FOXGLOVE_SCHEMAS = {
    "foxglove.CompressedImage": {
        "title": "foxglove.CompressedImage", "description": "A compressed image", "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"},
                       "data": {"type": "string", "contentEncoding": "base64"},
                       "format": {"type": "string", "description": "jpeg, png, webp"}}},
    "foxglove.RawImage": {
        "title": "foxglove.RawImage", "description": "A raw image", "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"},
                       "width": {"type": "integer", "minimum": 0}, "height": {"type": "integer", "minimum": 0},
                       "encoding": {"type": "string"}, "step": {"type": "integer", "minimum": 0},
                       "data": {"type": "string", "contentEncoding": "base64"}}},
    "foxglove.PoseInFrame": {
        "title": "foxglove.PoseInFrame", "description": "A timestamped pose in a frame", "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"},
                       "pose": {"type": "object", "title": "foxglove.Pose",
                                "properties": {"position": _VEC3, "orientation": _QUAT}}}},
}
_OBJECT = {"type": "object"}  # ground truth as the world reports it: its keys are documented there
ERS7_SCHEMAS = {
    "ers7.GroundTruth": {"title": "ers7.GroundTruth", "type": "object",
                         "description": "the world's ground_truth() (field frame, mm, rad, s)",
                         "properties": {"t_s": {"type": "number"}, "robot": _OBJECT, "ball": _OBJECT}},
    "ers7.BehaviorState": {"title": "ers7.BehaviorState", "type": "object",
                           "properties": {"t_s": {"type": "number"},
                                          "state": {"type": "string", "description": "e.g. supervise/acquire/search/scan"}}},
    "ers7.BallBelief": {"title": "ers7.BallBelief", "type": "object",
                        "description": "the ball filter's estimate: robot frame from the body centre (mm, mm/s), "
                                       "and on the field with the true pose (mm)",
                        "properties": {k: {"type": t} for k, t in (
                            ("t_s", "number"), ("valid", "boolean"), ("x_mm", "number"), ("y_mm", "number"),
                            ("vx_mm_s", "number"), ("vy_mm_s", "number"), ("last_seen_s", ["number", "null"]),
                            ("field_x_mm", "number"), ("field_y_mm", "number"), ("error_mm", "number"))}},
}


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def _stamp(t_ns: int) -> dict:
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def _ns(t_s: float) -> int:
    return max(0, round(t_s * 1e9))


def _quaternion(roll: float, pitch: float, yaw: float) -> dict:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return {"x": sr * cp * cy - cr * sp * sy, "y": cr * sp * cy + sr * cp * sy,
            "z": cr * cp * sy - sr * sp * cy, "w": cr * cp * cy + sr * sp * sy}


def _pose(t_ns: int, x_mm: float, y_mm: float, z_mm: float = 0.0, roll=0.0, pitch=0.0, yaw=0.0) -> dict:
    return {"timestamp": _stamp(t_ns), "frame_id": "field",
            "pose": {"position": {"x": x_mm / 1000, "y": y_mm / 1000, "z": z_mm / 1000},
                     "orientation": _quaternion(roll or 0.0, pitch or 0.0, yaw or 0.0)}}


def bus_schema(message) -> dict:
    """A cantools message's JSON schema: each signal a number, with its unit and value table."""
    props = {}
    for s in message.signals:
        desc = " ".join(x for x in (s.unit or "", s.comment or "") if x)
        props[s.name] = {"type": "number", **({"description": desc} if desc else {})}
        if s.choices:
            props[f"{s.name}_name"] = {"type": "string", "enum": sorted({str(v) for v in s.choices.values()})}
    return {"title": f"ers7.{message.name}", "type": "object",
            "description": f"{message.name} (0x{message.frame_id:03X}) decoded with the DBC", "properties": props}


class _Export:
    """The state of one export: the writer, its schemas and channels, counts and warnings."""

    def __init__(self, writer) -> None:
        self.writer = writer
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.bus_digest = LogDigest()  # the frames read from the bus log, decodable or not

    def channel(self, topic: str, schema_name: str, schema: dict) -> int:
        if topic not in self._channels:
            if schema_name not in self._schemas:
                self._schemas[schema_name] = self.writer.register_schema(
                    name=schema_name, encoding="jsonschema", data=json.dumps(schema).encode())
            self._channels[topic] = self.writer.register_channel(
                topic=topic, message_encoding="json", schema_id=self._schemas[schema_name])
            self.counts[topic] = 0
        return self._channels[topic]

    def write(self, channel_id: int, topic: str, t_ns: int, msg: dict) -> None:
        self.writer.add_message(channel_id=channel_id, log_time=t_ns, publish_time=t_ns,
                                sequence=self.counts[topic], data=json.dumps(msg, separators=(",", ":")).encode())
        self.counts[topic] += 1


def _bus_messages(log: Path, codec, db, ex: _Export, skipped: list[int]) -> Iterator[tuple]:
    """(t_ns, 0, write) per decodable bus frame; counts the others in ``skipped[0]``."""
    import can

    from ers7.errors import Ers7Error

    try:
        reader = can.LogReader(str(log))
    except Exception as e:  # python-can raises various errors for unreadable logs
        raise ConfigError(f"cannot read bus log {str(log)!r}: {e}") from e
    tables = {m.frame_id: (m.name, {s.name: s.choices for s in m.signals if s.choices}) for m in db.messages}
    try:
        for m in reader:
            ex.bus_digest.add(m)
            fid = m.arbitration_id
            try:
                values = codec.decode(fid, bytes(m.data))
            except Ers7Error:  # unknown ID, wrong length: a frame the runtime would reject too
                skipped[0] += 1
                continue
            name, choices = tables[fid]
            msg = dict(values)
            for sig, table in choices.items():
                v = table.get(int(values[sig]))
                msg[f"{sig}_name"] = str(v) if v is not None else str(int(values[sig]))
            topic = "/" + _snake(name)
            ch = ex.channel(topic, f"ers7.{name}", bus_schema(db.get_message_by_frame_id(fid)))
            yield _ns(float(m.timestamp)), 0, (ch, topic, msg)
    finally:
        reader.stop()


def iter_frames(path: Path) -> Iterator[tuple[int, int, np.ndarray]]:
    """(seq, capture_time_us, yuv image) of a frames file, one image in memory at a time (read
    from the ``images.npy`` member's stream); raises :class:`ConfigError` naming the file."""
    try:
        with np.load(path) as data:
            seq, t_us = data["seq"], data["capture_time_us"]
        with zipfile.ZipFile(path) as z, z.open("images.npy") as f:
            version = np.lib.format.read_magic(f)
            read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else \
                np.lib.format.read_array_header_2_0
            shape, fortran, dtype = read_header(f)
            if dtype != np.uint8 or len(shape) != 4 or fortran or shape[0] != len(seq):
                raise ConfigError(f"{path}: malformed frames file (images {dtype} {shape}, {len(seq)} seq)")
            n = int(np.prod(shape[1:]))
            for s, t in zip(seq, t_us):
                blob = f.read(n)
                if len(blob) != n:
                    raise ConfigError(f"{path}: the images end before frame {int(s)}")
                yield int(s), int(t), np.frombuffer(blob, np.uint8).reshape(shape[1:])
    except ConfigError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as e:
        raise ConfigError(f"{path}: not a readable frames file ({type(e).__name__}: {e})") from e


def _image_messages(path: Path, images: str, ex: _Export) -> Iterator[tuple]:
    import cv2

    from lab.media.video import yuv_to_bgr

    topic = "/camera/image"
    if images == "raw":
        ch = ex.channel(topic, "foxglove.RawImage", FOXGLOVE_SCHEMAS["foxglove.RawImage"])
    else:
        ch = ex.channel(topic, "foxglove.CompressedImage", FOXGLOVE_SCHEMAS["foxglove.CompressedImage"])
    for _seq, t_us, yuv in iter_frames(path):
        t_ns = t_us * 1000
        bgr = yuv_to_bgr(yuv)
        if images == "raw":
            h, w = bgr.shape[:2]
            msg = {"timestamp": _stamp(t_ns), "frame_id": "camera", "width": w, "height": h, "encoding": "rgb8",
                   "step": 3 * w, "data": base64.b64encode(np.ascontiguousarray(bgr[..., ::-1]).data).decode()}
        else:
            ok, blob = cv2.imencode(".jpg" if images == "jpeg" else ".png", bgr,
                                    [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY] if images == "jpeg" else [])
            if not ok:
                raise ConfigError(f"OpenCV could not encode camera frame {_seq} as {images}")
            msg = {"timestamp": _stamp(t_ns), "frame_id": "camera", "format": images,
                   "data": base64.b64encode(blob.tobytes()).decode()}
        yield t_ns, 1, (ch, topic, msg)


def _truth_messages(path: Path, ex: _Export) -> Iterator[tuple]:
    """The truth file's lines as ``/truth``, the poses, ``/behavior/state`` and the belief."""
    state = None
    try:
        with gzip.open(path, "rt", encoding="utf-8") as f:
            for i, text in enumerate(f):
                try:
                    line = json.loads(text)
                    t_s = float(line["t_s"])
                except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
                    raise ConfigError(f"{path}: line {i + 1} is not a truth sample ({e})") from e
                t_ns = _ns(t_s)
                truth = line.get("truth") or {}
                out = [("/truth", "ers7.GroundTruth", ERS7_SCHEMAS["ers7.GroundTruth"], {"t_s": t_s, **truth})]
                r, b = truth.get("robot"), truth.get("ball")
                if r:
                    out.append(("/truth/robot_pose", "foxglove.PoseInFrame", FOXGLOVE_SCHEMAS["foxglove.PoseInFrame"],
                                _pose(t_ns, r["x_mm"], r["y_mm"], r.get("height_mm") or 0.0, r.get("roll_rad"),
                                      r.get("pitch_rad"), r["heading_rad"])))
                if b:
                    out.append(("/truth/ball_pose", "foxglove.PoseInFrame", FOXGLOVE_SCHEMAS["foxglove.PoseInFrame"],
                                _pose(t_ns, b["x_mm"], b["y_mm"])))
                if line.get("state") != state:
                    state = line.get("state")
                    out.append(("/behavior/state", "ers7.BehaviorState", ERS7_SCHEMAS["ers7.BehaviorState"],
                                {"t_s": t_s, "state": state}))
                belief = line.get("belief")
                if belief is not None:
                    msg = {"t_s": t_s, **belief}
                    if r:
                        c, s = math.cos(r["heading_rad"]), math.sin(r["heading_rad"])
                        fx = r["x_mm"] + c * belief["x_mm"] - s * belief["y_mm"]
                        fy = r["y_mm"] + s * belief["x_mm"] + c * belief["y_mm"]
                        msg.update(field_x_mm=fx, field_y_mm=fy)
                        if b:
                            msg["error_mm"] = math.hypot(fx - b["x_mm"], fy - b["y_mm"])
                        if belief.get("valid"):
                            out.append(("/belief/ball_pose", "foxglove.PoseInFrame",
                                        FOXGLOVE_SCHEMAS["foxglove.PoseInFrame"], _pose(t_ns, fx, fy)))
                    out.append(("/belief/ball", "ers7.BallBelief", ERS7_SCHEMAS["ers7.BallBelief"], msg))
                for topic, schema_name, schema, msg in out:
                    yield t_ns, 2, (ex.channel(topic, schema_name, schema), topic, msg)
    except (OSError, EOFError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: not a readable truth file ({type(e).__name__}: {e})") from e


def _vouched(stream: Iterator[tuple], what: str, warnings: list[str], *, required: bool = False) -> Iterator[tuple]:
    """``stream``'s messages up to the first that its file cannot give (a cut, truncated or garbled
    file): the rest is named under ``warnings`` and not exported.  A ``required`` stream (the bus
    log) that gives nothing at all refuses the export (:class:`ConfigError`, one line)."""
    n = 0
    it = iter(stream)
    while True:
        try:
            item = next(it)
        except StopIteration:
            return
        except Exception as e:  # noqa: BLE001 -- python-can, gzip, json and zip readers raise many kinds
            why = f"{type(e).__name__}: {e}" if not isinstance(e, ConfigError) else str(e)
            if n == 0 and required:
                raise ConfigError(f"cannot read {what}: {why}") from e
            warnings.append(f"{what} is unreadable after {n} messages ({why}): the rest of it is not exported")
            return
        n += 1
        yield item


def export_mcap(log: str | Path, out: str | Path, *, images: str = "jpeg") -> dict:
    """Write the recording ``log`` (with its frames, truth and meta files where they exist) to
    ``out`` as MCAP; returns a report: ``mcap``, ``messages`` (per topic), ``topics``,
    ``warnings``, ``wall_time_s``.  ``images``: one of ``IMAGE_FORMATS``.  Raises
    :class:`ConfigError` for a missing or unreadable log, frames or truth file, or a bad ``images``."""
    from mcap.writer import Writer

    from ers7.contract import default_codec, load_database

    if images not in IMAGE_FORMATS:
        raise ConfigError(f"images = {images!r}: must be one of {', '.join(IMAGE_FORMATS)}")
    log, out = Path(log), Path(out)
    if not log.exists():
        raise ConfigError(f"log file {str(log)!r} does not exist")
    wall0 = time.perf_counter()
    warnings: list[str] = []
    meta: dict = {}
    if meta_path(log).exists():
        try:
            meta = json.loads(meta_path(log).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ConfigError(f"{meta_path(log)}: not a readable meta file ({e})") from e
        if not isinstance(meta, dict):
            raise ConfigError(f"{meta_path(log)}: a JSON {type(meta).__name__}, not a meta object")
        if "sha256" in meta and meta["sha256"] != meta_digest(meta):
            warnings.append(f"{meta_path(log).name} was edited (its digest does not match its content)")
    else:
        warnings.append(f"no {meta_path(log).name}: frames and truth files are not checked")
    for path, key in ((frames_path(log), "frames_file"), (truth_path(log), "truth_file")):
        if not path.exists():
            if key in meta:
                warnings.append(f"{path.name} is missing ({meta_path(log).name} lists it)")
        elif key in meta and isinstance(meta[key], dict) and file_sha256(path) != meta[key].get("sha256"):
            warnings.append(f"{path.name} differs from the one recorded (digest)")
        elif meta and key not in meta:
            warnings.append(f"{path.name} is not in {meta_path(log).name}: not this recording's?")
    if not truth_path(log).exists() and "truth_file" not in meta:
        warnings.append(f"no {truth_path(log).name} (a real-time run, or recorded before it existed): "
                        "no ground truth, behaviour state or ball belief")

    codec, db = default_codec(), load_database()
    skipped = [0]
    check_output_path("--mcap", out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # written to an exclusive temporary name and renamed at the end: a refused or failed export
    # leaves no half-written MCAP where the old one (if any) was
    with AtomicFile(out) as f:
        counts, read = _write_mcap(f.file, Writer, log, meta, images, codec, db, skipped, warnings)
    recorded = meta.get("log") if isinstance(meta.get("log"), dict) else None
    if recorded is not None and read["sha256"] != recorded.get("sha256"):
        warnings.append(f"{log.name}'s frames differ from those {meta_path(log).name} recorded ({read['frames']} "
                        f"read, {recorded.get('frames')!r} recorded): cut or edited since; exported as read")
    if skipped[0]:
        warnings.append(f"{skipped[0]} bus frames could not be decoded with the DBC (not exported)")
    return {"mcap": str(out), "messages": dict(sorted(counts.items())), "topics": len(counts),
            "total_messages": sum(counts.values()), "warnings": warnings,
            "wall_time_s": round(time.perf_counter() - wall0, 3)}


def _write_mcap(f, Writer, log: Path, meta: dict, images: str, codec, db, skipped: list[int],
                warnings: list[str]) -> tuple[dict[str, int], int]:
    """The MCAP of ``log`` into the open binary file ``f``; returns (messages per topic, bus frames read)."""
    writer = Writer(f)
    writer.start(profile="", library="ers7 export (mcap python)")
    ex = _Export(writer)
    streams = [_vouched(_bus_messages(log, codec, db, ex, skipped), f"bus log {log.name}", warnings,
                        required=True)]
    if frames_path(log).exists():
        streams.append(_vouched(_image_messages(frames_path(log), images, ex), frames_path(log).name, warnings))
    if truth_path(log).exists():
        streams.append(_vouched(_truth_messages(truth_path(log), ex), truth_path(log).name, warnings))
    # by time; at one time bus frames first, then images, then truth (the key's second item)
    for t_ns, _, (ch, topic, msg) in heapq.merge(*streams, key=lambda e: (e[0], e[1])):
        ex.write(ch, topic, t_ns, msg)
    writer.add_metadata("ers7.recording", {k: json.dumps(v) if not isinstance(v, str) else v
                                           for k, v in meta.items() if k not in ("log",)})
    writer.finish()
    return dict(ex.counts), ex.bus_digest.as_dict()


DESCRIPTION = ("Write a recording (ers7 run ... --record RUN.log) as MCAP for Foxglove: decoded bus messages, "
               "camera frames, ground truth, behaviour state and the ball belief (docs/export.md).")


def add_export_command(subparsers) -> None:
    """Register ``export`` (``ers7 export RUN.log --mcap run.mcap``) on an argparse subparsers."""
    _configure(subparsers.add_parser("export", help="a recorded run (--record) as MCAP, for Foxglove",
                                     description=DESCRIPTION))


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, metavar="RUN.log", help="the bus log that ers7 run --record wrote")
    p.add_argument("--mcap", type=Path, required=True, metavar="OUT.mcap", help="the MCAP file to write")
    p.add_argument("--images", choices=IMAGE_FORMATS, default="jpeg",
                   help="camera frames as foxglove.CompressedImage jpeg (default) or png, or RawImage rgb8")
    p.add_argument("--json", action="store_true", help="the report as one JSON object")
    p.set_defaults(func=cmd_export)


def cmd_export(a) -> int:
    report = export_mcap(a.log, a.mcap, images=a.images)
    if a.json:
        print(json.dumps(report, sort_keys=True))
    else:
        for k, v in report.items():
            if isinstance(v, dict):
                print(f"{k}:")
                for k2, v2 in v.items():
                    print(f"    {k2}: {v2}")
            elif isinstance(v, list):
                print(f"{k}:" + ("" if v else " none"))
                for item in v:
                    print(f"    {item}")
            else:
                print(f"{k}: {v}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m lab.media.export RUN.log --mcap run.mcap``: the same command as ``ers7 export``."""
    ap = argparse.ArgumentParser(prog="python -m lab.media.export", description=DESCRIPTION)
    _configure(ap)
    a = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return a.func(a)
    except ConfigError as e:
        print(f"ers7 export: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
