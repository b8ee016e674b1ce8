"""Lockstep scheduler: one closed-loop run of a scenario.

Per control cycle k (t = k dt):
    s = plant.sensors()                          # torquers off: measure first
    inputs[i] <- s (attitude frames only when attitude_source = truth)
    outs = transport.exchange(k, t, inputs)      # every node runs exactly one cycle
    dipole[i] = outs[i].dipole_Am2, or ZERO when node i missed the tick (counted; a node
                silent `max_consecutive_misses` cycles in a row fails the run)
    plant.step(dipole, dt)                       # dipoles held while the plant integrates

A row of the record is written every `record_interval_s` (truth sampled before the step,
with the outputs of that same cycle) and once more for the final state.

The transport is a context manager that reaps its node processes; the loop runs inside
it, so close() runs on normal exit, exceptions, Ctrl-C (KeyboardInterrupt), SIGTERM (the
CLI turns it into an exception) and the wall-clock timeout.
"""
from __future__ import annotations

import gzip
import math
import os
import platform
import shutil
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sil import _fsw_abi as abi
from sil import outdir
from sil import results as R
from sil import spacecraft
from sil.faults import FAULT_STREAM, FaultInjector
from sil.scenario import Scenario

FSW_MODE_DETUMBLE = abi.FSW_MODE_DETUMBLE        # fsw_mode_t, fsw_ekf_status_t (generated from the headers)
FSW_MODE_FORMATION = abi.FSW_MODE_FORMATION
FSW_EKF_CONVERGED = abi.FSW_EKF_CONVERGED
RAD2DEG = 180.0 / math.pi
PROGRESS_EVERY = 600         # cycles between progress-bar updates (10 simulated minutes at 1 s)


class RunFailed(RuntimeError):
    """The run could not complete; the message says why. Partial results are on disk."""


@dataclass
class RunOutcome:
    summary: dict[str, Any]
    out_dir: Path


TRANSPORTS = ("vcan", "inproc", "inproc-bus")   # inproc-bus: inproc over python-can's virtual bus


def vcan_available(ifname: str = "vcan0") -> bool:
    return Path("/sys/class/net", ifname).exists()


def resolve_transport(kind: str) -> str:
    if kind == "auto":
        return "vcan" if vcan_available() else "inproc"
    if kind not in TRANSPORTS:
        raise ValueError(f"--transport must be {', '.join(TRANSPORTS)} or auto, got {kind!r}")
    return kind


# ------------------------------------------------------------------ factories (replaced by fakes in tests)
def default_plant_factory(scn: Scenario) -> tuple[Any, Any]:
    """(PlantConfig, FormationPlant) for the scenario, seeded from scn.seed."""
    from sim.plant import FormationPlant, PlantConfig  # noqa: PLC0415
    try:
        cfg = PlantConfig.from_dict(scn.plant_dict())
    except (TypeError, ValueError, KeyError) as e:
        raise RunFailed(f"{scn.path}: [plant] rejected by sim.plant.PlantConfig: {e}") from None
    return cfg, FormationPlant(cfg, np.random.default_rng(scn.seed))


def default_transport_factory(kind: str, node_configs: list[dict[str, float]], log_path: Path,
                              log_frames: bool = True, **opts: Any) -> Any:
    from sil.transport import open_transport  # noqa: PLC0415
    return open_transport(kind, node_configs, log_path, log_frames=log_frames, **opts)


def _node_inputs_cls() -> Any:
    from sil.transport import NodeInputs  # noqa: PLC0415
    return NodeInputs


def default_free_motion(plant_cfg: Any, scn: Scenario, n_rows: int) -> np.ndarray:
    """Fig. 4: the same launch with no differential drag (sim.plant.free_relative_motion),
    sampled on the record's time grid. C1 uses the nominal mean motion of the launch orbit."""
    from sim import constants  # noqa: PLC0415
    from sim.plant import free_relative_motion  # noqa: PLC0415
    t_grid = np.arange(n_rows) * scn.record_interval_s
    t_grid = np.append(t_grid[t_grid < scn.duration_s], scn.duration_s)
    t, rp, rv = free_relative_motion(plant_cfg, scn.seed, t_grid)
    omega = math.sqrt(constants.MU_EARTH_M3_S2 / (constants.R_EARTH_M + plant_cfg.altitude_m) ** 3)
    c1 = rv[:, 0] / omega + 2.0 * rp[:, 2]
    return np.column_stack([np.asarray(t, float), rp, rv, c1])


