#!/usr/bin/env bash
# Exits 0 when this machine's kernel already has a usable vcan interface, so
# callers can use it directly instead of booting the VM (docs/vm-vcan.md).
#   scripts/vm/have-vcan.sh [--create] [IFACE]     (IFACE defaults to vcan0)
# --create: if IFACE is missing, try the usual setup first (root only):
#   modprobe vcan; ip link add dev IFACE type vcan; ip link set up IFACE
# Exit 1 (with the reason on stderr) when there is no usable vcan interface.
set -uo pipefail
CREATE=0
[[ ${1:-} == --create ]] && { CREATE=1; shift; }
IFACE=${1:-vcan0}

usable() {
  ip -details link show "$IFACE" 2>/dev/null | grep -qw vcan \
    && ip link show "$IFACE" 2>/dev/null | grep -q '[<,]UP[,>]'
}
usable && exit 0
if [[ $CREATE -eq 1 && $(id -u) -eq 0 ]]; then
  modprobe vcan 2>/dev/null
  ip link show "$IFACE" >/dev/null 2>&1 || ip link add dev "$IFACE" type vcan 2>/dev/null
  ip link set up "$IFACE" 2>/dev/null
  if usable; then echo "have-vcan: created $IFACE on this kernel" >&2; exit 0; fi
fi
echo "have-vcan: no usable $IFACE on kernel $(uname -r) (ip link add dev $IFACE type vcan fails here); use scripts/vm/run.sh" >&2
exit 1
