"""Node core (fsw_node.c) fault handling, through the in-process port (libfsw_inproc.so).

Every malformed or unexpected frame of docs/icd.md's fault table is sent to a node and the
defined behaviour is checked: what the node answers, which counter moved, which FSW_FAULT_CAN_*
bit the next telemetry carries.
"""
from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest

from sil.can_defs import ID_BLOCK, load_defs, mission_time_ms
from sil._fsw_abi import FSW_CAN_FRAME_EXT as FRAME_EXT
from sil._fsw_abi import FSW_CAN_FRAME_RTR as FRAME_RTR
from sil.fswlib import FswLib, InprocNode
from sil.transport import INPROC_LIB, INPROC_LIB_DOUBLE, NODE_EXE, TransportError

DEFS = load_defs()
M = DEFS.messages
FAULT_MAG_INVALID = 1 << 0
FAULT_CAN_BAD_FRAME, FAULT_CAN_COUNTER, FAULT_CAN_MISSING = 1 << 12, 1 << 13, 1 << 14
FAULT_TIME = 1 << 16
DAY_S = 86400
REPLY = ["DIPOLE", "TLM_STATUS", "TLM_GUID", "TLM_Q_TARGET", "TLM_Q_EST", "TLM_RATE", "TLM_GUID2"]

R = [6711e3, 0.0, 0.0]
V = [0.0, 7706.0 * math.cos(0.9), 7706.0 * math.sin(0.9)]


@pytest.fixture(scope="module", params=["float", "double"])
def lib(request: pytest.FixtureRequest) -> FswLib:
    return FswLib(INPROC_LIB if request.param == "float" else INPROC_LIB_DOUBLE)


def frame(name: str, values: list, node: int = 1, dlc: int = 8, flags: int = FRAME_EXT) -> tuple:
    data, clamped = M[name].encode(values)
    assert clamped == ()
    return (M[name].frame_id(node), dlc, flags, data)


def mag(counter: int, node: int = 1, b: tuple = (20e-6, -5e-6, 30e-6), status: int = 0) -> tuple:
    return frame("MAG", [*b, status, counter & 0xFF], node)


def tick(counter: int, t_s: float | None = None) -> tuple:
    """TICK of `counter` (sent modulo 2^24) at t_s seconds (default: counter seconds)."""
    return frame("TICK", [counter % 2**24, mission_time_ms(float(counter) if t_s is None else t_s)], 0)


def sensors(counter: int, node: int = 1, att: bool = True) -> list[tuple]:
    out = [mag(counter, node), frame("GNSS_POS", R, node), frame("GNSS_VEL", V, node),
           frame("REL_POS", [120.0, 1.0, -2.0], node), frame("REL_VEL", [0.05, 0.0, 0.01], node)]
    if att:
        out += [frame("ATT_Q", [0.0, 0.0, 0.0, 1.0], node), frame("ATT_RATE", [0.001, 0.0, 0.0], node)]
    return out


def decode_reply(frames: list[tuple[int, bytes]], node: int = 1) -> dict[str, dict]:
    """Reply frames by message name, checking ids, order and that each appears once."""
    names = []
    out: dict[str, dict] = {}
    for aid, data in frames:
        msg, n = DEFS.lookup(aid)
        assert msg is not None and n == node, hex(aid)
        names.append(msg.name)
        vals, bad = msg.decode_dict(data)
        assert bad == ()
        out[msg.name] = vals
    assert names == REPLY
    return out


def new_node(lib: FswLib, node_id: int = 1, free_run: bool = False, **cfg: float) -> InprocNode:
    return InprocNode(lib, node_id, cfg, free_run=free_run)


def cycle(n: InprocNode, frames: list[tuple]) -> list[tuple[int, bytes]]:
    assert n.push(frames) == len(frames)
    n.run()
    return n.pop()


def changed(before: dict, after: dict) -> dict:
    return {k: after[k] - before[k] for k in after if after[k] != before[k]}


