"""A swarm of N satellites (issue 16): slot assignment against brute force on synthetic cases,
the closed-form bang-bang bound and path, the collision check, [swarm] validation, the pair's
columns unchanged, and N = 3 and 4 node runs of the real flight code over inproc (short)."""
from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sil import results as R
from sil import runner
from sil import scenario as SC
from sil import swarm as SW
from sil.transport import INPROC_LIB
from sim import swarm as S

ROOT = Path(__file__).resolve().parents[2]
SWARM12 = ROOT / "sil" / "scenarios" / "swarm12.toml"


# ------------------------------------------------------------------ the HCW bang-bang model
def test_bang_bang_time_closed_form_and_path():
    A = 5.85e-6
    # from rest: t = 2 sqrt(D / A)
    assert S.bang_bang_time(27500.0, 0.0, A) == pytest.approx(2.0 * math.sqrt(27500.0 / A), rel=1e-12)
    assert S.bang_bang_time(-27500.0, 0.0, A) == pytest.approx(2.0 * math.sqrt(27500.0 / A), rel=1e-12)
    rng = np.random.default_rng(16)
    e0, v0 = rng.uniform(-3e4, 3e4, 50), rng.uniform(-0.3, 0.3, 50)
    T = S.bang_bang_time(e0, v0, A)
    t = np.linspace(0.0, T.max() * 1.01, 40001)
    e = S.bang_bang_path(e0, v0, A, t)
    dt = t[1] - t[0]
    v = np.gradient(e, dt, axis=0)
    a = np.diff(e, 2, axis=0) / dt ** 2
    assert np.allclose(e[0], e0) and np.allclose(v[1], v0, atol=A * 2 * dt)
    assert np.all(np.abs(a) <= A * (1 + 1e-6) + 1e-12)       # never beyond the authority
    assert np.allclose(e[-1], 0.0, atol=1e-6) and np.allclose(v[-1], 0.0, atol=1e-9)
    # and not earlier: a path ending sooner would need more than A (the time is the minimum)
    for j in range(0, 50, 7):
        k = np.searchsorted(t, 0.98 * T[j])
        assert abs(e[k, j]) > 0.0 or abs(v[k, j]) > 0.0
    with pytest.raises(ValueError, match="a_max_m_s2"):
        S.bang_bang_time(1.0, 0.0, 0.0)


def test_along_track_state_relative_to_the_mean():
    from sim import orbit
    r0 = 6.711e6
    w = math.sqrt(3.986004418e14 / r0 ** 3)
    rs, vs = [], []
    for du in (0.0, 1e-3, -2e-3):                       # along-track offsets of r0 du, same circular orbit
        r, v = orbit.circular_state(340e3, 0.9, 0.0, du)
        rs.append(r), vs.append(v)
    dx, c1 = S.along_track_state(np.array(rs), np.array(vs))
    arc = np.linalg.norm(rs[0]) * np.array([0.0, 1e-3, -2e-3])
    assert np.allclose(dx, arc - arc.mean(), atol=1e-3) and np.allclose(c1, 0.0, atol=1e-6)
    assert abs(dx.sum()) < 1e-6 and w > 0


def test_under_j2_the_mean_along_track_state_is_steady_and_predicts_the_drift():
    """Four satellites 5 km apart (two 20 m and 15 m off in altitude), two orbits under J2: the
    osculating C1 swings by metres with twice the argument of latitude (13.5 m for the 10 km
    neighbour), the mean-element C1 by centimetres, and -3 n C1 t predicts the along-track change."""
    from sim import orbit
    rs, vs = [], []
    for dh, du in ((0.0, 0.0), (20.0, 7.5e-4), (-15.0, -7.5e-4), (0.0, 1.5e-3)):
        r, v = orbit.circular_state(340e3 + dh, 0.9, 0.0, du)
        rs.append(r), vs.append(v)
    r, v = np.array(rs), np.array(vs)
    T = 2 * math.pi * math.sqrt(np.dot(r[0], r[0]) ** 1.5 / 3.986004418e14)
    steps = int(2 * T / 20)
    dxm, c1m, c1o = [], [], []
    for _ in range(steps + 1):
        dx, c1 = S.along_track_state(r, v, j2=True)
        dxm.append(dx), c1m.append(c1), c1o.append(S.along_track_state(r, v)[1])
        r, v = orbit.propagate(r, v, 1.0, 20, j2=True)
    dxm, c1m, c1o = np.array(dxm), np.array(c1m), np.array(c1o)
    assert np.all(np.ptp(c1o, axis=0)[1:] > 4.0)            # the osculating one: metres
    assert np.all(np.ptp(c1m, axis=0) < 0.05)               # the mean one: centimetres
    n = 2 * math.pi / T
    predicted = -3.0 * n * c1m.mean(axis=0) * steps * 20.0
    assert np.allclose(dxm[-1] - dxm[0], predicted, rtol=0.01, atol=1.0)
    assert abs(predicted[1]) > 300.0                        # a drift worth predicting


