"""``--repeat`` on the speed benchmarks and the host reading beside every figure."""

import pytest

from lab.bench.bus import bench_bus
from lab.bench.machine import machine, python_loop_ns
from lab.bench.trial import bench_trial


def test_machine_records_the_load_and_a_python_loop_time():
    m = machine()
    assert m["cores"] >= 1 and m["python"].count(".") == 2
    assert m["load_average_1min"] is None or m["load_average_1min"] >= 0
    # a real timing: positive, and well inside what any host takes for one loop iteration
    assert 1.0 < m["python_loop_ns"] < 10_000.0


def test_machine_records_the_cpu_generation_from_cpuinfo(tmp_path, monkeypatch):
    # two hosts both named "AMD EPYC" can be generations apart: family/model/stepping tell them
    # apart, read from the first processor's block only
    import builtins

    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\ncpu family\t: 26\nmodel\t\t: 2\nmodel name\t: AMD EPYC\n"
                       "stepping\t: 1\n\nprocessor\t: 1\ncpu family\t: 99\n")
    real_open = builtins.open
    monkeypatch.setattr(builtins, "open",
                        lambda f, *a, **k: real_open(cpuinfo if f == "/proc/cpuinfo" else f, *a, **k))
    m = machine()
    assert m["cpu"] == "AMD EPYC" and m["cpu_generation"] == "26/2/1"


def test_the_loop_time_grows_with_what_it_times():
    # the per-iteration figure is the same whatever the iteration count, so a reading is not an
    # artefact of the loop's start-up: 10x the iterations gives the same ns within 3x
    small, large = python_loop_ns(100_000, 3), python_loop_ns(1_000_000, 3)
    assert small / 3 < large < small * 3


def test_bench_bus_repeat_reports_the_best_run_each_run_and_the_median():
    r = bench_bus(ticks=200, vcan="no", repeat=3)
    for bus in ("local", "virtual", "virtual_with_empty_world"):
        runs = r[f"{bus}_ticks_per_s_runs"]
        assert len(runs) == 3 and all(x > 0 for x in runs)
        assert r[f"{bus}_ticks_per_s"] == max(runs)
        assert min(runs) <= r[f"{bus}_ticks_per_s_median"] <= max(runs)
    assert r["local_us_per_tick"] == round(1e6 / r["local_ticks_per_s"], 1)
    phases = r["local_us_per_buffer_by_phase"]
    assert list(phases) == ["body_publish", "runtime_answer", "body_hears_answer", "body_plays_frames"]
    assert all(v > 0 for v in phases.values())
    # the parts are the buffer: their sum is a buffer's time at the figure's rate, within the
    # host's run-to-run spread and the clock calls' cost
    buffer_us = 4 * 1e6 / r["local_ticks_per_s_median"]
    assert 0.5 * buffer_us < sum(phases.values()) < 2.0 * buffer_us
    once = bench_bus(ticks=200, vcan="no")
    assert "local_ticks_per_s_runs" not in once and once["local_ticks_per_s"] > 0
    # the kernels were loaded before the timed runs, and said so (loaded from cache by then)
    k = once["kernels"]
    assert k == {"compiled": False} or (set(k) == {"body_step", "servos", "raster", "camera_pose", "odometry",
                                                   "vision_pose", "vision_segment", "vision_colour",
                                                   "codec", "particles", "ball_filter", "gait"}
                                        and all(isinstance(v["cached"], bool) for v in k.values()))


def test_bench_trial_repeat_gives_the_same_trials_each_time_and_the_best_factor():
    r = bench_trial(trials=1, profile=False, repeat=2)
    assert len(r["realtime_factor_runs"]) == 2
    assert r["realtime_factor"] == max(r["realtime_factor_runs"])
    assert r["trials"] == 1 and r["robot_time_s"] > 0


@pytest.mark.parametrize("fn", [lambda: bench_bus(ticks=10, vcan="no", repeat=0),
                                lambda: bench_trial(trials=1, profile=False, repeat=0)])
def test_a_repeat_below_one_is_refused_by_value(fn):
    with pytest.raises(ValueError, match="repeat must be a positive integer, got 0"):
        fn()


def test_bench_trial_refuses_repeats_that_disagree(monkeypatch):
    # a stand-in for a non-deterministic simulation: the second timed run captures one ball more
    # (the first report is the untimed warm-up run's)
    warm = {"trials": 1, "captures": 0, "robot_time_s": 10.0, "wall_time_s": 1.0, "realtime_factor": 10.0,
            "camera": {"frames": 300}}
    reports = iter([warm, {"trials": 1, "captures": 0, "robot_time_s": 10.0, "wall_time_s": 1.0, "realtime_factor": 10.0,
                     "camera": {"frames": 300}},
                    {"trials": 1, "captures": 1, "robot_time_s": 10.0, "wall_time_s": 1.0, "realtime_factor": 10.0,
                     "camera": {"frames": 300}}])
    monkeypatch.setattr("lab.bench.trial.run_scenario", lambda *a, **k: next(reports))
    with pytest.raises(AssertionError, match="same seed gave different reports"):
        bench_trial(trials=1, profile=False, repeat=2)


def test_bench_vision_reports_the_host_reading_too(capsys):
    import json

    from lab.cli import main

    assert main(["bench", "vision", "--frames", "4", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["machine"]
    assert m["python_loop_ns"] > 0 and "load_average_1min" in m and m["nproc"] == m["cores"]


def test_bench_vision_reports_the_fastest_of_its_timing_passes(capsys):
    import json

    from lab.cli import main

    assert main(["bench", "vision", "--frames", "6", "--passes", "3", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert len(r["ms_per_frame_passes"]) == 3 and r["timing_frames"] == 6
    assert r["ms_per_frame"] == pytest.approx(min(r["ms_per_frame_passes"]), rel=1e-12)
    assert r["ms_per_frame"] == pytest.approx(r["render_ms_per_frame"] + r["vision_ms_per_frame"], rel=1e-12)
    assert min(r["ms_per_frame_passes"]) <= r["ms_per_frame_median"] <= max(r["ms_per_frame_passes"])


def test_run_vision_bench_refuses_a_pass_count_that_is_not_a_positive_integer():
    from vision.bench import run_vision_bench

    for bad in (0, -1, 2.0):
        with pytest.raises(ValueError, match=f"passes must be a positive integer, got {bad!r}"):
            run_vision_bench(sampler=None, n_frames=1, passes=bad)
