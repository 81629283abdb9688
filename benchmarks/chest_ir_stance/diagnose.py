"""Why seed 001's initial policy starts its captures on a ball that is not there (runswift_stance):
per buffer, the ball the robot believes in beside the true one, whether the camera saw it, and leg
odometry's displacement beside the true one (lab side: ground truth read for the trace only).

    python benchmarks/chest_ir_stance/diagnose.py GAIT [--seed 1] [--trials 12] [--out FILE]

Prints, per capture start: believed / true distance from the neck, the age of the last sighting,
the true distance when the ball was last seen, and the percept's own error at its last sightings;
and over every approach (walk/slow) the ratio of odometry's forward displacement to the true one.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from behaviors.acquisition_policy import AcquisitionPolicy4
from ers7 import spec
from lab.experiments.tasks import acquisition_scenario
from lab.sim.run import run_scenario
from runtime.localisation import compose

NECK = spec.NECK_TILT1_AXIS_MM[0]


class Tracer:
    def __init__(self) -> None:
        self.world = self.controller = None
        self.rows: list[dict] = []
        self.sightings: list[dict] = []
        self.odo = (0.0, 0.0, 0.0)

    def _true_ball(self):
        w = self.world
        gt = w.ground_truth()
        fx, fy = w.planar.to_robot_frame(gt["ball"]["x_mm"], gt["ball"]["y_mm"])
        return gt, fx, fy

    def __call__(self, node, world, controller) -> None:
        if self.world is None:
            self.world, self.controller = world, controller
            world.contact.journal = True
            perc = controller.behavior.percepts
            odo = perc.odometry
            orig = odo.sample

            def sample(j, paws, ground, _orig=orig):
                g, step = _orig(j, paws, ground)
                self.odo = compose(self.odo, step)
                return g, step
            odo.sample = sample

            def listen(seq, t_us, p):
                if p.ball is None:
                    return
                gt, fx, fy = self._true_ball()
                self.sightings.append({"t": t_us * 1e-6, "px": p.ball.x_mm, "py": p.ball.y_mm,
                                       "tx": fx, "ty": fy, "now": gt["time_s"]})
            perc.perception.listeners.append(listen)
        gt, fx, fy = self._true_ball()
        b = controller.behavior.ball
        fs = controller.perception.world.ball.state
        r = gt["robot"]
        self.rows.append({"t": gt["time_s"], "state": controller.state_path,
                          "bel": b.distance_mm if b.valid else None, "true": math.hypot(fx, fy) - NECK,
                          "last_seen": b.last_seen_s, "rx": r["x_mm"], "ry": r["y_mm"], "rh": r["heading_rad"],
                          "bx": gt["ball"]["x_mm"], "by": gt["ball"]["y_mm"],
                          "ox": self.odo[0], "oy": self.odo[1], "oh": self.odo[2],
                          "fvx": fs.vx_mm_s, "fvy": fs.vy_mm_s,
                          "tilt1": float(node.servos.angle_rad[spec.NECK_TILT1]),
                          "tilt2": float(node.servos.angle_rad[spec.NECK_TILT2])})


def analyse(tr: Tracer) -> dict:
    rows = tr.rows
    caps = []
    for i in range(1, len(rows)):
        if "/acquire/capture" in rows[i]["state"] and "/acquire/capture" not in rows[i - 1]["state"]:
            r = rows[i]
            ls = r["last_seen"]
            seen_true = next((q["true"] for q in reversed(rows[:i]) if q["t"] <= (ls or -1) + 1e-9), None)
            sg = [s for s in tr.sightings if s["t"] <= r["t"] + 1e-9][-3:]
            errs = [round(math.hypot(s["px"], s["py"]) - math.hypot(s["tx"], s["ty"]), 1) for s in sg]
            # belief vs truth over the last second
            hist = [(round(q["t"] - r["t"], 2), None if q["bel"] is None else round(q["bel"]), round(q["true"]))
                    for q in rows[max(0, i - 130):i:16]]
            # from the last sighting to the capture start: the robot's forward displacement by
            # odometry and in truth (in the frame at the sighting), and how far the ball itself moved
            j = next((k for k in range(i - 1, -1, -1) if rows[k]["t"] <= (ls or -1) + 1e-9), i)
            a = rows[j]
            c, s_ = math.cos(a["rh"]), math.sin(a["rh"])
            true_fwd = c * (r["rx"] - a["rx"]) + s_ * (r["ry"] - a["ry"])
            co, so = math.cos(a["oh"]), math.sin(a["oh"])
            odo_fwd = co * (r["ox"] - a["ox"]) + so * (r["oy"] - a["oy"])
            ball_moved = math.hypot(r["bx"] - a["bx"], r["by"] - a["by"])
            caps.append({"filter_vx_at_last_sighting": round(a["fvx"]), "filter_vx_at_capture": round(r["fvx"]),
                         "t": round(r["t"], 2), "odo_fwd_mm": round(odo_fwd), "true_fwd_mm": round(true_fwd),
                         "ball_moved_mm": round(ball_moved), "bel_when_last_seen": a["bel"] and round(a["bel"]), "bel": r["bel"] and round(r["bel"]), "true": round(r["true"]),
                         "age": ls is not None and round(r["t"] - ls, 2), "true_when_last_seen": seen_true and round(seen_true),
                         "last3_percept_err_mm": errs, "hist": hist})
    # odometry vs truth over approach segments: forward displacement in the segment's start frame
    seg, ratios, tot_o, tot_t = [], [], 0.0, 0.0
    def close(seg):
        nonlocal tot_o, tot_t
        if len(seg) < 60:
            return
        a, z = seg[0], seg[-1]
        c, s = math.cos(a["rh"]), math.sin(a["rh"])
        tf = c * (z["rx"] - a["rx"]) + s * (z["ry"] - a["ry"])
        co, so = math.cos(a["oh"]), math.sin(a["oh"])
        of = co * (z["ox"] - a["ox"]) + so * (z["oy"] - a["oy"])
        tot_o += of; tot_t += tf
        ratios.append(round(of / tf, 3) if abs(tf) > 50 else None)
    for q in rows:
        if "/approach/walk" in q["state"] or "/approach/slow" in q["state"]:
            seg.append(q)
        else:
            close(seg); seg = []
    close(seg)
    # vision error by true distance bands
    bands = {}
    for s in tr.sightings:
        d = math.hypot(s["tx"], s["ty"]) - NECK
        k = int(d // 100) * 100
        bands.setdefault(k, []).append(math.hypot(s["px"], s["py"]) - math.hypot(s["tx"], s["ty"]))
    vis = {k: {"n": len(v), "median_err_mm": round(sorted(v)[len(v) // 2], 1)} for k, v in sorted(bands.items()) if k < 800}
    # the first chest contact of each approach: the belief then, and the time since the last sighting
    chest = []
    last_t = -1.0
    for e in tr.world.contact.events:
        if e.part != "chest" or e.time_s - last_t < 2.0:
            continue
        last_t = e.time_s
        q = next((q for q in rows if q["t"] >= e.time_s - 1e-9), None)
        if q is None or not any(k in q["state"] for k in ("/approach/", "/capture")):
            continue
        chest.append({"t": round(e.time_s, 2), "state": q["state"].split("/acquire/")[-1], "bel": q["bel"] and round(q["bel"]),
                      "true": round(q["true"]), "since_seen_s": q["last_seen"] is not None and round(q["t"] - q["last_seen"], 2),
                      "filter_vx": round(q["fvx"])})
    return {"chest_contacts": chest, "captures": caps, "odometry_over_true_forward": round(tot_o / tot_t, 3) if tot_t else None,
            "segment_ratios": ratios, "percept_err_by_true_dist": vis}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("gait")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--trials", type=int, default=12)
    ap.add_argument("--out")
    ap.add_argument("--error-scale", type=float, default=None, help="the world's sensing error scale (default: the scenario's)")
    a = ap.parse_args(argv)
    tr = Tracer()
    sc = acquisition_scenario(gait=a.gait, trials=a.trials, capture_sensor="chest_ir",
                              policy=AcquisitionPolicy4.seed001_initial().to_dict(), error_scale=a.error_scale)
    run_scenario(sc, bus_url=f"local:diag{a.seed}", seed=a.seed, observer=tr)
    res = analyse(tr)
    res["gait"], res["seed"] = a.gait, a.seed
    txt = json.dumps(res, indent=1)
    if a.out:
        Path(a.out).write_text(txt + "\n")
    print(txt)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
