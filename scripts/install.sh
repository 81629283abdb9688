#!/usr/bin/env bash
# Install ers7 into ./.venv.  With --test, also the test extras and the Debian packages the real
# vcan suite needs (qemu, Debian's kernel with the vcan module, busybox for its initramfs,
# can-utils).  Idempotent: what is already there is not installed again.
set -euo pipefail
cd "$(dirname "$0")/.."

want_test=0
[[ "${1:-}" == "--test" ]] && want_test=1

if [[ $want_test == 1 ]]; then
  pkgs=(qemu-system-x86 linux-image-amd64 kmod busybox-static can-utils iproute2)
  missing=()
  for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if (( ${#missing[@]} )); then
    echo "ers7 install: Debian packages: ${missing[*]}"
    SUDO=""; [[ $(id -u) != 0 ]] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
fi

PY=${PYTHON:-python3}
if [[ ! -x .venv/bin/python ]]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v "^WARNING: Location" || true
extras="[fast]"
[[ $want_test == 1 ]] && extras="[fast,test,peers,ray,coco]"
.venv/bin/python -m pip install -q -e ".${extras}" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import ers7, runtime, fieldsim, can, cantools, pymunk, cv2" \
  || { echo "ers7 install: the package did not install" >&2; exit 1; }