# ------------------------------------------------------------------ nominal
def test_one_cycle_per_tick_with_the_ticks_counter(lib: FswLib) -> None:
    n = new_node(lib)
    rep = decode_reply(cycle(n, sensors(41) + [tick(41)]))
    assert rep["DIPOLE"]["counter"] == 41
    assert all(rep[k]["counter"] == 41 for k in REPLY[1:])
    assert rep["TLM_STATUS"]["faults"] & (FAULT_CAN_BAD_FRAME | FAULT_CAN_COUNTER | FAULT_CAN_MISSING) == 0
    c = n.counters()
    assert (c["cycles"], c["accepted"], c["tx_frames"], c["rx_frames"]) == (1, 8, 7, 8)
    # sensor frames alone never run a cycle
    assert cycle(n, sensors(42)) == []
    assert n.counters()["cycles"] == 1
    rep = decode_reply(cycle(n, [tick(42)]))
    assert rep["DIPOLE"]["counter"] == 42
    # counters wider than a frame's field: the reply carries the low bits
    rep = decode_reply(cycle(n, sensors(0x12345) + [tick(0x12345)]))
    assert rep["DIPOLE"]["counter"] == 0x2345 and rep["TLM_RATE"]["counter"] == 0x45
    assert rep["TLM_GUID2"]["counter"] == 0x45
    # the paper's guidance: no learning (gain 1), no mean drift (the steered C1 is the instantaneous one)
    assert rep["TLM_GUID2"]["gain"] == 1.0 and rep["TLM_GUID2"]["mean_valid"] == 0
    assert rep["TLM_GUID2"]["c1_raw_m"] == rep["TLM_GUID"]["c1_m"] != 0.0


def test_reply_carries_what_the_cycle_computed(lib: FswLib) -> None:
    """Truth attitude frames go through the cycle unchanged: the attitude and rate in use come back."""
    n = new_node(lib, att_source=0.0)
    q = [0.1, -0.2, 0.3, math.sqrt(1 - 0.14)]
    w = [0.002, -0.001, 0.0005]
    f = sensors(1, att=False) + [frame("ATT_Q", q), frame("ATT_RATE", w), tick(1)]
    rep = decode_reply(cycle(n, f))
    qe = [rep["TLM_Q_EST"][k] for k in ("qe_x", "qe_y", "qe_z", "qe_w")]
    we = [rep["TLM_RATE"][k] for k in ("we_x_rad_s", "we_y_rad_s", "we_z_rad_s")]
    assert np.allclose(qe, q, atol=2 / 8191) or np.allclose(qe, -np.array(q), atol=2 / 8191)
    assert np.allclose(we, w, atol=2 * 2**-16)
    assert rep["TLM_STATUS"]["mode"] in (0, 1, 2, 3)


def test_same_frames_same_bytes(lib: FswLib) -> None:
    seq = [sensors(k) + [tick(k)] for k in range(30)]
    a, b = new_node(lib), new_node(lib)
    assert [cycle(a, f) for f in seq] == [cycle(b, f) for f in seq]


# ------------------------------------------------------------------ malformed frames
def test_wrong_length_is_dropped_counted_and_flagged(lib: FswLib) -> None:
    n = new_node(lib)
    cycle(n, sensors(1) + [tick(1)])
    before = n.counters()
    short = mag(2)[:1] + (7,) + mag(2)[2:]
    rep = decode_reply(cycle(n, [short] + sensors(2)[1:] + [tick(2)]))
    d = changed(before, n.counters())
    assert d["bad_length"] == 1
    assert d["missing_sensor"] == 1          # the only MAG of the cycle was the bad one
    assert rep["TLM_STATUS"]["faults"] & FAULT_CAN_BAD_FRAME
    assert rep["TLM_STATUS"]["faults"] & FAULT_CAN_MISSING
    # the flags belong to that cycle only
    rep = decode_reply(cycle(n, sensors(3) + [tick(3)]))
    assert rep["TLM_STATUS"]["faults"] & (FAULT_CAN_BAD_FRAME | FAULT_CAN_MISSING) == 0


def test_remote_frame_and_empty_frame_are_wrong_length(lib: FswLib) -> None:
    n = new_node(lib)
    rtr = (M["MAG"].frame_id(1), 8, FRAME_EXT | FRAME_RTR, bytes(8))
    empty = (M["GNSS_POS"].frame_id(1), 0, FRAME_EXT, bytes(8))
    long_tick = tick(1)[:1] + (9,) + tick(1)[2:]
    assert cycle(n, [rtr, empty, long_tick]) == []      # a malformed tick runs nothing
    c = n.counters()
    assert c["bad_length"] == 3 and c["cycles"] == 0


