"""Every bad input ends in exit 2 with one line naming file, key and value (issue 13, item 1).

The regression suite is the fault table of issue 13, one case per bad input; the property tests
generate bad values for every key of every scenario table (from the specs in ``lab.sim.scenario``)
and bad number flags.  Everything runs in process through ``lab.cli.main`` with the simulation
and the learner replaced by a trap, so an input that is wrongly accepted fails at once instead of
running; two subprocess cases check that no bad value hangs.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lab.sim.run
import lab.experiments.tasks
import learner.run
from ers7.validation import Bool, Integer, Items, Number, Table, Text
from lab.sim import scenario as scenario_mod
from lab.sim.kinds import acquire as acquire_kind
from lab.sim.kinds import gait_trial as gait_trial_kind
from lab.sim.kinds import posture as posture_kind
from lab.sim.kinds import steer_walk as steer_kind
from lab.sim.kinds import walk as walk_kind
from lab.cli import main
from tests.conftest import ROOT


class Accepted(Exception):
    """The bad input got past validation and something started to run."""


@pytest.fixture
def trapped(monkeypatch):
    """Nothing runs: a simulation or a learning run that starts raises :class:`Accepted`."""
    def boom(*a, **k):
        raise Accepted("the bad input was accepted and the run started")

    monkeypatch.setattr(lab.sim.run, "lockstep_buffer", boom)
    monkeypatch.setattr(lab.experiments.tasks, "run_scenario", boom)
    monkeypatch.setattr(learner.run, "run_learning", boom)


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def toml_doc(doc: dict) -> str:
    """TOML text of ``doc``: scalars first, tables as [a] / [a.b], lists of tables as [[a]]."""
    out: list[str] = []

    def table(prefix: str, d: dict) -> None:
        subs = {k: v for k, v in d.items() if isinstance(v, dict) and prefix in ("", "poses")}
        arrays = {k: v for k, v in d.items() if isinstance(v, list) and v and all(isinstance(x, dict) for x in v)
                  and not prefix}
        out.extend(f"{k} = {toml_value(v)}" for k, v in d.items() if k not in subs and k not in arrays)
        for k, v in subs.items():
            out.append(f"\n[{prefix + '.' if prefix else ''}{k}]")
            table(f"{prefix + '.' if prefix else ''}{k}", v)
        for k, items in arrays.items():
            for item in items:
                out.append(f"\n[[{k}]]")
                out.extend(f"{kk} = {toml_value(vv)}" for kk, vv in item.items())

    table("", doc)
    return "\n".join(out) + "\n"


POSTURE = {"scenario": {"kind": "posture", "max_robot_time_s": 5.0}, "world": {"type": "empty", "start_pose": "a"},
           "poses": {"a": {"neck_pan": 0}}, "keyframes": [{"pose": "a", "move_s": 1.0}]}
WALK = {"scenario": {"kind": "walk", "max_robot_time_s": 30.0},
        "world": {"type": "field", "robot": {"x_mm": -1500.0, "y_mm": 0.0, "heading_deg": 0.0}},
        "walk": {"speed_fraction": 1.0}, "timing": {"traversals": 1, "max_traversal_s": 20.0}}
ACQUIRE = {"scenario": {"kind": "acquire", "max_robot_time_s": 60.0},
           "world": {"type": "field", "camera": True, "robot": {"x_mm": -600.0, "y_mm": 0.0, "heading_deg": 0.0},
                     "ball": {"x_mm": 300.0, "y_mm": 200.0}},
           "acquire": {"trials": 1}, "experimenter": {"random_start": False}}
GAIT_TRIAL = {"scenario": {"kind": "gait-trial", "max_robot_time_s": 60.0},
              "world": {"type": "field", "camera": True},
              "gait_trial": {"landmark_a": "beacon_yellow_left", "landmark_b": "beacon_sky_blue_right"}}
STEER = {"scenario": {"kind": "steer-walk", "max_robot_time_s": 60.0}, "world": {"type": "field", "camera": True},
         "steer": {"target": "goal_yellow"}, "steer_timing": {"traversals": 1, "max_traversal_s": 20.0}}


def with_value(base: dict, table: str, key: str, value) -> dict:
    """A deep copy of ``base`` with ``[table] key = value`` (``table`` dotted, "" for the top)."""
    doc = json.loads(json.dumps(base))
    d = doc
    for part in filter(None, table.split(".")):
        d = d.setdefault(part, {})
    d[key] = value
    return doc


def run_cli(argv: list[str], capsys) -> tuple[int, str]:
    """``ers7 ARGV`` in process: (exit code, stderr)."""
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse
        rc = e.code
    return rc, capsys.readouterr().err


def assert_refused(rc: int, err: str, *needles: str) -> None:
    assert "Traceback" not in err, err
    assert rc == 2, (rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for n in needles:
        assert n in lines[0], (n, lines[0])


def write(tmp_path: Path, doc: dict | str | bytes, name: str = "bad.toml") -> Path:
    p = tmp_path / name
    if isinstance(doc, bytes):
        p.write_bytes(doc)
    else:
        p.write_text(doc if isinstance(doc, str) else toml_doc(doc))
    return p


# --- the fault table --------------------------------------------------------------------------

SCENARIO_CASES = [
    ("camera-no", ACQUIRE, "world", "camera", "no", "[world] camera = 'no': must be true or false"),
    ("max-robot-time-true", POSTURE, "scenario", "max_robot_time_s", True, "[scenario] max_robot_time_s = True"),
    ("drop-rate-true", with_value(POSTURE, "", "faults", {}), "faults", "drop_rate", True,
     "[faults] drop_rate = True: must be a finite number in [0, 1]"),
    ("traversals-1.7", WALK, "timing", "traversals", 1.7, "[timing] traversals = 1.7: must be an integer"),
    ("max-traversal-negative", WALK, "timing", "max_traversal_s", -1, "[timing] max_traversal_s = -1"),
    ("steer-max-traversal-negative", STEER, "steer_timing", "max_traversal_s", -1.0,
     "[steer_timing] max_traversal_s = -1.0"),
    ("speed-fraction-nan", WALK, "walk", "speed_fraction", math.nan, "[walk] speed_fraction = nan"),
    ("battery-inf", ACQUIRE, "world", "battery_s", math.inf, "[world] battery_s = inf"),
    ("speed-fraction-1e9", WALK, "walk", "speed_fraction", 1e9,
     "[walk] speed_fraction = 1000000000.0: must be a finite number in [-1, 1]"),
    ("faults-5", POSTURE, "", "faults", 5, "faults = 5: must be a table"),
    ("start-pose-list", POSTURE, "world", "start_pose", ["a", 1], "[world] start_pose = ['a', 1]"),
    ("battery-0", ACQUIRE, "world", "battery_s", 0, "[world] battery_s = 0"),
    ("robot-off-field", WALK, "world", "robot", {"x_mm": 9000.0, "y_mm": 0.0}, "[world] robot = {'x_mm': 9000.0"),
    ("ball-off-field", ACQUIRE, "world", "ball", {"x_mm": 0.0, "y_mm": -9000.0}, "[world] ball = {"),
    ("ball-no-y", ACQUIRE, "world", "ball", {"x_mm": 0.0}, "[world.ball]: y_mm is missing"),
    ("acquire-trials-0", ACQUIRE, "acquire", "trials", 0, "[acquire] trials = 0: must be an integer in [1, 100000]"),
    ("acquire-sensor", ACQUIRE, "acquire", "capture_sensor", "nose", "[acquire] capture_sensor = 'nose'"),
    ("policy-missing-key", ACQUIRE, "acquire", "policy", {"slowdown_factor": 0.5}, "[acquire.policy]: "),
    ("policy-out-of-range", ACQUIRE, "acquire", "policy",
     {"slowdown_dist_mm": 200.0, "slowdown_factor": 7.0, "capture_angle_deg": 15.0, "capture_dist_mm": 110.0},
     "[acquire.policy] slowdown_factor = 7.0"),
    ("gait-trial-traversals-0", GAIT_TRIAL, "gait_trial", "traversals", 0, "[gait_trial] traversals = 0"),
    ("experimenter-yes", ACQUIRE, "experimenter", "random_start", "yes", "[experimenter] random_start = 'yes'"),
    ("keyframe-move-negative", with_value(POSTURE, "", "keyframes", [{"pose": "a", "move_s": -1.0}]),
     None, None, None, "[keyframes[0]] move_s = -1.0"),
    ("pose-bool", POSTURE, "poses.a", "neck_pan", True, "[poses.a] neck_pan = True"),
    # a DBC-bound value: a JointCommand angle carries only ±135 deg, and arrives only inside
    # ±2.3561 rad (134.994 deg: 2.3562 decodes as 2.3562000000000003, outside the DBC's range)
    ("pose-beyond-the-bus", POSTURE, "poses.a", "neck_pan", 500,
     "[poses.a] neck_pan = 500: must be a finite number in [-134.99, 134.99]"),
    ("silence-shape", with_value(POSTURE, "", "faults", {}), "faults", "silences", [[1.0, 2.0, 3.0]],
     "[faults] silences[0] = [1.0, 2.0, 3.0]: must be [start_s, duration_s]"),
    ("latency-float", with_value(POSTURE, "", "faults", {}), "faults", "latency_ticks", 2.5,
     "[faults] latency_ticks = 2.5: must be an integer"),
    ("unknown-key", WALK, "walk", "sped", 1.0, "[walk] sped = 1.0: unknown key"),
    ("kind-number", POSTURE, "scenario", "kind", 3, "[scenario] kind = 3: must be one of"),
    ("steer-gain-string", STEER, "steer", "heading_gain", "high", "[steer] heading_gain = 'high'"),
    ("steer-traversals-float", STEER, "steer_timing", "traversals", 2.0, "[steer_timing] traversals = 2.0"),
]


@pytest.mark.parametrize("base,table,key,value,needle", [c[1:] for c in SCENARIO_CASES],
                         ids=[c[0] for c in SCENARIO_CASES])
def test_a_bad_scenario_value_exits_2_naming_file_key_and_value(base, table, key, value, needle, tmp_path,
                                                                 trapped, capsys):
    doc = base if key is None else with_value(base, table, key, value)
    p = write(tmp_path, doc)
    assert_refused(*run_cli(["run", str(p)], capsys), f"{p}: ", needle)


GAIT = (ROOT / "runtime/motion/gaits/kohl_stone_initial.toml").read_text()


@pytest.mark.parametrize("argv,needle", [
    (["run", "{bad}"], "is not UTF-8"),
    (["run", "scenarios/walk.toml", "--gait", "{bad}"], "is not UTF-8"),
    (["learn", "{bad}"], "is not UTF-8"),
    (["learn", "--config", "{bad}"], "is not UTF-8"),
], ids=["scenario", "gait", "experiment", "config"])
def test_a_file_that_is_not_utf8_exits_2_naming_it(argv, needle, tmp_path, trapped, capsys):
    p = write(tmp_path, b'[scenario]\nkind = "posture"\nname = "\xff\xfe"\n')
    assert_refused(*run_cli([a.replace("{bad}", str(p)) for a in argv], capsys), str(p), needle)


@pytest.mark.parametrize("old,new,needle", [
    ("locus_time_s = ", "locus_time_s = true #", "locus_time_s = True is not a number"),
    ("locus_time_s = ", "locus_time_s = nan #", "locus_time_s"),
    ("ground_fraction = ", "ground_fraction = 40.0 #", "ground_fraction"),
], ids=["bool", "nan", "out-of-range"])
def test_a_bad_gait_file_exits_2_naming_file_key_and_value(old, new, needle, tmp_path, trapped, capsys):
    assert old in GAIT
    p = write(tmp_path, GAIT.replace(old, new, 1), "gait.toml")
    assert_refused(*run_cli(["run", "scenarios/walk.toml", "--gait", str(p)], capsys), str(p), needle)


EXPERIMENT = (ROOT / "experiments/abstract_amoeba.toml").read_text()
LAYERED = (ROOT / "experiments/chin-pinch-short.toml").read_text()


@pytest.mark.parametrize("text,old,new,needle", [
    (EXPERIMENT, "budget_evaluations = 350", "budget_evaluations = true", "budget_evaluations = True"),
    (EXPERIMENT, "budget_evaluations = 350", "budget_evaluations = 3.5", "budget_evaluations = 3.5"),
    (EXPERIMENT, "seed = 1", "seed = -1", "seed = -1"),
    (EXPERIMENT, "noise = 0.1", "noise = nan", "noise"),
    (LAYERED, "seed = 0", "seed = true", "seed = True"),
    (LAYERED, "traversals = 3", "traversals = 1.7", "traversals = 1.7"),
], ids=["budget-bool", "budget-float", "seed-negative", "noise-nan", "layered-seed-bool", "layered-traversals"])
def test_a_bad_experiment_file_exits_2_naming_key_and_value(text, old, new, needle, tmp_path, trapped, capsys):
    assert old in text
    p = write(tmp_path, text.replace(old, new, 1), "exp.toml")
    assert_refused(*run_cli(["learn", str(p)], capsys), needle)


@pytest.mark.parametrize("task,option,needle", [
    ("acquisition", "trials=1.7", "task.trials = 1.7: must be an integer"),
    ("acquisition", "trials=0", "task.trials = 0"),
    ("acquisition", 'capture_sensor="nose"', "task.capture_sensor = 'nose'"),
    ("acquisition", "trial_timeout_s=true", "task.trial_timeout_s = True"),
    ("gait-speed", "traversals=1.7", "task.traversals = 1.7"),
    ("gait-speed", "max_traversal_s=true", "task.max_traversal_s = True"),
    ("gait-speed", "max_traversal_s=-1", "task.max_traversal_s = -1"),
    ("gait-speed", "steer=no", "task.steer = 'no': must be true or false"),
    ("gait-speed", "heading_offset_deg=NaN", "task.heading_offset_deg = nan"),
])
def test_a_bad_task_option_exits_2_naming_it(task, option, needle, trapped, capsys):
    rc, err = run_cli(["learn", "--task", task, "--optimiser", "policy_gradient", "--task-option", option,
                       "--no-progress"], capsys)
    assert_refused(rc, err, needle)


@pytest.mark.parametrize("optimiser,option,needle", [
    ("policy_gradient", "eta=true", "optimiser.eta = True: must be a finite number"),
    ("policy_gradient", 'eta="1"', "optimiser.eta = '1'"),
    ("policy_gradient", "t=true", "optimiser.t = True: must be an integer"),
    ("amoeba", "max_contractions=true", "optimiser.max_contractions = True"),
    ("hill_climbing", 'include_base="no"', "optimiser.include_base = 'no'"),
])
def test_a_bad_optimiser_option_exits_2_naming_it(optimiser, option, needle, trapped, capsys):
    rc, err = run_cli(["learn", "--task", "abstract", "--optimiser", optimiser, "--optimiser-option", option,
                       "--no-progress"], capsys)
    assert_refused(rc, err, needle)


@pytest.mark.parametrize("argv,needle", [
    (["run", "scenarios/posture.toml", "--snapshot", "/proc/x.png"], "--snapshot '/proc/x.png': cannot write"),
    (["run", "scenarios/posture.toml", "--record", "/proc/x.log"], "--record '/proc/x.log': cannot write"),
    (["run", "scenarios/posture.toml", "--video", "/proc/x.mp4"], "--video '/proc/x.mp4': cannot write"),
    (["run", "scenarios/posture.toml", "--record", "{file}/x.log"], "is a file, not a folder"),
    (["run", "scenarios/posture.toml", "--snapshot", "{file}/sub/x.png"], "is a file, not a folder"),
    (["run", "scenarios/posture.toml", "--record", "{dir}"], "is a folder"),
    (["learn", "--task", "abstract", "--optimiser", "amoeba", "--run-dir", "/proc/run"], "--run-dir '/proc/run'"),
    (["learn", "--task", "abstract", "--optimiser", "amoeba", "--run-dir", "{file}/run"], "is a file"),
    (["bench", "landscape", "--png", "{file}/x.png"], "--png"),
    (["bench", "acquisition", "--out", "/proc/acq"], "--out '/proc/acq'"),
    (["bench", "abstract", "--out", "{file}"], "--out"),
    (["bench", "vision", "--frames", "0"], "argument --frames: '0' must be >= 1"),
    (["bench", "vision", "--table", "{file}"], "too short for a colour table"),
    (["bench", "vision", "--passes", "0"], "argument --passes: '0' must be >= 1"),
    (["learn", "export", "{dir}", "--policy", "/proc/p.json"], "--policy '/proc/p.json'"),
    (["run", "scenarios/posture.toml", "--seed", "1.5"], "'1.5' is not an integer"),
    (["run", "does-not-exist.toml"], "'does-not-exist.toml' does not exist"),
    (["run", "{dir}"], "cannot read it"),
    (["run", "scenarios/posture.toml", "--record", "{loop}/x.log"], "is a symlink loop"),
    (["run", "scenarios/posture.toml", "--report", "{loop}"], "is a symlink loop"),
    (["run", "scenarios/posture.toml", "--report", "/dev/null"], "is not a regular file"),
    (["export", "{file}", "--mcap", "{loop}"], "is a symlink loop"),
    (["export", "{file}", "--mcap", "{dir}"], "is a folder"),
    (["export", "{file}", "--mcap", "{file}/x.mcap"], "is a file, not a folder"),
    (["learn", "--task", "abstract", "--optimiser", "amoeba", "--run-dir", "{loop}/run"], "is a symlink loop"),
], ids=["snapshot-proc", "record-proc", "video-proc", "record-under-file", "snapshot-under-file",
        "record-is-dir", "run-dir-proc", "run-dir-under-file", "png-under-file", "bench-out-proc",
        "abstract-out-file", "vision-frames-0", "vision-table-not-a-table", "vision-passes-0", "export-proc", "seed-float",
        "no-scenario", "scenario-is-dir", "record-in-loop", "report-loop", "report-device", "mcap-loop",
        "mcap-dir", "mcap-under-file", "run-dir-in-loop"])
def test_a_bad_flag_or_output_path_exits_2_before_anything_runs(argv, needle, tmp_path, trapped, capsys):
    f = tmp_path / "a-file.txt"
    f.write_text("x")
    loop = tmp_path / "loop-a"
    loop.symlink_to(tmp_path / "loop-b")
    (tmp_path / "loop-b").symlink_to(loop)
    argv = [a.replace("{file}", str(f)).replace("{dir}", str(tmp_path)).replace("{loop}", str(loop)) for a in argv]
    assert_refused(*run_cli(argv, capsys), needle)


def test_a_snapshot_that_cannot_be_written_is_not_reported(tmp_path):
    from fieldsim.field_world import FieldWorld
    from lab.media.video import RunRecorder
    from ers7.errors import ConfigError

    rec = RunRecorder(FieldWorld().field.geometry, snapshot=tmp_path / "x.png")
    rec.on_tick(0, {}, None, "")
    rec.snapshot = Path("/proc/x.png")  # the folder went away after the check
    with pytest.raises(ConfigError, match="could not be written"):
        rec.close()


# --- properties ------------------------------------------------------------------------------

# strings TOML can hold: no control characters or lone surrogates (those are bad TOML, tested apart)
TEXT = st.text(st.characters(blacklist_categories=("Cc", "Cs")), max_size=6)


def _bad_values(spec) -> st.SearchStrategy:
    """Values ``spec`` must refuse."""
    wrong_type = st.one_of(TEXT, st.lists(st.integers(), max_size=2),
                           st.dictionaries(st.sampled_from("ab"), st.integers(), max_size=1))
    if isinstance(spec, Number):
        out = [wrong_type, st.booleans(), st.sampled_from([math.nan, math.inf, -math.inf])]
        if spec.hi < math.inf:
            out.append(st.floats(min_value=spec.hi, exclude_min=not spec.hi_open, max_value=1e300))
        if spec.lo > -math.inf:
            out.append(st.floats(max_value=spec.lo, exclude_max=not spec.lo_open, min_value=-1e300))
        return st.one_of(out)
    if isinstance(spec, Integer):
        out = [wrong_type, st.booleans(), st.floats(allow_nan=True).filter(lambda v: not v.is_integer())]
        if spec.lo is not None:
            out.append(st.integers(max_value=spec.lo - 1, min_value=spec.lo - 10**6))
        if spec.hi is not None:
            out.append(st.integers(min_value=spec.hi + 1, max_value=spec.hi + 10**6))
        return st.one_of(out)
    if isinstance(spec, Bool):
        return st.one_of(wrong_type, st.integers(), st.floats(allow_nan=False), st.sampled_from(["no", "true", ""]))
    if isinstance(spec, Text):
        bad = [st.integers(), st.booleans(), st.lists(TEXT, max_size=2)]
        if spec.choices:
            bad.append(TEXT.filter(lambda s: s not in spec.choices))
        return st.one_of(bad)
    if isinstance(spec, (Table, Items)):
        return st.one_of(st.integers(), TEXT, st.booleans())
    raise TypeError(spec)


def _keys():
    """(base scenario, table, key, spec) for every key of every table the scenario specs name."""
    top = {**scenario_mod.COMMON_TABLES, **posture_kind.KIND.tables}
    tables = [(POSTURE, "scenario", scenario_mod.SCENARIO_KEYS), (ACQUIRE, "world", scenario_mod.WORLD_KEYS),
              (WALK, "walk", walk_kind.WALK_KEYS), (WALK, "timing", walk_kind.TIMING_KEYS),
              (ACQUIRE, "acquire", acquire_kind.ACQUIRE_KEYS), (GAIT_TRIAL, "gait_trial", gait_trial_kind.GAIT_TRIAL_KEYS),
              (ACQUIRE, "experimenter", acquire_kind.EXPERIMENTER_KEYS),
              (with_value(POSTURE, "", "faults", {}), "faults", scenario_mod.FAULT_KEYS),
              (STEER, "steer", steer_kind.STEER_KEYS), (STEER, "steer_timing", steer_kind.STEER_TIMING_KEYS),
              (POSTURE, "", {k: v for k, v in top.items() if k != "scenario"})]
    return [(b, t, k, s) for b, t, fields in tables for k, s in sorted(fields.items())
            if not (t == "scenario" and k in ("name", "description"))]  # any string names a scenario


KEYS = _keys()


@settings(max_examples=int(os.environ.get("ERS7_PROPERTY_EXAMPLES", 150)), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_property_any_bad_scenario_value_exits_2_in_one_line(data, tmp_path, trapped, capsys):
    base, table, key, spec = data.draw(st.sampled_from(KEYS), label="key")
    value = data.draw(_bad_values(spec), label="value")
    if table == "" and key == "keyframes" and value == []:
        return
    p = write(tmp_path, with_value(base, table, key, value))
    assert_refused(*run_cli(["run", str(p)], capsys), f"{p}: ", key)


def _valid_seconds(text: str) -> bool:
    try:
        v = float(text)
    except ValueError:
        return False
    return math.isfinite(v) and v > 0


def _valid_count(text: str) -> bool:
    try:
        return int(text) >= 0
    except ValueError:
        return False


def _valid_positive(text: str) -> bool:
    return _valid_count(text) and int(text) >= 1


FLAGS = [(["run", "scenarios/posture.toml", "--seed"], _valid_count),
         (["sim", "--wait-s"], _valid_seconds), (["robot", "--max-wall-s"], _valid_seconds),
         (["sim", "--lockstep-timeout-s"], _valid_seconds), (["bench", "bus", "--ticks"], _valid_positive),
         (["bench", "trial", "--trials"], _valid_positive)]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(flag=st.sampled_from(FLAGS),
       text=st.one_of(TEXT, st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e999", "0x10", "1.5", " 3", "-"])))
def test_property_a_bad_number_flag_exits_2_in_one_line(flag, text, trapped, capsys):
    argv, valid = flag
    if valid(text):
        return  # a valid value would run
    rc, err = run_cli([*argv, text], capsys)
    assert "Traceback" not in err and rc == 2 and len(err.strip().splitlines()) == 1, (argv, text, rc, err)


# --- no hang, in a real process ----------------------------------------------------------------

@pytest.mark.parametrize("args", [["sim", "--wait-s", "nan"], ["run", "{bad}"]], ids=["wait-nan", "bad-scenario"])
def test_no_bad_input_hangs_or_prints_a_traceback(args, tmp_path):
    p = write(tmp_path, with_value(WALK, "timing", "max_traversal_s", -1))
    cmd = [sys.executable, "-m", "lab.cli", *[a.replace("{bad}", str(p)) for a in args]]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