# ------------------------------------------------------------------ the loop
def run(scn: Scenario, out_dir: Path, transport: str = "auto", *, progress: bool = True,
        wall_timeout_s: float | None = None, figures: bool = True,
        plant_factory: Callable[[Scenario], tuple[Any, Any]] = default_plant_factory,
        transport_factory: Callable[[str, list[dict[str, float]], Path], Any] = default_transport_factory,
        node_inputs_cls: Callable[..., Any] | None = None,
        free_motion: Callable[[Any, Scenario, int], np.ndarray] | None = default_free_motion,
        ekf_converged_status: int | None = None, compress_log: bool = True, force: bool = False) -> RunOutcome:
    """Run the scenario closed loop and write the results folder.

    Raises OutDirError before anything runs when out_dir cannot be used (a file, not writable, not
    empty without force), RunFailed when the run could not complete (its partial results, marked
    partial, are in out_dir). Results are written to a work folder and moved into place at the end."""
    out_dir = Path(out_dir)
    kind = resolve_transport(transport)
    work = outdir.prepare(out_dir, force)
    try:
        return _run_in(work, scn, out_dir, kind, progress, wall_timeout_s, figures, plant_factory,
                       transport_factory, node_inputs_cls, free_motion, ekf_converged_status, compress_log)
    finally:
        if work.exists():                      # not committed: setup failed before the loop
            shutil.rmtree(work, ignore_errors=True)


