#!/usr/bin/env python3
"""A pair campaign's falls to DETUMBLE and its runs within the issue's time goals, from its kept
timeseries and rows (docs/validation.md, "DETUMBLE from 8 deg/s in real.toml"):

    .venv/bin/python -m sil mc sil/campaigns/real_solar.toml --out DIR --keep-worst 50
    .venv/bin/python scripts/mc_falls.py DIR [BASE]

A fall is a step from ACQUIRE or FORMATION to DETUMBLE after the first hour; it is roll-dominated when
the body rate about the long axis (body z) exceeds twice the rate across it in the row before. With
BASE (another campaign of the same seeds) it lists the seeds that moved into and out of the goal.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sil import _fsw_abi as ABI  # noqa: E402
from sil import results as R  # noqa: E402

AFTER_H = 1.0
F107_SPLIT_SFU = 160.0


@dataclass(frozen=True)
class Fall:
    sat: int
    t_h: float
    from_mode: int
    roll_deg_s: float
    across_deg_s: float


def falls(ts: dict[str, np.ndarray], after_h: float = AFTER_H) -> tuple[list[Fall], float]:
    """The falls to DETUMBLE of every satellite after `after_h`, and the hours spent in FORMATION then."""
    t_h = ts["t_s"] / 3600.0
    dt_h = float(np.median(np.diff(t_h))) if t_h.size > 1 else 0.0
    out: list[Fall] = []
    form_h = 0.0
    sat = 1
    while f"mode{sat}" in ts:
        m = ts[f"mode{sat}"]
        w = np.degrees(np.column_stack([ts[f"w{sat}_{a}_rad_s"] for a in "xyz"]))
        form_h += float(np.count_nonzero((m == ABI.FSW_MODE_FORMATION) & (t_h > after_h))) * dt_h
        step = (m[:-1] >= ABI.FSW_MODE_ACQUIRE) & (m[1:] == ABI.FSW_MODE_DETUMBLE) & (t_h[1:] > after_h)
        for i in np.flatnonzero(step):
            out.append(Fall(sat, float(t_h[i + 1]), int(m[i]), float(abs(w[i, 2])), float(np.hypot(w[i, 0], w[i, 1]))))
        sat += 1
    return out, form_h


def within(row: dict, k_bound: float, plus_h: float) -> bool:
    c = row.get("converged_h")
    return c is not None and c <= k_bound * row["bound_h"] + plus_h


def load_rows(d: Path) -> dict[int, dict]:
    """seed -> the run's row (DIR/rows/run_*.json)."""
    rows = {}
    for f in sorted((d / "rows").glob("run_*.json")):
        r = json.loads(f.read_text())["row"]
        rows[int(r["seed"])] = r
    return rows


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    d = Path(argv[1])
    rows = load_rows(d)
    if not rows:
        print(f"error: {d}/rows holds no run_*.json (not a campaign folder)", file=sys.stderr)
        return 1
    by_run = {int(r["run_id"]): r for r in rows.values()}
    n_form = n_det = n_roll = 0
    hours = 0.0
    rolls: list[float] = []
    per_band = {True: [0, 0], False: [0, 0]}  # above the split: [falls from FORMATION, runs]
    files = sorted((d / "timeseries").glob("run_*.csv*"))
    try:
        for f in files:
            fl, h = falls(R.read_csv(f))
            hours += h
            form = [x for x in fl if x.from_mode == ABI.FSW_MODE_FORMATION]
            n_form += len(form)
            n_det += len(fl)
            n_roll += sum(1 for x in fl if x.roll_deg_s > 2.0 * x.across_deg_s)
            rolls += [x.roll_deg_s for x in fl]
            row = by_run.get(int(f.name.split("_")[1].split(".")[0]))
            if row is not None and row.get("plant.msis_f107_sfu") is not None:
                band = per_band[float(row["plant.msis_f107_sfu"]) > F107_SPLIT_SFU]
                band[0] += len(form)
                band[1] += 1
    except (ValueError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"{d}: {len(rows)} runs, {len(files)} timeseries kept")
    print(f"  falls FORMATION -> DETUMBLE after {AFTER_H:g} h: {n_form} in {hours:.0f} h of FORMATION")
    if n_det:
        print(f"  falls to DETUMBLE after {AFTER_H:g} h: {n_det}, roll-dominated {n_roll}, "
              f"median |roll rate| at the fall {np.median(rolls):.2f} deg/s")
    for above, (n, runs) in per_band.items():
        if runs:
            print(f"  F10.7 {'above' if above else 'up to'} {F107_SPLIT_SFU:g}: {n / runs:.2f} falls from FORMATION a run"
                  f" ({runs} runs)")
    print(f"  within 2 bound_h + 1.5 h: {sum(within(r, 2.0, 1.5) for r in rows.values())}; "
          f"within 1.5 bound_h + 1 h: {sum(within(r, 1.5, 1.0) for r in rows.values())}")
    if len(argv) == 3:
        base = load_rows(Path(argv[2]))
        common = sorted(set(base) & set(rows))
        into = [s for s in common if within(rows[s], 2.0, 1.5) and not within(base[s], 2.0, 1.5)]
        out = [s for s in common if within(base[s], 2.0, 1.5) and not within(rows[s], 2.0, 1.5)]
        print(f"  against {argv[2]} ({len(common)} common seeds): into the goal {into}, out of it {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
