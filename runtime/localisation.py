"""Where the robot is on the field: Monte Carlo localisation from leg odometry and landmark sightings.

A particle filter over the robot's field pose (x, y mm, heading rad; field frame of
:mod:`runtime.field_map`), as UT Austin Villa ran on the ERS-7 (Sridharan, Kuhlmann & Stone,
"Practical vision-based Monte Carlo localization on a legged robot", ICRA 2005): particles move
with odometry plus noise, are weighted by how well each beacon or goal sighting fits the map,
and resampled when their weights grow uneven; when a beacon sighting fits the belief badly, a
share of the particles is redrawn from the sighting itself (sensor resetting, Lenser & Veloso's
method from the same league, 2000), which is how the filter finds itself from nothing and
recovers from a wrong belief.

* **Odometry** (:class:`LegOdometry`): from the *measured* leg joints and paw switches, never
  ground truth.  Each 8 ms sample, the feet (forward kinematics) are put in the ground-aligned
  frame (the body's attitude from the plane through the feet); the feet whose paws are pressed
  in both samples are taken to stay put on the carpet, so the body moved by the rigid motion
  that carries them back (least squares; one foot gives translation only).  When no foot stayed
  down over a sample (the trot's change of diagonal) the body coasts: it keeps its last motion.
  Slip and a wall that stops the body are what the odometry noise is for.
* **Sightings**: beacons by distance and bearing, goals by bearing only (a goal's distance is
  measured where its colour meets the carpet, which the end wall often hides).  Each likelihood
  has a floor (``outlier_floor``) so one misread percept cannot wipe out the belief, and while
  the filter is confident a sighting far outside what the belief predicts (beyond ``gate_sd``
  standard deviations of sighting and belief together) is not fused at all: a fast turn blurs a
  beacon so that its band reads as a goal, or its bands pair wrongly, frame after frame, and the
  floor alone would let a run of such frames drag the belief away.  ``gate_patience``
  consecutive rejected beacon sightings say the belief itself is wrong (the robot was moved,
  or slipped): the next one is fused and may reset it.  Sensor resetting (below) redraws
  particles only while the filter is not confident or after such a run, so one odd sighting
  that passes the gate moves a confident belief only as far as its weight does.
* **Confidence**: :meth:`Localiser.pose` returns the weighted mean pose when the particles'
  position spread (the root of the summed x and y variances) is at most
  ``confident_position_sd_mm`` *and* their heading spread (circular standard deviation) is at
  most ``confident_heading_sd_rad``; otherwise None.  With no sighting yet the particles are
  spread over the whole field, so the answer is None; without sightings, odometry noise widens
  the spread until it is None again.

All randomness comes from the ``numpy.random.Generator`` passed in; no wall clock.

>>> import math, numpy as np
>>> loc = Localiser(np.random.default_rng(0))
>>> loc.pose() is None          # nothing seen yet
True
>>> for k in range(30):         # standing at (0, 0) facing +x, seeing two beacons
...     loc.observe_beacon("beacon_yellow_left", math.hypot(1350, 1600), math.atan2(1600, 1350))
...     loc.observe_beacon("beacon_yellow_right", math.hypot(1350, 1600), -math.atan2(1600, 1350))
>>> p = loc.pose(); abs(p.x_mm) < 150 and abs(p.y_mm) < 150 and abs(p.heading_rad) < 0.1
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7 import compiled, spec
from ers7.errors import ConfigError
from ers7.validation import check_fields, check_integer

from . import field_map, odometry_kernel, particles_kernel
from .field_map import BEACONS, GOALS

try:  # np.clip's own ufunc: its Python wrapper costs ~1.5 us a call, two calls an 8 ms sample
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover -- numpy < 2
    _clip = np.clip


@dataclass(frozen=True)
class Pose2D:
    """The robot's pose estimate on the field (field frame, centre at the origin): mm, rad.
    Raises ``ConfigError`` for a value that is not a finite number."""

    x_mm: float
    y_mm: float
    heading_rad: float

    def __post_init__(self) -> None:
        check_fields(self, ("x_mm", "y_mm", "heading_rad"))

    def bearing_to_rad(self, x_mm: float, y_mm: float) -> float:
        """Bearing (rad, + left, in (-pi, pi]) from this pose to the field point (x, y) mm."""
        a = math.atan2(y_mm - self.y_mm, x_mm - self.x_mm) - self.heading_rad
        return math.atan2(math.sin(a), math.cos(a))


@dataclass(frozen=True)
class LocalisationParams:
    """The filter's settings (mm, rad, fractions).  Raises ``ConfigError`` naming a bad value.

    Noise figures are stated assumptions, not fits: odometry is taken good to 25 % of each
    motion (the body model's traction limit and a wall make the feet's motion an over-estimate),
    with a small diffusion per second so a robot that stands still for long still loses
    certainty slowly; a beacon's distance to 10 % + 50 mm and its bearing to 5 degrees (the
    vision bench's medians are 0.5 % and 0.03-0.4 degrees, but a walking frame's camera pose and
    a band cut by the image edge give tails); a goal's bearing to 10 degrees (the centroid of
    what is visible of the goal, not of the goal).  Sensor resetting redraws a share
    1 - L / ``reset_threshold`` (at most ``reset_max_fraction``) of the particles from a beacon
    sighting whose mean likelihood L over the particles is below the threshold: a belief that
    agrees with a sighting scores about 0.5 (each error within its sd), one that does not, about
    the floor.  After each resampling every particle is jittered by ``roughen_mm`` and
    ``roughen_rad`` (Gordon et al.'s roughening): a robot standing still gets no odometry noise,
    and without it the set would collapse onto copies of the few first draws that fitted.
    """

    particles: int = 300
    odo_trans_frac: float = 0.25
    odo_rot_frac: float = 0.25
    odo_trans_mm_per_s: float = 5.0
    odo_rot_rad_per_s: float = 0.01
    beacon_dist_sd_frac: float = 0.10
    beacon_dist_sd_mm: float = 50.0
    beacon_bearing_sd_rad: float = math.radians(5.0)
    goal_bearing_sd_rad: float = math.radians(10.0)
    outlier_floor: float = 0.02
    reset_threshold: float = 0.1
    reset_max_fraction: float = 0.5
    gate_sd: float = 3.0
    gate_patience: int = 10
    roughen_mm: float = 10.0
    roughen_rad: float = math.radians(0.5)
    confident_position_sd_mm: float = 300.0
    confident_heading_sd_rad: float = math.radians(20.0)

    def __post_init__(self) -> None:
        check_integer("LocalisationParams", "particles", self.particles, lo=10)
        check_fields(self, ("odo_trans_frac", "odo_rot_frac", "odo_trans_mm_per_s", "odo_rot_rad_per_s"),
                     lo=0.0)
        check_fields(self, ("beacon_dist_sd_frac", "beacon_dist_sd_mm", "beacon_bearing_sd_rad",
                            "goal_bearing_sd_rad", "confident_position_sd_mm", "confident_heading_sd_rad"),
                     lo=0.0, lo_open=True)
        check_fields(self, ("outlier_floor", "reset_max_fraction"), lo=0.0, hi=1.0)
        check_fields(self, ("reset_threshold",), lo=0.0, hi=1.0, lo_open=True)
        check_fields(self, ("gate_sd",), lo=0.0, lo_open=True)
        check_integer("LocalisationParams", "gate_patience", self.gate_patience, lo=0)
        check_fields(self, ("roughen_mm", "roughen_rad"), lo=0.0)


def _atan2(y, x) -> np.ndarray:
    """``np.arctan2(y, x)`` computed by the C library's ``atan2``, element by element.

    numpy's own float64 ``arctan2`` and ``exp`` are vectorised on CPUs with AVX-512 (numpy's
    ``X86_V4`` loops) and differ from the C library in the last bit (measured on a Zen 5 host:
    7.8 % of random ``atan2`` values, 4.7 % of ``exp``), so a run's particles depended on the CPU
    it ran on, and the compiled kernels (``runtime.particles_kernel``, which call the C library)
    disagreed with the numpy twins there. numpy's ``sin``, ``cos`` and ``hypot`` are the C
    library's on every CPU measured (``tests/runtime/test_libm_agreement.py``)."""
    y, x = np.broadcast_arrays(np.asarray(y, dtype=np.float64), np.asarray(x, dtype=np.float64))
    out = np.fromiter(map(math.atan2, y.ravel().tolist(), x.ravel().tolist()), np.float64, y.size)
    return out.reshape(y.shape)


