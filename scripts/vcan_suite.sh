#!/usr/bin/env bash
# Run the vcan test suite (pytest -m vcan) on real SocketCAN.
#   * natively, when this kernel can create vcan0 (or it already exists);
#   * otherwise inside a VM booted with virtme-ng on Debian's kernel, which has the vcan module
#     (software emulation: KVM guests hang on this machine kind; see shared/vcan.md).
# The guest sees this tree read-only; results come back through --rwdir.  With CI=true, a suite
# that did not run (no VM, no kernel, tests skipped) fails the build.
set -uo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
py="$repo/.venv/bin/python"
out="${VCAN_OUT:-$(mktemp -d /tmp/ers7-vcan.XXXXXX)}"
mkdir -p "$out"; rm -f "$out/junit.xml" "$out/rc"
make_vcan='(ip link show vcan0 >/dev/null 2>&1 || (modprobe vcan && ip link add dev vcan0 type vcan)) && ip link set vcan0 mtu 72 && ip link set up vcan0'
pytest_cmd="$py -m pytest -m vcan -q -p no:cacheprovider --junitxml=$out/junit.xml tests"

fail() { echo "vcan suite: $*" >&2; if [[ "${CI:-}" == "true" ]]; then exit 1; else exit 0; fi; }

if bash -c "$make_vcan" >/dev/null 2>&1; then
  echo "vcan suite: running natively on vcan0"
  (cd "$repo" && HYPOTHESIS_STORAGE_DIRECTORY="$out/.hyp" $pytest_cmd) ; echo $? > "$out/rc"
else
  kernel=$(ls -1 /boot/vmlinuz-* 2>/dev/null | sort -V | tail -n 1)
  [[ -n "$kernel" ]] || fail "no Debian kernel in /boot (scripts/install.sh --test installs linux-image-amd64)"
  export PATH="$repo/.venv/bin:$PATH"
  command -v vng >/dev/null || fail "virtme-ng (vng) is not installed in .venv"
  echo "vcan suite: this kernel has no vcan; booting $kernel in a VM (about 30 s, then Python runs ~10x slower)"
  # the interpreted models in the VM (ers7/compiled.py): under emulation importing numba and
  # loading its kernels takes ~90 s a process, more than the kernels save in these tests
  guest="$make_vcan && cd $repo && ERS7_COMPILED=0 HYPOTHESIS_STORAGE_DIRECTORY=$out/.hyp $pytest_cmd > $out/pytest.log 2>&1; echo \$? > $out/rc"
  timeout 2400 vng --run "$kernel" --user root --disable-kvm --memory 2G --rwdir="$out" --exec "$guest" \
    > "$out/vm.log" 2>&1
  vm_rc=$?
  cat "$out/pytest.log" 2>/dev/null
  [[ -f "$out/rc" ]] || { tail -n 30 "$out/vm.log" >&2; fail "the VM did not run the suite (vng exit $vm_rc)"; }
fi

rc=$(cat "$out/rc")
[[ -f "$out/junit.xml" ]] || fail "pytest wrote no junit report (exit $rc)"
summary=$("$py" - "$out/junit.xml" <<'PY'
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
suites = [root] if root.tag == "testsuite" else list(root)
tot = {k: sum(int(s.get(k, 0)) for s in suites) for k in ("tests", "failures", "errors", "skipped")}
print(tot["tests"], tot["failures"], tot["errors"], tot["skipped"])
PY
)
read -r tests failures errors skipped <<< "$summary"
passed=$((tests - failures - errors - skipped))
echo "vcan suite: $passed passed, $failures failed, $skipped skipped, $errors errors"
(( failures == 0 && errors == 0 )) || { echo "vcan suite failed (pytest exit $rc)" >&2; exit 1; }
(( tests > 0 && skipped == 0 )) || fail "the vcan suite did not really run ($tests tests, $skipped skipped)"
[[ "$rc" == 0 ]] || { echo "vcan suite: pytest exit $rc" >&2; exit 1; }
exit 0
