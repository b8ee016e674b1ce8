#!/usr/bin/env python3
"""Checks that every function of the public flight headers (fsw/include/*.h) has a Doxygen comment.

    python scripts/docs/api_check.py [HEADER ...]      (default: fsw/include/*.h)

A function is a prototype or a `static inline` definition at file scope. Its comment is the
`/** ... */` block right before it (only blank space between) and must have
- a brief: text before the first `@` tag other than `@brief`;
- one `@param[in]`, `@param[out]` or `@param[in,out]` per parameter, with the parameter's name, in
  the order of the declaration, and no other `@param`;
- `@return` (or `@returns`) exactly when the function returns something (not `void`).

A function written twice in one header (the two branches of an `#ifdef`) is documented once, at its
first appearance, and both must take the same parameters.

Exit 1 naming each problem (header:line: function: what), 0 when every function is documented.
"""
from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEADERS = ROOT / "fsw" / "include"

_PARAM = re.compile(r"@param\s*(\[[^\]]*\])?\s+([A-Za-z_]\w*)")
_DIRECTIONS = {"[in]", "[out]", "[in,out]"}
_FUNC = re.compile(r"(?P<ret>[A-Za-z_][\w\s\*]*?)\s*\b(?P<name>[A-Za-z_]\w*)\s*\((?P<params>[^()]*)\)\s*$", re.S)


@dataclass
class Function:
    name: str
    returns: bool
    params: list[str]
    line: int
    start: int          # offset of the declaration's first character in the header


def _blank(text: str, pattern: str, flags: int = 0) -> str:
    """Replaces each match by spaces (newlines kept), so offsets and line numbers stay."""
    return re.sub(pattern, lambda m: re.sub(r"[^\n]", " ", m.group(0)), text, flags=flags)


def _code(text: str) -> str:
    """The header with comments, string literals and preprocessor lines blanked."""
    code = _blank(text, r"/\*.*?\*/|//[^\n]*", re.S)
    code = _blank(code, r'"(?:\\.|[^"\\\n])*"')
    return _blank(code, r"^[ \t]*#(?:[^\n]*\\\n)*[^\n]*", re.M)


def _param_names(params: str, where: str, problems: list[str]) -> list[str]:
    params = " ".join(params.split())
    if params in ("", "void"):
        return []
    names = []
    for p in params.split(","):
        m = re.search(r"([A-Za-z_]\w*)\s*(\[[^\]]*\]\s*)*$", p.strip())
        words = re.findall(r"[A-Za-z_]\w*", p)
        if m is None or len(words) < 2 or m.group(1) in ("const", "volatile"):
            problems.append(f"{where}: parameter '{p.strip()}' has no name")
            continue
        names.append(m.group(1))
    return names


def functions(text: str, where: str, problems: list[str]) -> list[Function]:
    """File-scope prototypes and inline definitions of a header, in order."""
    code = _code(text)
    out: list[Function] = []
    start, depth, i = 0, 0, 0
    while i < len(code):
        c = code[i]
        if c == "{" and depth == 0:
            chunk = code[start:i]
            m = _FUNC.search(chunk)
            if m is not None and not chunk.lstrip().startswith("typedef"):
                out.append(_function(code, start, m, where, problems))
                depth, i = 1, i + 1
                while i < len(code) and depth:            # skip the body
                    depth += {"{": 1, "}": -1}.get(code[i], 0)
                    i += 1
                start = i
                continue
            depth = 1
        elif c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
        elif c == ";" and depth == 0:
            chunk = code[start:i]
            m = _FUNC.search(chunk)
            if m is not None and not re.match(r"\s*(typedef|extern\s+const)\b", chunk) \
                    and "=" not in chunk and "(*" not in chunk.replace(" ", ""):
                out.append(_function(code, start, m, where, problems))
            start = i + 1
        i += 1
    return out


def _function(code: str, start: int, m: re.Match[str], where: str, problems: list[str]) -> Function:
    first = start + len(code[start:]) - len(code[start:].lstrip())
    line = code.count("\n", 0, first) + 1
    ret = re.sub(r"\b(static|inline|extern)\b", "", m.group("ret")).strip()
    name = m.group("name")
    return Function(name, ret != "void", _param_names(m.group("params"), f"{where}:{line}: {name}", problems),
                    line, first)


def _doc_before(text: str, start: int) -> str | None:
    """The /** */ comment that ends right before offset start (only blank space between), or None."""
    head = text[:start].rstrip()
    if not head.endswith("*/"):
        return None
    open_at = head.rfind("/*")
    if open_at < 0 or not head.startswith("/**", open_at):
        return None
    return head[open_at + 3:-2]


def check_doc(f: Function, doc: str | None, where: str) -> list[str]:
    at = f"{where}:{f.line}: {f.name}"
    if doc is None:
        return [f"{at}: no /** */ doc comment right before it"]
    problems = []
    body = re.sub(r"^[ \t]*\*", "", doc, flags=re.M)
    if not re.sub(r"@brief\b", "", body).split("@", 1)[0].strip():
        problems.append(f"{at}: the doc comment has no brief (text before its first @ tag but @brief)")
    tags = _PARAM.findall(body)
    named = [n for _, n in tags]
    if named != f.params:
        missing = [p for p in f.params if p not in named]
        extra = [n for n in named if n not in f.params]
        what = []
        if missing:
            what.append("no @param for " + ", ".join(missing))
        if extra:
            what.append("@param for " + ", ".join(extra) + ", which it does not have")
        if not what:
            what.append(f"@param order {named}, the declaration's is {f.params}")
        problems.append(f"{at}: " + "; ".join(what))
    for d, n in tags:
        if d.replace(" ", "") not in _DIRECTIONS:
            problems.append(f"{at}: @param {n} says no direction ([in], [out] or [in,out])")
    if re.search(r"@param(?!\s*\[)(?!\s+[A-Za-z_])", body):
        problems.append(f"{at}: an @param without a name")
    has_return = re.search(r"@returns?\b", body) is not None
    if f.returns and not has_return:
        problems.append(f"{at}: returns a value but the doc comment has no @return")
    if not f.returns and has_return:
        problems.append(f"{at}: returns void but the doc comment has an @return")
    return problems


def check_header(path: Path) -> list[str]:
    text = path.read_text(encoding="utf-8")
    try:
        where = str(path.resolve().relative_to(ROOT))
    except ValueError:
        where = str(path)
    problems: list[str] = []
    seen: dict[str, Function] = {}
    for f in functions(text, where, problems):
        if f.name in seen:
            if seen[f.name].params != f.params or seen[f.name].returns != f.returns:
                problems.append(f"{where}:{f.line}: {f.name}: differs from its first declaration "
                                f"(line {seen[f.name].line})")
            continue
        seen[f.name] = f
        problems += check_doc(f, _doc_before(text, f.start), where)
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("headers", nargs="*", type=Path, help="headers to check (default: fsw/include/*.h)")
    a = ap.parse_args(argv)
    headers = a.headers or sorted(HEADERS.glob("*.h"))
    problems: list[str] = []
    n = 0
    for h in headers:
        problems += check_header(h)
        n += len({f.name for f in functions(h.read_text(encoding="utf-8"), str(h), [])})
    for p in problems:
        print(f"api check: {p}", file=sys.stderr)
    if not problems:
        print(f"api check: {n} functions in {len(headers)} headers, each with a brief, its @params and @return")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
