"""Results of one run: the time-series record, metrics, summary.json and timeseries.csv.

The record is decimated (one row every `record_interval_s` of simulated time, plus the
final state); every metric in summary.json is computed from that record, so anyone can
recompute it from timeseries.csv (`python -m sil plot DIR --resummarise` does).
Quaternions are (x, y, z, w), scalar last, composed as in fsw_math.c:
A(p (x) q) = A(p) A(q), A(q) = A_body_orb.
"""
from __future__ import annotations

import gzip
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

# ------------------------------------------------------------------ columns
_PER_SAT = (
    "mode{i}", "faults{i}", "missed{i}",
    "alpha{i}_est_deg", "C1_fsw{i}_m", "u_req{i}_m_s2",
    "point_err{i}_deg",                       # true attitude vs the node's target attitude
    "att_err{i}_deg", "att_err{i}_x_deg", "att_err{i}_y_deg", "att_err{i}_z_deg",  # estimate vs truth
    "ekf_status{i}", "ekf_sigma{i}_deg",
    "q{i}_x", "q{i}_y", "q{i}_z", "q{i}_w",   # truth A_body_orb
    "q{i}_est_x", "q{i}_est_y", "q{i}_est_z", "q{i}_est_w",
    "q{i}_tgt_x", "q{i}_tgt_y", "q{i}_tgt_z", "q{i}_tgt_w",
    "w{i}_x_rad_s", "w{i}_y_rad_s", "w{i}_z_rad_s",   # truth Omega (relative to orbital frame)
    "w{i}_est_x_rad_s", "w{i}_est_y_rad_s", "w{i}_est_z_rad_s",   # Omega in use on board
)
# Truth of the environment and the true drift (appended after the columns above, so a reader of
# the older columns is unaffected): ECI states, density, the differential acceleration available,
# the curvilinear relative state's along-track arc and C1, and the J2-consistent mean-element drift.
_TRUTH = (
    "r1_eci_x_m", "r1_eci_y_m", "r1_eci_z_m", "v1_eci_x_m_s", "v1_eci_y_m_s", "v1_eci_z_m_s",
    "r2_eci_x_m", "r2_eci_y_m", "r2_eci_z_m", "v2_eci_x_m_s", "v2_eci_y_m_s", "v2_eci_z_m_s",
    "rho1_kg_m3", "rho2_kg_m3", "u_avail_m_s2",
    "x_curv_m", "C1_curv_m", "drift_m_orbit", "C1_true_m",
)
# The guidance's mean drift and learned authority from TLM_GUID2 (appended last for the same reason).
_GUID2 = ("C1_raw_fsw{i}_m", "guid_gain{i}", "guid_mean_valid{i}")
COLUMNS: tuple[str, ...] = (
    "t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "C1_m",
    "alpha1_req_deg", "alpha1_deg", "alpha2_req_deg", "alpha2_deg",
    "m2x_Am2", "m2y_Am2", "m2z_Am2", "m1x_Am2", "m1y_Am2", "m1z_Am2",
) + tuple(c.format(i=i) for i in (1, 2) for c in _PER_SAT) + _TRUTH + tuple(
    c.format(i=i) for i in (1, 2) for c in _GUID2)
COL: dict[str, int] = {c: j for j, c in enumerate(COLUMNS)}

# Satellites 3..N of a swarm: their own blocks after every pair column (so the pair's file is as it
# was), then each satellite's swarm state (truth) and its slot.
_EXTRA_SAT = ("alpha{i}_req_deg", "alpha{i}_deg", "m{i}x_Am2", "m{i}y_Am2", "m{i}z_Am2") + _PER_SAT + (
    "r{i}_eci_x_m", "r{i}_eci_y_m", "r{i}_eci_z_m", "v{i}_eci_x_m_s", "v{i}_eci_y_m_s", "v{i}_eci_z_m_s",
    "rho{i}_kg_m3") + _GUID2
