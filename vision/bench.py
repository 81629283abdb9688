"""``ers7 bench vision``: recognition accuracy against ground truth, and the per-frame cost.

The benchmark needs the simulator to make frames, and vision must not import fieldsim, so the
frame source is passed in: ``make_sampler(rng, field_spec_kwargs[, unit=, error_scale=])``
(``--unit``, ``--error-scale``: the robot whose camera renders) returns an object with
``sample(walking) -> (frame with truth, measured joints, world truth)`` and ``renderer`` (in the
tree that is :class:`fieldsim.camera_node.BenchSampler`; the CLI wiring in ``lab/cli/__init__.py``
builds it -- see :func:`add_bench_command`).

Scores (JSON keys): ``ball_recall`` (ball recognised in frames where >= 30 of its pixels are
visible), ``ball_false_positive_rate`` (a ball reported in frames where none of it is visible),
``ball_distance_median_rel_error`` (true distance <= 2 m), ``ball_bearing_median_error_deg``,
``ball_blob_radius_ratio_median`` (whole balls found: the true silhouette's equivalent-disc
radius over the classified blob's; rUNSWift's distance constant implies ~1.37) and
``ball_radius_estimate_ratio_median`` (the same over the recogniser's radius estimate),
``beacon_id_accuracy`` (frames where a whole beacon is visible: every such beacon named and no
wrong name), ``beacon_distance_median_rel_error`` and ``beacon_distance_median_signed_rel_error``
(each whole beacon that was named: perceived distance against the true one from the body
centre to the beacon's axis; signed < 0 reads short), ``beacon_bearing_median_error_deg``,
``ms_per_frame`` (render + classify + segment + recognise, one core: the fastest of
``passes`` timings of the same 200 frames, with ``ms_per_frame_passes`` and
``ms_per_frame_median``); the scores are also split into ``standing`` and ``walking``.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time

import numpy as np

from .colour_table import ColourTable, ColourTableError, default_table
from .geometry import CameraPose
from .recognise import Recogniser

MIN_BALL_PX = 30


def _median(xs):
    return float(np.median(xs)) if xs else None


def score(records) -> dict:
    """Scores from records (truth ball, ball percept, whole beacons, beacon names)."""
    seen = [r for r in records if r["ball_px"] >= MIN_BALL_PX]
    unseen = [r for r in records if r["ball_px"] == 0]
    found = [r for r in seen if r["ball"] is not None]
    near = [r for r in found if r["ball_true_mm"] <= 2000.0]
    rel = [abs(r["ball"][0] - r["ball_true_mm"]) / r["ball_true_mm"] for r in near]
    brg = [abs(math.degrees(math.remainder(r["ball"][1] - r["ball_bearing_rad"], 2 * math.pi)))
           for r in found]
    # the classified blob against the ball's true silhouette (whole balls of >= 30 px found):
    # equivalent-disc radius true / blob, and true / the recogniser's radius estimate
    whole = [r for r in found if r.get("ball_whole") and r.get("ball_blob")]
    blob_ratio = [math.sqrt(r["ball_px"] / max(r["ball_blob"][0], 1)) for r in whole]
    rad_ratio = [math.sqrt(r["ball_px"] / math.pi) / max(r["ball_blob"][1], 0.5) for r in whole]
    bea = [r for r in records if r["whole_beacons"]]
    ok = [r for r in bea if set(r["whole_beacons"]) <= set(r["beacon_names"])
          and set(r["beacon_names"]) <= set(r["visible_beacons"])]
    # (perceived, true) distance and bearing of each whole beacon the recogniser named
    bd = [(r["beacons"][k], r["beacon_truth"][k]) for r in bea for k in r["whole_beacons"] if k in r["beacons"]]
    signed = [(p[0] - t[0]) / t[0] for p, t in bd]
    bbrg = [abs(math.degrees(math.remainder(p[1] - t[1], 2 * math.pi))) for p, t in bd]
    return {
        "frames": len(records),
        "ball_frames_visible": len(seen),
        "ball_recall": len(found) / len(seen) if seen else None,
        "ball_frames_absent": len(unseen),
        "ball_false_positive_rate": (sum(r["ball"] is not None for r in unseen) / len(unseen)
                                     if unseen else None),
        "ball_distance_median_rel_error": _median(rel),
        "ball_bearing_median_error_deg": _median(brg),
        "ball_blob_radius_ratio_median": _median(blob_ratio),
        "ball_radius_estimate_ratio_median": _median(rad_ratio),
        "beacon_frames_whole": len(bea),
        "beacon_id_accuracy": len(ok) / len(bea) if bea else None,
        "beacon_distances_scored": len(bd),
        "beacon_distance_median_rel_error": _median([abs(e) for e in signed]),
        "beacon_distance_median_signed_rel_error": _median(signed),
        "beacon_bearing_median_error_deg": _median(bbrg),
    }


def run_vision_bench(sampler, n_frames: int = 1000, table: ColourTable | None = None,
                     walking_fraction: float = 0.5, timing_frames: int = 200, passes: int = 5) -> dict:
    """Accuracy over ``n_frames`` samples and the per-frame cost over ``timing_frames``.

    The cost is timed ``passes`` times over the same frames (each pass renders them from the
    same noise seed, so each pass does the same work, which is checked): ``ms_per_frame`` and
    its parts are the fastest pass's, ``ms_per_frame_passes`` each pass's and
    ``ms_per_frame_median`` their median.  One pass is ~0.1 s, short enough for a neighbour on
    a shared host to double it (0.62 to 1.04 ms in three runs in a row, 2026-12-22); the
    fastest of several is the figure of the code rather than of the host's moment.
    """
    if not (isinstance(n_frames, int) and n_frames >= 1):
        raise ValueError(f"n_frames must be a positive integer, got {n_frames!r}")
    if not (isinstance(passes, int) and passes >= 1):
        raise ValueError(f"passes must be a positive integer, got {passes!r}")
    if not 0 <= walking_fraction <= 1:
        raise ValueError(f"walking_fraction must be in [0, 1], got {walking_fraction!r}")
    rec = Recogniser(table if table is not None else default_table())
    records = []
    timing = []
    from tqdm import tqdm

    shown = tqdm(total=n_frames, desc="bench vision: accuracy", unit="frame", leave=False,
                 disable=not sys.stderr.isatty())  # the accuracy loop only: the timed one draws nothing
    for i in range(n_frames):
        shown.update(1)
        # spread the walking frames evenly: frame i walks when floor((i+1) f) steps up
        walking = math.floor((i + 1) * walking_fraction) > math.floor(i * walking_fraction)
        frame, q, _gt = sampler.sample(walking)
        pose = CameraPose.from_joints(q)
        p = rec.process(frame.yuv, pose)
        t = frame.truth
        beacons = [k for k in t if k.startswith("beacon")]
        records.append({
            "walking": bool(walking),
            "ball_px": t["ball"].visible_px, "ball_true_mm": t["ball"].distance_mm,
            "ball_bearing_rad": t["ball"].bearing_rad,
            "ball": None if p.ball is None else (p.ball.distance_mm, p.ball.bearing_rad),
            "ball_whole": bool(t["ball"].whole),
            "ball_blob": None if p.ball is None else (p.ball.area_px, p.ball.radius_px),
            "whole_beacons": [k for k in beacons if t[k].whole],
            "visible_beacons": [k for k in beacons if t[k].visible_px > 0],
            "beacon_names": [b.name for b in p.beacons],
            "beacons": {b.name: (b.distance_mm, b.bearing_rad) for b in p.beacons},
            "beacon_truth": {k: (t[k].distance_mm, t[k].bearing_rad) for k in beacons},
        })
        if len(timing) < timing_frames:
            timing.append((sampler.last_render_args, q))
    shown.close()
    # speed: render (no truth) + classify + segment + recognise, same poses again, each pass
    n = max(1, len(timing))
    per_pass = [_timed_pass(sampler.renderer, rec, timing) for _ in range(passes)]
    if any(p[2] != per_pass[0][2] for p in per_pass[1:]):
        raise AssertionError("bench vision: two timing passes over the same frames saw different balls")
    render_s, vision_s, _ = min(per_pass, key=lambda p: p[0] + p[1])
    out = score(records)
    out["standing"] = score([x for x in records if not x["walking"]])
    out["walking"] = score([x for x in records if x["walking"]])
    out["render_ms_per_frame"] = 1e3 * render_s / n
    out["vision_ms_per_frame"] = 1e3 * vision_s / n
    out["ms_per_frame"] = out["render_ms_per_frame"] + out["vision_ms_per_frame"]
    out["ms_per_frame_passes"] = [1e3 * (a + b) / n for a, b, _ in per_pass]
    out["ms_per_frame_median"] = _median(out["ms_per_frame_passes"])
    out["timing_frames"] = len(timing)
    out["machine"] = {"nproc": os.cpu_count(), "cpu": _cpu_model(), "python": platform.python_version()}
    return out


def _timed_pass(renderer, rec: Recogniser, timing) -> tuple[float, float, list]:
    """(render s, vision s, balls seen) over the timing frames, rendered from noise seed 0."""
    rng = np.random.default_rng(0)
    t_render = t_vision = 0.0
    balls = []
    for (pose_field, robot, ball, blur), q in timing:
        t0 = time.perf_counter()
        img = renderer.render(pose_field, robot, ball, rng, blur_px=blur).yuv
        t1 = time.perf_counter()
        p = rec.process(img, CameraPose.from_joints(q))
        t2 = time.perf_counter()
        t_render += t1 - t0
        t_vision += t2 - t1
        balls.append(None if p.ball is None else (p.ball.distance_mm, p.ball.bearing_rad))
    return t_render, t_vision, balls


def _cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


TARGETS = {"ball_recall": (">=", 0.95), "ball_false_positive_rate": ("<=", 0.01),
           "ball_distance_median_rel_error": ("<=", 0.10), "ball_bearing_median_error_deg": ("<=", 2.0),
           "beacon_id_accuracy": (">=", 0.95), "beacon_distance_median_rel_error": ("<=", 0.10),
           "ms_per_frame": ("<=", 1.0)}


def format_report(res: dict) -> str:
    lines = [f"vision benchmark: {res['frames']} frames"]
    for k, (op, tgt) in TARGETS.items():
        v = res.get(k)
        met = "n/a" if v is None else ("met" if (v >= tgt if op == ">=" else v <= tgt) else "MISSED")
        lines.append(f"  {k:34s} {'n/a' if v is None else f'{v:.4g}':>10s}  target {op} {tgt}  {met}")
    for k in ("ball_blob_radius_ratio_median", "ball_radius_estimate_ratio_median"):
        v = res.get(k)
        lines.append(f"  {k:34s} {'n/a' if v is None else f'{v:.4g}':>10s}  (a prediction; rUNSWift's constant: ~1.37)")
    lines.append(f"  render {res['render_ms_per_frame']:.2f} ms + vision {res['vision_ms_per_frame']:.2f} ms"
                 f" (fastest of {len(res['ms_per_frame_passes'])} passes; median"
                 f" {res['ms_per_frame_median']:.3f} ms); whole-beacon frames {res['beacon_frames_whole']}")
    return "\n".join(lines)


def add_bench_command(bench_subparsers, make_sampler, host=None) -> None:
    """Register ``vision`` under ``ers7 bench``.  ``make_sampler(rng, field_spec_kwargs)`` builds
    the frame source (the caller imports the simulator; vision does not); ``host()``, if given,
    describes the machine for the report's ``machine`` (the CLI's, with its host speed reading)."""
    from .cli import integer_at_least

    def count(text: str, lo: int) -> int:
        return integer_at_least(lo)(text)

    q = bench_subparsers.add_parser("vision", help="vision accuracy vs ground truth, and ms per frame")
    q.add_argument("--frames", type=lambda t: count(t, 1), default=1000, help="sampled frames (>= 1)")
    q.add_argument("--seed", type=lambda t: count(t, 0), default=0)
    q.add_argument("--table", default=None, help="colour table file (default: the shipped one)")
    q.add_argument("--wall-height-mm", type=float, default=None,
                   help="override the field's wall height (see docs/vision.md on beacons)")
    q.add_argument("--unit", type=lambda t: count(t, 0), default=None,
                   help="the robot whose camera renders (default: the simulator's default robot, 1)")
    q.add_argument("--error-scale", type=float, default=None,
                   help="that robot's error scale (0 = the clean camera, 1 = the sourced errors; default: the "
                        "simulator's fitted scale)")
    q.add_argument("--passes", type=lambda t: count(t, 1), default=5,
                   help="times the cost is measured over the same frames; the fastest is reported (>= 1)")
    q.add_argument("--json", action="store_true")

    def run(a) -> int:
        import json
        spec_kw = {} if a.wall_height_mm is None else {"wall_height_mm": a.wall_height_mm}
        try:
            table = ColourTable.load(a.table) if a.table else None
        except ColourTableError as e:
            print(f"ers7 bench vision: {e}", file=sys.stderr)
            return 2
        if a.error_scale is not None and not 0.0 <= a.error_scale <= 5.0:
            print(f"ers7 bench vision: --error-scale {a.error_scale} must be in [0, 5]", file=sys.stderr)
            return 2
        with make_sampler(np.random.default_rng(a.seed), spec_kw, unit=a.unit, error_scale=a.error_scale) as sampler:
            res = run_vision_bench(sampler, a.frames, table, passes=a.passes)
            u = sampler.renderer.unit
            res["camera"] = {"unit": getattr(u, "unit_id", None), "error_scale": getattr(u, "error_scale", None)}
        if host is not None:
            res["machine"] = {**res["machine"], **host()}
        print(json.dumps(res, sort_keys=True) if a.json else format_report(res))  # JSON: one line
        return 0

    q.set_defaults(func=run)
