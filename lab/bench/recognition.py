"""``ers7 bench recognition``: seed 004 Table 3 -- what vision reports against what is truly in view,
on a fast gait and on a steady one.

Seed 004 §4.3: "the Aibo traversed the field while recording the objects that it saw"; Table 3
gives "the ratio of objects correctly and incorrectly classified", averaged over four runs, as
true positives 0.33 (fast gait) -> 0.46 (stable gait) and false positives 0.052 -> 0.028,
"statistically significant with p < 0.05".  Here every run is a ``gait-trial`` scenario
(``lab/scenarios/gait-trial.toml``, the seed 002/004 walk back and forth between two beacons)
with its gait replaced, the experimenter's random start on (the run's seed puts robot and ball
somewhere on the open field, the same places for both gaits: the runs are paired by seed) and
no traversal limit, for ``robot_time_s`` of robot time.

**What is counted.**  Per camera frame that vision recognised, per object of the field (the ball,
the four beacons, the two goals -- the classes :mod:`vision.recognise` reports), the truth channel
(``CameraRenderer.render(truth=True)``, read on the lab side by :class:`RecognitionLedger`) gives
the object's visible pixels, and the robot's :class:`runtime.perception.Perception` gives what
vision reported (by identity: ``ball``, a beacon's name, ``goal_<colour>``).  Each (frame, object)
pair is one of

* ``tp``: in view (>= ``min_visible_px`` visible pixels) and reported;
* ``fn``: in view and not reported;
* ``fp``: not in view at all (0 pixels) and reported -- a beacon read upside down (seed 004's
  "pink over yellow" broken by a rotated image) is an ``fp`` of the beacon named and an ``fn``
  of the one seen;
* ``tn``: not in view and not reported;
* ``partial`` / ``partial_reported``: 1 .. ``min_visible_px`` - 1 pixels, not / reported: too
  little to say either way, so in neither ratio (counted, so a reader sees how many).

**The ratios** (:func:`ratios`): ``tp_ratio = tp / (tp + fn)`` (the share of objects in view that
vision reported) and ``fp_ratio = fp / (fp + tn)`` (the share of objects out of view that vision
nevertheless reported), per object, per class (``ball``, ``beacons``, ``goals``) and ``overall``
(the pairs of every object pooled).  The paper is silent on both denominators; these are the
reading under which its two numbers are ratios of the same kind (neither sums with the other to
1) and under which its "39 % more true positives and 54 % fewer false positives" are the
ratios' own changes (0.46 / 0.33 = 1.39; 0.028 / 0.052 = 0.54 -- the paper's "54 % fewer" is
0.54 times as many).  Beside them, for a reader who reads the paper otherwise:
``false_share_of_reports = fp / (tp + fp + partial_reported)`` and ``fp_per_frame``.
``min_visible_px`` = 30 is ``ers7 bench vision``'s own "ball in view" (``vision.bench.MIN_BALL_PX``):
an object the recognisers' size gates (6 px a ball, 6 px a beacon band, 40 px a goal) could
take; an assumption (the seed counted with a person's eye), its range 6-100 px.  Only frames
captured while the behaviour walks with the gait under test (``gait/walk``) count in the table
(``counted = "walking"``); turning in place to find the next beacon is the same for both gaits.
``all`` frames are in the JSON too.

**Statistics.**  A run is the unit of replication (the seed's "averaged over four runs"): each
gait's figure is the mean of its runs' ratios with a t 95 % interval (df = runs - 1), and fast
against stable is an exact two-sided permutation test over the runs (:func:`learner.stats.permutation_test`:
all C(8, 4) = 70 splits; its smallest p is 0.029).  Frames of one run are not independent (one
object stays in view for seconds), so the frame-level two-proportion z-test on the pooled counts
is given beside it, marked as such, and is optimistic.

Outputs (``out``): one ``runs/<arm>-seed<N>.json`` a run (``resume`` skips the runs that have one
of the same configuration), ``summary.json`` and ``table3.md``, each written atomically, with the
command, robot time and wall time.  The gait is a parameter (:class:`GaitArm`: a shipped name, a
file or a :class:`runtime.motion.GaitParams`), so a stable-gait experiment reuses
:func:`measure_run` and :func:`summarise` with its own arms.
"""

from __future__ import annotations

import dataclasses
import json
import math
import multiprocessing as mp
import subprocess
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError
from ers7.files import atomic_write
from ers7.validation import check_integer, check_number, check_text
from lab.sim.scenario import GaitRef, Scenario, load_scenario, resolve_gait
from lab.sim.session import Observer, Session
from runtime.motion import FIG7_INITIAL, L1_GAITS, GaitParams

__all__ = ["GaitArm", "RecognitionConfig", "RecognitionLedger", "FrameRecord", "frame_outcomes", "tally",
           "ratios", "group_counts", "recognition_scenario", "measure_run", "summarise", "markdown",
           "bench_recognition", "SEED004_TABLE3", "OUTCOMES", "DEFAULT_MIN_VISIBLE_PX"]

