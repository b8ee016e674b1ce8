"""The magdrag CAN interface for Python: fsw/can/magdrag.dbc, loaded with cantools.

The DBC is the one definition (docs/icd.md is generated from it, and so is the C
codec). This module loads it with cantools and derives from cantools' own signal
objects a fast packer per message, because the SIL exchanges ~25 frames per
control cycle and cantools' general-purpose encode/decode cost ~20 us a frame.
The fast path follows the same rules as the C codec and as cantools:

    raw = round(value / LSB)            # Python's round: half to even, as cantools
    raw outside [raw_min, raw_max]  ->  clamped, the signal's name reported
    NaN                             ->  the raw value nearest 0, reported

and tests/py/test_can_codec.py holds it byte for byte to `cantools` (in range it
equals `Message.encode(strict=True)`; out of range it equals cantools encoding
the clamped value, where cantools itself would raise).

    defs = load_defs()
    mag = defs.messages["MAG"]
    data, clamped = mag.encode((bx, by, bz, 0, counter & 0xFF))
    values, bad = mag.decode(data)
    mag.frame_id(node=1)            # 0x01AD2001
"""
from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cantools

from sil import _fsw_abi as abi

DBC_PATH = Path(__file__).resolve().parents[1] / "fsw" / "can" / "magdrag.dbc"

# Identifier layout: fsw_codec.h's (generated from this DBC), through sil/_fsw_abi.py.
ID_BLOCK = abi.FSW_CAN_ID_BLOCK
ID_BLOCK_MASK = abi.FSW_CAN_ID_BLOCK_MASK
TYPE_SHIFT = abi.FSW_CAN_ID_TYPE_SHIFT
TYPE_MASK = abi.FSW_CAN_ID_TYPE_MASK
NODE_MASK = abi.FSW_CAN_ID_NODE_MASK
NODE_MAX = abi.FSW_CAN_NODE_MAX
FRAME_ID_MASK = 0x1FFFFFFF & ~NODE_MASK  # for cantools lookups of any node's frame
DLC = abi.FSW_CAN_DLC


@dataclass(frozen=True)
class SignalDef:
    name: str
    start: int
    length: int
    signed: bool
    is_int: bool      # unscaled integer (value = raw)
    scale: float      # LSB
    raw_min: int
    raw_max: int
    unit: str

    @property
    def minimum(self) -> float:
        return self.raw_min * self.scale

    @property
    def maximum(self) -> float:
        return self.raw_max * self.scale

    @property
    def nan_raw(self) -> int:
        return min(max(0, self.raw_min), self.raw_max)


@dataclass(frozen=True)
class MessageDef:
    name: str
    base_id: int
    type_code: int
    from_harness: bool
    signals: tuple[SignalDef, ...]
    cantools_message: Any = field(repr=False, compare=False)
    _enc: tuple[tuple[Any, ...], ...] = field(repr=False, compare=False, default=())
    _dec: tuple[tuple[Any, ...], ...] = field(repr=False, compare=False, default=())

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.signals)

    def frame_id(self, node: int) -> int:
        if not 0 <= node <= NODE_MAX:
            raise ValueError(f"node id must be 0..{NODE_MAX}, got {node}")
        return self.base_id | node

    def encode(self, values: Sequence[float]) -> tuple[bytes, tuple[str, ...]]:
        """8 data bytes for `values` (one per signal, DBC order) and the names of clamped signals."""
        if len(values) != len(self._enc):
            raise ValueError(f"{self.name}: {len(self._enc)} values needed ({', '.join(self.names)}), "
                             f"got {len(values)}")
        word = 0
        clamped: tuple[str, ...] = ()
        for (start, mask, scale, rmin, rmax, lo_out, hi_out, nan_raw, name), v in zip(self._enc, values):
            q = v / scale
            if q >= hi_out:
                raw = rmax
                clamped += (name,)
            elif q <= lo_out:
                raw = rmin
                clamped += (name,)
            elif q != q:
                raw = nan_raw
                clamped += (name,)
            else:
                raw = round(q)
                if raw > rmax:
                    raw = rmax
                    clamped += (name,)
                elif raw < rmin:
                    raw = rmin
                    clamped += (name,)
            word |= (raw & mask) << start
        return word.to_bytes(8, "little"), clamped

    def decode(self, data: bytes | bytearray) -> tuple[list[float | int], tuple[str, ...]]:
        """Values (DBC order) of 8 data bytes, and the names of signals whose raw value was out of range
        (clamped to the range, as the C codec does)."""
        if len(data) != DLC:
            raise ValueError(f"{self.name}: {DLC} data bytes needed, got {len(data)}")
        word = int.from_bytes(data, "little")
        out: list[float | int] = []
        bad: tuple[str, ...] = ()
        for start, mask, sign, scale, rmin, rmax, is_int, name in self._dec:
            raw = (word >> start) & mask
            if raw & sign:
                raw -= mask + 1
            if raw > rmax:
                raw = rmax
                bad += (name,)
            elif raw < rmin:
                raw = rmin
                bad += (name,)
            out.append(raw if is_int else raw * scale)
        return out, bad

    def encode_dict(self, values: dict[str, float]) -> tuple[bytes, tuple[str, ...]]:
        missing = [n for n in self.names if n not in values]
        extra = [k for k in values if k not in self.names]
        if missing or extra:
            raise ValueError(f"{self.name}: missing signals {missing}, unknown signals {extra}")
        return self.encode([values[n] for n in self.names])

    def decode_dict(self, data: bytes | bytearray) -> tuple[dict[str, float | int], tuple[str, ...]]:
        vals, bad = self.decode(data)
        return dict(zip(self.names, vals)), bad