# ------------------------------------------------------------------ assignment
def _brute(T):
    n = T.shape[0]
    return min(max(T[i, p[i]] for i in range(n)) for p in itertools.permutations(range(n)))


def test_assignment_minimises_the_last_slot_time_against_brute_force():
    rng = np.random.default_rng(1)
    for n in (2, 3, 4, 5, 6):
        for _ in range(20):
            T = rng.uniform(1.0, 100.0, (n, n))
            perm = SW.assign_slots(T)
            assert sorted(perm) == list(range(n))
            assert max(T[i, perm[i]] for i in range(n)) == pytest.approx(_brute(T))


def test_assignment_known_optimum_in_the_hcw_model():
    # at rest at -1, 0, +1 km from the mean, slots at -5, 0, +5 km: keep the order (each moves 4 km at
    # most), not the crossing one; the bound is 2 sqrt(4000 / A)
    A = 5.85e-6
    e0, v0, slots = np.array([-1000.0, 0.0, 1000.0]), np.zeros(3), np.array([5000.0, 0.0, -5000.0])
    T = SW.slot_times(e0, v0, slots, A)
    perm = SW.assign_slots(T)
    assert list(slots[perm]) == [-5000.0, 0.0, 5000.0]
    assert max(T[i, perm[i]] for i in range(3)) == pytest.approx(2.0 * math.sqrt(4000.0 / A))
    # a satellite drifting fast towards +x gets the far +x slot even if it starts behind
    e0, v0 = np.array([-100.0, 0.0, 100.0]), np.array([0.3, 0.0, -0.3])
    perm = SW.assign_slots(SW.slot_times(e0, v0, slots, A))
    assert slots[perm][0] == 5000.0 and slots[perm][2] == -5000.0


def test_collision_check_and_safe_swaps():
    A = 5.85e-6
    e0, v0 = np.array([-1000.0, 1000.0]), np.zeros(2)
    crossing = SW.collision_check(e0, v0, np.array([5000.0, -5000.0]), A, 100.0)
    assert not crossing["safe"] and crossing["crossing_pairs"] == [[1, 2]]
    ordered = SW.collision_check(e0, v0, np.array([-5000.0, 5000.0]), A, 100.0)
    assert ordered["safe"] and ordered["min_separation_m"] == pytest.approx(2000.0, rel=1e-6)
    perm, col, swaps = SW.make_safe([0, 1], e0, v0, np.array([5000.0, -5000.0]), A, 100.0)
    assert perm == [1, 0] and col["safe"] and swaps == 1
    # two that start close and part are not a collision; approaching again closer than the limit is
    close = SW.collision_check(np.array([0.0, 20.0]), np.zeros(2), np.array([-2500.0, 2500.0]), A, 100.0)
    assert close["safe"]


def test_isl_link_latency_period_outages_and_noise():
    spec = SC.load(SWARM12).swarm
    link = SW.IslLink(spec, 3, 1.0, seed=7)
    got = {}
    for k in range(40):
        if link.due_measure(k):
            link.measure(k, np.array([1.0, 2.0, 3.0]) * k, np.zeros(3))
        fr = link.frames(k, float(k))
        if fr is not None:
            got[k] = fr
    assert sorted(got) == [10, 20, 30]                  # every isl_period_s = 10 s
    dx, c1, age = got[20][0]
    assert age == 2.0 and abs(dx - 18.0) < 5 * spec.isl_sigma_dx_m   # measured at k = 18 (latency 2 s)
    link2 = SW.IslLink(spec, 3, 1.0, seed=7)
    link2.measure(36000 - 2, np.zeros(3), np.zeros(3))
    assert link2.frames(36000, 36000.0) == [None, None, None]       # the all-satellite outage at 10 h


