"""Metrics, quaternion helpers and result files on synthetic data."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sil import results as R


def test_converged_time_definition():
    t = np.arange(10.0)
    c1 = np.array([5, 3, 0.5, 2, 0.4, 0.3, 0.2, 0.1, 0.1, 0.0])
    assert R.converged_time(t, c1, 1.0) == 4.0          # 2.0 at t=3 resets convergence
    assert R.converged_time(t, -c1, 1.0) == 4.0         # magnitude
    assert R.converged_time(t, c1, 10.0) == 0.0         # inside from the start
    assert R.converged_time(t, c1 + 5, 1.0) is None     # never
    last_out = c1.copy(); last_out[-1] = 3.0
    assert R.converged_time(t, last_out, 1.0) is None   # leaves at the end: not converged
    with_nan = c1.copy(); with_nan[6] = np.nan
    assert R.converged_time(t, with_nan, 1.0) == 7.0    # NaN is not "inside"
    assert R.converged_time(np.array([]), np.array([]), 1.0) is None


def test_pstats_against_numpy_and_ignores_nan():
    rng = np.random.default_rng(1)
    x = rng.normal(size=1001)
    s = R.pstats(np.append(x, [np.nan, np.inf]))
    assert s["n"] == 1001
    assert s["p50"] == pytest.approx(np.median(x)) and s["p95"] == pytest.approx(np.sort(x)[950])
    assert R.pstats(np.array([np.nan])) == {"p50": None, "p95": None, "n": 0}


def test_quaternion_helpers_match_scipy():
    rng = np.random.default_rng(2)
    q = Rotation.random(50, random_state=3).as_quat()        # (x, y, z, w), scipy is scalar last too
    p = Rotation.random(50, random_state=4).as_quat()
    # A(q) = A_body_orb is the passive matrix: scipy's active matrix transposed.
    assert np.allclose(R.quat_to_dcm(q), np.transpose(Rotation.from_quat(q).as_matrix(), (0, 2, 1)))
    # A(p (x) q) = A(p) A(q)
    assert np.allclose(R.quat_to_dcm(R.quat_mul(p, q)), R.quat_to_dcm(p) @ R.quat_to_dcm(q))
    # the error vector e of A_est = exp(-[e x]) A_true, from an independent rotation-vector code
    e_true = rng.normal(scale=0.3, size=(50, 3))
    a_err = Rotation.from_rotvec(-e_true).as_matrix()      # active exp([-e x]) = I - [e x] + ...
    a_est = a_err @ R.quat_to_dcm(q)
    q_est = Rotation.from_matrix(np.transpose(a_est, (0, 2, 1))).as_quat()
    assert np.allclose(R.attitude_error_rotvec(q_est, q), e_true, atol=1e-9)
    assert np.allclose(R.attitude_error_rotvec(-q_est, q), e_true, atol=1e-9)   # sign of q irrelevant
    assert np.allclose(R.quat_angle(q_est, q), np.linalg.norm(e_true, axis=1))
    assert np.allclose(R.attitude_error_rotvec(q, q), 0.0)


def _synthetic(n=1000, dt=10.0):
    t = np.arange(n) * dt
    ts = {c: np.full(n, np.nan) for c in R.COLUMNS}
    ts["t_s"] = t
    ts["C1_m"] = 20.0 * np.exp(-t / 3000.0)
    for c in ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s"):
        ts[c] = np.zeros(n)
    ts["x_m"] = 100 * np.sin(t / 1000.0)
    for s in (1, 2):
        ts[f"mode{s}"] = np.where(t < 1800.0 * s, 1.0, 3.0)          # formation from 0.5 h / 1 h
        ts[f"alpha{s}_req_deg"] = np.full(n, 45.0)
        ts[f"alpha{s}_deg"] = 45.0 + np.where(t < 3600, 40.0, (np.arange(n) % 10) * s)   # errors 0..9*s
        ts[f"point_err{s}_deg"] = np.full(n, 5.0)
        ts[f"att_err{s}_deg"] = np.where(t < 2000.0, 50.0, 2.0 * s)
        ts[f"ekf_status{s}"] = np.where(t < 3000.0, 1.0, 2.0)
    return ts


def test_summary_metrics_from_synthetic_record():
    ts = _synthetic()
    meta = {"scenario": "x", "seed": 1, "transport": "inproc", "attitude_source": "ekf", "record_interval_s": 10.0}
    s = R.summarise(ts, meta, c1_tol_m=1.0, alpha_settle_s=3600.0, att_est_tol_deg=10.0, formation_mode=3,
                    ekf_converged_status=2, orbit_s=5400.0)
    # 20 exp(-t/3000) < 1  <=>  t > 3000 ln 20 = 8987.2 s -> first record sample 8990 s
    assert s["converged_h"] == pytest.approx(8990.0 / 3600.0)
    assert s["C1_m"]["initial"] == 20.0 and s["C1_m"]["final"] == pytest.approx(20 * math.exp(-9990 / 3000))
    a1, a2 = s["alpha_error_deg"]["sat1"], s["alpha_error_deg"]["sat2"]
    assert a1["from_h"] == 1.0 and a2["from_h"] == 1.0     # max(settle 1 h, formation 0.5 h / 1 h)
    assert a1["p50"] == pytest.approx(4.5) and a2["p50"] == pytest.approx(9.0)
    assert a1["n"] == 640 and a1["p95"] == pytest.approx(np.percentile(np.tile(np.arange(10.0), 64), 95))
    assert s["formation_mode_from_h"] == {"sat1": 0.5, "sat2": 1.0}
    e = s["attitude_est_error_deg"]["sat2"]
    assert e["converged_h_flag"] == pytest.approx(3000 / 3600) and e["converged_h_truth"] == pytest.approx(2000 / 3600)
    assert e["p50"] == 4.0 and e["p95"] == 4.0 and e["from_h"] == pytest.approx(3000 / 3600)
    assert s["ekf_converged_h"] == pytest.approx(3000 / 3600)
    assert s["pointing_error_deg"]["sat1"]["p50"] == 5.0
    assert s["trajectory"]["x_span_last_orbit_m"] > 0


def test_alpha_error_none_without_formation_mode():
    ts = _synthetic()
    ts["mode1"][:] = 1.0
    st, tf = R.alpha_error(ts, 1, 0.0, 3)
    assert tf is None and st["p50"] is None


def test_csv_and_json_round_trip(tmp_path):
    rec = R.Record(3)
    for k in range(5):                                   # more rows than preallocated: grows, loses nothing
        row = rec.next_row()
        row[R.COL["t_s"]] = k
        row[R.COL["C1_m"]] = -k * 0.5
        rec.commit()
    half = rec.next_row()                                # handed out, filled in part, never committed
    half[R.COL["C1_m"]] = 9.0
    assert rec.table().shape[0] == 5
    R.write_csv(tmp_path / "ts.csv", rec.table(), R.COLUMNS)
    back = R.read_csv(tmp_path / "ts.csv")
    assert list(back) == list(R.COLUMNS)
    assert np.array_equal(back["t_s"], np.arange(5.0)) and np.isnan(back["x_m"]).all()
    assert np.array_equal(back["C1_m"], -0.5 * np.arange(5.0))
    R.write_json(tmp_path / "s.json", {"a": np.float64(np.nan), "b": np.arange(2), "c": {"d": np.int64(3)}})
    assert R.read_json(tmp_path / "s.json") == {"a": None, "b": [0, 1], "c": {"d": 3}}
    (tmp_path / "bad.csv").write_text("a,b\n1,2,3\n")
    with pytest.raises(ValueError, match="bad.csv"):
        R.read_csv(tmp_path / "bad.csv")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="bad.json: not valid JSON"):
        R.read_json(tmp_path / "bad.json")


def test_issue5_columns_present():
    need = ("t_s, x_m, y_m, z_m, vx_m_s, vy_m_s, vz_m_s, C1_m, alpha1_req_deg, alpha1_deg, alpha2_req_deg, "
            "alpha2_deg, m2x_Am2, m2y_Am2, m2z_Am2").split(", ")
    assert list(R.COLUMNS[: len(need)]) == need
    assert len(set(R.COLUMNS)) == len(R.COLUMNS)


def test_att_est_error_skips_rows_without_answer_and_checks_consistency():
    ts = _synthetic()
    ts["ekf_sigma1_deg"] = np.full(ts["t_s"].size, 1.0)          # 3 sigma = 3 deg
    ts["att_err1_deg"][-1] = np.nan                               # final state: no node answer
    ts["ekf_status1"][-1] = np.nan
    e = R.att_est_error(ts, 1, 10.0, 2)
    assert e["converged_h_flag"] == pytest.approx(3000 / 3600)   # the NaN row does not reset it
    assert e["n"] == ts["t_s"].size - 1 - 300
    assert e["frac_beyond_3sigma"] == 0.0                          # 2 deg < 3 deg
    ts["ekf_sigma1_deg"][:] = 0.5
    assert R.att_est_error(ts, 1, 10.0, 2)["frac_beyond_3sigma"] == 1.0
