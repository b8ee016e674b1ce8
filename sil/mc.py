"""Monte Carlo over launch-error seeds: N closed-loop runs in parallel processes (inproc).

Run i uses seed = scenario seed + i, which redraws the launch errors (16) and every
other random input of the plant (noise, disturbances). Each run gets its own results
folder DIR/runs/seed_<seed>/ (summary.json, timeseries.csv, CAN log; no figures); the
aggregate goes to DIR/mc_summary.json, DIR/mc_runs.csv, DIR/mc_table.md and
DIR/mc_convergence_hist.png.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from sil import results as R
from sil.scenario import Scenario

RUN_FIELDS = ("seed", "status", "C1_initial_m", "C1_final_m", "converged_h", "bound_h", "C1_true_initial_m",
              "drift_final_m_per_orbit",
              "alpha1_err_p50_deg", "alpha1_err_p95_deg", "alpha2_err_p50_deg", "alpha2_err_p95_deg",
              "att1_est_p50_deg", "att1_est_p95_deg", "att2_est_p50_deg", "att2_est_p95_deg",
              "wall_s", "error")


def _one(scn: Scenario, seed: int, out_dir: Path) -> dict[str, Any]:
    """Worker: one run; never raises (a failed run is a row with status failed)."""
    from sil import runner  # noqa: PLC0415
    s = scn.with_overrides(seed=seed)
    try:
        # the campaign owns its run folders: a rerun replaces them
        return runner.run(s, out_dir, "inproc", progress=False, figures=False, force=True).summary
    except runner.RunFailed as e:
        summ = R.read_json(out_dir / "summary.json") if (out_dir / "summary.json").exists() else {}
        summ.update({"seed": seed, "status": "failed", "error": str(e)})
        return summ
    except Exception as e:  # noqa: BLE001  (setup errors: report as a failed row, keep the campaign going)
        return {"seed": seed, "status": "failed", "error": f"{type(e).__name__}: {e}"}


def run_row(summary: dict[str, Any]) -> dict[str, Any]:
    """One row of the campaign table from a run summary."""
    def get(*keys: str) -> Any:
        d: Any = summary
        for k in keys:
            if not isinstance(d, dict) or k not in d:
                return None
            d = d[k]
        return d
    return {"seed": summary.get("seed"), "status": summary.get("status", "failed"),
            "C1_initial_m": get("C1_m", "initial"), "C1_final_m": get("C1_m", "final"),
            "converged_h": summary.get("converged_h"), "bound_h": summary.get("bound_h"),
            "C1_true_initial_m": get("C1_true_m", "initial"),
            "drift_final_m_per_orbit": get("drift", "final_m_per_orbit"),
            "alpha1_err_p50_deg": get("alpha_error_deg", "sat1", "p50"),
            "alpha1_err_p95_deg": get("alpha_error_deg", "sat1", "p95"),
            "alpha2_err_p50_deg": get("alpha_error_deg", "sat2", "p50"),
            "alpha2_err_p95_deg": get("alpha_error_deg", "sat2", "p95"),
            "att1_est_p50_deg": get("attitude_est_error_deg", "sat1", "p50"),
            "att1_est_p95_deg": get("attitude_est_error_deg", "sat1", "p95"),
            "att2_est_p50_deg": get("attitude_est_error_deg", "sat2", "p50"),
            "att2_est_p95_deg": get("attitude_est_error_deg", "sat2", "p95"),
            "wall_s": summary.get("wall_s"), "error": summary.get("error")}


def aggregate(rows: Sequence[dict[str, Any]], sim_hours: float) -> dict[str, Any]:
    """Campaign statistics: success = run completed and converged_h is not null."""
    n = len(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    conv = np.array([r["converged_h"] for r in ok if r["converged_h"] is not None], float)
    out: dict[str, Any] = {
        "runs": n, "completed": len(ok), "failed": n - len(ok), "converged": int(conv.size),
        "success_rate": conv.size / n if n else None, "sim_hours": sim_hours,
        "failed_seeds": [r["seed"] for r in rows if r["status"] != "ok"],
        "not_converged_seeds": [r["seed"] for r in ok if r["converged_h"] is None],
    }
    if conv.size:
        q = np.percentile(conv, [5, 50, 95])
        out["converged_h"] = {"min": float(conv.min()), "p5": float(q[0]), "p50": float(q[1]),
                              "p95": float(q[2]), "max": float(conv.max()), "mean": float(conv.mean())}
    else:
        out["converged_h"] = None
    for key in ("alpha1_err_p95_deg", "alpha2_err_p95_deg", "C1_initial_m"):
        v = np.array([r[key] for r in ok if r[key] is not None], float)
        out[f"{key}_median"] = float(np.median(np.abs(v) if key.startswith("C1") else v)) if v.size else None
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}" if math.isfinite(v) else "-"
    return str(v)


def table_markdown(rows: Sequence[dict[str, Any]], agg: dict[str, Any]) -> str:
    cols = [c for c in RUN_FIELDS if c != "error"
            and not (c.startswith("att") and all(r[c] is None for r in rows))]   # EKF columns: EKF runs only
    cols = [c for c in cols if not all(r.get(c) is None for r in rows) or c in ("converged_h", "seed", "status")]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in sorted(rows, key=lambda r: r["seed"] if r["seed"] is not None else -1):
        lines.append("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    c = agg["converged_h"]
    lines += ["", f"runs {agg['runs']}, completed {agg['completed']}, converged {agg['converged']}, "
                  f"success rate {_fmt(agg['success_rate'])} over {agg['sim_hours']:g} h"]
    if c:
        lines.append(f"convergence time [h]: min {c['min']:.2f}, p5 {c['p5']:.2f}, p50 {c['p50']:.2f}, "
                     f"p95 {c['p95']:.2f}, max {c['max']:.2f}, mean {c['mean']:.2f}")
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"seed {r['seed']} failed: {r['error']}")
    return "\n".join(lines) + "\n"


def run_mc(scn: Scenario, runs: int, out_dir: Path, jobs: int | None = None,
           progress: bool = True) -> dict[str, Any]:
    if runs < 1:
        raise ValueError(f"--runs must be >= 1, got {runs}")
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {jobs}")
    out_dir = Path(out_dir)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    seeds = [scn.seed + i for i in range(runs)]
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm  # noqa: PLC0415
        bar = tqdm(total=runs, desc="monte carlo", unit="run")
    ctx = multiprocessing.get_context("spawn")   # clean workers: no inherited locks or loaded libraries
    ex = ProcessPoolExecutor(max_workers=min(jobs, runs), mp_context=ctx)
    try:
        futs = {ex.submit(_one, scn, s, out_dir / "runs" / f"seed_{s}"): s for s in seeds}
        for f in as_completed(futs):
            try:
                summ = f.result()
            except Exception as e:  # noqa: BLE001  (a worker process died)
                summ = {"seed": futs[f], "status": "failed", "error": f"worker died: {type(e).__name__}: {e}"}
            rows.append(run_row(summ))
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"converged {sum(r['converged_h'] is not None for r in rows)}/{len(rows)}")
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar.close()
    rows.sort(key=lambda r: r["seed"])
    agg = aggregate(rows, scn.duration_s / 3600.0)
    agg.update({"scenario": scn.name, "scenario_file": str(scn.path), "overrides": list(scn.overrides),
                "seeds": seeds, "jobs": jobs,
                "transport": "inproc", "attitude_source": scn.attitude_source,
                "wall_s": time.perf_counter() - t0})
    R.write_json(out_dir / "mc_summary.json", {"aggregate": agg, "runs": rows})
    _write_rows_csv(out_dir / "mc_runs.csv", rows)
    (out_dir / "mc_table.md").write_text(table_markdown(rows, agg), encoding="utf-8")
    from sil import plots  # noqa: PLC0415
    conv = np.array([np.nan if r["converged_h"] is None else r["converged_h"] for r in rows], float)
    plots.mc_histogram(conv, runs, out_dir / "mc_convergence_hist.png",
                       f"{scn.name}: convergence time over {runs} launch-error seeds ({agg['sim_hours']:g} h runs)")
    return agg


def _write_rows_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    import csv  # noqa: PLC0415
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(RUN_FIELDS))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in RUN_FIELDS})
