#!/usr/bin/env python3
"""Measures the cross build and writes build/timing.json (run by `make timing`).

  * instruction counts of every benchmark case of bench.elf on unicorn's Cortex-M4
    model, with a per-address profile for the cycle estimate (cycles.py);
  * the same counts from QEMU's single-step trace (-M mps2-an386): they must agree
    exactly, case by case, or this script fails;
  * static worst-case stack of each benchmarked function (stack.py) and, as a check,
    the high-water mark the harness measured: the static bound must not be below it;
  * flash / RAM of magdrag.elf (the flight image) and what each object contributes;
  * magdrag.elf run to completion on QEMU (its own output checks, exit status 0).
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cycles  # noqa: E402
import emu  # noqa: E402
import stack  # noqa: E402
from elf32 import Elf32  # noqa: E402


# Indirect calls the static stack analysis is told about: object whose functions call
# through a pointer -> candidate target sets; the first set present in the image is used.
# The node core reaches the CAN port through fsw_can_port_t's function pointers: in
# magdrag.elf that is the bare-metal port (bm_send/bm_recv, whose driver is can_capture.c),
# in bench.elf canned.c's sink. On an OBC the real driver's obc_can_hw_transmit depth counts.
INDIRECT_TARGETS = {"fsw_node": [["bm_send", "bm_recv"], ["canned_sink_send", "canned_sink_recv"]]}


def resolve_indirect(g: "stack.StackGraph") -> dict:
    done = {}
    for obj, sets in INDIRECT_TARGETS.items():
        for targets in sets:
            if all(t in g.funcs for t in targets):
                done[obj] = {"callers": g.resolve_indirect(obj, targets), "targets": targets}
                break
    return done


def tool_version(cmd: list[str]) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.splitlines()[0].strip()
    except (OSError, subprocess.CalledProcessError, IndexError):
        return "unknown"


def section_sizes(elf: Path, size_tool: str) -> dict[str, int]:
    out = subprocess.run([size_tool, "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sizes: dict[str, int] = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


def memory(elf: Path, size_tool: str) -> dict[str, int]:
    s = section_sizes(elf, size_tool)
    flash_sections = (".text", ".ARM.extab", ".ARM.exidx", ".data")
    flash = sum(s.get(k, 0) for k in flash_sections)
    ram_static = s.get(".data", 0) + s.get(".bss", 0)
    return {"flash_B": flash, "text_B": s.get(".text", 0), "data_B": s.get(".data", 0),
            "bss_B": s.get(".bss", 0), "stack_reserved_B": s.get(".stack", 0),
            "ram_static_B": ram_static, "ram_B": ram_static + s.get(".stack", 0)}


MAP_IN_RE = re.compile(r"^ (\.(?:text|rodata|data|bss)[^\s]*)\s*(?:\n\s+|\s+)(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S+)"
                       r"(?:\n\s+(0x[0-9a-f]+) \(size before relaxing\))?", re.M)


def per_object(map_path: Path) -> dict[str, dict[str, int]]:
    """Linked bytes per input object (after --gc-sections), from the linker map."""
    text = map_path.read_text()
    start = text.find("Linker script and memory map")  # skips the discarded-sections list
    if start >= 0:
        text = text[start:]
    out: dict[str, dict[str, int]] = defaultdict(lambda: {"text_B": 0, "rodata_B": 0, "data_B": 0, "bss_B": 0})
    for m in MAP_IN_RE.finditer(text):
        sec, size, obj = m.group(1), int(m.group(3), 16), m.group(4)
        if m.group(5):  # merged strings: ld prints the merged total for every contributor
            size = min(size, int(m.group(5), 16))
        if size == 0:
            continue
        mm = re.search(r"([^/]+\.a)\(([^)]+)\)$", obj)
        name = f"{mm.group(1)}({mm.group(2)})" if mm else Path(obj).name
        kind = sec.split(".")[1]
        out[name][f"{kind}_B"] += size
    return dict(out)


def archive_objects(lib: Path, size_tool: str) -> dict[str, dict[str, int]]:
    """Bytes of every object of the archive as compiled (before --gc-sections), Berkeley format:
    text includes rodata."""
    out = subprocess.run([size_tool, str(lib)], capture_output=True, text=True, check=True).stdout
    objs: dict[str, dict[str, int]] = {}
    for line in out.splitlines()[1:]:
        p = line.split()
        if len(p) >= 6 and p[0].isdigit():
            objs[p[5].split("(")[-1].rstrip(")")] = {"text_B": int(p[0]), "data_B": int(p[1]), "bss_B": int(p[2])}
    return objs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cross-dir", type=Path, default=Path("build/cross"))
    ap.add_argument("--target", choices=sorted(emu.UNICORN_CPU), default="m4f",
                    help="the CPU the images were built for (mk/cross.mk TARGET)")
    ap.add_argument("--qemu", default="qemu-system-arm")
    ap.add_argument("--cross-compile", default="arm-none-eabi-")
    ap.add_argument("--out", type=Path, default=Path("build/timing.json"))
    ap.add_argument("--no-qemu-crosscheck", action="store_true", help="skip the QEMU trace (faster; not for CI)")
    ap.add_argument("--qemu-crosscheck", action="store_true",
                    help="trace on QEMU also for the soft-float targets (their setups run ~1e9 instructions: hours)")
    args = ap.parse_args()
    d: Path = args.cross_dir
    bench, image = d / "bench.elf", d / "magdrag.elf"
    for p in (bench, image):
        if not p.is_file():
            print(f"measure: {p} missing: run `make cross` first", file=sys.stderr)
            return 2
    objdump = args.cross_compile + "objdump"
    t0 = time.monotonic()

    # 1. Instruction counts (unicorn, with profile).
    uc = emu.run_unicorn(bench, profile=True, cpu=args.target)
    if uc.exit_code != 0:
        print(f"measure: bench.elf exited with {uc.exit_code} on unicorn:\n{uc.output}", file=sys.stderr)
        return 1
    cases = uc.cases()
    if len(cases) != len(uc.counts):
        print(f"measure: {len(cases)} harness lines but {len(uc.counts)} counted windows", file=sys.stderr)
        return 1
    t_uc = time.monotonic() - t0

    # 2. Cross-check against QEMU, every case.
    crosscheck: dict = {"emulators": ["unicorn " + _unicorn_version(), tool_version([args.qemu, "--version"])]}
    if args.no_qemu_crosscheck:
        crosscheck["status"] = "skipped (--no-qemu-crosscheck)"
    elif args.target != "m4f" and not args.qemu_crosscheck:
        # The counter is the same code for every CPU model and is cross-checked on the M4F; the
        # soft-float setups (warm-ups of hundreds of cycles) are too long for a per-instruction trace.
        crosscheck["status"] = "skipped (soft-float target: --qemu-crosscheck traces it)"
    else:
        q = emu.run_qemu(bench, args.qemu, cpu=args.target)
        diffs = [f"case {i} ({c['name']} {c['variant']}): unicorn {uc.counts.get(i)} qemu {q.counts.get(i)}"
                 for i, c in enumerate(cases) if q.counts.get(i) != uc.counts.get(i)]
        crosscheck.update({"cases": len(cases), "mismatches": diffs, "qemu_exit": q.exit_code,
                           "status": "agree" if not diffs and q.exit_code == 0 else "DISAGREE"})
        if diffs or q.exit_code != 0:
            print("measure: unicorn and QEMU disagree:\n  " + "\n  ".join(diffs or [f"qemu exit {q.exit_code}"]),
                  file=sys.stderr)
            return 1
    t_q = time.monotonic() - t0 - t_uc

    # 3. Stack: static bound per function, checked against the measured high-water mark.
    su = sorted((d / "obj").glob("*.su")) + sorted((d / "port").glob("*.su"))
    g = stack.analyse(bench, Path(str(bench) + ".map"), su, objdump)
    resolved = resolve_indirect(g)
    est = g.estimator_check()
    costs = cycles.cost_table(bench, objdump)
    belf = Elf32(bench)
    null_count = next((c["instructions"] for c in cases if c["name"] == "null"), 0)
    problems: list[str] = []
    for c in cases:
        i = c["index"]
        if c["func"]:
            c["stack_static_B"], c["stack_path"] = g.worst(c["func"])
        run = uc.run_funcs.get(i)
        c["stack_measured_call_B"] = c["stack_measured_B"]
        if run:
            bound, _ = g.worst(run)
            c["run_wrapper"] = run
            # The harness measures below run()'s caller; the wrapper's own frame is not the function's.
            c["stack_measured_call_B"] = max(0, c["stack_measured_B"] - g.funcs[run].frame)
            if bound < c["stack_measured_B"]:
                problems.append(f"{c['name']} {c['variant']}: static bound {bound} B of {run} is below the "
                                f"measured {c['stack_measured_B']} B: the stack analysis missed something")
        if c["stack_overflow"]:
            problems.append(f"{c['name']} {c['variant']}: the stack overflowed its reservation")
        pcs = uc.profile.get(i, Counter())
        cyc, mix = cycles.estimate(pcs, costs)
        c["cycles_model"] = cyc
        c["mix"] = dict(mix.most_common(8))
        top = emu.by_function(belf, pcs).most_common(6)
        c["top_functions"] = [[n, k] for n, k in top]

    # Per function: worst case over its input sets.
    funcs: dict[str, dict] = {}
    for c in cases:
        if c["name"] == "null":
            continue
        f = funcs.setdefault(c["name"], {"func": c["func"], "variants": {}, "instructions": 0, "worst_variant": "",
                                         "stack_static_B": c.get("stack_static_B", 0),
                                         "stack_path": c.get("stack_path", []), "stack_measured_B": 0,
                                         "cycles_model": 0})
        f["variants"][c["variant"]] = c["instructions"]
        if c.get("stack_static_B", 0) > f["stack_static_B"]:  # rows may cover several functions
            f["stack_static_B"], f["stack_path"], f["func"] = c["stack_static_B"], c["stack_path"], c["func"]
        if c["instructions"] > f["instructions"]:
            f["instructions"], f["worst_variant"] = c["instructions"], c["variant"]
            f["cycles_model"] = c["cycles_model"]
            f["top_functions"] = c["top_functions"]
        f["stack_measured_B"] = max(f["stack_measured_B"], c["stack_measured_call_B"])

    # 4. The flight image: memory, static stack from reset, and a run on QEMU.
    gi = stack.analyse(image, Path(str(image) + ".map"), su, objdump)
    resolved_img = resolve_indirect(gi)
    img_stack, img_path = gi.worst("Reset_Handler")
    mem = memory(image, args.cross_compile + "size")
    # An exception on top of the deepest path stacks 26 words with the FP context (8 without),
    # plus 4 B of 8-byte alignment.
    exc_frame = (26 if args.target == "m4f" else 8) * 4 + 4
    if img_stack + exc_frame > mem["stack_reserved_B"]:
        problems.append(f"magdrag.elf: worst stack path {img_stack} B + exception frame {exc_frame} B exceeds "
                        f"the reserved {mem['stack_reserved_B']} B")
    rc, out = emu.run_qemu_plain(image, args.qemu, cpu=args.target)
    if rc != 0:
        problems.append(f"magdrag.elf exits with {rc} on QEMU:\n{out}")

    modules_built = sorted(p.stem for p in (d / "obj").glob("*.o"))
    lib_dis = subprocess.run([objdump, "-d", str(d / "libfsw.a")], capture_output=True, text=True, check=True).stdout
    vsqrt = len(re.findall(r"\tvsqrt\.f32\t", lib_dis))
    result = {
        "generated_by": "make timing (scripts/timing/measure.py --cross-dir " + str(d) + " --target " + args.target + ")",
        "target": args.target,
        "toolchain": tool_version([args.cross_compile + "gcc", "--version"]),
        "cpu_flags": _cpu_flags(d, args.cross_compile),
        "modules_built": modules_built,
        "harness_overhead_instructions": null_count,
        "vsqrt_in_library": vsqrt,
        "functions": funcs,
        "cases": cases,
        "crosscheck": crosscheck,
        "stack_method": {
            "frames": "GCC -fstack-usage (.su) for our code; library code (libm, libgcc) from the sum of SP "
                      "decrements in its disassembly",
            "graph": "direct calls and tail calls from the disassembly of the linked image; worst path = "
                     "frame + deepest callee; recursion or indirect calls fail the analysis",
            "estimator_vs_su": est,
            "indirect_calls_resolved": {"bench.elf": resolved, "magdrag.elf": resolved_img},
        },
        "image": {"file": str(image), **mem, "stack_worst_B": img_stack, "stack_worst_path": img_path,
                  "exception_frame_B": exc_frame, "qemu_exit": rc, "qemu_output": out,
                  "objects": per_object(Path(str(image) + ".map"))},
        "library": {"file": str(d / "libfsw.a"), "objects": archive_objects(d / "libfsw.a", args.cross_compile + "size")},
        "problems": problems,
        "elapsed_s": {"unicorn": round(t_uc, 2), "qemu": round(t_q, 2), "total": round(time.monotonic() - t0, 2)},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"measure: {len(cases)} cases, {len(funcs)} functions, QEMU cross-check {crosscheck['status']}, "
          f"image flash {mem['flash_B']} B RAM {mem['ram_B']} B, stack worst {img_stack} B "
          f"-> {args.out} ({result['elapsed_s']['total']} s)")
    if problems:
        print("measure: problems:\n  " + "\n  ".join(problems), file=sys.stderr)
        return 1
    return 0


def _unicorn_version() -> str:
    import unicorn
    return unicorn.__version__


def _cpu_flags(d: Path, cross_compile: str) -> str:
    """What the image was built for, from its ELF build attributes."""
    try:
        out = subprocess.run([cross_compile + "readelf", "-A", str(d / "magdrag.elf")], capture_output=True,
                             text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    keep = [ln.strip() for ln in out.splitlines() if re.match(r"\s*Tag_(CPU_name|FP_arch|ABI_VFP_args)", ln)]
    return "; ".join(keep)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (stack.StackError, emu.EmuError) as e:
        print(f"measure: {e}", file=sys.stderr)
        sys.exit(1)
