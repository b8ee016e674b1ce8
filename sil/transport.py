"""Harness transports: how the SIL talks CAN to one flight node per satellite.

    with open_transport("inproc", node_configs, log_path) as tr:      # or "vcan", "inproc-bus"
        outs = tr.exchange(counter, t_s, [NodeInputs(...), NodeInputs(...)])

All kinds speak the frames of fsw/can/magdrag.dbc (docs/icd.md) in the lockstep
protocol: each exchange sends every node its sensor frames, then one TICK, and
waits for every node's DIPOLE + six TLM frames carrying that counter.

- "vcan" (sil/vcan.py): python-can `socketcan` on a real SocketCAN interface (vcan0),
  one `build/can/fsw_node` process per satellite, started, watched and always reaped;
  `candump vcan0` shows the traffic (docs/can-tools.md). A node process that dies
  raises NodeDied naming the node, its exit status and its last output.
- "inproc" (sil/inproc.py): the same flight code as a shared object
  (build/can/libfsw_inproc.so, ctypes: sil/fswlib.py); the harness's side of the bus
  is in the library too, one foreign call per cycle for every node. "inproc-bus": the
  same nodes with the frames over python-can's `virtual` bus, a Message per frame (the
  same frames and log, slower). Single-threaded and deterministic: log timestamps are
  mission time.

Every run writes the frames the harness sent (T) and received (R) to log_path in
candump -L format (python-can's CanutilsLogWriter; the in-library bus writes the
same lines).

This module holds what every transport shares: the data types, the frame
encoding and reply collection (sil/can_defs.py's packers), the node's acceptance
filter, the candump log and the statistics. The C side's constants, structs and
signatures come from sil/_fsw_abi.py, generated from the headers (fsw/abi/gen.py).

stats() = {"tx", "rx", "bad", "missed_ticks", "late", "clamped", "nodes", "transport"} (+ "exit_codes"
for vcan); "nodes" holds each node's fsw_node counters: live for inproc, after close() for vcan (the
process prints them at exit). One vcan transport per interface at a time: node ids would collide.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import numpy as np

from sil import _fsw_abi as abi
from sil.can_defs import CanDefs, load_defs, mission_time_ms

ROOT = Path(__file__).resolve().parents[1]
BUILD_CAN = ROOT / "build" / "can"
INPROC_LIB = BUILD_CAN / "libfsw_inproc.so"
INPROC_LIB_DOUBLE = BUILD_CAN / "libfsw_inproc_double.so"
INPROC_LIB_FIXED = BUILD_CAN / "libfsw_inproc_fixed.so"   # -DFSW_FIXED (docs/fixed-point.md)
NODE_EXE = BUILD_CAN / "fsw_node"

# a node's answer to a TICK, in the order it sends it (fsw/src/fsw_node.c)
REPLY_TYPES = (abi.DIPOLE.NAME, abi.TLM_STATUS.NAME, abi.TLM_GUID.NAME, abi.TLM_Q_TARGET.NAME, abi.TLM_Q_EST.NAME,
               abi.TLM_RATE.NAME, abi.TLM_GUID2.NAME)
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
    isl: tuple[float, float, float] | None = None   # ISL_SLOT (dx_m, c1_m, age_s) of a swarm node; None = no frame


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
    c1_raw_m: float = 0.0             # instantaneous C1 (c1_m is the steered one: the mean drift when valid)
    guid_gain: float = 1.0            # learned drag authority k
    guid_mean_valid: int = 0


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

    # The signals inputs() (and the in-library bus, sil/inproc.py) fill, in this order: a DBC that
    # moves or renames one is refused here rather than sent wrong.
    INPUT_LAYOUT = (("MAG", ("b_x_T", "b_y_T", "b_z_T", "status", "counter")), ("TICK", ("counter", "t_ms")),
                    ("GNSS_POS", 3), ("GNSS_VEL", 3), ("REL_POS", 3), ("REL_VEL", 3), ("ATT_Q", 4), ("ATT_RATE", 3),
                    ("ISL_SLOT", ("dx_m", "c1_m", "age_s", "counter")))

    def __init__(self, defs: CanDefs) -> None:
        m = defs.messages
        self.defs = defs
        for name, want in self.INPUT_LAYOUT:
            got = m[name].names
            if (got != want) if isinstance(want, tuple) else (len(got) != want):
                raise TransportError(f"{name}: signals {got}, the harness fills {want}")
        self.mag, self.gpos, self.gvel = m["MAG"], m["GNSS_POS"], m["GNSS_VEL"]
        self.rpos, self.rvel, self.attq, self.attw = m["REL_POS"], m["REL_VEL"], m["ATT_Q"], m["ATT_RATE"]
        self.tick = m["TICK"]
        self.isl = m["ISL_SLOT"]
        self.tick_counter_mod = self.tick.signals[abi.TICK.counter].raw_max + 1   # TICK.counter wraps (2^24)
        self.tick_t_max_ms = self.tick.signals[abi.TICK.t_ms].raw_max
        self.reply = [m[n] for n in REPLY_TYPES]
        self.reply_index = {m[n].type_code: i for i, n in enumerate(REPLY_TYPES)}
        # where each reply carries the tick's counter, and modulo what
        self.reply_counter = tuple(getattr(abi, n).counter for n in REPLY_TYPES)
        self.reply_counter_mod = tuple(r.signals[c].raw_max + 1 for r, c in zip(self.reply, self.reply_counter))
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
        if inp.isl is not None:
            self._enc(self.isl, node, _floats(inp.isl, 3, "isl") + [counter & 0xFF], out)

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
        """NodeOutputs of one node's reply values (parts: one list per REPLY_TYPES message)."""
        d, st, g, qt, qe, w, g2 = parts
        D, S, G, QT, QE, W = abi.DIPOLE, abi.TLM_STATUS, abi.TLM_GUID, abi.TLM_Q_TARGET, abi.TLM_Q_EST, abi.TLM_RATE
        G2 = abi.TLM_GUID2
        return NodeOutputs(counter=counter, dipole_Am2=np.array(d[D.m_x_Am2:D.m_z_Am2 + 1]), mode=st[S.mode],
                           faults=st[S.faults], q_target_orb=np.array(qt[QT.qt_x:QT.qt_w + 1]),
                           q_est_orb=np.array(qe[QE.qe_x:QE.qe_w + 1]),
                           rate_est_rad_s=np.array(w[W.we_x_rad_s:W.we_z_rad_s + 1]),
                           alpha_req_rad=st[S.alpha_req_rad], alpha_est_rad=st[S.alpha_est_rad], c1_m=g[G.c1_m],
                           u_req_m_s2=g[G.u_req_m_s2], ekf_status=st[S.ekf_status],
                           ekf_sigma_att_rad=g[G.ekf_sigma_att_rad], act_limit_count=w[W.act_limit_count],
                           c1_raw_m=g2[G2.c1_raw_m], guid_gain=g2[G2.gain], guid_mean_valid=g2[G2.mean_valid])


