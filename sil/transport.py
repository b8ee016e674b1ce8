"""Harness transports: how the SIL talks CAN to one flight node per satellite.

    with open_transport("inproc", node_configs, log_path) as tr:      # or "vcan"
        outs = tr.exchange(counter, t_s, [NodeInputs(...), NodeInputs(...)])

Both kinds speak the frames of fsw/can/magdrag.dbc (docs/icd.md) in the lockstep
protocol: each exchange sends every node its sensor frames, then one TICK, and
waits for every node's DIPOLE + five TLM frames carrying that counter.

- "vcan": python-can `socketcan` on a real SocketCAN interface (vcan0), one
  `build/can/fsw_node` process per satellite, started, watched and always
  reaped; `candump vcan0` shows the traffic (docs/can-tools.md). A node process
  that dies raises NodeDied naming the node, its exit status and its last output.
- "inproc": the same flight code as a shared object (build/can/libfsw_inproc.so,
  ctypes); frames travel over python-can's `virtual` bus between the harness
  side and the node side, which hands them to the library in one call per node
  and cycle. Single-threaded and deterministic: log timestamps are mission time.

Every run writes the frames the harness sent (T) and received (R) to log_path in
candump -L format with python-can's CanutilsLogWriter.

stats() = {"tx", "rx", "bad", "missed_ticks", "late", "clamped", "nodes", "transport"} (+ "exit_codes"
for vcan); "nodes" holds each node's fsw_node counters: live for inproc, after close() for vcan (the
process prints them at exit). One vcan transport per interface at a time: node ids would collide.
"""
from __future__ import annotations

import ctypes
import math
import os
import signal
import struct
import subprocess
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import numpy as np
from can.interfaces.virtual import VirtualBus

from sil.can_defs import ID_BLOCK, ID_BLOCK_MASK, NODE_MASK, CanDefs, load_defs, mission_time_ms

ROOT = Path(__file__).resolve().parents[1]
BUILD_CAN = ROOT / "build" / "can"
INPROC_LIB = BUILD_CAN / "libfsw_inproc.so"
INPROC_LIB_DOUBLE = BUILD_CAN / "libfsw_inproc_double.so"
NODE_EXE = BUILD_CAN / "fsw_node"

FSW_OK, FSW_ERR_NULL, FSW_ERR_CONFIG, FSW_ERR_INPUT = 0, -1, -2, -3
FSW_ERR_STALE, FSW_ERR_NOT_READY, FSW_ERR_NUMERIC, FSW_ERR_RANGE = -4, -5, -6, -7
FRAME_EXT, FRAME_RTR, FRAME_ERR = 0x01, 0x02, 0x04
REPLY_TYPES = ("DIPOLE", "TLM_STATUS", "TLM_GUID", "TLM_Q_TARGET", "TLM_Q_EST", "TLM_RATE")
# A babbling node's flood per 1 s cycle as the harness sees it (a fraction of what a 1 Mbit/s bus carries:
# the effect that matters, starvation of every lower-priority identifier, is modelled by arbitration).
BABBLE_FRAMES_PER_CYCLE = 500


# ====================================================================== public data
@dataclass
class NodeInputs:
    """One node's sensor data for one cycle (SI units; frames in sat 1's orbital frame where noted)."""
    mag_body_T: np.ndarray            # (3,) magnetometer, body axes
    mag_new: bool                     # False: no MAG frame this cycle (the node counts it missing)
    r_eci_m: np.ndarray               # (3,) own GNSS position, ECI
    v_eci_m_s: np.ndarray             # (3,) own GNSS velocity, ECI
    gnss_new: bool                    # False: no GNSS frames this cycle
    rel_pos_m: np.ndarray             # (3,) sat 2 - sat 1, sat 1's orbital frame
    rel_vel_m_s: np.ndarray           # (3,)
    rel_new: bool
    q_body_orb: np.ndarray | None = None            # (4,) x, y, z, w; None = no attitude frames
    rate_body_orb_rad_s: np.ndarray | None = None   # (3,) Omega, body axes; None = no attitude frames


@dataclass
class NodeOutputs:
    """One node's answer to one tick, decoded from its DIPOLE + TLM frames."""
    counter: int
    dipole_Am2: np.ndarray            # (3,)
    mode: int                         # fsw_mode_t
    faults: int                       # FSW_FAULT_* bits 0..15
    q_target_orb: np.ndarray          # (4,)
    q_est_orb: np.ndarray             # (4,)
    rate_est_rad_s: np.ndarray        # (3,)
    alpha_req_rad: float
    alpha_est_rad: float
    c1_m: float
    u_req_m_s2: float
    ekf_status: int
    ekf_sigma_att_rad: float
    act_limit_count: int = 0          # cycles with a dipole clamped to the torquer's hard limit, mod 256


class TransportError(RuntimeError):
    """The transport cannot run (no interface, not built, bad configuration, bus failure)."""


class NodeDied(TransportError):
    """A node process exited while the run needed it."""


# ====================================================================== frames <-> values (shared)
def _floats(a: Any, n: int, name: str) -> list[float]:
    v = a.tolist() if isinstance(a, np.ndarray) else [float(x) for x in a]
    if len(v) != n:
        raise ValueError(f"NodeInputs.{name}: {n} values needed, got {len(v)}")
    return v


class _Frames:
    """NodeInputs -> sensor frames, reply frames -> NodeOutputs, with the fast packers of
    sil/can_defs.py (tested equal to cantools)."""

    def __init__(self, defs: CanDefs) -> None:
        m = defs.messages
        self.defs = defs
        self.mag, self.gpos, self.gvel = m["MAG"], m["GNSS_POS"], m["GNSS_VEL"]
        self.rpos, self.rvel, self.attq, self.attw = m["REL_POS"], m["REL_VEL"], m["ATT_Q"], m["ATT_RATE"]
        self.tick = m["TICK"]
        self.tick_counter_mod = self.tick.signals[0].raw_max + 1   # TICK.counter wraps (2^24)
        self.tick_t_max_ms = self.tick.signals[1].raw_max
        self.reply = [m[n] for n in REPLY_TYPES]
        self.reply_index = {m[n].type_code: i for i, n in enumerate(REPLY_TYPES)}
        self.clamped: dict[str, int] = {}

    def _enc(self, msg: Any, node: int, values: list[float], out: list[tuple[int, bytes]]) -> None:
        data, clamped = msg.encode(values)
        if clamped:
            for name in clamped:
                key = f"{msg.name}.{name}"
                self.clamped[key] = self.clamped.get(key, 0) + 1
        out.append((msg.base_id | node, data))

    def inputs(self, node: int, counter: int, inp: NodeInputs, out: list[tuple[int, bytes]]) -> None:
        if inp.mag_new:
            b = _floats(inp.mag_body_T, 3, "mag_body_T")
            b += (0, counter & 0xFF)
            self._enc(self.mag, node, b, out)
        if inp.gnss_new:
            self._enc(self.gpos, node, _floats(inp.r_eci_m, 3, "r_eci_m"), out)
            self._enc(self.gvel, node, _floats(inp.v_eci_m_s, 3, "v_eci_m_s"), out)
        if inp.rel_new:
            self._enc(self.rpos, node, _floats(inp.rel_pos_m, 3, "rel_pos_m"), out)
            self._enc(self.rvel, node, _floats(inp.rel_vel_m_s, 3, "rel_vel_m_s"), out)
        if inp.q_body_orb is not None or inp.rate_body_orb_rad_s is not None:
            if inp.q_body_orb is None or inp.rate_body_orb_rad_s is None:
                raise ValueError("q_body_orb and rate_body_orb_rad_s go together: give both or neither")
            self._enc(self.attq, node, _floats(inp.q_body_orb, 4, "q_body_orb"), out)
            self._enc(self.attw, node, _floats(inp.rate_body_orb_rad_s, 3, "rate_body_orb_rad_s"), out)

    def dipole_id(self, node: int) -> int:
        """A node's highest-priority reply identifier (what a babbling node floods)."""
        return int(self.reply[0].base_id | node)

    def tick_values(self, counter: int, t_s: float) -> list[int]:
        """TICK's signal values for cycle `counter` (any int >= 0: the frame carries it modulo 2^24, the
        node expects the wrap) at mission time t_s seconds (sent as integer ms, sil.can_defs.mission_time_ms)."""
        if counter < 0:
            raise ValueError(f"counter must be >= 0, got {counter}")
        t_ms = mission_time_ms(t_s)
        if t_ms > self.tick_t_max_ms:
            raise ValueError(f"mission time {t_s!r} s is beyond TICK.t_ms ({self.tick_t_max_ms} ms)")
        return [counter % self.tick_counter_mod, t_ms]

    def tick_frame(self, counter: int, t_s: float, out: list[tuple[int, bytes]]) -> None:
        """The TICK frame of tick_values(counter, t_s), appended to out."""
        self._enc(self.tick, 0, self.tick_values(counter, t_s), out)

    def outputs(self, counter: int, parts: list[list[Any]]) -> NodeOutputs:
        d, st, g, qt, qe, w = parts
        return NodeOutputs(counter=counter, dipole_Am2=np.array(d[0:3]), mode=st[1], faults=st[3],
                           q_target_orb=np.array(qt[1:5]), q_est_orb=np.array(qe[1:5]),
                           rate_est_rad_s=np.array(w[1:4]), alpha_req_rad=st[4], alpha_est_rad=st[5],
                           c1_m=g[1], u_req_m_s2=g[2], ekf_status=st[2], ekf_sigma_att_rad=g[3],
                           act_limit_count=w[4])


