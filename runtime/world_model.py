"""The runtime's world model: a ball filter and landmark observations, in sim time only.

* :class:`BallFilter` -- a constant-velocity Kalman filter of the ball's position relative to the
  robot (robot frame: x ahead, y left, mm) and its velocity (mm/s), with the sim time it was
  last seen.  Measurement noise grows with distance (percepts far away are less precise).  The
  robot's own motion enters through :meth:`BallFilter.move` (odometry: each step's displacement
  and turn), so the velocity is the ball's own, over the carpet; a robot that walks on with the
  ball out of view (it is under the chin from ~200 mm on) still knows where it is.  Without
  odometry the velocity is the ball's relative to the robot, and the robot's motion must be
  inferred from the sightings.  A percept bias that changes with distance (a unit's tilt
  calibration reads the ball ~40 % short at 700 mm and ~0 at 170) makes the velocity up on an
  approach (+100...150 mm/s for a ball at rest); :meth:`BallFilter.hold_still` drops it when the
  robot walks over the ball (docs/sensing.md, "Seed 001's stance").
* :class:`LandmarkTracker` -- the latest observation of each beacon and goal, and running means
  of seed 004's stability measures: the beacon centroid's distance from the image centre (M_d,
  pixels; normalised by the image half-diagonal in ``m_d``) and the beacon axis's deviation from
  the ideal 90 degree slope (M_theta, degrees).  ``reset()`` starts a new trial.

>>> f = BallFilter()
>>> f.update(0.0, 1000.0, 0.0)
>>> f.predict(0.1); round(f.state.x_mm)
1000
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7.validation import check_fields, check_number

from . import ball_filter_kernel


@dataclass(frozen=True)
class BallFilterParams:
    """Process and measurement noise (mm, s).  Raises ``ConfigError`` unless positive."""

    accel_noise_mm_s2: float = 800.0
    meas_noise_mm: float = 20.0
    meas_noise_frac: float = 0.08
    lost_after_s: float = 2.0
    #: odometry's error, as a fraction of each displacement: leg odometry assumes no slip, and
    #: the simulated trots walk 10-25 % slower than their no-slip speed (docs/behaviors.md)
    odometry_noise_frac: float = 0.25

    def __post_init__(self) -> None:
        check_fields(self, ("accel_noise_mm_s2", "meas_noise_mm", "meas_noise_frac", "lost_after_s",
                            "odometry_noise_frac"), lo=0.0, lo_open=True)


@dataclass(frozen=True)
class BallState:
    x_mm: float
    y_mm: float
    vx_mm_s: float
    vy_mm_s: float
    last_seen_s: float | None
    valid: bool

    @property
    def distance_mm(self) -> float:
        return math.hypot(self.x_mm, self.y_mm)

    @property
    def bearing_rad(self) -> float:
        return math.atan2(self.y_mm, self.x_mm)


class BallFilter:
    """Constant-velocity Kalman filter of the relative ball position (see the module docstring).

    The 4 x 4 algebra is :mod:`runtime.ball_filter_kernel`'s, written out on plain floats (its
    docstring says why not numpy's products: their bits depend on the CPU's BLAS kernel), one
    call a predict, move or update; compiled unless ``ERS7_COMPILED=0``, the same bits either way.
    """

    def __init__(self, params: BallFilterParams = BallFilterParams()) -> None:
        self.params = params
        self._x = (0.0, 0.0, 0.0, 0.0)  # x, y mm; vx, vy mm/s
        self._P = _diag(1e8, 1e8, 1e6, 1e6)  # covariance, row-major 4 x 4
        ball_filter_kernel.warm()  # compiled or loaded now, not inside a buffer
        self.t_s: float | None = None
        self.last_seen_s: float | None = None
        self.updates = 0

    @property
    def x(self) -> np.ndarray:
        """The state (x, y mm; vx, vy mm/s), a copy."""
        return np.array(self._x)

    @property
    def P(self) -> np.ndarray:
        """The state's 4 x 4 covariance, a copy."""
        return np.array(self._P).reshape(4, 4)

    def predict(self, t_s: float) -> None:
        """Advance to sim time ``t_s``; raises ``ValueError`` if time runs backward."""
        if self.t_s is None:
            self.t_s = t_s
            return
        dt = t_s - self.t_s
        if dt < -1e-9:
            raise ValueError(f"ball filter time went backward: {self.t_s!r} -> {t_s!r} s")
        if dt <= 0:
            return
        # plain floats: an int would compile the kernels anew, inside a buffer
        self._x, self._P = ball_filter_kernel.predict(self._x, self._P, float(dt),
                                                      float(self.params.accel_noise_mm_s2 ** 2))
        self.t_s = t_s

    def move(self, t_s: float, dx_mm: float, dy_mm: float, dtheta_rad: float) -> None:
        """The robot moved by (dx, dy) mm and turned by ``dtheta_rad`` (in its frame before the
        step), ending at sim time ``t_s``: carry the ball estimate into the new robot frame.

        Odometry's own error (``odometry_noise_frac`` of the step) widens the position's
        uncertainty.  Nothing to carry before the first sighting.  A step older than the
        estimate (its sample was late on the bus) predicts nothing: the motion still happened,
        so it is carried through, and the estimate's time stays where it is.
        """
        if self.t_s is None:
            return
        dt = t_s - self.t_s
        if dt > 0:
            self.t_s = t_s
        q = (self.params.odometry_noise_frac * math.hypot(dx_mm, dy_mm)) ** 2
        self._x, self._P = ball_filter_kernel.move(
            self._x, self._P, float(dt) if dt > 0 else 0.0, float(self.params.accel_noise_mm_s2 ** 2),
            math.cos(dtheta_rad), math.sin(dtheta_rad), float(dx_mm), float(dy_mm), float(q))

    def update(self, t_s: float, x_mm: float, y_mm: float) -> None:
        """Fuse a ball percept at (x, y) mm seen at sim time ``t_s``.  Raises ``ValueError`` for a
        non-finite percept, ``ZeroDivisionError`` for a singular innovation covariance."""
        if not (math.isfinite(x_mm) and math.isfinite(y_mm)):
            raise ValueError(f"ball percept must be finite, got ({x_mm!r}, {y_mm!r})")
        fresh = self.last_seen_s is None or t_s - self.last_seen_s > self.params.lost_after_s
        self.predict(t_s)
        if fresh:  # first sighting, or long lost: start over at the percept
            self._x = (float(x_mm), float(y_mm), 0.0, 0.0)
            self._P = _diag(1e4, 1e4, 1e6, 1e6)
        sd = self.params.meas_noise_mm + self.params.meas_noise_frac * math.hypot(x_mm, y_mm)
        ok, self._x, self._P = ball_filter_kernel.update(self._x, self._P, float(x_mm), float(y_mm), sd * sd)
        if not ok:
            raise ZeroDivisionError("ball filter: the innovation covariance is singular")
        self.last_seen_s = t_s
        self.updates += 1

    def hold_still(self) -> None:
        """Take the ball as at rest over the carpet from now on: its velocity 0, the position kept
        (and its variance), the velocity's variances kept and its correlations with the position
        dropped, so the next sighting learns a velocity anew.  For a ball the robot's own walk
        carried out of view (:meth:`runtime.perception.Perception` calls it when the ball left
        through the image's lower edge): a velocity learnt from percepts whose distance bias
        changes with distance is no measurement of the ball rolling, and dead reckoning it would
        move the ball with the robot (``docs/sensing.md``, "Seed 001's stance")."""
        x0, x1, _, _ = self._x
        P = list(self._P)
        for i in (2, 3):
            for j in (0, 1):
                P[4 * i + j] = P[4 * j + i] = 0.0
        P[4 * 2 + 3] = P[4 * 3 + 2] = 0.0
        self._x, self._P = (x0, x1, 0.0, 0.0), tuple(P)

    @property
    def state(self) -> BallState:
        valid = (self.last_seen_s is not None and self.t_s is not None
                 and self.t_s - self.last_seen_s <= self.params.lost_after_s)
        x, y, vx, vy = self._x
        return BallState(x, y, vx, vy, self.last_seen_s, valid)


