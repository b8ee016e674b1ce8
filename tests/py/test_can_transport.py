"""sil/transport.py: the API of interfaces.md, the inproc transport end to end, the candump log."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest

from sil import transport as T
from sil.can_defs import load_defs
from sil.synthetic import synthetic_inputs
from sil.transport import NodeInputs, NodeOutputs, TransportError, open_transport

DEFS = load_defs()
ROOT = Path(__file__).resolve().parents[2]
CFG = [{"att_source": 0.0}, {"att_source": 0.0}]


def run(tmp: Path, name: str, n: int = 40, **opts) -> tuple[list, dict, Path]:
    seq = synthetic_inputs(n, np.random.default_rng(3))
    log = tmp / f"{name}.log"
    with open_transport("inproc", CFG, log, **opts) as tr:
        # the library's build other than float is part of the name (summary.json's transport)
        p = opts.get("precision", "float")
        assert tr.name == "inproc" + ("" if p == "float" else f" ({p})")
        outs = [tr.exchange(k, t, ins) for k, t, ins in seq]
        st = tr.stats()
    return outs, st, log


def test_exchange_returns_every_nodes_answer(tmp_path: Path) -> None:
    outs, st, _ = run(tmp_path, "a")
    for k, pair in enumerate(outs):
        assert len(pair) == 2
        for o in pair:
            assert isinstance(o, NodeOutputs) and o.counter == k
            assert o.dipole_Am2.shape == (3,) and o.q_target_orb.shape == (4,) and o.q_est_orb.shape == (4,)
            assert o.rate_est_rad_s.shape == (3,)
            assert 0 <= o.mode <= 3 and 0 <= o.faults < 1 << 18
            assert all(np.isfinite([o.alpha_req_rad, o.alpha_est_rad, o.c1_m, o.u_req_m_s2, o.ekf_sigma_att_rad]))
            assert np.all(np.abs(o.dipole_Am2) <= 0.3 + 2**-16)     # the node saturates at m_max
    assert st["missed_ticks"] == 0 and st["bad"] == 0 and st["late"] == 0
    assert st["tx"] > 0 and st["rx"] == 40 * 2 * 7
    assert [c["cycles"] for c in st["nodes"]] == [40, 40]


def test_exchange_after_years_and_across_the_counter_wrap(tmp_path: Path) -> None:
    """The harness's cycle number is unbounded: the TICK carries it modulo 2^24, the replies'
    low bits still match it, and 10 years of mission time at 10 ms ticks is sent exactly."""
    seq = synthetic_inputs(8, np.random.default_rng(3))
    cfg = [{"att_source": 0.0, "dt_s": 0.01}, {"att_source": 0.0, "dt_s": 0.01}]
    k0 = 3650 * 86400 * 100 - 4          # 10 years of 10 ms cycles, far past 2^24
    with open_transport("inproc", cfg, tmp_path / "y.log") as tr:
        for j, (_, _, ins) in enumerate(seq):
            outs = tr.exchange(k0 + j, (k0 + j) * 0.01, ins)
            assert [o.counter for o in outs] == [k0 + j, k0 + j]
            assert all(o.faults & (1 << 16) == 0 for o in outs)
        k1 = 2**24 - 4
        for j, (_, _, ins) in enumerate(seq):
            outs = tr.exchange(k1 + j, 1e6 + j * 0.01, ins)   # a restarted source: counter and time
            assert all(o is not None for o in outs)
        st = tr.stats()
    assert st["missed_ticks"] == 0 and st["late"] == 0
    assert [c["counter_jump"] for c in st["nodes"]] == [1, 1]      # only the restart itself
    with pytest.raises(ValueError, match="whole number of milliseconds"):
        T._Frames(DEFS).tick_frame(1, 0.0001, [])


def test_inproc_is_deterministic_to_the_byte(tmp_path: Path) -> None:
    a, _, la = run(tmp_path, "a")
    b, _, lb = run(tmp_path, "b")
    assert la.read_bytes() == lb.read_bytes()
    for pa, pb in zip(a, b):
        for oa, ob in zip(pa, pb):
            for f in oa.__dataclass_fields__:
                x, y = getattr(oa, f), getattr(ob, f)
                assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y


def test_log_is_candump_format_with_every_frame(tmp_path: Path) -> None:
    _, st, log = run(tmp_path, "a", n=10)
    lines = log.read_text().splitlines()
    assert len(lines) == st["tx"] + st["rx"]
    assert all(line.startswith("(") and " inproc0 " in line and line[-1] in "TR" for line in lines)
    msgs = list(can.LogReader(str(log)))
    assert len(msgs) == len(lines)
    assert sum(not m.is_rx for m in msgs) == st["tx"]
    # cantools' own candump decoder reads it with the node-bit mask
    r = subprocess.run([sys.executable, "-m", "cantools", "decode", "-s", "-m", "0x1FFFFF00",
                        str(ROOT / "fsw/can/magdrag.dbc")], input=log.read_text(), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "TICK(" in r.stdout and "DIPOLE(" in r.stdout and "TLM_Q_EST(" in r.stdout
    assert "Unknown" not in r.stdout


def test_frames_sent_follow_the_inputs(tmp_path: Path) -> None:
    seq = synthetic_inputs(14, np.random.default_rng(0), attitude=False)
    log = tmp_path / "x.log"
    with open_transport("inproc", [{}, {}], log) as tr:
        for k, t, ins in seq:
            tr.exchange(k, t, ins)
    sent = [m for m in can.LogReader(str(log)) if not m.is_rx]
    per_cycle: list[list[str]] = []
    for m in sent:
        msg, node = DEFS.lookup(m.arbitration_id)
        if not per_cycle or per_cycle[-1][-1] == "TICK0":
            per_cycle.append([])
        per_cycle[-1].append(f"{msg.name}{node}")
    assert len(per_cycle) == 14
    for (k, _, ins), names in zip(seq, per_cycle):
        want = []
        for j, i in enumerate(ins, start=1):
            want += [f"MAG{j}"] * i.mag_new + [f"GNSS_POS{j}", f"GNSS_VEL{j}"] * i.gnss_new + \
                [f"REL_POS{j}", f"REL_VEL{j}"] * i.rel_new
        assert names == want + ["TICK0"], k
    # the sensor frames carry what was given
    m0 = next(m for m in sent if DEFS.lookup(m.arbitration_id) == (DEFS.messages["REL_POS"], 2))
    vals, _ = DEFS.messages["REL_POS"].decode(m0.data)
    assert np.allclose(vals, seq[0][2][1].rel_pos_m, atol=2**-7)


def test_out_of_range_inputs_are_clamped_and_counted(tmp_path: Path) -> None:
    k, t, ins = synthetic_inputs(1, np.random.default_rng(0))[0]
    ins[0].rel_pos_m = np.array([50e3, 0.0, 0.0])            # beyond +-16.4 km
    ins[1].mag_body_T = np.array([np.nan, 0.0, 0.0])
    with open_transport("inproc", CFG, tmp_path / "c.log") as tr:
        outs = tr.exchange(k, t, ins)
        st = tr.stats()
    assert st["clamped"] == {"REL_POS.rel_x_m": 1, "MAG.b_x_T": 1}
    assert all(o is not None for o in outs)


def test_api_errors_are_clear(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="'vcan', 'inproc' or 'inproc-bus'"):
        open_transport("can0", CFG, tmp_path / "x.log")
    with pytest.raises(TypeError, match="inproc"):
        open_transport("inproc", CFG, tmp_path / "x.log", bogus_option=1)
    with pytest.raises(TransportError, match="no_such_key"):
        open_transport("inproc", [{"no_such_key": 1.0}, {}], tmp_path / "x.log")
    with pytest.raises(TransportError, match="empty"):
        open_transport("inproc", [], tmp_path / "x.log")
    seq = synthetic_inputs(2, np.random.default_rng(0))
    tr = open_transport("inproc", CFG, tmp_path / "y.log")
    with pytest.raises(ValueError, match="1 NodeInputs for 2 nodes"):
        tr.exchange(0, 0.0, seq[0][2][:1])
    bad = seq[0][2]
    bad[0].q_body_orb = None                        # rate without attitude
    with pytest.raises(ValueError, match="go together"):
        tr.exchange(0, 0.0, bad)
    tr.close()
    tr.close()                                      # idempotent
    with pytest.raises(TransportError, match="closed"):
        tr.exchange(1, 1.0, seq[1][2])


@pytest.mark.skipif(Path("/sys/class/net/vcan0").exists(), reason="this kernel has vcan0")
def test_vcan_without_vcan_says_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(TransportError, match="scripts/vm/run.sh"):
        open_transport("vcan", CFG, tmp_path / "x.log")


def test_double_precision_library(tmp_path: Path) -> None:
    f, _, _ = run(tmp_path, "f", n=20)
    d, _, _ = run(tmp_path, "d", n=20, precision="double")
    assert all(o is not None for p in d for o in p)
    # same cycle code in both precisions: the commands agree to float rounding through the loop
    for pf, pd in zip(f, d):
        for of, od in zip(pf, pd):
            assert of.mode == od.mode
            assert np.allclose(of.dipole_Am2, od.dipole_Am2, atol=1e-3)


def test_collector_counts_late_bad_and_misses() -> None:
    fr = T._Frames(DEFS)
    col = T._Collector(fr, 2, counter=300)
    m = DEFS.messages
    dip = m["DIPOLE"]
    col.add(dip.frame_id(1), True, dip.encode([0.1, 0.0, 0.0, 299])[0])        # last tick's: late
    col.add(dip.frame_id(1), True, dip.encode([0.1, 0.0, 0.0, 300])[0])
    col.add(dip.frame_id(1), True, dip.encode([0.1, 0.0, 0.0, 300])[0])        # repeated: bad
    col.add(dip.frame_id(3), True, dip.encode([0.1, 0.0, 0.0, 300])[0])        # no node 3: bad
    col.add(m["MAG"].frame_id(1), True, bytes(8))                              # not a reply: bad
    col.add(0x123, False, bytes(8))                                             # foreign: bad
    for name in T.REPLY_TYPES[1:]:
        msg = m[name]
        vals = [0] * len(msg.signals)
        vals[0] = 300 & 0xFF
        col.add(msg.frame_id(1), True, msg.encode(vals)[0])
    out = col.result()
    assert out[0] is not None and out[0].counter == 300 and out[0].dipole_Am2[0] == pytest.approx(0.1, abs=2**-16)
    assert out[1] is None
    assert (col.late, col.bad, col.pending) == (1, 4, 1)


def test_inputs_dataclass_matches_interfaces_md() -> None:
    i = NodeInputs(mag_body_T=np.zeros(3), mag_new=True, r_eci_m=np.zeros(3), v_eci_m_s=np.zeros(3), gnss_new=True,
                   rel_pos_m=np.zeros(3), rel_vel_m_s=np.zeros(3), rel_new=True)
    assert i.q_body_orb is None and i.rate_body_orb_rad_s is None
    names = list(NodeOutputs.__dataclass_fields__)
    assert names == ["counter", "dipole_Am2", "mode", "faults", "q_target_orb", "q_est_orb", "rate_est_rad_s",
                     "alpha_req_rad", "alpha_est_rad", "c1_m", "u_req_m_s2", "ekf_status", "ekf_sigma_att_rad",
                     "act_limit_count", "c1_raw_m", "guid_gain", "guid_mean_valid"]
