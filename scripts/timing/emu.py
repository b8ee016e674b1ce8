"""Instruction counting on a Cortex-M model: unicorn (primary) and QEMU (cross-check).

Both run the same bench.elf from its reset vector and count, for every case i,
the instructions executed after the first instruction of ``bench_begin`` and
before the first instruction of ``bench_end`` (fsw/port/cortexm/bench_main.c).
Instructions that fail their condition inside an IT block count as executed,
as on the silicon (they take an issue slot) and as in QEMU's trace.

unicorn runs the setups hook-free up to each ``bench_begin`` (a stop address), then
the window with a block hook up to ``bench_end``: each executed translation block
adds the instructions in its bytes (decoded from the image), which is every
instruction of it, condition-failed ones included; the blocks of a case times their
executions give its per-address profile. A block cut short inside a window (an
exception, a semihosting call) would be counted whole, so either fails the run.

unicorn has no semihosting: the counter services ``port_semihost`` itself by
intercepting the function's entry (SYS_WRITE0, SYS_EXIT, SYS_EXIT_EXTENDED).
QEMU (``-M mps2-an386``) does semihosting natively; with ``-singlestep`` and
``-d exec,nochain`` every executed instruction is one "Trace" line with its PC.
"""
from __future__ import annotations

import os
import re
import subprocess
import tempfile
import threading
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from elf32 import Elf32

FLASH_BASE, FLASH_SIZE = 0x00000000, 4 << 20
RAM_BASE, RAM_SIZE = 0x20000000, 4 << 20
PPB_BASE, PPB_SIZE = 0xE0000000, 1 << 20  # System Control Space (CPACR, CFSR)
MAX_INSNS = 4_000_000_000  # bound on one run; a hung image fails instead of spinning (the M0+ soft-float setups need ~1e9)

SYS_WRITE0, SYS_EXIT, SYS_EXIT_EXTENDED = 0x04, 0x18, 0x20
ADP_APPLICATION_EXIT = 0x20026


# The targets (mk/cross.mk TARGET): unicorn's CPU model, and the QEMU board and CPU of the
# cross-check. QEMU has no Cortex-M0+ board with this memory map; the M0+ image (ARMv6-M, a
# subset of ARMv7-M) runs on the AN385's Cortex-M3 executing the same instruction stream.
UNICORN_CPU = {"m4f": "UC_CPU_ARM_CORTEX_M4", "m3": "UC_CPU_ARM_CORTEX_M3", "m0plus": "UC_CPU_ARM_CORTEX_M0",
               "m0plus-fixed": "UC_CPU_ARM_CORTEX_M0"}
QEMU_BOARD = {"m4f": ("mps2-an386", "cortex-m4"), "m3": ("mps2-an385", "cortex-m3"),
              "m0plus": ("mps2-an385", "cortex-m3"), "m0plus-fixed": ("mps2-an385", "cortex-m3")}


class EmuError(RuntimeError):
    pass


@dataclass
class BenchRun:
    emulator: str
    exit_code: int
    output: str
    counts: dict[int, int]  # case index -> executed instructions in the window
    # case index -> executed instructions per address (only when profiling)
    profile: dict[int, Counter] = field(default_factory=dict)
    # case index -> name of the case's run() wrapper (read from the table in memory)
    run_funcs: dict[int, str] = field(default_factory=dict)

    def cases(self) -> list[dict]:
        """The harness' own lines: index, name, func, variant, measured stack."""
        rows = []
        for m in re.finditer(r"^bench (\d+) (\S+) (\S+) (\S+) (stack|stack-overflow) (\d+)$",
                             self.output, re.M):
            idx = int(m.group(1))
            rows.append({
                "index": idx, "name": m.group(2), "func": "" if m.group(3) == "-" else m.group(3),
                "variant": m.group(4), "stack_measured_B": int(m.group(6)),
                "stack_overflow": m.group(5) != "stack",
                "instructions": self.counts.get(idx),
            })
        notes = {int(m.group(1)): m.group(2) for m in re.finditer(r"^note (\d+) (.*)$", self.output, re.M)}
        for r in rows:
            if r["index"] in notes:
                r["note"] = notes[r["index"]]
        return rows


