#!/usr/bin/env bash
# The whole test suite: installs everything it needs, runs the in-process suite, then the real
# SocketCAN (vcan) suite -- natively where the kernel has vcan, otherwise inside a small VM.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install.sh --test
.venv/bin/python -m pytest -m "not vcan" -q -p no:cacheprovider tests "$@"
scripts/vcan_suite.sh
