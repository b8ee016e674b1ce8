"""scripts/mc_pooled.py: the campaign's estimation error pooled over runs, from each filter's first
CONVERGED on, the same window as the runs' own summary (sil.results.att_est_error)."""
from __future__ import annotations

import gzip
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import mc_pooled as MP  # noqa: E402
from sil import _fsw_abi as ABI  # noqa: E402
from sil import results as R  # noqa: E402

C = ABI.FSW_EKF_CONVERGED


def _run(err1: list[float], st1: list[float], err2: list[float], st2: list[float]) -> dict[str, np.ndarray]:
    n = len(err1)
    return {"t_s": np.arange(n) * 10.0, "att_err1_deg": np.array(err1, float), "ekf_status1": np.array(st1, float),
            "ekf_sigma1_deg": np.ones(n), "att_err2_deg": np.array(err2, float),
            "ekf_status2": np.array(st2, float), "ekf_sigma2_deg": np.ones(n)}


def test_pooled_from_the_first_converged_of_each_filter():
    nan = float("nan")
    a = _run([50, 40, 3, 1, 2, nan], [1, 2, C, 2, C, nan], [9, 8, 7, 6, 5, 4], [1, C, C, C, C, C])
    b = _run([30, 20, 10, 4, 4, 4], [1, 1, 1, 1, C, C], [90, 90, 90, 90, 90, 90], [1, 1, 1, 1, 1, 1])
    per_sat = MP.pooled_errors([a, b], tol_deg=10.0)
    # sat 1: run a from row 2 (its first CONVERGED; a later CONVERGING row still counts, the NaN row
    # carries no estimate), run b from row 4
    assert per_sat[1].tolist() == [3, 1, 2, 4, 4]
    # sat 2: run a from row 1; run b never CONVERGED nor within 10 deg: nothing
    assert per_sat[2].tolist() == [8, 7, 6, 5, 4]
    # the same window as each run's own summary statistics
    for ts in (a, b):
        for sat in (1, 2):
            s = R.att_est_error(ts, sat, 10.0, C)
            v = R.att_est_samples(ts, sat, 10.0, C)
            assert s["n"] == v.size
            if v.size:
                assert s["p50"] == float(np.percentile(v, 50))


def test_truth_based_start_when_the_flag_never_came():
    ts = _run([30, 12, 9, 8, 7, 6], [1] * 6, [1] * 6, [C] * 6)
    assert MP.pooled_errors([ts], tol_deg=10.0)[1].tolist() == [9, 8, 7, 6]


def test_reads_a_kept_timeseries_and_reports(tmp_path, capsys):
    d = tmp_path / "camp"
    (d / "timeseries").mkdir(parents=True)
    ts = _run([50, 2, 3, 4], [1, C, C, C], [50, 5, 6, 7], [1, C, C, C])
    cols = list(ts)
    rows = "\n".join(",".join(repr(float(ts[k][i])) for k in cols) for i in range(4))
    with gzip.open(d / "timeseries" / "run_000000.csv.gz", "wt", encoding="ascii") as f:
        f.write(",".join(cols) + "\n" + rows + "\n")
    assert MP.main(["mc_pooled.py", str(d)]) == 0
    out = capsys.readouterr().out
    assert "sat1: p50 3.00 deg" in out and "sat2: p50 6.00 deg" in out and "all: p50 4.50 deg" in out


def test_a_folder_without_timeseries_is_an_error(tmp_path, capsys):
    assert MP.main(["mc_pooled.py", str(tmp_path)]) == 1
    assert "holds no run_" in capsys.readouterr().err
    assert MP.main(["mc_pooled.py"]) == 2


def test_a_truncated_timeseries_is_an_error_naming_it(tmp_path, capsys):
    d = tmp_path / "camp"
    (d / "timeseries").mkdir(parents=True)
    blob = gzip.compress(b"t_s,att_err1_deg,ekf_status1\n" + b"0,1,3\n" * 1000)
    (d / "timeseries" / "run_000000.csv.gz").write_bytes(blob[: len(blob) // 2])
    assert MP.main(["mc_pooled.py", str(d)]) == 1
    err = capsys.readouterr().err
    assert "run_000000.csv.gz" in err and "truncated" in err
