"""The one check every scenario table starts with (scenario.py, spacecraft.py, faults.py)."""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any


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