def _thumb_len(hw: int) -> int:
    return 4 if (hw >> 11) in (0b11101, 0b11110, 0b11111) else 2


def block_insns(code: bytes, addr: int) -> tuple[int, ...]:
    """Addresses of the Thumb instructions in one translation block's bytes."""
    out, o = [], 0
    while o + 1 < len(code):
        out.append(addr + o)
        o += _thumb_len(code[o] | (code[o + 1] << 8))
    return tuple(out)


def run_unicorn(elf_path: Path, profile: bool = False, cpu: str = "m4f") -> BenchRun:
    """Runs the image from reset on unicorn's model of the target's CPU and counts each case's window
    a translation block at a time (see the module's docstring)."""
    from unicorn import Uc, UcError, UC_ARCH_ARM, UC_MODE_THUMB, UC_MODE_MCLASS, UC_HOOK_BLOCK, UC_HOOK_CODE
    from unicorn import UC_HOOK_INTR
    from unicorn import arm_const as A

    elf = Elf32(elf_path)
    uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
    uc.ctl_set_cpu_model(getattr(A, UNICORN_CPU[cpu]))
    uc.mem_map(FLASH_BASE, FLASH_SIZE)
    uc.mem_map(RAM_BASE, RAM_SIZE)
    uc.mem_map(PPB_BASE, PPB_SIZE)
    for seg in elf.segments:
        uc.mem_write(seg.paddr, seg.data)
    sp0, reset = (int.from_bytes(uc.mem_read(FLASH_BASE + 4 * i, 4), "little") for i in range(2))
    uc.reg_write(A.UC_ARM_REG_SP, sp0)

    a_semi = elf.addr("port_semihost")
    # Images without the benchmark markers (magdrag.elf) just run to their exit.
    a_begin = elf.addr("bench_begin") if "bench_begin" in elf.symbols else -1
    a_end = elf.addr("bench_end") if "bench_end" in elf.symbols else -1
    out: list[str] = []
    counts: dict[int, int] = {}
    profiles: dict[int, Counter] = {}
    st = {"case": -1, "n": 0, "exit": None, "blocks": None, "err": None}
    # (block address, size) -> its instructions' addresses; the code is in flash and never changes.
    decoded: dict[tuple[int, int], tuple[int, ...]] = {}

    def read_cstr(addr: int) -> str:
        buf = bytearray()
        while len(buf) < 4096:
            chunk = bytes(uc.mem_read(addr + len(buf), 64))
            z = chunk.find(b"\0")
            if z >= 0:
                buf += chunk[:z]
                break
            buf += chunk
        return buf.decode(errors="replace")

    def fail(msg: str) -> None:
        st["err"] = msg
        uc.emu_stop()

    def semihost() -> None:
        op, arg = uc.reg_read(A.UC_ARM_REG_R0), uc.reg_read(A.UC_ARM_REG_R1)
        if op == SYS_WRITE0:
            out.append(read_cstr(arg))
        elif op == SYS_EXIT_EXTENDED:
            reason, code = (int.from_bytes(uc.mem_read(arg + 4 * i, 4), "little") for i in range(2))
            st["exit"] = code if reason == ADP_APPLICATION_EXIT else 1
            uc.emu_stop()
            return
        elif op == SYS_EXIT:
            st["exit"] = 0 if arg == ADP_APPLICATION_EXIT else 1
            uc.emu_stop()
            return
        else:
            raise EmuError(f"unicorn: unsupported semihosting op {op:#x}")
        uc.reg_write(A.UC_ARM_REG_R0, 0)
        uc.reg_write(A.UC_ARM_REG_PC, uc.reg_read(A.UC_ARM_REG_LR))

    def block(_uc, addr: int, size: int, _user) -> None:
        if addr == a_end:
            return  # the run stops here, before bench_end's first instruction
        key = (addr, size)
        ins = decoded.get(key)
        if ins is None:
            ins = decoded[key] = block_insns(bytes(uc.mem_read(addr, size)), addr)
            if not ins or addr < a_end < addr + size:
                fail(f"unicorn: case {st['case']}: a translation block of {size} B at {addr:#x} "
                     f"({elf.func_at(addr)}) is not one this counter can take")
        st["n"] += len(ins)
        if st["blocks"] is not None:
            st["blocks"][key] += 1

    def semi(_uc, addr: int, _size: int, _user) -> None:
        if addr != a_semi:
            return
        if st["case"] >= 0:
            fail(f"unicorn: case {st['case']} calls port_semihost inside its counted window")
            return
        semihost()

    def intr(_uc, intno: int, _user) -> None:
        # A block cut short by an exception would be counted whole: no case may take one.
        if st["case"] >= 0:
            fail(f"unicorn: case {st['case']} takes exception {intno} inside its counted window")

    def run(pc: int, until: int) -> int:
        # The stop address is compiled into the translated code: blocks translated for the previous
        # stop address would run through this one.
        uc.ctl_flush_tb()
        try:
            uc.emu_start(pc | 1, until, count=MAX_INSNS)
        except UcError as e:
            pc = uc.reg_read(A.UC_ARM_REG_PC)
            raise EmuError(f"unicorn: {elf_path}: {e} at pc={pc:#x} ({elf.func_at(pc)})") from None
        if st["err"]:
            raise EmuError(f"{st['err']} ({elf_path})")
        return uc.reg_read(A.UC_ARM_REG_PC) & ~1

    uc.hook_add(UC_HOOK_CODE, semi, begin=a_semi, end=a_semi)
    uc.hook_add(UC_HOOK_INTR, intr)
    # Outside the windows (the setups: warm-ups of up to ~1e9 instructions on the M0+) there is no
    # hook but the semihosting one: the image runs at the emulator's speed up to the next bench_begin.
    pc = run(reset, a_begin if a_begin >= 0 else 0xFFFFFFFF)
    while st["exit"] is None and pc == a_begin:
        st["case"] = uc.reg_read(A.UC_ARM_REG_R0)
        st["n"] = -1  # the window opens after bench_begin's first instruction
        st["blocks"] = Counter() if profile else None
        h = uc.hook_add(UC_HOOK_BLOCK, block)
        pc = run(a_begin, a_end)
        uc.hook_del(h)
        if st["exit"] is not None or pc != a_end:
            raise EmuError(f"unicorn: {elf_path}: case {st['case']} left its window at pc={pc:#x} "
                           f"({elf.func_at(pc)}) instead of reaching bench_end")
        counts[st["case"]] = st["n"]
        if st["blocks"] is not None:
            pcs: Counter = Counter()
            for (b, s), k in st["blocks"].items():
                for a in decoded[(b, s)]:
                    pcs[a] += k
            pcs[a_begin] -= 1
            profiles[st["case"]] = +pcs
        st["case"] = -1
        pc = run(a_end, a_begin)

    if st["exit"] is None:
        raise EmuError(f"unicorn: {elf_path} did not exit within {MAX_INSNS} instructions; its output so far:\n"
                       + "".join(out)[-2000:])
    run_funcs: dict[int, str] = {}
    if "bench_cases" in elf.symbols:
        n = int.from_bytes(uc.mem_read(elf.addr("bench_n_cases"), 4), "little")
        base = elf.addr("bench_cases")
        stride = elf.symbols["bench_cases"].size // max(n, 1)  # bench_case_t; run is its 5th pointer
        for i in range(n):
            fn = int.from_bytes(uc.mem_read(base + stride * i + 16, 4), "little") & ~1
            run_funcs[i] = elf.func_at(fn) or f"{fn:#x}"
    return BenchRun("unicorn", st["exit"], "".join(out), counts, profiles, run_funcs)