def _run_in(work: Path, scn: Scenario, out_dir: Path, kind: str, progress: bool, wall_timeout_s: float | None,
            figures: bool, plant_factory: Callable[[Scenario], tuple[Any, Any]],
            transport_factory: Callable[[str, list[dict[str, float]], Path], Any],
            node_inputs_cls: Callable[..., Any] | None,
            free_motion: Callable[[Any, Scenario, int], np.ndarray] | None,
            ekf_converged_status: int | None, compress_log: bool) -> RunOutcome:
    plant_cfg, plant = plant_factory(scn)
    derived = spacecraft.onboard_config(plant_cfg, scn.model_error)
    node_cfgs = scn.node_configs(derived)
    n_sat = len(node_cfgs)
    swarm_plan = link = None
    if scn.swarm is not None:
        swarm_plan, link = _swarm_setup(scn, plant_cfg, plant, node_cfgs)
    if derived:                                # a real plant config: its epoch dates the onboard IGRF
        for c in node_cfgs:
            spacecraft.check_onboard_field(c, plant_cfg.epoch_utc, f"{scn.path}: [fsw]")
    NodeInputs = node_inputs_cls or _node_inputs_cls()
    if ekf_converged_status is None:
        ekf_converged_status = FSW_EKF_CONVERGED

    n = scn.n_cycles
    dt = scn.control_period_s
    rec_every = scn.record_every
    n_rows = (n - 1) // rec_every + 2                 # every rec_every-th cycle + the final state
    columns = R.columns(n_sat, scn.swarm is not None)
    rec = R.Record(n_rows, columns)
    C = R.COL if columns == R.COLUMNS else {c: j for j, c in enumerate(columns)}
    misses = [0] * n_sat
    consec = [0] * n_sat
    max_consec = scn.max_consecutive_misses
    truth_src = scn.attitude_source == "truth"
    control = scn.control
    dip = np.zeros((n_sat, 3))
    log_path = work / "can.log"
    error: str | None = None
    t_wall0 = time.perf_counter()
    k = 0
    tr_name = kind
    stats: dict[str, Any] = {}
    bar = _progress_bar(scn, progress)
    s0 = plant.sensors()
    omega = float(np.linalg.norm(np.cross(s0.r_eci_m[0], s0.v_eci_m_s[0])) / np.dot(s0.r_eci_m[0], s0.r_eci_m[0]))
    inputs = [NodeInputs(mag_body_T=s0.mag_body_T[i], mag_new=True, r_eci_m=s0.r_eci_m[i],
                         v_eci_m_s=s0.v_eci_m_s[i], gnss_new=True, rel_pos_m=s0.rel_pos_m,
                         rel_vel_m_s=s0.rel_vel_m_s, rel_new=True, q_body_orb=None,
                         rate_body_orb_rad_s=None) for i in range(n_sat)]
    deadline = None if wall_timeout_s is None else time.monotonic() + wall_timeout_s
    inj = FaultInjector(scn.faults, scn.seed, n_sat, dt) if scn.faults.active else None
    slots = None if swarm_plan is None else swarm_plan.slots_m
    j2 = bool(getattr(getattr(plant, "cfg", None), "j2", False))   # the along-track state's model (sim.swarm)
    tr = None
    try:
        with transport_factory(kind, node_cfgs, log_path, **({} if scn.can_log else {"log_frames": False})) as tr:
            tr_name = getattr(tr, "name", kind)
            if inj is not None:
                if not hasattr(tr, "set_faults"):
                    raise RunFailed(f"the {tr_name} transport cannot inject faults ([faults] is set)")
                tr.set_faults(inj)
            exchange = tr.exchange
            sensors = plant.sensors
            step = plant.step
            mag_every, gnss_every, rel_every = scn.mag_every, scn.gnss_every, scn.rel_every
            node_inputs = list(enumerate(inputs))
            pair_rel = link is None             # a swarm node's relative state is its ISL_SLOT frame
            s = s0
            for k in range(n):
                t = k * dt
                if k:
                    s = sensors()
                mag_new = k % mag_every == 0
                gnss_new = k % gnss_every == 0
                rel_new = k % rel_every == 0
                mv = s.mag_valid
                gv = getattr(s, "gnss_valid", None)          # None: the plant has no GNSS outages
                rel_ok = rel_new and getattr(s, "rel_valid", True)
                for i, inp in node_inputs:
                    inp.mag_body_T = s.mag_body_T[i]
                    inp.mag_new = mag_new and bool(mv[i])
                    inp.r_eci_m = s.r_eci_m[i]
                    inp.v_eci_m_s = s.v_eci_m_s[i]
                    inp.gnss_new = gnss_new and (gv is None or bool(gv[i]))
                    inp.rel_pos_m = s.rel_pos_m
                    inp.rel_vel_m_s = s.rel_vel_m_s
                    inp.rel_new = rel_ok and pair_rel
                    if truth_src:
                        inp.q_body_orb = s.q_body_orb[i]
                        inp.rate_body_orb_rad_s = s.rate_body_orb_rad_s[i]
                if link is not None:
                    _swarm_link(link, plant, k, t, inputs, j2)
                if inj is not None:
                    inj.sensors(t, inputs)
                outs = exchange(k, t, inputs)
                for i in range(n_sat):
                    o = outs[i]
                    if o is None:
                        dip[i] = 0.0
                        misses[i] += 1
                        consec[i] += 1
                        if consec[i] >= max_consec and not (inj is not None and inj.expected_silent(i, t)):
                            raise RunFailed(
                                f"node {i + 1} silent: no answer to {consec[i]} consecutive ticks "
                                f"(cycles {k - consec[i] + 1}..{k}, t = {t:.0f} s); "
                                f"max_consecutive_misses = {max_consec}")
                    else:
                        consec[i] = 0
                        if control:
                            dip[i] = o.dipole_Am2
                if inj is not None:
                    inj.actuators(t, dip)              # what faulty torquers make of the commands
                if k % rec_every == 0:
                    _record_row(rec.next_row(), C, t, plant.truth(), outs, dip, misses, slots, j2)
                    rec.commit()
                if bar is not None and k % PROGRESS_EVERY == 0 and k:
                    el = time.perf_counter() - t_wall0
                    bar.update(t - bar.n)
                    bar.set_postfix_str(f"RTF {t / el:6.0f}x  C1 {rec.data[rec.n - 1, C['C1_m']]:+8.3f} m",
                                        refresh=False)
                if deadline is not None and time.monotonic() > deadline:   # every exchange
                    raise RunFailed(f"wall-clock timeout: {wall_timeout_s:g} s elapsed at simulated "
                                    f"t = {t:.0f} s of {scn.duration_s:.0f} s")
                step(dip, dt)
            k = n
            _record_row(rec.next_row(), C, n * dt, plant.truth(), None, None, misses, slots, j2)
            rec.commit()
            stats = dict(tr.stats())
            if bar is not None:
                bar.update(n * dt - bar.n)
    except RunFailed as e:
        error = str(e)
    except KeyboardInterrupt:
        error = f"interrupted (Ctrl-C or SIGTERM) at cycle {k}, t = {k * dt:.0f} s"
    except Exception as e:  # noqa: BLE001  (node died, transport error, plant error: all end the run cleanly)
        if tr is None:
            error = f"could not start the {kind} transport: {type(e).__name__}: {e}"
        else:
            error = f"{type(e).__name__}: {e} (at cycle {k}, t = {k * dt:.0f} s)"
    finally:
        if bar is not None:
            bar.close()
    wall_s = time.perf_counter() - t_wall0
    if not stats and tr is not None:
        try:
            stats = dict(tr.stats())           # frames counted up to the failure
        except Exception:  # noqa: BLE001
            stats = {}
    sim_s = k * dt

    # Everything below goes to the work folder, with interrupts deferred until it is complete and in place.
    with outdir.deferred_interrupts():
        summary = _write_results(work, scn, plant_cfg, node_cfgs, rec, C, omega, error,
                                 free_motion if link is None else None, n_rows,
                                 log_path, stats, compress_log, tr_name, wall_s, k * dt, misses,
                                 ekf_converged_status, figures, inj, swarm_plan, link)
        outdir.commit(work, out_dir)
    if error is not None:
        raise RunFailed(f"{error}; partial results in {out_dir}")
    return RunOutcome(summary, out_dir)


