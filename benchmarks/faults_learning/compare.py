"""Compare the three short L2 runs of run.sh: capture rate over all trials (Wilson 95 %), per
iteration, and where each run's policy went.  Usage: python compare.py RUN_ROOT"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def main(root: Path) -> None:
    print("| run | evaluations | trials | captures | rate (Wilson 95 %) | iteration means | final base policy |")
    print("|---|---|---|---|---|---|---|")
    for name in ("clean", "loss5_jitter24", "silence500"):
        path = root / name / "evaluations.jsonl"
        if not path.exists():
            continue
        evs = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        trials_per = 12
        k = round(sum(e["score"] * trials_per for e in evs))
        n = trials_per * len(evs)
        lo, hi = wilson(k, n)
        its = {}
        for e in evs:
            its.setdefault(e["iteration"], []).append(e["score"])
        means = " / ".join(f"{sum(v) / len(v):.2f}" for _, v in sorted(its.items()))
        ck = json.loads((root / name / "checkpoint.json").read_text())
        pi = [round(v, 3) for v in ck["optimiser"]["own"]["pi"]]
        print(f"| {name} | {len(evs)} | {n} | {k} | {k / n:.1%} ({lo:.1%}–{hi:.1%}) | {means} | {pi} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