#: seed 004 Table 3, the two rows (fast: the learned fast gait, 340 mm/s; stable: the learned
#: stable gait, 259 mm/s, seed 004 Table 2)
SEED004_TABLE3 = {"fast": {"tp_ratio": 0.33, "fp_ratio": 0.052}, "stable": {"tp_ratio": 0.46, "fp_ratio": 0.028}}
#: an object "in view": at least this many visible pixels (module docstring; assumption, 6-100)
DEFAULT_MIN_VISIBLE_PX = 30
#: what one (frame, object) pair can be (module docstring)
OUTCOMES = ("tp", "fn", "fp", "tn", "partial", "partial_reported")
#: the classes of the table: objects grouped by what vision reports them as
GROUPS = ("ball", "beacons", "goals")
#: the frame subsets counted: while walking with the gait (the table's), and every frame
SUBSETS = ("walking", "all")
#: the behaviour state whose frames the table counts (behaviors.gait_trial: the walk at the beacon)
WALK_STATE = "gait/walk"
SCENARIO_FILE = "gait-trial.toml"


def _group_of(name: str) -> str:
    if name == "ball":
        return "ball"
    if name.startswith("beacon"):
        return "beacons"
    if name.startswith("goal"):
        return "goals"
    raise ConfigError(f"object {name!r} is none of the table's classes ({', '.join(GROUPS)})")


@dataclass(frozen=True)
class GaitArm:
    """One row of the table: ``label`` (the JSON's key, a file-name part) and the ``gait`` walked
    (a shipped gait's name, a gait file, or the :class:`~runtime.motion.GaitParams`).  Raises
    ``ConfigError`` for a label that is not a plain word."""

    label: str
    gait: GaitRef

    def __post_init__(self) -> None:
        check_text("GaitArm", "label", self.label)
        if not self.label.replace("_", "").replace("-", "").isalnum():
            raise ConfigError(f"GaitArm.label = {self.label!r}: letters, digits, '-' and '_' only (a file name part)")

    def resolved(self) -> GaitParams:
        """The gait's parameters (a name or file read); raises ``ConfigError`` naming the file."""
        return resolve_gait(self.gait)

    def describe(self) -> str:
        return "a gait given as parameters" if isinstance(self.gait, GaitParams) else str(self.gait)


#: the seed's two rows, ours: the fast L1 gait A (``l1_a``) and the Fig 7 initial gait (slow and steady)
DEFAULT_ARMS = (GaitArm("fast", L1_GAITS[0]), GaitArm("stable", FIG7_INITIAL))


@dataclass(frozen=True)
class RecognitionConfig:
    """The experiment: ``arms`` (the first two are compared), ``runs`` per arm on seeds
    ``first_seed`` .. ``first_seed + runs - 1`` (the same seeds for every arm), ``robot_time_s``
    of robot time a run, ``min_visible_px`` (module docstring).  Raises ``ConfigError``."""

    arms: tuple[GaitArm, ...] = DEFAULT_ARMS
    runs: int = 4
    first_seed: int = 1
    robot_time_s: float = 120.0
    min_visible_px: int = DEFAULT_MIN_VISIBLE_PX

    def __post_init__(self) -> None:
        n = "RecognitionConfig"
        if not self.arms or not all(isinstance(a, GaitArm) for a in self.arms):
            raise ConfigError(f"{n}.arms = {self.arms!r}: need at least one GaitArm")
        labels = [a.label for a in self.arms]
        if len(set(labels)) != len(labels):
            raise ConfigError(f"{n}.arms: a label is used twice in {labels}")
        check_integer(n, "runs", self.runs, lo=1, hi=1000)
        check_integer(n, "first_seed", self.first_seed, lo=0, hi=2**31)
        check_number(n, "robot_time_s", self.robot_time_s, lo=0.0, hi=1e6, lo_open=True)
        check_integer(n, "min_visible_px", self.min_visible_px, lo=1, hi=208 * 160)

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(range(self.first_seed, self.first_seed + self.runs))


# --- counting ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FrameRecord:
    """One recognised frame: its sequence number, capture time (s), the behaviour's state when
    vision reported it, each object's visible pixels (truth) and the names vision reported."""

    seq: int
    t_s: float
    state: str
    visible_px: Mapping[str, int]
    reported: frozenset[str]
    roll_deg: float | None = None    # the image's true rotation about the optical axis (horizon tilt)
    blur_px: float | None = None     # the image's true motion over the exposure (the smear's length)

    @property
    def walking(self) -> bool:
        return self.state.endswith(WALK_STATE)


def reported_names(percepts) -> frozenset[str]:
    """The objects a :class:`vision.recognise.Percepts` reports, by the truth channel's names."""
    names = {b.name for b in percepts.beacons} | {f"goal_{g.colour}" for g in percepts.goals}
    if percepts.ball is not None:
        names.add("ball")
    return frozenset(names)