_SWARM = ("dx{i}_m", "c1s{i}_m", "slot{i}_m")   # truth: along-track arc and C1 minus the swarm mean's; target


def columns(n_sats: int = 2, swarm: bool = False) -> tuple[str, ...]:
    """The record's columns for n_sats satellites; the pair without a swarm is COLUMNS exactly."""
    if n_sats < 2:
        raise ValueError(f"n_sats: at least 2, got {n_sats}")
    cols = COLUMNS + tuple(c.format(i=i) for i in range(3, n_sats + 1) for c in _EXTRA_SAT)
    if swarm:
        cols += tuple(c.format(i=i) for i in range(1, n_sats + 1) for c in _SWARM)
    return cols


def n_sats_of(ts: Mapping[str, Any]) -> int:
    """How many satellites a record (dict of columns) holds."""
    n = 2
    while f"mode{n + 1}" in ts:
        n += 1
    return n

DRIFT_WINDOW_ORBITS = 3       # drift.final_m_per_orbit: measured over the last 3 orbits of the record
METRICS_DEFINITION = {
    "converged_h": "first time after which |C1_true| < C1_tol_m for the rest of the record, C1_true = -drift / "
                   "(6 pi) with drift the secular along-track drift per orbit of sat 2 relative to sat 1 from "
                   "mean orbital elements (first-order J2 short-period terms removed when J2 is on; "
                   "sim/drift.py): |C1_true| < 1 m is a drift below 6 pi = 18.85 m per orbit",
    "converged_h_C1_linear": "the same on the paper's linear C1 = x'/w + 2 z in straight-line coordinates "
                             "(C1_m column; blind to the orbit's curvature, ~x^2/r, and inconsistent under J2)",
    "drift.final_m_per_orbit": "secular along-track drift measured from the curvilinear along-track position "
                               "over the last 3 orbits (least-squares drift + orbital harmonics, "
                               "sim.drift.measured_secular_drift)",
    "bound_h": "physical minimum time to bring |C1_true| from its initial value to C1_tol_m with the full "
               "differential authority u_avail (both satellites at their extreme drag areas, true density and "
               "airspeed along the run): first t with integral_0^t u_avail dt / w >= |C1_true(0)| - C1_tol_m "
               "(dC1/dt = u / w); null if the run is too short",
}

FREE_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "C1_m")


class Record:
    """Preallocated table of rows; `next_row()` hands out the next row to fill in place, `commit()` adds it.

    Two steps so that a row is in the table only once complete: a run interrupted (SIGINT, SIGTERM,
    an exception) while a row is being filled must not leave a half-written row (t_s NaN) in it."""

    def __init__(self, n_rows: int, columns: Sequence[str] = COLUMNS) -> None:
        self.columns = tuple(columns)
        self.data = np.full((n_rows, len(self.columns)), np.nan)
        self.n = 0

    def next_row(self) -> np.ndarray:
        if self.n >= self.data.shape[0]:   # never silently drop: grow (only if the caller miscounted)
            self.data = np.vstack([self.data, np.full_like(self.data, np.nan)])
        row = self.data[self.n]
        row[:] = np.nan                    # what an uncommitted, interrupted fill left behind
        return row

    def commit(self) -> None:
        """The row last handed out by next_row() is complete: add it to the table."""
        self.n += 1

    def table(self) -> np.ndarray:
        return self.data[: self.n]


# ------------------------------------------------------------------ files
def write_csv(path: Path, data: np.ndarray, columns: Sequence[str]) -> None:
    if data.ndim != 2 or data.shape[1] != len(columns):
        raise ValueError(f"{path}: {data.shape} data for {len(columns)} columns")
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(",".join(columns) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.10g")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Column name -> values, from a .csv or a gzipped .csv.gz (a campaign's kept timeseries).
    Raises ValueError naming the file on a malformed table."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt", encoding="ascii") as f:
            header = f.readline().strip().split(",")
            if not header or header == [""]:
                raise ValueError(f"{path}: empty file (no header line)")
            data = np.loadtxt(f, delimiter=",", ndmin=2)
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e.strerror or e}") from None
    except EOFError:
        raise ValueError(f"{path}: truncated gzip stream") from None
    except ValueError as e:
        raise ValueError(f"{path}: malformed CSV: {e}") from None
    if data.size == 0:
        data = np.empty((0, len(header)))
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} values per row but {len(header)} header columns")
    return {name: data[:, j] for j, name in enumerate(header)}