# Metrics whose meaning is "over the whole run" or "at its end": a run that stopped early has them
# only for the part it simulated.
PARTIAL_METRICS = ("converged_h", "converged_h_C1_linear", "C1_m.final", "C1_true_m.final", "drift.final_m_per_orbit",
                   "drift.final_mean_element_m_per_orbit", "bound_h", "trajectory", "alpha_error_deg",
                   "pointing_error_deg", "attitude_est_error_deg", "ekf_converged_h", "formation_mode_from_h")


def _write_results(work: Path, scn: Scenario, plant_cfg: Any, node_cfgs: list[dict[str, float]], rec: R.Record,
                   C: dict[str, int], omega: float, error: str | None,
                   free_motion: Callable[[Any, Scenario, int], np.ndarray] | None, n_rows: int, log_path: Path,
                   stats: dict[str, Any], compress_log: bool, tr_name: str, wall_s: float, sim_s: float,
                   misses: list[int], ekf_converged_status: int, figures: bool,
                   inj: FaultInjector | None, swarm_plan: Any = None, link: Any = None) -> dict[str, Any]:
    # the CAN log's gzip (zlib runs without the GIL) beside the derived columns, the CSVs and free motion
    with ThreadPoolExecutor(1, thread_name_prefix="gzip-can-log") as pool:
        log_job = pool.submit(_finish_log, log_path, stats, compress_log)
        table = rec.table()
        # one orbital period for every "per orbit" figure: the launch orbit's (as orbit_s of the summary)
        _derive_columns(table, C, j2=bool(getattr(plant_cfg, "j2", False)), orbit_s=2 * math.pi / omega)
        R.write_csv(work / "timeseries.csv", table, rec.columns)
        if error is None and free_motion is not None:
            R.write_csv(work / "free_motion.csv", free_motion(plant_cfg, scn, n_rows), R.FREE_COLUMNS)
        log_info = log_job.result()
    ts = {c: table[:, j] for j, c in enumerate(rec.columns)}
    meta = _meta(scn, tr_name, wall_s, sim_s, stats, misses, node_cfgs, error, log_info)
    rho = table[:, [C["rho1_kg_m3"], C["rho2_kg_m3"]]]
    rho = rho[np.isfinite(rho)]
    meta["faults"] = None if inj is None else {"table": scn.faults.record(), "injected": inj.stats(),
                                               "seed": [scn.seed, FAULT_STREAM]}
    meta["environment"] = spacecraft.environment_record(plant_cfg)
    meta["model_error"] = spacecraft.model_error_record(
        plant_cfg, scn.model_error, (float(rho.min()), float(rho.max())) if rho.size else None, node_cfgs[0])
    summary = R.summarise(ts, meta, c1_tol_m=scn.c1_tol_m, alpha_settle_s=scn.alpha_settle_s,
                          att_est_tol_deg=scn.att_est_tol_deg, formation_mode=FSW_MODE_FORMATION,
                          ekf_converged_status=ekf_converged_status, orbit_s=2 * math.pi / omega)
    if swarm_plan is not None:
        from sil import swarm as SW  # noqa: PLC0415
        summary["swarm"] = {"spec": scn.swarm.record() if scn.swarm is not None else None,
                            "plan": _plan_record(swarm_plan),
                            "isl": {"frames_sent": link.sent, "frames_dropped": link.dropped},
                            **SW.swarm_metrics(ts, len(node_cfgs), scn.swarm, 2 * math.pi / omega,
                                               swarm_plan.bound_s)}
        summary["bound_h"] = summary["swarm"]["bound_h"]
    summary["partial"] = error is not None
    summary["incomplete_metrics"] = list(PARTIAL_METRICS) if error is not None else []
    R.write_json(work / "summary.json", summary)
    _write_config(work, scn, plant_cfg, node_cfgs)
    if figures and table.shape[0] > 1:
        from sil import plots  # noqa: PLC0415  (matplotlib import is slow; only when drawing)
        plots.draw_all(work)
    return summary


