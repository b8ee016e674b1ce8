"""Static worst-case stack depth over the call graph of a linked image.

Method:
  * frame of each function = what GCC reports in its -fstack-usage file (.su)
    for functions we compile; the linker map (one section per function from
    -ffunction-sections) says which object, hence which .su, a function came from;
  * frame of library functions (newlib libm/libc, libgcc: no .su) = the sum of
    every stack-pointer decrement in its disassembly (push, vpush, stmdb sp!,
    sub sp): an upper bound for straight prologues. The same estimate is computed
    for our functions and compared with the .su value as a check of the estimator;
  * edges = direct calls (bl/blx <label>) and branches to another function's entry
    (tail calls), from the disassembly of the linked image, so inlining and
    --gc-sections are already applied. A tail call is counted as a call (the
    caller's frame is taken as still live): conservative;
  * worst(f) = frame(f) + max over callees worst(callee). A cycle (recursion) or an
    indirect call (blx/bx through a register, ldr pc) reachable from a function is
    reported, because it makes the bound meaningless; flight code has neither.
"""
from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

FUNC_RE = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
INSN_RE = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")
TARGET_RE = re.compile(r"^([0-9a-f]+) <([^>+]+)(\+0x[0-9a-f]+)?>")
MAP_SECTION_RE = re.compile(r"^ \.text\.(\S+)\s*(?:\n\s+|\s+)(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S+)", re.M)
REG_LIST_RE = re.compile(r"\{([^}]*)\}")


@dataclass
class Func:
    name: str
    addr: int
    frame_su: int | None = None       # from -fstack-usage
    su_kind: str = ""                 # static | dynamic | dynamic,bounded
    frame_asm: int = 0                # from the disassembly
    calls: set[str] = field(default_factory=set)
    indirect: bool = False
    last: tuple[str, str] | None = None  # the previous instruction (jump-table idiom)
    obj: str = ""

    @property
    def frame(self) -> int:
        return self.frame_su if self.frame_su is not None else self.frame_asm


def _reg_count(operands: str) -> tuple[int, int]:
    """(number of core registers, bytes of FP registers) in a {list}."""
    m = REG_LIST_RE.search(operands)
    if not m:
        return 0, 0
    core, fp_bytes = 0, 0
    for part in m.group(1).split(","):
        part = part.strip()
        rng = re.match(r"([sd])(\d+)-[sd](\d+)", part)
        crng = re.match(r"r(\d+)-r(\d+)$", part)
        if rng:
            n = int(rng.group(3)) - int(rng.group(2)) + 1
            fp_bytes += n * (4 if rng.group(1) == "s" else 8)
        elif crng:
            core += int(crng.group(2)) - int(crng.group(1)) + 1
        elif re.match(r"s\d+$", part):
            fp_bytes += 4
        elif re.match(r"d\d+$", part):
            fp_bytes += 8
        elif part:
            core += 1
    return core, fp_bytes


def _sp_decrement(mnem: str, ops: str) -> int:
    base = mnem.split(".")[0]
    if base == "push":
        return 4 * _reg_count(ops)[0]
    if base == "vpush":
        return _reg_count(ops)[1]
    if base in ("stmdb", "stmfd") and ops.startswith("sp!"):
        return 4 * _reg_count(ops)[0]
    if base in ("vstmdb",) and ops.startswith("sp!"):
        return _reg_count(ops)[1]
    if base in ("sub", "subw"):
        m = re.match(r"sp,\s*(?:sp,\s*)?#(\d+)", ops)
        if m:
            return int(m.group(1))
    if base == "str" and re.search(r"\[sp, #-(\d+)\]!", ops):
        return int(re.search(r"\[sp, #-(\d+)\]!", ops).group(1))
    return 0


def _is_jump_table(prev: tuple[str, str] | None, mnem: str, ops: str) -> bool:
    """A switch on ARMv6-M: `ldr rN, [rT, rI]` (an entry of a table of addresses) then
    `mov pc, rN`. A jump inside the function, not a call: the frame does not change."""
    m = re.fullmatch(r"pc,\s*(r\d+)", ops)
    if mnem.split(".")[0] != "mov" or m is None or prev is None:
        return False
    pm = re.fullmatch(r"(r\d+),\s*\[r\d+,\s*r\d+\]", prev[1])
    return prev[0].split(".")[0] == "ldr" and pm is not None and pm.group(1) == m.group(1)


def _is_indirect(mnem: str, ops: str) -> bool:
    base = mnem.split(".")[0]
    if base == "blx" and re.match(r"r\d+|ip|lr", ops):
        return True
    if base == "bx" and not ops.startswith("lr"):
        return True
    if base == "ldr" and ops.startswith("pc,") and not re.match(r"pc,\s*\[sp\]", ops):
        return True  # ldr pc, [sp], #4 is a return (pop of one register)
    if base == "mov" and ops.startswith("pc,"):
        return True
    return False


