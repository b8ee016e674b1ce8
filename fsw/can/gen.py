#!/usr/bin/env python3
"""Generates the C codec and the interface control document from the DBC.

    python fsw/can/gen.py --write   # rewrite fsw/include/fsw_codec.h, fsw/src/fsw_codec.c, docs/icd.md
    python fsw/can/gen.py --check   # exit 1 (and name the files) if any differs from what it would write

fsw/can/magdrag.dbc is the one interface definition: the C side (this generator's
output), the Python side (sil/can_defs.py loads the same file with cantools) and
the documentation all come from it, so none of them can drift.

Only the DBC subset the codec implements is accepted (classic CAN, 29-bit ids,
8-byte frames, little-endian integer signals, offset 0, no multiplexing; scaled
signals up to 32 bits, unscaled unsigned counts up to 63 bits); anything else is rejected with the message and signal named.
"""
from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import cantools

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "fsw"))
from gen_sync import check_mode, sync  # noqa: E402  (fsw/gen_sync.py: run as a script, not a package)

DBC_PATH = ROOT / "fsw" / "can" / "magdrag.dbc"
OUT_H = ROOT / "fsw" / "include" / "fsw_codec.h"
OUT_C = ROOT / "fsw" / "src" / "fsw_codec.c"
OUT_ICD = ROOT / "docs" / "icd.md"

ID_BLOCK = 0x01AD0000
ID_BLOCK_MASK = 0x1FFF0000
TYPE_SHIFT = 8
TYPE_MASK = 0xFF
NODE_MASK = 0xFF
NODE_MAX = 254          # 0 is the broadcast, 255 is kept free


def _constant(name: str) -> float:
    """A numeric #define of fsw/include/fsw_constants.h: the constant has one home, the C header."""
    text = (ROOT / "fsw" / "include" / "fsw_constants.h").read_text(encoding="ascii")
    m = re.search(rf"^#define\s+{name}\s+([-+0-9.eE]+)\s*$", text, re.M)
    if m is None:
        raise SystemExit(f"gen.py: {name} not found in fsw/include/fsw_constants.h")
    return float(m.group(1))


OMEGA_340KM_RAD_S = math.sqrt(_constant("FSW_MU_EARTH_M3_S2_VALUE")
                              / (_constant("FSW_R_EARTH_M_VALUE") + _constant("FSW_PAPER_ALTITUDE_M_VALUE")) ** 3)


class DbcError(ValueError):
    pass


@dataclass(frozen=True)
class Sig:
    name: str
    start: int
    length: int
    signed: bool
    is_int: bool          # identity scaling: the value is the raw integer
    scale: float
    raw_min: int
    raw_max: int
    unit: str
    comment: str
    choices: dict[int, str]

    @property
    def phys_min(self) -> float:
        return self.raw_min * self.scale

    @property
    def phys_max(self) -> float:
        return self.raw_max * self.scale

    @property
    def c_int_type(self) -> str:
        if self.length <= 8:
            return "uint8_t"
        if self.length <= 16:
            return "uint16_t"
        return "uint32_t" if self.length <= 32 else "uint64_t"

    def c_int_literal(self, x: int) -> str:
        return f"{x}u" if self.length <= 32 else f"UINT64_C({x})"


@dataclass(frozen=True)
class Msg:
    name: str
    base_id: int
    type_code: int
    from_harness: bool
    comment: str
    signals: tuple[Sig, ...]

    @property
    def lower(self) -> str:
        return self.name.lower()

    @property
    def enum(self) -> str:
        return f"FSW_CAN_MSG_{self.name}"


def load(path: Path = DBC_PATH) -> tuple[list[Msg], str]:
    db = cantools.database.load_file(str(path))
    msgs: list[Msg] = []
    for m in db.messages:
        where = f"{path.name}: message {m.name}"
        if not m.is_extended_frame:
            raise DbcError(f"{where}: must use a 29-bit identifier")
        if m.length != 8:
            raise DbcError(f"{where}: length {m.length}, every frame is 8 bytes")
        if m.is_multiplexed() or m.is_fd or m.is_container:
            raise DbcError(f"{where}: multiplexed/FD/container frames are not supported")
        if (m.frame_id & ID_BLOCK_MASK) != ID_BLOCK or (m.frame_id & NODE_MASK) != 0:
            raise DbcError(f"{where}: id 0x{m.frame_id:08X} must be 0x{ID_BLOCK:08X} | type << {TYPE_SHIFT} with node bits 0")
        senders = set(m.senders)
        if senders not in ({"HARNESS"}, {"FSW"}):
            raise DbcError(f"{where}: sender must be HARNESS or FSW, not {sorted(senders)}")
        sigs: list[Sig] = []
        used = 0
        for s in m.signals:
            w = f"{where} signal {s.name}"
            if s.byte_order != "little_endian":
                raise DbcError(f"{w}: only little-endian (Intel) signals are supported")
            if s.is_float or s.offset != 0:
                raise DbcError(f"{w}: only integer signals with offset 0 are supported")
            is_int = s.scale == 1
            # A scaled value goes through fsw_real_t and the codec's 32-bit rounding; an unscaled
            # count (a counter, the integer mission time) is carried as uint64_t, never as a real.
            max_len = 63 if is_int else 32
            if not 1 <= s.length <= max_len or s.start + s.length > 64:
                raise DbcError(f"{w}: bits {s.start}+{s.length} do not fit 1..{max_len} bits inside 64"
                               f" ({'unscaled' if is_int else 'scaled'} signal)")
            mask = ((1 << s.length) - 1) << s.start
            if used & mask:
                raise DbcError(f"{w}: overlaps another signal")
            used |= mask
            if is_int and s.is_signed:
                raise DbcError(f"{w}: signed unscaled signals are not supported")
            if s.minimum is None or s.maximum is None:
                raise DbcError(f"{w}: needs [min|max]")
            raw_min = round(s.minimum / s.scale)
            raw_max = round(s.maximum / s.scale)
            lo_b, hi_b = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (0, (1 << s.length) - 1)
            if not lo_b <= raw_min <= raw_max <= hi_b:
                raise DbcError(f"{w}: range [{s.minimum}|{s.maximum}] = raw [{raw_min}|{raw_max}] outside {s.length} bits")
            for v, r in ((s.minimum, raw_min), (s.maximum, raw_max)):
                if abs(v - r * s.scale) > 1e-9 * abs(s.scale) * max(1, abs(r)):
                    raise DbcError(f"{w}: range end {v} is not a multiple of the LSB {s.scale}")
            if not s.comment:
                raise DbcError(f"{w}: needs a CM_ comment (why this range and resolution)")
            choices = {int(k): str(v) for k, v in (s.choices or {}).items()}
            sigs.append(Sig(s.name, s.start, s.length, bool(s.is_signed), is_int, float(s.scale),
                            raw_min, raw_max, s.unit or "", " ".join(s.comment.split()), choices))
        if not m.comment:
            raise DbcError(f"{where}: needs a CM_ comment")
        msgs.append(Msg(m.name, m.frame_id, (m.frame_id >> TYPE_SHIFT) & TYPE_MASK, senders == {"HARNESS"},
                        " ".join(m.comment.split()), tuple(sigs)))
    msgs.sort(key=lambda x: x.type_code)
    codes = [x.type_code for x in msgs]
    if len(set(codes)) != len(codes):
        raise DbcError(f"{path.name}: two messages share a type code")
    return msgs, " ".join(_db_comment(path).split())


