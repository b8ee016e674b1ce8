#!/usr/bin/env bash
# Runs a bare-metal image on QEMU's MPS2 AN386 (Cortex-M4F) with semihosting;
# the image's exit status (SYS_EXIT_EXTENDED) becomes ours. Bounded in time so
# a broken image never hangs CI.
#   qemu_run.sh [--expect N] QEMU ELF
# With --expect N the run passes only if the image exits with status N (used for
# the negative control: an image without the FPU enable must fault).
set -euo pipefail
expect=0
if [[ ${1:-} == --expect ]]; then expect=$2; shift 2; fi
qemu=$1 elf=$2
command -v "$qemu" >/dev/null 2>&1 || scripts/setup.sh apt
set +e
timeout 60 "$qemu" -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native -kernel "$elf" 2>&1
rc=$?
set -e
if [[ $rc -eq 124 ]]; then echo "qemu_run: $elf did not finish within 60 s" >&2; exit 1; fi
if [[ $rc -ne $expect ]]; then
  echo "qemu_run: $elf exit status $rc, expected $expect" >&2
  exit 1
fi
echo "qemu_run: $elf exit status $rc (expected $expect)"