def parse_su(paths: list[Path]) -> dict[tuple[str, str], tuple[int, str]]:
    """(object stem, function) -> (bytes, qualifier) from .su files."""
    out: dict[tuple[str, str], tuple[int, str]] = {}
    for p in paths:
        for line in p.read_text().splitlines():
            parts = line.split("\t")
            if len(parts) != 3:
                continue
            name = parts[0].rsplit(":", 1)[-1]
            out[(p.stem, name)] = (int(parts[1]), parts[2])
    return out


def parse_map(map_path: Path) -> dict[str, str]:
    """function section name -> object stem that provided it (ours only carry .su)."""
    text = map_path.read_text()
    out: dict[str, str] = {}
    for m in MAP_SECTION_RE.finditer(text):
        name, obj = m.group(1), m.group(4)
        # GCC's hot/cold/startup subsections: .text.startup.main -> main
        name = re.sub(r"^(startup|unlikely|hot|exit)\.", "", name)
        mm = re.search(r"\(([^)]+)\.o\)$", obj)
        stem = mm.group(1) if mm else Path(obj).stem
        out.setdefault(name, stem)
    return out


def analyse(elf: Path, map_path: Path, su_files: list[Path], objdump: str = "arm-none-eabi-objdump") -> "StackGraph":
    dis = subprocess.run([objdump, "-d", "--no-show-raw-insn", str(elf)], check=True,
                         capture_output=True, text=True).stdout
    funcs: dict[str, Func] = {}
    by_addr: dict[int, str] = {}
    cur: Func | None = None
    pending: list[tuple[Func, int, str]] = []  # (caller, target addr, target name)
    for line in dis.splitlines():
        m = FUNC_RE.match(line)
        if m:
            cur = Func(m.group(2), int(m.group(1), 16))
            funcs[cur.name] = cur
            by_addr[cur.addr] = cur.name
            continue
        m = INSN_RE.match(line)
        if not m or cur is None:
            continue
        mnem, ops = m.group(2), m.group(3).split("@")[0].strip()
        cur.frame_asm += _sp_decrement(mnem, ops)
        prev, cur.last = cur.last, (mnem, ops)
        if _is_indirect(mnem, ops) and not _is_jump_table(prev, mnem, ops):
            cur.indirect = True
            continue
        base = mnem.split(".")[0]
        is_branch = base in ("bl", "blx") or re.fullmatch(r"b(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?", base)
        if base in ("cbz", "cbnz"):
            continue
        if is_branch:
            t = TARGET_RE.match(ops)
            if t:
                pending.append((cur, int(t.group(1), 16), t.group(2)))
    for caller, addr, name in pending:
        callee = by_addr.get(addr)
        if callee is not None and callee != caller.name:
            caller.calls.add(callee)
    su = parse_su(su_files)
    owner = parse_map(map_path)
    for f in funcs.values():
        stem = owner.get(f.name)
        if stem is not None and (stem, f.name) in su:
            f.frame_su, f.su_kind = su[(stem, f.name)]
            f.obj = stem
    return StackGraph(funcs)


class StackError(RuntimeError):
    pass


class StackGraph:
    def __init__(self, funcs: dict[str, Func]) -> None:
        self.funcs = funcs
        self._memo: dict[str, tuple[int, list[str]]] = {}

    def resolve_indirect(self, obj: str, targets: list[str]) -> list[str]:
        """Declares the possible targets of the indirect calls in the functions of object
        `obj` (file stem, e.g. fsw_node); returns the functions so resolved."""
        done = []
        for f in self.funcs.values():
            if f.indirect and f.obj == obj:
                missing = [t for t in targets if t not in self.funcs]
                if missing:
                    raise StackError(f"indirect-call targets {missing} of {f.name} are not in the image")
                f.calls.update(targets)
                f.indirect = False
                done.append(f.name)
        self._memo.clear()
        return done

    def worst(self, name: str) -> tuple[int, list[str]]:
        """(bytes, deepest call path) from name's entry; raises on recursion or indirect calls."""
        return self._worst(name, ())

    def _worst(self, name: str, stack: tuple[str, ...]) -> tuple[int, list[str]]:
        if name in self._memo:
            return self._memo[name]
        if name in stack:
            raise StackError("recursion: " + " -> ".join(stack + (name,)))
        f = self.funcs.get(name)
        if f is None:
            raise StackError(f"no function {name!r} in the image")
        if f.indirect:
            raise StackError(f"indirect call in {name} (path {' -> '.join(stack + (name,))}): "
                             "the static bound does not cover it")
        best, path = 0, []
        for c in sorted(f.calls):
            d, p = self._worst(c, stack + (name,))
            if d > best:
                best, path = d, p
        res = (f.frame + best, [name] + path)
        self._memo[name] = res
        return res

    def estimator_check(self) -> dict:
        """Compares the disassembly estimate with GCC's .su for our functions."""
        ours = [f for f in self.funcs.values() if f.frame_su is not None and f.su_kind == "static"]
        off = [f"{f.name}: su {f.frame_su} asm {f.frame_asm}" for f in ours if f.frame_asm != f.frame_su]
        return {"functions_compared": len(ours), "mismatches": off}
