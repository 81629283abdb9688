"""The particle filter's motion update, compiled: :meth:`runtime.localisation.Localiser.predict`
after its normal draws; and a sighting's likelihood of each particle (``Localiser._observe``'s
elementwise part, ``likelihood``).

The runtime predicts once a command buffer and weighs each new sighting, 300 particles each;
its numpy twin (``runtime.localisation.predict_numpy``, ``likelihood_numpy``, which run where
these loops would run as Python, ``ERS7_COMPILED=0``) is ~12 numpy calls on 300-element columns,
much of its cost their per-call overhead. Here each is one loop, bit for bit the numpy
expressions, element by element: each product and sum the same IEEE operation in the same order
(no fused multiply-adds: no fastmath), ``cos``, ``sin``, ``atan2``, ``hypot`` and ``exp`` the C
library's, as the numpy twin's are (numpy's ``sin``, ``cos`` and ``hypot`` are the C library's;
its ``arctan2`` and ``exp`` are vectorised on AVX-512 CPUs and differ in the last bit, so the
twin calls the C library's for those two: ``runtime.localisation._atan2``, ``_exp``), ``clip``
numpy's rule that a NaN passes. The normals stay numpy's draws (``Generator.normal``), passed
in. ``tests/twins.py`` holds the two equal. Compiled once a machine and cached beside this file.
"""

from __future__ import annotations

import math

import numpy as np

from ers7.compiled import jit, warm_once


@jit
def _clip(x, lo, hi):
    """numpy's ``clip`` of one float: NaN ``x`` passes through."""
    m = x if (math.isnan(x) or x > lo) else lo
    return m if (math.isnan(m) or m < hi) else hi


@jit
def predict(p, z, dx_mm, dy_mm, dtheta_rad, sd_t, sd_r, half_length_mm, half_width_mm):
    """Move particles ``p`` (n, 3: x mm, y mm, heading rad) in place by the step (robot frame of
    the step's start) plus the noise ``z`` (3, n) standard normals scaled by ``sd_t``, ``sd_r``;
    heading wrapped to [-pi, pi], positions held inside the carpet."""
    for i in range(p.shape[0]):
        ex = dx_mm + z[0, i] * sd_t
        ey = dy_mm + z[1, i] * sd_t
        eh = dtheta_rad + z[2, i] * sd_r
        h = p[i, 2]
        c, s = math.cos(h), math.sin(h)
        x = p[i, 0] + (c * ex - s * ey)
        y = p[i, 1] + (s * ex + c * ey)
        a = h + eh
        p[i, 2] = math.atan2(math.sin(a), math.cos(a))
        p[i, 0] = _clip(x, -half_length_mm, half_length_mm)
        p[i, 1] = _clip(y, -half_width_mm, half_width_mm)


@jit
def likelihood(p, at_x, at_y, bearing_rad, bearing_sd, with_distance, distance_mm, distance_sd, floor,
               one_minus_floor, lik):
    """Each particle's likelihood of a landmark at (``at_x``, ``at_y``) seen at ``bearing_rad``
    (and, ``with_distance``, at ``distance_mm`` with sd ``distance_sd``) into ``lik``: the numpy
    expressions of ``Localiser._observe`` element by element, ``one_minus_floor`` = 1 - ``floor``
    as there computed once."""
    for i in range(p.shape[0]):
        dx = at_x - p[i, 0]
        dy = at_y - p[i, 1]
        a = (math.atan2(dy, dx) - p[i, 2]) - bearing_rad
        eb = math.atan2(math.sin(a), math.cos(a)) / bearing_sd
        z2 = eb * eb
        if with_distance:
            ed = (math.hypot(dx, dy) - distance_mm) / distance_sd
            z2 = z2 + ed * ed
        lik[i] = floor + one_minus_floor * math.exp(-0.5 * z2)


@warm_once(predict, likelihood)
def warm() -> dict:
    """Compile (or load) the kernel with the runtime's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    predict(np.zeros((2, 3)), np.zeros((3, 2)), 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0)
    likelihood(np.zeros((2, 3)), 1.0, 1.0, 0.0, 0.1, True, 1.0, 1.0, 0.05, 0.95, np.zeros(2))
