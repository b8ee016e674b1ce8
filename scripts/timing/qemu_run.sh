#!/usr/bin/env bash
# Runs a bare-metal image on QEMU's MPS2 AN386 (Cortex-M4F) with semihosting;
# the image's exit status (SYS_EXIT_EXTENDED) becomes ours. Bounded in time so
# a broken image never hangs CI.
#   qemu_run.sh QEMU ELF [extra qemu args...]
set -euo pipefail
qemu=$1 elf=$2; shift 2
command -v "$qemu" >/dev/null 2>&1 || scripts/setup.sh apt
set +e
timeout 60 "$qemu" -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native -kernel "$elf" "$@"
rc=$?
set -e
if [[ $rc -eq 124 ]]; then echo "qemu_run: $elf did not finish within 60 s" >&2; fi
echo "qemu_run: $elf exit status $rc"
exit $rc