def write_json(path: Path, obj: Mapping[str, Any]) -> None:
    Path(path).write_text(json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n", encoding="utf-8")


def read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e.strerror or e}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None


def _jsonable(o: Any) -> Any:
    if isinstance(o, Mapping):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return [_jsonable(v) for v in o.tolist()]
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        f = float(o)
        return f if math.isfinite(f) else None   # JSON has no NaN: null = not available
    if isinstance(o, Path):
        return str(o)
    return o


# ------------------------------------------------------------------ quaternions
def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p (x) q for (..., 4) arrays, with A(p (x) q) = A(p) A(q) (fsw_quat_mul)."""
    pv, pw = p[..., :3], p[..., 3:4]
    qv, qw = q[..., :3], q[..., 3:4]
    v = pw * qv + qw * pv - np.cross(pv, qv)
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([v, w], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    return np.concatenate([-q[..., :3], q[..., 3:4]], axis=-1)


def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """A(q) for (..., 4): (w^2 - |v|^2) I + 2 v v^T - 2 w [v x] (fsw_quat_to_dcm)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = (q[..., k] for k in range(4))
    a = np.empty(q.shape[:-1] + (3, 3))
    a[..., 0, 0] = w * w + x * x - y * y - z * z
    a[..., 0, 1] = 2 * (x * y + w * z)
    a[..., 0, 2] = 2 * (x * z - w * y)
    a[..., 1, 0] = 2 * (x * y - w * z)
    a[..., 1, 1] = w * w - x * x + y * y - z * z
    a[..., 1, 2] = 2 * (y * z + w * x)
    a[..., 2, 0] = 2 * (x * z + w * y)
    a[..., 2, 1] = 2 * (y * z - w * x)
    a[..., 2, 2] = w * w - x * x - y * y + z * z
    return a


def attitude_error_rotvec(q_est: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, body axes) of A(q_est) A(q_true)^T, i.e. of q_est (x) q_true^-1.

    Small errors: A_est ~ (I - [e x]) A_true, e = this vector. Sign of q is irrelevant."""
    q_est = q_est / np.linalg.norm(q_est, axis=-1, keepdims=True)
    q_true = q_true / np.linalg.norm(q_true, axis=-1, keepdims=True)
    dq = quat_mul(q_est, quat_conj(q_true))
    dq = np.where(dq[..., 3:4] < 0, -dq, dq)          # shortest rotation
    s = np.linalg.norm(dq[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, dq[..., 3:4])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return dq[..., :3] * scale


def quat_angle(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between two attitudes, in [0, pi]."""
    return np.linalg.norm(attitude_error_rotvec(p, q), axis=-1)


# ------------------------------------------------------------------ metrics
def converged_time(t: np.ndarray, value: np.ndarray, tol: float) -> float | None:
    """First time after which |value| < tol for the rest of the record; None if never.

    A NaN counts as not converged. If the last sample is still outside, None."""
    t = np.asarray(t, float)
    bad = ~(np.abs(np.asarray(value, float)) < tol)
    if t.size == 0 or bad[-1]:
        return None
    idx = np.flatnonzero(bad)
    return float(t[0]) if idx.size == 0 else float(t[idx[-1] + 1])


