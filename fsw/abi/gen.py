#!/usr/bin/env python3
"""Generates sil/_fsw_abi.py, the Python side of the flight code's C interface, from the headers and the DBC.

    python fsw/abi/gen.py --write   # rewrite sil/_fsw_abi.py
    python fsw/abi/gen.py --check   # exit 1 (and name the file) if it differs from what it would write

What the harness needs of the C side, each from the one place it is defined:
- enums and status codes: fsw_status_t, fsw_mode_t, fsw_ekf_status_t, fsw_att_source_t,
  fsw_field_model_t, fsw_can_msg_t, fsw_codec_id_class_t (as IntEnum classes and as the C names);
- the fault bits FSW_FAULT_* (IntFlag, and FAULT_BITS: the names by bit);
- every integer #define of fsw_types.h, fsw_codec.h, fsw_node.h and fsw/port/fsw_inproc.h (identifier
  layout, frame flags, the in-library bus's capacities, ...), and the node program's stdout lines
  (fsw/app/fsw_node_protocol.h);
- the structs that cross the library boundary as ctypes classes (fsw_can_frame_t with its struct module
  format, fsw_codec_value_t for either fsw_real_t, the bus's tables and cycle block);
- the ctypes signatures of the shared objects' entry points (the generic codec of fsw_codec.h, every
  function of fsw_inproc.h; fsw_inproc.h's pointers are passed as addresses, c_void_p);
- the DBC's signals by name: a class per message with each signal's position in the values the codecs
  read and write (sil.can_defs decodes to that order).

The headers are parsed for the subset they use (object-like integer macros, typedef'd enums and
structs of scalar and array fields, one-line-or-more prototypes); anything in a listed item the parser
cannot read stops the generator with the name of the item.
"""
from __future__ import annotations

import ctypes
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import cantools

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "fsw"))
from gen_sync import check_mode, sync  # noqa: E402  (fsw/gen_sync.py: run as a script, not a package)

INC = ROOT / "fsw" / "include"
HEADERS = {name: INC / name for name in ("fsw_types.h", "fsw_modes.h", "fsw_ekf.h", "fsw_cycle.h", "fsw_codec.h",
                                         "fsw_node.h")}
HEADERS["fsw_inproc.h"] = ROOT / "fsw" / "port" / "fsw_inproc.h"
HEADERS["fsw_node_protocol.h"] = ROOT / "fsw" / "app" / "fsw_node_protocol.h"
DBC_PATH = ROOT / "fsw" / "can" / "magdrag.dbc"
OUT = ROOT / "sil" / "_fsw_abi.py"

# typedef'd enums -> the Python class name (their members keep their C names as module constants too)
ENUMS = {"fsw_status_t": "FswStatus", "fsw_mode_t": "FswMode", "fsw_ekf_status_t": "FswEkfStatus",
         "fsw_att_source_t": "FswAttSource", "fsw_field_model_t": "FswFieldModel", "fsw_can_msg_t": "FswCanMsg",
         "fsw_codec_id_class_t": "FswCodecIdClass"}
DEFINE_HEADERS = ("fsw_types.h", "fsw_codec.h", "fsw_node.h", "fsw_inproc.h")
STRING_HEADERS = ("fsw_node_protocol.h",)            # string macros: the node program's stdout lines
STRUCTS = ("fsw_can_frame_t", "fsw_codec_value_t", "fsw_inproc_signal_t", "fsw_inproc_message_t",
           "fsw_inproc_cycle_t")
CODEC_FUNCTIONS = ("fsw_codec_real_bytes", "fsw_codec_id", "fsw_codec_classify", "fsw_codec_signal_count",
                   "fsw_codec_from_harness", "fsw_codec_pack", "fsw_codec_unpack")
SCALARS = {"uint8_t": "c_uint8", "uint16_t": "c_uint16", "uint32_t": "c_uint32", "uint64_t": "c_uint64",
           "int8_t": "c_int8", "int16_t": "c_int16", "int32_t": "c_int32", "int64_t": "c_int64", "int": "c_int",
           "double": "c_double", "float": "c_float", "bool": "c_bool", "char": "c_char", "void": "None"}