def frame_outcomes(visible_px: Mapping[str, int], reported: Iterable[str],
                   min_visible_px: int = DEFAULT_MIN_VISIBLE_PX) -> dict[str, str]:
    """Each object's outcome in one frame (:data:`OUTCOMES`, module docstring).

    >>> frame_outcomes({"ball": 120, "beacon_yellow_left": 0, "goal_yellow": 5}, {"ball", "beacon_yellow_left"})
    {'ball': 'tp', 'beacon_yellow_left': 'fp', 'goal_yellow': 'partial'}

    Raises ``ConfigError`` for a reported object the truth does not know (the two sides' field
    maps disagree) or a negative pixel count.
    """
    rep = set(reported)
    unknown = rep - set(visible_px)
    if unknown:
        raise ConfigError(f"vision reported {sorted(unknown)}, which the truth channel does not know "
                          f"(known: {sorted(visible_px)})")
    out = {}
    for name, px in visible_px.items():
        if px < 0:
            raise ConfigError(f"visible_px[{name!r}] = {px!r}: must be >= 0")
        seen = name in rep
        if px >= min_visible_px:
            out[name] = "tp" if seen else "fn"
        elif px == 0:
            out[name] = "fp" if seen else "tn"
        else:
            out[name] = "partial_reported" if seen else "partial"
    return out


def tally(frames: Iterable[FrameRecord], min_visible_px: int = DEFAULT_MIN_VISIBLE_PX) -> dict[str, Any]:
    """Per object, the count of each outcome over ``frames``, and the frame count:
    ``{"frames": n, "objects": {name: {outcome: count}}}``."""
    objects: dict[str, dict[str, int]] = {}
    n = 0
    for f in frames:
        n += 1
        for name, o in frame_outcomes(f.visible_px, f.reported, min_visible_px).items():
            c = objects.setdefault(name, dict.fromkeys(OUTCOMES, 0))
            c[o] += 1
    return {"frames": n, "objects": {k: objects[k] for k in sorted(objects)}}


def group_counts(objects: Mapping[str, Mapping[str, int]]) -> dict[str, dict[str, int]]:
    """Outcome counts per class (:data:`GROUPS`) and ``overall``, summed over the objects."""
    out = {g: dict.fromkeys(OUTCOMES, 0) for g in (*GROUPS, "overall")}
    for name, c in objects.items():
        for g in (_group_of(name), "overall"):
            for o in OUTCOMES:
                out[g][o] += int(c[o])
    return out


def ratios(c: Mapping[str, int], frames: int) -> dict[str, float | None]:
    """The ratios of one set of counts (module docstring); None where a denominator is 0.

    >>> ratios({"tp": 1, "fn": 3, "fp": 1, "tn": 19, "partial": 0, "partial_reported": 0}, frames=4)
    {'tp_ratio': 0.25, 'fp_ratio': 0.05, 'false_share_of_reports': 0.5, 'fp_per_frame': 0.25}
    """
    def share(a, b):
        return a / b if b else None

    return {"tp_ratio": share(c["tp"], c["tp"] + c["fn"]), "fp_ratio": share(c["fp"], c["fp"] + c["tn"]),
            "false_share_of_reports": share(c["fp"], c["tp"] + c["fp"] + c["partial_reported"]),
            "fp_per_frame": share(c["fp"], frames)}


# --- the observer --------------------------------------------------------------------------------


class _TruthTap:
    """The camera node, asked for the truth of every frame it renders (the image is the same:
    truth is computed from the object ids after the frame is made); keeps each frame's visible
    pixels per object by sequence number.  Everything else is the camera's."""

    def __init__(self, camera, keep: dict[int, dict[str, int]], motion: dict[int, tuple[float, float]]) -> None:
        self.camera, self._keep, self._motion = camera, keep, motion

    def __getattr__(self, name):
        return getattr(self.camera, name)

    def on_tick(self, tick, sim_time_us, world, measured_rad, truth: bool = False):
        out = self.camera.on_tick(tick, sim_time_us, world, measured_rad, True)
        for seq, _slot, _t_us in out:
            self._keep[int(seq)] = {k: int(t.visible_px) for k, t in self.camera.last.truth.items()}
            self._motion[int(seq)] = camera_motion(self.camera.last_pose, self.camera.last_blur_px)
        return out


def camera_motion(pose, blur_px) -> tuple[float, float]:
    """(roll, smear) of one frame: the angle (deg) of the image's horizontal axis out of the
    field's horizontal plane -- how far a vertical beacon leans in the image -- and the length
    (px) of the image motion over the exposure, what the renderer blurs the frame along."""
    horizontal_z = float(pose.rotation[2][1])  # column 1: the image's u axis in the field frame
    return math.degrees(math.asin(max(-1.0, min(1.0, horizontal_z)))), math.hypot(*blur_px)


