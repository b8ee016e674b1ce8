"""The one write-or-check step of the flight code's generators (fsw/can/gen.py, fsw/igrf/gen.py, fsw/ekf/gen.py).

Each generator computes its files' text; this brings the tree in line (--write) or reports what
differs (--check) in the same words, so `make test` names the stale file and the command that
regenerates it.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path


def check_mode(argv: Sequence[str] | None, doc: str | None) -> bool:
    """The generators' command line: exactly one of --write or --check; True for --check."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", action="store_true", help="write the generated files")
    g.add_argument("--check", action="store_true", help="fail if a generated file is out of date")
    return bool(ap.parse_args(argv).check)


def sync(out: Mapping[Path, str], root: Path, check: bool, generator: str, source: str, make_target: str,
         is_stale: Callable[[Path, str], bool] | None = None) -> int:
    """Write the files of `out` that differ, or with check=True name them on stderr; exit status.

    is_stale(path, text): whether the file on disk differs from text (default: any byte differs)."""
    def differs(p: Path, text: str) -> bool:
        if not p.exists():
            return True
        return is_stale(p, text) if is_stale is not None else p.read_text() != text

    stale = [p for p, text in out.items() if differs(p, text)]
    if check:
        for p in stale:
            print(f"gen.py: {p.relative_to(root)} differs from what {generator} generates from {source}; "
                  f"run `make {make_target}`", file=sys.stderr)
        return 1 if stale else 0
    for p in stale:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(out[p])
        print(f"gen.py: wrote {p.relative_to(root)}")
    return 0