def pstats(x: np.ndarray) -> dict[str, float | None]:
    """p50/p95 (and the sample count) of the finite values of x."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"p50": None, "p95": None, "n": 0}
    p50, p95 = np.percentile(x, [50, 95])
    return {"p50": float(p50), "p95": float(p95), "n": int(x.size)}


def first_time(t: np.ndarray, cond: np.ndarray) -> float | None:
    idx = np.flatnonzero(cond)
    return float(t[idx[0]]) if idx.size else None


def alpha_error(ts: Mapping[str, np.ndarray], sat: int, settle_s: float,
                formation_mode: int) -> tuple[dict[str, Any], float | None]:
    """|alpha - alpha_req| statistics for one satellite after settling.

    Settling starts at max(settle_s, first time the node is in formation mode); before
    the node computes a required angle there is nothing to compare with."""
    t = ts["t_s"]
    err = np.abs(ts[f"alpha{sat}_deg"] - ts[f"alpha{sat}_req_deg"])
    t_form = first_time(t, ts[f"mode{sat}"] == formation_mode)
    if t_form is None:
        return {"p50": None, "p95": None, "n": 0, "from_h": None}, None
    start = max(settle_s, t_form)
    s = pstats(err[t >= start])
    s["from_h"] = start / 3600.0
    return s, t_form


def _att_est_window(ts: Mapping[str, np.ndarray], sat: int, tol_deg: float, converged_status: int | None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float | None, float | None, float | None]:
    """(ok, t, err, start, t_flag, t_truth) of one satellite's estimation error: the rows with an
    estimate (mask, times, errors), and the start of the statistics (att_est_error)."""
    # Rows without a node answer (missed tick, the final state) carry no estimate: skip them.
    ok = np.isfinite(ts[f"att_err{sat}_deg"]) & np.isfinite(ts[f"ekf_status{sat}"])
    t = ts["t_s"][ok]
    err = ts[f"att_err{sat}_deg"][ok]
    t_truth = converged_time(t, err, tol_deg)
    t_flag = None
    if converged_status is not None:
        hit = np.flatnonzero(ts[f"ekf_status{sat}"][ok] == converged_status)
        t_flag = float(t[hit[0]]) if hit.size else None
    start = t_flag if t_flag is not None else t_truth
    return ok, t, err, start, t_flag, t_truth


def att_est_samples(ts: Mapping[str, np.ndarray], sat: int, tol_deg: float,
                    converged_status: int | None) -> np.ndarray:
    """The estimation errors att_est_error's statistics are taken over (deg): from the filter's first
    CONVERGED on (else from the truth-based convergence); empty when neither happened. Pooling these
    over runs gives a campaign's pooled statistic (scripts/mc_pooled.py)."""
    _, t, err, start, _, _ = _att_est_window(ts, sat, tol_deg, converged_status)
    return err[t >= start] if start is not None else err[:0]


def att_est_error(ts: Mapping[str, np.ndarray], sat: int, tol_deg: float,
                  converged_status: int | None) -> dict[str, Any]:
    """Attitude-estimation error statistics of one satellite after EKF convergence.

    Two convergence times: the filter's own (first time ekf_status reports `converged_status`:
    from then on the estimate is `usable` and flies the controller, even when the status later
    drops back to CONVERGING), which starts the statistics so that truth does not choose the
    window and every estimate the controller used is counted; and the truth-based one (error
    below tol_deg for the rest of the run), for reference."""
    ok, t, err, start, t_flag, t_truth = _att_est_window(ts, sat, tol_deg, converged_status)
    s = pstats(err[t >= start]) if start is not None else {"p50": None, "p95": None, "n": 0}
    out: dict[str, Any] = dict(s)
    out["from_h"] = None if start is None else start / 3600.0
    out["converged_h_flag"] = None if t_flag is None else t_flag / 3600.0
    out["converged_h_truth"] = None if t_truth is None else t_truth / 3600.0
    after = (t >= start) if start is not None else np.zeros(t.size, bool)
    out["max_deg"] = float(np.nanmax(err[after])) if np.any(after) else None
    # filter consistency: share of samples whose error exceeds the filter's own 3-sigma (max axis)
    sig = ts[f"ekf_sigma{sat}_deg"][ok]
    out["frac_beyond_3sigma"] = float(np.mean(err[after] > 3.0 * sig[after])) if np.any(after) else None
    return out