def _record_row(row: np.ndarray, C: dict[str, int], t: float, tru: Any, outs: Any, dip: Any,
                misses: list[int], slots: np.ndarray | None = None, j2: bool = False) -> None:
    row[C["t_s"]] = t
    row[C["x_m"]:C["x_m"] + 3] = tru.rel_pos_m
    row[C["vx_m_s"]:C["vx_m_s"] + 3] = tru.rel_vel_m_s
    row[C["C1_m"]] = tru.c1_m
    a = tru.alpha_rad
    row[C["alpha1_deg"]] = a[0] * RAD2DEG
    row[C["alpha2_deg"]] = a[1] * RAD2DEG
    n = len(misses)
    if dip is not None:
        for i in range(n):
            row[C[f"m{i + 1}x_Am2"]:C[f"m{i + 1}x_Am2"] + 3] = dip[i]
    r = getattr(tru, "r_eci_m", None)            # absent: a stand-in plant of the harness tests
    if r is not None:
        v = tru.v_eci_m_s
        for i in range(n):
            s = i + 1
            row[C[f"r{s}_eci_x_m"]:C[f"r{s}_eci_x_m"] + 3] = r[i]
            row[C[f"v{s}_eci_x_m_s"]:C[f"v{s}_eci_x_m_s"] + 3] = v[i]
            row[C[f"rho{s}_kg_m3"]] = tru.density_kg_m3[i]
        row[C["u_avail_m_s2"]] = tru.u_avail_m_s2
        if slots is not None:
            from sim.swarm import along_track_state  # noqa: PLC0415
            dx, c1 = along_track_state(r, v, j2)
            for i in range(n):
                row[C[f"dx{i + 1}_m"]] = dx[i]
                row[C[f"c1s{i + 1}_m"]] = c1[i]
                row[C[f"slot{i + 1}_m"]] = slots[i]
    a = tru.alpha_rad
    for i in range(2, n):
        row[C[f"alpha{i + 1}_deg"]] = a[i] * RAD2DEG
    q, w = tru.q_body_orb, tru.rate_body_orb_rad_s
    for i in range(n):
        s = i + 1
        row[C[f"q{s}_x"]:C[f"q{s}_x"] + 4] = q[i]
        row[C[f"w{s}_x_rad_s"]:C[f"w{s}_x_rad_s"] + 3] = w[i]
        row[C[f"missed{s}"]] = misses[i]
        o = outs[i] if outs is not None else None
        if o is None:
            continue
        row[C[f"alpha{s}_req_deg"]] = o.alpha_req_rad * RAD2DEG
        row[C[f"mode{s}"]] = o.mode
        row[C[f"faults{s}"]] = o.faults
        row[C[f"alpha{s}_est_deg"]] = o.alpha_est_rad * RAD2DEG
        row[C[f"C1_fsw{s}_m"]] = o.c1_m
        row[C[f"u_req{s}_m_s2"]] = o.u_req_m_s2
        row[C[f"C1_raw_fsw{s}_m"]] = o.c1_raw_m
        row[C[f"guid_gain{s}"]] = o.guid_gain
        row[C[f"guid_mean_valid{s}"]] = o.guid_mean_valid
        row[C[f"ekf_status{s}"]] = o.ekf_status
        row[C[f"ekf_sigma{s}_deg"]] = o.ekf_sigma_att_rad * RAD2DEG
        row[C[f"q{s}_est_x"]:C[f"q{s}_est_x"] + 4] = o.q_est_orb
        row[C[f"q{s}_tgt_x"]:C[f"q{s}_tgt_x"] + 4] = o.q_target_orb
        row[C[f"w{s}_est_x_rad_s"]:C[f"w{s}_est_x_rad_s"] + 3] = o.rate_est_rad_s


