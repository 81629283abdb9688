"""The kill soak (issue 33 item 5): kill a learning run on the robot 100 times at random moments,
resuming it each time, and check that its evaluations equal an uninterrupted run's, with nothing
lost or duplicated.

    python benchmarks/kill_soak/run.py --out /work/runs/kill_soak [--kills 100] [--seed 0]

The run is ``ers7 learn --task gait-speed --task-option steer=false`` (seed 002's straight walk,
the cheapest robot task: ≈ 0.4 s of wall time a traversal), policy gradient t = 6, on 2 robots (a
pool: a kill takes the whole process group, workers too).  The killer waits a random 0.3-5 s
(its own seeded generator: the moments are random, the run's results must not depend on them)
after each start, then SIGKILLs the group; a kill can land while Python starts, mid-evaluation,
mid-checkpoint or between iterations.  After the last kill the run is resumed to its end.

Writes ``OUT/result.json`` (kills, how many landed before the run had written anything new,
evaluations, the comparison, quarantined lines, wall times) and prints the summary line that
``benchmarks/RESULTS.md`` records.  Not part of CI (minutes of wall time).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
ERS7 = [sys.executable, "-m", "lab.cli"]
LEARN = ["learn", "--task", "gait-speed", "--task-option", "steer=false", "--optimiser", "policy_gradient",
         "--optimiser-option", "t=6", "--budget", "3000", "--seed", "7", "--robots", "2", "--no-progress"]


def evaluations(run: Path) -> list[dict]:
    """The run's evaluation records, as written (file order)."""
    p = run / "evaluations.jsonl"
    return [json.loads(line) for line in p.read_text(encoding="utf-8").splitlines() if line.strip()] if p.exists() else []


def key(e: dict) -> tuple:
    return (e["iteration"], e["candidate"])


def quarantined(run: Path) -> int:
    """Damaged evaluation lines the log set aside (a kill mid-write leaves at most a cut last line)."""
    q = run / "evaluations.quarantine.jsonl"
    return sum(1 for line in q.read_text(encoding="utf-8").splitlines() if line.strip()) if q.exists() else 0


def start(args: list[str], log) -> subprocess.Popen:
    return subprocess.Popen(ERS7 + args, cwd=ROOT, stdout=log, stderr=log, start_new_session=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--kills", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0, help="the killer's generator (when to kill)")
    a = ap.parse_args(argv)
    out = a.out
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    log = open(out / "learn.log", "ab")
    ref, soak = out / "reference", out / "soak"

    t0 = time.monotonic()
    assert subprocess.run(ERS7 + LEARN + ["--run-dir", str(ref)], cwd=ROOT, stdout=log, stderr=log).returncode == 0
    ref_wall = time.monotonic() - t0

    rng = np.random.default_rng(a.seed)
    kills, idle_kills, finished_early, t1 = 0, 0, False, time.monotonic()
    first = True
    while kills < a.kills:
        before = len(evaluations(soak))
        proc = start(LEARN + ["--run-dir", str(soak)] if first else ["learn", "--resume", str(soak), "--robots", "2",
                                                                       "--no-progress"], log)
        first = False
        try:
            proc.wait(timeout=float(rng.uniform(0.3, 5.0)))
            finished_early = True  # it ended before the kill: the run is complete
            break
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            kills += 1
            idle_kills += len(evaluations(soak)) == before
    rc = subprocess.run(ERS7 + ["learn", "--resume", str(soak), "--robots", "2", "--no-progress"], cwd=ROOT,
                        stdout=log, stderr=log).returncode
    soak_wall = time.monotonic() - t1

    r_ev, s_ev = evaluations(ref), evaluations(soak)
    s_keys = [key(e) for e in s_ev]
    dup = len(s_keys) - len(set(s_keys))
    ref_by = {key(e): e for e in r_ev}
    soak_by = {key(e): e for e in s_ev}
    same = sorted(ref_by) == sorted(soak_by) and all(
        ref_by[k]["score"] == soak_by[k]["score"] and ref_by[k]["policy"] == soak_by[k]["policy"]
        and ref_by[k]["trial_seeds"] == soak_by[k]["trial_seeds"] for k in ref_by)
    sys.path.insert(0, str(ROOT))
    from learner.folder import RunFolder

    inc_r, inc_s = (RunFolder.open(d).policy("incumbent")[0] for d in (ref, soak))
    result = {"kills": kills, "kills_before_any_new_evaluation": idle_kills, "finished_before_the_last_kill": finished_early,
              "final_resume_rc": rc, "evaluations_reference": len(r_ev), "evaluations_soak": len(s_ev),
              "duplicated": dup, "missing": len(set(ref_by) - set(soak_by)), "extra": len(set(soak_by) - set(ref_by)),
              "identical_evaluations": same,
              "identical_incumbent": inc_r == inc_s,
              "quarantined_lines": quarantined(soak), "reference_wall_s": round(ref_wall, 1),
              "soak_wall_s": round(soak_wall, 1), "killer_seed": a.seed, "command": " ".join(["ers7"] + LEARN)}
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(result, indent=1))
    ok = same and dup == 0 and rc == 0 and result["identical_incumbent"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