def test_unknown_and_unexpected_ids(lib: FswLib) -> None:
    n = new_node(lib)
    before = n.counters()
    odd = [(ID_BLOCK | 0x7F00 | 1, 8, FRAME_EXT, bytes(8)),           # undefined type, for us
           (ID_BLOCK | 0x7F00 | 0, 8, FRAME_EXT, bytes(8)),           # undefined type, broadcast
           frame("DIPOLE", [0.0, 0.0, 0.0, 5], node=1),              # a node frame with our id: duplicate node id
           frame("MAG", [1e-6, 0.0, 0.0, 0, 1], node=0)]             # a sensor frame broadcast
    rep = decode_reply(cycle(n, odd + sensors(1) + [tick(1)]))
    assert changed(before, n.counters())["unknown_id"] == 4
    assert rep["TLM_STATUS"]["faults"] & FAULT_CAN_BAD_FRAME


def test_foreign_frames_are_ignored_without_a_fault(lib: FswLib) -> None:
    n = new_node(lib)
    cycle(n, sensors(1) + [tick(1)])
    before = n.counters()
    foreign = [(0x123, 8, 0, bytes(8)),                               # 11-bit id
               (M["MAG"].frame_id(1), 8, 0, bytes(8)),               # our id value, but 11-bit flag
               (0x18FEF100, 8, FRAME_EXT, bytes(8)),                 # another 29-bit block
               mag(2, node=2), frame("DIPOLE", [0.1, 0.0, 0.0, 1], node=2)]   # the other satellite's traffic
    rep = decode_reply(cycle(n, foreign + sensors(2) + [tick(2)]))
    d = changed(before, n.counters())
    assert d["ignored"] == 5
    assert rep["TLM_STATUS"]["faults"] & (FAULT_CAN_BAD_FRAME | FAULT_CAN_COUNTER | FAULT_CAN_MISSING) == 0
    assert set(d) == {"ignored", "rx_frames", "accepted", "cycles", "tx_frames"}


def test_out_of_range_raw_value_drops_the_whole_frame(lib: FswLib) -> None:
    n = new_node(lib)
    good = M["ATT_Q"].encode([0.0, 0.0, 0.0, 1.0])[0]
    bad_q = bytes([0x00, 0x80]) + good[2:]          # q_x raw = -32768: outside [-1, 1]
    bad_status = bytearray(mag(1)[3])
    bad_status[6] = 7                               # MAG status 7: only 0 and 1 exist
    f = [(M["MAG"].frame_id(1), 8, FRAME_EXT, bytes(bad_status))] + sensors(1)[1:5] + [
        (M["ATT_Q"].frame_id(1), 8, FRAME_EXT, bad_q), frame("ATT_RATE", [0.0, 0.0, 0.0]), tick(1)]
    rep = decode_reply(cycle(n, f))
    c = n.counters()
    assert c["bad_range"] == 2
    assert c["missing_sensor"] == 2       # MAG gone; ATT_RATE without its ATT_Q
    assert rep["TLM_STATUS"]["faults"] & FAULT_CAN_BAD_FRAME and rep["TLM_STATUS"]["faults"] & FAULT_CAN_MISSING


# ------------------------------------------------------------------ counters and ticks
def test_counter_jump_runs_and_resynchronises(lib: FswLib) -> None:
    n = new_node(lib)
    cycle(n, sensors(5) + [tick(5)])
    rep = decode_reply(cycle(n, sensors(9) + [tick(9)]))
    assert rep["DIPOLE"]["counter"] == 9 and rep["TLM_STATUS"]["faults"] & FAULT_CAN_COUNTER
    rep = decode_reply(cycle(n, sensors(10) + [tick(10)]))
    assert rep["TLM_STATUS"]["faults"] & FAULT_CAN_COUNTER == 0
    decode_reply(cycle(n, sensors(3) + [tick(3)]))        # backwards (a harness restart) is a jump too
    c = n.counters()
    assert (c["counter_jump"], c["cycles"]) == (2, 4)
    # the very first tick may carry any counter
    m = new_node(lib)
    decode_reply(cycle(m, sensors(123456) + [tick(123456)]))
    assert m.counters()["counter_jump"] == 0


