#!/usr/bin/env python3
"""Pick kernel modules and their dependencies out of an extracted kernel package.

Usage: kmods.py MODDIR OUTDIR NAME...

MODDIR is lib/modules/<version> of a `dpkg-deb -x`'d linux-image package. The
package ships no modules.dep (its postinst runs depmod), so the dependencies are
read from where depmod reads them: the `depends=` entry of each module's
.modinfo ELF section. Modules listed in modules.builtin are skipped (they are
already in vmlinuz). Compressed modules (.ko.xz, .ko.gz, .ko.zst) are
decompressed here so that the guest's busybox insmod needs no decompressor.

Writes OUTDIR/<name>.ko for every module needed and OUTDIR/order, one file name
per line, dependencies before the modules that need them (the insmod order).
Exits 1 with a message naming the module when one cannot be found or read.
Uses only the standard library (it runs with the system python3).
"""
from __future__ import annotations

import gzip
import lzma
import shutil
import struct
import subprocess
import sys
from pathlib import Path

SUFFIXES = (".ko", ".ko.xz", ".ko.gz", ".ko.zst")


def norm(name: str) -> str:
    """Kernel module names treat '-' and '_' as the same character."""
    return name.replace("-", "_")


def mod_name(path: Path) -> str:
    for suffix in SUFFIXES:
        if path.name.endswith(suffix):
            return norm(path.name[: -len(suffix)])
    raise ValueError(f"not a kernel module file name: {path}")


def read_module(path: Path) -> bytes:
    """The uncompressed ELF bytes of one module file."""
    raw = path.read_bytes()
    if path.name.endswith(".xz"):
        return lzma.decompress(raw)
    if path.name.endswith(".gz"):
        return gzip.decompress(raw)
    if path.name.endswith(".zst"):
        if shutil.which("zstd") is None:
            raise RuntimeError(f"{path}: zstd-compressed module and no zstd on PATH (apt-get install zstd)")
        return subprocess.run(["zstd", "-dc", str(path)], check=True, capture_output=True).stdout
    return raw


def modinfo_depends(elf: bytes, where: Path) -> list[str]:
    """Names in the `depends=` entry of the .modinfo section of a 64-bit little-endian ELF."""
    if elf[:4] != b"\x7fELF" or elf[4] != 2 or elf[5] != 1:
        raise RuntimeError(f"{where}: not a 64-bit little-endian ELF module")
    shoff = struct.unpack_from("<Q", elf, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", elf, 0x3A)

    def section(i: int) -> tuple[int, int, int]:
        name, _typ, _flags, _addr, off, size = struct.unpack_from("<IIQQQQ", elf, shoff + i * shentsize)
        return name, off, size

    _, str_off, _ = section(shstrndx)
    for i in range(shnum):
        name_off, off, size = section(i)
        end = elf.index(b"\0", str_off + name_off)
        if elf[str_off + name_off : end] != b".modinfo":
            continue
        for entry in elf[off : off + size].split(b"\0"):
            if entry.startswith(b"depends="):
                value = entry[len(b"depends=") :].decode()
                return [norm(d) for d in value.split(",") if d]
        return []
    raise RuntimeError(f"{where}: no .modinfo section")


def main(argv: list[str]) -> int:
    if len(argv) < 4:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    moddir, outdir, wanted = Path(argv[1]), Path(argv[2]), [norm(n) for n in argv[3:]]
    builtin_file = moddir / "modules.builtin"
    builtin = set()
    if builtin_file.is_file():
        builtin = {mod_name(Path(line.strip())) for line in builtin_file.read_text().splitlines() if line.strip()}
    index: dict[str, Path] = {}
    for path in (moddir / "kernel").rglob("*.ko*"):
        if path.name.endswith(SUFFIXES):
            index.setdefault(mod_name(path), path)

    order: list[str] = []
    elves: dict[str, bytes] = {}
    # Iterative depth-first post-order: a module is appended after all it depends on.
    state: dict[str, str] = {}  # name -> "open" | "done"
    for root in wanted:
        stack: list[tuple[str, list[str] | None]] = [(root, None)]
        while stack:
            name, deps = stack.pop()
            if deps is None:
                if state.get(name) == "done":
                    continue
                if state.get(name) == "open":
                    print(f"kmods: dependency cycle through {name}", file=sys.stderr)
                    return 1
                if name in builtin:
                    state[name] = "done"
                    continue
                if name not in index:
                    print(f"kmods: module {name} is neither in {moddir}/kernel nor in modules.builtin", file=sys.stderr)
                    return 1
                try:
                    elves[name] = read_module(index[name])
                    deps = modinfo_depends(elves[name], index[name])
                except (OSError, RuntimeError, lzma.LZMAError, subprocess.CalledProcessError) as exc:
                    print(f"kmods: cannot read module {name}: {exc}", file=sys.stderr)
                    return 1
                state[name] = "open"
            pending = [d for d in deps if state.get(d) != "done"]
            if pending:
                stack.append((name, pending[1:]))
                stack.append((pending[0], None))
            else:
                state[name] = "done"
                order.append(name)

    outdir.mkdir(parents=True, exist_ok=True)
    for name in order:
        (outdir / f"{name}.ko").write_bytes(elves[name])
    (outdir / "order").write_text("".join(f"{name}.ko\n" for name in order))
    skipped = sorted(n for n in wanted if n in builtin)
    print(f"kmods: {len(order)} modules: {' '.join(order)}" + (f"; built in: {' '.join(skipped)}" if skipped else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