def _exp(a) -> np.ndarray:
    """``np.exp(a)`` computed by the C library's ``exp``, element by element (see :func:`_atan2`).
    The callers' arguments are at most 0, so ``math.exp`` never overflows."""
    a = np.asarray(a, dtype=np.float64)
    return np.fromiter(map(math.exp, a.ravel().tolist()), np.float64, a.size).reshape(a.shape)


def _wrap(a):
    return _atan2(np.sin(a), np.cos(a))


def predict_numpy(p, z, dx_mm, dy_mm, dtheta_rad, sd_t, sd_r, half_length_mm, half_width_mm) -> None:
    """:func:`runtime.particles_kernel.predict` in numpy's column operations, the same bits: the
    particles' motion update where the loops would run as Python (``ERS7_COMPILED=0``)."""
    ex = dx_mm + z[0] * sd_t
    ey = dy_mm + z[1] * sd_t
    eh = dtheta_rad + z[2] * sd_r
    h = p[:, 2]
    c, s = np.cos(h), np.sin(h)
    p[:, 0] += c * ex - s * ey
    p[:, 1] += s * ex + c * ey
    p[:, 2] = _wrap(h + eh)
    # the robot cannot be outside the walls: pull strays back to the carpet's edge
    _clip(p[:, 0], -half_length_mm, half_length_mm, out=p[:, 0])
    _clip(p[:, 1], -half_width_mm, half_width_mm, out=p[:, 1])


