#!/usr/bin/env python3
"""How a swarm run held its slots: per satellite, from when its orbit-mean offset stays within the slot
tolerance, and after a start time the worst orbit-mean slot error and how often |drift| < the drift
tolerance (docs/swarm.md); and how often FORMATION was left (to DETUMBLE or ACQUIRE) per hour of
FORMATION, by the angle alpha commanded just before.

    .venv/bin/python scripts/swarm_hold.py out/swarm12-real 100
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sil import _fsw_abi as ABI  # noqa: E402
from sil import results as R  # noqa: E402
from sil import swarm as SW  # noqa: E402

ALPHA_EDGES_DEG = (0.0, 35.0, 45.0, 55.0, 65.0, 75.0, 90.0)
DROPS_FROM_H = 3.0                      # after the deployment's detumbling and first acquisition


def formation_drops(t_s: np.ndarray, mode: np.ndarray, alpha_req_deg: np.ndarray,
                    edges_deg: tuple[float, ...] = ALPHA_EDGES_DEG,
                    t_min_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Hours spent in FORMATION and the number of exits from it (to any other mode), per bin of the
    commanded alpha (edges in deg, the last bin closed), over the rows at or after t_min_s. An exit is
    counted in the bin of the last FORMATION row before it; rows without a finite alpha are left out;
    the rows are taken as equally spaced."""
    t_s, mode, a = (np.asarray(x, dtype=float) for x in (t_s, mode, alpha_req_deg))
    nb = len(edges_deg) - 1
    hours, drops = np.zeros(nb), np.zeros(nb, dtype=int)
    if t_s.size < 2:
        return hours, drops
    dt_h = (t_s[1] - t_s[0]) / 3600.0
    form = (mode == ABI.FSW_MODE_FORMATION) & (t_s >= t_min_s) & np.isfinite(a)
    b = np.clip(np.searchsorted(np.asarray(edges_deg), np.nan_to_num(a), side="right") - 1, 0, nb - 1)
    np.add.at(hours, b[form], dt_h)
    exits = np.nonzero(form[:-1] & (mode[1:] != ABI.FSW_MODE_FORMATION))[0]
    np.add.at(drops, b[exits], 1)
    return hours, drops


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
        out_f = ts[mode] < ABI.FSW_MODE_FORMATION             # DETUMBLE, ACQUIRE (or SAFE)
        big_out += int(np.sum(big & out_f))
        big_all += int(big.sum())
        out_all += int(np.sum(late & out_f))
        late_all += int(late.sum())
    if big_all and late_all:
        print(f"after {t0_h:g} h: out of FORMATION in {100.0 * out_all / late_all:.1f} % of the rows, in "
              f"{100.0 * big_out / big_all:.1f} % of the rows with |drift| > {dtol:g} m/orbit")
    if "mode1" in ts and "alpha1_req_deg" in ts:
        hours = np.zeros(len(ALPHA_EDGES_DEG) - 1)
        drops = np.zeros(len(ALPHA_EDGES_DEG) - 1, dtype=int)
        for i in range(1, n + 1):
            h, d = formation_drops(t, ts[f"mode{i}"], ts[f"alpha{i}_req_deg"], t_min_s=DROPS_FROM_H * 3600.0)
            hours += h
            drops += d
        print(f"exits from FORMATION after {DROPS_FROM_H:g} h, all satellites, by the alpha commanded before:")
        for j in range(len(hours)):
            rate = f"{drops[j] / hours[j]:.2f} per h" if hours[j] > 0 else "-"
            print(f"  {ALPHA_EDGES_DEG[j]:4.0f} .. {ALPHA_EDGES_DEG[j + 1]:3.0f} deg: {hours[j]:8.1f} h in FORMATION, "
                  f"{drops[j]:5d} exits, {rate}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
