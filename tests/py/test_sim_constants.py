"""The constants C and Python both use are one value: the flight headers are the source (each #define
*_VALUE read from its one header), the simulator's (sim/constants.py) and the harness's equal them.

Where the two sides differ on purpose, the difference is listed (and held) here too."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from sil import spacecraft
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
    ("fsw_constants.h", "FSW_R_EARTH_M_VALUE", c.R_EARTH_M),
    ("fsw_constants.h", "FSW_PAPER_ALTITUDE_M_VALUE", c.PAPER_ALTITUDE_M),
    ("fsw_constants.h", "FSW_EARTH_FLATTENING_VALUE", c.WGS84_F),
])
def test_c_and_python_constants_are_equal(header: str, name: str, py: float) -> None:
    assert header_value(header, name) == py


@pytest.mark.parametrize("name,py_T", [
    ("FSW_FIELD_G10_NT_VALUE", c.DIPOLE_G10_T),
    ("FSW_FIELD_G11_NT_VALUE", c.DIPOLE_G11_T),
    ("FSW_FIELD_H11_NT_VALUE", c.DIPOLE_H11_T),
])
def test_onboard_dipole_is_the_simulators(name: str, py_T: float) -> None:
    """The onboard inclined dipole (fsw_field.h, nT) is the plant's (sim/constants.py, T): equal to the
    last bit of the unit change."""
    assert header_value("fsw_field.h", name) == pytest.approx(py_T * 1e9, rel=1e-15, abs=0.0)


def test_igrf_day0_is_the_harness_s() -> None:
    """epoch_day 0 of the onboard IGRF table is the date the harness counts igrf_epoch_day from."""
    ymd = int(header_value("fsw_igrf_table.h", "FSW_IGRF_DAY0_YYYYMMDD_VALUE"))
    assert spacecraft.ONBOARD_IGRF_DAY0 == f"{ymd // 10000:04d}-{ymd // 100 % 100:02d}-{ymd % 100:02d}T00:00:00"


def test_guidance_nominal_radius_is_the_paper_orbit() -> None:
    """The guidance's radius before the first GNSS fix is the paper's orbit over the one Earth radius."""
    text = (ROOT / "fsw" / "src" / "fsw_guidance.c").read_text(encoding="ascii")
    assert re.search(r"#define R_NOMINAL_M\b.*FSW_R_EARTH_M_VALUE \+ FSW_PAPER_ALTITUDE_M_VALUE", text)
    assert not re.search(r"\b6\.?7\d*e6\b|\b67\d\d\d\d\d\b", text)


def test_no_second_mu_in_c() -> None:
    """mu of the Earth is written once in C: every other use names FSW_MU_EARTH_M3_S2."""
    hits = []
    for d in ("fsw", "tests/c"):
        for f in sorted((ROOT / d).rglob("*.[ch]")):
            if f.name == "fsw_constants.h":
                continue
            if re.search(r"3\.986\d*e(\+)?14", f.read_text(encoding="ascii", errors="replace")):
                hits.append(str(f.relative_to(ROOT)))
    assert hits == []


def test_each_constant_has_one_c_definition() -> None:
    """No second #define of the same macro anywhere in the flight headers."""
    defs: dict[str, list[str]] = {}
    for h in sorted((ROOT / "fsw" / "include").glob("*.h")):
        for name in re.findall(r"^#define\s+(FSW_[A-Z0-9_]+)\b", h.read_text(encoding="ascii"), re.M):
            defs.setdefault(name, []).append(h.name)
    # within one header a macro may be defined once per build mode (#if / #else: FSW_C in fsw_types.h)
    twice = {k: v for k, v in defs.items() if len(set(v)) > 1}
    assert twice == {}, f"defined in more than one header: {twice}"
