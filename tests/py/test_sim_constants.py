"""The constants C and Python both use are one value: the simulator's (sim/constants.py) equal the
flight headers' (each #define *_VALUE read from its one header)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from sim import constants as c

ROOT = Path(__file__).resolve().parents[2]


def header_value(header: str, name: str) -> float:
    text = (ROOT / "fsw" / "include" / header).read_text(encoding="ascii")
    found = re.findall(rf"^#define\s+{name}\s+([-+0-9.eE]+)\s*$", text, re.M)
    assert len(found) == 1, f"{name}: expected one definition in fsw/include/{header}, found {len(found)}"
    return float(found[0])


@pytest.mark.parametrize("header,name,py", [
    ("fsw_constants.h", "FSW_MU_EARTH_M3_S2_VALUE", c.MU_EARTH_M3_S2),
    ("fsw_field.h", "FSW_FIELD_EARTH_RATE_RAD_S_VALUE", c.OMEGA_EARTH_RAD_S),
    ("fsw_igrf_table.h", "FSW_IGRF_R_REF_M_VALUE", c.IGRF_R_REF_M),
])
def test_c_and_python_constants_are_equal(header: str, name: str, py: float) -> None:
    assert header_value(header, name) == py


def test_each_constant_has_one_c_definition() -> None:
    """No second #define of the same macro anywhere in the flight headers."""
    defs: dict[str, list[str]] = {}
    for h in sorted((ROOT / "fsw" / "include").glob("*.h")):
        for name in re.findall(r"^#define\s+(FSW_[A-Z0-9_]+)\b", h.read_text(encoding="ascii"), re.M):
            defs.setdefault(name, []).append(h.name)
    # within one header a macro may be defined once per build mode (#if / #else: FSW_C in fsw_types.h)
    twice = {k: v for k, v in defs.items() if len(set(v)) > 1}
    assert twice == {}, f"defined in more than one header: {twice}"