# ------------------------------------------------------------------ scenario validation, columns
def test_pair_columns_unchanged_and_n_columns():
    assert R.columns(2, False) == R.COLUMNS
    c = R.columns(4, True)
    assert c[:len(R.COLUMNS)] == R.COLUMNS and "mode4" in c and "dx4_m" in c and "slot1_m" in c
    assert len(set(c)) == len(c)
    assert R.n_sats_of({k: None for k in c}) == 4


@pytest.mark.parametrize("sets, needle", [
    (["plant.n_sats=65"], "n_sats: an integer 2..64"),
    (["swarm.slots_m=[1.0, -1.0]"], "slots_m: a list of 12 numbers"),
    (["swarm.spacing_m=30000.0"], "beyond the ISL_SLOT range"),
    (["swarm.order=\"fastest\""], "order: one of min_time, deploy"),
    (["swarm.isl_period_s=0.5"], "isl_period_s: must be in"),
    (["swarm.isl_outages_s=[[13, 0.0, 1.0]]"], "isl_outages_s[0] sat"),
    (["swarm.bogus=1"], "unknown key(s) bogus"),
    (["fsw.slot_target_m=5.0"], "set by the harness from [swarm]"),
    (["fsw.sat13.pd_law=1"], "unknown sub-table(s) fsw.sat13"),
])
def test_bad_swarm_scenarios_are_refused_by_name(sets, needle):
    with pytest.raises(SC.ScenarioError) as e:
        SC.load(SWARM12, sets=sets)
    assert needle in str(e.value)


def test_more_than_a_pair_needs_a_swarm_table():
    with pytest.raises(SC.ScenarioError, match=r"needs a \[swarm\] table"):
        SC.load(ROOT / "sil" / "scenarios" / "paper.toml", sets=["plant.n_sats=3"])


# ------------------------------------------------------------------ N-node runs of the flight code
@pytest.mark.skipif(not INPROC_LIB.exists(), reason=f"{INPROC_LIB} not built (make can)")
@pytest.mark.parametrize("n", [3, 4])
def test_n_node_inproc_run(tmp_path, n):
    scn = SC.load(SWARM12, sets=[f"plant.n_sats={n}", "run.attitude_source=\"truth\"", "run.can_log=true"])
    scn = scn.with_overrides(hours=0.5)
    out = runner.run(scn, tmp_path / "run", "inproc", progress=False, figures=True).out_dir
    s = json.loads((out / "summary.json").read_text())
    ts = R.read_csv(out / "timeseries.csv")
    assert s["status"] == "ok" and s["frames"]["missed_ticks"] == 0
    assert set(s["missed_ticks_per_node"]) == {f"sat{i}" for i in range(1, n + 1)}
    sw = s["swarm"]
    assert sw["n_sats"] == n and sorted(sw["plan"]["slots_m"]) == list((np.arange(n) - 0.5 * (n - 1)) * 5000.0)
    # a frame every 10 s from t = 10 s (the first measurement is at 8 s: 2 s of latency) in 1800 cycles
    assert sw["isl"]["frames_sent"] == n * 179 and sw["plan"]["collision_check"]["safe"]
    assert sw["bound_h"] == pytest.approx(max(sw["plan"]["times_h"]))
    # every node got its link frame: its onboard slot error tracks the truth's (latency 2 s, noise 1 m)
    for i in range(1, n + 1):
        ok = np.isfinite(ts[f"C1_raw_fsw{i}_m"]) & (ts["t_s"] > 60.0)
        err_true = ts[f"dx{i}_m"][ok] - ts[f"slot{i}_m"][ok]
        assert np.max(np.abs(ts[f"C1_raw_fsw{i}_m"][ok] - err_true)) < 10.0
        assert np.max(np.abs(ts[f"C1_fsw{i}_m"][ok] - ts[f"c1s{i}_m"][ok])) < 0.5
        assert np.all((ts[f"faults{i}"][ok].astype(int) & 0x30) == 0)       # no REL_STALE / REL_INVALID
    assert abs(np.nansum([ts[f"dx{i}_m"][-1] for i in range(1, n + 1)])) < 1e-3   # relative to the mean
    assert (out / "fig_swarm_slots.png").exists() and (out / "fig_swarm_pearls.png").exists()
    # the CAN log has one ISL_SLOT per node per link period (id 0x01AD27NN)
    import gzip
    lines = gzip.open(out / "can.log.gz", "rt").read().splitlines()
    isl = [ln for ln in lines if ln.split()[2].upper().startswith("01AD27")]
    assert len(isl) == n * 179


