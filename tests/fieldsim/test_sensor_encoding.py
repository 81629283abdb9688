"""The body's Sensors encoding (``fieldsim.node.encode_sensor_values``, written out for speed) is
the plain ``min(max(v, lo), hi)`` formulation, value for value and type for type."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from ers7 import spec
from fieldsim.node import encode_sensor_values
from fieldsim.world import SensorFrame

_IR = (spec.CHEST_IR_RANGE_MM, spec.HEAD_NEAR_IR_RANGE_MM, spec.HEAD_FAR_IR_RANGE_MM)


def reference(tick, sf):
    """The encoding as it was first written."""
    flags, ir = 0, [0, 0, 0]
    for bit, v in enumerate((sf.chest_ir_mm, sf.head_near_ir_mm, sf.head_far_ir_mm)):
        lo, hi = _IR[bit]
        if v is None:
            flags |= 1 << bit
            ir[bit] = int(hi)
        else:
            ir[bit] = int(round(min(max(v, lo), hi)))
    p = sf.paws
    switches = sum(1 << i for i in range(4) if p[i]) | (16 if sf.chin else 0) | (32 if sf.back else 0)
    r = spec.ACCEL_RANGE_M_S2
    ax, ay, az = sf.accel_m_s2
    pct = round(min(max(sf.battery_pct, 0.0), 100.0) * 2) / 2
    return (tick, ir[0], ir[1], ir[2], round(min(max(ax, -r), r), 3), round(min(max(ay, -r), r), 3),
            round(min(max(az, -r), r), 3), switches, flags, pct, int(round(sf.battery_mv)))


def _same(a, b):
    return len(a) == len(b) and all(
        type(x) is type(y) and (x == y and (not isinstance(x, float) or math.copysign(1, x) == math.copysign(1, y))
                                or (isinstance(x, float) and math.isnan(x) and math.isnan(y)))
        for x, y in zip(a, b))


def test_the_encoding_is_the_min_max_formulation_on_random_and_edge_frames():
    rng = random.Random(4)

    def ir(lo, hi):
        c = rng.random()
        if c < 0.2:
            return None
        if c < 0.35:
            return rng.choice([lo - 5, hi + 5, lo, hi, (lo + hi) / 2 + 0.5, np.float64(300.5), 250, -0.0])
        return rng.uniform(lo - 50, hi + 50)

    def accel():
        if rng.random() < 0.15:
            return rng.choice([19.6133, -19.6133, 19.62, -25.0, 25.0, -0.0, 0.0, np.float64(-3.0005), 2.0005,
                               float("nan")])
        return rng.uniform(-25, 25)

    for _ in range(20000):
        sf = SensorFrame(ir(100, 900), ir(50, 500), ir(200, 1500), (accel(), accel(), accel()),
                         tuple(rng.random() < 0.5 for _ in range(4)), rng.random() < 0.5, rng.random() < 0.5,
                         rng.choice([rng.uniform(-5, 105), 100.0, 0.0, -0.0, 100.25, 37.75]),
                         rng.uniform(6000, 9000))
        assert _same(encode_sensor_values(7, sf), reference(7, sf)), sf


def test_a_nan_distance_is_refused_as_before():
    with pytest.raises(ValueError):
        encode_sensor_values(0, SensorFrame(chest_ir_mm=float("nan")))
    with pytest.raises(ValueError):
        reference(0, SensorFrame(chest_ir_mm=float("nan")))
