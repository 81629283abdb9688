"""`ers7 bench landing`: the seeds' acquisition policies compared through the whole stack."""

from __future__ import annotations

import pytest

from lab.bench.landing import LANDING_POLICIES, bench_landing
from ers7.errors import ConfigError


def test_the_landing_table_is_the_same_on_one_robot_and_on_two():
    one = bench_landing(trials=2, seeds=(1,), robots=1, progress=False)
    two = bench_landing(trials=2, seeds=(1,), robots=2, progress=False)
    assert one["cells"] == two["cells"]
    assert set(one["policies"]) == {label for label, _ in LANDING_POLICIES["head_tilt"]}
    for p in one["policies"].values():
        assert p["trials"] == 2 and 0 <= p["captures"] <= 2
        lo, hi = p["wilson95"]
        assert 0.0 <= lo <= p["rate"] <= hi <= 1.0


@pytest.mark.parametrize("kw,match", [
    ({"capture_sensor": "paw"}, "capture_sensor 'paw'"),
    ({"trials": 0}, "trials 0"),
    ({"robots": 0}, "robots 0"),
    ({"seeds": ()}, "seeds"),
])
def test_bad_landing_arguments_are_refused_by_name(kw, match):
    with pytest.raises(ConfigError, match=match):
        bench_landing(progress=False, **kw)