def _derive_columns(table: np.ndarray, C: dict[str, int], j2: bool = False, orbit_s: float | None = None) -> None:
    """Columns computed once over the whole record (vectorised): the true drift, attitude errors."""
    if table.shape[0] == 0:
        return
    st = [table[:, C[c]:C[c] + 3] for c in ("r1_eci_x_m", "v1_eci_x_m_s", "r2_eci_x_m", "v2_eci_x_m_s")]
    ok = np.all(np.isfinite(np.hstack(st)), axis=1)
    if np.any(ok):
        from sim import drift  # noqa: PLC0415
        d = drift.drift_series(*(x[ok] for x in st), j2=j2, orbit_s=orbit_s)
        table[ok, C["x_curv_m"]] = d.along_track_m
        table[ok, C["C1_curv_m"]] = d.c1_curvilinear_m
        table[ok, C["drift_m_orbit"]] = d.drift_m_per_orbit
        table[ok, C["C1_true_m"]] = d.c1_equivalent_m
    n = 2
    while f"q{n + 1}_x" in C:
        n += 1
    for s in range(1, n + 1):
        q = table[:, C[f"q{s}_x"]:C[f"q{s}_x"] + 4]
        qe = table[:, C[f"q{s}_est_x"]:C[f"q{s}_est_x"] + 4]
        qt = table[:, C[f"q{s}_tgt_x"]:C[f"q{s}_tgt_x"] + 4]
        with np.errstate(invalid="ignore", divide="ignore"):
            e = R.attitude_error_rotvec(qe, q) * RAD2DEG
            table[:, C[f"att_err{s}_x_deg"]:C[f"att_err{s}_x_deg"] + 3] = e
            table[:, C[f"att_err{s}_deg"]] = np.linalg.norm(e, axis=1)
            table[:, C[f"point_err{s}_deg"]] = R.quat_angle(q, qt) * RAD2DEG


def _swarm_setup(scn: Scenario, plant_cfg: Any, plant: Any, node_cfgs: list[dict[str, float]]) -> tuple[Any, Any]:
    """Slot assignment from the initial (deployment) state, each node's slot_mode/slot_target_m, the link."""
    from sil import swarm as SW  # noqa: PLC0415
    from sim import swarm as S  # noqa: PLC0415
    from sim.plant import drag_area_extremes_m2  # noqa: PLC0415
    assert scn.swarm is not None
    if not hasattr(plant, "r_eci_m"):
        raise RunFailed(f"{scn.path}: [swarm] needs a plant with ECI states (sim.plant.FormationPlant), "
                        f"got {type(plant).__name__}")
    r, v = plant.r_eci_m, plant.v_eci_m_s
    dx, c1 = S.along_track_state(r, v, bool(plant_cfg.j2))
    omega = float(np.linalg.norm(np.cross(r[0], v[0])) / np.dot(r[0], r[0]))
    tru = plant.truth()
    lo, hi = drag_area_extremes_m2(plant_cfg)
    u_half = S.own_half_authority_m_s2(float(np.mean(tru.density_kg_m3)), float(np.mean(tru.airspeed_m_s)), lo, hi,
                                       plant_cfg.mass_kg)
    if not u_half > 0.0:
        raise RunFailed(f"{scn.path}: [swarm] needs drag authority (drag, differential_drag, density > 0)")
    c0 = node_cfgs[0]          # what the flight law plans with (fsw_slots.h defaults where [fsw] is silent)
    flown = c0.get("slot_auth_frac", 0.8) * (c0.get("slot_level_max", 1.0) - c0.get("slot_level_min", 0.0))
    p = SW.plan(scn.swarm, dx, -3.0 * omega * c1, 3.0 * u_half, omega, a_flown_m_s2=3.0 * u_half * flown)
    for cfg, slot in zip(node_cfgs, p.slots_m):
        cfg["slot_mode"] = 1.0
        cfg["slot_target_m"] = float(slot)
    return p, SW.IslLink(scn.swarm, len(node_cfgs), scn.control_period_s, scn.seed)


def _swarm_link(link: Any, plant: Any, k: int, t: float, inputs: list[Any], j2: bool) -> None:
    """Measure the truth when the link will need it; hand each node its ISL_SLOT of this cycle."""
    if link.due_measure(k):
        from sim.swarm import along_track_state  # noqa: PLC0415
        link.measure(k, *along_track_state(plant.r_eci_m, plant.v_eci_m_s, j2))
    fr = link.frames(k, t)
    for i, inp in enumerate(inputs):
        inp.isl = None if fr is None else fr[i]


