"""The robot's policy spaces, registered with the learner when this module is imported.

* :data:`GAIT_12D` (``gait12``) -- seed 002 Fig 7 (fast trot, half-elliptical loci),
* :data:`ACQUISITION_4D` (``acquisition4``) -- seed 001 Table I (ball acquisition, chest IR),
* :data:`ACQUISITION_5D` (``acquisition5``) -- seed 000 Tables 2/3 (chin pinch, adds
  ``turn_cutoff``),
* :data:`STABLE_GAIT_15D` (``stable_gait15``) -- seed 004 §3.1 (stable gait with compensatory
  head motion), and :data:`STABLE_GAIT_11D` (``stable_gait11``), its eleven leg parameters (§4.1,
  no head motion).

They live up here, beside the robot tasks (:mod:`lab.experiments.tasks`, which imports this module), because
the learner knows nothing of the robot; :func:`learner.space.get_space` finds them by name once
this module is imported -- in a worker process too, since a worker imports the task factory's
module, and that module imports this one.

Departures from the papers: the seeds give no bounds, so every bound here is ours (chosen wide
enough to contain every learned value the seeds report); seed 002 gives its lengths and the skew
multiplier in cm, we store mm (values ×10) because the project's gait layer is in mm, and
``gait12`` has exactly the gait engine's units, bounds and ε.

>>> s = ACQUISITION_4D
>>> s.to_dict(s.clamp(s.initial + 10 * s.epsilon))["slowdown_factor"]
1.0
"""

from __future__ import annotations

from collections.abc import Sequence

from behaviors.acquisition_policy import SEED000_INITIAL, AcquisitionPolicy4
from learner.space import Param, PolicySpace, register_space

_SEED001 = AcquisitionPolicy4.seed001_initial()  # seed 001 Table II, "Initial"

__all__ = ["GAIT_12D", "ACQUISITION_4D", "ACQUISITION_5D", "STABLE_GAIT_15D", "STABLE_GAIT_11D", "ROBOT_SPACES"]


def _space(name: str, description: str, rows: Sequence[tuple]) -> PolicySpace:
    return PolicySpace(name, tuple(Param(*r) for r in rows), description)


#: Seed 002 Fig 7: initial values and ε; the cm values (lengths, heights and the skew multiplier)
#: ×10 in mm, the times and the fraction as printed.  Units, bounds and ε are the gait engine's
#: (``runtime.motion.PARAM_BOUNDS``: bounds ours), so a policy is a gait as it stands;
#: ``tests/lab/test_tasks_units.py`` checks they agree.
GAIT_12D = _space(
    "gait12",
    "Fast trot, 12 parameters (seed 002 Fig 7; lengths in mm, skew in mm/deg, time in s)",
    [
        # name, unit, lower, upper, epsilon, initial
        ("front_locus_height_mm", "mm", 0.0, 80.0, 3.5, 42.0),
        ("front_locus_x_mm", "mm", -30.0, 60.0, 3.5, 28.0),
        ("front_locus_y_mm", "mm", -20.0, 100.0, 3.5, 49.0),
        ("rear_locus_height_mm", "mm", 0.0, 90.0, 3.5, 56.0),
        ("rear_locus_x_mm", "mm", -30.0, 60.0, 3.5, 0.0),
        ("rear_locus_y_mm", "mm", -90.0, 30.0, 3.5, -28.0),
        ("locus_length_mm", "mm", 0.0, 120.0, 3.5, 48.93),
        # mm of sideways stroke per degree of requested heading: Fig 7's 0.035 cm (ε 0.175 cm) ×10
        ("locus_skew_multiplier", "mm/deg", -3.5, 3.5, 1.75, 0.35),
        ("front_body_height_mm", "mm", 40.0, 145.0, 3.5, 77.0),
        ("rear_body_height_mm", "mm", 40.0, 148.0, 3.5, 112.0),
        ("locus_time_s", "s", 0.2, 2.0, 0.016, 0.704),
        ("ground_fraction", "fraction", 0.1, 0.9, 0.05, 0.5),
    ],
)

#: Seed 001 Table I and §V: t = 8, η = 1, start policy 200, 0.7, 15, 110.
ACQUISITION_4D = _space(
    "acquisition4",
    "Ball acquisition with the chest IR, 4 parameters (seed 001 Table I)",
    [
        ("slowdown_dist_mm", "mm", 0.0, 1000.0, 20.0, _SEED001.slowdown_dist_mm),
        ("slowdown_factor", "1", 0.0, 1.0, 0.5, _SEED001.slowdown_factor),
        ("capture_angle_deg", "deg", 0.0, 90.0, 5.0, _SEED001.capture_angle_deg),
        ("capture_dist_mm", "mm", 0.0, 400.0, 20.0, _SEED001.capture_dist_mm),
    ],
)

#: Seed 000 Tables 2 and 3: t = 8, η = 2, start policy 200, 0.8, 15, 110, 90 (SEED000_INITIAL).
ACQUISITION_5D = _space(
    "acquisition5",
    "Chin pinch with the head-tilt sensor, 5 parameters (seed 000 Tables 2-3)",
    [
        ("slowdown_dist_mm", "mm", 0.0, 1000.0, 10.0, SEED000_INITIAL.slowdown_dist_mm),
        ("slowdown_factor", "1", 0.0, 1.0, 0.1, SEED000_INITIAL.slowdown_factor),
        ("capture_angle_deg", "deg", 0.0, 90.0, 5.0, SEED000_INITIAL.capture_angle_deg),
        ("capture_dist_mm", "mm", 0.0, 400.0, 10.0, SEED000_INITIAL.capture_dist_mm),
        ("turn_cutoff_deg", "deg", 0.0, 180.0, 10.0, SEED000_INITIAL.turn_cutoff_deg),
    ],
)

#: Seed 004 §3.1: the 12-D gait without the skew multiplier plus four head parameters. Seed 004
#: states neither ε nor units for its Table 2 (its values are on another scale), so the eleven leg
#: parameters reuse seed 002's start values, units and ε; the head start values, ε and increment
#: bounds are ours; the ±10° limits are the paper's.
STABLE_GAIT_15D = _space(
    "stable_gait15",
    "Stable gait with compensatory head motion, 15 parameters (seed 004 §3.1)",
    [p for p in ((q.name, q.unit, q.lower, q.upper, q.epsilon, q.initial) for q in GAIT_12D.params)
     if p[0] != "locus_skew_multiplier"]
    + [
        ("head_tilt_limit_deg", "deg", -10.0, 10.0, 1.0, 5.0),
        ("head_tilt_increment_deg", "deg/step", 0.0, 5.0, 0.25, 1.0),
        ("head_pan_limit_deg", "deg", -10.0, 10.0, 1.0, 5.0),
        ("head_pan_increment_deg", "deg/step", 0.0, 5.0, 0.25, 1.0),
    ],
)

#: Seed 004 §4.1's first experiment, without head motion: the 15-D space's eleven leg parameters.
STABLE_GAIT_11D = _space(
    "stable_gait11",
    "Stable gait without head motion, the 11 leg parameters of seed 004 §3.1",
    [(q.name, q.unit, q.lower, q.upper, q.epsilon, q.initial) for q in STABLE_GAIT_15D.params[:11]],
)

#: every robot space, registered with the learner below
ROBOT_SPACES = (GAIT_12D, ACQUISITION_4D, ACQUISITION_5D, STABLE_GAIT_15D, STABLE_GAIT_11D)
for _each in ROBOT_SPACES:
    register_space(_each)
