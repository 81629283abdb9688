"""Where the chest IR's ray meets the floor and an 84 mm ball, on each gait's stance (issue 28 item 4).

Seed 001 decides a capture by the chest IR reading "near".  Whether that can tell a held ball
from the bare floor is geometry: the robot stands on the gait's stance (the body model settles
the true height and pitch), and the IR's ray -- from ``spec.CHEST_IR_X_MM``/``CHEST_IR_Z_MM``,
``CHEST_IR_DOWN_RAD`` below the body's horizontal -- is cast against the floor alone and against
a ball at each distance: held (its surface ``gap`` ahead of the chest face) and at the capture
distances (from the neck, as the policy's ``capture_dist``).  ``down_deg`` re-casts with another
aim (60: the value before issue 28).  A reading is the range clipped to the sensor's
100-900 mm (Sony p.13): nearer than 100 mm reads 100.  Beside the simulator's floor range, the
robot's own estimate of it (``behaviors.chest_ir.chest_ir_floor_mm`` on the settled leg angles,
what the acquisition behaviour's ``chest_ir_blind_checks`` warning tests), and the chance that one
noisy reading of the bare floor comes out "near" (below the behaviour's ``chest_ir_capture_mm``,
under the simulator's chest IR noise, ``fieldsim.sensors.SensorParams``).

``runswift_stance`` (issue 31 item 3) is l1_a's loci on rUNSWift's walk stance, 16 mm higher.

``python -m lab.bench.chest_ir_aim`` prints the table.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ers7 import spec
from fieldsim.ers7_shape import TORSO_FRONT_MM
from fieldsim.field_world import FieldWorld
from fieldsim.servo import ServoBank, ServoParams
from behaviors.acquire import AcquisitionConfig
from behaviors.chest_ir import chest_ir_floor_mm
from fieldsim.sensors import SensorParams
from runtime.motion import FIG7_INITIAL, GAITS_DIR, L1_GAITS, MotionEngine, load_gait

GAPS_MM = (0.0, 15.0, 30.0)          # held: the pocket's gaps
CAPTURE_DISTS_MM = (110.0, 150.0)    # seed 000 initial / learned capture_dist, from the neck
#: seed 001's stance: l1_a's loci on rUNSWift's walk stance (runtime/motion/gaits/runswift_stance.toml)
RUNSWIFT_STANCE = "runswift_stance"
GAITS = L1_GAITS + (FIG7_INITIAL, RUNSWIFT_STANCE)


def _standing_world(gait: str, settle_ticks: int = 250) -> tuple[FieldWorld, ServoBank]:
    """A world with the robot settled on ``gait``'s stance, head level, the ball far away, and its
    servos (their angles are what the robot measures)."""
    engine = MotionEngine(load_gait(GAITS_DIR / f"{gait}.toml"))
    world = FieldWorld()
    servos = ServoBank(np.random.default_rng(0), ServoParams(noise_rad=0.0))
    world.place_robot(-1000.0, 0.0, 0.0)
    world.place_ball(1500.0, 0.0)
    for k in range(settle_ticks):
        servos.command(engine.step(k * spec.TICK_S))
        servos.step(spec.TICK_S)
        world.step(spec.TICK_S, servos)
    return world, servos


def _reading(d: float | None) -> float | None:
    lo, hi = spec.CHEST_IR_RANGE_MM
    return None if d is None else min(hi, max(lo, d))


def near_probability(range_mm: float, near_mm: float = AcquisitionConfig().chest_ir_capture_mm,
                     params: SensorParams = SensorParams()) -> float:
    """The chance one chest IR reading of a target ``range_mm`` along the ray reads below
    ``near_mm``: the simulator's model (clip to the 100 mm minimum, then Gaussian noise
    ``chest_noise_mm + chest_noise_frac * d``, ``fieldsim.sensors``)."""
    d = max(range_mm, spec.CHEST_IR_RANGE_MM[0])
    sd = params.chest_noise_mm + params.chest_noise_frac * d
    return 0.5 * (1.0 + math.erf((near_mm - d) / (sd * math.sqrt(2.0))))


def chest_ir_aim(gaits=GAITS, down_deg: float | None = None) -> list[dict]:
    """One row per gait: the stance (height, pitch), the ray's floor range (the simulator's and
    the robot's estimate) and the ball's."""
    down = spec.CHEST_IR_DOWN_RAD if down_deg is None else math.radians(down_deg)
    origin, direction = (spec.CHEST_IR_X_MM, 0.0, spec.CHEST_IR_Z_MM), (math.cos(down), 0.0, -math.sin(down))
    rows = []
    for g in gaits:
        w, servos = _standing_world(g)
        f = w.frame()
        r = w.ball.radius_mm
        floor = w.ray_mm(origin, direction, 2000.0)
        o, d = f.to_world(origin), f.dir_to_world(direction)
        row = {"gait": g, "down_deg": round(math.degrees(down), 1), "height_mm": round(w.body.height_mm, 1),
               "pitch_deg": round(math.degrees(w.body.last.pitch_rad), 1),
               "floor_range_mm": round(floor, 1),
               "floor_ahead_mm": round(o[0] + floor * d[0] - f.x_mm, 1), "floor_reads_mm": _reading(floor),
               "floor_near_prob": round(near_probability(floor), 3)}
        if down_deg is None:  # the robot's estimate knows only the real aim
            est = chest_ir_floor_mm(servos.angle_rad[:spec.LEG_JOINT_COUNT])
            row["floor_estimate_mm"] = None if est is None else round(est, 1)
        for label, x in ([(f"held_gap{g_:.0f}", TORSO_FRONT_MM + r + g_) for g_ in GAPS_MM]
                         + [(f"capture_dist{c:.0f}", spec.NECK_TILT1_AXIS_MM[0] + c) for c in CAPTURE_DISTS_MM]):
            w.place_ball(f.x_mm + x, f.y_mm)
            hit = w.ray_mm(origin, direction, 2000.0)
            on_ball = hit is not None and hit < floor - 1e-6
            row[label] = {"range_mm": round(hit, 1), "on_ball": on_ball, "reads_mm": round(_reading(hit), 1)}
        w.close()
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    keys = [k for k in rows[0] if k.startswith(("held_", "capture_"))]
    head = ("| gait | aim | height / pitch | floor: range (ahead of centre) -> reads | robot's floor estimate "
            "| P(floor reads near) | " + " | ".join(keys) + " |")
    lines = [head, "|" + "---|" * (6 + len(keys))]
    for r in rows:
        cells = [f"{r[k]['range_mm']:.0f}{'' if r[k]['on_ball'] else ' (floor)'} -> {r[k]['reads_mm']:.0f}"
                 for k in keys]
        lines.append(f"| {r['gait']} | {r['down_deg']:g} deg | {r['height_mm']:.0f} mm / {r['pitch_deg']:.1f} deg | "
                     f"{r['floor_range_mm']:.0f} ({r['floor_ahead_mm']:.0f}) -> {r['floor_reads_mm']:.0f} | "
                     f"{_mm(r.get('floor_estimate_mm'))} | {r['floor_near_prob']:.2f} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def _mm(x) -> str:
    return "-" if x is None else f"{x:.0f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lab.bench.chest_ir_aim", description=__doc__.split("\n")[0])
    ap.add_argument("--gaits", default=",".join(GAITS))
    ap.add_argument("--down-deg", type=float, default=None, help="another aim (default: ers7.spec's)")
    a = ap.parse_args(argv)
    print(markdown(chest_ir_aim(a.gaits.split(","), a.down_deg)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