def _plan_record(p: Any) -> dict[str, Any]:
    return {"slots_m": p.slots_m, "times_h": p.times_s / 3600.0, "a_max_m_s2": p.a_max_m_s2,
            "bound_h": p.bound_s / 3600.0, "order": p.order, "collision_check": p.collision,
            "min_time_bound_h": p.unconstrained_bound_s / 3600.0, "collision_swaps": p.swaps,
            "a_flown_m_s2": p.a_flown_m_s2, "flown_bang_bang_h": p.flown_s / 3600.0,
            "bound_definition": "closed-form bang-bang time of the satellite with the farthest slot (in time), "
                                "HCW along-track model e'' = -3 u with |u| <= u_half = half of one satellite's "
                                "drag authority at the initial density (about a reference at mid drag), from "
                                "the initial state relative to the swarm mean"}


def _progress_bar(scn: Scenario, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm  # noqa: PLC0415
    return tqdm(total=scn.duration_s, unit="s", unit_scale=False, desc=f"{scn.name} sim",
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s sim [{elapsed}<{remaining}]{postfix}",
                mininterval=0.5)


def _finish_log(log_path: Path, stats: dict[str, Any], compress: bool) -> dict[str, Any] | None:
    """Keep the whole CAN log, gzip-compressed (level 1: ~0.6 s and 59 -> 14 MB for a 12 h run).

    python-can's LogReader and `zcat | canplayer` read it as it is. Nothing is dropped: the
    summary states the frame count, which is the line count of the log."""
    if not log_path.exists():
        return None
    path = log_path
    if compress:
        path = log_path.with_name(log_path.name + ".gz")
        with open(log_path, "rb") as src, gzip.open(path, "wb", compresslevel=1) as dst:
            shutil.copyfileobj(src, dst, 1 << 20)
        log_path.unlink()
    frames = None if stats.get("tx") is None else int(stats["tx"]) + int(stats.get("rx") or 0)
    return {"file": path.name, "format": "candump -L (python-can CanutilsLogWriter)"
            + (", gzip" if compress else ""), "frames": frames, "complete": True}


def _meta(scn: Scenario, tr_name: str, wall_s: float, sim_s: float, stats: dict[str, Any],
          misses: list[int], node_cfgs: list[dict[str, float]], error: str | None,
          log_info: dict[str, Any] | None) -> dict[str, Any]:
    frames = {"tx": stats.get("tx"), "rx": stats.get("rx"), "bad": stats.get("bad"),
              "missed_ticks": stats.get("missed_ticks", sum(misses))}
    for key in ("late", "partial_replies", "clamped"):       # what a real transport also counts
        if key in stats:
            frames[key] = stats[key]
    return {
        "status": "ok" if error is None else "failed",
        "error": error,
        "scenario": scn.name,
        "scenario_file": str(scn.path),
        "overrides": list(scn.overrides),
        "seed": scn.seed,
        "transport": tr_name,
        "attitude_source": scn.attitude_source,
        "control": scn.control,
        "sim_hours": sim_s / 3600.0,
        "requested_hours": scn.duration_s / 3600.0,
        "control_period_s": scn.control_period_s,
        "record_interval_s": scn.record_interval_s,
        "wall_s": wall_s,
        "realtime_factor": sim_s / wall_s if wall_s > 0 else None,
        "frames": frames,
        "missed_ticks_per_node": {f"sat{i + 1}": m for i, m in enumerate(misses)},
        "missed_tick_policy": "zero dipole for that cycle",
        "can_log": log_info,
        "host": {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count()},
    }


def _write_config(out_dir: Path, scn: Scenario, plant_cfg: Any, node_cfgs: list[dict[str, float]]) -> None:
    """What ran: the scenario file verbatim, the resolved plant config and node configs."""
    try:
        shutil.copyfile(scn.path, out_dir / "scenario.toml")
    except (OSError, shutil.SameFileError):
        pass
    import dataclasses  # noqa: PLC0415
    plant = dataclasses.asdict(plant_cfg) if dataclasses.is_dataclass(plant_cfg) else dict(getattr(plant_cfg, "__dict__", {}))
    R.write_json(out_dir / "config.json", {"plant": plant, "nodes": node_cfgs,
                                           "seed": scn.seed, "duration_s": scn.duration_s})
