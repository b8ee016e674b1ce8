"""The C codec (fsw_codec.c, through ctypes) and sil/can_defs.py's fast path against cantools.

cantools reads fsw/can/magdrag.dbc independently of our generator: every frame the C codec
or the Python fast path produces must be the bytes cantools produces for the same values
(for out-of-range values: the bytes cantools produces for the clamped value, since cantools
itself raises), and decoding must give cantools' values.
"""
from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest

from sil import can_defs
from sil.can_defs import clamp_for_cantools, load_defs
from sil._fsw_abi import FSW_CAN_FRAME_ERR as FRAME_ERR
from sil._fsw_abi import FSW_CAN_FRAME_EXT as FRAME_EXT
from sil._fsw_abi import FSW_CAN_FRAME_RTR as FRAME_RTR
from sil._fsw_abi import FSW_ERR_INPUT, FSW_ERR_NULL, FSW_ERR_RANGE, FSW_OK
from sil.fswlib import CanFrame, FswLib
from sil.transport import BUILD_CAN

DEFS = load_defs()
MSGS = list(DEFS.messages.values())
ROOT = can_defs.DBC_PATH.parents[2]
N_RANDOM = 1500


@pytest.fixture(scope="module", params=["float", "double"])
def lib(request: pytest.FixtureRequest) -> FswLib:
    name = "libfsw_codec.so" if request.param == "float" else "libfsw_codec_double.so"
    return FswLib(BUILD_CAN / name)


def msg_index(m: can_defs.MessageDef) -> int:
    return sorted(DEFS.messages.values(), key=lambda x: x.type_code).index(m)


def c_pack(lib: FswLib, m: can_defs.MessageDef, values: list, node: int = 1) -> tuple[int, CanFrame]:
    arr = (lib.Value * 8)()
    for i, (s, v) in enumerate(zip(m.signals, values)):
        if s.is_int:
            arr[i].uint = int(v)
        else:
            arr[i].real = v
    f = CanFrame()
    st = lib.lib.fsw_codec_pack(msg_index(m), arr, node, f)
    return st, f


def c_unpack(lib: FswLib, m: can_defs.MessageDef, data: bytes, node: int = 1, dlc: int = 8,
             flags: int = FRAME_EXT, ident: int | None = None) -> tuple[int, list]:
    f = CanFrame(m.frame_id(node) if ident is None else ident, dlc, flags)
    f.data[:] = list(data)
    arr = (lib.Value * 8)()
    st = lib.lib.fsw_codec_unpack(msg_index(m), f, arr)
    return st, [arr[i].uint if s.is_int else arr[i].real for i, s in enumerate(m.signals)]


def lib_real(lib: FswLib, v: float) -> float:
    return float(np.float32(v)) if lib.real.__name__ == "c_float" else float(v)


def cantools_bytes(m: can_defs.MessageDef, values: list) -> bytes:
    d = {s.name: (int(v) if s.is_int else clamp_for_cantools(s, v)) for s, v in zip(m.signals, values)}
    d = {s.name: (min(max(d[s.name], s.raw_min), s.raw_max) if s.is_int else d[s.name]) for s in m.signals}
    return bytes(m.cantools_message.encode(d, scaling=True, padding=False, strict=True))


def near_tie(lib: FswLib, s: can_defs.SignalDef, v: float) -> bool:
    """Float build only: the float quotient may round the other way within ~1e-7 relative of a tie
    (docs/icd.md, encoding rules). Power-of-two LSBs divide exactly, so they never qualify."""
    if lib.real.__name__ != "c_float" or s.is_int or math.log2(s.scale).is_integer():
        return False
    q = v / s.scale
    # float(scale) and the float division each err by at most 2^-24 relative
    return abs(abs(q - math.floor(q)) - 0.5) <= 2.5 * 2.0**-24 * abs(q)


def assert_same_frame(lib: FswLib, m: can_defs.MessageDef, vals: list, got: bytes, want: bytes) -> int:
    """got == want byte for byte, except that a float-build near-tie signal may be one LSB off.
    Returns the number of near-tie signals."""
    ties = [near_tie(lib, s, v) for s, v in zip(m.signals, vals)]
    if not any(ties):
        assert got == want, (m.name, vals)
        return 0
    got_raw = m.cantools_message.decode(got, decode_choices=False, scaling=False)
    want_raw = m.cantools_message.decode(want, decode_choices=False, scaling=False)
    for s, tie in zip(m.signals, ties):
        assert abs(got_raw[s.name] - want_raw[s.name]) <= (1 if tie else 0), (m.name, s.name, vals)
    return sum(ties)