def test_duplicate_tick_runs_nothing_and_drops_its_sensor_frames(lib: FswLib) -> None:
    n = new_node(lib)
    cycle(n, sensors(7) + [tick(7)])
    assert cycle(n, sensors(7) + [tick(7)]) == []           # a replayed cycle: no second step, no answer
    c = n.counters()
    assert (c["duplicate_tick"], c["cycles"]) == (1, 1)
    rep = decode_reply(cycle(n, [tick(8)]))                 # the replay's MAG did not survive into tick 8
    c = n.counters()
    assert c["missing_sensor"] == 1 and c["counter_jump"] == 0
    assert rep["TLM_STATUS"]["faults"] & FAULT_CAN_COUNTER and rep["TLM_STATUS"]["faults"] & FAULT_CAN_MISSING


def test_stale_magnetometer_sample_is_dropped(lib: FswLib) -> None:
    n = new_node(lib)
    cycle(n, sensors(1) + [tick(1)])
    rep = decode_reply(cycle(n, [mag(1)] + sensors(2)[1:] + [tick(2)]))   # MAG of the previous cycle
    c = n.counters()
    assert c["stale_sensor"] == 1 and c["missing_sensor"] == 0
    assert rep["TLM_STATUS"]["faults"] & FAULT_CAN_COUNTER


def test_missing_sensor_frames(lib: FswLib) -> None:
    n = new_node(lib)
    rep = decode_reply(cycle(n, [tick(1)]))                  # nothing at all: only MAG is expected
    assert n.counters()["missing_sensor"] == 1 and rep["TLM_STATUS"]["faults"] & FAULT_CAN_MISSING
    half_pairs = [mag(2), frame("GNSS_POS", R), frame("REL_VEL", [0.0, 0.0, 0.0]),
                  frame("ATT_Q", [0.0, 0.0, 0.0, 1.0]), tick(2)]
    decode_reply(cycle(n, half_pairs))
    assert n.counters()["missing_sensor"] == 1 + 3
    # whole pairs absent are not a fault (a lower-rate GNSS, no star tracker in EKF mode)
    rep = decode_reply(cycle(n, [mag(3), tick(3)]))
    assert n.counters()["missing_sensor"] == 4 and rep["TLM_STATUS"]["faults"] & FAULT_CAN_MISSING == 0


def test_repeated_sensor_frame_later_one_wins(lib: FswLib) -> None:
    """Node A gets every MAG twice (first a wrong value), node B once with the right one: same answers."""
    a, b = new_node(lib), new_node(lib)
    rng = np.random.default_rng(5)
    for k in range(1, 25):
        bk = tuple(rng.uniform(-40e-6, 40e-6, 3))
        rest = sensors(k)[1:] + [tick(k)]
        ra = cycle(a, [mag(k, b=(50e-6, 50e-6, 50e-6)), mag(k, b=bk)] + rest)
        rb = cycle(b, [mag(k, b=bk)] + rest)
        assert ra == rb
    assert a.counters()["duplicate_sensor"] == 24 and b.counters()["duplicate_sensor"] == 0


def test_invalid_magnetometer_sample_is_not_used(lib: FswLib) -> None:
    """status INVALID = no sample: the same answers as sending no MAG, minus the missing-frame fault."""
    a, b = new_node(lib), new_node(lib)
    for k in range(1, 10):
        rest = sensors(k)[1:] + [tick(k)]
        if k % 3 == 0:
            ra = decode_reply(cycle(a, [mag(k, b=(1e-5, 1e-5, 1e-5), status=1)] + rest))
            rb = decode_reply(cycle(b, rest))
            rb["TLM_STATUS"]["faults"] &= ~FAULT_CAN_MISSING
            assert ra == rb
        else:
            assert cycle(a, sensors(k) + [tick(k)]) == cycle(b, sensors(k) + [tick(k)])
    assert a.counters()["sensor_invalid"] == 3 and a.counters()["missing_sensor"] == 0