def _db_comment(path: Path) -> str:
    """cantools keeps no database-level comment; read `CM_ "...";` ourselves."""
    text = path.read_text()
    i = text.find('CM_ "')
    if i < 0:
        raise DbcError(f"{path.name}: needs a database comment CM_ \"...\";")
    j = text.find('";', i + 5)
    return text[i + 5:j]


# ----------------------------------------------------------------------------- C

def c_real(x: float) -> str:
    r = repr(float(x))
    if "e" not in r and "." not in r and "inf" not in r:
        r += ".0"
    return f"FSW_C({r})"


def c_i64(x: int) -> str:
    return f"INT64_C({x})"


def gen_header(msgs: list[Msg]) -> str:
    o: list[str] = []
    w = o.append
    w("/* GENERATED by fsw/can/gen.py from fsw/can/magdrag.dbc: do not edit.")
    w(" * Regenerate with `make can-gen`; a test fails when this file and the DBC disagree.")
    w(" *")
    w(" * CAN codec of the magdrag interface (docs/icd.md): range-checked pack/unpack")
    w(" * of every frame, no heap, no state. Encoding rule, the same in sil/can_defs.py:")
    w(" * raw = round-half-even(value / LSB); a raw value outside the signal's range is")
    w(" * clamped to the range and the call returns FSW_ERR_RANGE (the frame is still")
    w(" * complete and valid); NaN encodes as the raw value nearest 0, also FSW_ERR_RANGE.")
    w(" * Decoding a raw value outside the range clamps it and returns FSW_ERR_RANGE. */")
    w("#ifndef FSW_CODEC_H")
    w("#define FSW_CODEC_H")
    w("")
    w('#include "fsw_types.h"')
    w("")
    w("/* 29-bit identifier: bits 28..16 block, 15..8 message type, 7..0 node id. */")
    w(f"#define FSW_CAN_ID_BLOCK       0x{ID_BLOCK:08X}u")
    w(f"#define FSW_CAN_ID_BLOCK_MASK  0x{ID_BLOCK_MASK:08X}u")
    w(f"#define FSW_CAN_ID_TYPE_SHIFT  {TYPE_SHIFT}u")
    w(f"#define FSW_CAN_ID_TYPE_MASK   0x{TYPE_MASK:02X}u")
    w(f"#define FSW_CAN_ID_NODE_MASK   0x{NODE_MASK:02X}u")
    w("#define FSW_CAN_NODE_BROADCAST 0u   /* harness frames to every node */")
    w(f"#define FSW_CAN_NODE_MAX       {NODE_MAX}u  /* 0 = broadcast; 255 unused */")
    w("#define FSW_CAN_DLC            8u   /* every frame of the interface */")
    w("#define FSW_CAN_NODE_OF(id)    ((uint8_t)((id) & FSW_CAN_ID_NODE_MASK))")
    w("#define FSW_CAN_TYPE_OF(id)    ((uint8_t)(((id) >> FSW_CAN_ID_TYPE_SHIFT) & FSW_CAN_ID_TYPE_MASK))")
    w("")
    w("#define FSW_CAN_FRAME_EXT 0x01u  /* 29-bit identifier */")
    w("#define FSW_CAN_FRAME_RTR 0x02u  /* remote request: no data */")
    w("#define FSW_CAN_FRAME_ERR 0x04u  /* controller error report, not a bus frame */")
    w("")
    w("/* One classic CAN frame as every port hands it over. */")
    w("typedef struct {")
    w("    uint32_t id;       /* identifier without flag bits */")
    w("    uint8_t dlc;       /* 0..8 */")
    w("    uint8_t flags;     /* FSW_CAN_FRAME_* */")
    w("    uint8_t data[8];")
    w("} fsw_can_frame_t;")
    w("")
    w("typedef enum {")
    for i, m in enumerate(msgs):
        w(f"    {m.enum} = {i},")
    w(f"    FSW_CAN_MSG_COUNT = {len(msgs)}")
    w("} fsw_can_msg_t;")
    w("")
    for m in msgs:
        w(f"#define FSW_CAN_TYPE_{m.name:<13} 0x{m.type_code:02X}u")
    w("")
    w("/* Identifier of node 0; OR the node id in (fsw_codec_id). */")
    for m in msgs:
        w(f"#define FSW_CAN_ID_{m.name:<15} 0x{m.base_id:08X}u")
    w("")
    w("/* Largest value of each unscaled integer signal (counters wrap modulo MAX + 1). */")
    for m in msgs:
        for s in m.signals:
            if s.is_int:
                w(f"#define FSW_CAN_{m.name}_{s.name.upper()}_MAX {s.c_int_literal(s.raw_max)}")
    w("")
    for m in msgs:
        direction = "harness -> node" if m.from_harness else "node -> harness"
        w(f"/* {m.name} ({direction}). */")
        w("typedef struct {")
        for s in m.signals:
            if s.is_int:
                w(f"    {s.c_int_type} {s.name};  /* [{s.raw_min}, {s.raw_max}] */")
            else:
                unit = f" {s.unit}," if s.unit else ""
                w(f"    fsw_real_t {s.name};  /*{unit} LSB {s.scale!r}, [{s.phys_min!r}, {s.phys_max!r}] */")
        w(f"}} fsw_can_{m.lower}_t;")
        node = "the node it is for (0: every node)" if m.from_harness else "the node sending it"
        w(f"/** @brief Packs {m.name} for node_id (fsw_codec_pack with the members in DBC order).")
        w(f" * @param[in]  m        the signal values, in the units and ranges above.")
        w(f" * @param[in]  node_id  {node}, 0..FSW_CAN_NODE_MAX.")
        w(f" * @param[out] f        the frame: 29-bit id, dlc 8, caller-owned; zeroed on FSW_ERR_INPUT.")
        w(f" * @return FSW_OK; FSW_ERR_RANGE (a value outside its range or NaN, clamped; frame")
        w(f" *         complete); FSW_ERR_INPUT (node_id out of range); FSW_ERR_NULL (m or f NULL). */")
        w(f"fsw_status_t fsw_codec_pack_{m.lower}(const fsw_can_{m.lower}_t *m, uint8_t node_id, fsw_can_frame_t *f);")
        w(f"/** @brief Unpacks {m.name} from any node (fsw_codec_unpack into the members).")
        w(f" * @param[in]  f  the received frame, caller-owned.")
        w(f" * @param[out] m  the signal values; all zero on FSW_ERR_INPUT.")
        w(f" * @return FSW_OK; FSW_ERR_RANGE (a raw value outside its range, clamped);")
        w(f" *         FSW_ERR_INPUT (not {m.name}: id, 29-bit flag, remote or error frame, dlc != 8);")
        w(f" *         FSW_ERR_NULL (f or m NULL, nothing written). */")
        w(f"fsw_status_t fsw_codec_unpack_{m.lower}(const fsw_can_frame_t *f, fsw_can_{m.lower}_t *m);")
        w("")
    w("/* Table-driven core behind the typed functions, also the seam the Python tests")
    w(" * call through ctypes. One value per signal in DBC order: `real` for scaled")
    w(" * signals, `uint` for unscaled integer signals (the other member is ignored on")
    w(" * pack and 0 after unpack). */")
    w("typedef struct {")
    w("    fsw_real_t real;")
    w("    uint64_t uint;")
    w("} fsw_codec_value_t;")
    w("")
    w("#define FSW_CODEC_MAX_SIGNALS 8u")
    w("")
    w("typedef enum {")
    w("    FSW_CODEC_ID_KNOWN = 0,        /* a message of this interface */")
    w("    FSW_CODEC_ID_UNKNOWN_TYPE = 1, /* 29-bit id in our block, type not defined */")
    w("    FSW_CODEC_ID_FOREIGN = 2       /* 11-bit id, or outside our block */")
    w("} fsw_codec_id_class_t;")
    w("")
    w("/** @brief Identifier of msg for node_id (0 if msg or node_id is out of range).")
    w(" * @param[in] msg      the message, an fsw_can_msg_t below FSW_CAN_MSG_COUNT.")
    w(" * @param[in] node_id  0..FSW_CAN_NODE_MAX.")
    w(" * @return the 29-bit identifier, or 0 when an argument is out of range. */")
    w("uint32_t fsw_codec_id(fsw_can_msg_t msg, uint8_t node_id);")
    w("/** @brief Classifies a frame's identifier; *msg is set when KNOWN.")
    w(" * @param[in]  f    the frame; NULL is FOREIGN.")
    w(" * @param[out] msg  the message when KNOWN, else untouched; may be NULL.")
    w(" * @return FSW_CODEC_ID_KNOWN, FSW_CODEC_ID_UNKNOWN_TYPE (our block, no such type) or")
    w(" *         FSW_CODEC_ID_FOREIGN (11-bit, error frame, other block, NULL). */")
    w("fsw_codec_id_class_t fsw_codec_classify(const fsw_can_frame_t *f, fsw_can_msg_t *msg);")
    w("/** @brief Number of signals of msg (0 if out of range).")
    w(" * @param[in] msg  the message.")
    w(" * @return 1..FSW_CODEC_MAX_SIGNALS, or 0. */")
    w("uint8_t fsw_codec_signal_count(fsw_can_msg_t msg);")
    w("/** @brief sizeof(fsw_real_t): lets a foreign-function binding (ctypes) check the build it loaded.")
    w(" * @return 4 (float build) or 8 (-DFSW_REAL_DOUBLE). */")
    w("uint8_t fsw_codec_real_bytes(void);")
    w("/** @brief True if msg is sent by the harness (an input of the node).")
    w(" * @param[in] msg  the message; out of range is false.")
    w(" * @return true for a harness -> node message. */")
    w("bool fsw_codec_from_harness(fsw_can_msg_t msg);")
    w("/** @brief Packs msg from one value per signal, in DBC order.")
    w(" * @param[in]  msg      the message, below FSW_CAN_MSG_COUNT.")
    w(" * @param[in]  values   fsw_codec_signal_count(msg) values, caller-owned.")
    w(" * @param[in]  node_id  0..FSW_CAN_NODE_MAX.")
    w(" * @param[out] f        the frame, caller-owned.")
    w(" * @return FSW_OK, FSW_ERR_RANGE (some value clamped; frame complete), FSW_ERR_NULL,")
    w(" *         FSW_ERR_INPUT (msg or node_id out of range; *f zeroed). */")
    w("fsw_status_t fsw_codec_pack(fsw_can_msg_t msg, const fsw_codec_value_t *values, uint8_t node_id,")
    w("                            fsw_can_frame_t *f);")
    w("/** @brief Unpacks a frame of msg into one value per signal, in DBC order.")
    w(" * @param[in]  msg     the message expected, below FSW_CAN_MSG_COUNT.")
    w(" * @param[in]  f       the received frame, caller-owned.")
    w(" * @param[out] values  room for fsw_codec_signal_count(msg) values, caller-owned.")
    w(" * @return FSW_OK, FSW_ERR_RANGE (some raw value clamped to its range), FSW_ERR_NULL,")
    w(" *         FSW_ERR_INPUT (msg out of range, nothing written; or not this message: id,")
    w(" *         29-bit flag, remote frame or dlc != 8; values zeroed). */")
    w("fsw_status_t fsw_codec_unpack(fsw_can_msg_t msg, const fsw_can_frame_t *f, fsw_codec_value_t *values);")
    w("")
    w("#endif /* FSW_CODEC_H */")
    return "\n".join(o) + "\n"