def likelihood_numpy(p, at_x, at_y, bearing_rad, bearing_sd, with_distance, distance_mm, distance_sd, floor,
                     one_minus_floor, lik) -> None:
    """:func:`runtime.particles_kernel.likelihood` in numpy's column operations, the same bits."""
    dx, dy = at_x - p[:, 0], at_y - p[:, 1]
    eb = _wrap(_atan2(dy, dx) - p[:, 2] - bearing_rad) / bearing_sd
    z2 = eb * eb
    if with_distance:
        ed = (np.hypot(dx, dy) - distance_mm) / distance_sd
        z2 = z2 + ed * ed
    lik[:] = floor + one_minus_floor * _exp(-0.5 * z2)


# the particles' twins, chosen by ``ers7.compiled.ENABLED``: the kernel's loops compiled, or
# numpy's columns (the loops run as Python: 0.74 ms a motion update against numpy's 0.12);
# tests/twins.py holds them equal
_predict = particles_kernel.predict if compiled.ENABLED else predict_numpy
_likelihood = particles_kernel.likelihood if compiled.ENABLED else likelihood_numpy


class LegOdometry:
    """The body's planar motion from the measured legs and paws (module docstring).

    :meth:`step` takes one 8 ms sample and returns the motion since the previous one as
    (dx mm, dy mm, dtheta rad) in the previous sample's robot frame (x ahead, y left);
    :meth:`sample` does the same and updates the ground under the feet, in one call of
    :mod:`runtime.odometry_kernel` (compiled unless ``ERS7_COMPILED=0``).
    """

    def __init__(self) -> None:
        self.coasted = 0  # samples with no foot down in both: the body kept its last motion
        # the step's state: the previous ground feet (x, y) x 4, their paws, and the last motion
        self._prev, self._prev_paws = odometry_kernel.NO_FEET, odometry_kernel.NO_PAWS
        self._last = odometry_kernel.NO_MOTION
        self._has_prev = False
        odometry_kernel.warm()  # compiled or loaded now, not inside a buffer (a real-time link would time out)

    def reset(self) -> None:
        self._last = odometry_kernel.NO_MOTION
        self._has_prev = False

    @staticmethod
    def _legs(joints_rad) -> np.ndarray:
        q = np.ascontiguousarray(joints_rad, dtype=float)
        if q.ndim != 1 or q.shape[0] < spec.LEG_JOINT_COUNT:  # the kernel does not check its bounds
            raise ValueError(f"expected 12 finite leg angles in rad, got {joints_rad!r}")
        return q[: spec.LEG_JOINT_COUNT]

    def forward_kinematics(self, joints_rad) -> np.ndarray:
        """The four feet (4, 3) mm in the body frame of the first 12 of ``joints_rad``.
        Raises ``ValueError`` for fewer than 12 or a non-finite angle."""
        q = self._legs(joints_rad)
        ok, feet = odometry_kernel.feet(q, odometry_kernel.CONSTANTS)
        if not ok:
            raise ValueError(f"expected 12 finite leg angles in rad, got {q!r}")
        return feet

    def step(self, joints_rad, paws, feet_mm=None) -> tuple[float, float, float]:
        """``feet_mm``: the legs' forward kinematics (4, 3) of ``joints_rad``, if the caller has
        it.  Raises ``ValueError`` for a non-finite angle or feet not (4, 3)."""
        if feet_mm is None:
            feet = self.forward_kinematics(joints_rad)
        else:
            feet = np.ascontiguousarray(feet_mm, dtype=float)
            if feet.shape != (4, 3):  # the kernel does not check its bounds
                raise ValueError(f"expected the four feet (4, 3) in mm, got {feet_mm!r}")
        p = (bool(paws[0]), bool(paws[1]), bool(paws[2]), bool(paws[3]))
        dx, dy, th, coasted, self._prev, self._prev_paws, self._last = odometry_kernel.step(
            feet, p, self._prev, self._prev_paws, self._has_prev, self._last, odometry_kernel.CONSTANTS)
        self._has_prev = True
        self.coasted += coasted
        return (dx, dy, th)

    def sample(self, joints_rad, paws, ground) -> tuple[tuple[np.ndarray, tuple[int, ...]], tuple[float, float, float]]:
        """One 8 ms sample for both the ground under the feet and the odometry:
        ``(ground.update(joints_rad, paws), self.step(joints_rad, paws))`` (``ground`` a
        :class:`vision.geometry.GroundFeet`), the legs' forward kinematics computed once, in one
        kernel call (:func:`runtime.odometry_kernel.sample`).  Raises ``ValueError`` for a
        non-finite angle, changing nothing."""
        q = self._legs(joints_rad)
        p = (bool(paws[0]), bool(paws[1]), bool(paws[2]), bool(paws[3]))
        state, held = ground.state_for_update()
        ok, (dx, dy, th, coasted, prev, prev_paws, last) = odometry_kernel.sample(
            q, p, self._prev, self._prev_paws, self._has_prev, self._last, state, held, odometry_kernel.CONSTANTS)
        if not ok:
            if not held:
                ground.reset()  # as if never asked
            raise ValueError(f"expected 12 finite leg angles in rad, got {q!r}")
        self._prev, self._prev_paws, self._last = prev, prev_paws, last
        self._has_prev = True
        self.coasted += coasted
        return (state.copy(), tuple(i for i in range(4) if p[i])), (dx, dy, th)


