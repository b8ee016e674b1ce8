"""The timing tools can fail: the symbol checks, the budget gate and the parsers
behind the stack and instruction counts (scripts/timing/, docs/timing.md)."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts" / "timing"))

import emu  # noqa: E402
import by_function  # noqa: E402
import report  # noqa: E402
import stack  # noqa: E402

M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-O2", "-fno-math-errno"]
needs_arm = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None,
                               reason="arm-none-eabi-gcc missing: scripts/setup.sh apt installs it")


def _lib(tmp: Path, src: str, flags: list[str]) -> Path:
    c = tmp / "t.c"
    c.write_text(src)
    subprocess.run(["arm-none-eabi-gcc", *flags, "-c", str(c), "-o", str(tmp / "t.o")], check=True)
    subprocess.run(["arm-none-eabi-ar", "rcs", str(tmp / "t.a"), str(tmp / "t.o")], check=True)
    return tmp / "t.a"


def _check(kind: str, forbid: str, path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROOT / "scripts/timing/check_syms.sh"), kind, forbid, str(path)],
                          capture_output=True, text=True)


@needs_arm
def test_check_syms_rejects_double_promotion_heap_and_sqrtf_call(tmp_path: Path) -> None:
    bad = ("#include <math.h>\n#include <stdlib.h>\n"
           "float f(float x) { return (float)((double)x * 1.1); }\n"
           "void *h(void) { return malloc(4); }\n")
    r = _check("lib", "hard", _lib(tmp_path, bad, M4F))
    assert r.returncode == 1
    for sym in ("__aeabi_dmul", "__aeabi_f2d", "malloc"):
        assert sym in r.stderr


@needs_arm
def test_check_syms_sqrtf_is_an_instruction_only_with_no_math_errno(tmp_path: Path) -> None:
    src = "#include <math.h>\nfloat g(float x) { return sqrtf(x); }\n"
    with_errno = [f for f in M4F if f != "-fno-math-errno"]
    assert "sqrtf" in _check("lib", "hard", _lib(tmp_path, src, with_errno)).stderr
    assert _check("lib", "hard", _lib(tmp_path, src, M4F)).returncode == 0


@needs_arm
def test_check_syms_soft_float_helpers_allowed_only_without_fpu(tmp_path: Path) -> None:
    src = "float f(float a, float b) { return a * b; }\n"
    soft = _lib(tmp_path, src, ["-mcpu=cortex-m0plus", "-mthumb", "-O2"])
    assert _check("lib", "double", soft).returncode == 0
    r = _check("lib", "hard", soft)
    assert r.returncode == 1 and "__aeabi_fmul" in r.stderr


def _timing(**over: object) -> dict:
    f = {"func": "fsw_x_step", "variants": {"nominal": 100}, "instructions": 100, "worst_variant": "nominal",
         "stack_static_B": 64, "stack_path": ["fsw_x_step"], "stack_measured_B": 60, "cycles_model": 150}
    f.update(over)
    return {"functions": {"x": f}, "crosscheck": {"status": "agree"}, "problems": [],
            "image": {"flash_B": 1000, "ram_B": 500, "stack_worst_B": 100}}


BUDGET = {"clock_hz": 48e6, "cpi_margin": 2.0, "period_s": 1.0, "headroom": 0.25,
          "functions": {"x": {"instructions": 1200, "stack_B": 80}},
          "image": {"flash_B": 2000, "ram_B": 1000, "stack_worst_B": 200}}


def test_budget_gate_passes_within_budget() -> None:
    assert report.check(_timing(), BUDGET) == []
    # a small row may exceed the CPI margin (a few microseconds either way)
    assert report.check(_timing(cycles_model=300), BUDGET) == []


@pytest.mark.parametrize("over, needle", [
    ({"instructions": 1201}, "instructions"),
    ({"stack_static_B": 81}, "static stack"),
    ({"instructions": 1000, "cycles_model": 2001}, "CPI"),
])
def test_budget_gate_fails_when_a_number_is_over(over: dict, needle: str) -> None:
    errs = report.check(_timing(**over), BUDGET)
    assert len(errs) == 1 and needle in errs[0]


def test_budget_gate_fails_on_unbudgeted_missing_or_disagreeing_rows() -> None:
    t = _timing()
    t["functions"]["y"] = dict(t["functions"]["x"])
    assert any("no budget" in e for e in report.check(t, BUDGET))
    b = {**BUDGET, "functions": {**BUDGET["functions"], "z": {"instructions": 1, "stack_B": 1}}}
    assert any("not measured" in e for e in report.check(_timing(), b))
    t = _timing()
    t["crosscheck"]["status"] = "DISAGREE"
    assert any("cross-check" in e for e in report.check(t, BUDGET))


def test_an_optional_row_is_held_when_measured_and_skipped_when_not() -> None:
    # a row of its own build (make timing-orbit): no error where the image lacks it, its budget where it has it
    opt = {"instructions": 100, "stack_B": 1000, "optional": "make timing-orbit"}
    b = {**BUDGET, "functions": {**BUDGET["functions"], "z": opt}}
    assert report.check(_timing(), b) == []
    t = _timing()
    t["functions"]["z"] = {**t["functions"]["x"], "variants": {"nominal": 150}, "instructions": 150}
    assert report.check(t, b) == ["z: 150 instructions (nominal) > budget 100"]


def test_budget_gate_holds_the_average_of_a_schedule() -> None:
    # one synthesis in ten cycles: (9 x 100 + 1 x 1100) / 10 = 200
    t = _timing(variants={"interp": 100, "synthesis": 1100}, instructions=1100, worst_variant="synthesis",
                cycles_model=1500)
    row = {"instructions": 1200, "stack_B": 80, "average_of": {"interp": 9, "synthesis": 1}}
    assert report.cycle_average(t["functions"]["x"], row) == pytest.approx(200.0)
    assert report.check(t, {**BUDGET, "functions": {"x": {**row, "average_instructions": 200}}}) == []
    errs = report.check(t, {**BUDGET, "functions": {"x": {**row, "average_instructions": 199}}})
    assert len(errs) == 1 and "200 instructions on average over 10 cycles > budget 199" in errs[0]
    bad = {**row, "average_of": {"interp": 9, "bucket": 1}, "average_instructions": 1000}
    errs = report.check(t, {**BUDGET, "functions": {"x": bad}})
    assert len(errs) == 1 and "'bucket'" in errs[0]
    errs = report.check(t, {**BUDGET, "functions": {"x": row}})
    assert len(errs) == 1 and "no average_instructions" in errs[0]


def test_budget_proposal_rounds_up_with_headroom() -> None:
    assert report.round_up_2sig(2749 * 1.25) == 3500
    assert report.round_up_2sig(84.0) == 84
    assert report.round_up_2sig(0.0) == 0


def test_stack_decrements_of_prologues() -> None:
    assert stack._sp_decrement("push", "{r4, r5, r6, lr}") == 16
    assert stack._sp_decrement("push", "{r4-r7, lr}") == 20
    assert stack._sp_decrement("vpush", "{d8-d10}") == 24
    assert stack._sp_decrement("vpush", "{s16}") == 4
    assert stack._sp_decrement("stmdb", "sp!, {r4, r5, r6, r7, r8, lr}") == 24
    assert stack._sp_decrement("sub", "sp, #364") == 364
    assert stack._sp_decrement("sub.w", "sp, sp, #1024") == 1024
    assert stack._sp_decrement("sub", "r3, #4") == 0
    assert stack._is_indirect("blx", "r3")
    assert not stack._is_indirect("ldr.w", "pc, [sp], #4")
    assert not stack._is_indirect("bx", "lr")


def test_stack_graph_worst_path_and_recursion() -> None:
    f = {n: stack.Func(n, i * 4) for i, n in enumerate("abcd")}
    f["a"].frame_asm, f["b"].frame_asm, f["c"].frame_asm, f["d"].frame_asm = 8, 100, 40, 16
    f["a"].calls, f["c"].calls = {"b", "c"}, {"d"}
    g = stack.StackGraph(f)
    assert g.worst("a") == (108, ["a", "b"])
    f["d"].calls = {"a"}
    with pytest.raises(stack.StackError, match="recursion"):
        stack.StackGraph(f).worst("a")


def test_block_decoding_mixes_16_and_32_bit_instructions() -> None:
    # ite mi, a 32-bit vmov, a 16-bit movs, then itttt eq and four movs.
    code = bytes([0x4c, 0xbf, 0xff, 0xee, 0x00, 0x4a, 0x00, 0x20,
                  0x01, 0xbf, 0x00, 0x20, 0x00, 0x20, 0x00, 0x20, 0x00, 0x20])
    assert emu.block_insns(code, 0x100) == (0x100, 0x102, 0x106, 0x108, 0x10a, 0x10c, 0x10e, 0x110)


# Bench images in miniature: a vector table, a program that opens and closes windows with
# bench_begin(i) / bench_end(i) and exits through port_semihost, and the three marker functions.
_MARKERS = """
    .thumb_func
    .type bench_begin, %function