class _Collector:
    """Assembles each node's seven reply frames for one counter."""

    def __init__(self, frames: _Frames, n_nodes: int, counter: int) -> None:
        self.f = frames
        self.n = n_nodes
        self.counter = counter
        self.expect = [counter % m for m in frames.reply_counter_mod]    # each reply's counter signal
        self.parts: list[list[Any]] = [[None] * len(REPLY_TYPES) for _ in range(n_nodes)]
        self.missing = [len(REPLY_TYPES)] * n_nodes
        self.pending = n_nodes
        self.bad = 0      # undecodable, out of range, not a reply, unknown node, repeated
        self.late = 0     # a reply frame carrying another counter (an earlier tick's straggler)
        self.partial = 0  # replies used from their DIPOLE alone (telemetry lost)

    def add(self, arbitration_id: int, is_extended: bool, data: bytes | bytearray) -> None:
        node = arbitration_id & abi.FSW_CAN_ID_NODE_MASK
        idx = self.f.reply_index.get((arbitration_id >> abi.FSW_CAN_ID_TYPE_SHIFT) & abi.FSW_CAN_ID_TYPE_MASK) if (
            is_extended and (arbitration_id & abi.FSW_CAN_ID_BLOCK_MASK) == abi.FSW_CAN_ID_BLOCK) else None
        if idx is None or not 1 <= node <= self.n or len(data) != 8:
            self.bad += 1
            return
        vals, out_of_range = self.f.reply[idx].decode(data)
        if out_of_range:
            self.bad += 1
            return
        if vals[self.f.reply_counter[idx]] != self.expect[idx]:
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