def random_values(m: can_defs.MessageDef, rng: np.random.Generator, n: int) -> list[list]:
    cols = []
    for s in m.signals:
        if s.is_int:
            cols.append([int(x) for x in rng.integers(s.raw_min, s.raw_max, n, endpoint=True)])
        else:
            cols.append(list(rng.uniform(s.minimum, s.maximum, n)))
    return [list(r) for r in zip(*cols)]


# ------------------------------------------------------------------ generated files and constants
def test_generated_files_are_up_to_date() -> None:
    r = subprocess.run([sys.executable, str(ROOT / "fsw/can/gen.py"), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_header_constants_match_python_and_dbc() -> None:
    h = (ROOT / "fsw/include/fsw_codec.h").read_text()
    defs = dict(re.findall(r"#define (FSW_CAN_\w+)\s+(0x[0-9A-F]+|\d+)u", h))
    assert int(defs["FSW_CAN_ID_BLOCK"], 0) == can_defs.ID_BLOCK
    assert int(defs["FSW_CAN_ID_BLOCK_MASK"], 0) == can_defs.ID_BLOCK_MASK
    assert int(defs["FSW_CAN_ID_NODE_MASK"], 0) == can_defs.NODE_MASK
    assert int(defs["FSW_CAN_ID_TYPE_SHIFT"], 0) == can_defs.TYPE_SHIFT
    for m in MSGS:
        assert int(defs[f"FSW_CAN_ID_{m.name}"], 0) == m.base_id
        assert int(defs[f"FSW_CAN_TYPE_{m.name}"], 0) == m.type_code


def test_every_frame_is_classic_8_byte_29_bit(lib: FswLib) -> None:
    for m in MSGS:
        assert m.cantools_message.is_extended_frame and m.cantools_message.length == 8
        assert lib.lib.fsw_codec_signal_count(msg_index(m)) == len(m.signals)
        for node in (0, 1, 2, 15, 16, 64, 254):
            assert lib.lib.fsw_codec_id(msg_index(m), node) == m.base_id | node
        assert lib.lib.fsw_codec_id(msg_index(m), 255) == 0


def test_cantools_finds_every_node_with_the_frame_id_mask() -> None:
    for m in MSGS:
        for node in (1, 2, 15, 254):
            assert DEFS.db.get_message_by_frame_id(m.frame_id(node)).name == m.name


# ------------------------------------------------------------------ pack: C and Python vs cantools
@pytest.mark.parametrize("m", MSGS, ids=lambda m: m.name)
def test_pack_random_in_range_matches_cantools(lib: FswLib, m: can_defs.MessageDef) -> None:
    """Byte for byte, except in the float build for a signal whose value lies within the float
    quotient's error of a rounding tie: there the raw value may differ by one LSB, never more."""
    rng = np.random.default_rng(1000 + m.type_code)
    n_tie = 0
    for vals in random_values(m, rng, N_RANDOM):
        vals = [v if s.is_int else lib_real(lib, v) for s, v in zip(m.signals, vals)]
        want = bytes(m.cantools_message.encode(dict(zip(m.names, vals)), padding=False, strict=True))
        st, f = c_pack(lib, m, vals, node=2)
        assert st == FSW_OK, (m.name, vals)
        assert (f.id, f.dlc, f.flags) == (m.frame_id(2), 8, FRAME_EXT)
        n_tie += assert_same_frame(lib, m, vals, bytes(f.data), want) > 0
        py, clamped = m.encode(vals)
        assert py == want and clamped == ()
    assert n_tie <= N_RANDOM * 3 // 100, f"{n_tie} frames with a near-tie value"


@pytest.mark.parametrize("m", MSGS, ids=lambda m: m.name)
def test_pack_edges_match_cantools(lib: FswLib, m: can_defs.MessageDef) -> None:
    for s_i, s in enumerate(m.signals):
        if s.is_int:
            edge = [s.raw_min, s.raw_max, (s.raw_min + s.raw_max) // 2]
        else:
            lsb = s.scale
            edge = [s.minimum, s.maximum, 0.0, -0.0, lsb, -lsb, s.maximum - lsb, s.minimum + lsb,
                    0.5 * lsb, 1.5 * lsb, 2.5 * lsb, -0.5 * lsb, -2.5 * lsb, s.maximum + 0.49 * lsb]
            edge = [v for v in edge if s.minimum - 0.5 * lsb < v < s.maximum + 0.5 * lsb]
        for v in edge:
            vals = [(s2.raw_min if s2.is_int else 0.0) for s2 in m.signals]
            vals[s_i] = v if s.is_int else lib_real(lib, v)
            want = cantools_bytes(m, vals)
            st, f = c_pack(lib, m, vals)
            py, clamped = m.encode(vals)
            # float32 of an edge value can itself lie outside (e.g. a range end that rounds up)
            in_range = clamped == ()
            assert in_range or lib.real.__name__ == "c_float", (m.name, s.name, v)
            assert st == (FSW_OK if in_range else FSW_ERR_RANGE), (m.name, s.name, v)
            assert_same_frame(lib, m, vals, bytes(f.data), want)
            assert py == want, (m.name, s.name, v)


@pytest.mark.parametrize("m", MSGS, ids=lambda m: m.name)
def test_pack_out_of_range_clamps_and_reports(lib: FswLib, m: can_defs.MessageDef) -> None:
    for s_i, s in enumerate(m.signals):
        if s.is_int:
            # integer values travel as uint64: 2^63 and above must clamp high, not wrap negative
            bad = [s.raw_max + 1, 2**32 - 1, 2**32, 2**63, 2**64 - 1]
            bad = [v for v in bad if v > s.raw_max]
        else:
            span = s.maximum - s.minimum
            bad = [s.maximum + s.scale, s.minimum - s.scale, s.maximum + 0.51 * s.scale, s.maximum + 10 * span,
                   s.minimum - 10 * span, math.inf, -math.inf, math.nan, 1e30, -1e30]
        for v in bad:
            vals = [(s2.raw_min if s2.is_int else 0.0) for s2 in m.signals]
            vals[s_i] = v if s.is_int else lib_real(lib, v)
            want = cantools_bytes(m, vals)
            st, f = c_pack(lib, m, vals)
            assert st == FSW_ERR_RANGE, (m.name, s.name, v)
            assert bytes(f.data) == want, (m.name, s.name, v)
            assert (f.id, f.dlc) == (m.frame_id(1), 8)   # the frame is still complete
            assert m.encode(vals) == (want, (s.name,)), (m.name, s.name, v)


def test_cantools_itself_rejects_what_we_clamp() -> None:
    """The documented difference: cantools strict encoding raises where we clamp."""
    import cantools
    m = DEFS.messages["DIPOLE"]
    with pytest.raises(cantools.database.EncodeError):
        m.cantools_message.encode({"m_x_Am2": 0.6, "m_y_Am2": 0.0, "m_z_Am2": 0.0, "counter": 0}, strict=True)
    data, clamped = m.encode([0.6, 0.0, 0.0, 0])
    assert clamped == ("m_x_Am2",)
    assert m.decode(data)[0][0] == pytest.approx(m.signals[0].maximum)


def test_ties_round_half_to_even_like_cantools(lib: FswLib) -> None:
    """Exact ties (power-of-two LSB): 0.5 -> 0, 1.5 -> 2, 2.5 -> 2, -2.5 -> -2, as Python's round."""
    m = DEFS.messages["DIPOLE"]
    lsb = m.signals[0].scale
    for k, raw in ((0.5, 0), (1.5, 2), (2.5, 2), (3.5, 4), (-0.5, 0), (-1.5, -2), (-2.5, -2), (32766.5, 32766)):
        vals = [k * lsb, 0.0, 0.0, 0]
        st, f = c_pack(lib, m, vals)
        got = int.from_bytes(bytes(f.data[0:2]), "little", signed=True)
        assert (st, got) == (FSW_OK, raw), k
        assert bytes(f.data) == cantools_bytes(m, vals)


# ------------------------------------------------------------------ unpack
@pytest.mark.parametrize("m", MSGS, ids=lambda m: m.name)
def test_unpack_random_frames_matches_cantools(lib: FswLib, m: can_defs.MessageDef) -> None:
    rng = np.random.default_rng(2000 + m.type_code)
    is_float = lib.real.__name__ == "c_float"
    for _ in range(N_RANDOM):
        data = rng.integers(0, 256, 8, dtype=np.uint8).tobytes()
        st, got = c_unpack(lib, m, data)
        py, bad = m.decode(data)
        ref = m.cantools_message.decode(data, decode_choices=False, scaling=False)   # raw values
        out_of_range = [s.name for s in m.signals if not s.raw_min <= ref[s.name] <= s.raw_max]
        assert list(bad) == out_of_range
        assert st == (FSW_ERR_RANGE if out_of_range else FSW_OK)
        for s, g, p in zip(m.signals, got, py):
            raw = min(max(ref[s.name], s.raw_min), s.raw_max)
            want = raw if s.is_int else raw * s.scale       # cantools' raw_to_scaled with offset 0
            assert p == want
            if s.is_int or not is_float:
                assert g == want, (m.name, s.name)
            else:   # float build: one correctly rounded single-precision product
                assert g == float(np.float32(raw) * np.float32(s.scale)), (m.name, s.name)
                assert g == pytest.approx(want, rel=2e-7, abs=0)
        if not out_of_range:
            vals = m.cantools_message.decode(data, decode_choices=False)
            assert vals == dict(zip(m.names, py))
            # decoding then re-encoding with cantools gives the raw values back, exactly where
            # fsw_real_t holds them (float: |raw| <= 2^24; integer signals, TICK.t_ms among them, always)
            again = m.cantools_message.decode(
                m.cantools_message.encode(dict(zip(m.names, got)), padding=False, strict=False),
                decode_choices=False, scaling=False)
            for s in m.signals:
                tol = 0 if (s.is_int or not is_float or abs(ref[s.name]) <= 2**24) else abs(ref[s.name]) * 2.0**-24
                assert abs(again[s.name] - ref[s.name]) <= tol, (m.name, s.name)


def test_unpack_most_negative_raw_is_out_of_range(lib: FswLib) -> None:
    """Symmetric ranges leave raw -2^(n-1) unused: decoding it clamps and reports."""
    for m in MSGS:
        for s_i, s in enumerate(m.signals):
            if not s.signed:
                continue
            word = 1 << (s.start + s.length - 1)        # only the sign bit: raw = -2^(n-1)
            st, got = c_unpack(lib, m, word.to_bytes(8, "little"))
            assert st == FSW_ERR_RANGE, (m.name, s.name)
            assert got[s_i] == lib_real(lib, s.minimum), (m.name, s.name)
            vals, bad = m.decode(word.to_bytes(8, "little"))
            assert bad == (s.name,) and vals[s_i] == s.minimum


def test_unpack_rejects_frames_of_another_shape(lib: FswLib) -> None:
    m = DEFS.messages["MAG"]
    data = bytes(8)
    assert c_unpack(lib, m, data)[0] == FSW_OK
    assert c_unpack(lib, m, data, dlc=7)[0] == FSW_ERR_INPUT
    assert c_unpack(lib, m, data, dlc=0)[0] == FSW_ERR_INPUT
    assert c_unpack(lib, m, data, flags=0)[0] == FSW_ERR_INPUT
    assert c_unpack(lib, m, data, flags=FRAME_EXT | FRAME_RTR)[0] == FSW_ERR_INPUT
    assert c_unpack(lib, m, data, flags=FRAME_EXT | FRAME_ERR)[0] == FSW_ERR_INPUT
    assert c_unpack(lib, m, data, ident=DEFS.messages["GNSS_POS"].frame_id(1))[0] == FSW_ERR_INPUT
    assert lib.lib.fsw_codec_unpack(msg_index(m), None, (lib.Value * 8)()) == FSW_ERR_NULL
    assert lib.lib.fsw_codec_pack(99, (lib.Value * 8)(), 1, CanFrame()) == FSW_ERR_INPUT
    assert lib.lib.fsw_codec_pack(0, (lib.Value * 8)(), 255, CanFrame()) == FSW_ERR_INPUT


def test_classify(lib: FswLib) -> None:
    out = ctypes_int()
    for m in MSGS:
        f = CanFrame(m.frame_id(3), 8, FRAME_EXT)
        assert lib.lib.fsw_codec_classify(f, out) == 0 and out.value == msg_index(m)
    assert lib.lib.fsw_codec_classify(CanFrame(can_defs.ID_BLOCK | 0x7F00 | 1, 8, FRAME_EXT), out) == 1
    assert lib.lib.fsw_codec_classify(CanFrame(0x123, 8, 0), out) == 2
    assert lib.lib.fsw_codec_classify(CanFrame(DEFS.messages["MAG"].frame_id(1), 8, 0), out) == 2  # 11-bit flag
    assert lib.lib.fsw_codec_classify(CanFrame(0x18FEF100, 8, FRAME_EXT), out) == 2
    for m in MSGS:
        assert DEFS.lookup(m.frame_id(3)) == (m, 3)
    assert DEFS.lookup(can_defs.ID_BLOCK | 0x7F01) == (None, 1)
    assert DEFS.lookup(0x123, is_extended=False)[0] is None


def ctypes_int():
    import ctypes
    return ctypes.c_int()
