"""``ers7 bench calibration``: how far a robot built off its drawing misjudges a near ball.

Issue 28 item 2.  The world's robot is a unit of the pool as built (:mod:`fieldsim.tolerances`:
its true camera intrinsics and mount, camera offset, neck, head joint sensors and lower legs);
the onboard side stays nominal (``ers7.spec``) and reads its joint sensors as they are.  Per
sample the robot walks a gait for 0.5-1.2 s with its head where the acquisition behaviour holds
it on a ball at that distance and bearing (:meth:`behaviors.acquire` ``_track_head``'s
posture), then a ball is put 100-400 mm from its neck within +-0.3 rad, a frame is rendered
from the true camera (its motion blur from the tick before), and the onboard vision reads it
with the nominal camera pose from the joint readings and the paw-switch ground estimate
(:class:`vision.geometry.GroundFeet`), as :class:`runtime.perception.Perception` does.  The ball
percept of that one frame (no filter) is scored against the truth: the distance from the neck
(``hypot(x, y) - 67.5 mm``, :mod:`runtime.percept_source`'s) and the bearing from the body centre,
each signed (percept less truth).

The same samples (robot pose, gait phase, ball) run at every error scale, so the scale 1 / 0
difference is the calibration's.  Published scatter to compare with (REFERENCE "assumed
ball-estimate noise", rUNSWift ``VisualCortex.cc``, filter settings, not measurements): distance
variance 25 + 0.8 d cm^2 (d in cm), bearing sigma 5 deg; head pan / tilt 95 % within 4 / 3 deg
(``RobotDef.h``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ers7 import spec
from fieldsim.unit import FITTED_ERROR_SCALE

#: the gaits measured: the Fig 7 initial (slow, steady) gait and the L1 fast one
GAITS = ("kohl_stone_initial", "l1_a")
NEAR_MM = (100.0, 400.0)  # the ball's distance from the neck
BEARING_RAD = 0.3


def _gait(name: str):
    from runtime.motion.gait import GAITS_DIR, load_gait

    return load_gait(GAITS_DIR / f"{name}.toml")


def _head_for(distance_mm: float, bearing_rad: float):
    """The acquisition behaviour's head posture on a ball at this distance and bearing
    (``behaviors.acquire.AcquisitionTrial._track_head``'s arithmetic, its constants)."""
    from behaviors.acquire import APPROACH_MAX_NECK_RAD, APPROACH_MAX_NOD_RAD
    from runtime.motion import HeadPosture

    pan = max(-1.5, min(1.5, bearing_rad))
    want = max(0.0, math.atan2(200.0, max(distance_mm, 1.0)) - 0.2)
    nod = min(want, APPROACH_MAX_NOD_RAD)
    neck = min(want - nod, APPROACH_MAX_NECK_RAD)
    return HeadPosture(tilt1_rad=-neck, pan_rad=pan, tilt2_rad=-nod)


def sample_unit(gait_name: str, unit_id: int, error_scale: float, samples: int, seed: int = 0) -> list[dict]:
    """``samples`` walking frames of one unit at one error scale: one record each (truth and
    percept, mm and rad).  The samples depend on (seed, gait, unit) only, not on the scale."""
    from fieldsim.camera import CameraRenderer
    from fieldsim.camera_pose import blur_from_poses, camera_pose_of_world
    from fieldsim.field_world import FieldWorld
    from fieldsim.servo import ServoBank
    from fieldsim.tolerances import BodyTolerances
    from fieldsim.unit import RobotUnit
    from runtime.motion import MotionEngine, Walk
    from vision.colour_table import default_table
    from vision.geometry import CameraPose, GroundFeet
    from vision.recognise import Recogniser

    rng = np.random.default_rng([seed, GAITS.index(gait_name) if gait_name in GAITS else 99, unit_id])
    tol = BodyTolerances.sample(RobotUnit(unit_id, error_scale))
    gait = _gait(gait_name)
    rec = Recogniser(default_table())
    neck_x = spec.NECK_TILT1_AXIS_MM[0]
    out = []
    with FieldWorld(tolerances=tol) as w:
        renderer = CameraRenderer(w.field.geometry, ball_radius_mm=w.ball.radius_mm, tolerances=tol)
        for _ in range(samples):
            x, y = rng.uniform(-1300.0, -300.0), rng.uniform(-700.0, 700.0)
            heading = rng.uniform(-0.5, 0.5)  # toward the far half: a walk of ~300 mm stays on the field
            d_mm, b_rad = rng.uniform(*NEAR_MM), rng.uniform(-BEARING_RAD, BEARING_RAD)
            n_ticks = int(rng.integers(60, 150))
            w.place_robot(x, y, heading)
            w.place_ball(1800.0, 1100.0)  # out of the way while it walks
            engine = MotionEngine(gait)
            stand = MotionEngine(gait).step(0.0)
            servos = ServoBank(rng, initial_rad=stand, sensor_offset_rad=w.joint_sensor_offset_rad)
            engine.request(Walk(speed_fraction=1.0))
            engine.request(_head_for(d_mm, b_rad))
            ground = GroundFeet()
            prev = None
            g = None
            for k in range(n_ticks):
                servos.command(engine.step(k * spec.TICK_S))
                for _ in range(w.field.steps_per_tick):
                    servos.step(w.physics_dt_s)
                    w.step(w.physics_dt_s, servos)
                q = servos.measured_rad()
                g = ground.update(q, w.sense(servos, rng).paws)
                if k == n_ticks - 2:
                    prev = camera_pose_of_world(w, q - servos.sensor_offset_rad)
            # the ball where the head was aimed, from where the robot is now
            X, Y = w.robot.position
            a = w.robot.angle
            r = neck_x + d_mm  # from the body centre along the bearing: close to d from the neck
            bx, by = X + r * math.cos(a + b_rad), Y + r * math.sin(a + b_rad)
            if not w.field.geometry.inside(bx, by, 60.0):
                continue
            w.place_ball(bx, by)
            pose = camera_pose_of_world(w, q - servos.sensor_offset_rad)
            blur = blur_from_poses(prev, pose, spec.TICK_S, renderer.params.exposure_s)
            frame = renderer.render(pose, (X, Y, a), w.ball.position_mm, rng, blur_px=blur, truth=True)
            p = rec.process(frame.yuv, CameraPose.from_joints(q, g)).ball
            tx, ty = w.planar.to_robot_frame(bx, by)
            row = {"gait": gait_name, "unit": unit_id, "error_scale": error_scale,
                    "true_mm": math.hypot(tx, ty) - neck_x, "true_bearing_rad": math.atan2(ty, tx),
                    "ball_px": frame.truth["ball"].visible_px, "seen": p is not None}
            if p is not None:
                row["percept_mm"] = math.hypot(p.x_mm, p.y_mm) - neck_x
                row["percept_bearing_rad"] = math.atan2(p.y_mm, p.x_mm)
            out.append(row)
    return out


def _pct(xs, q):
    return None if not xs else round(float(np.percentile(xs, q)), 2)


def summarise(records: list[dict]) -> dict:
    """Per (gait, scale): the frames, the ball seen (of those showing >= 30 px of it), and the
    signed distance error (mm, percept less truth) and bearing error (deg) at their 10th, 50th
    and 90th percentiles, with the 90th percentile of their size; beside them rUNSWift's assumed
    sigmas at the samples' median distance."""
    out = {}
    for key in sorted({(r["gait"], r["error_scale"]) for r in records}):
        rs = [r for r in records if (r["gait"], r["error_scale"]) == key]
        shown = [r for r in rs if r["ball_px"] >= 30]
        seen = [r for r in shown if r["seen"]]
        dist = [r["percept_mm"] - r["true_mm"] for r in seen]
        brg = [math.degrees(math.remainder(r["percept_bearing_rad"] - r["true_bearing_rad"], 2 * math.pi))
               for r in seen]
        d_med = float(np.median([r["true_mm"] for r in seen])) if seen else None
        out[f"{key[0]} scale {key[1]:g}"] = {
            "frames": len(rs), "ball_shown": len(shown), "ball_seen": len(seen),
            "recall": None if not shown else round(len(seen) / len(shown), 3),
            "dist_err_mm_p10": _pct(dist, 10), "dist_err_mm_median": _pct(dist, 50), "dist_err_mm_p90": _pct(dist, 90),
            "dist_abs_err_mm_p90": _pct([abs(e) for e in dist], 90),
            "bearing_err_deg_p10": _pct(brg, 10), "bearing_err_deg_median": _pct(brg, 50),
            "bearing_err_deg_p90": _pct(brg, 90), "bearing_abs_err_deg_p90": _pct([abs(e) for e in brg], 90),
            "true_mm_median": None if d_med is None else round(d_med, 1),
            # rUNSWift's filter: variance 25 + 0.8 d cm^2 -> sigma (mm) at the median distance
            "runswift_dist_sigma_mm": None if d_med is None else round(10.0 * math.sqrt(25.0 + 0.8 * (
                d_med + spec.NECK_TILT1_AXIS_MM[0]) / 10.0), 1),
            "runswift_bearing_sigma_deg": 5.0,
        }
    return out


def per_unit(records: list[dict]) -> dict:
    """Per (gait, scale, unit): the median signed distance error (mm) and bearing error (deg): the
    robot's own bias."""
    out = {}
    for key in sorted({(r["gait"], r["error_scale"], r["unit"]) for r in records}):
        seen = [r for r in records if (r["gait"], r["error_scale"], r["unit"]) == key and r["seen"]
                and r["ball_px"] >= 30]
        out[f"{key[0]} scale {key[1]:g} unit {key[2]}"] = {
            "n": len(seen),
            "dist_err_mm_median": _pct([r["percept_mm"] - r["true_mm"] for r in seen], 50),
            "bearing_err_deg_median": _pct([math.degrees(r["percept_bearing_rad"] - r["true_bearing_rad"])
                                            for r in seen], 50)}
    return out


def bench_calibration(units=tuple(range(8)), scales=(FITTED_ERROR_SCALE, 1.0, 0.0), gaits=GAITS, samples: int = 40,
                      seed: int = 0) -> dict:
    """The benchmark (module docstring): ``samples`` frames per gait, unit and scale (default:
    the fitted scale, the sourced magnitudes and the ideal robot)."""
    if not (isinstance(samples, int) and samples >= 1):
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    bad = [g for g in gaits if g not in GAITS]
    if bad:
        raise ValueError(f"unknown gait {bad[0]!r}; valid: {', '.join(GAITS)}")
    t0 = time.perf_counter()
    records = [r for g in gaits for s in scales for u in units for r in sample_unit(g, u, s, samples, seed)]
    return {"summary": summarise(records), "per_unit": per_unit(records), "units": list(units),
            "scales": list(scales), "samples_per_unit": samples, "seed": seed,
            "wall_s": round(time.perf_counter() - t0, 1)}
