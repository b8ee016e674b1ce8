#!/usr/bin/env bash
# Build-failing symbol checks of the cross build.
#   check_syms.sh lib   FORBID build/cross/libfsw.a   symbols the flight library calls (nm -u)
#   check_syms.sh image FORBID build/cross/magdrag.elf every symbol linked into the image
# FORBID: hard   -> no double-precision and no soft-float helpers (FPU target: every
#                   float operation must be an FPU instruction; a double helper means a
#                   silent promotion to double somewhere)
#         double -> no double-precision helpers (soft-float CPUs need __aeabi_f*)
#         none   -> the -DFSW_REAL_DOUBLE build
# Always: no heap (malloc & co., _sbrk), no stdio in the library, and the library
# must not call sqrtf (with -fno-math-errno it is the VSQRT instruction on an FPU).
set -euo pipefail
NM=${NM:-arm-none-eabi-nm}
kind=$1 forbid=$2 file=$3

# Double-precision helpers (RTABI __aeabi_d*, and libgcc's generic names).
dbl='__aeabi_(d[a-z0-9]+|[a-z0-9]+2d|[a-z0-9]+2dz?)|__(add|sub|mul|div|neg)df3|__(extend|trunc)[a-z]*df[a-z0-9]*|__(fix|fixuns)df[a-z]+|__float(un)?[a-z]+df|__(eq|ne|lt|le|gt|ge|un|cmp)df2'
# Single-precision soft-float helpers.
sgl='__aeabi_(f[a-z0-9]+|[a-z0-9]+2f|[a-z0-9]+2fz?)|__(add|sub|mul|div|neg)sf3|__(fix|fixuns)sf[a-z]+|__float(un)?[a-z]+sf|__(eq|ne|lt|le|gt|ge|un|cmp)sf2'
heap='malloc|free|calloc|realloc|memalign|aligned_alloc|posix_memalign|_sbrk|sbrk|_sbrk_r|_malloc_r|_free_r|_calloc_r|_realloc_r|__malloc_[a-z_]+'
stdio='printf|fprintf|sprintf|snprintf|vprintf|vfprintf|puts|fputs|putchar|fwrite|fopen|_write|_write_r|__sfvwrite_r|_printf_r|_vfprintf_r|scanf|sscanf'

case $forbid in
  hard) float_re="$dbl|$sgl" ;;
  double) float_re="$dbl" ;;
  none) float_re='' ;;
  *) echo "check_syms: FORBID must be hard, double or none, not '$forbid'" >&2; exit 2 ;;
esac

case $kind in
  lib) syms=$("$NM" -u "$file" | awk 'NF>=2 {print $NF}' | sort -u) ;;
  image) syms=$("$NM" "$file" | awk 'NF>=3 {print $3}' | sort -u) ;;
  *) echo "check_syms: kind must be lib or image, not '$kind'" >&2; exit 2 ;;
esac

fail=0
report() { # $1 = what, $2 = regex
  local hits
  hits=$(grep -E -x "($2)" <<<"$syms" || true)
  if [[ -n $hits ]]; then
    echo "check_syms: $file: $1:" >&2
    sed 's/^/    /' <<<"$hits" >&2
    fail=1
  fi
}
[[ -n $float_re ]] && report "double/soft-float helper calls (FORBID=$forbid; look for a double literal or a call that promotes)" "$float_re"
report "heap symbols (the flight code must not allocate)" "$heap"
if [[ $kind == lib ]]; then
  report "stdio in the flight library" "$stdio"
  if [[ $forbid == hard ]]; then
    report "sqrtf called as a function (needs -fno-math-errno to become VSQRT.F32)" "sqrtf"
  fi
fi
if [[ $fail -ne 0 ]]; then exit 1; fi
n=$(wc -l <<<"$syms")
echo "check_syms: $file ok ($kind, FORBID=$forbid, $n symbols checked)"