class RecognitionLedger(Observer):
    """A session observer: per frame vision recognised, what it reported beside what was truly
    in view (:class:`FrameRecord`).  The truth is taken on the body's side of the camera
    (:class:`_TruthTap`) and the reports from the perception's listeners; both only read, and the
    truth never reaches the robot (a test checks the run is the same with and without this)."""

    def __init__(self) -> None:
        self.frames: list[FrameRecord] = []
        self.untruthed = 0  # frames recognised with no truth kept for them (none expected)
        self._truth: dict[int, dict[str, int]] = {}
        self._motion: dict[int, tuple[float, float]] = {}
        self._session = None

    def on_build(self, session) -> None:
        if session.camera is None:
            raise ConfigError(f"{session.scenario.origin}: the recognition ledger needs the robot's camera")
        perception = getattr(session.controller, "perception", None)
        if perception is None:
            raise ConfigError(f"{session.scenario.origin}: the recognition ledger needs a robot that sees")
        self._session = session
        session.camera = _TruthTap(session.camera, self._truth, self._motion)
        perception.listeners.append(self._heard)

    def _heard(self, seq: int, t_us: int, percepts) -> None:
        truth = self._truth.pop(int(seq), None)
        if truth is None:
            self.untruthed += 1
            return
        roll, blur = self._motion.pop(int(seq), (None, None))
        self.frames.append(FrameRecord(int(seq), t_us * 1e-6, self._session.controller.state_path, truth,
                                       reported_names(percepts), roll, blur))

    def on_end(self, session, report: dict) -> None:
        report["recognition_frames"] = len(self.frames)


# --- one run -------------------------------------------------------------------------------------


def recognition_scenario(gait: GaitRef, robot_time_s: float, *, base: Scenario | None = None) -> Scenario:
    """The run's scenario: ``base`` (default ``lab/scenarios/gait-trial.toml``) with ``gait``, the
    experimenter's random start, no traversal limit (the run lasts ``robot_time_s``)."""
    from lab.sim.scenario import SCENARIOS_DIR

    sc = base if base is not None else load_scenario(SCENARIOS_DIR / SCENARIO_FILE)
    gt = sc.settings.gait_trial
    from lab.sim.kinds.gait_trial import UNLIMITED_TRAVERSALS

    trial = dataclasses.replace(gt, gait=gait, config=dataclasses.replace(gt.config, traversals=UNLIMITED_TRAVERSALS))
    settings = dataclasses.replace(sc.settings, gait_trial=trial,
                                   experimenter=dataclasses.replace(sc.settings.experimenter, random_start=True))
    return dataclasses.replace(sc, settings=settings, max_robot_time_s=float(robot_time_s),
                               description=f"seed 004 Table 3: traverse the field, {robot_time_s:g} s")


def _config_key(arm: GaitArm, cfg: RecognitionConfig) -> dict:
    """What makes two runs of an arm the same experiment (a resumed run's file must match it)."""
    return {"gait": arm.resolved().as_dict(), "robot_time_s": cfg.robot_time_s,
            "min_visible_px": cfg.min_visible_px, "scenario": SCENARIO_FILE}


def measure_run(arm: GaitArm, seed: int, robot_time_s: float, min_visible_px: int = DEFAULT_MIN_VISIBLE_PX,
                *, scenario: Scenario | None = None, progress: bool = False, keep_frames: bool = False) -> dict:
    """One run: the scenario of :func:`recognition_scenario` (or ``scenario``, a gait-trial
    scenario of the caller's, its gait replaced) on ``arm``'s gait for ``robot_time_s``, seeded
    ``seed``; returns its counts per subset (``counts[subset] = tally``), the robot's traversals,
    robot and wall time, and with ``keep_frames`` the :class:`FrameRecord` list (``frames``, not
    JSON).  Raises ``ConfigError`` for a bad gait or scenario."""
    gait = arm.resolved()
    if scenario is None:
        sc = recognition_scenario(gait, robot_time_s)
    else:
        sc = dataclasses.replace(scenario, max_robot_time_s=float(robot_time_s))
    ledger = RecognitionLedger()
    observers: list[Observer] = [ledger]
    if progress:
        from lab.sim.progress import RunProgress

        observers.insert(0, RunProgress(sc.max_ticks, f"{arm.label} seed {seed}"))
    wall0 = time.perf_counter()
    bus = f"local:rec{arm.label[:4]}{int(seed) % 10**6}"  # a channel name is at most 15 characters
    with Session(sc, bus_url=bus, seed=seed, gait=gait, observers=observers) as s:
        report = s.run()
    frames = ledger.frames
    states: dict[str, int] = {}
    for f in frames:
        states[f.state] = states.get(f.state, 0) + 1
    out = {"arm": arm.label, "gait_ref": arm.describe(), "seed": int(seed),
           "config": {"gait": gait.as_dict(), "robot_time_s": float(robot_time_s),
                      "min_visible_px": int(min_visible_px), "scenario": SCENARIO_FILE},
           "counts": {"walking": tally((f for f in frames if f.walking), min_visible_px),
                      "all": tally(frames, min_visible_px)},
           "camera_motion": {"walking": motion_summary(f for f in frames if f.walking),
                             "all": motion_summary(frames)},
           "frames_by_state": dict(sorted(states.items())),
           "frames_rendered": report.get("camera", {}).get("frames"),
           "frames_recognised": report.get("perception", {}).get("frames_processed"),
           "frames_without_truth": ledger.untruthed,
           # the robot's own gait-trial figures: timed traversals, their speed, seed 004's stability measures
           "traversals": report.get("traversals"), "speed_mm_s": report.get("speed_mm_s"),
           "stability": {k: report.get(k) for k in ("accel_std_m_s2", "m_d", "m_theta")},
           "falls": report.get("falls"),
           "robot_time_s": report["robot_time_s"], "wall_time_s": round(time.perf_counter() - wall0, 3)}
    if keep_frames:
        out["frames"] = frames
    return out


