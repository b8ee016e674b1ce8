"""Fault injection: the [faults] table, the burst-loss model, corruption, late and duplicated replies,
sensor and torquer faults, determinism; every bad value names its key."""
from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from sil import faults as F


def _inj(seed: int = 1, **kw: object) -> F.FaultInjector:
    return F.FaultInjector(F.parse_faults(kw, "[faults]"), seed, 2, 1.0)


def _frames(n: int) -> list[F.Frame]:
    return [(0x01AD2001 + (i % 2), bytes([i % 256] * 8)) for i in range(n)]


@pytest.mark.parametrize("p, burst", [(0.1, 1.0), (0.1, 8.0), (0.3, 4.0)])
def test_burst_loss_model_rate_and_burst_length(p: float, burst: float) -> None:
    """Gilbert-Elliott: the stationary loss rate is p and the mean run of consecutive losses is the burst
    length (1/(1 - p) for independent losses, the default)."""
    inj = _inj(frame_loss_prob=p, frame_loss_burst=burst)
    lost = np.array([inj._lost() for _ in range(200_000)])
    assert lost.mean() == pytest.approx(p, rel=0.05)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]])))
    runs = edges[1::2] - edges[::2]
    assert runs.mean() == pytest.approx(max(burst, 1.0 / (1.0 - p)), rel=0.05)
    if burst == 1.0:                                   # independent: lag-1 correlation ~ 0
        x = lost.astype(float) - lost.mean()
        assert abs(np.mean(x[1:] * x[:-1]) / x.var()) < 0.01


def test_frame_loss_and_corruption_on_the_bus() -> None:
    inj = _inj(frame_loss_prob=0.2, corrupt_caught_prob=0.1, corrupt_uncaught_prob=0.1)
    sent = _frames(20_000)
    got = inj.bus_tx(0.0, sent, None)
    c = inj.stats()
    assert c["frames_lost"] + c["crc_errors"] + len(got) == len(sent)
    assert c["frames_lost"] / len(sent) == pytest.approx(0.2, rel=0.05)
    assert c["crc_errors"] / (len(sent) - c["frames_lost"]) == pytest.approx(0.1, rel=0.08)
    flipped = sum(d != bytes([d[0]] * 8) or False for _, d in got)
    assert c["frames_corrupted_uncaught"] == pytest.approx(0.1 * len(got), rel=0.08)
    assert flipped <= c["frames_corrupted_uncaught"]         # a flip may leave a repeated byte pattern
    assert all(len(d) == 8 for _, d in got)


def test_late_reply_arrives_during_the_next_cycle_and_duplicates_repeat() -> None:
    inj = _inj(late_reply_prob=1.0)
    r0, r1 = _frames(6), _frames(6)[::-1]
    assert inj.bus_rx(0, r0, None) == []                     # tick 0's reply misses its deadline ...
    assert inj.bus_rx(0, r1, None) == r0                     # ... and comes with tick 1 (r1 late in turn)
    assert inj.stats()["replies_late"] == 2
    dup = _inj(duplicate_reply_prob=1.0)
    assert dup.bus_rx(1, r0, None) == r0 + r0


def test_babble_starves_lower_priority_identifiers() -> None:
    inj = _inj(babble=[[2, 10.0, 20.0]])
    assert inj.babbling(5.0) == [] and inj.babbling(10.0) == [1] and inj.babbling(20.0) == []
    frames = [(0x01AD0100, b"\0" * 8), (0x01AD1001, b"\1" * 8), (0x01AD2001, b"\2" * 8)]
    got = inj.bus_tx(10.0, frames, starve_above=0x01AD1002)
    assert got == frames[:2] and inj.stats()["frames_starved"] == 1


def test_sensor_faults() -> None:
    inj = _inj(mag_stuck=[[1, 5.0, 8.0]], mag_spike=[[2, 3.0, 5e-5]], mag_axis_dead=[[2, 1, 6.0]],
               gnss_outage=[[2, 4.0, 6.0]])
    seen = []
    for k in range(10):
        ins = [SimpleNamespace(mag_body_T=np.full(3, 1e-6 * (k + 1)), mag_new=True, gnss_new=True, rel_new=True)
               for _ in range(2)]
        inj.sensors(float(k), ins)
        seen.append(ins)
    assert np.allclose(seen[5][0].mag_body_T, 5e-6) and np.allclose(seen[7][0].mag_body_T, 5e-6)   # stuck at t=4's
    assert np.allclose(seen[8][0].mag_body_T, 9e-6)
    spike = seen[3][1].mag_body_T - 4e-6
    assert sorted(np.round(spike / 5e-5, 6)) == [0.0, 0.0, 1.0]                  # one axis, once
    assert np.allclose(seen[4][1].mag_body_T, 5e-6)
    assert seen[6][1].mag_body_T[1] == 0.0 and seen[9][1].mag_body_T[1] == 0.0 and seen[5][1].mag_body_T[1] != 0.0
    assert [s[1].gnss_new for s in seen] == [True] * 4 + [False] * 2 + [True] * 4
    assert [s[0].rel_new for s in seen] == [True] * 4 + [False] * 2 + [True] * 4      # needs both receivers
    assert all(s[0].gnss_new for s in seen)


