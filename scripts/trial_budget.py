#!/usr/bin/env python3
"""Where a 32 ms command buffer's wall time goes in the acquisition trial (``lab.bench.budget``).

    .venv/bin/python scripts/trial_budget.py [--trials 4] [--repeat 3] [--seed 0] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lab.bench.budget import format_budget, trial_budget  # noqa: E402 -- after the checkout is on the path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    try:
        b = trial_budget(a.trials, a.repeat, a.seed)
    except ValueError as e:
        ap.error(str(e))
    print(json.dumps(b, sort_keys=True) if a.json else format_budget(b))
    return 0


if __name__ == "__main__":
    sys.exit(main())
