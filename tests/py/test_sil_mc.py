"""Monte Carlo aggregation and table on synthetic run summaries (no simulation)."""
from __future__ import annotations

import numpy as np
import pytest

from sil import mc


def _summ(seed, conv, status="ok", ekf=False):
    s = {"seed": seed, "status": status, "C1_m": {"initial": 10.0 * seed, "final": 0.1},
         "converged_h": conv, "alpha_error_deg": {"sat1": {"p50": 1.0, "p95": 5.0}, "sat2": {"p50": 2.0, "p95": 6.0}},
         "wall_s": 10.0, "error": None if status == "ok" else "node 2 silent"}
    if ekf:
        s["attitude_est_error_deg"] = {"sat1": {"p50": 3.0, "p95": 9.0}, "sat2": {"p50": 4.0, "p95": 8.0}}
    return s


def test_aggregate_statistics_and_success_rate():
    conv = [1.0, 2.0, 3.0, 4.0, None, 6.0]
    rows = [mc.run_row(_summ(i, c)) for i, c in enumerate(conv)] + [mc.run_row(_summ(9, None, "failed"))]
    agg = mc.aggregate(rows, 12.0)
    ok = np.array([1.0, 2.0, 3.0, 4.0, 6.0])
    assert agg["runs"] == 7 and agg["completed"] == 6 and agg["failed"] == 1 and agg["converged"] == 5
    assert agg["success_rate"] == pytest.approx(5 / 7)
    assert agg["converged_h"]["p50"] == pytest.approx(np.median(ok))
    assert agg["converged_h"]["p95"] == pytest.approx(np.percentile(ok, 95))
    assert agg["converged_h"]["max"] == 6.0 and agg["converged_h"]["mean"] == pytest.approx(3.2)
    assert agg["failed_seeds"] == [9] and agg["not_converged_seeds"] == [4]
    md = mc.table_markdown(rows, agg)
    assert "seed 9 failed: node 2 silent" in md and "success rate 0.714" in md
    assert "att1_est_p50_deg" not in md                              # no EKF run: no EKF columns
    md_ekf = mc.table_markdown([mc.run_row(_summ(1, 1.0, ekf=True))], mc.aggregate([mc.run_row(_summ(1, 1.0, ekf=True))], 1.0))
    assert "att1_est_p50_deg" in md_ekf


def test_no_converged_run():
    rows = [mc.run_row(_summ(1, None))]
    agg = mc.aggregate(rows, 1.0)
    assert agg["converged_h"] is None and agg["success_rate"] == 0.0


def test_bad_arguments(tmp_path):
    from sil import scenario as S
    scn = S.from_dict({"run": {"name": "x", "seed": 1, "duration_h": 0.01, "control_period_s": 1.0,
                               "attitude_source": "truth"}}, "x.toml", plant_fields=False)
    with pytest.raises(ValueError, match="--runs"):
        mc.run_mc(scn, 0, tmp_path)


def test_real_campaign_in_parallel_processes(tmp_path):
    """Two short real runs through the process pool: files, table and histogram are written."""
    from pathlib import Path
    from sil import results as R
    from sil import scenario as S
    from sil.transport import INPROC_LIB
    if not INPROC_LIB.exists():
        pytest.skip(f"{INPROC_LIB} not built (make can)")
    scn = S.load(Path(__file__).resolve().parents[2] / "sil/scenarios/short.toml").with_overrides(hours=0.05)
    agg = mc.run_mc(scn, 2, tmp_path, jobs=2, progress=False)
    assert agg["runs"] == 2 and agg["completed"] == 2 and agg["seeds"] == [1, 2]
    for s in (1, 2):
        summ = R.read_json(tmp_path / "runs" / f"seed_{s}" / "summary.json")
        assert summ["seed"] == s and summ["transport"] == "inproc" and summ["sim_hours"] == pytest.approx(0.05)
    for f in ("mc_summary.json", "mc_runs.csv", "mc_table.md", "mc_convergence_hist.png"):
        assert (tmp_path / f).stat().st_size > 0
    c0 = [R.read_json(tmp_path / "runs" / f"seed_{s}" / "summary.json")["C1_m"]["initial"] for s in (1, 2)]
    assert c0[0] != c0[1]                                           # different launch errors per seed
