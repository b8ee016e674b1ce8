#!/usr/bin/env bash
# Runs CMD where vcan0 exists: directly when this kernel has it (see
# have-vcan.sh; it tries to create it when root), otherwise in the VM of run.sh.
#   scripts/vm/with-vcan.sh [--timeout S] [--share DIR] [--env NAME=VALUE]... -- CMD [ARG...]
# Same options, environment (MAGDRAG_VM_SHARE) and exit codes as run.sh, so a
# caller writes one command for both cases. MAGDRAG_FORCE_VM=1 always uses the VM.
# Directly on the host CMD also runs from the repo root and gets MAGDRAG_VM_SHARE;
# MAGDRAG_VM is set only inside the VM.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd -P)
REPO=$(cd "$HERE/../.." && pwd -P)
if [[ ${MAGDRAG_FORCE_VM:-0} == 1 ]] || ! "$HERE/have-vcan.sh" --create 2>/dev/null; then
  exec "$HERE/run.sh" "$@"
fi
TIMEOUT=600 SHARE=$REPO/build/vm/share
ENVS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --timeout) TIMEOUT=$2; shift 2 ;;
    --share) SHARE=$2; shift 2 ;;
    --env) ENVS+=("$2"); shift 2 ;;
    --keep|--console) shift ;;
    --) shift; break ;;
    *) echo "with-vcan: unknown option '$1' (the command goes after --)" >&2; exit 2 ;;
  esac
done
[[ $# -gt 0 ]] || { echo "with-vcan: no command given" >&2; exit 2; }
[[ $TIMEOUT =~ ^[0-9]+$ && $TIMEOUT -gt 0 ]] || { echo "with-vcan: --timeout needs a positive number of seconds" >&2; exit 2; }
mkdir -p "$SHARE"
SHARE=$(cd "$SHARE" && pwd -P)
cd "$REPO"
echo "with-vcan: this kernel has vcan0; running directly" >&2
rc=0
env MAGDRAG_VM_SHARE="$SHARE" "${ENVS[@]}" timeout --kill-after=5 "$TIMEOUT" "$@" || rc=$?
[[ $rc -eq 124 ]] && echo "with-vcan: TIMEOUT after $TIMEOUT s" >&2
exit "$rc"