def motion_summary(frames: Iterable[FrameRecord]) -> dict[str, float | None]:
    """How rotated and blurred the frames were (truth, :func:`camera_motion`): the mean |roll|
    and the roll's s.d. (deg), the mean and 90th-percentile smear (px), and the share of frames
    smeared over 2 px (a 6 px ball band's third)."""
    import numpy as np

    rows = [(f.roll_deg, f.blur_px) for f in frames if f.roll_deg is not None]
    if not rows:
        return {"frames": 0, "roll_abs_mean_deg": None, "roll_sd_deg": None, "blur_mean_px": None,
                "blur_p90_px": None, "blurred_share": None}
    roll, blur = (np.array(x, dtype=float) for x in zip(*rows))
    return {"frames": len(rows), "roll_abs_mean_deg": float(np.abs(roll).mean()), "roll_sd_deg": float(roll.std()),
            "blur_mean_px": float(blur.mean()), "blur_p90_px": float(np.percentile(blur, 90)),
            "blurred_share": float((blur > BLURRED_PX).mean())}


#: a frame smeared over this many pixels counts as blurred (a third of the recognisers' 6 px band gate; ours)
BLURRED_PX = 2.0
MOTION_KEYS = ("roll_abs_mean_deg", "roll_sd_deg", "blur_mean_px", "blur_p90_px", "blurred_share")


def _run_job(job: tuple) -> dict:
    """A pool's job: one (arm, seed) run (a top-level function, so a spawned worker can take it)."""
    from lab.process import one_core_per_robot

    one_core_per_robot()
    arm, seed, robot_time_s, min_px = job
    return measure_run(arm, seed, robot_time_s, min_px)


# --- the summary ---------------------------------------------------------------------------------


def _round(v, nd=4):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else round(float(v), nd)


def _arm_summary(runs: Sequence[dict], subset: str) -> dict:
    """Per class and overall: each run's ratios, their mean with a t 95 % interval, the pooled
    counts with Wilson 95 % intervals, and the counts."""
    from learner.stats import mean_ci, wilson_interval

    per_run = []
    pooled: dict[str, dict[str, int]] = {}
    frames = 0
    for r in runs:
        t = r["counts"][subset]
        frames += t["frames"]
        g = group_counts(t["objects"])
        per_run.append({k: ratios(c, t["frames"]) for k, c in g.items()})
        for k, c in g.items():
            acc = pooled.setdefault(k, dict.fromkeys(OUTCOMES, 0))
            for o in OUTCOMES:
                acc[o] += c[o]
    out: dict[str, Any] = {"runs": len(runs), "frames": frames, "seeds": [r["seed"] for r in runs]}
    for k in (*GROUPS, "overall"):
        row: dict[str, Any] = {"counts": pooled.get(k, dict.fromkeys(OUTCOMES, 0))}
        c = row["counts"]
        for ratio in ("tp_ratio", "fp_ratio", "false_share_of_reports", "fp_per_frame"):
            vals = [p[k][ratio] for p in per_run if p[k][ratio] is not None]
            m, lo, hi = mean_ci(vals) if vals else (None, None, None)
            row[ratio] = {"per_run": [_round(p[k][ratio]) for p in per_run], "mean": _round(m),
                          "t95": [_round(lo), _round(hi)]}
        for ratio, (k1, n1) in (("tp_ratio", (c["tp"], c["tp"] + c["fn"])), ("fp_ratio", (c["fp"], c["fp"] + c["tn"]))):
            pooled_r = k1 / n1 if n1 else None
            row[ratio]["pooled"] = _round(pooled_r)
            row[ratio]["pooled_wilson95"] = [_round(x) for x in wilson_interval(k1, n1)] if n1 else [None, None]
        out[k] = row
    return out


