#!/usr/bin/env python3
"""Inject random and replayed-but-stale frames into a run and count their fate (lab.bench.e2e).

    .venv/bin/python scripts/bench_e2e.py                         # 10^6 random, 10^4 stale, posture
    .venv/bin/python scripts/bench_e2e.py --random 20000 --stale 2000 --scenario scenarios/walk.toml
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from lab.bench.e2e import bench_e2e  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="scenarios/posture.toml")
    ap.add_argument("--random", type=int, default=1_000_000)
    ap.add_argument("--stale", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    r = bench_e2e(a.scenario, random=a.random, stale=a.stale, seed=a.seed)
    print(json.dumps(r, indent=2))
    return 0 if r["report_identical_apart_from_rejections"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