bench_begin:
    nop
    bx lr
    .thumb_func
    .type bench_end, %function
bench_end:
    bx lr
    .thumb_func
    .type port_semihost, %function
port_semihost:
    bkpt 0xab
    bx lr
    .ltorg
"""


def _assemble(tmp: Path, program: str) -> Path:
    src = tmp / "t.s"
    src.write_text(f"""
    .syntax unified
    .cpu cortex-m4
    .thumb
    .text
    .word 0x20001000
    .word reset + 1
    .global reset
    .thumb_func
reset:
{program}
    movs r0, #0x18     @ SYS_EXIT
    ldr r1, =0x20026   @ ADP_Stopped_ApplicationExit
    bl port_semihost
2:  b 2b
{_MARKERS}""")
    subprocess.run(["arm-none-eabi-as", "-o", str(tmp / "t.o"), str(src)], check=True)
    subprocess.run(["arm-none-eabi-ld", "-Ttext=0", "-e", "reset", "-o", str(tmp / "t.elf"), str(tmp / "t.o")],
                   check=True)
    return tmp / "t.elf"


# bench_begin(0), a window with a condition-failed instruction and a loop, bench_end(0); WINDOW puts
# more into the window.
_WINDOW = """
    movs r0, #0
    bl bench_begin
    movs r0, #0        @ Z set, N clear
    ite mi
    movmi r1, #1       @ fails its condition: counted, as on the silicon
    movpl r1, #2
    movs r2, #3