def _compare(a: dict, b: dict, runs_a: Sequence[dict], runs_b: Sequence[dict], subset: str) -> dict:
    """Arm a against arm b per class and ratio: the exact permutation test over runs, and the
    frame-level z-test on the pooled counts (optimistic: frames of a run are correlated)."""
    from learner.stats import permutation_test, two_proportion_z_test

    out = {}
    for k in (*GROUPS, "overall"):
        row = {}
        for ratio in ("tp_ratio", "fp_ratio"):
            va = [v for v in a[k][ratio]["per_run"] if v is not None]
            vb = [v for v in b[k][ratio]["per_run"] if v is not None]
            res: dict[str, Any] = {}
            if va and vb:
                p = permutation_test(va, vb)
                res.update({"difference": _round(p.mean_difference), "permutation_p": _round(p.p_value),
                            "permutation_splits": p.splits})
                ma, mb = a[k][ratio]["mean"], b[k][ratio]["mean"]
                res["ratio_b_over_a"] = _round(mb / ma, 3) if ma else None
            ca, cb = a[k]["counts"], b[k]["counts"]
            num, den = ("tp", ("tp", "fn")) if ratio == "tp_ratio" else ("fp", ("fp", "tn"))
            na, nb = ca[den[0]] + ca[den[1]], cb[den[0]] + cb[den[1]]
            if na and nb:
                z, pz = two_proportion_z_test(ca[num], na, cb[num], nb)
                res.update({"frame_z": _round(z, 3), "frame_z_p": _round(pz, 6)})
            row[ratio] = res
        out[k] = row
    return out


def summarise(runs: Sequence[dict], arms: Sequence[GaitArm], *, subset: str = "walking") -> dict:
    """The table from per-run results (:func:`measure_run`'s): per arm :func:`_arm_summary`, and
    the first two arms compared.  Raises ``ConfigError`` for an unknown subset."""
    check_text("summarise", "subset", subset, choices=SUBSETS)
    by_arm = {a.label: sorted((r for r in runs if r["arm"] == a.label), key=lambda r: r["seed"]) for a in arms}
    out: dict[str, Any] = {"subset": subset, "arms": {k: _arm_summary(v, subset) for k, v in by_arm.items() if v}}
    for k, v in by_arm.items():
        if v:
            out["arms"][k]["shake"] = _shake_summary(v, subset)
    if len(arms) >= 2 and all(by_arm[a.label] for a in arms[:2]):
        a, b = arms[0].label, arms[1].label
        out["comparison"] = {"a": a, "b": b, **_compare(out["arms"][a], out["arms"][b], by_arm[a], by_arm[b], subset)}
        out["comparison"]["shake"] = _shake_compare(out["arms"][a]["shake"], out["arms"][b]["shake"])
    return out


#: the robot's own figures of a run beside the camera's truth: its vision-timed speed and seed 004's measures
ROBOT_KEYS = ("speed_mm_s", "accel_std_m_s2", "m_d", "m_theta")


def _run_shake(r: Mapping[str, Any], subset: str) -> dict[str, float | None]:
    m = (r.get("camera_motion") or {}).get(subset) or {}
    st = r.get("stability") or {}
    return {**{k: m.get(k) for k in MOTION_KEYS}, "speed_mm_s": r.get("speed_mm_s"),
            **{k: st.get(k) for k in ROBOT_KEYS[1:]}}


def _shake_summary(runs: Sequence[dict], subset: str) -> dict:
    """Per measure (:data:`MOTION_KEYS`, the camera's truth; :data:`ROBOT_KEYS`, the robot's own):
    each run's value and their mean with a t 95 % interval (runs made before the camera's motion
    was kept have none)."""
    from learner.stats import mean_ci

    per_run = [_run_shake(r, subset) for r in runs]
    out = {}
    for k in (*MOTION_KEYS, *ROBOT_KEYS):
        vals = [p[k] for p in per_run if p[k] is not None]
        m, lo, hi = mean_ci(vals) if vals else (None, None, None)
        out[k] = {"per_run": [_round(p[k]) for p in per_run], "mean": _round(m), "t95": [_round(lo), _round(hi)]}
    return out


def _shake_compare(a: Mapping[str, Any], b: Mapping[str, Any]) -> dict:
    """Arm a against arm b on every shake measure: the exact permutation test over runs."""
    from learner.stats import permutation_test

    out = {}
    for k in (*MOTION_KEYS, *ROBOT_KEYS):
        va = [v for v in a[k]["per_run"] if v is not None]
        vb = [v for v in b[k]["per_run"] if v is not None]
        if va and vb:
            p = permutation_test(va, vb)
            out[k] = {"difference": _round(p.mean_difference), "permutation_p": _round(p.p_value)}
    return out


def _fmt(v, nd=3) -> str:
    return "n/a" if v is None else f"{v:.{nd}f}"


def _cell(r: dict, nd=3) -> str:
    lo, hi = r["t95"]
    band = f" [{_fmt(lo, nd)}, {_fmt(hi, nd)}]" if lo is not None else ""
    return f"{_fmt(r['mean'], nd)}{band}"


