"""Epsilon-greedy over a few chin-pinch policies on ``ers7/AcquisitionPolicy-v0``, with its learning curve.

Each step of the environment is one seed 000 Fig 3 acquisition trial through the whole stack
(bus, body, camera, vision, behaviour); the reward is 1 when the robot counts a capture.  The
bandit's arms are a few five-parameter policies; it plays the arm with the best capture rate so
far, or with probability ``--epsilon`` a random one, for ``--budget`` trials, and saves the
running capture rate and each arm's estimate as a PNG::

    .venv/bin/python examples/acquisition_bandit.py --budget 48 --out bandit.png   # ~1 min on a free core
    .venv/bin/python examples/acquisition_bandit.py --quick                        # 6 short trials

Deterministic: the same ``--seed`` gives the same trials, choices and curve.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

from behaviors.acquisition_policy import SEED000_INITIAL
import lab.gym.envs  # noqa: F401  -- registers ers7/Acquisition-v0 and ers7/AcquisitionPolicy-v0

#: (label, slowdown_dist_mm, slowdown_factor, capture_angle_deg, capture_dist_mm, turn_cutoff_deg)
ARMS = (
    ("seed000 initial", *SEED000_INITIAL.to_dict().values()),
    ("seed000 learned (gait A)", 193.0, 1.0, 32.0, 155.0, 80.0),
    ("capture late", 200.0, 0.8, 15.0, 70.0, 90.0),
    ("capture early, wide", 300.0, 0.6, 40.0, 200.0, 60.0),
)


def run(budget: int, epsilon: float, seed: int, trial_timeout_s: float) -> dict:
    """Play the bandit for ``budget`` trials; returns the rewards, the arms played and the counts."""
    rng = np.random.default_rng(seed)
    env = gym.make("ers7/AcquisitionPolicy-v0", trial_timeout_s=trial_timeout_s, trials_per_episode=budget)
    counts, wins = np.zeros(len(ARMS)), np.zeros(len(ARMS))
    rewards, played = [], []
    try:
        env.reset(seed=seed)
        for t in range(budget):
            untried = np.flatnonzero(counts == 0)
            if untried.size:                      # every arm once first
                k = int(untried[0])
            elif rng.random() < epsilon:
                k = int(rng.integers(len(ARMS)))
            else:
                k = int(np.argmax(wins / counts))
            _, r, _, _, info = env.step(np.array(ARMS[k][1:], dtype=np.float32))
            counts[k] += 1
            wins[k] += r
            rewards.append(r)
            played.append(k)
            print(f"trial {t + 1:3d}: {ARMS[k][0]:26s} -> {info['outcome']}", flush=True)
    finally:
        env.close()
    return {"rewards": np.array(rewards), "played": np.array(played), "counts": counts, "wins": wins}


def plot(res: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = res["rewards"]
    t = np.arange(1, len(r) + 1)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    a.plot(t, np.cumsum(r) / t, label="all trials so far")
    a.scatter(t, r, c=res["played"], cmap="tab10", vmin=0, vmax=9, s=12, label="trial (colour: arm)")
    a.set(xlabel="trial", ylabel="capture rate (captures / trials)", ylim=(-0.05, 1.05),
          title="epsilon-greedy on ers7/AcquisitionPolicy-v0")
    a.legend(loc="lower right")
    est = np.divide(res["wins"], res["counts"], out=np.zeros_like(res["wins"]), where=res["counts"] > 0)
    b.barh([f"{lab} (n={int(n)})" for (lab, *_), n in zip(ARMS, res["counts"])], est,
           color=[plt.get_cmap("tab10")(k) for k in range(len(ARMS))])
    b.set(xlabel="capture rate (captures / trials)", xlim=(0, 1), title="each arm's estimate")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--budget", type=int, default=48, help="trials in all (default 48)")
    p.add_argument("--epsilon", type=float, default=0.2, help="chance of a random arm (default 0.2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--trial-timeout-s", type=float, default=60.0, help="robot seconds before a trial times out")
    p.add_argument("--out", type=Path, default=Path("acquisition_bandit.png"), help="the curve (PNG)")
    p.add_argument("--quick", action="store_true", help="6 trials of at most 10 s: a smoke test")
    a = p.parse_args(argv)
    if a.quick:
        a.budget, a.trial_timeout_s = 6, 10.0
    if a.budget < 1 or not 0.0 <= a.epsilon <= 1.0:
        p.error(f"--budget {a.budget} must be >= 1 and --epsilon {a.epsilon} in [0, 1]")
    res = run(a.budget, a.epsilon, a.seed, a.trial_timeout_s)
    plot(res, a.out)
    est = np.divide(res["wins"], res["counts"], out=np.full(len(ARMS), -1.0), where=res["counts"] > 0)
    k = int(np.argmax(est))
    print(f"best arm: {ARMS[k][0]} ({int(res['wins'][k])}/{int(res['counts'][k])} captures); "
          f"overall {res['rewards'].mean():.0%} of {a.budget} trials")
    print(f"curve: {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
