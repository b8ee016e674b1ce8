"""The public-header doc check (scripts/docs/api_check.py) passes on fsw/include as it is and fails,
naming the function, on a synthetic header with a missing, misnamed, surplus or undirected @param, a
missing or surplus @return, or no doc comment at all."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("api_check", ROOT / "scripts/docs/api_check.py")
assert _spec is not None and _spec.loader is not None
api = importlib.util.module_from_spec(_spec)
sys.modules["api_check"] = api          # its dataclass looks its module up there
_spec.loader.exec_module(api)

GOOD = """\
/* File comment: not a doc comment. */
#ifndef X_H
#define X_H
#include "fsw_types.h"
typedef struct { fsw_real_t a; } x_t;
typedef fsw_status_t (*x_fn_t)(void *ctx, int n);
extern const x_t x_table;
#define X_MACRO(a, b) ((a) + (b))

/** @brief Adds.
 * @param[in]  a    first, [m].
 * @param[in]  b    second, [m].
 * @param[out] out  the sum; caller-owned.
 * @return FSW_OK; FSW_ERR_NULL. */
fsw_status_t x_add(fsw_real_t a, fsw_real_t b,
                   fsw_real_t *out);
/** Resets the state (brief without the tag).
 * @param[in,out] s  the state. */
void x_reset(x_t *s);
/** @brief No parameters.
 * @return 3. */
int x_three(void);
#ifdef X_DOUBLE
/** @brief Inline, documented once.
 * @param[in] v  a value.
 * @return v. */
static inline fsw_real_t x_id(fsw_real_t v) { if (v > 0) { return v; } return v; }
#else
static inline fsw_real_t x_id(fsw_real_t v) { return v; }
#endif
#endif
"""


def _check(tmp_path: Path, text: str) -> list[str]:
    h = tmp_path / "x.h"
    h.write_text(text, encoding="utf-8")
    return api.check_header(h)


def test_the_public_headers_pass() -> None:
    problems = [p for h in sorted(api.HEADERS.glob("*.h")) for p in api.check_header(h)]
    assert problems == []


def test_a_documented_synthetic_header_passes_and_its_functions_are_found(tmp_path: Path) -> None:
    assert _check(tmp_path, GOOD) == []
    found = api.functions(GOOD, "x.h", [])
    assert [(f.name, f.params, f.returns) for f in found] == [
        ("x_add", ["a", "b", "out"], True), ("x_reset", ["s"], False), ("x_three", [], True),
        ("x_id", ["v"], True), ("x_id", ["v"], True)]


@pytest.mark.parametrize("old,new,expected", [
    (" * @param[out] out  the sum; caller-owned.\n", "",
     "x_add: no @param for out"),
    ("@param[in]  b    second", "@param[in]  c    second",
     "x_add: no @param for b; @param for c, which it does not have"),
    (" * @param[in]  b    second, [m].\n * @param[out] out", " * @param[out] out",
     "x_add: no @param for b"),
    ("@param[in]  a    first, [m].\n * @param[in]  b    second, [m].",
     "@param[in]  b    second, [m].\n * @param[in]  a    first, [m].",
     "x_add: @param order ['b', 'a', 'out']"),
    ("@param[in,out] s  the state.", "@param s  the state.",
     "x_reset: @param s says no direction"),
    ("@param[in,out] s  the state.", "@param[in,out] s  the state.\n * @return nothing.",
     "x_reset: returns void but the doc comment has an @return"),
    (" * @return 3. */", " */",
     "x_three: returns a value but the doc comment has no @return"),
    ("/** @brief No parameters.", "/* @brief No parameters.",
     "x_three: no /** */ doc comment"),
    ("/** @brief Adds.", "/** @brief",
     "x_add: the doc comment has no brief"),
    ("x_id(fsw_real_t v) { return v; }", "x_id(fsw_real_t w) { return w; }",
     "x_id: differs from its first declaration"),
])
def test_each_broken_rule_is_named(tmp_path: Path, old: str, new: str, expected: str) -> None:
    assert old in GOOD
    problems = _check(tmp_path, GOOD.replace(old, new, 1))
    assert any(expected in p for p in problems), problems


def test_an_unnamed_parameter_is_named(tmp_path: Path) -> None:
    text = GOOD.replace("fsw_status_t x_add(fsw_real_t a, fsw_real_t b,", "fsw_status_t x_add(fsw_real_t, fsw_real_t b,")
    problems = _check(tmp_path, text)
    assert any("parameter 'fsw_real_t' has no name" in p for p in problems), problems


def test_main_exits_1_on_a_bad_header_and_0_on_a_good_one(tmp_path: Path, capsys) -> None:
    good = tmp_path / "good.h"
    good.write_text(GOOD, encoding="utf-8")
    bad = tmp_path / "bad.h"
    bad.write_text(GOOD.replace(" * @param[out] out  the sum; caller-owned.\n", ""), encoding="utf-8")
    assert api.main([str(good)]) == 0
    assert api.main([str(good), str(bad)]) == 1
    assert "bad.h:14: x_add: no @param for out" in capsys.readouterr().err