class _Collector:
    """Assembles each node's six reply frames for one counter."""

    def __init__(self, frames: _Frames, n_nodes: int, counter: int) -> None:
        self.f = frames
        self.n = n_nodes
        self.counter = counter
        self.c16, self.c8 = counter & 0xFFFF, counter & 0xFF
        self.parts: list[list[Any]] = [[None] * 6 for _ in range(n_nodes)]
        self.missing = [6] * n_nodes
        self.pending = n_nodes
        self.bad = 0      # undecodable, out of range, not a reply, unknown node, repeated
        self.late = 0     # a reply frame carrying another counter (an earlier tick's straggler)
        self.partial = 0  # replies used from their DIPOLE alone (telemetry lost)

    def add(self, arbitration_id: int, is_extended: bool, data: bytes | bytearray) -> None:
        node = arbitration_id & NODE_MASK
        idx = self.f.reply_index.get((arbitration_id >> 4) & 0xFF) if (
            is_extended and (arbitration_id & ID_BLOCK_MASK) == ID_BLOCK) else None
        if idx is None or not 1 <= node <= self.n or len(data) != 8:
            self.bad += 1
            return
        vals, out_of_range = self.f.reply[idx].decode(data)
        if out_of_range:
            self.bad += 1
            return
        counter_ok = vals[3] == self.c16 if idx == 0 else vals[0] == self.c8
        if not counter_ok:
            self.late += 1
            return
        slot = self.parts[node - 1]
        if slot[idx] is not None:
            self.bad += 1
            return
        slot[idx] = vals
        self.missing[node - 1] -= 1
        if self.missing[node - 1] == 0:
            self.pending -= 1

    def result(self) -> list[NodeOutputs | None]:
        """Each node's outputs: complete, or from its DIPOLE alone when telemetry frames were lost (the
        command is what the torquers need; the missing telemetry reads NaN), or None without a DIPOLE."""
        out: list[NodeOutputs | None] = []
        for p, m in zip(self.parts, self.missing):
            if m == 0:
                out.append(self.f.outputs(self.counter, p))
            elif p[0] is not None:
                self.partial += 1
                out.append(self.f.outputs(self.counter, [v if v is not None else
                                                         [math.nan] * len(self.f.reply[i].signals)
                                                         for i, v in enumerate(p)]))
            else:
                out.append(None)
        return out


def _accepts(node: int, arbitration_id: int, is_extended: bool) -> bool:
    """The node's acceptance filter: what the Linux port installs in the kernel (fsw/port/socketcan.c)."""
    return (is_extended and (arbitration_id & ID_BLOCK_MASK) == ID_BLOCK
            and (arbitration_id & NODE_MASK) in (0, node))


# ====================================================================== the shared object
class CanFrame(ctypes.Structure):
    """fsw_can_frame_t (fsw_codec.h)."""
    _fields_ = [("id", ctypes.c_uint32), ("dlc", ctypes.c_uint8), ("flags", ctypes.c_uint8),
                ("data", ctypes.c_uint8 * 8)]


FRAME_SIZE = ctypes.sizeof(CanFrame)
FRAME_STRUCT = struct.Struct("<IBB8s2x")   # the same layout, for pack_into / iter_unpack
assert FRAME_STRUCT.size == FRAME_SIZE

# The harness's bus of fsw/port/fsw_inproc.h (its FSW_INPROC_BUS_* capacities).
BUS_NODES_MAX, BUS_TX_MAX, BUS_VALUES_MAX, BUS_NODE_TX_MAX = 15, 128, 1024, 64
BUS_REPLY_VALUES_MAX, BUS_LINE_MAX = 64, 80
BUS_FRAMES_MAX = BUS_TX_MAX + BUS_NODES_MAX * BUS_NODE_TX_MAX
BUS_NO_COUNTER, BUS_NOT_A_REPLY = 0xFF, 0xFF


class BusSignal(ctypes.Structure):
    """fsw_inproc_signal_t."""
    _fields_ = [("scale", ctypes.c_double), ("raw_min", ctypes.c_int64), ("raw_max", ctypes.c_int64),
                ("nan_raw", ctypes.c_int64), ("start", ctypes.c_uint8), ("length", ctypes.c_uint8),
                ("is_signed", ctypes.c_uint8), ("is_int", ctypes.c_uint8), ("pad", ctypes.c_uint8 * 4)]


class BusMessage(ctypes.Structure):
    """fsw_inproc_message_t."""
    _fields_ = [("base_id", ctypes.c_uint32), ("first_signal", ctypes.c_uint8), ("n_signals", ctypes.c_uint8),
                ("counter_signal", ctypes.c_uint8), ("reply_slot", ctypes.c_uint8)]


class BusCycle(ctypes.Structure):
    """fsw_inproc_cycle_t."""
    _fields_ = [("counter", ctypes.c_uint64), ("log_t_s", ctypes.c_double), ("n_tx", ctypes.c_uint32),
                ("log", ctypes.c_uint32), ("timing", ctypes.c_uint32), ("tx_msg", ctypes.c_uint8 * BUS_TX_MAX),
                ("tx_node", ctypes.c_uint8 * BUS_TX_MAX), ("values", ctypes.c_double * BUS_VALUES_MAX),
                ("n_frames_tx", ctypes.c_uint32), ("n_frames_rx", ctypes.c_uint32), ("nominal", ctypes.c_uint32),
                ("log_len", ctypes.c_uint32), ("node_ns", ctypes.c_uint64), ("frames", CanFrame * BUS_FRAMES_MAX),
                ("reply_values", ctypes.c_double * (BUS_NODES_MAX * BUS_REPLY_VALUES_MAX)),
                ("log_text", ctypes.c_char * (BUS_FRAMES_MAX * BUS_LINE_MAX))]


