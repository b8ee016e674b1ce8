#!/usr/bin/env python3
"""Unpack the ELF kernel from a bzImage so that qemu can boot it directly (PVH).

Usage: vmlinux.py BZIMAGE OUT

Under TCG the kernel's own decompressor is the slowest part of boot: about
2.8 s of a 5.3 s boot for Debian's xz-compressed 6.1 bzImage (measured here,
see docs/vm-vcan.md). qemu boots an uncompressed ELF kernel through its PVH
entry point instead, skipping both firmware-driven setup and decompression.
That works only when the ELF has the Xen PHYS32_ENTRY note (CONFIG_PVH=y).

Exits 0 and writes OUT when the payload is xz, gzip or (with a zstd binary)
zstd and the ELF has the PVH note; exits 1 with the reason otherwise, in which
case the caller boots the bzImage as it is.
"""
from __future__ import annotations

import lzma
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

XEN_ELFNOTE_PHYS32_ENTRY = 18


def payload(bz: bytes) -> bytes:
    """The ELF inside a bzImage: the first compressed stream that decodes to an ELF header."""
    candidates = [
        (b"\xfd7zXZ\x00", lambda b: lzma.LZMADecompressor().decompress(b)),
        (b"\x1f\x8b\x08", lambda b: zlib.decompressobj(16 + zlib.MAX_WBITS).decompress(b)),
    ]
    for magic, decode in candidates:
        start = bz.find(magic)
        while start >= 0:
            try:
                out = decode(bz[start:])
                if out[:4] == b"\x7fELF":
                    return out
            except (lzma.LZMAError, zlib.error, EOFError):
                pass
            start = bz.find(magic, start + 1)
    start = bz.find(b"\x28\xb5\x2f\xfd")
    if start >= 0 and shutil.which("zstd"):
        res = subprocess.run(["zstd", "-dc"], input=bz[start:], capture_output=True)
        if res.stdout[:4] == b"\x7fELF":
            return res.stdout
    raise RuntimeError("no xz/gzip/zstd payload that decodes to an ELF kernel")


def has_pvh_note(elf: bytes) -> bool:
    if elf[4] != 2 or elf[5] != 1:
        return False
    phoff = struct.unpack_from("<Q", elf, 0x20)[0]
    phentsize, phnum = struct.unpack_from("<HH", elf, 0x36)
    for i in range(phnum):
        p_type, _flags, p_offset, _va, _pa, p_filesz = struct.unpack_from("<IIQQQQ", elf, phoff + i * phentsize)
        if p_type != 4:  # PT_NOTE
            continue
        pos, end = p_offset, p_offset + p_filesz
        while pos + 12 <= end:
            namesz, descsz, n_type = struct.unpack_from("<III", elf, pos)
            name = elf[pos + 12 : pos + 12 + namesz].rstrip(b"\0")
            if name == b"Xen" and n_type == XEN_ELFNOTE_PHYS32_ENTRY:
                return True
            pos += 12 + ((namesz + 3) & ~3) + ((descsz + 3) & ~3)
    return False


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print("usage: vmlinux.py BZIMAGE OUT", file=sys.stderr)
        return 2
    try:
        elf = payload(Path(argv[1]).read_bytes())
    except (OSError, RuntimeError) as exc:
        print(f"vmlinux: {argv[1]}: {exc}", file=sys.stderr)
        return 1
    if not has_pvh_note(elf):
        print(f"vmlinux: {argv[1]}: kernel has no PVH entry note (CONFIG_PVH)", file=sys.stderr)
        return 1
    Path(argv[2]).write_bytes(elf)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