def _diag(a: float, b: float, c: float, d: float) -> tuple[float, ...]:
    """A 4 x 4 diagonal matrix, row-major."""
    return (a, 0.0, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, 0.0, c, 0.0, 0.0, 0.0, 0.0, d)


@dataclass(frozen=True)
class LandmarkObservation:
    """The latest sighting of one landmark (beacon or goal), robot frame: mm, rad.

    ``t_s`` is the capture time of the frame it came from: a new frame gives a new ``t_s``, which
    is how the gait trial counts each frame once.  ``centroid_offset_px`` is (dx, dy) of the
    landmark's centroid from the image centre; ``slope_deg`` the angle of its vertical axis in the
    image (90 = upright).  Either is None when the recogniser could not measure it.
    """

    name: str
    t_s: float
    distance_mm: float | None
    bearing_rad: float
    centroid_offset_px: tuple[float, float] | None = None
    slope_deg: float | None = None


class LandmarkTracker:
    """Latest landmark observations and seed 004's M_d / M_theta accumulators."""

    def __init__(self, image_half_diagonal_px: float = math.hypot(104.0, 80.0)) -> None:
        check_number("LandmarkTracker", "image_half_diagonal_px", image_half_diagonal_px, lo=0.0, lo_open=True)
        self.half_diag_px = image_half_diagonal_px
        self.latest: dict[str, LandmarkObservation] = {}
        self.reset()

    def reset(self) -> None:
        """Start a new trial's stability measures (observations are kept)."""
        self._n = 0
        self._sum_d_px = 0.0
        self._sum_theta_deg = 0.0

    def observe(self, obs: LandmarkObservation) -> None:
        self.latest[obs.name] = obs
        if obs.centroid_offset_px is not None and obs.slope_deg is not None:
            self._n += 1
            self._sum_d_px += math.hypot(*obs.centroid_offset_px)
            self._sum_theta_deg += abs(obs.slope_deg - 90.0)

    @property
    def samples(self) -> int:
        return self._n

    @property
    def mean_centroid_distance_px(self) -> float | None:
        """M_d before normalisation: mean beacon centroid distance from the image centre (px)."""
        return self._sum_d_px / self._n if self._n else None

    @property
    def m_d(self) -> float | None:
        """M_d normalised to [0, 1] by the image half-diagonal."""
        v = self.mean_centroid_distance_px
        return None if v is None else v / self.half_diag_px

    @property
    def mean_slope_error_deg(self) -> float | None:
        """M_theta before normalisation: mean |slope - 90| (degrees)."""
        return self._sum_theta_deg / self._n if self._n else None

    @property
    def m_theta(self) -> float | None:
        """M_theta normalised to [0, 1] by 90 degrees."""
        v = self.mean_slope_error_deg
        return None if v is None else v / 90.0