class FswLib:
    """ctypes binding of a shared object built from the flight code (mk/can.mk):
    libfsw_codec*.so (codec only) or libfsw_inproc*.so (codec + node + in-process port)."""

    def __init__(self, path: Path | str) -> None:
        path = Path(path)
        if not path.exists():
            raise TransportError(f"{path} is not built: run `make can`")
        self.path = path
        self.lib = ctypes.CDLL(str(path))
        L = self.lib
        L.fsw_codec_real_bytes.restype = ctypes.c_uint8
        nbytes = int(L.fsw_codec_real_bytes())
        if nbytes not in (4, 8):
            raise TransportError(f"{path}: fsw_real_t of {nbytes} bytes")
        self.real = ctypes.c_double if nbytes == 8 else ctypes.c_float

        class Value(ctypes.Structure):
            _fields_ = [("real", self.real), ("uint", ctypes.c_uint64)]
        self.Value = Value
        P = ctypes.POINTER
        L.fsw_codec_pack.argtypes = [ctypes.c_int, P(Value), ctypes.c_uint8, P(CanFrame)]
        L.fsw_codec_pack.restype = ctypes.c_int
        L.fsw_codec_unpack.argtypes = [ctypes.c_int, P(CanFrame), P(Value)]
        L.fsw_codec_unpack.restype = ctypes.c_int
        L.fsw_codec_classify.argtypes = [P(CanFrame), P(ctypes.c_int)]
        L.fsw_codec_classify.restype = ctypes.c_int
        L.fsw_codec_id.argtypes = [ctypes.c_int, ctypes.c_uint8]
        L.fsw_codec_id.restype = ctypes.c_uint32
        L.fsw_codec_signal_count.argtypes = [ctypes.c_int]
        L.fsw_codec_signal_count.restype = ctypes.c_uint8
        self.has_node = hasattr(L, "fsw_inproc_create")
        if self.has_node:
            vp, u32, buf = ctypes.c_void_p, ctypes.c_uint32, ctypes.c_char_p
            L.fsw_inproc_create.argtypes = [ctypes.c_uint8, u32, u32, P(ctypes.c_char_p), P(ctypes.c_double),
                                            buf, u32]
            L.fsw_inproc_create.restype = vp
            L.fsw_inproc_destroy.argtypes = [vp]
            L.fsw_inproc_destroy.restype = None
            # frames as raw buffers: the harness packs them with FRAME_STRUCT
            L.fsw_inproc_push.argtypes = [vp, ctypes.c_void_p, u32]
            L.fsw_inproc_push.restype = u32
            L.fsw_inproc_run.argtypes = [vp]
            L.fsw_inproc_run.restype = u32
            L.fsw_inproc_run_cycle.argtypes = [vp, ctypes.c_uint64]
            L.fsw_inproc_run_cycle.restype = ctypes.c_int
            L.fsw_inproc_pop.argtypes = [vp, ctypes.c_void_p, u32]
            L.fsw_inproc_pop.restype = u32
            L.fsw_inproc_exchange.argtypes = [vp, ctypes.c_void_p, u32, ctypes.c_void_p, u32]
            L.fsw_inproc_exchange.restype = u32
            L.fsw_inproc_n_counters.restype = u32
            L.fsw_inproc_counter_name.argtypes = [u32]
            L.fsw_inproc_counter_name.restype = ctypes.c_char_p
            L.fsw_inproc_counters.argtypes = [vp, P(u32), u32]
            L.fsw_inproc_counters.restype = u32
            n = int(L.fsw_inproc_n_counters())
            self.counter_names = tuple(L.fsw_inproc_counter_name(i).decode() for i in range(n))
            L.fsw_inproc_bus_create.argtypes = [P(BusSignal), u32, P(BusMessage), u32, u32, ctypes.c_char_p,
                                                buf, u32]
            L.fsw_inproc_bus_create.restype = vp
            L.fsw_inproc_bus_destroy.argtypes = [vp]
            L.fsw_inproc_bus_destroy.restype = None
            L.fsw_inproc_bus_cycle.argtypes = [vp, vp, u32, vp]
            L.fsw_inproc_bus_cycle.restype = ctypes.c_int
            L.fsw_inproc_bus_clamped.argtypes = [vp, P(ctypes.c_uint64), P(ctypes.c_uint64), u32]
            L.fsw_inproc_bus_clamped.restype = u32
            L.fsw_inproc_bus_abi_size.restype = u32
            if int(L.fsw_inproc_bus_abi_size()) != ctypes.sizeof(BusCycle):
                raise TransportError(f"{path}: fsw_inproc_cycle_t is {int(L.fsw_inproc_bus_abi_size())} bytes, "
                                     f"sil/transport.py declares {ctypes.sizeof(BusCycle)}: rebuild (`make can`)")


class InprocNode:
    """One flight node inside this process (the ctypes handle of fsw_inproc_create)."""

    RX_MAX = 64

    def __init__(self, lib: FswLib, node_id: int, config: dict[str, float], free_run: bool = False) -> None:
        if not lib.has_node:
            raise TransportError(f"{lib.path} has no node (fsw_inproc_*): use libfsw_inproc.so")
        self.lib = lib
        self.node_id = node_id
        keys = list(config)
        for k, v in config.items():
            if not isinstance(k, str) or isinstance(v, bool) or not isinstance(v, (int, float)):
                raise TransportError(f"node {node_id} config: {k!r} = {v!r}: keys are names, values numbers")
        ckeys = (ctypes.c_char_p * max(1, len(keys)))(*[k.encode() for k in keys])
        cvals = (ctypes.c_double * max(1, len(keys)))(*[float(config[k]) for k in keys])
        err = ctypes.create_string_buffer(512)
        h = lib.lib.fsw_inproc_create(node_id, 1 if free_run else 0, len(keys), ckeys, cvals, err, len(err))
        if not h:
            raise TransportError(f"node {node_id}: {err.value.decode()}")
        self.h = ctypes.c_void_p(h)
        self._out = ctypes.create_string_buffer(FRAME_SIZE * self.RX_MAX)
        self._counts = (ctypes.c_uint32 * len(lib.counter_names))()

    def exchange(self, frames: bytes, n: int) -> list[tuple[int, bytes]]:
        """Pushes n packed frames, runs them, returns the (id, data) frames the node sent."""
        k = self.lib.lib.fsw_inproc_exchange(self.h, frames, n, self._out, self.RX_MAX)
        return [(i, d) for i, _dlc, _fl, d in FRAME_STRUCT.iter_unpack(self._out.raw[:k * FRAME_SIZE])]

    def push(self, frames: list[tuple[int, int, int, bytes]]) -> int:
        """(id, dlc, flags, data) frames, for tests that need odd shapes."""
        buf = bytearray(FRAME_SIZE * len(frames))
        for j, (i, dlc, fl, d) in enumerate(frames):
            FRAME_STRUCT.pack_into(buf, j * FRAME_SIZE, i, dlc, fl, bytes(d).ljust(8, b"\0")[:8])
        return int(self.lib.lib.fsw_inproc_push(self.h, bytes(buf), len(frames)))

    def run(self) -> int:
        return int(self.lib.lib.fsw_inproc_run(self.h))

    def run_cycle(self, t_s: float) -> int:
        """Free-running node: one cycle at mission time t_s seconds (whole ms)."""
        return int(self.lib.lib.fsw_inproc_run_cycle(self.h, mission_time_ms(t_s)))

    def pop(self) -> list[tuple[int, bytes]]:
        k = self.lib.lib.fsw_inproc_pop(self.h, self._out, self.RX_MAX)
        return [(i, d) for i, _dlc, _fl, d in FRAME_STRUCT.iter_unpack(self._out.raw[:k * FRAME_SIZE])]

    def counters(self) -> dict[str, int]:
        n = self.lib.lib.fsw_inproc_counters(self.h, self._counts, len(self._counts))
        return {self.lib.counter_names[i]: int(self._counts[i]) for i in range(n)}

    def close(self) -> None:
        if self.h:
            self.lib.lib.fsw_inproc_destroy(self.h)
            self.h = ctypes.c_void_p(None)


# ====================================================================== the in-library bus
def _vec(a: Any, n: int, name: str) -> Any:
    """A sensor vector as given, after the length check of _floats (numpy copies it into place)."""
    if len(a) != n:
        raise ValueError(f"NodeInputs.{name}: {n} values needed, got {len(a)}")
    return a


