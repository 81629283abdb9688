"""The Gymnasium environments (lab.gym.envs): Gymnasium's own checker, seeded determinism, a capture
by a scripted agent, close() leaving nothing open, and both under AsyncVectorEnv.

Kept short (a few seconds of robot time, trials cut at 8 s): about 30 s on a loaded 2-core machine.
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
import threading

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lab.gym.envs
from ers7.errors import ConfigError
from lab.gym.envs import OBSERVATION_NAMES
from lab.paths import SCENARIOS_DIR
from lab.sim.scenario import load_scenario
from tests.conftest import ROOT, ideal_robot

POLICY_KW = {"trial_timeout_s": 8.0, "trials_per_episode": 3}
INITIAL = np.array([200.0, 0.8, 15.0, 110.0, 90.0], dtype=np.float32)  # seed 000's initial policy


def fig3_agent(obs: np.ndarray) -> dict:
    """A plain Fig 3 by hand: turn to find the ball, walk at it with the head on it, capture near."""
    o = dict(zip(OBSERVATION_NAMES, obs))
    a = {"legs": 2, "walk": np.zeros(2, np.float32), "turn_rate_rad_s": np.array([1.5], np.float32),
         "head": np.array([-0.26, 0.0, 0.0], np.float32), "capture": 0}
    if o["ball_valid"]:
        b, d = float(o["ball_bearing_rad"]), float(o["ball_distance_mm"])
        a["head"] = np.array([0.0, np.clip(b, -1.5, 1.5), -0.26], np.float32)
        if abs(b) > math.radians(60):
            a["turn_rate_rad_s"][0] = math.copysign(1.5, b)
        else:
            a["legs"] = 1
            a["walk"] = np.array([0.8 if d > 200 else 0.5, np.clip(math.degrees(b), -90, 90)], np.float32)
        a["capture"] = int(d < 130 and abs(b) < math.radians(20))
    return a


def rollout(env, seed: int, steps: int):
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        action = env.action_space.sample()
        action["capture"] = 0  # a random capture would end the episode within a second
        obs, r, term, trunc, info = env.step(action)
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            break
    return out


def same(a, b) -> bool:
    return gym.utils.env_checker.data_equivalence(a, b, exact=True)


def test_both_ids_are_registered_on_import():
    assert "ers7/Acquisition-v0" in gym.registry and "ers7/AcquisitionPolicy-v0" in gym.registry
    assert gym.spec("ers7/Acquisition-v0").entry_point == "lab.gym.envs:AcquisitionEnv"
    assert gym.spec("ers7/AcquisitionPolicy-v0").entry_point == "lab.gym.envs:AcquisitionPolicyEnv"
    # the episode lengths are in the spec, equal to the envs' own default limits
    assert gym.spec("ers7/Acquisition-v0").max_episode_steps == 1875  # 60 s of 32 ms buffers
    assert gym.spec("ers7/AcquisitionPolicy-v0").max_episode_steps == 12  # the seeds' 12 trials


def test_acquisition_env_passes_gymnasiums_checker():
    env = gym.make("ers7/Acquisition-v0", max_episode_s=2.0)
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


def test_acquisition_policy_env_passes_gymnasiums_checker():
    env = gym.make("ers7/AcquisitionPolicy-v0", **POLICY_KW)
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


def test_two_seeded_acquisition_rollouts_are_equal_and_another_seed_differs():
    a, b = gym.make("ers7/Acquisition-v0"), gym.make("ers7/Acquisition-v0")
    try:
        ra, rb = rollout(a, 7, 150), rollout(b, 7, 150)
        assert same(ra, rb)
        assert len(ra) == 151 and not same(rollout(a, 8, 150), ra)  # a random start elsewhere
    finally:
        a.close()
        b.close()


def test_two_seeded_policy_rollouts_are_equal():
    a, b = (gym.make("ers7/AcquisitionPolicy-v0", **POLICY_KW) for _ in range(2))
    try:
        ra = [a.reset(seed=3)] + [a.step(INITIAL) for _ in range(2)]
        rb = [b.reset(seed=3)] + [b.step(INITIAL) for _ in range(2)]
        assert same(ra, rb)
        assert ra[1][4]["trial_seed"] != ra[2][4]["trial_seed"]
        assert ra[1][4]["policy"]["capture_dist_mm"] == 110.0
    finally:
        a.close()
        b.close()


def test_a_scripted_fig3_agent_captures_and_is_rewarded(ideal_colour_table):
    # the reward's plumbing, on the ideal robot (on the fitted world this seed's trial is lost)
    sc = ideal_robot(load_scenario(SCENARIOS_DIR / "acquire.toml"), ideal_colour_table)
    env = gym.make("ers7/Acquisition-v0", scenario=sc)
    try:
        obs, _ = env.reset(seed=3)
        total, steps = 0.0, 0
        while True:
            obs, r, term, trunc, info = env.step(fig3_agent(obs))
            total, steps = total + r, steps + 1
            if term or trunc:
                break
        assert term and total == 1.0 and info["captured"] and info["ball_held_truth"]
        assert obs[OBSERVATION_NAMES.index("capturing")] == 1.0
        assert info["robot_time_s"] == pytest.approx(steps * 0.032)  # one step, one 32 ms buffer
        with pytest.raises(gym.error.ResetNeeded):
            env.step(fig3_agent(obs))
    finally:
        env.close()


def test_box_actions_map_onto_the_dict_action_bounds_bins_and_clipping():
    lo, hi = lab.gym.envs.BoxActions.to_dict(-np.ones(8)), lab.gym.envs.BoxActions.to_dict(np.ones(8))
    env = gym.make("ers7/Acquisition-v0")
    space = env.unwrapped.action_space
    env.close()
    for key in ("walk", "turn_rate_rad_s", "head"):
        np.testing.assert_allclose(lo[key], space[key].low, rtol=1e-6)
        np.testing.assert_allclose(hi[key], space[key].high, rtol=1e-6)
    assert (lo["legs"], lo["capture"], hi["legs"], hi["capture"]) == (0, 0, 2, 1)
    legs = [lab.gym.envs.BoxActions.to_dict(np.r_[x, np.zeros(7)])["legs"] for x in (-0.34, -0.33, 0.33, 0.34, 7.0)]
    assert legs == [0, 1, 1, 2, 2]  # three equal bins; beyond +1 clipped to turn
    assert lab.gym.envs.BoxActions.to_dict(np.r_[np.zeros(3), 5.0, np.zeros(4)])["turn_rate_rad_s"][0] == \
        pytest.approx(lab.gym.envs.MAX_TURN_RATE_RAD_S)
    for bad in (np.zeros(7), np.r_[np.nan, np.zeros(7)]):
        with pytest.raises(ValueError, match="need 8 finite numbers"):
            lab.gym.envs.BoxActions.to_dict(bad)
    other = gym.make("ers7/AcquisitionPolicy-v0", **POLICY_KW)
    try:
        with pytest.raises(ConfigError, match="BoxActions wraps ers7/Acquisition-v0"):
            lab.gym.envs.BoxActions(other)
    finally:
        other.close()


def test_a_box_action_rollout_is_the_dict_rollout_of_its_mapped_actions():
    box = lab.gym.envs.BoxActions(gym.make("ers7/Acquisition-v0", max_episode_s=2.0))
    plain = gym.make("ers7/Acquisition-v0", max_episode_s=2.0)
    try:
        assert box.action_space == gym.spaces.Box(-1.0, 1.0, (8,), np.float32)
        box.action_space.seed(4)
        actions = [box.action_space.sample() for _ in range(20)]
        for a in actions:
            a[7] = -1.0  # no capture: it would end the episode early
        ob, _ = box.reset(seed=2)
        op, _ = plain.reset(seed=2)
        assert same(ob, op)
        for a in actions:
            rb, rp = box.step(a), plain.step(lab.gym.envs.BoxActions.to_dict(a))
            assert same(rb, rp)
        assert not same(ob, rb[0])  # the robot moved: the rollout is not trivially equal
    finally:
        box.close()
        plain.close()

def test_rgb_array_renders_the_robots_camera():
    env = gym.make("ers7/Acquisition-v0", render_mode="rgb_array")
    try:
        env.reset(seed=3)
        im = env.render()
        assert im.shape == (160, 208, 3) and im.dtype == np.uint8 and im.max() > 0
    finally:
        env.close()
    assert lab.gym.envs.AcquisitionEnv().render() is None


def test_close_ends_the_thread_and_the_camera_ring_and_is_idempotent():
    threads = threading.active_count()
    env = lab.gym.envs.AcquisitionEnv()
    env.reset(seed=1)
    env.step(env.action_space.sample())
    first = env._ep.node.camera.ring.name
    env.reset(seed=2)  # the first episode's stack closes here
    second = env._ep.node.camera.ring.name
    assert threading.active_count() == threads + 1
    assert not os.path.exists(f"/dev/shm/{first}") and os.path.exists(f"/dev/shm/{second}")
    env.close()
    env.close()
    assert threading.active_count() == threads
    assert not os.path.exists(f"/dev/shm/{second}")
    with pytest.raises(gym.error.ResetNeeded):
        env.step(env.action_space.sample())


def test_bad_arguments_are_refused_with_the_value():
    from ers7.errors import ConfigError

    with pytest.raises(ConfigError, match="-1"):
        lab.gym.envs.AcquisitionEnv(max_episode_s=-1)
    with pytest.raises(ConfigError, match="'can'"):
        lab.gym.envs.AcquisitionEnv(bus="can")
    with pytest.raises(ConfigError, match="need 'acquire'"):
        lab.gym.envs.AcquisitionEnv(scenario=ROOT / "scenarios" / "posture.toml")
    with pytest.raises(ConfigError, match="0"):
        lab.gym.envs.AcquisitionPolicyEnv(trials_per_episode=0)
    with pytest.raises(ConfigError, match="'60'"):
        lab.gym.envs.AcquisitionPolicyEnv(trial_timeout_s="60")
    env = lab.gym.envs.AcquisitionPolicyEnv(**POLICY_KW)
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="5 finite values"):
            env.step(np.zeros(3))
    finally:
        env.close()


def test_a_failure_in_the_simulation_reaches_the_caller_and_leaks_nothing(monkeypatch):
    calls = []

    from lab.sim.session import Session

    step = Session.step

    def failing(session):
        calls.append(1)
        if len(calls) > 3:
            raise RuntimeError("servo on fire")
        step(session)

    monkeypatch.setattr(Session, "step", failing)
    threads = threading.active_count()
    env = lab.gym.envs.AcquisitionEnv()
    env.reset(seed=0)
    action = env.action_space.sample()
    action["capture"] = 0
    env.step(action)
    env.step(action)
    with pytest.raises(lab.gym.envs.EnvError, match="servo on fire"):
        env.step(action)
    with pytest.raises(lab.gym.envs.EnvError, match="not running"):
        env.step(action)
    env.close()
    assert threading.active_count() == threads


@pytest.mark.parametrize("env_id, kwargs, steps", [
    ("lab.gym.envs:ers7/Acquisition-v0", {"max_episode_s": 5.0}, 5),
    ("lab.gym.envs:ers7/AcquisitionPolicy-v0", POLICY_KW, 2),
])
def test_async_vector_env_of_two(env_id, kwargs, steps):
    # spawned workers: "lab.gym.envs:" makes gymnasium import (and so register) the module there
    fns = [functools.partial(gym.make, env_id, **kwargs) for _ in range(2)]
    envs = gym.vector.AsyncVectorEnv(fns, context="spawn")
    try:
        obs, _ = envs.reset(seed=[11, 12])
        assert obs.shape[0] == 2
        envs.action_space.seed(0)
        for _ in range(steps):
            obs, rew, term, trunc, _ = envs.step(envs.action_space.sample())
            assert obs.shape[0] == 2 and rew.shape == (2,)
    finally:
        envs.close()


def test_the_bandit_example_runs_quick_and_saves_its_curve(tmp_path):
    png = tmp_path / "curve.png"
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "acquisition_bandit.py"), "--quick",
                        "--out", str(png)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 1000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "best arm" in r.stdout


def test_random_exploration_is_not_cut_short_by_the_sticky_capture_behind_its_gate():
    def episode_steps(**kwargs):
        env = gym.make("ers7/Acquisition-v0", **kwargs)
        try:
            env.reset(seed=7)
            env.action_space.seed(7)
            steps, done, capturing = 0, False, 0
            while not done and steps < 400:
                obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
                capturing = max(capturing, int(obs[OBSERVATION_NAMES.index("capturing")]))
                steps += 1
                done = terminated or truncated
            return steps, done, capturing
        finally:
            env.close()

    steps, done, _ = episode_steps()
    assert done and steps < 60  # a sampled capture = 1 ends the episode at once
    steps_gated, done_gated, capturing = episode_steps(capture_within_mm=150.0)
    assert steps_gated > 5 * steps and (not done_gated or capturing)  # it explores; a capture only near the ball
    with pytest.raises(ConfigError, match="capture_within_mm"):
        gym.make("ers7/Acquisition-v0", capture_within_mm=-1.0)