@pytest.mark.skipif(not INPROC_LIB.exists(), reason=f"{INPROC_LIB} not built (make can)")
def test_swarm_frames_identical_on_the_in_library_bus_and_python_can(tmp_path):
    """ISL_SLOT goes through both inproc buses alike: the same timeseries and CAN log, byte for byte."""
    scn = SC.load(SWARM12, sets=["plant.n_sats=3", "run.can_log=true", "run.record_interval_s=10.0"])
    scn = scn.with_overrides(hours=0.05)
    a = runner.run(scn, tmp_path / "a", "inproc", progress=False, figures=False).out_dir
    b = runner.run(scn, tmp_path / "b", "inproc-bus", progress=False, figures=False).out_dir
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    import gzip
    assert gzip.open(a / "can.log.gz").read() == gzip.open(b / "can.log.gz").read()


def test_orbit_mean_removes_the_swing():
    """The slot metric's trailing one-orbit mean: a 200 m once-per-orbit swing is gone; a steady drift
    is seen half an orbit late (the trailing window)."""
    T = 5400.0
    t = np.arange(0.0, 5 * T, 10.0)
    x = 1000.0 + 0.01 * t + 200.0 * np.sin(2 * np.pi * t / T)
    m = SW.orbit_mean(t, x, T)
    assert np.all(np.isnan(m[:540])) and np.all(np.isfinite(m[540:]))
    want = 1000.0 + 0.01 * (t - T / 2 + 5.0)
    assert np.max(np.abs(m[540:] - want[540:])) < 0.5


def test_closest_approach_is_the_smallest_true_distance_over_rows_and_pairs():
    """Three satellites on straight lines: 1 and 3 pass 7 m apart at t = 30 s, 2 stays 1 km away;
    a missing satellite's columns give None; NaN rows (not yet recorded) are skipped."""
    t = np.arange(0.0, 61.0, 10.0)
    z = np.zeros_like(t)
    ts = {"t_s": t,
          "r1_eci_x_m": t - 30.0, "r1_eci_y_m": z, "r1_eci_z_m": z,
          "r2_eci_x_m": z, "r2_eci_y_m": z + 1000.0, "r2_eci_z_m": z,
          "r3_eci_x_m": 30.0 - t, "r3_eci_y_m": z, "r3_eci_z_m": z + 7.0}
    ts["r3_eci_x_m"] = ts["r3_eci_x_m"].copy()
    ts["r3_eci_x_m"][0] = np.nan
    ca = SW.closest_approach(ts, 3)
    assert ca["distance_m"] == pytest.approx(7.0) and ca["pair"] == [1, 3] and ca["t_h"] == pytest.approx(30.0 / 3600)
    assert ca["sample_interval_s"] == pytest.approx(10.0)
    del ts["r2_eci_z_m"]
    assert SW.closest_approach(ts, 3) is None


def test_the_plant_and_the_harness_take_as_many_satellites_as_the_in_library_bus():
    """One limit: sim.plant.MAX_SATS (sim does not import the harness) equals the bus's node count."""
    from sil import _fsw_abi as abi
    from sim import plant
    assert plant.MAX_SATS == SW.MAX_SATS == abi.FSW_INPROC_BUS_NODES_MAX
    assert abi.FSW_INPROC_BUS_NODES_MAX <= abi.FSW_CAN_NODE_MAX