class AbiError(ValueError):
    """A listed item the parser cannot read."""


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def _c_int(expr: str, names: dict[str, int], where: str) -> int:
    """The value of a C integer constant expression of literals, known names, + - * << | ( )."""
    e = re.sub(r"UINT64_C\(([^)]*)\)", r"(\1)", expr)
    e = re.sub(r"\b(0[xX][0-9a-fA-F]+|\d+)[uUlL]*\b", r"\1", e)
    if not e.strip() or re.search(r"[^\w\s()+\-*<|]", e):
        raise AbiError(f"{where}: cannot evaluate {expr!r}")
    unknown = [t for t in re.findall(r"\b[A-Za-z_]\w*\b", e) if t not in names]
    if unknown:
        raise AbiError(f"{where}: {expr!r} names {unknown}")
    try:
        return int(eval(e, {"__builtins__": {}}, dict(names)))  # noqa: S307  (literals, known names, operators)
    except SyntaxError:
        raise AbiError(f"{where}: cannot evaluate {expr!r}") from None


@dataclass
class Header:
    name: str
    text: str                      # comments stripped


def _load() -> dict[str, Header]:
    return {n: Header(n, _strip_comments(p.read_text())) for n, p in HEADERS.items()}


def _defines(hs: dict[str, Header], names: dict[str, int]) -> list[tuple[str, int, str]]:
    out = []
    ambiguous: set[str] = set()
    for hn in DEFINE_HEADERS:
        for m in re.finditer(r"^[ \t]*#define[ \t]+(FSW_\w+)[ \t]+(.+?)[ \t]*$", hs[hn].text, flags=re.M):
            name, val = m.group(1), m.group(2)
            if "(" in name or name.endswith("_H"):
                continue
            try:
                v = _c_int(val, names, f"{hn} {name}")
            except AbiError:
                continue                       # not an integer constant (a float or a cast)
            if name in names and names[name] != v:
                ambiguous.add(name)            # one value per build mode (#if FSW_REAL_DOUBLE): not the ABI's
            names[name] = v
            out.append((name, v, hn))
    return [d for d in out if d[0] not in ambiguous]


def _enums(hs: dict[str, Header], names: dict[str, int]) -> tuple[dict[str, list[tuple[str, int]]], list[tuple[str, int]]]:
    typed: dict[str, list[tuple[str, int]]] = {}
    faults: list[tuple[str, int]] = []
    for hn, h in hs.items():
        for m in re.finditer(r"(typedef\s+)?enum\s*\{([^}]*)\}\s*(\w*)\s*;", h.text):
            tname = m.group(3)
            members = []
            nxt = 0
            for item in (x.strip() for x in m.group(2).split(",")):
                if not item:
                    continue
                k, _, v = item.partition("=")
                k = k.strip()
                val = _c_int(v.strip(), names, f"{hn} {k}") if v.strip() else nxt
                names[k] = val
                members.append((k, val))
                nxt = val + 1
            if tname in ENUMS:
                typed[tname] = members
            elif not tname and all(k.startswith("FSW_FAULT_") for k, _ in members):
                faults = members
    missing = [t for t in ENUMS if t not in typed]
    if missing or not faults:
        raise AbiError(f"enums not found: {missing or 'FSW_FAULT_*'}")
    return typed, faults


@dataclass
class Field:
    ctype: str          # a SCALARS key, fsw_real_t or a struct of STRUCTS
    name: str
    dims: list[int]


def _structs(hs: dict[str, Header], names: dict[str, int]) -> dict[str, list[Field]]:
    out: dict[str, list[Field]] = {}
    text = "\n".join(h.text for h in hs.values())
    for sname in STRUCTS:
        m = re.search(r"typedef\s+struct\s*\{([^}]*)\}\s*" + sname + r"\s*;", text)
        if m is None:
            raise AbiError(f"struct {sname} not found")
        fields = []
        for decl in (d.strip() for d in m.group(1).split(";")):
            if not decl:
                continue
            fm = re.fullmatch(r"(\w+)\s+(\w+)((?:\s*\[[^\]]+\])*)", decl)
            if fm is None or (fm.group(1) not in SCALARS and fm.group(1) != "fsw_real_t"
                              and fm.group(1) not in out):
                raise AbiError(f"struct {sname}: cannot read field {decl!r}")
            dims = [_c_int(d, names, f"{sname}.{fm.group(2)}") for d in re.findall(r"\[([^\]]+)\]", fm.group(3))]
            fields.append(Field(fm.group(1), fm.group(2), dims))
        out[sname] = fields
    return out