def bounded_metrics(ts: Mapping[str, np.ndarray], orbit_s: float) -> dict[str, float | None]:
    """Extent of the relative trajectory in the last orbit of the record (bounded = small and not growing)."""
    t = ts["t_s"]
    if t.size == 0:
        return {"x_span_last_orbit_m": None, "z_span_last_orbit_m": None, "x_drift_last_orbit_m": None}
    last = t >= t[-1] - orbit_s
    x, z = ts["x_m"][last], ts["z_m"][last]
    return {"x_span_last_orbit_m": float(np.ptp(x)), "z_span_last_orbit_m": float(np.ptp(z)),
            "x_drift_last_orbit_m": float(x[-1] - x[0]),
            "max_range_m": float(np.nanmax(np.sqrt(ts["x_m"] ** 2 + ts["y_m"] ** 2 + ts["z_m"] ** 2)))}


def bound_time(t: np.ndarray, u_avail: np.ndarray, c1_0_m: float, c1_tol_m: float,
               omega_rad_s: float) -> float | None:
    """Earliest time at which full differential authority could have brought |C1| from |c1_0| to c1_tol.

    dC1/dt = u / w (HCW), so with u = u_avail(t) the change available by t is the integral of
    u_avail / w (trapezoid over the record). 0 if already within tolerance, None if never in the record."""
    need = abs(c1_0_m) - c1_tol_m
    if not math.isfinite(need):
        return None
    if need <= 0.0:
        return 0.0
    t = np.asarray(t, float)
    u = np.asarray(u_avail, float)
    ok = np.isfinite(t) & np.isfinite(u)
    t, u = t[ok], u[ok]
    if t.size < 2:
        return None
    gain = np.concatenate([[0.0], np.cumsum(0.5 * (u[1:] + u[:-1]) * np.diff(t))]) / omega_rad_s
    hit = np.flatnonzero(gain >= need)
    if hit.size == 0:
        return None
    j = int(hit[0])
    # linear interpolation inside the interval that crosses the need
    f = (need - gain[j - 1]) / (gain[j] - gain[j - 1])
    return float(t[j - 1] + f * (t[j] - t[j - 1]))


def _finite_first(x: np.ndarray) -> float | None:
    idx = np.flatnonzero(np.isfinite(x))
    return float(x[idx[0]]) if idx.size else None


def _finite_last(x: np.ndarray) -> float | None:
    idx = np.flatnonzero(np.isfinite(x))
    return float(x[idx[-1]]) if idx.size else None


