"""Fault campaign: every fault class of sil/faults.py over several seeds, against the fault-free run.

    .venv/bin/python -m sil faults SCENARIO --out DIR [--seeds 3] [--first-seed S] [--jobs 2] [--hours H]
                                           [--only CLASS ...] [--run-timeout S]

For each class and seed one closed-loop run (inproc, no figures) with the class's [faults] table merged
into the scenario's. The table (DIR/fault_table.md, printed; DIR/fault_campaign.json) gives per class:
how many runs built the formation (converged_h, on the true drift), held safe (not built, but both
bodies under control: final rates below 3 deg/s, i.e. the 1.5 deg/s roll the EKF flies plus a margin, as
against the launch tumble of 1.7 deg/s), or were lost (faster than that, the run failed, or it hung: no
end within --run-timeout), the time penalty against the fault-free run of the same seed, the flight
fault flags each node raised, and the checks every run must pass whatever the fault: no non-finite
value in the record, no commanded dipole beyond the torquer's limit, no hang.
"""
from __future__ import annotations

import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from sil import _fsw_abi as abi

# Flight fault bits (fsw_types.h FSW_FAULT_*) by bit, for the table (generated from the header).
FAULT_BITS = abi.FAULT_BITS
# flags every healthy run raises in passing (saturation while detumbling, required u beyond u_max)
ROUTINE_BITS = {"CTRL_SAT", "GUID_SAT"}
SAFE_RATE_DEG_S = 3.0

H = 3600.0
# class -> (the [faults] table, what it does); times from the scenario's start
CLASSES: dict[str, tuple[dict[str, Any], str]] = {
    "none": ({}, "fault-free reference"),
    "frame_loss_10pct": ({"frame_loss_prob": 0.10}, "10 % of harness->node frames lost, independently"),
    "frame_loss_bursts": ({"frame_loss_prob": 0.05, "frame_loss_burst": 30.0},
                          "5 % lost in bursts of 30 frames on average"),
    "late_replies": ({"late_reply_prob": 0.10}, "10 % of replies arrive a cycle late"),
    "duplicate_replies": ({"duplicate_reply_prob": 0.10}, "10 % of replies arrive twice"),
    "corrupt_caught": ({"corrupt_caught_prob": 0.05}, "5 % of frames fail their CRC (dropped, counted)"),
    "corrupt_uncaught": ({"corrupt_uncaught_prob": 0.01}, "1 % of frames with flipped bits and a valid CRC"),
    "node_reset_3h": ({"node_reset": [[2, 3 * H]]}, "node 2 restarts at 3 h (state lost)"),
    "node_dead_3h": ({"node_dead": [[2, 3 * H]]}, "node 2 silent from 3 h"),
    "babble_1h": ({"babble": [[2, 3 * H, 4 * H]]}, "node 2 floods the bus from 3 h to 4 h"),
    "mag_stuck_10min": ({"mag_stuck": [[1, 3 * H, 3 * H + 600.0]]}, "magnetometer 1 stuck for 10 min at 3 h"),
    "mag_spikes": ({"mag_spike": [[1, 3 * H + k * 600.0, 5e-5] for k in range(10)]},
                   "ten 50 uT spikes on magnetometer 1 from 3 h"),
    "mag_axis_dead": ({"mag_axis_dead": [[1, 2, 3 * H]]}, "magnetometer 1 z axis reads 0 from 3 h"),
    "torquer_x_dead": ({"torquer_dead": [[1, 0, 0.0]]}, "torquer 1 x axis dead from the start"),
    "torquer_z_dead": ({"torquer_dead": [[1, 2, 0.0]]}, "torquer 1 z axis dead from the start"),
    "torquer_stuck": ({"torquer_stuck": [[1, 1, 3 * H, 0.1]]}, "torquer 1 y axis stuck at 0.1 A m^2 from 3 h"),
    "gnss_outage_1h": ({"gnss_outage": [[1, 3 * H, 4 * H]]}, "GNSS 1 out from 3 h to 4 h (no relative state)"),
}


def _flags(mask: int) -> list[str]:
    return [n for i, n in enumerate(FAULT_BITS) if mask >> i & 1]


