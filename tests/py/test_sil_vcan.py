"""Closed loop over real SocketCAN (vcan0, one fsw_node process per satellite) against the
in-process transport: the same seed gives the same record bit for bit, and the physics
assertions of test_sil_closed_loop.py hold on vcan too.

Needs vcan0: `make test-sil` runs this file inside the qemu VM of scripts/vm (this machine's
kernel has no SocketCAN); elsewhere it is skipped with the reason. Under emulation a vcan
cycle takes ~20 ms: the four 1.5 h runs take a few minutes.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sil import runner
from sil import scenario as S
from sil.transport import INPROC_LIB, NODE_EXE

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "sil" / "scenarios" / "short.toml"
pytestmark = [
    pytest.mark.skipif(not Path("/sys/class/net/vcan0").exists(),
                       reason="no vcan0 on this kernel: `make test-sil` runs these tests in the qemu VM"),
    pytest.mark.skipif(not (INPROC_LIB.exists() and NODE_EXE.exists()), reason="make can first"),
]
# Fields of summary.json that describe how a run was executed, not what it computed.
EXEC_KEYS = {"transport", "wall_s", "realtime_factor", "host", "frames", "can_log"}


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    base = tmp_path_factory.mktemp("parity")
    scn = S.load(SHORT)
    out = {}
    for name, s in (("ctrl", scn), ("free", scn.with_overrides(control=False))):
        for kind in ("inproc", "vcan"):
            out[name, kind] = runner.run(s, base / f"{name}-{kind}", kind, progress=False, figures=False).out_dir
    return out


@pytest.mark.parametrize("name", ["ctrl", "free"])
def test_same_seed_same_results_on_both_transports(pairs, name):
    a, b = pairs[name, "inproc"], pairs[name, "vcan"]
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert sa["transport"] == "inproc" and sb["transport"] == "vcan"
    assert sb["frames"]["missed_ticks"] == 0 and sb["frames"]["bad"] == 0
    assert sa["frames"]["tx"] == sb["frames"]["tx"] and sa["frames"]["rx"] == sb["frames"]["rx"]
    assert {k: v for k, v in sa.items() if k not in EXEC_KEYS} == {k: v for k, v in sb.items() if k not in EXEC_KEYS}
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()


def test_c1_down_with_control_and_not_without_on_vcan(pairs):
    c = json.loads((pairs["ctrl", "vcan"] / "summary.json").read_text())["C1_m"]
    f = json.loads((pairs["free", "vcan"] / "summary.json").read_text())["C1_m"]
    assert c["initial"] == f["initial"] and abs(c["initial"]) > 10.0
    assert abs(c["final"]) < 0.5 * abs(c["initial"])
    assert abs(f["final"]) > abs(c["initial"])
    assert np.isfinite(c["final"])


def test_node_killed_9_mid_run_leaves_a_partial_folder(tmp_path):
    """kill -9 of node 2's process on vcan: the run fails naming the node, and its folder is complete and
    marked partial (the record up to the death, the CAN log, the summary), with no work folder beside it."""
    import os
    import signal

    from sil.transport import open_transport
    scn = S.load(SHORT).with_overrides(hours=0.1)
    box = {}

    def factory(kind, cfgs, log_path):
        box["tr"] = tr = open_transport(kind, cfgs, log_path)
        real = tr.exchange

        def exchange(counter, t_s, inputs):
            if counter == 60:
                os.kill(tr.procs[1].pid, signal.SIGKILL)
            return real(counter, t_s, inputs)
        tr.exchange = exchange
        return tr
    out = tmp_path / "o"
    with pytest.raises(runner.RunFailed, match="node 2"):
        runner.run(scn, out, "vcan", progress=False, figures=False, transport_factory=factory)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["partial"] is True and "node 2" in s["error"]
    assert (out / "timeseries.csv").exists() and (out / "can.log.gz").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_swarm_of_four_nodes_on_vcan_equals_inproc(tmp_path):
    """Issue 16: N = 4 fsw_node processes on vcan0 (node ids 1..4, ISL_SLOT frames) give the record of
    the in-process transport bit for bit (~3 min under emulation for 0.05 h)."""
    scn = S.load(ROOT / "sil" / "scenarios" / "swarm12.toml",
                 sets=["plant.n_sats=4", 'run.attitude_source="truth"', "run.can_log=true"]).with_overrides(hours=0.05)
    out = {kind: runner.run(scn, tmp_path / kind, kind, progress=False, figures=False).out_dir
           for kind in ("inproc", "vcan")}
    assert (out["inproc"] / "timeseries.csv").read_bytes() == (out["vcan"] / "timeseries.csv").read_bytes()
    sa, sb = (json.loads((out[k] / "summary.json").read_text()) for k in ("inproc", "vcan"))
    assert sb["transport"] == "vcan" and sb["frames"]["missed_ticks"] == 0 and sb["frames"]["bad"] == 0
    assert sa["swarm"]["isl"] == sb["swarm"]["isl"] and sb["swarm"]["isl"]["frames_sent"] == 4 * 17
