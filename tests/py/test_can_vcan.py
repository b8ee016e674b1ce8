"""The fsw_node program over real SocketCAN (vcan0): parity with inproc, fault handling of the
process, SIGTERM, a dead node, a silent node, free-running pacing, candump.

Needs vcan0: `make test-vcan` runs this file inside the qemu VM of scripts/vm (this machine's
kernel has no SocketCAN); elsewhere it is skipped with the reason. Timeouts are generous: under
emulation a frame round trip is ~1 ms and Python starts slowly.
"""
from __future__ import annotations

import shutil
import signal
import subprocess
import time
from pathlib import Path

import can
import numpy as np
import pytest

from sil.can_defs import ID_BLOCK, ID_BLOCK_MASK, NODE_MASK, load_defs
from sil._fsw_abi import FSW_CAN_FRAME_EXT as FRAME_EXT
from sil._fsw_abi import FSW_CAN_FRAME_RTR as FRAME_RTR
from sil._fsw_abi import FSW_NODE_REPLY_FRAMES as REPLY
from sil.fswlib import FswLib, InprocNode
from sil.synthetic import synthetic_inputs
from sil.transport import INPROC_LIB, NODE_EXE, NodeDied, accepts, open_transport
from sil.vcan import parse_node_counters

IFACE = "vcan0"
pytestmark = pytest.mark.skipif(not Path("/sys/class/net", IFACE).exists(),
                                reason="no vcan0 on this kernel: `make test-vcan` runs these tests in the qemu VM")
DEFS = load_defs()
M = DEFS.messages
CFG = [{"att_source": 0.0}, {"att_source": 0.0}]
OPTS = {"reply_timeout_s": 5.0, "start_timeout_s": 60.0}


def same_output(a: object, b: object) -> bool:
    for k in a.__dataclass_fields__:
        x, y = getattr(a, k), getattr(b, k)
        if not (np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y):
            return False
    return True


def sent_and_received(log: Path) -> tuple[list, dict[int, list]]:
    sent, recv = [], {}
    for m in can.LogReader(str(log)):
        key = (m.arbitration_id, bytes(m.data))
        if m.is_rx:
            recv.setdefault(m.arbitration_id & NODE_MASK, []).append(key)
        else:
            sent.append(key)
    return sent, recv


def test_inproc_and_vcan_give_identical_results(tmp_path: Path) -> None:
    seq = synthetic_inputs(60, np.random.default_rng(7))
    res = {}
    for kind in ("inproc", "vcan"):
        log = tmp_path / f"{kind}.log"
        with open_transport(kind, CFG, log, **(OPTS if kind == "vcan" else {})) as tr:
            outs = [tr.exchange(k, t, ins) for k, t, ins in seq]
        st = tr.stats()
        res[kind] = (outs, st, sent_and_received(log))
    (oi, si, (ti, ri)), (ov, sv, (tv, rv)) = res["inproc"], res["vcan"]
    assert sv["missed_ticks"] == 0 and sv["bad"] == 0 and sv["late"] == 0
    assert sv["exit_codes"] == [0, 0]                       # SIGTERM: clean exit
    for pi, pv in zip(oi, ov):
        for a, b in zip(pi, pv):
            assert a is not None and b is not None
            assert same_output(a, b)                         # every field, bit for bit
    assert ti == tv                                          # the same frames went out, in order
    assert ri == rv                                          # and the same came back from each node
    for ci, cv in zip(si["nodes"], sv["nodes"]):
        assert cv is not None
        assert {k: ci[k] for k in cv if k in ci} == {k: cv[k] for k in cv if k in ci}