ENGINE = r"""
typedef struct {
    uint8_t start;       /* bit 0 = LSB of data[0] (little-endian, Intel) */
    uint8_t len;
    uint8_t is_int;      /* unscaled integer: value in .uint */
    fsw_real_t lsb;
    fsw_real_t lo_out;   /* raw_min - 1: at or below this the value is surely out of range */
    fsw_real_t hi_out;   /* raw_max + 1 */
    int64_t raw_min;
    int64_t raw_max;
} codec_sig_t;

typedef struct {
    uint32_t base_id;
    uint8_t n_sig;
    uint8_t from_harness;
    const codec_sig_t *sig;
} codec_msg_t;
"""

ENGINE_FUNCS = r"""
static uint64_t frame_word(const uint8_t d[8])
{
    uint64_t w = 0u;
    unsigned i;
    for (i = 8u; i-- > 0u;) {
        w = (w << 8) | (uint64_t)d[i];
    }
    return w;
}

static void word_to_frame(uint64_t w, uint8_t d[8])
{
    unsigned i;
    for (i = 0u; i < 8u; ++i) {
        d[i] = (uint8_t)(w >> (8u * i));
    }
}

/* Python's round(): half to even. q finite with -2^31 < q < 2^32, so the
 * truncation fits int32 or uint32 and the subtraction is exact (for
 * |q| >= 2^24 in float, q is already an integer). No float<->int64
 * conversion: on the Cortex-M4F those are soft-float library calls. */
static int64_t round_half_even(fsw_real_t q)
{
    int64_t t;
    fsw_real_t frac;
    if (q >= FSW_C(0.0)) {
        uint32_t u = (uint32_t)q;
        t = (int64_t)u;
        frac = q - (fsw_real_t)u;
    } else {
        int32_t i = (int32_t)q;
        t = (int64_t)i;
        frac = q - (fsw_real_t)i;
    }
    if (frac > FSW_C(0.5) || (frac == FSW_C(0.5) && (t & 1) != 0)) {
        t += 1;
    } else if (frac < FSW_C(-0.5) || (frac == FSW_C(-0.5) && (t & 1) != 0)) {
        t -= 1;
    }
    return t;
}

static fsw_real_t raw_to_real(int64_t raw)
{
    return (raw < 0) ? (fsw_real_t)(int32_t)raw : (fsw_real_t)(uint32_t)raw;
}

static fsw_status_t encode_sig(const codec_sig_t *s, const fsw_codec_value_t *v, uint64_t *word)
{
    fsw_status_t st = FSW_OK;
    int64_t raw;
    uint64_t mask = (((uint64_t)1) << s->len) - 1u;
    if (s->is_int) {
        /* Compared unsigned first: a count above 2^63 must clamp high, not wrap negative. */
        raw = (v->uint > (uint64_t)s->raw_max) ? s->raw_max + 1 : (int64_t)v->uint;
    } else {
        fsw_real_t q = v->real / s->lsb;
        if (q >= s->hi_out) {
            raw = s->raw_max;
            st = FSW_ERR_RANGE;
        } else if (q <= s->lo_out) {
            raw = s->raw_min;
            st = FSW_ERR_RANGE;
        } else if (!fsw_isfinite(q)) {
            /* NaN: the representable value nearest zero. */
            raw = (s->raw_min > 0) ? s->raw_min : ((s->raw_max < 0) ? s->raw_max : 0);
            st = FSW_ERR_RANGE;
        } else {
            raw = round_half_even(q);
        }
    }
    if (raw > s->raw_max) {
        raw = s->raw_max;
        st = FSW_ERR_RANGE;
    } else if (raw < s->raw_min) {
        raw = s->raw_min;
        st = FSW_ERR_RANGE;
    }
    *word |= ((uint64_t)raw & mask) << s->start;
    return st;
}

static fsw_status_t decode_sig(const codec_sig_t *s, uint64_t word, fsw_codec_value_t *v)
{
    fsw_status_t st = FSW_OK;
    uint64_t mask = (((uint64_t)1) << s->len) - 1u;
    uint64_t bits = (word >> s->start) & mask;
    int64_t raw = (int64_t)bits;
    if (s->raw_min < 0 && ((bits >> (s->len - 1u)) & 1u) != 0u) {
        raw -= (int64_t)(((uint64_t)1) << s->len);
    }
    if (raw > s->raw_max) {
        raw = s->raw_max;
        st = FSW_ERR_RANGE;
    } else if (raw < s->raw_min) {
        raw = s->raw_min;
        st = FSW_ERR_RANGE;
    }
    if (s->is_int) {
        v->uint = (uint64_t)raw;
        v->real = FSW_C(0.0);
    } else {
        v->uint = 0u;
        v->real = raw_to_real(raw) * s->lsb;
    }
    return st;
}

uint32_t fsw_codec_id(fsw_can_msg_t msg, uint8_t node_id)
{
    if ((unsigned)msg >= (unsigned)FSW_CAN_MSG_COUNT || node_id > FSW_CAN_NODE_MAX) {
        return 0u;
    }
    return k_msg[msg].base_id | (uint32_t)node_id;
}

uint8_t fsw_codec_signal_count(fsw_can_msg_t msg)
{
    return ((unsigned)msg < (unsigned)FSW_CAN_MSG_COUNT) ? k_msg[msg].n_sig : 0u;
}

uint8_t fsw_codec_real_bytes(void)
{
    return (uint8_t)sizeof(fsw_real_t);
}

bool fsw_codec_from_harness(fsw_can_msg_t msg)
{
    return ((unsigned)msg < (unsigned)FSW_CAN_MSG_COUNT) && k_msg[msg].from_harness != 0u;
}

fsw_codec_id_class_t fsw_codec_classify(const fsw_can_frame_t *f, fsw_can_msg_t *msg)
{
    unsigned i;
    uint32_t base;
    if (f == NULL || (f->flags & FSW_CAN_FRAME_EXT) == 0u || (f->flags & FSW_CAN_FRAME_ERR) != 0u
        || (f->id & FSW_CAN_ID_BLOCK_MASK) != FSW_CAN_ID_BLOCK) {
        return FSW_CODEC_ID_FOREIGN;
    }
    base = f->id & ~(uint32_t)FSW_CAN_ID_NODE_MASK;
    for (i = 0u; i < (unsigned)FSW_CAN_MSG_COUNT; ++i) {
        if (k_msg[i].base_id == base) {
            if (msg != NULL) {
                *msg = (fsw_can_msg_t)i;
            }
            return FSW_CODEC_ID_KNOWN;
        }
    }
    return FSW_CODEC_ID_UNKNOWN_TYPE;
}

fsw_status_t fsw_codec_pack(fsw_can_msg_t msg, const fsw_codec_value_t *values, uint8_t node_id,
                            fsw_can_frame_t *f)
{
    const codec_msg_t *m;
    fsw_status_t st = FSW_OK;
    uint64_t word = 0u;
    unsigned i;
    if (values == NULL || f == NULL) {
        return FSW_ERR_NULL;
    }
    memset(f, 0, sizeof(*f));
    if ((unsigned)msg >= (unsigned)FSW_CAN_MSG_COUNT || node_id > FSW_CAN_NODE_MAX) {
        return FSW_ERR_INPUT;
    }
    m = &k_msg[msg];
    for (i = 0u; i < m->n_sig; ++i) {
        if (encode_sig(&m->sig[i], &values[i], &word) != FSW_OK) {
            st = FSW_ERR_RANGE;
        }
    }
    f->id = m->base_id | (uint32_t)node_id;
    f->dlc = FSW_CAN_DLC;
    f->flags = FSW_CAN_FRAME_EXT;
    word_to_frame(word, f->data);
    return st;
}

fsw_status_t fsw_codec_unpack(fsw_can_msg_t msg, const fsw_can_frame_t *f, fsw_codec_value_t *values)
{
    const codec_msg_t *m;
    fsw_status_t st = FSW_OK;
    uint64_t word;
    unsigned i;
    if (values == NULL || f == NULL) {
        return FSW_ERR_NULL;
    }
    if ((unsigned)msg >= (unsigned)FSW_CAN_MSG_COUNT) {
        return FSW_ERR_INPUT;
    }
    m = &k_msg[msg];
    memset(values, 0, sizeof(*values) * m->n_sig);
    if ((f->flags & (FSW_CAN_FRAME_EXT | FSW_CAN_FRAME_RTR | FSW_CAN_FRAME_ERR)) != FSW_CAN_FRAME_EXT
        || f->dlc != FSW_CAN_DLC || (f->id & ~(uint32_t)FSW_CAN_ID_NODE_MASK) != m->base_id) {
        return FSW_ERR_INPUT;
    }
    word = frame_word(f->data);
    for (i = 0u; i < m->n_sig; ++i) {
        if (decode_sig(&m->sig[i], word, &values[i]) != FSW_OK) {
            st = FSW_ERR_RANGE;
        }
    }
    return st;
}
"""