def markdown(result: dict) -> str:
    """``table3.md``: seed 004's Table 3 beside ours, the tests, then the classes."""
    cfg, s = result["config"], result["summary"]["walking"]
    arms = [a["label"] for a in cfg["arms"]]
    lines = ["# Seed 004 Table 3: objects recognised on a fast and a steady gait", "",
             f"Command: `{result['command']}`  ", f"Robot time {result['robot_time_s']:.1f} s over "
             f"{result['runs_done']} runs, wall time {result['wall_time_s']:.1f} s; commit {result.get('commit')}.  ",
             f"{cfg['runs']} runs a gait (seeds {cfg['seeds'][0]}-{cfg['seeds'][-1]}, {cfg['robot_time_s']:g} s of "
             f"robot time each), frames while walking; an object is in view with >= {cfg['min_visible_px']} "
             "visible px. "
             "Ours: mean of the runs [t 95 %]. Definitions: lab/bench/recognition.py, docs/REPRODUCTION.md.", "",
             "| gait | TP ratio, seed 004 | TP ratio, ours | FP ratio, seed 004 | FP ratio, ours | frames |",
             "|---|---|---|---|---|---|"]
    for label, a in zip(arms, cfg["arms"]):
        row = s["arms"].get(label)
        seed = SEED004_TABLE3.get(label, {})
        if row is None:
            continue
        o = row["overall"]
        lines.append(f"| {label} ({a['gait']}) | {_fmt(seed.get('tp_ratio'), 2)} | {_cell(o['tp_ratio'])} | "
                     f"{_fmt(seed.get('fp_ratio'), 3)} | {_cell(o['fp_ratio'], 4)} | {row['frames']} |")
    comp = s.get("comparison")
    if comp:
        o = comp["overall"]
        lines.append(f"| {comp['b']} / {comp['a']} | 1.39 | {_fmt(o['tp_ratio'].get('ratio_b_over_a'), 2)} | 0.54 | "
                     f"{_fmt(o['fp_ratio'].get('ratio_b_over_a'), 2)} | |")
        lines.append(f"| p, {comp['a']} vs {comp['b']} | < 0.05 | {_fmt(o['tp_ratio'].get('permutation_p'), 3)} "
                     f"(exact permutation over runs) | < 0.05 | {_fmt(o['fp_ratio'].get('permutation_p'), 3)} | |")
    lines += ["", "Per class (frames while walking): TP ratio / FP ratio, mean of runs [t 95 %]; p: exact permutation "
              "test over runs (frame-level z-test p, optimistic, in brackets).", "",
              "| class | " + " | ".join(f"{a} TP | {a} FP" for a in arms) + " | p TP | p FP |",
              "|---|" + "---|---|" * len(arms) + "---|---|"]
    for k in (*GROUPS, "overall"):
        cells = []
        for label in arms:
            row = s["arms"].get(label)
            cells += ([_cell(row[k]["tp_ratio"]), _cell(row[k]["fp_ratio"], 4)] if row else ["", ""])
        ps = []
        for ratio in ("tp_ratio", "fp_ratio"):
            c = comp[k][ratio] if comp else {}
            ps.append(f"{_fmt(c.get('permutation_p'), 3)} ({_fmt(c.get('frame_z_p'), 4)})")
        lines.append(f"| {k} | " + " | ".join(cells) + " | " + " | ".join(ps) + " |")
    shake_names = {"roll_abs_mean_deg": "image roll, mean absolute deg (truth)", "roll_sd_deg": "image roll, s.d. deg (truth)",
                   "blur_mean_px": "smear over the exposure, mean px (truth)",
                   "blur_p90_px": "smear, 90th percentile px (truth)",
                   "blurred_share": f"frames smeared over {BLURRED_PX:g} px (truth)",
                   "speed_mm_s": "speed, robot's clock mm/s", "accel_std_m_s2": "accelerometer s.d. m/s² (robot)",
                   "m_d": "M_d, centroid offset / half-diagonal (robot)", "m_theta": "M_θ, slope error / 90° (robot)"}
    if all("shake" in (s["arms"].get(a) or {}) for a in arms):
        lines += ["", "How shaken the frames were (the camera's truth) and the robot's own measures, frames while "
                  "walking: mean of the runs [t 95 %]; p: exact permutation test over runs.", "",
                  "| measure | " + " | ".join(arms) + " | p |", "|---|" + "---|" * len(arms) + "---|"]
        for k, label in shake_names.items():
            cells = [_cell(s["arms"][a]["shake"][k], 3) for a in arms]
            pk = (comp or {}).get("shake", {}).get(k, {}).get("permutation_p")
            lines.append(f"| {label} | " + " | ".join(cells) + f" | {_fmt(pk, 3)} |")
    lines += ["", "Counts per class, runs pooled (tp / fn / fp / tn / partial / partial reported):", ""]
    for label in arms:
        row = s["arms"].get(label)
        if row is None:
            continue
        lines.append(f"* {label}: " + "; ".join(f"{k} " + " / ".join(str(row[k]["counts"][o]) for o in OUTCOMES)
                                               for k in (*GROUPS, "overall")))
    return "\n".join(lines) + "\n"