def by_function(elf: Elf32, pcs: Counter) -> Counter:
    """Executed instructions per function from a per-address profile."""
    funcs = sorted((s.value & ~1, s.size, s.name) for s in elf.symbols.values() if s.kind == "func")
    import bisect
    starts = [f[0] for f in funcs]
    out: Counter = Counter()
    for pc, n in pcs.items():
        i = bisect.bisect_right(starts, pc) - 1
        name = funcs[i][2] if i >= 0 and pc < funcs[i][0] + max(funcs[i][1], 2) else f"?{pc:#x}"
        out[name] += n
    return out


TRACE_RE = re.compile(rb"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")


def qemu_base(cpu: str = "m4f") -> list[str]:
    board, qcpu = QEMU_BOARD[cpu]
    return ["-M", board, "-cpu", qcpu, "-nographic", "-monitor", "none", "-serial", "none",
            "-semihosting-config", "enable=on,target=native"]


def run_qemu_plain(elf_path: Path, qemu: str = "qemu-system-arm", timeout_s: float = 300.0,
                   cpu: str = "m4f") -> tuple[int, str]:
    """(exit status, semihosting output) of one run of the image on QEMU."""
    try:
        # QEMU writes the semihosting console to stderr.
        p = subprocess.run([qemu, *qemu_base(cpu), "-kernel", str(elf_path)], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=timeout_s, text=True)
    except FileNotFoundError:
        raise EmuError(f"qemu: {qemu} not found (scripts/setup.sh apt installs qemu-system-arm)") from None
    except subprocess.TimeoutExpired:
        raise EmuError(f"qemu: {elf_path} did not finish within {timeout_s} s") from None
    return p.returncode, p.stdout


