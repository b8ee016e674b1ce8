#!/usr/bin/env python3
"""How a swarm run held its slots: per satellite, from when its orbit-mean offset stays within the slot
tolerance, and after a start time the worst orbit-mean slot error and how often |drift| < the drift
tolerance (docs/swarm.md).

    .venv/bin/python scripts/swarm_hold.py out/swarm12-real 100
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sil import results as R  # noqa: E402
from sil import swarm as SW  # noqa: E402


def main(argv: list[str]) -> int:
    if len(argv) not in (1, 2):
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(argv[0])
    t0_h = float(argv[1]) if len(argv) == 2 else 100.0
    try:
        sw = json.loads((out / "summary.json").read_text())["swarm"]
        ts = R.read_csv(out / "timeseries.csv")
    except (OSError, KeyError, ValueError) as e:
        print(f"swarm_hold: {out}: not a swarm run's output ({e})", file=sys.stderr)
        return 1
    n, T, tol, dtol = sw["n_sats"], sw["orbit_s"], sw["slot_tol_m"], sw["drift_tol_m_per_orbit"]
    t = ts["t_s"]
    late = t >= t0_h * 3600.0
    print(f"sat  within {tol:g} m for good from [h]  worst |error| after {t0_h:g} h [m]  "
          f"|drift| < {dtol:g} m/orbit after {t0_h:g} h [% of rows]  max |drift| [m/orbit]")
    for i in range(1, n + 1):
        err = SW.orbit_mean(t, ts[f"dx{i}_m"], T) - ts[f"slot{i}_m"]
        drift = -6.0 * math.pi * ts[f"c1s{i}_m"]
        bad = np.nonzero(~(np.abs(err) < tol))[0]
        since = t[bad[-1] + 1] / 3600.0 if bad.size and bad[-1] + 1 < t.size else (None if bad.size else 0.0)
        print(f"{i:3d}  {'never' if since is None else f'{since:.1f}':>30}  {np.nanmax(np.abs(err[late])):>30.1f}  "
              f"{100.0 * np.mean(np.abs(drift[late]) < dtol):>40.1f}  {np.nanmax(np.abs(drift[late])):>20.1f}")
    big_out = big_all = out_all = late_all = 0
    for i in range(1, n + 1):
        mode = f"mode{i}"
        if mode not in ts:
            break
        big = late & (np.abs(-6.0 * math.pi * ts[f"c1s{i}_m"]) > dtol)
        out_f = ts[mode] < 3                                   # DETUMBLE, ACQUIRE (or SAFE): not FORMATION
        big_out += int(np.sum(big & out_f))
        big_all += int(big.sum())
        out_all += int(np.sum(late & out_f))
        late_all += int(late.sum())
    if big_all and late_all:
        print(f"after {t0_h:g} h: out of FORMATION in {100.0 * out_all / late_all:.1f} % of the rows, in "
              f"{100.0 * big_out / big_all:.1f} % of the rows with |drift| > {dtol:g} m/orbit")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