# --- the experiment ------------------------------------------------------------------------------


def _commit() -> str | None:
    """The code's commit (``-dirty``: with uncommitted changes), or None outside a git checkout."""
    try:
        r = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=7"], cwd=Path(__file__).resolve().parent,
                           capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None


def _run_path(out: Path, arm: GaitArm, seed: int) -> Path:
    return out / "runs" / f"{arm.label}-seed{seed}.json"


def _load_done(path: Path, key: dict) -> dict | None:
    """A finished run's result from ``path`` if it is this configuration's; raises ``ConfigError``
    for a file of another configuration or one that does not read (never silently mixed in)."""
    if not path.exists():
        return None
    try:
        r = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ConfigError(f"--resume: {path} does not read ({e}); remove it to run it again") from e
    theirs = r.get("config") if isinstance(r.get("config"), dict) else {}
    differ = sorted(k for k in {*key, *theirs} if key.get(k) != theirs.get(k))
    if differ:
        raise ConfigError(f"--resume: {path} is a run of another configuration (it differs in "
                          f"{', '.join(differ)}); use another --out or remove it")
    return r


def bench_recognition(config: RecognitionConfig = RecognitionConfig(), *, out: str | Path | None = None,
                      resume: bool = False, robots: int = 1, progress: bool = True, command: str = "") -> dict:
    """Run the experiment (module docstring): every (arm, seed) run, on ``robots`` processes (the
    result does not depend on how many); with ``out``, each run's file as it finishes and the
    summary and table at the end; ``resume`` keeps the runs already in ``out``.  Returns the
    result (``summary``, ``runs``, robot and wall time, ``command``).  Raises ``ConfigError``."""
    check_integer("bench_recognition", "robots", robots, lo=1, hi=64)
    if resume and out is None:
        raise ConfigError("resume needs an output folder (--out) holding the runs to keep")
    outp = Path(out) if out is not None else None
    if outp is not None:
        (outp / "runs").mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    jobs, done = [], []
    for arm in config.arms:
        key = _config_key(arm, config)  # reads the gait: a bad one fails here, before any run
        for seed in config.seeds:
            r = _load_done(_run_path(outp, arm, seed), key) if resume else None
            if r is not None:
                done.append(r)
            else:
                jobs.append((arm, seed, config.robot_time_s, config.min_visible_px))
    from lab.sim.progress import bar

    shown = bar(len(jobs) + len(done), "seed 004 Table 3", unit="run", enabled=None if progress else False)
    shown.update(len(done))
    fresh = []

    def keep(r: dict, arm: GaitArm) -> None:
        if outp is not None:
            atomic_write(_run_path(outp, arm, r["seed"]), json.dumps(r, sort_keys=True, indent=1) + "\n")
        fresh.append(r)
        shown.update(1)

    try:
        if robots == 1 or len(jobs) <= 1:
            inner = progress and shown.disable is False
            for job in jobs:
                keep(measure_run(*job, progress=inner), job[0])
        else:
            with ProcessPoolExecutor(max_workers=min(robots, len(jobs)), mp_context=mp.get_context("spawn")) as pool:
                for job, r in zip(jobs, pool.map(_run_job, jobs)):
                    keep(r, job[0])
    finally:
        shown.close()
    order = {(a.label, s): i for i, (a, s) in enumerate((a, s) for a in config.arms for s in config.seeds)}
    runs = sorted(done + fresh, key=lambda r: order[(r["arm"], r["seed"])])
    result = {
        "command": command,
        "commit": _commit(),
        "config": {"arms": [{"label": a.label, "gait": a.describe()} for a in config.arms], "runs": config.runs,
                   "seeds": list(config.seeds), "robot_time_s": config.robot_time_s,
                   "min_visible_px": config.min_visible_px, "scenario": SCENARIO_FILE},
        "seed004_table3": SEED004_TABLE3,
        "summary": {subset: summarise(runs, config.arms, subset=subset) for subset in SUBSETS},
        "runs_done": len(runs), "runs_resumed": len(done),
        "robot_time_s": round(sum(r["robot_time_s"] for r in runs), 3),
        "robot_time_s_this_call": round(sum(r["robot_time_s"] for r in fresh), 3),
        "wall_time_s": round(time.perf_counter() - wall0, 3),
        "runs": [{k: v for k, v in r.items() if k != "frames"} for r in runs],
    }
    if outp is not None:
        atomic_write(outp / "summary.json", json.dumps(result, sort_keys=True, indent=1) + "\n")
        atomic_write(outp / "table3.md", markdown(result))
    return result
