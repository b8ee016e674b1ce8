"""The "inproc" transports: the flight code in this process (build/can/libfsw_inproc*.so).

- bus="direct" (transport "inproc", the default): the harness's side of the bus is in the library
  as well (fsw_inproc_bus_cycle, fsw/port/inproc.c): one foreign call per control cycle encodes the
  sensor frames and the TICK, hands every node what its acceptance filter takes, runs the nodes,
  decodes their replies and formats the cycle's candump lines (_DirectBus).
- bus="python-can" (transport "inproc-bus"): the frames travel over python-can's `virtual` bus
  between a harness-side and a node-side bus, a Message per frame; the node side applies each
  node's acceptance filter and hands a cycle's frames to the library in one call per node.

Both send the same frames in the same order and write the same candump log, byte for byte
(tests/py/test_sil_fastpath.py); with [faults] both take the injector's path (sil/faults.py), which
decides frame by frame what each side receives.
"""
from __future__ import annotations

import ctypes
import time
import uuid
from pathlib import Path
from typing import Any

import can
import numpy as np
from can.interfaces.virtual import VirtualBus

from sil import _fsw_abi as abi
from sil.fswlib import FRAME_SIZE, FRAME_STRUCT, FswLib, InprocNode
from sil.transport import (BABBLE_FRAMES_PER_CYCLE, INPROC_LIB, INPROC_LIB_DOUBLE, INPROC_LIB_FIXED, REPLY_TYPES, NodeInputs,
                           NodeOutputs, Transport, TransportError, _Collector, _floats, _Frames, accepts)

# the frame pairs of a node's inputs: (values of the first, of the second, their NodeInputs fields)
_GNSS = (3, 3, "r_eci_m", "v_eci_m_s")
_REL = (3, 3, "rel_pos_m", "rel_vel_m_s")
_ATT = (4, 3, "q_body_orb", "rate_body_orb_rad_s")
NODE_RX_MAX = abi.FSW_INPROC_BUS_NODE_RX_MAX    # frames a node receives per cycle (its receive FIFO)
ROW = abi.FSW_INPROC_BUS_REPLY_VALUES_MAX       # a node's row of reply values in fsw_inproc_cycle_t