1:  subs r2, #1
    bne 1b
    WINDOW
    movs r0, #0
    bl bench_end
"""


def _image(tmp: Path, window: str) -> Path:
    return _assemble(tmp, _WINDOW.replace("WINDOW", window))


@needs_arm
def test_unicorn_counts_a_window_with_its_condition_failed_instructions(tmp_path: Path) -> None:
    run = emu.run_unicorn(_image(tmp_path, "nop"), profile=True)
    assert run.exit_code == 0
    # bench_begin's bx; movs, ite, movmi (failed), movpl, movs; 3 x (subs, bne); nop, movs, bl bench_end
    assert run.counts == {0: 1 + 5 + 6 + 3}
    pcs = run.profile[0]
    assert sum(pcs.values()) == 15
    assert max(pcs.values()) == 3  # the loop's two instructions
    assert pcs[emu.Elf32(tmp_path / "t.elf").addr("bench_begin")] == 0  # its first is outside


# Three windows opened and closed by the same code.
_LOOP = """
    movs r4, #0
1:  movs r0, r4
    bl bench_begin
    nop
    nop
    movs r0, r4
    bl bench_end
    adds r4, #1
    cmp r4, #3
    bne 1b
"""


@needs_arm
def test_unicorn_stops_at_every_window_of_a_loop(tmp_path: Path) -> None:
    # The same code opens and closes each window: the stop address of one run must not be lost in
    # blocks translated for the other (the counter flushes them).
    # bench_begin's bx, two nops, movs, bl bench_end
    assert emu.run_unicorn(_assemble(tmp_path, _LOOP)).counts == {0: 5, 1: 5, 2: 5}


@needs_arm
@pytest.mark.parametrize("window, error", [
    ("bl port_semihost", "case 0 calls port_semihost inside its counted window"),
    ("svc 0", "case 0 takes exception 2 inside its counted window"),
])
def test_unicorn_refuses_a_window_it_would_count_wrong(tmp_path: Path, window: str, error: str) -> None:
    # Either cuts a translation block short, which the counter would count whole.
    with pytest.raises(emu.EmuError, match=error):
        emu.run_unicorn(_image(tmp_path, window))


def test_profile_refuses_a_missing_bench_image_by_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "bench.elf"
    with pytest.raises(SystemExit) as e:
        by_function.main([str(missing), "cycle"])
    assert e.value.code == 2
    assert f"{missing}: no such bench image" in capsys.readouterr().err
