#!/usr/bin/env bash
# `ers7 bench bus` with real vcan0: natively if this kernel can make vcan0, else inside the VM
# that scripts/vcan_suite.sh uses (Python there runs about ten times slower than on the host, so
# the in-VM figures are lower bounds of what native SocketCAN does).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
out=$(mktemp -d /tmp/ers7-bench.XXXXXX)
make_vcan='(ip link show vcan0 >/dev/null 2>&1 || (modprobe vcan && ip link add dev vcan0 type vcan)) && ip link set vcan0 mtu 72 && ip link set up vcan0'
cmd="$repo/.venv/bin/ers7 bench bus --vcan yes --ticks ${TICKS:-2000} --json"
if bash -c "$make_vcan" >/dev/null 2>&1; then
  $cmd | tail -n 1
else
  kernel=$(ls -1 /boot/vmlinuz-* | sort -V | tail -n 1)
  PATH="$repo/.venv/bin:$PATH" vng --run "$kernel" --user root --disable-kvm --memory 2G --rwdir="$out" \
    --exec "$make_vcan && $cmd > $out/bench.json 2> $out/bench.err" > "$out/vm.log" 2>&1 || true
  [[ -s "$out/bench.json" ]] || { cat "$out/bench.err" "$out/vm.log" >&2; exit 1; }
  echo "in-VM (software emulation):" >&2
  tail -n 1 "$out/bench.json"
fi
