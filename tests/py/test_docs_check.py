"""The docs check fails on the stale claims it exists for (a missing or unknown key, a wrong default,
a wrong test count) and passes on the tree as it is."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("docs_check", ROOT / "scripts/docs/check.py")
assert _spec is not None and _spec.loader is not None
check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check)


def _table_defaults() -> dict[str, float]:
    """Defaults as the table states them, for the keys whose cell is a number (the rest at 1.0)."""
    out: dict[str, float] = {}
    lines = check.CYCLE_DOC.read_text(encoding="utf-8").splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(check.KEY_TABLE))
    for ln in lines[start + 1:]:
        if ln.startswith("## "):
            break
        if ln.startswith("| `"):
            cells = [c.strip() for c in ln.strip().strip("|").split("|")]
            keys = check._expand(cells[0])
            vals = [v.strip() for v in cells[1].split(",")]
            for j, k in enumerate(keys):
                v = check._number(vals[j] if len(vals) == len(keys) else vals[0])
                out[k] = 1.0 if v is None else v
    return out


def test_the_table_as_written_passes_against_its_own_numbers() -> None:
    assert check.check_key_table(_table_defaults()) == []


def test_missing_unknown_and_wrong_defaults_are_named() -> None:
    d = _table_defaults()
    d["new_key_s"] = 2.0                        # the library has a key the page lacks
    del d["guid_Ca"]                            # the page has a key the library lacks
    d["mag_tau_s"] = 3.0                        # the page says 2
    problems = "\n".join(check.check_key_table(d))
    assert "`new_key_s` (default 2) is missing" in problems
    assert "`guid_Ca` is not a key" in problems
    assert "`mag_tau_s` default written 2, the library's is 3" in problems


def test_test_counts_match_the_files() -> None:
    assert check.check_test_counts() == []


def test_a_wrong_test_count_is_named(tmp_path, monkeypatch) -> None:
    (tmp_path / "x.md").write_text("## Tests (`tests/c/test_time.c`, 99 tests)\n", encoding="utf-8")
    monkeypatch.setattr(check, "DOCS", tmp_path)
    (problem,) = check.check_test_counts()
    n = (ROOT / "tests/c/test_time.c").read_text(encoding="utf-8").count("cmocka_unit_test(")
    assert f"x.md:1: tests/c/test_time.c has {n} tests, the page says 99" in problem


@pytest.mark.parametrize("cell,keys", [("`a_s`", ["a_s"]), ("`m_{x,y}_T`", ["m_x_T", "m_y_T"]),
                                       ("`p`, `q`", ["p", "q"])])
def test_key_cells_expand(cell: str, keys: list[str]) -> None:
    assert check._expand(cell) == keys


def test_wrong_struct_sizes_are_named() -> None:
    problems = check.check_sizes({"config": 1, "state": 9999, "ekf": 2}, {"config": 3, "state": 4, "ekf": 5})
    assert len(problems) == 2
    assert "fsw-cycle.md" in problems[0] and "state 9999 bytes" in problems[0]
    assert "fsw-ekf.md" in problems[1] and "struct is 2 bytes in float (5 in double)" in problems[1]