def test_node_keeps_answering_after_garbage(lib: FswLib) -> None:
    rng = np.random.default_rng(11)
    n = new_node(lib)
    ids = [m.frame_id(1) for m in M.values()] + [ID_BLOCK | 0x7F01, 0x7FF, 0x1FFFFFFF]
    for k in range(1, 60):
        junk = [(int(rng.choice(ids)), int(rng.integers(0, 9)), int(rng.choice([0, FRAME_EXT, FRAME_EXT | FRAME_RTR])),
                 rng.integers(0, 256, 8, dtype=np.uint8).tobytes()) for _ in range(5)]
        junk = [j for j in junk if j[0] != M["TICK"].frame_id(0)]
        rep = decode_reply(cycle(n, junk + sensors(k) + [tick(k)]))
        assert rep["DIPOLE"]["counter"] == k
    c = n.counters()
    assert c["cycles"] == 59
    assert sum(c[k] for k in ("bad_length", "unknown_id", "bad_range", "ignored", "duplicate_sensor")) > 0


def test_receive_queue_overflow_is_counted(lib: FswLib) -> None:
    n = new_node(lib)
    f = [mag(1)] * 300
    assert n.push(f) == 256
    c = n.counters()
    assert c["rx_overflow"] == 44


# ------------------------------------------------------------------ mission time
def test_harness_time_encoding_is_exact_integer_ms() -> None:
    assert mission_time_ms(0.0) == 0 and mission_time_ms(7) == 7000
    assert mission_time_ms(np.float64(0.3)) == 300 and mission_time_ms(np.int64(2)) == 2000
    # k * dt as the runner computes it, 10 years at the shortest period: still whole ms
    k = 3650 * DAY_S * 100 + 7
    assert mission_time_ms(k * 0.01) == k * 10
    assert mission_time_ms(k * 0.1) == k * 100
    for bad in (0.0005, 1.0001, -1.0, math.nan, math.inf, "1", True):
        with pytest.raises(ValueError):
            mission_time_ms(bad)   # type: ignore[arg-type]
    # the frame carries the integer exactly, up to 2^40 - 1 ms
    t = M["TICK"]
    for t_ms in (0, 2**32 - 1, 2**32, 3650 * DAY_S * 1000 + 10, 2**40 - 1):
        vals, bad = t.decode(t.encode([5, t_ms])[0])
        assert vals == [5, t_ms] and bad == ()
    assert t.encode([5, 2**40])[1] == ("t_ms",)


@pytest.mark.parametrize("days", [1, 30, 365, 3650])
@pytest.mark.parametrize("dt_s", [0.01, 0.1, 1.0])
def test_node_runs_months_of_mission_time(lib: FswLib, days: int, dt_s: float) -> None:
    """Over the wire: 40 ticks around midnight of day 1/30/365/3650 at 10 ms, 0.1 s, 1 s. Every
    tick is a new time (no TIME fault), every magnetometer sample is used (no MAG_INVALID: with
    float seconds the ticks collapsed from day 1.7 at 10 ms, day 12.7 at 0.1 s)."""
    n = new_node(lib, dt_s=dt_s)
    k0 = round(days * DAY_S / dt_s) - 20
    for k in range(k0, k0 + 40):
        rep = decode_reply(cycle(n, sensors(k) + [tick(k, k * dt_s)]))
        assert rep["TLM_STATUS"]["faults"] & (FAULT_TIME | FAULT_MAG_INVALID | FAULT_CAN_COUNTER) == 0, k
        assert rep["DIPOLE"]["counter"] == k & 0xFFFF
    c = n.counters()
    assert (c["cycles"], c["time_faults"], c["counter_jump"], c["stale_sensor"]) == (40, 0, 0, 0)


def test_tick_counter_wraps_without_a_jump(lib: FswLib) -> None:
    """The 24-bit TICK counter wraps every 2^24 cycles (46.6 h at 10 ms): 2^24 - 1 -> 0 is the
    expected successor; the replies' 16- and 8-bit counters and the MAG's wrap with it."""
    n = new_node(lib)
    for k in range(2**24 - 3, 2**24 + 3):
        rep = decode_reply(cycle(n, sensors(k) + [tick(k)]))
        assert rep["DIPOLE"]["counter"] == k & 0xFFFF and rep["TLM_RATE"]["counter"] == k & 0xFF
        assert rep["TLM_STATUS"]["faults"] & (FAULT_CAN_COUNTER | FAULT_TIME) == 0
    c = n.counters()
    assert (c["counter_jump"], c["stale_sensor"], c["cycles"]) == (0, 0, 6)


