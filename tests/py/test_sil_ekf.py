"""The paper scenario end to end with the magnetometer-only EKF in the loop (issue 6): detumble from
the Table 1 rate (1, 1, 1) deg/s, filter convergence, formation, C1 converged in 12 h. One 12 h run
of sil/scenarios/paper.toml on the real flight code (inproc, ~10 s), plus the same run without the
roll about the long axis, which shows what the roll is for.

Bounds: Abdelrahman & Park (2011), the issue's reference, report better than 5 deg for
magnetometer-only attitude; the run measures p50 1.3/1.5 deg and p95 4.5/5.5 deg (docs/fsw-ekf.md),
so p50 < 5 deg is the published figure and p95 < 10 deg leaves a factor ~2 for code changes that do
not break the filter. A consistent filter has about 0.3 % of its errors beyond 3 sigma."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sil import results as R
from sil import runner
from sil import scenario as S
from sil.transport import INPROC_LIB

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "sil" / "scenarios" / "paper.toml"
pytestmark = pytest.mark.skipif(not INPROC_LIB.exists(), reason=f"{INPROC_LIB} not built (make can)")
DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("ekf_loop")
    scn = S.load(PAPER)
    out = {"ekf": runner.run(scn, base / "ekf", "inproc", progress=False, figures=True).out_dir}
    no_roll = S.load(PAPER, sets=["fsw.ekf_roll_rate_rad_s=0.0"])
    out["no_roll"] = runner.run(no_roll, base / "no_roll", "inproc", progress=False, figures=False).out_dir
    return out


def _load(d: Path):
    return json.loads((d / "summary.json").read_text()), R.read_csv(d / "timeseries.csv")


def test_paper_scenario_is_the_ekf_from_the_table1_rate():
    scn = S.load(PAPER)
    assert scn.attitude_source == "ekf"
    assert np.allclose(scn.plant["initial_rate_rad_s"], [DEG, DEG, DEG])


def test_detumble_to_formation_with_the_ekf_converges_c1(runs):
    s, ts = _load(runs["ekf"])
    assert s["status"] == "ok" and s["attitude_source"] == "ekf" and s["frames"]["missed_ticks"] == 0
    assert s["converged_h"] is not None and s["converged_h"] < 12.0, s["converged_h"]
    assert abs(s["C1_m"]["final"]) < 1.0
    for sat in (1, 2):
        modes = ts[f"mode{sat}"][np.isfinite(ts[f"mode{sat}"])]
        assert modes[1] == runner.FSW_MODE_DETUMBLE                # starts tumbling, B-dot first
        assert np.any(modes == runner.FSW_MODE_FORMATION)          # and gets to formation on the EKF
    assert (runs["ekf"] / "fig_att_est_error.png").stat().st_size > 1000


def test_estimation_error_after_convergence(runs):
    s, _ = _load(runs["ekf"])
    for sat in ("sat1", "sat2"):
        e = s["attitude_est_error_deg"][sat]
        assert e["converged_h_flag"] is not None and e["converged_h_flag"] < 2.0, e   # within ~1.3 orbits
        assert e["p50"] < 5.0 and e["p95"] < 10.0, e
        assert e["frac_beyond_3sigma"] < 0.02, e     # the reported sigma is honest


def test_the_roll_is_held_in_formation(runs):
    s, ts = _load(runs["ekf"])
    scn = S.load(PAPER)
    roll = scn.fsw_common["ekf_roll_rate_rad_s"]
    for sat in (1, 2):
        form = ts[f"mode{sat}"] == runner.FSW_MODE_FORMATION
        # body z lies in the orbit plane (x_t = orbit normal), so the orbital rate adds nothing about z
        wz = np.median(ts[f"w{sat}_z_rad_s"][form])
        assert abs(wz - roll) < 0.2 * DEG, (sat, wz / DEG)


def test_without_the_roll_the_rotation_about_b_is_lost(runs):
    s, _ = _load(runs["no_roll"])
    e = s["attitude_est_error_deg"]
    worst = max((e[k]["p95"] if e[k]["p95"] is not None else math.inf) for k in ("sat1", "sat2"))
    s_roll, _ = _load(runs["ekf"])
    best = max(s_roll["attitude_est_error_deg"][k]["p95"] for k in ("sat1", "sat2"))
    assert worst > 2.0 * best, (worst, best)
