"""The learner's gait12 space and the gait engine speak one set of units (issue 12): a policy
is a gait as it stands, and round-trips exactly through a gait file."""

from __future__ import annotations

import tomllib

from hypothesis import given, settings
from hypothesis import strategies as st

from lab.experiments.spaces import GAIT_12D
from lab.experiments.tasks import GAIT_NAMES, gait_params, gait_policy
from runtime.motion import GAITS_DIR, PARAM_BOUNDS, GaitParams, gait_file_text, load_gait


def test_gait12_has_the_gait_engines_units_bounds_and_epsilon_and_starts_at_fig7():
    assert list(GAIT_NAMES) == list(GAIT_12D.names)
    assert list(GAIT_NAMES.values()) == list(PARAM_BOUNDS)
    for p in GAIT_12D.params:
        b = PARAM_BOUNDS[GAIT_NAMES[p.name]]
        assert (p.unit, p.lower, p.upper, p.epsilon) == (b.unit, b.lo, b.hi, b.epsilon), p.name
    # the start policy is the shipped Fig 7 initial gait file, value for value
    assert gait_params(GAIT_12D.to_dict(GAIT_12D.initial)) == load_gait(GAITS_DIR / "kohl_stone_initial.toml")
    assert GAIT_12D.to_dict(GAIT_12D.initial)["locus_skew_multiplier"] == 0.35  # mm/deg, Fig 7's 0.035 cm


_policy = st.fixed_dictionaries({
    p.name: st.floats(p.lower, p.upper, allow_nan=False, allow_infinity=False) for p in GAIT_12D.params})


@settings(max_examples=200, deadline=None)
@given(_policy)
def test_a_policy_round_trips_exactly_space_gait_file_gait_params_space(tmp_path_factory, policy):
    vec = GAIT_12D.to_vector(policy)
    path = tmp_path_factory.mktemp("gait") / "g.toml"
    path.write_text(gait_file_text(gait_params(GAIT_12D.to_dict(vec)), name="g", comments=["a test"]))
    gait = load_gait(path)
    assert isinstance(gait, GaitParams)
    back = GAIT_12D.to_vector(gait_policy(gait))
    assert back.tolist() == vec.tolist()  # exactly, bit for bit


def test_every_shipped_gait_round_trips_through_the_learner_space():
    for path in sorted(GAITS_DIR.glob("*.toml")):
        gait = load_gait(path)
        policy = gait_policy(gait)
        assert GAIT_12D.contains(GAIT_12D.to_vector(policy)), path.name
        assert gait_params(policy) == gait, path.name


def test_a_gait_file_keeps_its_metadata_whatever_the_text_holds():
    gait = load_gait(GAITS_DIR / "kohl_stone_initial.toml")
    text = gait_file_text(gait, name='q"x\\y', source="a\nb", description="ünï", comments=["header", "#two"])
    doc = tomllib.loads(text)
    assert (doc["name"], doc["source"], doc["description"]) == ('q"x\\y', "a\nb", "ünï")
    assert text.startswith("# header\n# #two\n")
    assert GaitParams.from_mapping(doc["gait"]) == gait
