#!/usr/bin/env bash
# Issue 13 item 5: the same short L2 (seed 000's PG, t = 8 with the base policy, 12 trials a
# policy, 3 iterations = 288 trials, gait l1_a, seed 1) clean, under 5 % frame loss + 0-24 ms
# jitter, and under 500 ms bus silences every 10 s of robot time.  Run from the repo root.
set -euo pipefail
out=${1:-/work/runs/faults_learning}
mkdir -p "$out"
common=(--task acquisition --task-option gait=l1_a --task-option trials=12
        --optimiser policy_gradient --optimiser-option t=8 --optimiser-option include_base=true
        --budget 24 --robots 2 --seed 1 --no-progress)
run() {
  local name=$1; shift
  [[ -f "$out/$name/summary.md" ]] && { echo "$name: done already"; return; }
  local t0=$(date +%s)
  if [[ -f "$out/$name/config.json" ]]; then
    .venv/bin/ers7 learn --resume "$out/$name" --robots 2 --no-progress
  else
    .venv/bin/ers7 learn "${common[@]}" "$@" --run-dir "$out/$name"
  fi
  echo "$name: wall $(( $(date +%s) - t0 )) s"
}
run clean
run loss5_jitter24 --task-option drop_rate=0.05 --task-option jitter_ticks=3
run silence500 --task-option silence_s=0.5 --task-option silence_every_s=10.0
