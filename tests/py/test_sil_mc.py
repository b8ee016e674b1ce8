"""Campaign statistics, worst-run choice, the Parquet table's columns and the report on synthetic rows
(no simulation; the real campaigns are in test_sil_campaign.py)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sil import campaign as C
from sil import mc

ROOT = Path(__file__).resolve().parents[2]


def _camp(tmp_path: Path, runs: int) -> C.Campaign:
    p = tmp_path / "c.toml"
    p.write_text(f'[campaign]\nscenario = "{ROOT / "sil/scenarios/short.toml"}"\nruns = {runs}\nmaster_seed = 1\n'
                 'first_seed = 10\nhours = 0.1\n[axes."plant.mass_kg"]\nvalues = [3.0, 4.0]\n', encoding="utf-8")
    return C.load(p)


def _rec(camp: C.Campaign, i: int, conv: float | None, status: str = "ok", bound: float | None = 1.0,
         c1_final: float = 0.5) -> dict:
    spec = C.run_spec(camp, i)
    summ = {"status": status, "error": None if status == "ok" else "node 2 silent", "converged_h": conv,
            "bound_h": bound, "C1_true_m": {"initial": -10.0 * (i + 1), "final": c1_final},
            "alpha_error_deg": {"sat1": {"p50": 1.0, "p95": 5.0 + i}, "sat2": {"p50": 2.0, "p95": 6.0}},
            "frames": {"tx": 100 + i}, "sim_hours": 0.1, "wall_s": 1.5, "realtime_factor": 240.0,
            "metrics_definition": {"converged_h": "text"}, "host": {"cpus": 2}, "overrides": ["x"]}
    if status != "ok":
        summ = {"status": status, "error": "node 2 silent", "wall_s": 0.5}
    return {"row": mc.make_row(spec, summ), "summary": summ}


def test_statistics_fraction_percentiles_ratio_and_failures(tmp_path):
    camp = _camp(tmp_path, 8)
    conv = [1.0, 2.0, 3.0, 4.0, None, 6.0, 2.5]
    rows = {i: _rec(camp, i, c, bound=0.5) for i, c in enumerate(conv)}
    rows[7] = _rec(camp, 7, None, "failed")
    s = mc.statistics(camp, rows)
    ok = np.array([1.0, 2.0, 3.0, 4.0, 6.0, 2.5])
    assert s["finished"] == 8 and s["ok"] == 7 and s["failed"] == 1 and s["converged"] == 6 and not s["partial"]
    assert s["converged_fraction"] == pytest.approx(6 / 8) and s["converged_fraction_of_ok"] == pytest.approx(6 / 7)
    assert s["converged_h"]["p50"] == pytest.approx(np.median(ok))
    assert s["converged_h"]["p95"] == pytest.approx(np.percentile(ok, 95)) and s["converged_h"]["max"] == 6.0
    assert s["converged_over_bound"]["p50"] == pytest.approx(np.median(ok / 0.5))
    assert s["C1_true_m.initial"]["max"] == 70.0                  # |C1_true(0)|
    assert [f["run_id"] for f in s["failures"]] == [7] and s["failures"][0]["seed"] == 17
    assert "--seed 17" in s["failures"][0]["rerun"] and "--set plant.mass_kg=4.0" in s["failures"][0]["rerun"]
    assert [r["run_id"] for r in s["not_converged"]] == [4]
    del rows[7]
    assert mc.statistics(camp, rows)["partial"]


def test_worst_runs_not_converged_first_then_latest(tmp_path):
    camp = _camp(tmp_path, 6)
    rows = {0: _rec(camp, 0, 1.0), 1: _rec(camp, 1, None, c1_final=3.0), 2: _rec(camp, 2, 5.0),
            3: _rec(camp, 3, None, c1_final=-9.0), 4: _rec(camp, 4, 2.0), 5: _rec(camp, 5, None, "failed")}
    assert mc.worst(rows, 3) == [3, 1, 2]
    assert mc.worst(rows, 0) == [] and mc.worst(rows, 10) == [3, 1, 2, 4, 0]   # failures are kept apart


def test_row_and_table_columns(tmp_path):
    camp = _camp(tmp_path, 3)
    rows = {0: _rec(camp, 0, 1.0), 1: _rec(camp, 1, None, "failed"), 2: _rec(camp, 2, 2.0)}
    r = rows[0]["row"]
    assert list(r)[:4] == ["run_id", "seed", "status", "error"] and r["plant.mass_kg"] == 3.0
    assert json.loads(r["overrides"]) == ["plant.mass_kg=3.0"]
    for left_out in ("realtime_factor", "metrics_definition.converged_h", "host.cpus", "overrides.0"):
        assert left_out not in r
    t = mc.build_table(camp, rows, partial=False)
    assert t.column_names[:6] == ["run_id", "seed", "status", "error", "plant.mass_kg", "overrides"]
    assert t.column_names[-1] == "wall_s"
    types = {f.name: str(f.type) for f in t.schema}
    assert types["run_id"] == "int64" and types["seed"] == "int64" and types["frames.tx"] == "int64"
    assert types["converged_h"] == "double" and types["status"] == "string"
    assert t.column("converged_h").to_pylist() == [1.0, None, 2.0]       # the failed run: null metrics
    assert t.column("seed").to_pylist() == [10, 11, 12]
    assert t.schema.metadata[b"partial"] == b"false"


def test_store_keeps_the_timeseries_of_the_worst_n_and_of_failures(tmp_path):
    camp = _camp(tmp_path, 6)
    out = tmp_path / "out"
    (out / mc.ROWS_DIR).mkdir(parents=True)
    (out / mc.TS_DIR).mkdir()
    rows: dict = {}
    kept: set = set()
    for i, c in enumerate([1.0, 5.0, 2.0, None, 3.0]):
        rec = _rec(camp, i, c)
        mc._store(out, C.run_spec(camp, i), {**rec, "timeseries_gz": b"ts%d" % i}, rows, kept, keep_worst=2)
    fail = _rec(camp, 5, None, "failed")
    mc._store(out, C.run_spec(camp, 5), {**fail, "timeseries_gz": b"f"}, rows, kept, keep_worst=2)
    assert sorted(p.name for p in (out / mc.TS_DIR).iterdir()) == [
        "run_000001.csv.gz", "run_000003.csv.gz", "run_000005.csv.gz"]
    assert (out / mc.TS_DIR / "run_000003.csv.gz").read_bytes() == b"ts3"
    assert sorted(rows) == list(range(6)) and len(list((out / mc.ROWS_DIR).glob("run_*.json"))) == 6