@dataclass
class Proto:
    name: str
    restype: str
    args: list[tuple[str, str]]       # (ctypes expression, C parameter name)
    header: str


def _ctype_of(decl: str, raw_pointers: bool, where: str, real: str = "real") -> str:
    """ctypes expression for a C parameter/return type (decl without the name)."""
    d = re.sub(r"\bconst\b", "", decl).strip()
    stars = d.count("*")
    base = d.replace("*", "").strip()
    if base in ENUMS or base == "fsw_status_t":
        base_ct = "ctypes.c_int"
    elif base == "fsw_real_t":
        base_ct = real
    elif base in SCALARS:
        base_ct = "None" if base == "void" else f"ctypes.{SCALARS[base]}"
    elif base in STRUCTS:
        base_ct = base if base != "fsw_codec_value_t" else "value_t"
    else:
        raise AbiError(f"{where}: type {decl!r}")
    if stars == 0:
        return base_ct
    if base == "char" and stars == 1:
        return "ctypes.c_char_p"
    if raw_pointers or base == "void":
        return "ctypes.c_void_p"
    if stars == 1:
        return f"ctypes.POINTER({base_ct})"
    raise AbiError(f"{where}: type {decl!r}")


def _protos(hs: dict[str, Header]) -> list[Proto]:
    out = []
    for hn, wanted in (("fsw_codec.h", CODEC_FUNCTIONS), ("fsw_inproc.h", None)):
        text = " ".join(hs[hn].text.split())
        for m in re.finditer(r"([A-Za-z_][\w\s\*]*?)\b(fsw_\w+)\s*\(([^;{()]*)\)\s*;", text):
            ret, name, params = m.group(1).strip(), m.group(2), m.group(3).strip()
            if ret.startswith("typedef") or (wanted is not None and name not in wanted):
                continue
            raw = hn == "fsw_inproc.h"
            restype = _ctype_of(ret, False, f"{name} return")
            if restype.startswith("ctypes.POINTER"):
                restype = "ctypes.c_void_p"
            args = []
            if params != "void":
                for p in params.split(","):
                    pm = re.fullmatch(r"(.*?[\s\*])(\w+)", p.strip())
                    if pm is None:
                        raise AbiError(f"{name}: cannot read parameter {p!r}")
                    args.append((_ctype_of(pm.group(1), raw, f"{name}({p.strip()})"), pm.group(2)))
            out.append(Proto(name, restype, args, hn))
    got = {p.name for p in out}
    missing = [f for f in CODEC_FUNCTIONS if f not in got]
    if missing:
        raise AbiError(f"fsw_codec.h: no prototype of {missing}")
    return out


def _field_ct(f: Field, real: str) -> str:
    ct = real if f.ctype == "fsw_real_t" else (f.ctype if f.ctype in STRUCTS else f"ctypes.{SCALARS[f.ctype]}")
    for d in reversed(f.dims):
        ct = f"{ct} * {d}"
    return ct


def _struct_format(fields: list[Field], cls: type[ctypes.Structure]) -> str:
    """A struct module format of the same layout (scalar and byte-array fields), padding included."""
    codes = {"uint8_t": "B", "uint16_t": "H", "uint32_t": "I", "uint64_t": "Q", "int32_t": "i", "int64_t": "q",
             "double": "d", "float": "f"}
    fmt, pos = "<", 0
    for f in fields:
        off = getattr(cls, f.name).offset
        if off > pos:
            fmt += f"{off - pos}x"
        if f.dims and f.ctype == "uint8_t" and len(f.dims) == 1:
            fmt += f"{f.dims[0]}s"
        elif not f.dims:
            fmt += codes[f.ctype]
        else:
            raise AbiError(f"no struct format for field {f.name}")
        pos = off + getattr(cls, f.name).size
    if ctypes.sizeof(cls) > pos:
        fmt += f"{ctypes.sizeof(cls) - pos}x"
    return fmt


