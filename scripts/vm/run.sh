#!/usr/bin/env bash
# Runs one command inside a small qemu VM whose kernel has SocketCAN and vcan0
# up, on a read-only view of this machine's own root filesystem, with the repo
# root as working directory (docs/vm-vcan.md).
#
#   scripts/vm/run.sh [--timeout S] [--share DIR] [--env NAME=VALUE]... [--keep] [--console] -- CMD [ARG...]
#
#   --timeout S   hard limit in seconds for boot + CMD + poweroff (default 600); on expiry
#                 qemu is killed and the exit code is 124
#   --share DIR   host folder mounted read-write at the same path in the VM (default
#                 build/vm/share); CMD finds it in $MAGDRAG_VM_SHARE and must write its
#                 outputs there: everything else outside /tmp is read-only
#   --env N=V     extra environment for CMD (the VM starts CMD with a clean environment:
#                 PATH, HOME, LANG, TMPDIR=/tmp, MAGDRAG_VM=1, MAGDRAG_VM_SHARE)
#   --keep        keep the per-run control folder build/vm/run/<id>/ (console log, output)
#   --console     also print the kernel/init console (boot log) on stderr
#
# CMD's output is streamed to stdout as it runs; the exit code is CMD's own.
# Codes of the wrapper itself: 124 timeout, 125 the VM failed before CMD ended
# (console tail printed), 3 qemu-system-x86_64 not installed, 2 usage.
# Environment: MAGDRAG_VM_ACCEL (default tcg; KVM hangs with this kernel on the
# machine this was written on), MAGDRAG_VM_QEMU (qemu-system-x86_64), MAGDRAG_VM_SMP (default 1: on a busy 2-core
# host one vCPU measured 1.8-5x faster than two, docs/vm-vcan.md), MAGDRAG_VM_MEM (1G).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd -P)
REPO=$(cd "$HERE/../.." && pwd -P)
VM=$REPO/build/vm

usage() { awk 'NR >= 6 && !/^#/ { exit } NR >= 6 { sub(/^# ?/, ""); print }' "$0" >&2; exit 2; }
say() { echo "vm-run: $*" >&2; }

TIMEOUT=600 SHARE=$VM/share KEEP=0 CONSOLE=0
EXTRA_ENV=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --timeout) [[ ${2:-} =~ ^[0-9]+$ && $2 -gt 0 ]] || { say "--timeout needs a positive number of seconds, got '${2:-}'"; exit 2; }
               TIMEOUT=$2; shift 2 ;;
    --share) [[ -n ${2:-} ]] || { say "--share needs a folder"; exit 2; }; SHARE=$2; shift 2 ;;
    --env) [[ ${2:-} =~ ^[A-Za-z_][A-Za-z0-9_]*= ]] || { say "--env needs NAME=VALUE, got '${2:-}'"; exit 2; }
           EXTRA_ENV+=("$2"); shift 2 ;;
    --keep) KEEP=1; shift ;;
    --console) CONSOLE=1; shift ;;
    --) shift; break ;;
    -h|--help) usage ;;
    *) say "unknown option '$1' (the command goes after --)"; usage ;;
  esac
