"""A cycle estimate from the executed instruction mix (Cortex-M4 with FPv4-SP).

Costs per instruction follow the Cortex-M4 Technical Reference Manual (processor
instruction timings; FPU instruction timings), taking the slow end where a range
is given: every branch as taken with a 2-cycle pipeline refill (1 + P, P = 2),
loads and stores as not pipelined (2), divides at their maximum. Zero flash wait
states and no bus contention are assumed: this is a check of the CPI margin, not
a replacement for it (docs/timing.md).
"""
from __future__ import annotations

import re
import subprocess
from collections import Counter
from pathlib import Path

CONDS = ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "al")
P = 2  # pipeline refill after a taken branch (TRM: 1..3)

FIXED = {
    "vdiv": 14, "vsqrt": 14,
    "vmla": 3, "vmls": 3, "vnmla": 3, "vnmls": 3, "vfma": 3, "vfms": 3, "vfnma": 3, "vfnms": 3,
    "vldr": 2, "vstr": 2, "ldr": 2, "ldrb": 2, "ldrh": 2, "ldrsb": 2, "ldrsh": 2, "ldrex": 2,
    "str": 2, "strb": 2, "strh": 2, "strex": 2, "ldrd": 3, "strd": 3,
    "sdiv": 12, "udiv": 12, "mla": 2, "mls": 2,
    "tbb": 2 + P, "tbh": 2 + P,
    "b": 1 + P, "bl": 1 + P, "bx": 1 + P, "blx": 1 + P, "cbz": 1 + P, "cbnz": 1 + P,
}
MULTI = ("push", "pop", "ldm", "ldmia", "ldmdb", "stm", "stmia", "stmdb", "vpush", "vpop",
         "vldm", "vldmia", "vldmdb", "vstm", "vstmia", "vstmdb")


def base_mnemonic(mnem: str) -> str:
    m = mnem.split(".")[0]
    if m in FIXED or m in MULTI:
        return m
    for c in CONDS:
        if m.endswith(c) and len(m) > len(c):
            stem = m[: -len(c)]
            if stem in FIXED or stem in MULTI or stem in ("mov", "movs", "add", "sub", "vmov", "mvn", "vadd",
                                                            "vsub", "vcvt", "vmul", "ldr", "str"):
                return stem
    return m


def _nregs(ops: str) -> int:
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 1
    n = 0
    for part in m.group(1).split(","):
        part = part.strip()
        r = re.match(r"([sd])(\d+)-[sd](\d+)", part)
        if r:
            k = int(r.group(3)) - int(r.group(2)) + 1
            n += k * (2 if r.group(1) == "d" else 1)
        elif part.startswith("d"):
            n += 2
        elif part:
            n += 1
    return n


def cost(mnem: str, ops: str) -> int:
    b = base_mnemonic(mnem)
    if b in MULTI:
        n = 1 + _nregs(ops)
        if "pc" in ops:
            n += P
        return n
    if b in FIXED:
        c = FIXED[b]
        if b in ("ldr",) and ops.startswith("pc"):
            c += P
        return c
    if b.startswith("mov") and ops.startswith("pc"):
        return 1 + P
    return 1


def cost_table(elf: Path, objdump: str = "arm-none-eabi-objdump") -> dict[int, tuple[str, int]]:
    """address -> (mnemonic, cycles) for every instruction of the image."""
    dis = subprocess.run([objdump, "-d", "--no-show-raw-insn", str(elf)], check=True,
                         capture_output=True, text=True).stdout
    out: dict[int, tuple[str, int]] = {}
    for line in dis.splitlines():
        m = re.match(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$", line)
        if m:
            ops = m.group(3).split("@")[0].strip()
            out[int(m.group(1), 16)] = (m.group(2), cost(m.group(2), ops))
    return out


def estimate(pcs: Counter, table: dict[int, tuple[str, int]]) -> tuple[int, Counter]:
    """(cycles, executed count per base mnemonic) for a per-address execution profile."""
    cycles = 0
    mix: Counter = Counter()
    for addr, n in pcs.items():
        mnem, c = table.get(addr, ("?", 1))
        cycles += n * c
        mix[base_mnemonic(mnem)] += n
    return cycles, mix