def _py_id(name: str) -> str:
    return name if name.isidentifier() else f"_{name}"


def generate() -> str:
    hs = _load()
    names: dict[str, int] = {}
    defines = _defines(hs, names)
    enums, faults = _enums(hs, names)
    structs = _structs(hs, names)
    protos = _protos(hs)
    db = cantools.database.load_file(str(DBC_PATH))

    L: list[str] = []
    w = L.append
    rel = sorted(str(p.relative_to(ROOT)) for p in HEADERS.values())
    w('"""GENERATED by fsw/abi/gen.py: do not edit. Regenerate with `make abi-gen`; `make test` fails when this')
    w('file and its sources disagree.')
    w("")
    w("The flight code's C interface as the Python harness uses it (docs/interfaces.md), from")
    for p in rel:
        w(f"    {p}")
    w(f"    {DBC_PATH.relative_to(ROOT)} (the signals by name)")
    w('"""')
    w("from __future__ import annotations")
    w("")
    w("import ctypes")
    w("import enum")
    w("import functools")
    w("import struct")
    w("from typing import Any")
    w("")
    w("# ---------------------------------------------------------------- enums and status codes")
    for tname, members in enums.items():
        cls = ENUMS[tname]
        w("")
        w("")
        w(f"class {cls}(enum.IntEnum):")
        w(f'    """{tname}."""')
        prefix = _common_prefix([k for k, _ in members])
        for k, v in members:
            w(f"    {_py_id(k[len(prefix):])} = {v}")
    w("")
    w("")
    for tname, members in enums.items():
        for k, v in members:
            w(f"{k} = {v}")
    w("")
    w("")
    w("class FswFault(enum.IntFlag):")
    w('    """FSW_FAULT_* (fsw_types.h): the bits of TLM_STATUS.faults."""')
    for k, v in faults:
        w(f"    {k[len('FSW_FAULT_'):]} = {v:#x}")
    w("")
    w("")
    for k, v in faults:
        w(f"{k} = {v:#x}")
    bits = sorted((v.bit_length() - 1, k[len("FSW_FAULT_"):]) for k, v in faults)
    if [b for b, _ in bits] != list(range(len(bits))) or any(v & (v - 1) for _, v in faults):
        raise AbiError("FSW_FAULT_*: not one bit each from bit 0 up")
    w("FAULT_BITS = (" + ", ".join(f'"{n}"' for _, n in bits) + ")   # names by bit")
    w("")
    w("# ---------------------------------------------------------------- integer macros")
    last = None
    for k, v, hn in defines:
        if hn != last:
            w(f"# {hn}")
            last = hn
        w(f"{k} = 0x{v:08X}" if v > 255 and ("_ID_" in k or "MASK" in k) else f"{k} = {v}")
    w("")
    w("# ---------------------------------------------------------------- string macros")
    for hn in STRING_HEADERS:
        w(f"# {hn}")
        found = re.findall(r'^[ \t]*#define[ \t]+(FSW_\w+)[ \t]+("[^"\\]*")[ \t]*$', hs[hn].text, flags=re.M)
        if not found:
            raise AbiError(f"{hn}: no string macro")
        for k, v in found:
            w(f"{k} = {v}")
    w("")
    w("# ---------------------------------------------------------------- structs")
    # build the classes here too, to write the struct module format of fsw_can_frame_t
    built: dict[str, type[ctypes.Structure]] = {}
    for sname, fields in structs.items():
        if sname == "fsw_codec_value_t":
            continue
        ns: dict[str, Any] = {"ctypes": ctypes, **built}
        built[sname] = type(sname, (ctypes.Structure,), {"_fields_": [(f.name, eval(_field_ct(f, "ctypes.c_double"), ns))  # noqa: S307
                                                                      for f in fields]})
        w("")
        w("")
        w(f"class {sname}(ctypes.Structure):")
        w(f'    """{sname} ({_header_of(hs, sname)})."""')
        w("    _fields_ = [")
        for f in fields:
            w(f'        ("{f.name}", {_field_ct(f, "ctypes.c_double")}),')
        w("    ]")
    w("")
    w("")
    fmt = _struct_format(structs["fsw_can_frame_t"], built["fsw_can_frame_t"])
    w(f'FSW_CAN_FRAME_STRUCT = struct.Struct("{fmt}")   # fsw_can_frame_t for pack_into / iter_unpack')
    w(f"FSW_CAN_FRAME_SIZE = {ctypes.sizeof(built['fsw_can_frame_t'])}")
    w("")
    w("")
    w("@functools.lru_cache(maxsize=None)")
    w("def fsw_codec_value_t(real: Any) -> type[ctypes.Structure]:")
    w('    """fsw_codec_value_t (fsw_codec.h) for fsw_real_t = real (ctypes.c_float or ctypes.c_double); one class')
    w('    per real type, so the signatures and the caller\'s arrays agree."""')
    w("")
    w("    class Value(ctypes.Structure):")
    w("        _fields_ = [")
    for f in structs["fsw_codec_value_t"]:
        w(f'            ("{f.name}", {_field_ct(f, "real")}),')
    w("        ]")
    w("    return Value")
    w("")
    w("")
    w("# ---------------------------------------------------------------- entry points")
    w("def signatures(real: Any) -> dict[str, tuple[Any, list[Any]]]:")
    w('    """name -> (restype, argtypes) of every entry point, for fsw_real_t = real."""')
    w("    value_t = fsw_codec_value_t(real)")
    w("    return {")
    for p in protos:
        args = ", ".join(a for a, _ in p.args)
        w(f'        "{p.name}": ({p.restype}, [{args}]),   # {p.header}({", ".join(n for _, n in p.args)})')
    w("    }")
    w("")
    w("")
    w("def bind(lib: Any, real: Any) -> list[str]:")
    w('    """Sets restype and argtypes of the entry points the library has; returns their names."""')
    w("    got = []")
    w("    for name, (res, args) in signatures(real).items():")
    w("        if hasattr(lib, name):")
    w("            f = getattr(lib, name)")
    w("            f.restype, f.argtypes = res, args")
    w("            got.append(name)")
    w("    return got")
    w("")
    w("")
    w("# ---------------------------------------------------------------- the DBC's signals by name")
    w("# The position of each signal in the values of its message (DBC order, as sil.can_defs decodes).")
    for m in db.messages:
        w("")
        w("")
        w(f"class {m.name}:")
        w(f'    """{m.name} ({", ".join(m.senders)} -> {", ".join(sorted({r for s in m.signals for r in s.receivers}))}).'
          f' Signals: {", ".join(s.name for s in m.signals)}."""')
        w(f'    NAME = "{m.name}"')
        for i, s in enumerate(m.signals):
            w(f"    {s.name} = {i}")
    w("")
    w("")
    w("SIGNALS = {")
    for m in db.messages:
        w(f'    "{m.name}": (' + ", ".join(f'"{s.name}"' for s in m.signals) + ("," if len(m.signals) == 1 else "") + "),")
    w("}")
    return "\n".join(L) + "\n"


def _common_prefix(keys: list[str]) -> str:
    p = keys[0]
    for k in keys[1:]:
        while not k.startswith(p):
            p = p[:-1]
    return p[:p.rfind("_") + 1] if "_" in p else ""


def _header_of(hs: dict[str, Header], sname: str) -> str:
    for hn, h in hs.items():
        if re.search(r"\}\s*" + sname + r"\s*;", h.text):
            return hn
    return "?"


def main(argv: list[str] | None = None) -> int:
    check = check_mode(argv, __doc__)
    try:
        out = {OUT: generate()}
    except AbiError as e:
        print(f"gen.py: {e}", file=sys.stderr)
        return 2
    srcs = ", ".join(str(p.relative_to(ROOT)) for p in HEADERS.values()) + f", {DBC_PATH.relative_to(ROOT)}"
    return sync(out, ROOT, check, "fsw/abi/gen.py", srcs, "abi-gen")


if __name__ == "__main__":
    sys.exit(main())