class _DirectBus:
    """The harness's side of the in-process bus inside the library (fsw_inproc_bus_cycle).

    One foreign call per control cycle encodes the sensor frames and the TICK from their signal
    values, hands every node what its acceptance filter takes, runs the nodes, decodes their
    replies and formats the cycle's candump lines: the frames and the log of python-can's virtual
    bus ("inproc-bus"), without a Message object per frame (tests/py/test_sil_fastpath.py holds the
    two to the byte). The frame layouts are the DBC's as sil/can_defs.py reads it; a cycle whose
    replies are not complete and clean (nominal = 0) is sorted out by _Collector, as on the bus."""

    def __init__(self, lib: FswLib, frames: _Frames, channel: str) -> None:
        self.lib = lib.lib
        msgs = list(frames.defs.messages.values())
        self.index = {m.name: i for i, m in enumerate(msgs)}
        sigs: list[BusSignal] = []
        cmsgs = (BusMessage * len(msgs))()
        self.signal_names: list[str] = []
        slot_off: dict[str, int] = {}
        for i, m in enumerate(msgs):
            reply = m.name in REPLY_TYPES
            cmsgs[i] = BusMessage(base_id=m.base_id, first_signal=len(sigs), n_signals=len(m.signals),
                                  counter_signal=m.names.index("counter") if reply else BUS_NO_COUNTER,
                                  reply_slot=REPLY_TYPES.index(m.name) if reply else BUS_NOT_A_REPLY)
            for sg in m.signals:
                sigs.append(BusSignal(scale=sg.scale, raw_min=sg.raw_min, raw_max=sg.raw_max, nan_raw=sg.nan_raw,
                                      start=sg.start, length=sg.length, is_signed=int(sg.signed),
                                      is_int=int(sg.is_int)))
                self.signal_names.append(f"{m.name}.{sg.name}")
        off = 0
        for name in REPLY_TYPES:
            slot_off[name] = off
            off += len(frames.defs.messages[name].signals)
        self.row_len = off

        def at(msg: str, sig: str) -> int:
            return slot_off[msg] + frames.defs.messages[msg].names.index(sig)
        # NodeOutputs' fields in a node's row of reply values, by signal name
        self.o_dip, self.o_qt, self.o_qe = at("DIPOLE", "m_x_Am2"), at("TLM_Q_TARGET", "qt_x"), at("TLM_Q_EST", "qe_x")
        self.o_w, self.o_act = at("TLM_RATE", "we_x_rad_s"), at("TLM_RATE", "act_limit_count")
        self.o_mode, self.o_faults = at("TLM_STATUS", "mode"), at("TLM_STATUS", "faults")
        self.o_ekf, self.o_areq = at("TLM_STATUS", "ekf_status"), at("TLM_STATUS", "alpha_req_rad")
        self.o_aest, self.o_c1 = at("TLM_STATUS", "alpha_est_rad"), at("TLM_GUID", "c1_m")
        self.o_u, self.o_sig = at("TLM_GUID", "u_req_m_s2"), at("TLM_GUID", "ekf_sigma_att_rad")
        csigs = (BusSignal * len(sigs))(*sigs)
        err = ctypes.create_string_buffer(256)
        h = self.lib.fsw_inproc_bus_create(csigs, len(sigs), cmsgs, len(msgs), len(REPLY_TYPES), channel.encode(),
                                           err, len(err))
        if not h:
            raise TransportError(f"in-library bus: {err.value.decode()}")
        self.h: int | None = h
        self._final_clamped: dict[str, int] = {}
        self.io = io = BusCycle()
        self.io_addr = ctypes.addressof(io)
        self.values = np.ctypeslib.as_array(io.values)
        self.rows = np.ctypeslib.as_array(io.reply_values)
        self.tx_msg_addr = self.io_addr + BusCycle.tx_msg.offset
        self.tx_node_addr = self.io_addr + BusCycle.tx_node.offset
        self.frames_addr = self.io_addr + BusCycle.frames.offset
        self.log_addr = self.io_addr + BusCycle.log_text.offset
        self.plans: dict[tuple[Any, ...], tuple[int, bytes, bytes]] = {}
        self.last_key: tuple[Any, ...] | None = None     # the plan now in io.tx_msg / io.tx_node
        self.cycle = self.lib.fsw_inproc_bus_cycle
        self.m_mag, self.m_gpos, self.m_gvel = self.index["MAG"], self.index["GNSS_POS"], self.index["GNSS_VEL"]
        self.m_rpos, self.m_rvel = self.index["REL_POS"], self.index["REL_VEL"]
        self.m_attq, self.m_attw, self.m_tick = self.index["ATT_Q"], self.index["ATT_RATE"], self.index["TICK"]

    def outputs(self, counter: int, n_nodes: int) -> list[NodeOutputs | None]:
        """Every node's NodeOutputs from the reply values of a nominal cycle (arrays: views of one copy)."""
        a = self.rows[:n_nodes * BUS_REPLY_VALUES_MAX].copy()
        r = a.tolist()
        out: list[NodeOutputs | None] = []
        for b in range(0, n_nodes * BUS_REPLY_VALUES_MAX, BUS_REPLY_VALUES_MAX):
            dp, qt, qe, w = b + self.o_dip, b + self.o_qt, b + self.o_qe, b + self.o_w
            out.append(NodeOutputs(counter, a[dp:dp + 3], int(r[b + self.o_mode]), int(r[b + self.o_faults]),
                                   a[qt:qt + 4], a[qe:qe + 4], a[w:w + 3], r[b + self.o_areq], r[b + self.o_aest],
                                   r[b + self.o_c1], r[b + self.o_u], int(r[b + self.o_ekf]), r[b + self.o_sig],
                                   int(r[b + self.o_act])))
        return out

    def plan(self, key: tuple[Any, ...]) -> tuple[int, bytes, bytes]:
        """(frame count, message indices, node ids) of a cycle sending the frames that key names:
        per node (mag, gnss, rel, attitude), in the order of _Frames.inputs, then the TICK."""
        msg: list[int] = []
        node: list[int] = []
        for j in range(len(key) // 4):
            mag, gnss, rel, att = key[4 * j:4 * j + 4]
            mine = ([self.m_mag] * mag + [self.m_gpos, self.m_gvel] * gnss + [self.m_rpos, self.m_rvel] * rel
                    + [self.m_attq, self.m_attw] * att)
            msg += mine
            node += [j + 1] * len(mine)
        msg.append(self.m_tick)
        node.append(0)
        p = (len(msg), bytes(msg), bytes(node))
        self.plans[key] = p
        return p

    def clamped(self) -> dict[str, int]:
        """Signal name -> values clamped when encoding, in the order of each one's first clamp."""
        if self.h is None:
            return dict(self._final_clamped)
        n = len(self.signal_names)
        count, first = (ctypes.c_uint64 * n)(), (ctypes.c_uint64 * n)()
        self.lib.fsw_inproc_bus_clamped(self.h, count, first, n)
        hit = sorted((first[i], i) for i in range(n) if count[i])
        return {self.signal_names[i]: int(count[i]) for _, i in hit}

    def close(self) -> None:
        if self.h is not None:
            self._final_clamped = self.clamped()
            self.lib.fsw_inproc_bus_destroy(self.h)
            self.h = None


# ====================================================================== transports
class _SharedVirtualBus(VirtualBus):
    """python-can's virtual bus, minus the deepcopy of every Message for every receiver.

    The copy protects a sender that reuses or mutates a Message after send(); this module
    builds a fresh Message per frame and never touches it after sending, so receivers can
    share it. The copy was the largest single cost of a frame (docs/can-tools.md, "Cost");
    everything else (channel registry, queues, recv, filters) is python-can's."""

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._check_if_open()
        if not self.preserve_timestamps:
            msg.timestamp = time.time()
        msg.channel = self.channel_id
        msg.is_rx = True
        for q in self.channel:
            if q is not self.queue or self.receive_own_messages:
                q.put(msg, block=True, timeout=timeout)


class Transport:
    """Common part: frame encoding, the candump log, statistics, context management."""

    name = "base"

    def __init__(self, node_configs: list[dict[str, float]], log_path: Path | str, log_channel: str,
                 log_frames: bool = True) -> None:
        if not node_configs:
            raise TransportError("node_configs is empty: one config dict per node (node i+1)")
        if len(node_configs) > 15:
            raise TransportError(f"{len(node_configs)} nodes: CAN node ids stop at 15")
        self.n_nodes = len(node_configs)
        self.node_configs = [dict(c) for c in node_configs]
        self.log_path = Path(log_path)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._frames = _Frames(load_defs())
        # log_frames=False (a months-long run: ~2.6 GB of candump text per month) keeps no frame log
        self._log = can.CanutilsLogWriter(self.log_path, channel=log_channel) if log_frames else _NoLog()
        self._log_channel = log_channel
        self._log_frames = bool(log_frames)
        self._tx = self._rx = self._bad = self._late = self._missed = self._partial = 0
        self._node_counters: list[dict[str, int] | None] = [None] * self.n_nodes
        self._closed = False
        self._faults: Any = None          # sil.faults.FaultInjector, or None (the fast path)

    def set_faults(self, injector: Any) -> None:
        """Inject the faults of a scenario's [faults] table on this bus and its nodes (sil/faults.py)."""
        self._faults = injector

    def _babble(self, t_s: float) -> tuple[list[int], int | None]:
        """Babbling nodes now, and the identifier above which arbitration starves every frame."""
        nodes = self._faults.babbling(t_s)
        if not nodes:
            return nodes, None
        return nodes, min(self._frames.dipole_id(j + 1) for j in nodes)

    def __enter__(self) -> Transport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:   # last resort; close() is the contract
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass

    def _check(self, counter: int, inputs: list[NodeInputs]) -> None:
        if self._closed:
            raise TransportError(f"{self.name} transport is closed")
        if len(inputs) != self.n_nodes:
            raise ValueError(f"{len(inputs)} NodeInputs for {self.n_nodes} nodes")

    def _cycle_frames(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        for i, inp in enumerate(inputs):
            self._frames.inputs(i + 1, counter, inp, out)
        self._frames.tick_frame(counter, t_s, out)
        return out

    def exchange(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        raise NotImplementedError

    def _tally(self, col: _Collector) -> list[NodeOutputs | None]:
        """The cycle's outputs from its collector, the collector's counts added to the transport's."""
        outs = col.result()                  # counts the partial replies
        self._bad += col.bad
        self._late += col.late
        self._partial += col.partial
        return outs

    def _count_missed(self, outs: list[NodeOutputs | None]) -> list[NodeOutputs | None]:
        self._missed += sum(o is None for o in outs)
        return outs

    def stats(self) -> dict[str, Any]:
        return {"tx": self._tx, "rx": self._rx, "bad": self._bad, "missed_ticks": self._missed,
                "late": self._late, "partial_replies": self._partial, "clamped": dict(self._frames.clamped),
                "nodes": [dict(c) if c is not None else None for c in self._node_counters],
                "transport": self.name}

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._log.stop()


class _NoLog:
    """Stands in for the candump writer when no frame log is kept."""

    def on_message_received(self, msg: can.Message) -> None:
        pass

    def stop(self) -> None:
        pass


INPROC_BUSES = ("direct", "python-can")


class InprocTransport(Transport):
    """The flight code in this process. bus="direct" (the default, name "inproc"): the harness's side
    of the bus is in the library too, one foreign call per cycle (_DirectBus); bus="python-can" (name
    "inproc-bus"): frames over python-can's virtual bus, a Message per frame. Both send and log the
    same frames, byte for byte."""

    name = "inproc"

    def __init__(self, node_configs: list[dict[str, float]], log_path: Path | str, *,
                 lib: Path | str | None = None, precision: str = "float", log_frames: bool = True,
                 bus: str = "direct") -> None:
        if precision not in ("float", "double"):
            raise TransportError(f"precision must be 'float' or 'double', got {precision!r}")
        if bus not in INPROC_BUSES:
            raise TransportError(f"bus must be one of {', '.join(INPROC_BUSES)}, got {bus!r}")
        self.name = "inproc" if bus == "direct" else "inproc-bus"
        super().__init__(node_configs, log_path, "inproc0", log_frames)
        self._nodes: list[InprocNode] = []
        self._bus_h = self._bus_n = None
        self._direct: _DirectBus | None = None
        try:
            self.lib = FswLib(lib if lib is not None else (INPROC_LIB if precision == "float" else INPROC_LIB_DOUBLE))
            self._nodes = [InprocNode(self.lib, i + 1, c) for i, c in enumerate(self.node_configs)]
            if bus == "direct":
                self._direct = _DirectBus(self.lib, self._frames, self._log_channel)
            else:
                channel = f"magdrag-inproc-{uuid.uuid4().hex}"   # one private bus per transport
                self._bus_h = _SharedVirtualBus(channel=channel, preserve_timestamps=True)
                self._bus_n = _SharedVirtualBus(channel=channel, preserve_timestamps=True)
        except BaseException:
            self.close()
            raise
        self._node_ptrs = (ctypes.c_void_p * self.n_nodes)(*[n.h.value for n in self._nodes])
        if self._direct is not None:
            self._direct.io.log = int(self._log_frames)
        self._inbuf = [bytearray(FRAME_SIZE * 32) for _ in self._nodes]
        self._stuck_frame: list[list[tuple[int, bytes]] | None] = [None] * self.n_nodes

    def exchange(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        self._check(counter, inputs)
        if self._faults is not None:
            return self._exchange_with_faults(counter, t_s, inputs)
        if self._direct is not None:
            return self._exchange_direct(counter, t_s, inputs)
        Message = can.Message
        log = self._log.on_message_received
        bus_h, bus_n = self._bus_h, self._bus_n
        ts = float(t_s)
        frames = self._cycle_frames(counter, t_s, inputs)
        chan = self._log_channel
        for aid, data in frames:
            m = Message(timestamp=ts, arbitration_id=aid, is_extended_id=True, is_rx=False, data=data,
                        channel=chan, check=False)
            log(m)
            bus_h.send(m)
        self._tx += len(frames)
        # node side: each node's acceptance filter (_accepts, inlined), then one library call per node
        n_nodes = self.n_nodes
        n_in = [0] * n_nodes
        bufs = self._inbuf
        pack = FRAME_STRUCT.pack_into
        while (m := bus_n.recv(0)) is not None:
            aid, ext = m.arbitration_id, m.is_extended_id
            if not ext or (aid & ID_BLOCK_MASK) != ID_BLOCK:
                continue
            dest = aid & NODE_MASK
            fl = FRAME_EXT | (FRAME_RTR if m.is_remote_frame else 0)
            data = bytes(m.data)
            if len(data) != 8:
                data = data.ljust(8, b"\0")
            for j in (range(n_nodes) if dest == 0 else (dest - 1,) if dest <= n_nodes else ()):
                if n_in[j] < 32:
                    pack(bufs[j], n_in[j] * FRAME_SIZE, aid, m.dlc, fl, data)
                    n_in[j] += 1
        for j, node in enumerate(self._nodes):
            for aid, data in node.exchange(bytes(bufs[j][:n_in[j] * FRAME_SIZE]), n_in[j]):
                bus_n.send(Message(timestamp=ts, arbitration_id=aid, is_extended_id=True, data=data, check=False))
        # harness side
        col = _Collector(self._frames, self.n_nodes, counter)
        while (m := bus_h.recv(0)) is not None:
            m.channel = self._log_channel
            log(m)
            self._rx += 1
            col.add(m.arbitration_id, m.is_extended_id, m.data)
        return self._count_missed(self._tally(col))

    def _exchange_direct(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        """exchange() through the in-library bus: what the python-can path does, in one foreign call."""
        d = self._direct
        assert d is not None
        tick = self._frames.tick_values(counter, t_s)          # checks counter and time first
        v = d.values
        o = 0
        key: tuple[Any, ...] = ()
        for inp in inputs:
            q, w = inp.q_body_orb, inp.rate_body_orb_rad_s
            att = q is not None or w is not None
            if att and (q is None or w is None):
                raise ValueError("q_body_orb and rate_body_orb_rad_s go together: give both or neither")
            mag, gnss, rel = bool(inp.mag_new), bool(inp.gnss_new), bool(inp.rel_new)
            if mag:
                a = inp.mag_body_T
                if len(a) != 3:
                    _floats(a, 3, "mag_body_T")
                v[o:o + 3] = a
                v[o + 3] = 0.0
                v[o + 4] = counter & 0xFF
                o += 5
            if gnss:
                a, b = inp.r_eci_m, inp.v_eci_m_s
                if len(a) != 3 or len(b) != 3:
                    _floats(a, 3, "r_eci_m"), _floats(b, 3, "v_eci_m_s")
                v[o:o + 3] = a
                v[o + 3:o + 6] = b
                o += 6
            if rel:
                a, b = inp.rel_pos_m, inp.rel_vel_m_s
                if len(a) != 3 or len(b) != 3:
                    _floats(a, 3, "rel_pos_m"), _floats(b, 3, "rel_vel_m_s")
                v[o:o + 3] = a
                v[o + 3:o + 6] = b
                o += 6
            if att:
                if len(q) != 4 or len(w) != 3:
                    _floats(q, 4, "q_body_orb"), _floats(w, 3, "rate_body_orb_rad_s")
                v[o:o + 4] = q
                v[o + 4:o + 7] = w
                o += 7
            key += (mag, gnss, rel, att)
        v[o] = tick[0]
        v[o + 1] = tick[1]
        io = d.io
        if key != d.last_key:
            n_tx, tx_msg, tx_node = d.plans.get(key) or d.plan(key)
            io.n_tx = n_tx
            ctypes.memmove(d.tx_msg_addr, tx_msg, n_tx)
            ctypes.memmove(d.tx_node_addr, tx_node, n_tx)
            d.last_key = key
        io.counter = counter
        logging = self._log_frames
        if logging:
            lw = self._log
            ts = float(t_s)                     # CanutilsLogWriter: no line earlier than the first one
            if lw.last_timestamp is None:
                lw.last_timestamp = ts or 0.0
            io.log_t_s = ts if ts >= lw.last_timestamp else lw.last_timestamp
        rc = d.cycle(d.h, self._node_ptrs, self.n_nodes, d.io_addr)
        if rc != 0:
            raise TransportError(f"fsw_inproc_bus_cycle: status {rc} (cycle {counter})")
        n_tx, n_rx = io.n_frames_tx, io.n_frames_rx
        self._tx += n_tx
        self._rx += n_rx
        if logging:
            self._log.file.write(ctypes.string_at(d.log_addr, io.log_len).decode("ascii"))
        if io.nominal:
            return self._count_missed(d.outputs(counter, self.n_nodes))
        col = _Collector(self._frames, self.n_nodes, counter)    # something odd: sorted out as on the bus
        raw = ctypes.string_at(d.frames_addr + n_tx * FRAME_SIZE, n_rx * FRAME_SIZE)
        for aid, _dlc, _fl, data in FRAME_STRUCT.iter_unpack(raw):
            col.add(aid, True, data)
        return self._count_missed(self._tally(col))

    def _exchange_with_faults(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        """exchange() with the injector between the harness, the bus and the nodes (sil/faults.py).

        Without python-can's bus: the injector decides frame by frame what each side receives; the
        log still holds what the harness sent and what reached it."""
        inj = self._faults
        log = self._log.on_message_received
        ts = float(t_s)
        chan = self._log_channel
        for j in inj.resets_at(ts):                 # state lost: a fresh node with the same configuration
            self._node_counters[j] = None
            self._nodes[j].close()
            self._nodes[j] = InprocNode(self.lib, j + 1, self.node_configs[j])
            self._node_ptrs[j] = self._nodes[j].h.value
        babblers, starve = self._babble(ts)
        frames = self._cycle_frames(counter, t_s, inputs)
        for aid, data in frames:
            log(can.Message(timestamp=ts, arbitration_id=aid, is_extended_id=True, is_rx=False, data=data,
                            channel=chan, check=False))
        self._tx += len(frames)
        delivered = inj.bus_tx(ts, frames, starve)
        replies: list[tuple[int, bytes]] = []
        for j, node in enumerate(self._nodes):
            if inj.dead(j, ts):
                continue
            mine = [(a, d) for a, d in delivered if _accepts(j + 1, a, True)][:32]     # receive FIFO depth
            buf = b"".join(FRAME_STRUCT.pack(a, 8, FRAME_EXT, d) for a, d in mine)
            out = node.exchange(buf, len(mine))
            if j in babblers:                       # its controller stuck repeating the frame it was sending
                if self._stuck_frame[j] is None:
                    self._stuck_frame[j] = out[:1] or [(self._frames.dipole_id(j + 1), bytes(8))]
                inj.counts["babble_frames"] += BABBLE_FRAMES_PER_CYCLE
                out = self._stuck_frame[j] * BABBLE_FRAMES_PER_CYCLE
            else:
                self._stuck_frame[j] = None
            replies += inj.bus_rx(j, out, starve)
        col = _Collector(self._frames, self.n_nodes, counter)
        for aid, data in replies:
            log(can.Message(timestamp=ts, arbitration_id=aid, is_extended_id=True, is_rx=True, data=data,
                            channel=chan, check=False))
            self._rx += 1
            col.add(aid, True, data)
        return self._count_missed(self._tally(col))

    def node_counters(self) -> list[dict[str, int]]:
        return [n.counters() for n in self._nodes]

    def stats(self) -> dict[str, Any]:
        if not self._closed:
            self._node_counters = list(self.node_counters())
        s = super().stats()
        if self._direct is not None:
            s["clamped"] = {**self._direct.clamped(), **s["clamped"]}
        return s

    def close(self) -> None:
        if self._closed:
            return
        try:
            if self._nodes:
                self._node_counters = list(self.node_counters())
        finally:
            for n in self._nodes:
                n.close()
            if self._direct is not None:
                self._direct.close()
            for b in (self._bus_h, self._bus_n):
                if b is not None:
                    b.shutdown()
            super().close()


def _pdeathsig() -> None:
    """In the child before exec: SIGTERM when the harness dies, so no node outlives it."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001
        pass


class VcanTransport(Transport):
    """One fsw_node process per satellite on a real SocketCAN interface."""

    name = "vcan"

    def __init__(self, node_configs: list[dict[str, float]], log_path: Path | str, *, iface: str = "vcan0",
                 node_exe: Path | str = NODE_EXE, reply_timeout_s: float = 2.0, start_timeout_s: float = 60.0,
                 stop_timeout_s: float = 10.0, log_frames: bool = True) -> None:
        if not Path("/sys/class/net", iface).exists():
            raise TransportError(
                f"no CAN interface {iface} on this machine (this kernel has no SocketCAN/vcan?): run inside "
                f"the VM with scripts/vm/run.sh, or use the 'inproc' transport")
        node_exe = Path(node_exe)
        if not os.access(node_exe, os.X_OK):
            raise TransportError(f"{node_exe} is not built: run `make can`")
        if not (reply_timeout_s > 0 and start_timeout_s > 0 and stop_timeout_s > 0):
            raise TransportError("timeouts must be positive")
        super().__init__(node_configs, log_path, iface, log_frames)
        self.iface = iface
        self.reply_timeout_s = float(reply_timeout_s)
        self.stop_timeout_s = float(stop_timeout_s)
        self.procs: list[subprocess.Popen[bytes]] = []
        self.node_logs: list[Path] = []
        self.exit_codes: list[int | None] = [None] * self.n_nodes
        self._bus = None
        self._node_exe = node_exe
        self._start_timeout_s = float(start_timeout_s)
        self._stopped: set[int] = set()       # nodes a [faults] node_dead has frozen (SIGSTOP)
        self._stuck_frame: list[tuple[int, bytes] | None] = [None] * self.n_nodes
        try:
            self._bus = can.Bus(interface="socketcan", channel=iface, receive_own_messages=False,
                                can_filters=[{"can_id": ID_BLOCK, "can_mask": ID_BLOCK_MASK, "extended": True}])
            for i in range(self.n_nodes):
                self.procs.append(self._spawn(i, "wb"))
                self.node_logs.append(self._node_paths(i)[1])
            self._wait_ready(start_timeout_s)
        except BaseException:
            self.close()
            raise

    def _node_paths(self, i: int) -> tuple[Path, Path]:
        stem = self.log_path.name.rsplit(".", 1)[0]
        return (self.log_path.parent / f"{stem}.node{i + 1}.cfg", self.log_path.parent / f"{stem}.node{i + 1}.out")

    def _spawn(self, i: int, mode: str) -> subprocess.Popen[bytes]:
        cfg_path, out_path = self._node_paths(i)
        cfg_path.write_text("".join(f"{k} = {float(v)!r}\n" for k, v in self.node_configs[i].items()))
        with open(out_path, mode) as out:
            return subprocess.Popen([str(self._node_exe), "--can", self.iface, "--node", str(i + 1), "--config",
                                     str(cfg_path), "--lockstep"], stdin=subprocess.DEVNULL, stdout=out,
                                    stderr=subprocess.STDOUT, preexec_fn=_pdeathsig)

    def _restart(self, i: int) -> None:
        """A node reset: the process is killed and started again (its state is lost)."""
        p = self.procs[i]
        if p.poll() is None:
            p.kill()
            p.wait()
        with open(self.node_logs[i], "ab") as out:
            out.write(b"\n[harness: node reset by [faults]]\n")
        self.procs[i] = self._spawn(i, "ab")
        deadline = time.monotonic() + self._start_timeout_s
        while b"fsw_node: ready" not in self.node_logs[i].read_bytes().rsplit(b"[harness: node reset", 1)[-1]:
            if self.procs[i].poll() is not None:
                raise self._died(i, "restarting after a [faults] reset")
            if time.monotonic() > deadline:
                raise TransportError(f"node {i + 1} not ready {self._start_timeout_s:g} s after its reset")
            time.sleep(0.01)

    def _tail(self, i: int, n: int = 6) -> str:
        try:
            lines = self.node_logs[i].read_text(errors="replace").strip().splitlines()
        except OSError:
            return "(no output)"
        return " | ".join(lines[-n:]) if lines else "(no output)"

    def _died(self, i: int, when: str) -> NodeDied:
        rc = self.procs[i].returncode
        how = f"killed by signal {-rc}" if rc is not None and rc < 0 else f"exit status {rc}"
        return NodeDied(f"node {i + 1} (fsw_node pid {self.procs[i].pid}) died {when}: {how}; "
                        f"its last output: {self._tail(i)}  [full log: {self.node_logs[i]}]")

    def _wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        ready = [False] * self.n_nodes
        while not all(ready):
            for i, p in enumerate(self.procs):
                if ready[i]:
                    continue
                if p.poll() is not None:
                    raise self._died(i, "during start-up")
                try:
                    ready[i] = b"fsw_node: ready" in self.node_logs[i].read_bytes()
                except OSError:
                    pass
            if all(ready):
                return
            if time.monotonic() > deadline:
                late = [i + 1 for i, r in enumerate(ready) if not r]
                raise TransportError(f"node(s) {late} not ready after {timeout_s:g} s; last output: "
                                     + "; ".join(self._tail(i - 1) for i in late))
            time.sleep(0.01)

    def _send(self, msg: can.Message) -> None:
        for attempt in range(200):
            try:
                self._bus.send(msg)
                return
            except can.CanOperationError as e:   # ENOBUFS: the interface queue is full for a moment
                if attempt == 199:
                    raise TransportError(f"{self.iface}: send failed: {e}") from None
                time.sleep(0.001)

    def exchange(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        self._check(counter, inputs)
        if self._faults is not None:
            return self._exchange_with_faults(counter, t_s, inputs)
        for i, p in enumerate(self.procs):
            if p.poll() is not None:
                raise self._died(i, f"before tick {counter}")
        log = self._log.on_message_received
        frames = self._cycle_frames(counter, t_s, inputs)
        for aid, data in frames:
            m = can.Message(timestamp=time.time(), arbitration_id=aid, is_extended_id=True, is_rx=False,
                            data=data, channel=self.iface, check=False)
            self._send(m)
            log(m)
        self._tx += len(frames)
        col = _Collector(self._frames, self.n_nodes, counter)
        deadline = time.monotonic() + self.reply_timeout_s
        recv = self._bus.recv
        while col.pending:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            m = recv(timeout=left)
            if m is None:
                continue
            # python-can flags every frame sent from this host (MSG_DONTROUTE) as not received;
            # on vcan that is all of them: for the log it is what the harness received.
            m.is_rx = True
            log(m)
            self._rx += 1
            col.add(m.arbitration_id, m.is_extended_id, m.data)
        outs = self._tally(col)
        for i, o in enumerate(outs):
            if o is None and self.procs[i].poll() is not None:
                raise self._died(i, f"while answering tick {counter}")
        return self._count_missed(outs)

    def _exchange_with_faults(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        """exchange() with the injector (sil/faults.py) at the harness's side of vcan0: the harness does
        not send the frames the bus would lose, sends corrupted ones as corrupted, floods a babbling
        node's stuck frame in its name, and passes the replies it receives through the reply faults."""
        inj = self._faults
        ts = float(t_s)
        for j in inj.resets_at(ts):
            self._restart(j)
        for j in range(self.n_nodes):
            if inj.dead(j, ts) and j not in self._stopped:
                self.procs[j].send_signal(signal.SIGSTOP)      # silent from now on, and not "died"
                self._stopped.add(j)
        for i, p in enumerate(self.procs):
            if p.poll() is not None:
                raise self._died(i, f"before tick {counter}")
        log = self._log.on_message_received
        babblers, starve = self._babble(ts)
        frames = self._cycle_frames(counter, t_s, inputs)
        for aid, data in inj.bus_tx(ts, frames, starve):
            m = can.Message(timestamp=time.time(), arbitration_id=aid, is_extended_id=True, is_rx=False,
                            data=data, channel=self.iface, check=False)
            self._send(m)
            log(m)
            self._tx += 1
        expect = [j for j in range(self.n_nodes) if j not in self._stopped and j not in babblers]
        got: list[list[tuple[int, bytes]]] = [[] for _ in range(self.n_nodes)]
        deadline = time.monotonic() + self.reply_timeout_s
        while any(len(got[j]) < len(REPLY_TYPES) for j in expect):
            left = deadline - time.monotonic()
            if left <= 0:
                break
            m = self._bus.recv(timeout=left)
            if m is None:
                continue
            node = (m.arbitration_id & NODE_MASK) - 1
            if 0 <= node < self.n_nodes:
                got[node].append((m.arbitration_id, bytes(m.data)))
        col = _Collector(self._frames, self.n_nodes, counter)
        for j in range(self.n_nodes):
            out = got[j]
            if j in babblers:
                if self._stuck_frame[j] is None:
                    self._stuck_frame[j] = out[0] if out else (self._frames.dipole_id(j + 1), bytes(8))
                inj.counts["babble_frames"] += BABBLE_FRAMES_PER_CYCLE
                out = [self._stuck_frame[j]] * BABBLE_FRAMES_PER_CYCLE
                for aid, data in out:              # on the wire, in the babbler's name
                    self._send(can.Message(arbitration_id=aid, is_extended_id=True, data=data, check=False))
            else:
                self._stuck_frame[j] = None
            for aid, data in inj.bus_rx(j, out, starve):
                log(can.Message(timestamp=time.time(), arbitration_id=aid, is_extended_id=True, is_rx=True,
                                data=data, channel=self.iface, check=False))
                self._rx += 1
                col.add(aid, True, data)
        return self._count_missed(self._tally(col))

    def close(self) -> None:
        if self._closed:
            return
        try:
            for j in self._stopped:
                if self.procs[j].poll() is None:
                    self.procs[j].send_signal(signal.SIGCONT)
            for p in self.procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
            for i, p in enumerate(self.procs):
                try:
                    self.exit_codes[i] = p.wait(timeout=self.stop_timeout_s)
                except subprocess.TimeoutExpired:
                    p.kill()
                    self.exit_codes[i] = p.wait()
                self._node_counters[i] = parse_node_counters(self.node_logs[i])
        finally:
            if self._bus is not None:
                self._bus.shutdown()
            super().close()

    def stats(self) -> dict[str, Any]:
        s = super().stats()
        s["exit_codes"] = list(self.exit_codes)
        return s


def parse_node_counters(path: Path) -> dict[str, int] | None:
    """The counters fsw_node prints at exit ("fsw_node: counters node=N key=value ...")."""
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        if line.startswith("fsw_node: counters "):
            out: dict[str, int] = {}
            for tok in line.split()[2:]:
                k, _, v = tok.partition("=")
                if v.isdigit():
                    out[k] = int(v)
            return out
    return None


def open_transport(kind: str, node_configs: list[dict[str, float]], log_path: Path, **opts: Any) -> Transport:
    """kind "vcan" | "inproc" | "inproc-bus" (inproc over python-can's virtual bus: bus="python-can");
    node_configs[i] = config key -> value of node i+1 (for vcan written to its --config file). opts: inproc:
    lib=PATH, precision="float"|"double", bus="direct"|"python-can"; vcan: iface="vcan0", node_exe=PATH,
    reply_timeout_s=2.0, start_timeout_s=60.0, stop_timeout_s=10.0; both: log_frames=True (the candump log)."""
    if kind in ("inproc", "inproc-bus"):
        cls: type[Transport] = InprocTransport
        if kind == "inproc-bus":
            if opts.get("bus", "python-can") != "python-can":
                raise ValueError(f"transport 'inproc-bus' is bus='python-can', not bus={opts['bus']!r}")
            opts["bus"] = "python-can"
    elif kind == "vcan":
        cls = VcanTransport
    else:
        raise ValueError(f"transport kind must be 'vcan', 'inproc' or 'inproc-bus', got {kind!r}")
    try:
        return cls(node_configs, log_path, **opts)   # type: ignore[call-arg]
    except TypeError as e:
        raise TypeError(f"open_transport({kind!r}): {e}") from None


# ====================================================================== a fixed synthetic input sequence
def synthetic_inputs(n_cycles: int, rng: np.random.Generator, *, n_nodes: int = 2, dt_s: float = 1.0,
                     attitude: bool = True) -> list[tuple[int, float, list[NodeInputs]]]:
    """Plausible, deterministic sensor inputs without the simulator, for transport checks (parity of
    inproc and vcan, benchmarks): a 340 km circular orbit at 51.6 deg, a field of ~40 uT turning twice
    per orbit plus 300 nT noise, a drifting relative state, a slowly turning attitude. Every 13th
    cycle has no MAG, every 4th no GNSS, every 7th no relative state, to exercise the node's
    handling of absent frames. Returns (counter, t_s, inputs) per cycle."""
    mu, r0, inc = 3.986004418e14, 6711.0e3, math.radians(51.6)
    w0 = math.sqrt(mu / r0**3)
    out: list[tuple[int, float, list[NodeInputs]]] = []
    for k in range(n_cycles):
        t = k * dt_s
        ins: list[NodeInputs] = []
        for j in range(n_nodes):
            u = w0 * t - j * 1.5e-5
            r = r0 * np.array([math.cos(u), math.sin(u) * math.cos(inc), math.sin(u) * math.sin(inc)])
            v = r0 * w0 * np.array([-math.sin(u), math.cos(u) * math.cos(inc), math.cos(u) * math.sin(inc)])
            b = 40e-6 * np.array([math.cos(2 * u + 0.3 * j), 0.5 * math.sin(u), math.sin(2 * u)])
            b = b + rng.normal(0.0, 300e-9, 3)
            rel_p = np.array([100.0 + 0.2 * t, 2.0 * math.sin(w0 * t), -3.0 + 0.5 * math.cos(w0 * t)])
            rel_v = np.array([0.2, 2.0 * w0 * math.cos(w0 * t), -0.5 * w0 * math.sin(w0 * t)]) + rng.normal(0, 1e-4, 3)
            ang = 0.01 * t + 0.2 * j
            axis = np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])
            q = np.concatenate([axis * math.sin(ang / 2), [math.cos(ang / 2)]])
            rate = 0.01 * axis + rng.normal(0, 1e-5, 3)
            ins.append(NodeInputs(mag_body_T=b, mag_new=k % 13 != 12, r_eci_m=r, v_eci_m_s=v, gnss_new=k % 4 != 3,
                                  rel_pos_m=rel_p, rel_vel_m_s=rel_v, rel_new=k % 7 != 6,
                                  q_body_orb=q if attitude else None, rate_body_orb_rad_s=rate if attitude else None))
        out.append((k, t, ins))
    return out


def _bench(argv: list[str] | None = None) -> int:
    """python -m sil.transport bench --transport inproc|vcan [--cycles N]: per-cycle cost and frame
    round trip. Prints wall and CPU time per exchange, and, from the candump log, the time from each
    TICK leaving the harness to the first and the last reply frame received."""
    import argparse
    import tempfile
    ap = argparse.ArgumentParser(prog="python -m sil.transport bench")
    ap.add_argument("--transport", choices=("inproc", "vcan"), required=True)
    ap.add_argument("--cycles", type=int, default=None, help="default 20000 inproc, 1000 vcan")
    ap.add_argument("--no-attitude", action="store_true", help="no ATT frames (EKF mode)")
    a = ap.parse_args(argv)
    n = a.cycles or (20000 if a.transport == "inproc" else 1000)
    seq = synthetic_inputs(min(n, 2000), np.random.default_rng(1), attitude=not a.no_attitude)
    cfg = [{"att_source": 0.0 if not a.no_attitude else 1.0}, {"att_source": 0.0 if not a.no_attitude else 1.0}]
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "bench.log"
        with open_transport(a.transport, cfg, log) as tr:
            for k in range(20):       # warm-up: imports, caches, first cycles
                tr.exchange(k, float(k), seq[k % len(seq)][2])
            w0, c0 = time.perf_counter(), time.process_time()
            for k in range(20, 20 + n):
                tr.exchange(k, float(k), seq[k % len(seq)][2])
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            st = tr.stats()
            # the protocol's minimum: a TICK alone out, every node's six replies back
            bare = [NodeInputs(mag_body_T=i.mag_body_T, mag_new=False, r_eci_m=i.r_eci_m, v_eci_m_s=i.v_eci_m_s,
                               gnss_new=False, rel_pos_m=i.rel_pos_m, rel_vel_m_s=i.rel_vel_m_s, rel_new=False)
                    for i in seq[0][2]]
            m = min(n, 2000)
            w1 = time.perf_counter()
            for k in range(20 + n, 20 + n + m):
                tr.exchange(k, float(k), bare)
            tick_only = (time.perf_counter() - w1) / m
        rtt_first, rtt_last = _round_trips(log)
    lib_us = _bench_library(seq, cfg, n) if a.transport == "inproc" else None
    frames = (st["tx"] + st["rx"]) / (n + 20)   # stats taken before the TICK-only cycles
    print(f"transport {a.transport}: {n} cycles, 2 nodes, {frames:.1f} frames/cycle "
          f"({'with' if not a.no_attitude else 'without'} attitude frames)")
    print(f"  per cycle: wall {1e6 * wall / n:.0f} us, harness CPU {1e6 * cpu / n:.0f} us "
          f"(12 h at 1 Hz = 43,200 cycles: {43200 * wall / n:.1f} s wall)")
    print(f"  TICK-only exchange (1 frame out, {6 * len(cfg)} back): wall {1e6 * tick_only:.0f} us per cycle")
    if lib_us is not None:
        print(f"  of which the flight code behind ctypes (fsw_inproc_exchange, both nodes, frames pre-packed): "
              f"{lib_us:.0f} us; the rest is Python: encoding, python-can virtual bus, decoding, candump log")
    if rtt_first.size:
        print(f"  round trip TICK -> first reply frame: median {1e6 * np.median(rtt_first):.0f} us, "
              f"p95 {1e6 * np.percentile(rtt_first, 95):.0f} us; -> last reply frame: median "
              f"{1e6 * np.median(rtt_last):.0f} us, p95 {1e6 * np.percentile(rtt_last, 95):.0f} us")
    print(f"  missed ticks {st['missed_ticks']}, bad {st['bad']}, late {st['late']}")
    return 0


def _bench_library(seq: list[tuple[int, float, list[NodeInputs]]], cfg: list[dict[str, float]], n: int) -> float:
    """CPU microseconds per cycle of the two nodes' fsw_inproc_exchange calls alone."""
    lib = FswLib(INPROC_LIB)
    nodes = [InprocNode(lib, i + 1, c) for i, c in enumerate(cfg)]
    fr = _Frames(load_defs())
    packed = []
    for k, t, ins in seq:
        per = []
        for j, inp in enumerate(ins):
            out: list[tuple[int, bytes]] = []
            fr.inputs(j + 1, k, inp, out)
            fr.tick_frame(k, t, out)
            buf = bytearray(FRAME_SIZE * len(out))
            for i, (aid, data) in enumerate(out):
                FRAME_STRUCT.pack_into(buf, i * FRAME_SIZE, aid, 8, FRAME_EXT, data)
            per.append((bytes(buf), len(out)))
        packed.append(per)
    c0 = time.process_time()
    for k in range(n):
        for node, (buf, cnt) in zip(nodes, packed[k % len(packed)]):
            node.exchange(buf, cnt)
    us = 1e6 * (time.process_time() - c0) / n
    for node in nodes:
        node.close()
    return us


def _round_trips(log: Path) -> tuple[np.ndarray, np.ndarray]:
    """From a candump log with wall-clock timestamps: per TICK, time to the first/last reply frame."""
    first: list[float] = []
    last: list[float] = []
    t_tick = None
    t_first = t_last = None
    tick_id = load_defs().messages["TICK"].base_id
    with can.LogReader(str(log)) as rd:
        for m in rd:
            if m.arbitration_id == tick_id and not m.is_rx:
                if t_tick is not None and t_first is not None:
                    first.append(t_first - t_tick)
                    last.append(t_last - t_tick)
                t_tick, t_first, t_last = m.timestamp, None, None
            elif m.is_rx and t_tick is not None:
                t_first = m.timestamp if t_first is None else t_first
                t_last = m.timestamp
    if t_tick is not None and t_first is not None:
        first.append(t_first - t_tick)
        last.append(t_last - t_tick)
    a, b = np.array(first), np.array(last)
    if a.size and not np.any(a > 0):   # inproc logs carry mission time: no round trip to read
        return np.array([]), np.array([])
    return a, b


__all__ = ["NodeInputs", "NodeOutputs", "NodeDied", "Transport", "TransportError", "InprocTransport",
           "VcanTransport", "open_transport", "FswLib", "InprocNode", "CanFrame", "parse_node_counters",
           "synthetic_inputs"]


if __name__ == "__main__":
    import sys
    if len(sys.argv) >= 2 and sys.argv[1] == "bench":
        sys.exit(_bench(sys.argv[2:]))
    print("usage: python -m sil.transport bench --transport inproc|vcan [--cycles N] [--no-attitude]",
          file=sys.stderr)
    sys.exit(2)
