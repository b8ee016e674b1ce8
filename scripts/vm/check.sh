#!/usr/bin/env bash
# `make vm-check`: boots the VM, checks vcan0, can-utils and python-can over it
# and measures the frame round trip (scripts/vm/check-inside.sh does the work).
# Prints SKIP and exits 0 only where qemu cannot run at all; any other
# failure fails.
set -uo pipefail
cd "$(dirname "$0")/../.."

QEMU=${MAGDRAG_VM_QEMU:-qemu-system-x86_64}
if ! command -v "$QEMU" >/dev/null; then
  scripts/setup.sh apt >&2 || true
fi
why=
if ! command -v "$QEMU" >/dev/null; then
  why="$QEMU is not installed and scripts/setup.sh apt could not install it (apt-get install qemu-system-x86)"
elif ! "$QEMU" --version >/dev/null 2>&1; then
  why="$QEMU is installed but does not start: $("$QEMU" --version 2>&1 | head -n1)"
fi
if [[ -n $why ]]; then
  echo "SKIP vm-check: $why"
  if scripts/vm/have-vcan.sh 2>/dev/null; then
    echo "vm-check: this kernel has vcan0 itself; running the same checks directly"
    exec scripts/vm/check-inside.sh
  fi
  exit 0
fi
scripts/vm/run.sh --timeout "${VM_CHECK_TIMEOUT:-300}" -- scripts/vm/check-inside.sh
rc=$?
[[ $rc -eq 0 ]] && echo "vm-check: passed; results in build/vm/share/vm-check.json" || echo "vm-check: FAILED (exit $rc)"
exit $rc