def run_qemu(elf_path: Path, qemu: str = "qemu-system-arm", timeout_s: float = 1800.0, cpu: str = "m4f") -> BenchRun:
    """Runs the image on QEMU (mps2-an386 for the M4F, mps2-an385 otherwise), one instruction per
    translation block, and counts the windows from the execution trace (streamed through a FIFO,
    never stored)."""
    elf = Elf32(elf_path)
    a_begin, a_end = elf.addr("bench_begin"), elf.addr("bench_end")
    with tempfile.TemporaryDirectory() as tmp:
        fifo = Path(tmp) / "trace"
        os.mkfifo(fifo)
        cmd = [qemu, *qemu_base(cpu), "-singlestep", "-d", "exec,nochain", "-D", str(fifo), "-kernel", str(elf_path)]
        try:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        except FileNotFoundError:
            raise EmuError(f"qemu: {qemu} not found (scripts/setup.sh apt installs qemu-system-arm)") from None
        timed_out = threading.Event()

        def watchdog() -> None:
            # Bounds the run, and unblocks our open() of the FIFO if QEMU died before opening it.
            try:
                proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                timed_out.set()
                proc.kill()
                proc.wait()
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass

        guard = threading.Thread(target=watchdog, daemon=True)
        guard.start()
        counts: dict[int, int] = {}
        case, n, seen_begin = -1, 0, 0
        with open(fifo, "rb", buffering=1 << 20) as f:
            for line in f:
                m = TRACE_RE.match(line)
                if m is None:
                    continue
                pc = int(m.group(1), 16)
                if case >= 0:
                    if pc == a_end:
                        counts[case] = n
                        case = -1
                    else:
                        n += 1
                    continue
                if pc == a_begin:
                    case, n = seen_begin, 0  # cases run in index order
                    seen_begin += 1
        stdout, _ = proc.communicate()
        guard.join()
    if timed_out.is_set():
        raise EmuError(f"qemu: {elf_path} did not finish within {timeout_s} s")
    text = stdout.decode(errors="replace")
    if proc.returncode != 0 and "bench" not in text:
        raise EmuError(f"qemu failed ({proc.returncode}): {text.strip()}")
    return BenchRun("qemu", proc.returncode, text, counts)


def main() -> int:
    import argparse
    ap = argparse.ArgumentParser(description="Instruction counts of every case of a bench image.")
    ap.add_argument("elf", type=Path)
    ap.add_argument("--qemu", metavar="QEMU", help="also count on QEMU (e.g. qemu-system-arm) and compare")
    ap.add_argument("--target", choices=sorted(UNICORN_CPU), default="m4f", help="the CPU the image was built for")
    a = ap.parse_args()
    r = run_unicorn(a.elf, cpu=a.target)
    q = run_qemu(a.elf, a.qemu, cpu=a.target) if a.qemu else None
    for c in r.cases():
        line = f"{c['index']:3d} {c['name']:<20} {c['variant']:<20} unicorn {c['instructions']}"
        if q is not None:
            qi = q.counts.get(c["index"])
            line += f"  qemu {qi}" + ("" if qi == c["instructions"] else "  DIFFERENT")
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