@dataclass(frozen=True)
class CanDefs:
    db: Any                                    # cantools Database (frame_id_mask ignores the node bits)
    messages: dict[str, MessageDef]
    by_type: dict[int, MessageDef]

    def lookup(self, arbitration_id: int, is_extended: bool = True) -> tuple[MessageDef | None, int]:
        """(message, node id) of a frame; message None when the id is not one of ours."""
        if not is_extended or (arbitration_id & ID_BLOCK_MASK) != ID_BLOCK:
            return None, arbitration_id & NODE_MASK
        return self.by_type.get((arbitration_id >> TYPE_SHIFT) & TYPE_MASK), arbitration_id & NODE_MASK


def _signal_def(msg_name: str, s: Any) -> SignalDef:
    where = f"{DBC_PATH.name} {msg_name}.{s.name}"
    if s.byte_order != "little_endian" or s.is_float or s.offset != 0:
        raise ValueError(f"{where}: only little-endian integer signals with offset 0 are supported")
    scale = float(s.scale)
    raw_min, raw_max = round(s.minimum / scale), round(s.maximum / scale)
    return SignalDef(s.name, s.start, s.length, bool(s.is_signed), scale == 1.0, scale, raw_min, raw_max,
                     s.unit or "")


def _message_def(m: Any) -> MessageDef:
    sigs = tuple(_signal_def(m.name, s) for s in m.signals)
    enc = tuple((s.start, (1 << s.length) - 1, s.scale, s.raw_min, s.raw_max, s.raw_min - 1, s.raw_max + 1,
                 s.nan_raw, s.name) for s in sigs)
    dec = tuple((s.start, (1 << s.length) - 1, (1 << (s.length - 1)) if s.signed else 0, s.scale,
                 s.raw_min, s.raw_max, s.is_int, s.name) for s in sigs)
    if (m.frame_id & ID_BLOCK_MASK) != ID_BLOCK or m.frame_id & NODE_MASK or not m.is_extended_frame:
        raise ValueError(f"{DBC_PATH.name} {m.name}: id 0x{m.frame_id:08X} is not a node-0 id of block "
                         f"0x{ID_BLOCK:08X}")
    return MessageDef(m.name, m.frame_id, (m.frame_id >> TYPE_SHIFT) & TYPE_MASK, "HARNESS" in m.senders,
                      sigs, m, enc, dec)


@functools.lru_cache(maxsize=4)
def load_defs(path: Path = DBC_PATH) -> CanDefs:
    """The interface, loaded once per path (immutable; shared by every transport)."""
    db = cantools.database.load_file(str(path), frame_id_mask=FRAME_ID_MASK)
    msgs = {m.name: _message_def(m) for m in db.messages}
    return CanDefs(db, msgs, {m.type_code: m for m in msgs.values()})


MS_PER_S = 1000


def mission_time_ms(t_s: float | int) -> int:
    """The integer mission time of TICK.t_ms (whole milliseconds since the epoch) for t_s seconds.

    The harness keeps time as k * dt in float seconds; this is the one place it becomes the
    integer the flight code runs on. t_s must be a whole number of milliseconds (k * dt for any
    period the flight code accepts is, to double rounding: 6e-5 ms after 10 years at 10 ms), else
    ValueError: a fraction would be rounded away silently and the node's times would not be k * dt."""
    if type(t_s) is not float:                   # (a float, the usual case, skips the ABC checks)
        if isinstance(t_s, bool) or not isinstance(t_s, numbers.Real):
            raise ValueError(f"mission time must be a number of seconds, got {t_s!r}")
    if type(t_s) is not float and isinstance(t_s, numbers.Integral):
        if t_s < 0:
            raise ValueError(f"mission time must be >= 0, got {t_s!r} s")
        return int(t_s) * MS_PER_S
    if not math.isfinite(t_s) or t_s < 0:
        raise ValueError(f"mission time must be finite and >= 0, got {t_s!r} s")
    q = float(t_s) * MS_PER_S
    t_ms = round(q)
    if abs(q - t_ms) > 1e-3:
        raise ValueError(f"mission time {t_s!r} s is not a whole number of milliseconds")
    return t_ms


def clamp_for_cantools(sig: SignalDef, value: float) -> float:
    """The value cantools must be given to produce what the fast path sends for `value`
    (the clamped physical value; used by the tests and by anyone cross-checking a log)."""
    if isinstance(value, float) and math.isnan(value):
        return sig.nan_raw * sig.scale
    return min(max(value, sig.minimum), sig.maximum)