def accepts(node: int, arbitration_id: int, is_extended: bool) -> bool:
    """The node's acceptance filter: what the Linux port installs in the kernel (fsw/port/socketcan.c) and
    the in-library bus applies (fsw/port/inproc.c): our block, addressed to the node or to all."""
    return (is_extended and (arbitration_id & abi.FSW_CAN_ID_BLOCK_MASK) == abi.FSW_CAN_ID_BLOCK
            and (arbitration_id & abi.FSW_CAN_ID_NODE_MASK) in (abi.FSW_CAN_NODE_BROADCAST, node))



class Transport:
    """Common part: frame encoding, the candump log, statistics, context management."""

    name = "base"

    def __init__(self, node_configs: list[dict[str, float]], log_path: Path | str, log_channel: str,
                 log_frames: bool = True) -> None:
        if not node_configs:
            raise TransportError("node_configs is empty: one config dict per node (node i+1)")
        if len(node_configs) > abi.FSW_CAN_NODE_MAX:
            raise TransportError(f"{len(node_configs)} nodes: CAN node ids stop at {abi.FSW_CAN_NODE_MAX}")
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



def open_transport(kind: str, node_configs: list[dict[str, float]], log_path: Path, **opts: Any) -> Transport:
    """kind "vcan" | "inproc" | "inproc-bus" (inproc over python-can's virtual bus: bus="python-can");
    node_configs[i] = config key -> value of node i+1 (for vcan written to its --config file). opts: inproc:
    lib=PATH, precision="float"|"double"|"fixed" (the -DFSW_FIXED build), bus="direct"|"python-can"; vcan: iface="vcan0", node_exe=PATH,
    reply_timeout_s=2.0, start_timeout_s=60.0, stop_timeout_s=10.0; both: log_frames=True (the candump log)."""
    if kind in ("inproc", "inproc-bus"):
        from sil.inproc import InprocTransport  # noqa: PLC0415  (sil.inproc imports this module)
        cls: type[Transport] = InprocTransport
        if kind == "inproc-bus":
            if opts.get("bus", "python-can") != "python-can":
                raise ValueError(f"transport 'inproc-bus' is bus='python-can', not bus={opts['bus']!r}")
            opts["bus"] = "python-can"
    elif kind == "vcan":
        from sil.vcan import VcanTransport  # noqa: PLC0415
        cls = VcanTransport
    else:
        raise ValueError(f"transport kind must be 'vcan', 'inproc' or 'inproc-bus', got {kind!r}")
    try:
        return cls(node_configs, log_path, **opts)   # type: ignore[call-arg]
    except TypeError as e:
        raise TypeError(f"open_transport({kind!r}): {e}") from None



__all__ = ["NodeInputs", "NodeOutputs", "NodeDied", "Transport", "TransportError", "open_transport", "accepts",
           "REPLY_TYPES", "BUILD_CAN", "INPROC_LIB", "INPROC_LIB_DOUBLE", "INPROC_LIB_FIXED", "NODE_EXE"]