def compose(pose: tuple[float, float, float], delta: tuple[float, float, float]) -> tuple[float, float, float]:
    """``pose`` moved by ``delta`` given in its own frame (mm, rad).

    >>> [round(v, 6) for v in compose((0.0, 0.0, math.pi / 2), (10.0, 0.0, 0.0))]
    [0.0, 10.0, 1.570796]
    """
    x, y, h = pose
    dx, dy, dh = delta
    c, s = math.cos(h), math.sin(h)
    return (x + c * dx - s * dy, y + s * dx + c * dy, math.atan2(math.sin(h + dh), math.cos(h + dh)))


class Localiser:
    """The particle filter (module docstring).  ``rng`` is its only source of randomness.

    Call :meth:`predict` with each odometry step, :meth:`observe_beacon` / :meth:`observe_goal`
    with each sighting (robot frame: mm from the body centre, rad + left), then :meth:`pose`.
    Raises ``ConfigError`` for an unknown landmark name or a non-finite sighting.
    """

    def __init__(self, rng: np.random.Generator, params: LocalisationParams = LocalisationParams()) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"Localiser rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if not isinstance(params, LocalisationParams):
            raise ConfigError(f"Localiser params must be LocalisationParams, got {type(params).__name__}")
        self.rng = rng
        self.params = params
        self.sightings = 0  # observations fused
        self.gated = 0  # observations not fused: far outside what a confident belief predicts
        self._gated_run = 0  # consecutive gated beacon sightings
        self.resets = 0  # particles redrawn from sightings or the whole field
        self.reset()
        if compiled.ENABLED:  # compile or load now, not inside a buffer
            particles_kernel.warm()

    def reset(self) -> None:
        """Forget everything: particles spread uniformly over the field, any heading."""
        n = self.params.particles
        self.p = self._uniform(n)
        self.w = np.full(n, 1.0 / n)

    def _uniform(self, n: int) -> np.ndarray:
        out = np.empty((0, 3))
        hl, hw = field_map.HALF_LENGTH_MM, field_map.HALF_WIDTH_MM
        while len(out) < n:
            c = np.column_stack([self.rng.uniform(-hl, hl, 2 * n), self.rng.uniform(-hw, hw, 2 * n),
                                 self.rng.uniform(-math.pi, math.pi, 2 * n)])
            out = np.vstack([out, c[_inside(c[:, 0], c[:, 1])]])
        return out[:n]

    # --- motion -----------------------------------------------------------------------------
    def predict(self, dx_mm: float, dy_mm: float, dtheta_rad: float, dt_s: float = 0.0) -> None:
        """Move every particle by the odometry step (robot frame of the step's start) plus noise."""
        for name, v in (("dx_mm", dx_mm), ("dy_mm", dy_mm), ("dtheta_rad", dtheta_rad), ("dt_s", dt_s)):
            if not math.isfinite(v):
                raise ConfigError(f"Localiser.predict {name} = {v!r}: must be finite")
        q, n = self.params, len(self.p)
        d = math.hypot(dx_mm, dy_mm)
        sd_t = q.odo_trans_frac * d + q.odo_trans_mm_per_s * max(dt_s, 0.0)
        sd_r = q.odo_rot_frac * abs(dtheta_rad) + q.odo_rot_rad_per_s * max(dt_s, 0.0)
        if sd_t == 0.0 and sd_r == 0.0 and d == 0.0 and dtheta_rad == 0.0:
            return
        # one draw of 3 n normals: the same values, in the same order, as three draws of n
        z = self.rng.normal(0.0, 1.0, (3, n))
        _predict(self.p, z, float(dx_mm), float(dy_mm), float(dtheta_rad), float(sd_t), float(sd_r),
                 field_map.HALF_LENGTH_MM, field_map.HALF_WIDTH_MM)

    # --- sightings --------------------------------------------------------------------------
    def observe_beacon(self, name: str, distance_mm: float | None, bearing_rad: float) -> None:
        """Fuse a beacon sighting; ``distance_mm`` None uses the bearing only."""
        if name not in BEACONS:
            raise ConfigError(f"Localiser: unknown beacon {name!r} (known: {', '.join(sorted(BEACONS))})")
        self._observe(BEACONS[name], distance_mm, bearing_rad, self.params.beacon_bearing_sd_rad)

    def observe_goal(self, name: str, bearing_rad: float) -> None:
        """Fuse a goal sighting, by its bearing (``name`` as the recognisers name it, ``goal_yellow``)."""
        if name not in GOALS:
            raise ConfigError(f"Localiser: unknown goal {name!r} (known: {', '.join(sorted(GOALS))})")
        self._observe(GOALS[name], None, bearing_rad, self.params.goal_bearing_sd_rad)

    def observe(self, name: str, distance_mm: float | None, bearing_rad: float) -> None:
        """A :class:`runtime.world_model.LandmarkObservation`'s fields, by landmark kind."""
        if name in GOALS:
            self.observe_goal(name, bearing_rad)
        else:
            self.observe_beacon(name, distance_mm, bearing_rad)

    def _observe(self, at, distance_mm, bearing_rad, bearing_sd) -> None:
        if not math.isfinite(bearing_rad) or (distance_mm is not None and not (math.isfinite(distance_mm)
                                                                               and distance_mm > 0)):
            raise ConfigError(f"Localiser: sighting (distance {distance_mm!r} mm, bearing {bearing_rad!r} rad) "
                              "must be finite, distance positive")
        q = self.params
        # a confident belief is reset only after gate_patience contradicting beacon sightings
        mom = self._moments()  # the belief's moments, once for the confidence and the gate
        may_reset = not self._confident_of(mom) or self._gated_run >= q.gate_patience
        if self._outside_gate(at, distance_mm, bearing_rad, bearing_sd, mom):
            self.gated += 1
            if distance_mm is not None:
                self._gated_run += 1
            return
        if distance_mm is not None:
            self._gated_run = 0
        sd = q.beacon_dist_sd_mm + q.beacon_dist_sd_frac * distance_mm if distance_mm is not None else 1.0
        lik = np.empty(len(self.p))
        _likelihood(self.p, float(at[0]), float(at[1]), float(bearing_rad), float(bearing_sd), distance_mm is not None,
                    float(distance_mm or 0.0), float(sd), float(q.outlier_floor), 1.0 - q.outlier_floor, lik)
        mean_lik = float(np.dot(self.w, lik))
        w = self.w * lik
        self.w = w / w.sum()
        k = 0
        if distance_mm is not None and may_reset:  # a bearing alone pins no place to redraw from
            frac = min(max(0.0, 1.0 - mean_lik / q.reset_threshold), q.reset_max_fraction)
            k = int(round(frac * len(self.p)))
        if k or 1.0 / float(np.dot(self.w, self.w)) < 0.5 * len(self.p):  # effective sample size
            self._resample(k, at, distance_mm, bearing_rad, bearing_sd)
        self.sightings += 1

    def _outside_gate(self, at, distance_mm, bearing_rad, bearing_sd, mom) -> bool:
        """True when a confident belief predicts the sighting so badly that it is not fused
        (module docstring); never after ``gate_patience`` gated beacon sightings in a row."""
        q = self.params
        if distance_mm is not None and self._gated_run >= q.gate_patience:
            return False
        sd_pos, sd_h = self._spread_of(mom)
        if sd_pos > q.confident_position_sd_mm or sd_h > q.confident_heading_sd_rad:
            return False
        m = self._mean_of(mom)
        d = max(math.hypot(at[0] - m.x_mm, at[1] - m.y_mm), 1.0)
        eb = abs(m.bearing_to_rad(*at) - bearing_rad)
        eb = min(eb, 2 * math.pi - eb)
        if eb > q.gate_sd * math.hypot(bearing_sd, sd_h + sd_pos / d):
            return True
        if distance_mm is None:
            return False
        sd_d = q.beacon_dist_sd_mm + q.beacon_dist_sd_frac * distance_mm
        return abs(d - distance_mm) > q.gate_sd * math.hypot(sd_d, sd_pos)

    def _resample(self, k: int, at, distance_mm, bearing_rad, bearing_sd) -> None:
        n = len(self.p)
        m = n - k
        # systematic resampling of m particles, then k drawn from the sighting
        pos = (self.rng.random() + np.arange(m)) / m
        idx = np.minimum(np.searchsorted(np.cumsum(self.w), pos), n - 1)
        kept = self.p[idx]
        if k:
            self.resets += k
            kept = np.vstack([kept, self._from_sighting(k, at, distance_mm, bearing_rad, bearing_sd)])
        q = self.params
        kept[:, :2] += self.rng.normal(0.0, q.roughen_mm, (n, 2))
        kept[:, 2] = _wrap(kept[:, 2] + self.rng.normal(0.0, q.roughen_rad, n))
        self.p = kept
        self.w = np.full(n, 1.0 / n)

    def _from_sighting(self, k: int, at, distance_mm, bearing_rad, bearing_sd) -> np.ndarray:
        """k poses that would see the landmark as it was seen (sensor resetting): on the circle
        of the sighted distance around it, facing so it lies at the sighted bearing; a bearing
        alone puts them anywhere on the field."""
        if distance_mm is None:
            out = self._uniform(k)
        else:
            q = self.params
            sd = q.beacon_dist_sd_mm + q.beacon_dist_sd_frac * distance_mm
            out = np.empty((0, 2))
            for _ in range(8):
                phi = self.rng.uniform(-math.pi, math.pi, 4 * k)
                r = distance_mm + self.rng.normal(0.0, sd, 4 * k)
                c = np.column_stack([at[0] + r * np.cos(phi), at[1] + r * np.sin(phi)])
                out = np.vstack([out, c[_inside(c[:, 0], c[:, 1])]])
                if len(out) >= k:
                    break
            if len(out) < k:  # the sighting fits (almost) nowhere on the field: anywhere, then
                return self._uniform(k)
            out = np.column_stack([out[:k], np.zeros(k)])
        h = _atan2(at[1] - out[:, 1], at[0] - out[:, 0]) - bearing_rad
        out[:, 2] = _wrap(h + self.rng.normal(0.0, bearing_sd, k))
        return out

    # --- the estimate -----------------------------------------------------------------------
    def _moments(self) -> tuple[float, float, float, float, float]:
        """The weighted particles' mean x and y (mm), position variance (mm^2) and mean cos and
        sin of the heading: what :meth:`spread`, :meth:`mean` and :meth:`confident` are made of,
        computed once where a caller needs several of them."""
        w, p = self.w, self.p
        mx, my = float(np.dot(w, p[:, 0])), float(np.dot(w, p[:, 1]))
        var = float(np.dot(w, (p[:, 0] - mx) ** 2 + (p[:, 1] - my) ** 2))
        c, s = float(np.dot(w, np.cos(p[:, 2]))), float(np.dot(w, np.sin(p[:, 2])))
        return mx, my, var, c, s

    @staticmethod
    def _spread_of(mom) -> tuple[float, float]:
        _, _, var, c, s = mom
        r = min(1.0, math.hypot(c, s))
        return math.sqrt(max(var, 0.0)), (math.sqrt(-2.0 * math.log(r)) if r > 0 else math.inf)

    @staticmethod
    def _mean_of(mom) -> Pose2D:
        mx, my, _, c, s = mom
        return Pose2D(mx, my, math.atan2(s, c))

    def _confident_of(self, mom) -> bool:
        sd_pos, sd_h = self._spread_of(mom)
        q = self.params
        return sd_pos <= q.confident_position_sd_mm and sd_h <= q.confident_heading_sd_rad

    def spread(self) -> tuple[float, float]:
        """(position sd mm, heading circular sd rad) of the weighted particles."""
        return self._spread_of(self._moments())

    def mean(self) -> Pose2D:
        """The weighted mean pose, confident or not."""
        return self._mean_of(self._moments())

    def confident(self) -> bool:
        return self._confident_of(self._moments())

    def pose(self) -> Pose2D | None:
        """The mean pose when the filter is confident (module docstring: the rule), else None."""
        mom = self._moments()
        return self._mean_of(mom) if self._confident_of(mom) else None


def _inside(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Vectorised :func:`runtime.field_map.inside` (margin 0)."""
    hl, hw = field_map.HALF_LENGTH_MM, field_map.HALF_WIDTH_MM
    return (np.abs(x) <= hl) & (np.abs(y) <= hw) & (np.abs(x) + np.abs(y) <= hl + hw - field_map.CORNER_LEG_MM)