def _one(scenario: str, sets: tuple[str, ...], cls: str, seed: int, hours: float | None, out: Path,
         timeout_s: float) -> dict[str, Any]:
    from sil import results as R  # noqa: PLC0415
    from sil import runner  # noqa: PLC0415
    from sil import scenario as S  # noqa: PLC0415
    import tomllib  # noqa: PLC0415
    table, _ = CLASSES[cls]
    doc = tomllib.loads(Path(scenario).read_text(encoding="utf-8"))
    doc = S.apply_sets(doc, list(sets), scenario)
    doc["faults"] = {**doc.get("faults", {}), **table}
    scn = S.from_dict(doc, scenario).with_overrides(seed=seed, hours=hours)
    d = out / "runs" / f"{cls}-seed{seed}"
    row: dict[str, Any] = {"class": cls, "seed": seed}
    try:
        summ = runner.run(scn, d, "inproc", progress=False, figures=False, wall_timeout_s=timeout_s,
                          force=True).summary
    except runner.RunFailed as e:
        summ = R.read_json(d / "summary.json") if (d / "summary.json").exists() else {}
        row["error"] = str(e)
    row["hang"] = "wall-clock timeout" in str(row.get("error", ""))
    row["converged_h"] = summ.get("converged_h")
    ts = R.read_csv(d / "timeseries.csv") if (d / "timeseries.csv").exists() else {}
    if ts:
        dip = np.column_stack([ts[f"m{s}{c}_Am2"] for s in (1, 2) for c in "xyz"])
        faults = [ts[f"faults{s}"] for s in (1, 2)]
        rates = [np.linalg.norm(np.column_stack([ts[f"w{s}_{c}_rad_s"] for c in "xyz"]), axis=1) for s in (1, 2)]
        cfg = R.read_json(d / "config.json") if (d / "config.json").exists() else {}
        mmax = float(cfg.get("plant", {}).get("m_max_Am2", 0.3))          # the torquers' limit
        truth_cols = (["t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "C1_m", "alpha1_deg", "alpha2_deg",
                       "u_avail_m_s2"]
                      + [f"q{s}_{c}" for s in (1, 2) for c in "xyzw"]
                      + [f"w{s}_{c}_rad_s" for s in (1, 2) for c in "xyz"]
                      + [f"{rv}{s}_eci_{c}_{u}" for s in (1, 2) for rv, u in (("r", "m"), ("v", "m_s")) for c in "xyz"])
        truth_cols = [c for c in truth_cols if c in ts]
        row["nonfinite"] = int(sum(np.count_nonzero(~np.isfinite(ts[c][:-1])) for c in truth_cols)
                               + np.count_nonzero(~np.isfinite(dip[:-1])))
        stuck = bool(CLASSES[cls][0].get("torquer_stuck"))
        # a command at the limit may read one DIPOLE LSB (2^-16 A m^2) above it after quantisation
        row["over_limit"] = 0 if stuck else int(np.count_nonzero(np.abs(dip[:-1]) > mmax + 2.0 ** -16))
        row["flags"] = [_flags(int(np.bitwise_or.reduce(f[np.isfinite(f)].astype(np.int64)))) if np.any(np.isfinite(f))
                        else [] for f in faults]
        row["final_rate_deg_s"] = [float(np.degrees(r[-1])) for r in rates]
    else:
        row.update(nonfinite=None, over_limit=None, flags=[[], []], final_rate_deg_s=[math.nan, math.nan])
    row["injected"] = (summ.get("faults") or {}).get("injected")
    row["outcome"] = outcome(row)
    return row


def outcome(row: dict[str, Any]) -> str:
    if row["converged_h"] is not None:
        return "built"
    if "error" not in row and max(row["final_rate_deg_s"]) < SAFE_RATE_DEG_S:
        return "held safe"
    return "lost"


