"""The link's sample records: the fast constructors make exactly what the dataclass makes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from runtime.frames import JointState, Sensors


def test_joint_state_from_array_is_the_dataclass_of_its_values():
    a = np.arange(18, dtype=float)
    j = JointState.from_array(a)
    want = JointState(0, a[1:16], 16, 17)
    assert vars(j).keys() == vars(want).keys() and repr(j) == repr(want)
    assert (j.tick, j.fault_bits, j.saturated_bits) == (0, 16, 17)
    assert type(j.tick) is int and type(j.fault_bits) is int
    assert np.shares_memory(j.angles_rad, a) and np.array_equal(j.angles_rad, a[1:16])
    with pytest.raises(dataclasses.FrozenInstanceError):
        j.tick = 3


@pytest.mark.parametrize("flags,switches", [(0, 0), (7, 63), (5, 18), (2, 33)])
def test_sensors_from_values_is_the_dataclass_of_its_values(flags, switches):
    v = (12.0, 300.0, 120.0, 900.0, 0.125, -9.5, 9.807, float(switches), float(flags), 99.5, 8123.0)
    s = Sensors.from_values(v)
    want = Sensors(12, None if flags & 1 else 300.0, None if flags & 2 else 120.0,
                   None if flags & 4 else 900.0, (0.125, -9.5, 9.807),
                   tuple(bool(switches >> i & 1) for i in range(4)), bool(switches & 16),
                   bool(switches & 32), 99.5, 8123.0)
    assert s == want and repr(s) == repr(want) and hash(s) == hash(want)
    assert type(s.tick) is int and all(type(x) is bool for x in s.paws)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.chin = True