done
[[ $# -gt 0 ]] || { say "no command given"; usage; }

QEMU=$(command -v "${MAGDRAG_VM_QEMU:-qemu-system-x86_64}" || true)
[[ -n $QEMU ]] || { say "${MAGDRAG_VM_QEMU:-qemu-system-x86_64} not found. Run:  scripts/setup.sh apt   (Debian package qemu-system-x86)"; exit 3; }

"$HERE/build.sh" || { say "building the VM image failed (see above)"; exit 125; }

# shellcheck source=/dev/null
. "$VM/image.env"
mkdir -p "$SHARE" "$VM/run"
SHARE=$(cd "$SHARE" && pwd -P)
# Control folders of runs whose run.sh was SIGKILLed (no trap ran) go first.
for d in "$VM"/run/*/; do
  [[ -f $d/owner ]] && ! kill -0 "$(cat "$d/owner")" 2>/dev/null && rm -rf "$d"
done
CTL=$(mktemp -d "$VM/run/XXXXXXXX")
echo $$ > "$CTL/owner"
mkdir "$CTL/job"
# Paths the guest init mounts over; they must exist on the host root it sees.
printf 'VM_REPO=%q\nVM_CTL=%q\nVM_SHARE=%q\n' "$REPO" "$CTL" "$SHARE" > "$CTL/job/env"
{
  printf 'cd -- %q || exit 125\n' "$REPO"
  for kv in "${EXTRA_ENV[@]}"; do printf 'export %q=%q\n' "${kv%%=*}" "${kv#*=}"; done
  printf 'exec'; printf ' %q' "$@"; printf '\n'
} > "$CTL/job/cmd"

QPID=
cleanup() {
  local rc=$?
  set +e
  if [[ -n $QPID ]] && kill -0 "$QPID" 2>/dev/null; then
    kill -TERM "$QPID" 2>/dev/null; sleep 1; kill -KILL "$QPID" 2>/dev/null
  fi
  [[ -n $QPID ]] && wait "$QPID" 2>/dev/null
  [[ -f $CTL/console.log ]] && cp "$CTL/console.log" "$VM/last-console.log"
  if [[ $KEEP -eq 0 ]]; then rm -rf "$CTL"; else say "kept $CTL"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'say "interrupted"; exit 130' INT TERM HUP

ACCEL=${MAGDRAG_VM_ACCEL:-tcg}
QEMU_ARGS=(
  -accel "$ACCEL" -cpu max -M q35 -m "${MAGDRAG_VM_MEM:-1G}" -smp "${MAGDRAG_VM_SMP:-1}"
  -nodefaults -no-reboot -display none
  -kernel "$VM/$VM_KERNEL_IMAGE" -initrd "$VM/initramfs.cpio.gz"
  -append "console=ttyS0 loglevel=4 panic=-1 rdinit=/init"
  # ttyS0: kernel and init log. CMD's output comes through the control share
  # (job/output, followed below): a 16550 port moves only ~0.2 MB/s under TCG.
  -serial "file:$CTL/console.log"
  -fsdev "local,id=hostroot,path=/,security_model=none,readonly=on,multidevs=remap"
  -device "virtio-9p-pci,fsdev=hostroot,mount_tag=hostroot"
  -fsdev "local,id=ctl,path=$CTL,security_model=none"
  -device "virtio-9p-pci,fsdev=ctl,mount_tag=ctl"
  -fsdev "local,id=share,path=$SHARE,security_model=none"
  -device "virtio-9p-pci,fsdev=share,mount_tag=share"
)
# `timeout` is the watchdog. If this script dies without running its trap
# (SIGKILL), the kernel kills timeout and then qemu (parent-death signals).
PDEATH=()
command -v setpriv >/dev/null && setpriv --help 2>&1 | grep -q pdeathsig && PDEATH=(setpriv --pdeathsig KILL --)

T0=$(date +%s.%N)
"${PDEATH[@]}" timeout --kill-after=3 "$TIMEOUT" "${PDEATH[@]}" "$QEMU" "${QEMU_ARGS[@]}" < /dev/null &
QPID=$!
: > "$CTL/job/output"
tail -n +1 -s 0.2 -F --pid="$QPID" "$CTL/job/output" 2>/dev/null &
OPID=$!
if [[ $CONSOLE -eq 1 ]]; then
  tail -n +1 -F --pid="$QPID" "$CTL/console.log" 2>/dev/null | sed 's/^/console: /' >&2 &
  CPID=$!
fi
QRC=0
wait "$QPID" || QRC=$?
QPID=
wait "$OPID" 2>/dev/null || true
[[ -n ${CPID:-} ]] && wait "$CPID" 2>/dev/null
T1=$(date +%s.%N)
WALL=$(awk -v a="$T0" -v b="$T1" 'BEGIN { printf "%.1f", b - a }')

tail_console() {
  say "last lines of the VM console ($VM/last-console.log):"
  tail -n 25 "$CTL/console.log" 2>/dev/null | sed 's/^/  | /' >&2 || true
}
if [[ $QRC -eq 124 || $QRC -eq 137 ]] && [[ ! -f $CTL/job/rc ]]; then
  say "TIMEOUT: no result after ${TIMEOUT} s; qemu killed"
  tail_console
  exit 124
fi
if [[ ! -f $CTL/job/rc ]]; then
  if [[ -f $CTL/init-error ]]; then say "VM init failed: $(cat "$CTL/init-error")"
  else say "the VM stopped (qemu exit $QRC) before the command finished"; fi
  tail_console
  exit 125
fi
RC=$(cat "$CTL/job/rc")
START=$(cat "$CTL/job/start-uptime" 2>/dev/null || echo '?')
END=$(cat "$CTL/job/end-uptime" 2>/dev/null || echo '?')
say "exit $RC; guest: vcan0 up and command started at ${START} s after kernel start, command ended at ${END} s; host wall ${WALL} s"
exit "$RC"