def test_torquer_faults_and_node_lifecycle() -> None:
    inj = _inj(torquer_stuck=[[1, 2, 100.0, 0.2]], torquer_dead=[[2, 0, 50.0]], node_reset=[[1, 30.0]],
               node_dead=[[2, 40.0]])
    d = np.full((2, 3), 0.1)
    inj.actuators(10.0, d)
    assert np.all(d == 0.1)
    inj.actuators(60.0, d)
    assert d[1, 0] == 0.0 and d[0, 2] == 0.1
    inj.actuators(100.0, d)
    assert d[0, 2] == 0.2
    assert inj.resets_at(29.0) == [] and inj.resets_at(30.0) == [0] and inj.resets_at(31.0) == []
    assert not inj.dead(1, 39.0) and inj.dead(1, 40.0) and not inj.dead(0, 99.0)


def test_deterministic_from_the_seed_and_independent_streams() -> None:
    a, b, c = (_inj(seed=s, frame_loss_prob=0.3, corrupt_uncaught_prob=0.3) for s in (4, 4, 5))
    fa, fb, fc = (x.bus_tx(0.0, _frames(500), None) for x in (a, b, c))
    assert fa == fb and fa != fc
    # adding corruption does not change which frames the loss model drops
    d = _inj(seed=4, frame_loss_prob=0.3)
    e = _inj(seed=4, frame_loss_prob=0.3, corrupt_caught_prob=0.2)
    kept_d = d.bus_tx(0.0, _frames(500), None)
    e.bus_tx(0.0, _frames(500), None)
    assert e.stats()["frames_lost"] == d.stats()["frames_lost"] and len(kept_d) == 500 - d.stats()["frames_lost"]
    assert not F.parse_faults({}, "[faults]").active and F.parse_faults({"frame_loss_prob": 0.1}, "x").active


@pytest.mark.parametrize("raw, needle", [
    ({"frame_loss_prob": 1.5}, "frame_loss_prob: a probability"),
    ({"frame_loss_burst": 0.5, "frame_loss_prob": 0.1}, "frame_loss_burst: a number >= 1"),
    ({"frame_loss_burst": 4.0}, "frame_loss_burst: set with frame_loss_prob = 0"),
    ({"node_reset": [[3, 10.0]]}, r"node_reset row 1 .*node must be 1..2"),
    ({"node_dead": [[1]]}, r"node_dead row 1 .*expected 2 numbers"),
    ({"mag_stuck": [[1, 10.0, 5.0]]}, "end_s must be > start_s"),
    ({"torquer_dead": [[1, 3, 0.0]]}, "axis must be 0, 1 or 2"),
    ({"mag_spike": [[1, 0.0, 1.0]]}, "amplitude_T"),
    ({"gnss_outage": "always"}, "gnss_outage: a list of rows"),
    ({"frame_loss": 0.1}, "unknown key"),
])
def test_bad_faults_name_the_key(raw: dict[str, object], needle: str) -> None:
    with pytest.raises(F.FaultSpecError, match=needle):
        F.parse_faults(raw, "[faults]")


# ------------------------------------------------------------------ through the real inproc transport
def _transport_run(tmp_path, n: int = 30, **faults: object):
    from pathlib import Path as _P

    from sil.synthetic import synthetic_inputs
    from sil.transport import open_transport
    seq = synthetic_inputs(n, np.random.default_rng(3))
    cfg = [{"att_source": 0.0}, {"att_source": 0.0}]
    inj = F.FaultInjector(F.parse_faults(faults, "[faults]"), 1, 2, 1.0)
    with open_transport("inproc", cfg, _P(tmp_path) / "f.log") as tr:
        tr.set_faults(inj)
        outs = [tr.exchange(k, t, ins) for k, t, ins in seq]
        st = tr.stats()
    return outs, st, inj


