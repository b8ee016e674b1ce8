#!/usr/bin/env python3
"""Where a bench row's instructions go, function by function (unicorn, deterministic).

  by_function.py build/cross/bench.elf ROW[:VARIANT] ...
      e.g. cycle.ekf.real.formation:interp guidance.observer:fill

Each function is counted with its own instructions only (its callees appear on their own lines),
so two rows compare function by function; the row's total is the bench's figure.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import emu  # noqa: E402
from elf32 import Elf32  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bench", type=Path, help="the bench image (make cross: build/cross/bench.elf)")
    ap.add_argument("rows", nargs="+", help="ROW or ROW:VARIANT, as in build/timing.json")
    ap.add_argument("--top", type=int, default=25, help="functions listed per row (default 25)")
    args = ap.parse_args(argv)
    if not args.bench.is_file():
        ap.error(f"{args.bench}: no such bench image (make cross builds it)")
    run = emu.run_unicorn(args.bench, profile=True)
    elf = Elf32(args.bench)
    found = set()
    for case in run.cases():
        key = f"{case['name']}:{case['variant']}"
        hit = [w for w in args.rows if w in (key, case["name"])]
        if not hit:
            continue
        found.update(hit)
        print(f"{key} {case['instructions']}")
        for name, count in emu.by_function(elf, run.profile.get(case["index"])).most_common(args.top):
            print(f"   {count:7d} {name}")
    missing = [w for w in args.rows if w not in found]
    if missing:
        print(f"by_function: no bench row {', '.join(missing)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