def gen_source(msgs: list[Msg]) -> str:
    o: list[str] = []
    w = o.append
    w("/* GENERATED by fsw/can/gen.py from fsw/can/magdrag.dbc: do not edit.")
    w(" * Regenerate with `make can-gen`. The signal tables below are the DBC; the")
    w(" * engine is the generator's template. See fsw_codec.h for the rules. */")
    w('#include "fsw_codec.h"')
    w("")
    w("#include <stddef.h>")
    w("#include <string.h>")
    w('#include "fsw_libm.h"')
    w(ENGINE.rstrip("\n"))
    w("")
    for m in msgs:
        w(f"static const codec_sig_t k_sig_{m.lower}[{len(m.signals)}] = {{")
        for s in m.signals:
            w(f"    /* {s.name} */ {{{s.start}u, {s.length}u, {1 if s.is_int else 0}u, {c_real(s.scale)}, "
              f"{c_real(s.raw_min - 1)}, {c_real(s.raw_max + 1)}, {c_i64(s.raw_min)}, {c_i64(s.raw_max)}}},")
        w("};")
    w("")
    w("static const codec_msg_t k_msg[FSW_CAN_MSG_COUNT] = {")
    for m in msgs:
        w(f"    {{FSW_CAN_ID_{m.name}, {len(m.signals)}u, {1 if m.from_harness else 0}u, k_sig_{m.lower}}},")
    w("};")
    w(ENGINE_FUNCS.rstrip("\n"))
    for m in msgs:
        n = len(m.signals)
        w("")
        w(f"fsw_status_t fsw_codec_pack_{m.lower}(const fsw_can_{m.lower}_t *m, uint8_t node_id, fsw_can_frame_t *f)")
        w("{")
        w(f"    fsw_codec_value_t v[{n}];")
        w("    if (m == NULL) {")
        w("        return FSW_ERR_NULL;")
        w("    }")
        for i, s in enumerate(m.signals):
            if s.is_int:
                w(f"    v[{i}].real = FSW_C(0.0);")
                w(f"    v[{i}].uint = (uint64_t)m->{s.name};")
            else:
                w(f"    v[{i}].real = m->{s.name};")
                w(f"    v[{i}].uint = 0u;")
        w(f"    return fsw_codec_pack({m.enum}, v, node_id, f);")
        w("}")
        w("")
        w(f"fsw_status_t fsw_codec_unpack_{m.lower}(const fsw_can_frame_t *f, fsw_can_{m.lower}_t *m)")
        w("{")
        w(f"    fsw_codec_value_t v[{n}];")
        w("    fsw_status_t st;")
        w("    if (m == NULL) {")
        w("        return FSW_ERR_NULL;")
        w("    }")
        w(f"    st = fsw_codec_unpack({m.enum}, f, v);")
        w("    if (st == FSW_ERR_NULL) {")
        w("        return st;")
        w("    }")
        for i, s in enumerate(m.signals):
            if s.is_int:
                w(f"    m->{s.name} = ({s.c_int_type})v[{i}].uint;")
            else:
                w(f"    m->{s.name} = v[{i}].real;")
        w("    return st;")
        w("}")
    return "\n".join(o) + "\n"