def test_inproc_dead_node_and_reset(tmp_path) -> None:
    outs, st, _ = _transport_run(tmp_path, node_dead=[[2, 10.0]], node_reset=[[1, 20.0]])
    assert all(o[1] is not None for o in outs[:10]) and all(o[1] is None for o in outs[10:])
    assert all(o[0] is not None for o in outs)
    assert st["nodes"][0]["cycles"] == 10                   # node 1 restarted at 20 s: a fresh count
    # state lost: SAFE until its inputs are back (first cycle), then DETUMBLE, the start of every mission
    assert outs[20][0].mode == 0 and all(o[0].mode == 1 for o in outs[22:])


def test_inproc_babbling_node_does_not_stop_the_other(tmp_path) -> None:
    """Node 2 floods its DIPOLE identifier: node 1's TICK and DIPOLE win arbitration, its commands keep
    coming every cycle (its lower-priority sensor and telemetry frames are starved: telemetry NaN)."""
    outs, st, inj = _transport_run(tmp_path, babble=[[2, 5.0, 15.0]])
    for k in range(5, 15):
        o1, o2 = outs[k]
        assert o1 is not None and o1.counter == k and np.all(np.isfinite(o1.dipole_Am2))
        assert np.isnan(o1.c1_m) and (o2 is None) == (k > 5)       # at 5 its stuck frame is still current
    assert all(o[0] is not None and np.isfinite(o[0].c1_m) for o in outs[16:])
    assert st["partial_replies"] >= 10 and inj.stats()["babble_frames"] == 10 * 500
    assert inj.stats()["frames_starved"] > 0


def test_inproc_frame_loss_drops_ticks_and_sensor_frames(tmp_path) -> None:
    outs, st, inj = _transport_run(tmp_path, n=200, frame_loss_prob=0.2)
    lost = inj.stats()["frames_lost"]
    missed = sum(o is None for pair in outs for o in pair)
    assert lost > 0 and 0 < missed < 200
    assert st["missed_ticks"] == missed
    answered = [o for pair in outs for o in pair if o is not None]
    assert any(o.faults & (1 << 14) for o in answered)      # FSW_FAULT_CAN_MISSING: a sensor frame lost


def test_fault_campaign_command_writes_its_table(tmp_path) -> None:
    from pathlib import Path as _P

    from sil import cli
    from sil import faultcampaign as FC
    root = _P(__file__).resolve().parents[2]
    rc = cli.main(["faults", str(root / "sil/scenarios/short.toml"), "--out", str(tmp_path / "fc"), "--seeds", "1",
                   "--jobs", "1", "--hours", "0.05", "--only", "frame_loss_10pct", "torquer_z_dead"])
    assert rc == 0
    text = (tmp_path / "fc" / "fault_table.md").read_text()
    assert "| none | 1 |" in text and "| frame_loss_10pct | 1 |" in text and "| torquer_z_dead | 1 |" in text
    res = json.loads((tmp_path / "fc" / "fault_campaign.json").read_text())
    rows = {r["class"]: r for r in res["rows"]}
    assert rows["frame_loss_10pct"]["injected"]["frames_lost"] > 0
    assert rows["torquer_z_dead"]["injected"]["torquer_faulty_cycles"] == 180
    assert all(r["nonfinite"] == 0 and r["over_limit"] == 0 and not r["hang"] for r in rows.values())
    # the flight fault bits the table names are the header's
    hdr = (root / "fsw/include/fsw_types.h").read_text()
    for i, name in enumerate(FC.FAULT_BITS):
        assert f"FSW_FAULT_{name}" in hdr and f"1u << {i}" in hdr.split(f"FSW_FAULT_{name}")[1].split("\n")[0]


def test_silence_caused_by_the_bus_is_expected_only_for_the_node_it_touched() -> None:
    inj = _inj(frame_loss_prob=0.999999)
    inj.bus_tx(0.0, [(0x01AD2002, b"\0" * 8)], None)           # node 2's MAG frame lost
    assert inj.expected_silent(1, 0.0) and not inj.expected_silent(0, 0.0)
    inj.bus_tx(1.0, [(0x01AD0100, b"\0" * 8)], None)           # the broadcast TICK lost: both
    assert inj.expected_silent(0, 1.0) and inj.expected_silent(1, 1.0)
    clean = _inj()
    clean.bus_tx(2.0, [(0x01AD0100, b"\0" * 8)], None)
    assert not clean.expected_silent(0, 2.0) and not clean.expected_silent(1, 2.0)