def run_campaign(scenario: str, out: Path, seeds: list[int], jobs: int, hours: float | None,
                 only: list[str] | None, sets: tuple[str, ...], timeout_s: float) -> dict[str, Any]:
    names = only or list(CLASSES)
    if "none" not in names:
        names = ["none"] + names
    out.mkdir(parents=True, exist_ok=True)
    jobs_list = [(c, s) for c in names for s in seeds]
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        futs = {j: ex.submit(_one, scenario, sets, j[0], j[1], hours, out, timeout_s) for j in jobs_list}
        rows = [futs[j].result() for j in jobs_list]
    ref = {r["seed"]: r["converged_h"] for r in rows if r["class"] == "none"}
    for r in rows:
        c, c0 = r["converged_h"], ref.get(r["seed"])
        r["penalty_h"] = None if c is None or c0 is None else c - c0
    return {"scenario": scenario, "seeds": seeds, "hours": hours, "overrides": list(sets), "rows": rows}


def table_markdown(res: dict[str, Any]) -> str:
    lines = ["| fault class | runs | built | held safe | lost | time penalty [h] (median) | flags raised (beyond "
             "saturation) | non-finite / over-limit / hang |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["rows"]:
        r["outcome"] = outcome(r)
    for cls in dict.fromkeys(r["class"] for r in res["rows"]):
        rs = [r for r in res["rows"] if r["class"] == cls]
        pen = [r["penalty_h"] for r in rs if r["penalty_h"] is not None]
        flags = sorted({f for r in rs for node in r["flags"] for f in node} - ROUTINE_BITS)
        chk = (sum(r["nonfinite"] or 0 for r in rs), sum(r["over_limit"] or 0 for r in rs), sum(r["hang"] for r in rs))
        med = f"{np.median(pen):+.2f}" if pen else "-"
        lines.append(f"| {cls} | {len(rs)} | {sum(r['outcome'] == 'built' for r in rs)} | "
                     f"{sum(r['outcome'] == 'held safe' for r in rs)} | {sum(r['outcome'] == 'lost' for r in rs)} | "
                     f"{med} | {', '.join(flags) or '-'} | {chk[0]} / {chk[1]} / {chk[2]} |")
    lines.append("")
    for cls in dict.fromkeys(r["class"] for r in res["rows"]):
        lines.append(f"- {cls}: {CLASSES[cls][1]}; [faults] {CLASSES[cls][0] or '{}'}")
    errs = [r for r in res["rows"] if r.get("error")]
    for r in errs:
        lines.append(f"- {r['class']} seed {r['seed']}: {r['error']}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from sil import results as R  # noqa: PLC0415
    ap = argparse.ArgumentParser(prog="python -m sil faults", description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", help="(not with --report)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--report", action="store_true", help="only print the table of DIR/fault_campaign.json again")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--hours", type=float)
    ap.add_argument("--only", nargs="+", choices=sorted(CLASSES))
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE")
    ap.add_argument("--run-timeout", type=float, default=900.0, help="a run longer than this is a hang, s")
    a = ap.parse_args(argv)
    if a.report:
        try:
            res = R.read_json(a.out / "fault_campaign.json")
        except ValueError as e:
            print(f"error: {e}")
            return 2
        text = table_markdown(res)
        (a.out / "fault_table.md").write_text(text, encoding="utf-8")
        print(text)
        return 0
    if a.scenario is None:
        ap.error("a SCENARIO is needed (or --report)")
    if a.seeds < 1 or a.jobs < 1 or not a.run_timeout > 0:
        ap.error("--seeds, --jobs and --run-timeout must be positive")
    from sil import scenario as S  # noqa: PLC0415
    try:
        S.load(a.scenario, sets=a.set).with_overrides(hours=a.hours)       # fail early, clearly
    except S.ScenarioError as e:
        print(f"error: {e}")
        return 2
    res = run_campaign(a.scenario, a.out, list(range(a.first_seed, a.first_seed + a.seeds)), a.jobs, a.hours,
                       a.only, tuple(a.set), a.run_timeout)
    R.write_json(a.out / "fault_campaign.json", res)
    text = table_markdown(res)
    (a.out / "fault_table.md").write_text(text, encoding="utf-8")
    print(text)
    bad = any((r["nonfinite"] or 0) or (r["over_limit"] or 0) or r["hang"] for r in res["rows"])
    return 1 if bad else 0