# ----------------------------------------------------------------------------- ICD

def fmt(x: float) -> str:
    if x == 0:
        return "0"
    if float(x).is_integer() and abs(x) < 1e12:
        return f"{int(x)}"
    return f"{x:.6g}"


def lsb_str(s: Sig) -> str:
    if s.is_int:
        return "1"
    e = math.log2(s.scale)
    if e.is_integer():
        return f"2^{int(e)} = {fmt(s.scale)}"
    return fmt(s.scale)


def gen_icd(msgs: list[Msg], db_comment: str) -> str:
    by = {m.name: m for m in msgs}
    o: list[str] = []
    w = o.append

    def sig(mn: str, sn: str) -> Sig:
        return next(s for s in by[mn].signals if s.name == sn)

    w("# Interface control document: the magdrag CAN interface")
    w("")
    w("<!-- GENERATED by fsw/can/gen.py from fsw/can/magdrag.dbc: do not edit. Regenerate with")
    w("     `make can-gen`; `make test-can` fails when this page and the DBC disagree. -->")
    w("")
    w("The one definition is [`fsw/can/magdrag.dbc`](../fsw/can/magdrag.dbc). The C codec")
    w("(`fsw/include/fsw_codec.h`, `fsw/src/fsw_codec.c`) and this page are generated from it by")
    w("`fsw/can/gen.py`; the Python harness loads the same file with cantools (`sil/can_defs.py`).")
    w("Tests hold the three together: the C codec is compared byte for byte with cantools on random")
    w("values, at the range edges and out of range (`tests/py/test_can_codec.py`).")
    w("")
    w("## Bus and identifiers")
    w("")
    w(db_comment)
    w("")
    w("| bits | field | values |")
    w("| --- | --- | --- |")
    w(f"| 28..16 | block | 0x{ID_BLOCK >> 16:X} (all magdrag frames; a deployment may move the block, one line of the DBC) |")
    w("| 15..8 | message type | see the frame list; lower = higher arbitration priority |")
    w(f"| 7..0 | node id | 0 = broadcast/harness, 1..{NODE_MAX} = satellite (1 and 2 are the pair), 255 unused |")
    w("")
    w("A node accepts harness frames whose node id is its own or 0 (the Linux port installs this as a")
    w("kernel CAN filter; a bare-metal driver as acceptance filters). Node frames carry the sender's id.")
    w("")
    w("## Frames")
    w("")
    w("| frame | id (node n) | type | from -> to | every cycle | content |")
    w("| --- | --- | --- | --- | --- | --- |")
    when = {"TICK": "yes, last", "MAG": "yes (missing = fault)", "GNSS_POS": "with GNSS_VEL",
            "GNSS_VEL": "with GNSS_POS", "REL_POS": "with REL_VEL", "REL_VEL": "with REL_POS",
            "ATT_Q": "truth mode, with ATT_RATE", "ATT_RATE": "truth mode, with ATT_Q"}
    for m in msgs:
        src, dst = ("harness", "node") if m.from_harness else ("node", "harness")
        if m.name == "TICK":
            dst, ident = "all nodes", f"0x{m.base_id:08X}"
        else:
            ident = f"0x{m.base_id:08X} + n"
        w(f"| {m.name} | {ident} | 0x{m.type_code:02X} | {src} -> {dst} | {when.get(m.name, 'yes (reply)')} | "
          f"{', '.join(s.name for s in m.signals)} |")
    n_in = sum(1 for m in msgs if m.from_harness and m.name != "TICK")
    n_out = sum(1 for m in msgs if not m.from_harness)
    w("")
    w(f"Per cycle and node: up to {n_in} sensor frames in, {n_out} frames out (DIPOLE + "
      f"{n_out - 1} telemetry); one TICK for all nodes.")
    w("")
    w("## Encoding rules (C codec and Python alike)")
    w("")
    w("- Every signal is a little-endian (Intel) integer field; physical = raw x LSB (no offsets).")
    w("- Encoding: raw = round-half-even(physical / LSB) (Python's `round`, which cantools uses).")
    w("- A value whose raw is outside the signal's range is **clamped** to the range end and reported:")
    w("  the C codec returns `FSW_ERR_RANGE` (the frame is still complete and sent), `sil/can_defs.py`")
    w("  returns the names of the clamped signals and the transports count them. NaN encodes as the")
    w("  raw value nearest 0, also reported. cantools' own `encode(strict=True)` raises instead; the")
    w("  tests compare the codec with cantools applied to the clamped value.")
    w("- Every symmetric signed range stops at -(2^(n-1) - 1): the most negative raw value is never")
    w("  sent, and a decoder receiving it reports `FSW_ERR_RANGE` (the node drops the frame, counted).")
    w("- The float build of the codec divides in single precision: for LSBs that are not powers of two")
    w("  (2.5 nT, 1/32767, 1/8191) a value within about 2e-7 relative of a rounding tie can round one LSB")
    w("  differently from cantools' double division; the double build and every power-of-two LSB match")
    w("  cantools exactly (tested).")
    w("- Unscaled signals (LSB 1: counters, the status enumerations, `faults`, `TICK.t_ms`) are integers")
    w("  end to end: `uint8_t` .. `uint64_t` in the C structs, `int` in Python, never a float.")
    w("")
    w("## Mission time")
    w("")
    tick = by["TICK"]
    t_ms, ctr = sig("TICK", "t_ms"), sig("TICK", "counter")
    years = (t_ms.raw_max + 1) / 1000 / 86400 / 365.25
    w(f"Mission time is an integer: whole milliseconds since the mission epoch (`fsw_time_ms_t`,")
    w(f"`uint64_t`, in `fsw/include/fsw_time.h`). The TICK carries {t_ms.length} bits of it (`t_ms`, up to")
    w(f"2^{t_ms.length} - 1 ms = {years:.1f} years) beside a {ctr.length}-bit cycle counter. Nothing converts it to a float:")
    w("")
    w("- Every control period the flight code accepts (`dt_s` 0.01 .. 60 s) must be a whole number of ms")
    w("  (`fsw_cycle_config_set` refuses 0.0105 s), so tick k of a run is at exactly k x period, at any k.")
    w("  The harness converts its float seconds once, `sil.can_defs.mission_time_ms`, which refuses a time")
    w("  that is not a whole ms (k x dt in double is within 6e-5 ms of one after 10 years at 10 ms).")
    w("- The cycle turns only spans into seconds: the time since the previous cycle (mode timers in")
    w("  integer ms, input ages in periods, attitude and orbit propagation), the time between two")
    w("  magnetometer samples (dB/dt), the period (EKF prediction). A span is exact in float below 2^24 ms")
    w("  (4.66 h). The guidance boundaries and the 60 s buckets are the integer division `t_ms / period`,")
    w("  done only in the cycle that leaves the period of the one before (`fsw_time_period_index`: a")
    w("  multiply and two compares otherwise, where the division is a library call on a Cortex-M).")
    w("- The field model's Earth rotation angle counts turns in 64-bit fixed point (`fsw_field.h`), so it")
    w("  keeps float precision (2e-7 rad) at any mission time.")
    w(f"- The counter is modular: the node expects (last + 1) mod 2^{ctr.length}; 2^{ctr.length} is a multiple of the")
    w("  16 and 8 bits the replies carry, so all of them wrap together. The node's own free-running")
    w("  cycle number is 32 bits (its low 16 / 8 bits go in the replies).")
    w("")
    w("With time as float seconds (the frame before this one: 32 bits of 2^-10 s, decoded into")
    w("`fsw_real_t`), consecutive 0.1 s ticks decoded to the same time from day 12.7 and 10 ms ticks from")
    w("day 1.7 (issue 13); the magnetometer filter then refused the samples as not newer, and past 48.5")
    w("days the frame's time stopped. Tests: `tests/c/test_cycle.c` (`test_long_mission_time`: 1, 30, 365,")
    w("3650 days at 10 ms / 0.1 s / 1 s; `test_time_across_wraps`; `test_bad_time_dead_reckons`;")
    w("`test_forward_jump_ages_and_timers`), `tests/c/test_modes.c` (`test_dwells_exact_at_10_ms`),")
    w("`tests/c/test_field.c` (`test_mission_time_angle_after_years`), `tests/py/test_can_node.py` (the")
    w("same over the wire, the counter wrap, time jumps).")
    w("")
    w("## Lockstep protocol")
    w("")
    w("1. Each cycle the harness sends every node its sensor frames (MAG, GNSS_POS + GNSS_VEL,")
    w("   REL_POS + REL_VEL, and in `truth` mode ATT_Q + ATT_RATE), then one TICK with the cycle")
    w("   counter (modulo 2^24) and the mission time (integer ms).")
    w("2. A node collects sensor frames until the TICK, then runs exactly one flight cycle on them and")
    w("   answers DIPOLE, TLM_STATUS, TLM_GUID, TLM_Q_TARGET, TLM_Q_EST, TLM_RATE, all carrying the tick's")
    w("   counter (low 16 bits in DIPOLE, low 8 in the TLM frames).")
    w("3. The harness waits, bounded, for every node's seven frames with that counter; a node that does not")
    w("   answer in time is a counted missed tick (its output is `None`), never a hang; late frames are")
    w("   discarded by their counter.")
    w("")
    w("Free-running mode (`fsw_node --free-run`): the node runs one cycle every `dt_s` on the monotonic")
    w("clock with the sensor frames received since the previous cycle, numbering cycles itself; TICK")
    w("frames are ignored.")
    w("")
    w("## Faults: what a node does with a bad frame")
    w("")
    w("| event | defined behaviour | counter (`fsw_node_counters_t`) | telemetry bit |")
    w("| --- | --- | --- | --- |")
    w("| dlc != 8 (or a remote frame) on one of our ids | frame dropped | bad_length | CAN_BAD_FRAME |")
    w("| id in our block for us, type unknown or not sent by the harness | frame dropped | unknown_id | CAN_BAD_FRAME |")
    w("| raw value outside a signal's range | whole frame dropped | bad_range | CAN_BAD_FRAME |")
    w("| tick counter != last + 1 (not the first tick) | cycle runs, counter resynchronised | counter_jump | CAN_COUNTER |")
    w("| tick counter == last | no cycle, no answer; sensor frames since the last tick dropped | duplicate_tick | CAN_COUNTER |")
    w("| tick counter wraps 2^24 - 1 -> 0 | the expected successor: no fault | - | - |")
    w("| tick time not after the last cycle's (duplicate, backwards), or more than 100 periods ahead, or beyond 2^40 - 1 ms | cycle runs on the dead-reckoned time (last + one period); a source consistent for 10 ticks is adopted (magnetometer filter restarted) | time_faults | TIME (bit 16) |")
    w("| tick time 1 .. 100 periods ahead (lost ticks) | accepted: timers and input ages advance by the time that passed | - | - |")
    w("| MAG counter != tick counter (low 8 bits) | sample dropped (stale) | stale_sensor | CAN_COUNTER |")
    w("| MAG missing at a tick, or half of a pair (POS without VEL, Q without RATE) | pair dropped, cycle runs without it | missing_sensor | CAN_MISSING |")
    w("| same sensor frame twice before a tick | the later one is used | duplicate_sensor | - |")
    w("| MAG status INVALID | sample not used (mag_new false) | sensor_invalid | - |")
    w("| frame for another node, 11-bit id, other block | ignored | ignored | - |")
    w("| a telemetry value outside its range | clamped, still sent | tx_clamped | - |")
    w("| a dipole command beyond the torquer's hard limit (`FSW_HW_TORQUER_MAX_*_AM2`, fsw/port/hw/fsw_hw.h) | clamped per axis to it, still sent | act_limited (also TLM_RATE act_limit_count, mod 256) | ACT_LIMIT (bit 17) |")
    w("")
    w("The CAN telemetry bits are OR-ed into `faults` of the cycle that follows the event, TIME and")
    w("ACT_LIMIT into that of the cycle itself; the counters are cumulative (printed by `fsw_node` at")
    w("exit, returned by `Transport.stats()`).")
    w("")
    w("## Derived resolutions")
    w("")
    w("Computed by the generator from the DBC scales (omega = sqrt(mu / (R_E + 340 km)^3) = "
      f"{OMEGA_340KM_RAD_S:.4e} rad/s):")
    w("")
    vx, z = sig("REL_VEL", "rel_vx_m_s"), sig("REL_POS", "rel_z_m")
    c1_lsb = vx.scale / OMEGA_340KM_RAD_S + 2 * z.scale
    w(f"- C1 = xdot/omega + 2z: one LSB of xdot is {100 * vx.scale / OMEGA_340KM_RAD_S:.2f} cm of C1, one LSB of z "
      f"{100 * 2 * z.scale:.2f} cm; together {100 * c1_lsb:.2f} cm, so the worst-case quantisation error of C1 "
      f"is {100 * c1_lsb / 2:.2f} cm (requirement < 5 cm).")
    b = sig("MAG", "b_x_T")
    w(f"- Magnetometer LSB {b.scale * 1e9:g} nT: quantisation {b.scale / math.sqrt(12) * 1e9:.2f} nT rms against "
      "the 300 nT noise sigma of Table 1.")
    q = sig("ATT_Q", "q_x")
    w(f"- Attitude quaternion LSB {q.scale:.3e}: at most ~{2 * q.scale:.1e} rad ({math.degrees(2 * q.scale):.4f} deg) "
      "per axis.")
    d = sig("DIPOLE", "m_x_Am2")
    w(f"- Dipole LSB {d.scale:.3e} A m2 = {d.scale / 0.3:.1e} of m_max = 0.3 A m2; range +-{d.phys_max:.5f} A m2, above")
    w("  the torquers' hard limit of 0.3 A m2 per axis, so the frame never clamps a command the flight code let out.")
    w("")
    w("## Signals")
    for m in msgs:
        src, dst = ("harness", "node") if m.from_harness else ("node", "harness")
        w("")
        w(f"### {m.name} (0x{m.base_id:08X}, {src} -> {dst})")
        w("")
        w(m.comment)
        w("")
        w("| signal | bits | type | unit | LSB | range | why |")
        w("| --- | --- | --- | --- | --- | --- | --- |")
        for s in m.signals:
            typ = ("int" if s.signed else "uint") + str(s.length)
            if s.choices:
                why = s.comment + " Values: " + ", ".join(f"{k} = {v}" for k, v in sorted(s.choices.items())) + "."
            else:
                why = s.comment
            rng = f"{s.raw_min} .. {s.raw_max}" if s.is_int else f"{fmt(s.phys_min)} .. {fmt(s.phys_max)}"
            w(f"| {s.name} | {s.start}..{s.start + s.length - 1} | {typ} | {s.unit or '-'} | {lsb_str(s)} | {rng} | {why} |")
    w("")
    return "\n".join(o)


def outputs() -> dict[Path, str]:
    msgs, db_comment = load()
    return {OUT_H: gen_header(msgs), OUT_C: gen_source(msgs), OUT_ICD: gen_icd(msgs, db_comment)}


def main(argv: list[str] | None = None) -> int:
    check = check_mode(argv, __doc__)
    try:
        out = outputs()
    except DbcError as e:
        print(f"gen.py: {e}", file=sys.stderr)
        return 2
    return sync(out, ROOT, check, "fsw/can/gen.py", str(DBC_PATH.relative_to(ROOT)), "can-gen")


if __name__ == "__main__":
    sys.exit(main())
