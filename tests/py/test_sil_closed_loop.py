"""Closed loop on the real flight code (inproc transport): control drives C1 down, no control
does not, and the free motion drifts as HCW says. Uses sil/scenarios/short.toml (the paper's
Table 1 with a 10x denser atmosphere, so 1.5 simulated hours show the effect)."""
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
SHORT = ROOT / "sil" / "scenarios" / "short.toml"
pytestmark = pytest.mark.skipif(not INPROC_LIB.exists(), reason=f"{INPROC_LIB} not built (make can)")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("closed_loop")
    scn = S.load(SHORT)
    out = {}
    for name, s in (("ctrl", scn), ("free", scn.with_overrides(control=False))):
        out[name] = runner.run(s, base / name, "inproc", progress=False, figures=(name == "ctrl")).out_dir
    return out


def _load(d: Path):
    return json.loads((d / "summary.json").read_text()), R.read_csv(d / "timeseries.csv")


def test_control_drives_c1_down(runs):
    s, ts = _load(runs["ctrl"])
    assert s["status"] == "ok" and s["transport"] == "inproc" and s["frames"]["missed_ticks"] == 0
    c0, c1 = s["C1_m"]["initial"], s["C1_m"]["final"]
    assert abs(c0) > 10.0                              # the seed gives a real launch drift
    assert abs(c1) < 0.5 * abs(c0), (c0, c1)           # control removes most of it in 1.5 h
    # guidance saw the same drift and asked for the right sign: sat 2 (behind, C1 > 0) drags more
    form = ts["mode1"] == runner.FSW_MODE_FORMATION
    assert np.any(form)
    assert np.all(ts["u_req1_m_s2"][form][:5] < 0) and np.allclose(ts["alpha2_req_deg"][form][:5], 90.0)
    assert np.all(np.abs(ts["C1_fsw1_m"][1:-1] - ts["C1_m"][1:-1]) < 0.05 + 0.01 * np.abs(ts["C1_m"][1:-1]))
    for f in ("fig5_controlled_xz.png", "fig6_c1.png", "fig7_alpha.png", "fig8_dipole_sat2.png",
              "fig4_free_motion.png"):
        assert (runs["ctrl"] / f).stat().st_size > 1000
    # the whole CAN log is kept (gzip), every frame the harness sent and received
    log = runs["ctrl"] / s["can_log"]["file"]
    assert log.name == "can.log.gz" and not (runs["ctrl"] / "can.log").exists()
    import can
    n_tx = n_rx = 0
    for m in can.LogReader(str(log)):
        n_rx += m.is_rx
        n_tx += not m.is_rx
    assert (n_tx, n_rx) == (s["frames"]["tx"], s["frames"]["rx"]) and s["can_log"]["frames"] == n_tx + n_rx


def test_no_control_leaves_the_drift(runs):
    sc, _ = _load(runs["ctrl"])
    s, ts = _load(runs["free"])
    assert s["control"] is False
    for c in ("m1x_Am2", "m1y_Am2", "m1z_Am2", "m2x_Am2", "m2y_Am2", "m2z_Am2"):
        assert not np.any(ts[c][:-1])                  # zero dipole applied (the final row has none)
    c0, c1 = s["C1_m"]["initial"], s["C1_m"]["final"]
    assert c0 == sc["C1_m"]["initial"]                 # same launch
    assert abs(c1) > abs(c0)                           # tumbling: drift not removed (grew for this seed)
    assert abs(c1) > 3.0 * abs(sc["C1_m"]["final"])


def test_free_motion_drifts_as_hcw(runs):
    """Fig. 4 data: no differential drag, so C1 stays and x drifts by -3 C1 omega t."""
    fr = R.read_csv(runs["ctrl"] / "free_motion.csv")
    s, _ = _load(runs["ctrl"])
    c1 = fr["C1_m"]
    assert np.allclose(c1, c1[0], atol=0.02 * abs(c1[0]))
    assert c1[0] == pytest.approx(s["C1_m"]["initial"], rel=0.02)
    omega = math.sqrt(3.986004418e14 / (6378137.0 + 340e3) ** 3)
    t = fr["t_s"]
    orbit = t >= t[-1] - 2 * math.pi / omega            # compare orbit averages: the HCW ellipse averages out
    first = t <= 2 * math.pi / omega
    drift = np.mean(fr["x_m"][orbit]) - np.mean(fr["x_m"][first])
    expect = -3.0 * c1[0] * omega * (np.mean(t[orbit]) - np.mean(t[first]))
    assert drift == pytest.approx(expect, rel=0.1)
