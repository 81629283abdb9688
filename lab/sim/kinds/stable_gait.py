"""The ``stable-gait`` kind: seed 004's fast-and-stable objective on the vision-timed gait trial.

The walk is the ``gait-trial`` kind's (:mod:`lab.sim.kinds.gait_trial`: back and forth between
two beacons, the robot timing itself by vision and measuring seed 004's stability from its own
sensors; with the trial's head values, sweeping seed 004's compensatory ellipse,
:mod:`behaviors.head_compensation`).  This kind adds the ``[objective]`` table and scores each
traversal with seed 004's Eq. 1,

    F = 1 - (W_t M_t + W_a M_a + W_d M_d + W_θ M_θ),  the weights summing to 1,

on the robot's own figures.  **Normalisation** (seed 004 says "normalized" and plots each M in
[0, 1], but gives no scales; ours, argued, not fitted): each M is its measure over that measure's
whole possible range, so it lies in [0, 1] on every gait:

* M_t = traversal time / ``traversal_timeout_s`` (40 s: the longest a traversal may take and still be timed);
* M_a = accelerometer s.d. (the mean of the three axes') / 2 g: the ERS-7's accelerometers read
  ±2 g (``fieldsim.sensors``), so no s.d. of their readings exceeds 2 g;
* M_d = landmark centroid distance from the image centre / the image's half-diagonal (132 px);
* M_θ = |landmark slope - 90°| / 90°.

A consequence, stated here rather than found later: on the gaits seen so far M_t is 0.1-0.35 and
M_a 0.1-0.2, while M_d is about 0.05 and M_θ about 0.02, so time and acceleration carry most of
F's differences.  A traversal the robot did not time (fallen, lost, timed out) scores every M = 1
(F = 0), as the gait trial counts it 0 mm/s.  The score of a trial is the mean F of its
``traversals``.  ``objective_truth`` is the same with the experimenter's stopwatch for the time
(the course's length at the true speed over the clocked interval); it is recorded, never scored.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ers7.errors import ConfigError
from ers7.validation import Number, Table, check_fields, located
from lab.sim.kinds.acquire import EXPERIMENTER_KEYS
from lab.sim.kinds.gait_trial import GAIT_TRIAL_KEYS, UNLIMITED_TRAVERSALS, GaitTrial, GaitTrialKind
from fieldsim.drivers import ExperimenterSettings

#: standard gravity (m/s²), for the accelerometers' ±2 g range
G_M_S2 = 9.80665
#: seed 004 §4.1's two weightings (W_t, W_a, W_d, W_θ): "parameterization 1" weights speed slightly
#: more than stability, "parameterization 2" weights all four more evenly
SEED004_WEIGHTS = {"p1": (0.4, 0.1, 0.4, 0.1), "p2": (0.3, 0.3, 0.2, 0.2)}
COMPONENTS = ("m_t", "m_a", "m_d", "m_theta")


@dataclass(frozen=True)
class StabilityObjective:
    """Seed 004's Eq. 1 (module docstring): the weights, and the accelerometers' range (m/s²)
    that normalises M_a.  Raises ``ConfigError`` naming a weight outside [0, 1] or weights that
    do not sum to 1 (the seed's constraint)."""

    w_t: float = 0.3
    w_a: float = 0.3
    w_d: float = 0.2
    w_theta: float = 0.2
    accel_range_m_s2: float = 2.0 * G_M_S2

    def __post_init__(self) -> None:
        check_fields(self, ("w_t", "w_a", "w_d", "w_theta"), lo=0.0, hi=1.0)
        check_fields(self, ("accel_range_m_s2",), lo=0.0, hi=1e3, lo_open=True)
        total = self.w_t + self.w_a + self.w_d + self.w_theta
        if abs(total - 1.0) > 1e-9:
            raise ConfigError(f"StabilityObjective: the weights (w_t, w_a, w_d, w_theta) = "
                              f"{self.weights} sum to {total:g}; seed 004 constrains them to sum to 1")

    @classmethod
    def of(cls, weights: Sequence[float] | str) -> StabilityObjective:
        """From four weights or a seed 004 weighting's name (``p1``, ``p2``)."""
        if isinstance(weights, str):
            if weights not in SEED004_WEIGHTS:
                raise ConfigError(f"weights = {weights!r}: a seed 004 weighting is one of {', '.join(SEED004_WEIGHTS)}")
            weights = SEED004_WEIGHTS[weights]
        w = list(weights)
        if len(w) != 4:
            raise ConfigError(f"weights = {weights!r}: need four (W_t, W_a, W_d, W_theta)")
        return cls(*(float(x) for x in w))

    @property
    def weights(self) -> tuple[float, float, float, float]:
        return (self.w_t, self.w_a, self.w_d, self.w_theta)

    def components(self, traversal: Mapping[str, Any], timeout_s: float, *, truth: bool = False) -> dict[str, float]:
        """The four M of one traversal (a :class:`behaviors.gait_trial.Traversal` dict), each
        clipped to [0, 1]; with ``truth`` M_t from the stopwatch's speed.  A measure the robot
        could not take (no landmark frame) is 1, the worst."""
        def unit(x):
            return 1.0 if x is None or not math.isfinite(x) else min(1.0, max(0.0, float(x)))

        if truth:
            v = traversal.get("truth_speed_mm_s")
            time_s = traversal["course_mm"] / v if v else None
        else:
            time_s = traversal.get("time_s")
        return {"m_t": unit(None if time_s is None else time_s / timeout_s),
                "m_a": unit(traversal.get("accel_std_m_s2") / self.accel_range_m_s2
                            if traversal.get("accel_std_m_s2") is not None else None),
                "m_d": unit(traversal.get("m_d")), "m_theta": unit(traversal.get("m_theta"))}

    def value(self, m: Mapping[str, float]) -> float:
        """F of one set of components."""
        return 1.0 - sum(w * m[k] for w, k in zip(self.weights, COMPONENTS))

    def score(self, traversals: Sequence[Mapping[str, Any]], n: int, timeout_s: float,
              *, truth: bool = False) -> tuple[float, dict[str, float]]:
        """(mean F, mean components) over ``n`` traversals: the first ``n`` of ``traversals``,
        each missing one scoring every M = 1 (F = 0)."""
        rows = [self.components(t, timeout_s, truth=truth) for t in list(traversals)[:n]]
        rows += [dict.fromkeys(COMPONENTS, 1.0)] * (n - len(rows))
        mean = {k: sum(r[k] for r in rows) / n for k in COMPONENTS}
        return sum(self.value(r) for r in rows) / n, mean


OBJECTIVE_KEYS = {k: Number(0.0, 1.0) for k in ("w_t", "w_a", "w_d", "w_theta")}
OBJECTIVE_KEYS["accel_range_m_s2"] = Number(0.0, 1e3, lo_open=True)


@dataclass(frozen=True)
class StableGaitSettings:
    """A stable-gait scenario's tables: the gait trial's two, and ``[objective]``."""

    gait_trial: GaitTrial = GaitTrial()
    experimenter: ExperimenterSettings = ExperimenterSettings()
    objective: StabilityObjective = StabilityObjective()


class StableGaitKind(GaitTrialKind):
    name = "stable-gait"
    settings_type = StableGaitSettings
    tables = {"gait_trial": Table(GAIT_TRIAL_KEYS), "experimenter": Table(EXPERIMENTER_KEYS),
              "objective": Table(OBJECTIVE_KEYS)}

    def read(self, data, where) -> StableGaitSettings:
        base = super().read(data, where)
        with located(where.sub("objective")):
            objective = StabilityObjective(**data.get("objective", {}))
        return StableGaitSettings(base.gait_trial, base.experimenter, objective)

    def to_tables(self, settings: StableGaitSettings) -> dict:
        out = super().to_tables(settings)
        out["objective"] = dataclasses.asdict(settings.objective)
        return out

    def complete_report(self, report, driver, scenario) -> None:
        super().complete_report(report, driver, scenario)  # the stopwatch's speed beside each traversal
        s = scenario.settings
        obj, cfg = s.objective, s.gait_trial.config
        rs = report.get("results") or []
        n = max(cfg.traversals, len(rs)) if cfg.traversals < UNLIMITED_TRAVERSALS else max(1, len(rs))
        report["objective"], report["components"] = obj.score(rs, n, cfg.traversal_timeout_s)
        report["objective_truth"], report["components_truth"] = obj.score(rs, n, cfg.traversal_timeout_s, truth=True)
        for r in rs:
            r["components"] = obj.components(r, cfg.traversal_timeout_s)
            r["objective"] = obj.value(r["components"])

    def headline(self, report) -> str:
        f = report.get("objective")
        return f"stable-gait: F = {f:.3f} over {len(report.get('results') or [])} traversals timed by vision" \
            if f is not None else "stable-gait: no objective"


KIND = StableGaitKind()
