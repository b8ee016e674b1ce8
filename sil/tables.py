"""The one check every scenario table starts with (scenario.py, spacecraft.py, faults.py), and the
one reader of the TOML files (scenario.py, campaign.py)."""
from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any


def read_toml(path: Path, what: str, error: Callable[[str], Exception]) -> tuple[str, dict[str, Any]]:
    """(text, document) of a TOML file; else `error(message naming the path)`: unreadable or not TOML."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise error(f"{path}: cannot read {what}: {e.strerror or e}") from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise error(f"{path}: not valid TOML: {e}") from None


def checked_table(raw: Any, where: str, allowed: Iterable[str], error: Callable[[str], Exception]) -> Mapping[str, Any]:
    """raw (None: empty) as a table holding only allowed keys; else `error(message naming where)` is raised."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise error(f"{where} must be a table, got {type(raw).__name__}")
    allowed = list(allowed)
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise error(f"{where} unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")
    return raw
