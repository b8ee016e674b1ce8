#!/usr/bin/env python3
"""A campaign's attitude-estimation error pooled over every sample of its kept timeseries, from each
filter's first CONVERGED on (the window of the runs' summary.json `attitude_est_error_deg`, whose
per-run p50 / p95 the campaign report takes the median of). Keep every run's timeseries for it:

    .venv/bin/python -m sil mc sil/campaigns/real_solar.toml --out DIR --keep-worst 50
    .venv/bin/python scripts/mc_pooled.py DIR
"""
from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sil import _fsw_abi as ABI  # noqa: E402
from sil import results as R  # noqa: E402


def pooled_errors(ts_list: list[dict[str, np.ndarray]], tol_deg: float) -> dict[int, np.ndarray]:
    """Per satellite number, the errors after first CONVERGED of every run, concatenated."""
    out: dict[int, list[np.ndarray]] = {}
    for ts in ts_list:
        sat = 1
        while f"att_err{sat}_deg" in ts:
            out.setdefault(sat, []).append(R.att_est_samples(ts, sat, tol_deg, ABI.FSW_EKF_CONVERGED))
            sat += 1
    return {k: np.concatenate(v) for k, v in out.items()}


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    out = Path(argv[1])
    files = sorted((out / "timeseries").glob("run_*.csv*"))
    if not files:
        print(f"error: {out}/timeseries holds no run_*.csv.gz (run the campaign with --keep-worst N, N >= runs)",
              file=sys.stderr)
        return 1
    try:
        runs = json.loads((out / "mc_summary.json").read_text())["runs"]
    except (OSError, ValueError, KeyError):
        runs = None
    # the truth-based start of a filter that never declared CONVERGED: the scenario's threshold
    try:
        tol = float(tomllib.loads((out / "scenario.toml").read_text())["metrics"]["att_est_tol_deg"])
    except (OSError, ValueError, KeyError, TypeError):
        tol = 10.0
    try:
        per_sat = pooled_errors([R.read_csv(f) for f in files], tol)
    except (ValueError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    kept = f"{len(files)} of {runs} runs" if runs is not None else f"{len(files)} runs"
    print(f"{out}: estimation error pooled over {kept} (samples after each filter's first CONVERGED)")
    allv = np.concatenate(list(per_sat.values())) if per_sat else np.empty(0)
    for sat, v in list(per_sat.items()) + [(0, allv)]:
        name = f"sat{sat}" if sat else "all"
        if v.size:
            p50, p95 = np.percentile(v, [50.0, 95.0])
            print(f"  {name}: p50 {p50:.2f} deg, p95 {p95:.2f} deg ({v.size} samples)")
        else:
            print(f"  {name}: no sample after a CONVERGED")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