def drift_metrics(ts: Mapping[str, np.ndarray], orbit_s: float, c1_tol_m: float) -> dict[str, Any]:
    """drift block, bound_h, converged_h (on the true drift) from the truth columns; empty without them."""
    from sim import drift as D  # noqa: PLC0415
    t = ts["t_s"]
    if "C1_true_m" not in ts or not np.any(np.isfinite(ts["C1_true_m"])):
        return {}
    c1t = ts["C1_true_m"]
    conv = converged_time(t, c1t, c1_tol_m)
    out: dict[str, Any] = {"converged_h": None if conv is None else conv / 3600.0}
    final = D.measured_secular_drift(t, ts["x_curv_m"], orbit_s, DRIFT_WINDOW_ORBITS)
    out["drift"] = {
        "initial_m_per_orbit": _finite_first(ts["drift_m_orbit"]),
        "final_m_per_orbit": final if math.isfinite(final) else None,
        "final_mean_element_m_per_orbit": _finite_last(ts["drift_m_orbit"]),
        "tol_m_per_orbit": 6.0 * math.pi * c1_tol_m,
        "window_orbits": DRIFT_WINDOW_ORBITS,
    }
    out["C1_true_m"] = {"initial": _finite_first(c1t), "final": _finite_last(c1t),
                        "max_abs": float(np.nanmax(np.abs(c1t)))}
    b = None
    c0 = _finite_first(c1t)
    if c0 is not None and "u_avail_m_s2" in ts:
        b = bound_time(t, ts["u_avail_m_s2"], c0, c1_tol_m, 2.0 * math.pi / orbit_s)
    out["bound_h"] = None if b is None else b / 3600.0
    rho = np.concatenate([ts.get("rho1_kg_m3", np.array([])), ts.get("rho2_kg_m3", np.array([]))])
    rho = rho[np.isfinite(rho)]
    out["density_kg_m3"] = ({"min": float(rho.min()), "mean": float(rho.mean()), "max": float(rho.max())}
                            if rho.size else None)
    u = ts.get("u_avail_m_s2", np.array([]))
    u = u[np.isfinite(u)]
    out["u_avail_m_s2"] = {"min": float(u.min()), "mean": float(u.mean()), "max": float(u.max())} if u.size else None
    return out


def summarise(ts: Mapping[str, np.ndarray], meta: Mapping[str, Any], *, c1_tol_m: float,
              alpha_settle_s: float, att_est_tol_deg: float, formation_mode: int,
              ekf_converged_status: int | None, orbit_s: float) -> dict[str, Any]:
    """summary.json content from a time-series record (dict of columns) and run metadata.

    converged_h is defined on the true drift when the record has it (METRICS_DEFINITION), else on
    the linear C1 (records without truth states: the harness tests' stand-in plants)."""
    t = ts["t_s"]
    c1 = ts["C1_m"]
    conv = converged_time(t, c1, c1_tol_m)
    summary: dict[str, Any] = dict(meta)
    summary["C1_m"] = {"initial": float(c1[0]) if t.size else None,
                       "final": float(c1[-1]) if t.size else None,
                       "max_abs": float(np.nanmax(np.abs(c1))) if t.size else None}
    summary["C1_tol_m"] = c1_tol_m
    summary["converged_h_C1_linear"] = None if conv is None else conv / 3600.0
    summary["converged_h"] = summary["converged_h_C1_linear"]
    dm = drift_metrics(ts, orbit_s, c1_tol_m) if t.size else {}
    summary.update(dm)
    summary["metrics_definition"] = dict(METRICS_DEFINITION) if dm else {
        "converged_h": "first time after which |C1_m| < C1_tol_m for the rest of the record (no truth states)"}
    alpha, form = {}, {}
    sats = range(1, n_sats_of(ts) + 1)
    for i in sats:
        alpha[f"sat{i}"], tf = alpha_error(ts, i, alpha_settle_s, formation_mode)
        form[f"sat{i}"] = None if tf is None else tf / 3600.0
    summary["alpha_error_deg"] = alpha
    summary["formation_mode_from_h"] = form
    point = {}
    for i in sats:
        fh = alpha[f"sat{i}"]["from_h"]
        point[f"sat{i}"] = pstats(ts[f"point_err{i}_deg"][t >= (math.inf if fh is None else fh * 3600.0)])
    summary["pointing_error_deg"] = point
    if meta.get("attitude_source") == "ekf":
        summary["attitude_est_error_deg"] = {
            f"sat{i}": att_est_error(ts, i, att_est_tol_deg, ekf_converged_status) for i in sats}
        conv_ekf = [summary["attitude_est_error_deg"][f"sat{i}"]["converged_h_flag"] for i in sats]
        summary["ekf_converged_h"] = None if None in conv_ekf else max(conv_ekf)
    summary["trajectory"] = bounded_metrics(ts, orbit_s)
    summary["metrics_from"] = (f"decimated record (timeseries.csv, every {meta.get('record_interval_s')} s "
                               "of simulated time, plus the final state)")
    return summary
