#!/usr/bin/env bash
# The body of `make vm-check`, run inside the VM by scripts/vm/check.sh (or
# directly where the kernel has vcan0). Fails on the first check that does not hold.
set -euo pipefail
IFACE=${1:-vcan0}
PY=${PY:-.venv/bin/python}
OUT=${MAGDRAG_VM_SHARE:-build/vm/share}

# 1. vcan0 exists, is a vcan device, and is up.
ip -details link show "$IFACE" | grep -qw vcan || { echo "FAIL $IFACE is not a vcan device:"; ip -details link show "$IFACE"; exit 1; }
ip link show "$IFACE" | grep -q '[<,]UP[,>]' || { echo "FAIL $IFACE is not up"; exit 1; }
echo "ok  $IFACE is a vcan device and up (kernel $(uname -r))"

# 2. can-utils alone: cansend -> candump. candump has no readiness signal, so
#    cansend repeats until candump has logged its one frame.
log=$(mktemp)
candump -L -n 1 -T 10000 "$IFACE,123:7FF" > "$log" &
dump=$!
for _ in $(seq 50); do
  kill -0 "$dump" 2>/dev/null || break
  cansend "$IFACE" '123#C0FFEE'
  sleep 0.2
done
wait "$dump" || true
grep -q "$IFACE 123#C0FFEE" "$log" || { echo "FAIL candump did not log cansend's frame: $(cat "$log")"; exit 1; }
echo "ok  cansend -> candump: $(cat "$log")"
rm -f "$log"

# 3. python-can <-> can-utils, and the round-trip measurement.
"$PY" scripts/vm/vcan_roundtrip.py --iface "$IFACE" --frames "${VM_CHECK_FRAMES:-200}" --json "$OUT/vm-check.json"
