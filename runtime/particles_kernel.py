"""The particle filter's motion update, compiled: :meth:`runtime.localisation.Localiser.predict`
after its normal draws.

The runtime predicts on every 8 ms sample (four a command buffer), 300 particles each; the
interpreted update is ~12 numpy calls on 300-element columns, most of its cost their per-call
overhead. Here it is one loop, bit for bit the numpy expressions, element by element: each
product and sum the same IEEE operation in the same order (no fused multiply-adds: no
fastmath), ``cos``, ``sin`` and ``atan2`` the C library's (numpy's float64 ones on this kind of
machine are the C library's too; on a CPU where numpy vectorises them the interpreted path is
the one whose last bits move), ``clip`` numpy's rule that a NaN passes. The normals stay
numpy's draws (``Generator.normal``), passed in. ``tests/runtime/test_particles_kernel.py``
holds the two equal. Compiled once a machine and cached beside this file.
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


@warm_once(predict)
def warm() -> dict:
    """Compile (or load) the kernel with the runtime's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    predict(np.zeros((2, 3)), np.zeros((3, 2)), 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0)
