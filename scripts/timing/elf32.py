"""Minimal little-endian ELF32 reader: loadable segments and the symbol table.

Enough for loading a bare-metal Cortex-M image into an emulator and naming
addresses; no dependency beyond the standard library.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Segment:
    paddr: int  # load (physical) address: flash for .data's initial image
    data: bytes
    memsz: int


@dataclass(frozen=True)
class Symbol:
    name: str
    value: int  # for Thumb functions bit 0 is set
    size: int
    kind: str  # "func", "object" or "other"


class ElfError(ValueError):
    pass


class Elf32:
    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        raw = self.path.read_bytes()
        if raw[:4] != b"\x7fELF" or raw[4] != 1 or raw[5] != 1:
            raise ElfError(f"{path}: not a little-endian ELF32 file")
        (self.e_type, self.e_machine, _, self.entry, phoff, shoff, _, _, phentsize, phnum,
         shentsize, shnum, shstrndx) = struct.unpack_from("<HHIIIIIHHHHHH", raw, 16)
        if self.e_machine != 40:
            raise ElfError(f"{path}: not an ARM ELF (e_machine {self.e_machine})")
        self.segments: list[Segment] = []
        for i in range(phnum):
            p_type, p_off, _vaddr, p_paddr, p_filesz, p_memsz, _flags, _align = struct.unpack_from(
                "<IIIIIIII", raw, phoff + i * phentsize)
            if p_type == 1 and p_filesz > 0:  # PT_LOAD
                self.segments.append(Segment(p_paddr, raw[p_off:p_off + p_filesz], p_memsz))
        sections = [struct.unpack_from("<IIIIIIIIII", raw, shoff + i * shentsize) for i in range(shnum)]
        self.symbols: dict[str, Symbol] = {}
        for sh in sections:
            if sh[1] != 2:  # SHT_SYMTAB
                continue
            strtab = sections[sh[6]]
            str_off = strtab[4]
            for j in range(sh[5] // 16):
                st_name, st_value, st_size, st_info, _other, _shndx = struct.unpack_from(
                    "<IIIBBH", raw, sh[4] + j * 16)
                end = raw.index(b"\0", str_off + st_name)
                name = raw[str_off + st_name:end].decode()
                typ = st_info & 0xF
                kind = {2: "func", 1: "object"}.get(typ, "other")
                if name and kind != "other" and name not in self.symbols:
                    self.symbols[name] = Symbol(name, st_value, st_size, kind)

    def addr(self, name: str) -> int:
        """Address of a symbol with the Thumb bit cleared."""
        try:
            return self.symbols[name].value & ~1
        except KeyError:
            raise ElfError(f"{self.path}: no symbol {name!r}") from None

    def func_at(self, addr: int) -> str | None:
        for s in self.symbols.values():
            if s.kind == "func" and (s.value & ~1) <= addr < (s.value & ~1) + max(s.size, 1):
                return s.name
        return None
