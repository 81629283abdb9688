"""Search volume (seed 003 Fig 10): the volume of the convex hull of all policies evaluated so far.

Coordinates are in units of ε (x/ε), so a volume is dimensionless and comparable across spaces.

* **Exact** (``method="exact"``): qhull via ``scipy.spatial.ConvexHull``. Exact 12-D hulls are
  costly (qhull's facet count grows like n^(d/2): 50 points in 12-D already take ~12 s, 80 points
  ~75 s), so ``"auto"`` uses it only when d ≤ 7 or n ≤ d + 14.
* **Estimator** (``method="radial"``): the hull is star-shaped about the points' mean c (an interior
  point when the hull is full-dimensional), so V = κ_d · E_u[r(u)^d], with u uniform on the unit
  sphere, r(u) the distance from c to the hull boundary along u, and κ_d the unit ball's volume.
  r(u) is one linear programme (max t such that c + t·u is a convex combination of the points,
  HiGHS). We first whiten the points with their covariance's Cholesky factor L (V scales by
  det L) so r varies less over u, and use antithetic pairs (u, −u). The estimate is unbiased; its
  standard error is reported. Measured error on known cases is in ``docs/learner.md``.

A point set whose affine hull is lower-dimensional (fewer than d+1 points, or all on a
hyperplane, e.g. early policy-gradient iterations) has volume exactly 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ["VolumeEstimate", "hull_volume", "EXACT_MAX_DIM"]

EXACT_MAX_DIM = 7


@dataclass(frozen=True)
class VolumeEstimate:
    """``volume`` (in ε units^d), ``stderr`` (0 when exact), ``method`` ("exact", "radial",
    "degenerate") and ``n_points``."""

    volume: float
    stderr: float
    method: str
    n_points: int


def _affine_rank(z: np.ndarray) -> int:
    centred = z - z.mean(axis=0)
    if len(z) < 2:
        return 0
    s = np.linalg.svd(centred, compute_uv=False)
    return int(np.sum(s > 1e-9 * max(1.0, s[0])))


def _radial(z: np.ndarray, directions: int, rng: np.random.Generator) -> tuple[float, float]:
    from scipy.optimize import linprog

    n, d = z.shape
    c = z.mean(axis=0)
    cov = np.cov(z - c, rowvar=False, ddof=1)
    chol = np.linalg.cholesky(cov)
    y = np.linalg.solve(chol, (z - c).T).T
    log_det = float(np.sum(np.log(np.diag(chol))))
    half = max(1, directions // 2)
    g = rng.standard_normal((half, d))
    u = g / np.linalg.norm(g, axis=1, keepdims=True)
    u = np.vstack([u, -u])
    # Variables: λ_1…λ_n ≥ 0 and t ≥ 0; maximise t s.t. Yᵀλ − t·u = 0 and Σλ = 1.
    a_eq = np.zeros((d + 1, n + 1))
    a_eq[:d, :n] = y.T
    a_eq[d, :n] = 1.0
    b_eq = np.zeros(d + 1)
    b_eq[d] = 1.0
    cost = np.zeros(n + 1)
    cost[n] = -1.0
    radii = np.empty(len(u))
    for i, ui in enumerate(u):
        a_eq[:d, n] = -ui
        res = linprog(cost, A_eq=a_eq, b_eq=b_eq, bounds=[(0, None)] * (n + 1), method="highs")
        if res.status != 0:
            raise ConfigError(f"hull_volume: LP failed ({res.message})")
        radii[i] = res.x[n]
    log_kappa = (d / 2) * math.log(math.pi) - math.lgamma(d / 2 + 1)
    # Average over antithetic pairs, so the standard error counts each pair once.
    pairs = 0.5 * (radii[:half] ** d + radii[half:] ** d)
    scale = math.exp(log_kappa + log_det)
    return scale * float(pairs.mean()), scale * float(pairs.std(ddof=1) / math.sqrt(half)) if half > 1 else math.inf


def hull_volume(
    points: np.ndarray,
    epsilon: np.ndarray | None = None,
    *,
    method: str = "auto",
    directions: int = 400,
    rng: np.random.Generator | None = None,
) -> VolumeEstimate:
    """Convex-hull volume of ``points`` (n×d) in units of ``epsilon`` (default 1).

    ``method``: "auto", "exact" or "radial"; the radial estimator needs ``rng`` and uses
    ``directions`` LPs. Raises :class:`ConfigError` on a bad method, shape or missing rng.
    """
    z = np.asarray(points, dtype=float)
    if z.ndim != 2:
        raise ConfigError(f"hull_volume: points of shape {z.shape}; expected (n, d)")
    if epsilon is not None:
        z = z / np.asarray(epsilon, dtype=float)
    n, d = z.shape
    if method not in ("auto", "exact", "radial"):
        raise ConfigError(f"hull_volume: method = {method!r}; valid: auto, exact, radial")
    z = np.unique(z, axis=0)
    if len(z) < d + 1 or _affine_rank(z) < d:
        return VolumeEstimate(0.0, 0.0, "degenerate", n)
    if method == "exact" or (method == "auto" and (d <= EXACT_MAX_DIM or len(z) <= d + 14)):
        from scipy.spatial import ConvexHull

        return VolumeEstimate(float(ConvexHull(z).volume), 0.0, "exact", n)
    if rng is None:
        raise ConfigError("hull_volume: the radial estimator needs rng (a numpy Generator)")
    v, se = _radial(z, directions, rng)
    return VolumeEstimate(v, se, "radial", n)
