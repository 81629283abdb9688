"""ers7.validation.check_number: its float fast path decides exactly as the general rule does."""

import math

import numpy as np
import pytest

from ers7.errors import ConfigError
from ers7.validation import check_number


def _rule(value, lo, hi, lo_open, hi_open):
    """The rule as documented: a finite real number (not a bool) within the bounds, as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    v = float(value)
    ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    return v if ok else None


VALUES = [0.0, -0.0, 0.5, 1.0, -1.0, 1e308, -1e308, 5e-324, math.inf, -math.inf, math.nan, 2, True, False,
          np.float64(0.5), np.float32(0.25), np.int64(3), "0.5", None]
BOUNDS = [(-math.inf, math.inf), (0.0, 1.0), (-1.0, 0.0), (0.5, 0.5), (0.0, math.inf)]


@pytest.mark.parametrize("lo,hi", BOUNDS)
@pytest.mark.parametrize("lo_open,hi_open", [(False, False), (True, False), (False, True), (True, True)])
def test_every_value_is_accepted_or_refused_as_the_rule_says(lo, hi, lo_open, hi_open):
    for value in VALUES:
        want = _rule(value, lo, hi, lo_open, hi_open)
        if want is None:
            with pytest.raises(ConfigError, match="must be a finite number"):
                check_number("Owner", "name", value, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open)
        else:
            got = check_number("Owner", "name", value, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open)
            assert type(got) is float and math.copysign(1.0, got) == math.copysign(1.0, want) and got == want


def test_the_message_names_the_owner_the_field_and_the_bound():
    with pytest.raises(ConfigError, match=r"HeadPosture.tilt1_rad = 5.0: must be a finite number in \[-1.309, 0\]"):
        from runtime.motion.requests import HeadPosture  # noqa: PLC0415

        HeadPosture(tilt1_rad=5.0)
