#!/usr/bin/env python3
"""Checks the docs' claims that a program can print against what the programs print.

    python scripts/docs/check.py --cycle-defaults build/host/tests/test_cycle \
                                 --cycle-double build/host-double/tests/test_cycle

- docs/fsw-cycle.md "Configuration keys and defaults": the keys of the table are exactly the keys the
  flight library prints (FSW_CYCLE_PRINT_DEFAULTS=1 test_cycle: `key = value` lines), and every default
  written as a number equals the printed default to the 4 significant digits the table uses;
- the struct sizes in docs/fsw-cycle.md and docs/fsw-ekf.md against the `# sizeof ...` line the float
  and double test_cycle print;
- every "`tests/c/test_X.c`, N tests" (or "test_X.c (N tests)") in docs/*.md: N is the number of
  cmocka_unit_test entries of that file.

Exit 1 naming each stale claim (file, line, what the program says), 0 when all hold.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
CYCLE_DOC = DOCS / "fsw-cycle.md"
KEY_TABLE = "## Configuration keys and defaults"
REL_TOL = 5e-4     # the table rounds to 4 significant digits (0.2618 for 15 deg)


def _rel(p: Path) -> Path:
    try:
        return p.relative_to(ROOT)
    except ValueError:
        return p


def _printed(test_cycle: Path) -> str:
    env = dict(os.environ, FSW_CYCLE_PRINT_DEFAULTS="1", CMOCKA_MESSAGE_OUTPUT="stdout")
    return subprocess.run([str(test_cycle)], env=env, capture_output=True, text=True, check=False).stdout


def printed_sizes(test_cycle: Path) -> dict[str, int]:
    """{"config": ..., "state": ..., "ekf": ...} bytes from the `# sizeof` line."""
    m = re.search(r"# sizeof fsw_cycle_config_t = (\d+), fsw_cycle_state_t = (\d+), fsw_ekf_state_t = (\d+)",
                  _printed(test_cycle))
    if m is None:
        raise SystemExit(f"docs check: {test_cycle} printed no `# sizeof` line")
    return {"config": int(m.group(1)), "state": int(m.group(2)), "ekf": int(m.group(3))}


def check_sizes(f: dict[str, int], d: dict[str, int]) -> list[str]:
    problems = []
    text = CYCLE_DOC.read_text(encoding="utf-8")
    want = (f"config {f['config']} bytes, state {f['state']} bytes (float); {d['config']} / {d['state']} (double)")
    m = re.search(r"config \d+ bytes, state \d+ bytes \(float\); \d+ / \d+ \(double\)", text)
    if m is None or m.group(0) != want:
        problems.append(f"docs/fsw-cycle.md: sizes should read '{want}'"
                        + ("" if m is None else f", it says '{m.group(0)}'"))
    ekf_doc = DOCS / "fsw-ekf.md"
    want = f"struct is {f['ekf']} bytes in float ({d['ekf']} in double)"
    m = re.search(r"struct is \d+ bytes in float \(\d+ in double\)", ekf_doc.read_text(encoding="utf-8"))
    if m is None or m.group(0) != want:
        problems.append(f"docs/fsw-ekf.md: the state size should read '{want}'"
                        + ("" if m is None else f", it says '{m.group(0)}'"))
    return problems


def printed_defaults(test_cycle: Path) -> dict[str, float]:
    out = _printed(test_cycle)
    vals = {}
    for line in out.splitlines():
        m = re.fullmatch(r"([A-Za-z][A-Za-z0-9_]*) = (\S+)", line.strip())
        if m:
            vals[m.group(1)] = float(m.group(2))
    if not vals:
        raise SystemExit(f"docs check: {test_cycle} printed no `key = value` lines")
    return vals


def _expand(cell: str) -> list[str]:
    """`a`, `b_{x,y}_T` -> [a, b_x_T, b_y_T]."""
    keys: list[str] = []
    for name in re.findall(r"`([^`]+)`", cell):
        m = re.fullmatch(r"(.*)\{([^}]*)\}(.*)", name)
        keys += [m.group(1) + p + m.group(3) for p in m.group(2).split(",")] if m else [name]
    return keys


def _number(tok: str) -> float | None:
    m = re.match(r"\s*([-+]?\d[\d.]*(?:e[-+]?\d+)?)(?:\s|$|\()", tok)
    return float(m.group(1)) if m else None


def check_key_table(defaults: dict[str, float]) -> list[str]:
    lines = CYCLE_DOC.read_text(encoding="utf-8").splitlines()
    try:
        start = next(i for i, ln in enumerate(lines) if ln.startswith(KEY_TABLE))
    except StopIteration:
        return [f"{CYCLE_DOC.relative_to(ROOT)}: no section '{KEY_TABLE}'"]
    problems, seen = [], {}
    for i in range(start + 1, len(lines)):
        ln = lines[i]
        if ln.startswith("## "):
            break
        if not ln.startswith("| `"):
            continue
        cells = [c.strip() for c in ln.strip().strip("|").split("|")]
        keys = _expand(cells[0])
        vals = [v.strip() for v in cells[1].split(",")] if len(cells) > 1 else []
        for j, k in enumerate(keys):
            seen[k] = i + 1
            if k not in defaults:
                problems.append(f"docs/fsw-cycle.md:{i + 1}: `{k}` is not a key of the flight library")
                continue
            v = _number(vals[j]) if len(vals) == len(keys) else (_number(vals[0]) if len(vals) == 1 else None)
            d = defaults[k]
            if v is not None and not math.isclose(v, d, rel_tol=REL_TOL, abs_tol=1e-30):
                problems.append(f"docs/fsw-cycle.md:{i + 1}: `{k}` default written {v:g}, the library's is {d:.6g}")
    for k in defaults:
        if k not in seen:
            problems.append(f"docs/fsw-cycle.md: key `{k}` (default {defaults[k]:.6g}) is missing from the table")
    return problems


def check_test_counts() -> list[str]:
    problems = []
    pat = re.compile(r"(tests/c/(test_[a-z0-9_]+)\.c)`?(?:,| \() ?(\d+) tests")
    for doc in sorted(DOCS.glob("*.md")):
        for n, ln in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
            for m in pat.finditer(ln):
                src = ROOT / m.group(1)
                if not src.exists():
                    problems.append(f"{_rel(doc)}:{n}: {m.group(1)} does not exist")
                    continue
                count = len(re.findall(r"\bcmocka_unit_test\w*\s*\(", src.read_text(encoding="utf-8")))
                if count != int(m.group(3)):
                    problems.append(f"{_rel(doc)}:{n}: {m.group(1)} has {count} tests, "
                                    f"the page says {m.group(3)}")
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycle-defaults", type=Path, required=True, help="the host test_cycle program (float)")
    ap.add_argument("--cycle-double", type=Path, required=True, help="the host-double test_cycle program")
    a = ap.parse_args(argv)
    problems = (check_key_table(printed_defaults(a.cycle_defaults)) + check_test_counts()
                + check_sizes(printed_sizes(a.cycle_defaults), printed_sizes(a.cycle_double)))
    for p in problems:
        print(f"docs check: {p}", file=sys.stderr)
    if not problems:
        print("docs check: the config key table, the struct sizes and the test counts match the programs")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
