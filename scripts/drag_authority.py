#!/usr/bin/env python3
"""The authority k a run's flight code used (telemetry guid_gain1/2) against the plant's density ratio,
orbit by orbit: truth = the orbit's mean of rho{i}_kg_m3 over the density the flight code assumes
(summary.json model_error). With guid_gain_learn = 2 the first is fsw_dragest's estimate from the
orbit's energy (docs/fsw-guidance.md, docs/validation.md).

    .venv/bin/python scripts/drag_authority.py out/real-energy [FROM_H]
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sil import results as R  # noqa: E402
from sim import constants as C  # noqa: E402


def main(argv: list[str]) -> int:
    if len(argv) not in (1, 2):
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(argv[0])
    from_h = float(argv[1]) if len(argv) == 2 else 3.0
    try:
        rho_assumed = float(json.loads((out / "summary.json").read_text())["model_error"]["density_kg_m3"]["onboard"])
        ts = R.read_csv(out / "timeseries.csv")
    except (OSError, KeyError, ValueError, TypeError) as e:
        print(f"error: {out}: not a results folder of `python -m sil run` with a density model ({e})",
              file=sys.stderr)
        return 2
    need = ("t_s", "r1_eci_x_m", "r1_eci_y_m", "r1_eci_z_m", "rho1_kg_m3", "rho2_kg_m3", "guid_gain1", "guid_gain2")
    missing = [c for c in need if c not in ts]
    if missing:
        print(f"error: {out}/timeseries.csv: no column {', '.join(missing)}", file=sys.stderr)
        return 2
    t = np.asarray(ts["t_s"], dtype=float)
    r = math.sqrt(sum(float(ts[f"r1_eci_{a}_m"][0]) ** 2 for a in "xyz"))
    period_s = 2.0 * math.pi * math.sqrt(r ** 3 / C.MU_EARTH_M3_S2)
    print(f"orbit {period_s:.0f} s, assumed density {rho_assumed:g} kg/m^3")
    print("   from_h  k_onboard_1  k_onboard_2  truth_1  truth_2")
    start = from_h * 3600.0
    while start + period_s <= t[-1]:
        m = (t >= start) & (t < start + period_s)
        k1, k2 = (float(np.nanmean(np.asarray(ts[f"guid_gain{i}"], dtype=float)[m])) for i in (1, 2))
        q1, q2 = (float(np.nanmean(np.asarray(ts[f"rho{i}_kg_m3"], dtype=float)[m])) / rho_assumed for i in (1, 2))
        print(f"{start / 3600.0:9.2f}  {k1:11.3f}  {k2:11.3f}  {q1:7.3f}  {q2:7.3f}")
        start += period_s
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
