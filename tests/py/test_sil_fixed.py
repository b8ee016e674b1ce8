"""The fixed-point build of the flight code (-DFSW_FIXED, build/can/libfsw_inproc_fixed.so;
docs/fixed-point.md) in the closed loop: paper.toml from the (1, 1, 1) deg/s tumble with the true
attitude and the flight defaults' mode rates, both satellites detumbled by B-dot (first ACQUIRE)
within 10 % of the float build's time; and paper.toml as `make sil` flies it (EKF, 12 h) on seeds
1-5: the formation built with converged_h within 10 % of the float build's (ten 12 h runs: the two
builds, five seeds)."""
from __future__ import annotations

import functools
import json
from pathlib import Path

import pytest

from sil import results as R
from sil import runner
from sil import scenario as S
from sil.transport import INPROC_LIB, INPROC_LIB_FIXED

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "sil" / "scenarios" / "paper.toml"
pytestmark = pytest.mark.skipif(not (INPROC_LIB.exists() and INPROC_LIB_FIXED.exists()),
                                reason="build/can/libfsw_inproc{,_fixed}.so not built (make can)")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("fixed")
    # the flight defaults' ACQUIRE entry (0.5 deg/s), so that B-dot does the detumble: paper.toml
    # acquires from 3 deg/s, which the Table 1 tumble (1.7 deg/s) is below from the start
    scn = S.load(PAPER, sets=["fsw.mode_rate_acq_enter_rad_s=0.008727", "fsw.mode_rate_detumble_enter_rad_s=0.02618"]
                 ).with_overrides(hours=1.5, attitude_source="truth")
    out = {}
    for build in ("float", "fixed"):
        factory = functools.partial(runner.default_transport_factory, precision=build)
        out[build] = runner.run(scn, base / build, "inproc", progress=False, figures=False,
                                transport_factory=factory).out_dir
    return out


def _first_acquire_s(d: Path) -> dict[str, float]:
    ts = R.read_csv(d / "timeseries.csv")
    out = {}
    for sat in ("1", "2"):
        mode = ts[f"mode{sat}"]
        k = next(i for i, m in enumerate(mode) if m >= 2)
        out[sat] = float(ts["t_s"][k])
    return out


def test_fixed_build_runs_the_loop(runs):
    s = json.loads((runs["fixed"] / "summary.json").read_text())
    assert s["status"] == "ok" and s["transport"] == "inproc (fixed)" and s["frames"]["missed_ticks"] == 0
    f = json.loads((runs["float"] / "summary.json").read_text())
    assert f["transport"] == "inproc"


def test_detumble_time_within_10_percent(runs):
    t_float, t_fixed = _first_acquire_s(runs["float"]), _first_acquire_s(runs["fixed"])
    for sat in ("1", "2"):
        assert abs(t_fixed[sat] - t_float[sat]) <= 0.1 * t_float[sat], (sat, t_float, t_fixed)


@pytest.fixture(scope="module")
def formation_runs(tmp_path_factory):
    """paper.toml as `make sil` flies it (EKF, 12 h) on seeds 1-5, float and fixed builds on both nodes."""
    base = tmp_path_factory.mktemp("fixed-formation")
    out: dict[tuple[str, int], dict] = {}
    for seed in range(1, 6):
        scn = S.load(PAPER, sets=[f"run.seed={seed}"])
        for build in ("float", "fixed"):
            factory = functools.partial(runner.default_transport_factory, precision=build)
            d = runner.run(scn, base / f"{build}-{seed}", "inproc", progress=False, figures=False,
                           transport_factory=factory).out_dir
            out[(build, seed)] = json.loads((d / "summary.json").read_text())
    return out


def test_formation_built_within_10_percent_of_the_float_build(formation_runs):
    """Issue 17's proof: with the fixed-point high-rate path the formation is built on seeds 1-5 and
    converged_h is within 10 % of the float build's (docs/fixed-point.md, "SIL")."""
    for seed in range(1, 6):
        f, x = formation_runs[("float", seed)], formation_runs[("fixed", seed)]
        assert x["transport"] == "inproc (fixed)" and f["transport"] == "inproc"
        assert f["converged_h"] is not None and x["converged_h"] is not None, seed
        assert abs(x["converged_h"] - f["converged_h"]) <= 0.1 * f["converged_h"], (seed, f["converged_h"],
                                                                                   x["converged_h"])