def test_time_jumps_over_the_wire(lib: FswLib) -> None:
    """Duplicate, backward and too-far-forward tick times: the cycle still runs and answers, on
    the dead-reckoned time, with TIME in its telemetry and counted; a forward jump within 100
    periods (lost ticks) is not a time fault."""
    n = new_node(lib)
    decode_reply(cycle(n, sensors(1) + [tick(1, 1000.0)]))
    for k, t_s, fault in [(2, 1000.0, True),        # duplicate time, new counter
                          (3, 900.0, True),         # backwards
                          (4, 1003.0, False),       # the dead-reckoned 1003 s: on track again
                          (5, 1003.0 + 101, True),  # more than 100 periods ahead
                          (6, 1005.0, False),
                          (7, 1050.0, False)]:      # 45 periods ahead: accepted
        rep = decode_reply(cycle(n, sensors(k) + [tick(k, t_s)]))
        assert bool(rep["TLM_STATUS"]["faults"] & FAULT_TIME) == fault, k
        assert rep["TLM_STATUS"]["faults"] & FAULT_MAG_INVALID == 0, k
    assert n.counters()["time_faults"] == 3


# ------------------------------------------------------------------ free-running
def test_free_run_numbers_its_own_cycles_and_ignores_ticks(lib: FswLib) -> None:
    n = new_node(lib, free_run=True)
    assert cycle(n, sensors(99) + [tick(99)]) == []          # a TICK runs nothing
    assert n.counters()["ignored"] == 1
    for k in range(3):
        if k:
            n.push(sensors(77))                              # MAG counters are not checked in free-run
            n.run()
        assert n.run_cycle(float(k)) == 0
        rep = decode_reply(n.pop())
        assert rep["DIPOLE"]["counter"] == k
    c = n.counters()
    assert c["cycles"] == 3 and c["stale_sensor"] == 0
    assert new_node(lib).run_cycle(0.0) == -3                # FSW_ERR_INPUT: not free-running


# ------------------------------------------------------------------ configuration
def test_torquer_limit_is_the_hardwares_not_the_configs(lib: FswLib, tmp_path) -> None:
    """m_max_Am2 above the torquer's hard limit (fsw/port/hw/fsw_hw.h, 0.3 A m^2) is refused with
    that reason, in-process and by the node program; at or below it the node runs."""
    for bad in (0.45, 0.3001, 100.0):
        with pytest.raises(TransportError, match=r"m_max_Am2.*hard limit.*accepted: 1e-06 \.\. 0\.3"):
            new_node(lib, m_max_Am2=bad)
    for ok in (0.3, 0.1):
        n = new_node(lib, m_max_Am2=ok)
        rep = decode_reply(cycle(n, sensors(1) + [tick(1)]))
        assert rep["TLM_RATE"]["act_limit_count"] == 0
    cfg = tmp_path / "node1.cfg"
    cfg.write_text("att_source = 0\nm_max_Am2 = 0.45\n")
    r = subprocess.run([str(NODE_EXE), "--can", "vcan0", "--node", "1", "--config", str(cfg)],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert f"{cfg}:2: 'm_max_Am2 = 0.45' rejected: above the torquer's hard limit" in r.stderr


def test_config_errors_name_the_key(lib: FswLib) -> None:
    with pytest.raises(TransportError, match="no_such_key"):
        new_node(lib, no_such_key=1.0)
    with pytest.raises(TransportError, match="dt_s"):
        new_node(lib, dt_s=-1.0)
    with pytest.raises(TransportError, match="contradicts node id 1"):
        InprocNode(lib, 1, {"node_id": 2.0})
    with pytest.raises(TransportError, match="only 1 .. 254"):
        new_node(lib, 255)
    with pytest.raises(TransportError, match="needs slot_mode = 1"):
        new_node(lib, 3)
    InprocNode(lib, 3, {"node_id": 3.0, "slot_mode": 1.0}).close()      # a swarm node
    n = InprocNode(lib, 2, {"node_id": 2.0, "dt_s": 0.5})
    rep = decode_reply(cycle(n, sensors(1, node=2) + [tick(1)]), node=2)
    assert rep["DIPOLE"]["counter"] == 1
