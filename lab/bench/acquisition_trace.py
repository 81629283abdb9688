"""Why acquisition trials fail: every trial's capture moment and contacts, from ground truth.

A tracer for issue 11's first question.  It runs acquisition trials through the whole stack
(``run_scenario`` with an observer) and, per trial, joins three records:

* the **capture start** -- the buffer at which the behaviour entered ``acquire/capture``: the
  ball the robot believed in (distance from the neck, bearing) beside the true one, the ball
  filter's distance error, the robot's true forward speed, the measured head tilt;
* the **contacts** -- :class:`fieldsim.ball_contact.ContactEvent` s from the world's contact
  journal (which part touched the ball first, where the ball was relative to the chest face and
  midline, the head's angle and speed, the robot's speed);
* the **outcome** -- the robot's own label and ground truth's.

Ground truth is read here, on the lab side, for the trace only; the robot never sees it.
``summarise`` turns traces into the tables ``docs/REPRODUCTION.md`` and ``benchmarks/RESULTS.md``
quote.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping

from ers7 import spec
from lab.experiments.tasks import acquisition_scenario
from lab.sim.run import run_scenario



class OraclePercepts:
    """A diagnostic :class:`~runtime.percept_source.PerceptSource`: the robot's own percepts,
    except that the ball is where ground truth says (distance from the neck, bearing), always
    valid.  It separates what the physics allows from what perception lets the robot do; no
    experiment that reports a result uses it."""

    def __init__(self, inner, world) -> None:
        self._inner, self._world = inner, world
        self.perception = inner.perception

    def update(self, inp) -> None:
        self._inner.update(inp)

    def ball(self):
        from runtime.percept_source import BallFromNeck

        w = self._world
        bx, by = w.ball.body.position
        fx, fy = w.planar.to_robot_frame(bx, by)
        t = w.ground_truth()["time_s"]
        return BallFromNeck(True, max(0.0, math.hypot(fx, fy) - spec.NECK_TILT1_AXIS_MM[0]),
                            math.atan2(fy, fx), t, fx, fy)

    def landmark(self, name):
        return self._inner.landmark(name)

    def pose(self):
        return self._inner.pose()


class CaptureObserver:
    """A ``run_scenario`` observer: turns the contact journal on and notes each capture start.
    ``oracle``: the behaviour reads the true ball (:class:`OraclePercepts`), for diagnosis only;
    ``setup``: called once with the world before anything moves (a sensitivity sweep changes the
    contact geometry there, ``FieldWorld.set_contact``)."""

    def __init__(self, oracle: bool = False, setup=None) -> None:
        self.captures: list[dict] = []
        self.world = None
        self.controller = None
        self.oracle = oracle
        self.setup = setup
        self._in_capture = False

    def __call__(self, node, world, controller) -> None:
        if self.world is None:
            self.world, self.controller = world, controller
            world.contact.journal = True
            if self.setup is not None:
                self.setup(world)
            if self.oracle:
                controller.behavior.percepts = OraclePercepts(controller.behavior.percepts, world)
        entering = "/acquire/capture" in controller.state_path
        if entering and not self._in_capture:
            self.captures.append(self._snapshot(world, controller, float(node.servos.angle_rad[spec.NECK_TILT1])))
        self._in_capture = entering

    @staticmethod
    def _snapshot(world, controller, tilt1_rad: float) -> dict:
        beh = controller.behavior
        gt = world.ground_truth()
        fx, fy = world.planar.to_robot_frame(gt["ball"]["x_mm"], gt["ball"]["y_mm"])
        neck_x = spec.NECK_TILT1_AXIS_MM[0]
        true_dist = math.hypot(fx, fy) - neck_x
        c, s = math.cos(gt["robot"]["heading_rad"]), math.sin(gt["robot"]["heading_rad"])
        b = beh.ball
        fs = controller.perception.world.ball.state
        return {
            "time_s": gt["time_s"],
            "trial": len(beh.log.results),
            "perceived_dist_mm": b.distance_mm if b.valid else None,
            "perceived_bearing_deg": math.degrees(b.bearing_rad) if b.valid else None,
            "true_dist_mm": true_dist,
            "true_bearing_deg": math.degrees(math.atan2(fy, fx)),
            "dist_error_mm": (b.distance_mm - true_dist) if b.valid else None,
            "last_seen_age_s": (gt["time_s"] - b.last_seen_s) if b.last_seen_s is not None else None,
            "true_gap_mm": fx - world.ball.radius_mm - world.contact.geometry.torso_front_mm,
            "true_lateral_mm": fy,
            "robot_speed_mm_s": gt["robot"]["vx_mm_s"] * c + gt["robot"]["vy_mm_s"] * s,
            "tilt1_deg": math.degrees(tilt1_rad),
            # the filter's relative ball velocity (robot frame) beside the true one
            "filter_vx_mm_s": fs.vx_mm_s,
            "true_rel_vx_mm_s": -(gt["robot"]["vx_mm_s"] * c + gt["robot"]["vy_mm_s"] * s),
            "state": controller.state_path,
        }


def trace_acquisition(policy: Mapping[str, float], *, gait: str, trials: int, seed: int,
                      oracle: bool = False, setup=None) -> list[dict]:
    """Run ``trials`` acquisition trials and return one trace record per trial (module doc);
    ``oracle``: with the true ball in place of the robot's estimate (diagnosis only); ``setup``:
    see :class:`CaptureObserver`."""
    obs = CaptureObserver(oracle, setup)
    sc = acquisition_scenario(gait=gait, trials=trials, policy=policy)
    report = run_scenario(sc, bus_url=f"local:trace{seed}", seed=seed, observer=obs)
    results = obs.controller.behavior.log.results
    events = obs.world.contact.events
    out = []
    for r in results:
        caps = [c for c in obs.captures if c["trial"] == r.index]
        evs = [e.to_dict() for e in events if r.start_s - 1e-9 <= e.time_s <= r.end_s + 1e-9]
        cap = caps[0] if caps else None
        first = evs[0] if evs else None
        after = [e for e in evs if cap is not None and e["time_s"] >= cap["time_s"] - 1e-9]
        before = [e for e in evs if cap is None or e["time_s"] < cap["time_s"] - 1e-9]
        out.append({
            "trial": r.index, "outcome": r.outcome, "truth": r.truth, "detail": r.detail,
            "capture": cap, "first_contact": first,
            "contacts_before_capture": before, "contacts_after_capture": after,
            "first_head_after_capture": next((e for e in after if e["part"].startswith(("chin", "head"))), None),
        })
    out_meta = {"report_trials": report.get("trials"), "captures": report.get("captures")}
    for o in out:
        o["run"] = out_meta
    return out


def failure_kind(t: Mapping) -> str:
    """One word for how a trial went, from ground truth's contacts (the trace's own taxonomy).

    ``captured``: the chin held the ball.  ``body_first``: a foot or the chest touched the ball
    before the capture began.  ``no_capture``: the capture never began (lost, timeout, stuck).
    Else by the head's first touch after the capture began: ``chin_pinch`` (dragged back, then
    not held), ``head_push_far``/``head_push_near`` (the head met the ball's side/back, at a gap
    beyond/within the pocket), ``chest_during_capture`` (the chest met it first), ``no_touch``.
    """
    truth = t["truth"] or t["outcome"]
    if truth == "captured" or t["outcome"] == "captured" and truth != "not_held":
        return "captured"
    before = t["contacts_before_capture"]
    if t["capture"] is None:
        return "body_first" if before else "no_capture"
    if before:
        return "body_first"
    after = t["contacts_after_capture"]
    if not after:
        return "no_touch"
    e = after[0]
    if e["part"] in ("chest", "foot"):
        return "chest_during_capture" if e["part"] == "chest" else "foot_during_capture"
    if e["part"] == "chin_pinch":
        return "chin_pinch"
    if e["part"] == "chin_capture":
        return "captured_then_lost"
    return "head_push_far" if e["gap_mm"] > 30.0 else "head_push_near"


def summarise(traces: list[dict]) -> dict:
    """Counts of :func:`failure_kind` and means of the capture-start and first-head-touch numbers."""
    kinds = Counter(failure_kind(t) for t in traces)

    def mean(vals):
        vals = [v for v in vals if v is not None and math.isfinite(v)]
        return round(sum(vals) / len(vals), 1) if vals else None

    caps = [t["capture"] for t in traces if t["capture"] is not None]
    heads = [t["first_head_after_capture"] for t in traces if t["first_head_after_capture"] is not None]
    return {
        "trials": len(traces),
        "captured": kinds.get("captured", 0),
        "kinds": dict(sorted(kinds.items())),
        "capture_start": {
            "perceived_dist_mm": mean(c["perceived_dist_mm"] for c in caps),
            "true_dist_mm": mean(c["true_dist_mm"] for c in caps),
            "dist_error_mm": mean(c["dist_error_mm"] for c in caps),
            "abs_dist_error_mm": mean(abs(c["dist_error_mm"]) if c["dist_error_mm"] is not None else None
                                      for c in caps),
            "true_gap_mm": mean(c["true_gap_mm"] for c in caps),
            "robot_speed_mm_s": mean(c["robot_speed_mm_s"] for c in caps),
            "last_seen_age_s": mean(c["last_seen_age_s"] for c in caps),
        },
        "first_head_touch": {
            "gap_mm": mean(e["gap_mm"] for e in heads),
            "lateral_abs_mm": mean(abs(e["lateral_mm"]) for e in heads),
            "normal_z": mean(e["normal_z"] for e in heads),
            "tilt1_deg": mean(e["tilt1_deg"] for e in heads),
            "tilt1_rate_deg_s": mean(e["tilt1_rate_deg_s"] for e in heads),
            "robot_speed_mm_s": mean(e["robot_speed_mm_s"] for e in heads),
            "dt_after_capture_s": mean(e["time_s"] - t["capture"]["time_s"]
                                       for t in traces if t["capture"] is not None
                                       for e in [t["first_head_after_capture"]] if e is not None),
        },
    }