# ====================================================================== the in-library bus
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
        sigs: list[abi.fsw_inproc_signal_t] = []
        cmsgs = (abi.fsw_inproc_message_t * len(msgs))()
        self.signal_names: list[str] = []
        slot_off: dict[str, int] = {}
        for i, m in enumerate(msgs):
            reply = m.name in REPLY_TYPES
            cmsgs[i] = abi.fsw_inproc_message_t(base_id=m.base_id, first_signal=len(sigs), n_signals=len(m.signals),
                                  counter_signal=m.names.index("counter") if reply else abi.FSW_INPROC_BUS_NO_COUNTER,
                                  reply_slot=REPLY_TYPES.index(m.name) if reply else abi.FSW_INPROC_BUS_NOT_A_REPLY)
            for sg in m.signals:
                sigs.append(abi.fsw_inproc_signal_t(scale=sg.scale, raw_min=sg.raw_min, raw_max=sg.raw_max, nan_raw=sg.nan_raw,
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
        self.o_c1raw, self.o_gain = at("TLM_GUID2", "c1_raw_m"), at("TLM_GUID2", "gain")
        self.o_mvalid = at("TLM_GUID2", "mean_valid")
        csigs = (abi.fsw_inproc_signal_t * len(sigs))(*sigs)
        err = ctypes.create_string_buffer(256)
        h = self.lib.fsw_inproc_bus_create(csigs, len(sigs), cmsgs, len(msgs), len(REPLY_TYPES), channel.encode(),
                                           err, len(err))
        if not h:
            raise TransportError(f"in-library bus: {err.value.decode()}")
        self.h: int | None = h
        self._final_clamped: dict[str, int] = {}
        self.io = io = abi.fsw_inproc_cycle_t()
        self.io_addr = ctypes.addressof(io)
        self.values = np.ctypeslib.as_array(io.values)
        self.rows = np.ctypeslib.as_array(io.reply_values)
        self.tx_msg_addr = self.io_addr + abi.fsw_inproc_cycle_t.tx_msg.offset
        self.tx_node_addr = self.io_addr + abi.fsw_inproc_cycle_t.tx_node.offset
        self.frames_addr = self.io_addr + abi.fsw_inproc_cycle_t.frames.offset
        self.log_addr = self.io_addr + abi.fsw_inproc_cycle_t.log_text.offset
        self.plans: dict[tuple[Any, ...], tuple[int, bytes, bytes]] = {}
        self.last_key: tuple[Any, ...] | None = None     # the plan now in io.tx_msg / io.tx_node
        self.cycle = self.lib.fsw_inproc_bus_cycle
        self.m_mag, self.m_gpos, self.m_gvel = self.index["MAG"], self.index["GNSS_POS"], self.index["GNSS_VEL"]
        self.m_rpos, self.m_rvel = self.index["REL_POS"], self.index["REL_VEL"]
        self.m_attq, self.m_attw, self.m_tick = self.index["ATT_Q"], self.index["ATT_RATE"], self.index["TICK"]
        self.m_isl = self.index["ISL_SLOT"]
        # InprocTransport._exchange_direct writes the values in _Frames.inputs' order (_Frames checks it)

    def outputs(self, counter: int, n_nodes: int) -> list[NodeOutputs | None]:
        """Every node's NodeOutputs from the reply values of a nominal cycle (arrays: views of one copy)."""
        a = self.rows[:n_nodes * ROW].copy()
        r = a.tolist()
        out: list[NodeOutputs | None] = []
        for b in range(0, n_nodes * ROW, ROW):
            dp, qt, qe, w = b + self.o_dip, b + self.o_qt, b + self.o_qe, b + self.o_w
            out.append(NodeOutputs(counter, a[dp:dp + 3], int(r[b + self.o_mode]), int(r[b + self.o_faults]),
                                   a[qt:qt + 4], a[qe:qe + 4], a[w:w + 3], r[b + self.o_areq], r[b + self.o_aest],
                                   r[b + self.o_c1], r[b + self.o_u], int(r[b + self.o_ekf]), r[b + self.o_sig],
                                   int(r[b + self.o_act]), r[b + self.o_c1raw], r[b + self.o_gain],
                                   int(r[b + self.o_mvalid])))
        return out

    def plan(self, key: tuple[Any, ...]) -> tuple[int, bytes, bytes]:
        """(frame count, message indices, node ids) of a cycle sending the frames that key names:
        per node (mag, gnss, rel, attitude, isl), in the order of _Frames.inputs, then the TICK."""
        msg: list[int] = []
        node: list[int] = []
        for j in range(len(key) // 5):
            mag, gnss, rel, att, isl = key[5 * j:5 * j + 5]
            mine = ([self.m_mag] * mag + [self.m_gpos, self.m_gvel] * gnss + [self.m_rpos, self.m_rvel] * rel
                    + [self.m_attq, self.m_attw] * att + [self.m_isl] * isl)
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



# ====================================================================== python-can's virtual bus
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



# ====================================================================== the transport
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
        libs = {"float": INPROC_LIB, "double": INPROC_LIB_DOUBLE, "fixed": INPROC_LIB_FIXED}
        if precision not in libs:
            raise TransportError(f"precision must be one of {', '.join(libs)}, got {precision!r}")
        if bus not in INPROC_BUSES:
            raise TransportError(f"bus must be one of {', '.join(INPROC_BUSES)}, got {bus!r}")
        self.name = ("inproc" if bus == "direct" else "inproc-bus") + ("" if precision == "float" else f" ({precision})")
        super().__init__(node_configs, log_path, "inproc0", log_frames)
        self._nodes: list[InprocNode] = []
        self._bus_h = self._bus_n = None
        self._direct: _DirectBus | None = None
        try:
            self.lib = FswLib(lib if lib is not None else libs[precision])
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
        self._inbuf = [bytearray(FRAME_SIZE * NODE_RX_MAX) for _ in self._nodes]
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
        # node side: each node's acceptance filter, up to its receive FIFO, then one library call per node
        n_nodes = self.n_nodes
        n_in = [0] * n_nodes
        bufs = self._inbuf
        pack = FRAME_STRUCT.pack_into
        while (m := bus_n.recv(0)) is not None:
            aid, ext = m.arbitration_id, m.is_extended_id
            fl = abi.FSW_CAN_FRAME_EXT | (abi.FSW_CAN_FRAME_RTR if m.is_remote_frame else 0)
            data = bytes(m.data)
            if len(data) != abi.FSW_CAN_DLC:
                data = data.ljust(abi.FSW_CAN_DLC, b"\0")
            for j in range(n_nodes):
                if n_in[j] < NODE_RX_MAX and accepts(j + 1, aid, ext):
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
            for new, a, b, (na, nb, name_a, name_b) in ((gnss, inp.r_eci_m, inp.v_eci_m_s, _GNSS),
                                                        (rel, inp.rel_pos_m, inp.rel_vel_m_s, _REL), (att, q, w, _ATT)):
                if new:                         # two frames of na and nb values
                    if len(a) != na or len(b) != nb:
                        _floats(a, na, name_a), _floats(b, nb, name_b)      # raises, naming the field
                    v[o:o + na] = a
                    v[o + na:o + na + nb] = b
                    o += na + nb
            isl = inp.isl is not None
            if isl:
                v[o:o + 3] = _floats(inp.isl, 3, "isl")
                v[o + 3] = counter & 0xFF
                o += 4
            key += (mag, gnss, rel, att, isl)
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
            mine = [(a, d) for a, d in delivered if accepts(j + 1, a, True)][:NODE_RX_MAX]
            buf = b"".join(FRAME_STRUCT.pack(a, abi.FSW_CAN_DLC, abi.FSW_CAN_FRAME_EXT, d) for a, d in mine)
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



__all__ = ["InprocTransport", "INPROC_BUSES"]
