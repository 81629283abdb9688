"""``lab.bench.budget``: the trial's parts in ms a buffer add up, nest, and leave no timer behind."""

from __future__ import annotations

import pytest

from lab.bench.budget import PARTS, format_budget, trial_budget


def test_the_parts_nest_inside_the_buffer_and_the_methods_are_restored():
    before = [cls.__dict__[name] for cls, name, _, _ in PARTS]
    b = trial_budget(trials=1, repeat=1)
    assert [cls.__dict__[name] for cls, name, _, _ in PARTS] == before
    ms = b["parts_ms_per_buffer"]
    assert b["buffers"] > 100 and b["camera_frames"] > 100
    assert all(v > 0 for v in ms.values()), ms
    for inner, outer in b["inside"].items():
        assert ms[inner] < ms[outer]
    tops = [p for _, _, p, outer in PARTS if outer is None] + ["everything else"]
    assert sum(ms[p] for p in tops) == pytest.approx(b["ms_per_buffer"], rel=1e-9)
    assert b["ms_per_buffer"] == pytest.approx(1e3 * b["wall_time_s"] / (b["robot_time_s"] / 0.032), rel=1e-9)
    text = format_budget(b)
    assert "of which render" in text and "everything else" in text


@pytest.mark.parametrize("kw", [{"trials": 0}, {"repeat": 0}, {"trials": 1.5}])
def test_a_count_below_one_is_refused_by_name(kw):
    name, v = next(iter(kw.items()))
    with pytest.raises(ValueError, match=f"{name} must be a positive integer, got {v!r}"):
        trial_budget(**kw)