# ------------------------------------------------------------------ the process, frame by frame
class Proc:
    def __init__(self, tmp: Path, node: int, cfg: str = "att_source = 0\n", *mode: str) -> None:
        self.cfg = tmp / f"n{node}.cfg"
        self.cfg.write_text(cfg)
        self.out = tmp / f"n{node}.out"
        self.p = subprocess.Popen([str(NODE_EXE), "--can", IFACE, "--node", str(node), "--config", str(self.cfg),
                                   *mode], stdout=open(self.out, "wb"), stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 60
        while b"fsw_node: ready" not in self.out.read_bytes():
            assert self.p.poll() is None, self.out.read_text()
            assert time.monotonic() < deadline, "node not ready"
            time.sleep(0.02)

    def stop(self) -> tuple[int, dict]:
        self.p.send_signal(signal.SIGTERM)
        rc = self.p.wait(timeout=30)
        return rc, parse_node_counters(self.out)


def frame(name: str, values: list, node: int = 1) -> tuple:
    return (M[name].frame_id(node), 8, FRAME_EXT, M[name].encode(values)[0])


def sensors(k: int, node: int = 1) -> list[tuple]:
    return [frame("MAG", [2e-5, -5e-6, 3e-5, 0, k & 0xFF], node), frame("GNSS_POS", [6711e3, 0.0, 0.0], node),
            frame("GNSS_VEL", [0.0, 4790.0, 6037.0], node), frame("REL_POS", [120.0, 1.0, -2.0], node),
            frame("REL_VEL", [0.05, 0.0, 0.01], node)]


def tick(k: int) -> tuple:
    return frame("TICK", [k, 1000 * k], 0)


def fault_script() -> list[list[tuple]]:
    """Per cycle the frames to send: every fault class of docs/icd.md once or more."""
    mag = sensors(0)[0]
    out = [sensors(1) + [tick(1)]]
    out.append([(mag[0], 7, FRAME_EXT, mag[3])] + sensors(2)[1:] + [tick(2)])           # wrong length
    out.append([(mag[0], 0, FRAME_EXT | FRAME_RTR, bytes(8))] + sensors(3) + [tick(3)])  # remote frame
    out.append([(ID_BLOCK | 0x7F01, 8, FRAME_EXT, bytes(8)), frame("DIPOLE", [0.0, 0.0, 0.0, 1])]
               + sensors(4) + [tick(4)])                                              # unknown / unexpected
    out.append([(0x123, 8, 0, bytes(8)), (0x18FEF100, 8, FRAME_EXT, bytes(8))] + sensors(5)[:1]
               + [tick(5)])                                                           # foreign frames; MAG only
    out.append(sensors(9) + [tick(9)])                                                  # counter jump
    out.append(sensors(9) + [tick(9)])                                                  # duplicate tick
    out.append(sensors(9)[:1] + sensors(10)[1:2] + [tick(10)])                          # stale MAG, lone GNSS_POS
    bad = bytearray(sensors(11)[0][3])
    bad[0:2] = b"\x00\x80"                                                              # b_x raw -32768
    out.append([(mag[0], 8, FRAME_EXT, bytes(bad))] + sensors(11)[1:] + [tick(11)])    # out of range
    out.append(sensors(12) + sensors(12)[:1] + [tick(12)])                              # duplicate sensor
    out.append(sensors(13) + [tick(13)])
    return out


def test_process_fault_handling_matches_the_library(tmp_path: Path) -> None:
    script = fault_script()
    proc = Proc(tmp_path, 1)
    replies: list[list[tuple[int, bytes]]] = []
    with can.Bus(interface="socketcan", channel=IFACE, receive_own_messages=False,
                 can_filters=[{"can_id": ID_BLOCK, "can_mask": ID_BLOCK_MASK, "extended": True}]) as bus:
        for frames in script:
            for aid, dlc, fl, data in frames:
                bus.send(can.Message(arbitration_id=aid, is_extended_id=bool(fl & FRAME_EXT),
                                     is_remote_frame=bool(fl & FRAME_RTR), dlc=dlc,
                                     data=b"" if fl & FRAME_RTR else data[:dlc]))
            got: list[tuple[int, bytes]] = []
            while (m := bus.recv(timeout=1.0 if got else 3.0)) is not None:   # until the bus is quiet
                got.append((m.arbitration_id, bytes(m.data)))
            replies.append(got)
    rc, counters = proc.stop()
    assert rc == 0
    assert "fsw_node: exit on SIGTERM" in proc.out.read_text()
    # the same frames, filtered as the kernel filter of the port does, into the library
    node = InprocNode(FswLib(INPROC_LIB), 1, {"att_source": 0.0})
    lib_replies = []
    for frames in script:
        node.push([f for f in frames if accepts(1, f[0], bool(f[2] & FRAME_EXT))])
        node.run()
        lib_replies.append(node.pop())
    assert replies == lib_replies
    lc = node.counters()
    assert {k: counters[k] for k in lc if k in counters} == {k: lc[k] for k in lc if k in counters}
    assert [len(r) for r in replies] == [REPLY] * 6 + [0] + [REPLY] * 4   # the duplicate got no answer
    want = {"bad_length": 2, "unknown_id": 2, "counter_jump": 1, "duplicate_tick": 1, "stale_sensor": 1,
            "bad_range": 1, "duplicate_sensor": 1, "missing_sensor": 3, "cycles": 10}
    assert {k: counters[k] for k in want} == want


def test_dead_node_raises_node_died(tmp_path: Path) -> None:
    seq = synthetic_inputs(4, np.random.default_rng(1))
    with open_transport("vcan", CFG, tmp_path / "d.log", **OPTS) as tr:
        tr.exchange(*seq[0])
        tr.procs[1].kill()
        tr.procs[1].wait()
        with pytest.raises(NodeDied, match=r"node 2 .*killed by signal 9"):
            tr.exchange(*seq[1])
    assert tr.stats()["exit_codes"][0] == 0


def test_node_with_a_bad_config_dies_at_start_with_the_reason(tmp_path: Path) -> None:
    with pytest.raises(NodeDied, match=r"node 2 .*during start-up: exit status 2.*no_such_key"):
        open_transport("vcan", [{}, {"no_such_key": 1.0}], tmp_path / "c.log", **OPTS)


def test_silent_node_is_a_counted_miss_not_a_hang(tmp_path: Path) -> None:
    seq = synthetic_inputs(4, np.random.default_rng(1))
    with open_transport("vcan", CFG, tmp_path / "s.log", reply_timeout_s=1.0, start_timeout_s=60.0) as tr:
        assert all(o is not None for o in tr.exchange(*seq[0]))
        tr.procs[0].send_signal(signal.SIGSTOP)
        try:
            outs = tr.exchange(*seq[1])
        finally:
            tr.procs[0].send_signal(signal.SIGCONT)
        assert outs[0] is None and outs[1] is not None
        outs = tr.exchange(*seq[2])          # node 1 answers tick 1 late, then tick 2
        assert outs[0] is not None and outs[0].counter == 2
    st = tr.stats()
    assert st["missed_ticks"] == 1 and st["late"] == REPLY     # the late tick's whole reply
    assert st["exit_codes"] == [0, 0]


def test_free_running_node_paces_itself(tmp_path: Path) -> None:
    proc = Proc(tmp_path, 2, "dt_s = 0.2\n", "--free-run")
    counters = []
    with can.Bus(interface="socketcan", channel=IFACE,
                 can_filters=[{"can_id": M["DIPOLE"].frame_id(2), "can_mask": 0x1FFFFFFF, "extended": True}]) as bus:
        bus.send(can.Message(arbitration_id=tick(50)[0], data=tick(50)[3], is_extended_id=True))  # ignored
        deadline = time.monotonic() + 20.0
        while len(counters) < 5 and time.monotonic() < deadline:
            m = bus.recv(timeout=2.0)
            if m is not None:
                counters.append(M["DIPOLE"].decode(m.data)[0][3])
    rc, c = proc.stop()
    assert rc == 0
    assert len(counters) == 5 and counters == list(range(counters[0], counters[0] + 5))
    assert c["ignored"] >= 1 and c["missing_sensor"] == c["cycles"]      # nobody sent it a MAG


@pytest.mark.skipif(shutil.which("candump") is None, reason="can-utils (candump) not installed")
def test_candump_shows_the_traffic(tmp_path: Path) -> None:
    dump = tmp_path / "candump.log"
    cd = subprocess.Popen(["candump", "-L", IFACE], stdout=open(dump, "wb"), stderr=subprocess.STDOUT)
    time.sleep(1.0)
    seq = synthetic_inputs(5, np.random.default_rng(2))
    with open_transport("vcan", CFG, tmp_path / "t.log", **OPTS) as tr:
        for k, t, ins in seq:
            tr.exchange(k, t, ins)
        st = tr.stats()
    time.sleep(0.5)
    cd.send_signal(signal.SIGINT)
    cd.wait(timeout=10)
    lines = [line for line in dump.read_text().splitlines() if f" {IFACE} " in line]
    ticks = [line for line in lines if f"{M['TICK'].base_id:08X}#" in line]
    assert len(ticks) == 5
    assert len(lines) == st["tx"] + st["rx"]         # candump saw every frame both ways
