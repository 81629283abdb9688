#!/usr/bin/env bash
# Quick start: install ers7 and run the main job on the embedded default (in-process virtual bus).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install.sh
exec .venv/bin/ers7 run scenarios/posture.toml "$@"
