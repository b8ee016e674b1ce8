"""Lockstep scheduler and CLI on fakes: ordering, missed ticks, failures always close the transport."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from sil import results as R
from sil import runner
from sil import scenario as S
from sil.transport import NodeOutputs


@dataclass
class FakeInputs:
    mag_body_T: Any
    mag_new: bool
    r_eci_m: Any
    v_eci_m_s: Any
    gnss_new: bool
    rel_pos_m: Any
    rel_vel_m_s: Any
    rel_new: bool
    q_body_orb: Any
    rate_body_orb_rad_s: Any


class FakePlant:
    """Records the call sequence; state = a counter that step() advances."""

    def __init__(self, log: list) -> None:
        self.log = log
        self.t_s = 0.0
        self.steps: list[np.ndarray] = []

    def _s(self):
        k = len(self.steps)
        return SimpleNamespace(
            mag_body_T=np.full((2, 3), 1e-5 * k), mag_valid=np.array([True, k % 2 == 0]),
            r_eci_m=np.array([[6.7e6, 0, 0], [6.7e6, 1, 0]]), v_eci_m_s=np.array([[0, 7.7e3, 0], [0, 7.7e3, 0]]),
            rel_pos_m=np.array([k, 0.0, 0.0]), rel_vel_m_s=np.zeros(3),
            q_body_orb=np.tile([0, 0, 0, 1.0], (2, 1)), rate_body_orb_rad_s=np.full((2, 3), 0.01))

    def sensors(self):
        self.log.append(("sensors", len(self.steps)))
        return self._s()

    def truth(self):
        k = len(self.steps)
        return SimpleNamespace(t_s=self.t_s, q_body_orb=np.tile([0, 0, 0, 1.0], (2, 1)),
                               rate_body_orb_rad_s=np.zeros((2, 3)), alpha_rad=np.array([0.1, 0.2]),
                               rel_pos_m=np.array([k, 0.0, 0.0]), rel_vel_m_s=np.zeros(3),
                               c1_m=10.0 - k, dipole_applied_Am2=np.zeros((2, 3)))

    def step(self, dip, dt):
        self.log.append(("step", len(self.steps), dip.copy()))
        self.steps.append(dip.copy())
        self.t_s += dt


class FakeTransport:
    def __init__(self, log, miss=(), fail_at=None, exc=RuntimeError("node 2 (pid 123) died: exit code -11")):
        self.log, self.miss, self.fail_at, self.exc = log, set(miss), fail_at, exc
        self.closed = 0
        self.name = "fake"
        self.inputs: list = []

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.close()

    def close(self):
        self.closed += 1

    def exchange(self, counter, t_s, inputs):
        self.log.append(("exchange", counter, t_s))
        self.inputs.append([(i.q_body_orb, i.mag_new, float(i.rel_pos_m[0])) for i in inputs])
        if counter == self.fail_at:
            raise self.exc
        outs = []
        for n in (1, 2):
            if (counter, n) in self.miss:
                outs.append(None)
                continue
            outs.append(NodeOutputs(counter=counter, dipole_Am2=np.array([counter, n, -counter], float) * 1e-3,
                                    mode=3, faults=0, q_target_orb=np.array([0, 0, 0, 1.0]),
                                    q_est_orb=np.array([0, 0, 0, 1.0]), rate_est_rad_s=np.zeros(3),
                                    alpha_req_rad=0.15, alpha_est_rad=0.1, c1_m=1.0, u_req_m_s2=0.0,
                                    ekf_status=0, ekf_sigma_att_rad=0.0))
        return outs

    def stats(self):
        return {"tx": 7, "rx": 5, "bad": 0, "missed_ticks": len(self.miss)}


def _scn(**run):
    d = {"run": {"name": "fake", "seed": 1, "duration_h": 100 / 3600, "control_period_s": 1.0,
                 "attitude_source": "truth", "record_interval_s": 10.0, **run},
         "metrics": {"alpha_settle_h": 0.0}}
    return S.from_dict(d, "fake.toml", plant_fields=False)


def _run(tmp_path, scn, **tkw):
    log: list = []
    plant = FakePlant(log)
    tr = FakeTransport(log, **tkw)
    out = tmp_path / "out"
    res = None
    err = None
    try:
        res = runner.run(scn, out, "inproc", progress=False, figures=False,
                         plant_factory=lambda s: (SimpleNamespace(), plant),
                         transport_factory=lambda k, c, p: tr, node_inputs_cls=FakeInputs,
                         free_motion=None, ekf_converged_status=2)
    except runner.RunFailed as e:
        err = e
    return res, err, plant, tr, log, out


def test_lockstep_order_and_same_cycle_dipole(tmp_path):
    res, err, plant, tr, log, out = _run(tmp_path, _scn())
    assert err is None
    assert tr.closed == 1
    seq = [e[0] for e in log]
    assert seq == ["sensors"] + ["exchange", "step", "sensors"] * 99 + ["exchange", "step"]
    for k, d in enumerate(plant.steps):            # dipole applied over cycle k = node answer to tick k
        assert np.allclose(d, np.array([[k, 1, -k], [k, 2, -k]]) * 1e-3)
    assert [e[2] for e in log if e[0] == "exchange"] == [float(k) for k in range(100)]
    assert all(inp[0][0] is not None for inp in tr.inputs)              # truth: attitude frames sent
    assert [inp[1][1] for inp in tr.inputs[:4]] == [True, False, True, False]   # mag_valid -> mag_new
    assert [inp[0][2] for inp in tr.inputs[:3]] == [0.0, 1.0, 2.0]      # fresh sensors each cycle
    ts = R.read_csv(out / "timeseries.csv")
    assert list(ts["t_s"]) == [0.0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100]   # + final state
    assert np.isnan(ts["mode1"][-1]) and ts["mode1"][0] == 3
    assert ts["m2y_Am2"][1] == pytest.approx(2e-3) and ts["m2x_Am2"][1] == pytest.approx(10e-3)
    s = json.loads((out / "summary.json").read_text())
    for key in ("scenario", "seed", "transport", "attitude_source", "sim_hours", "wall_s", "realtime_factor",
                "C1_m", "C1_tol_m", "converged_h", "alpha_error_deg", "frames"):
        assert key in s, key
    assert s["transport"] == "fake" and s["status"] == "ok" and s["sim_hours"] == pytest.approx(100 / 3600)
    assert s["C1_m"] == {"initial": 10.0, "final": -90.0, "max_abs": 90.0}
    assert s["frames"] == {"tx": 7, "rx": 5, "bad": 0, "missed_ticks": 0}
    assert s["alpha_error_deg"]["sat1"]["p50"] == pytest.approx(np.degrees(0.05))
    assert "attitude_est_error_deg" not in s


def test_ekf_source_sends_no_attitude_frames(tmp_path):
    res, err, plant, tr, log, out = _run(tmp_path, _scn(attitude_source="ekf"))
    assert err is None
    assert all(inp[0][0] is None and inp[1][0] is None for inp in tr.inputs)
    s = res.summary
    assert s["attitude_est_error_deg"]["sat1"]["p50"] == 0.0


def test_missed_tick_gives_zero_dipole_and_is_counted(tmp_path):
    res, err, plant, tr, log, out = _run(tmp_path, _scn(), miss={(5, 2), (6, 2), (7, 1)})
    assert err is None
    assert np.array_equal(plant.steps[5][1], np.zeros(3)) and np.array_equal(plant.steps[6][1], np.zeros(3))
    assert np.allclose(plant.steps[5][0], [5e-3, 1e-3, -5e-3])
    assert np.array_equal(plant.steps[7][0], np.zeros(3))
    assert res.summary["missed_ticks_per_node"] == {"sat1": 1, "sat2": 2}
    assert res.summary["frames"]["missed_ticks"] == 3


def test_silent_node_fails_the_run_and_closes(tmp_path):
    res, err, plant, tr, log, out = _run(tmp_path, _scn(max_consecutive_misses=3), miss={(k, 2) for k in range(10, 20)})
    assert err is not None and "node 2 silent" in str(err) and "3 consecutive" in str(err)
    assert tr.closed == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "node 2 silent" in s["error"]
    assert R.read_csv(out / "timeseries.csv")["t_s"][-1] == 10.0      # partial record kept


@pytest.mark.parametrize("exc,needle", [(RuntimeError("node 2 (pid 123) died: exit code -11"), "died"),
                                        (KeyboardInterrupt(), "interrupted")])
def test_crash_or_ctrl_c_closes_transport(tmp_path, exc, needle):
    res, err, plant, tr, log, out = _run(tmp_path, _scn(), fail_at=42, exc=exc)
    assert err is not None and needle in str(err) and "cycle 42" in str(err)
    assert tr.closed == 1
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"


def test_no_control_applies_zero_dipole(tmp_path):
    res, err, plant, tr, log, out = _run(tmp_path, _scn(control=False))
    assert err is None and all(not d.any() for d in plant.steps)
    assert res.summary["control"] is False


def test_wall_timeout(tmp_path, monkeypatch):
    scn = S.from_dict({"run": {"name": "fake", "seed": 1, "duration_h": 1.0, "control_period_s": 1.0,
                               "attitude_source": "truth"}}, "fake.toml", plant_fields=False)
    res, err, *_ , out = _run_timeout(tmp_path, scn)
    assert err is not None and "wall-clock timeout" in str(err)


def _run_timeout(tmp_path, scn):
    log: list = []
    plant = FakePlant(log)
    tr = FakeTransport(log)
    try:
        runner.run(scn, tmp_path / "o", "inproc", progress=False, figures=False, wall_timeout_s=1e-9,
                   plant_factory=lambda s: (SimpleNamespace(), plant), transport_factory=lambda k, c, p: tr,
                   node_inputs_cls=FakeInputs, free_motion=None)
    except runner.RunFailed as e:
        assert tr.closed == 1
        return None, e, tmp_path / "o"
    return None, None, tmp_path / "o"


def test_figures_drawn_from_files(tmp_path):
    res, err, plant, tr, log, out = _run(tmp_path, _scn(attitude_source="ekf"))
    from sil import plots
    R.write_csv(out / "free_motion.csv", np.column_stack([np.arange(5.0)] * 8), R.FREE_COLUMNS)
    written = plots.draw_all(out)
    names = sorted(p.name for p in written)
    assert names == sorted(plots.FIGURES + (plots.EKF_FIGURE,))
    assert all(p.stat().st_size > 1000 for p in written)


def test_transport_choice():
    assert runner.resolve_transport("inproc") == "inproc"
    assert runner.resolve_transport("auto") in ("vcan", "inproc")
    assert runner.resolve_transport("auto") == ("vcan" if Path("/sys/class/net/vcan0").exists() else "inproc")
    with pytest.raises(ValueError, match="--transport"):
        runner.resolve_transport("tcp")


def test_cli_usage_errors(tmp_path, capsys):
    from sil import cli
    assert cli.main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read scenario file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["run", "x.toml", "--out", "o", "--hours", "-2"])
    assert "--hours" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["run", "x.toml", "--out", "o", "--transport", "tcp"])
    assert cli.main(["plot", str(tmp_path)]) == 2
    assert "no timeseries.csv" in capsys.readouterr().err


def test_flight_enum_values_match_headers():
    import re
    root = Path(__file__).resolve().parents[2]
    cyc = (root / "fsw/include/fsw_modes.h").read_text()
    assert int(re.search(r"FSW_MODE_DETUMBLE\s*=\s*(\d+)", cyc).group(1)) == runner.FSW_MODE_DETUMBLE
    assert int(re.search(r"FSW_MODE_FORMATION\s*=\s*(\d+)", cyc).group(1)) == runner.FSW_MODE_FORMATION
    ekf = root / "fsw/include/fsw_ekf.h"
    if ekf.exists():
        assert int(re.search(r"FSW_EKF_CONVERGED\s*=\s*(\d+)", ekf.read_text()).group(1)) == runner.FSW_EKF_CONVERGED


def test_transport_that_cannot_start_fails_clearly(tmp_path):
    def factory(kind, cfgs, path):
        raise RuntimeError("node 1: config key 'pd_lawx' = 1 rejected")
    with pytest.raises(runner.RunFailed, match=r"could not start the inproc transport: .*pd_lawx"):
        runner.run(_scn(), tmp_path / "o", "inproc", progress=False, figures=False,
                   plant_factory=lambda s: (SimpleNamespace(), FakePlant([])), transport_factory=factory,
                   node_inputs_cls=FakeInputs, free_motion=None)
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"] == "failed"


def test_gnss_outage_and_noise_reach_the_nodes_as_a_real_receiver_would(tmp_path):
    """With the real plant: during a GNSS outage of satellite 2 its node gets no GNSS frames and
    neither node gets the relative state (it needs both receivers); GNSS errors reach the frames."""
    from sim.plant import FormationPlant, PlantConfig
    cfg = PlantConfig(gnss_outages_s=((2, 30.0, 50.0),), gnss_sigma_m=5.0, gnss_corr_s=60.0)
    plant = FormationPlant(cfg, np.random.default_rng(1))
    seen: list = []

    class Recorder(FakeTransport):
        def exchange(self, counter, t_s, inputs):
            seen.append([(i.gnss_new, i.rel_new, np.array(i.r_eci_m)) for i in inputs])
            return super().exchange(counter, t_s, inputs)

    tr = Recorder([])
    runner.run(_scn(), tmp_path / "o", "inproc", progress=False, figures=False,
               plant_factory=lambda s: (cfg, plant), transport_factory=lambda k, c, p: tr,
               node_inputs_cls=FakeInputs, free_motion=None)
    for k, ((g1, r1, _), (g2, r2, _)) in enumerate(seen):
        out = 30 <= k < 50
        assert g1 and g2 == (not out) and r1 == r2 == (not out), k
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["environment"]["drag_model"].startswith("paper")
    assert "GNSS errors and outages" in s["model_error"]["not_modelled_on_board"]
    # the frames carry the receiver's error, not the truth (5 m sigma, correlated over a minute)
    ts = R.read_csv(tmp_path / "o" / "timeseries.csv")
    err = [np.linalg.norm(seen[k][0][2] - np.array([ts[f"r1_eci_{c}_m"][k // 10] for c in "xyz"]))
           for k in range(0, 100, 10)]
    assert 0.5 < np.median(err) < 30.0


# ------------------------------------------------------------------ result integrity
def _fake_run(scn, out, tr=None, **kw):
    plant = FakePlant([])
    tr = tr or FakeTransport([])
    return runner.run(scn, out, "inproc", progress=False, figures=False,
                      plant_factory=lambda s: (SimpleNamespace(), plant), transport_factory=lambda k, c, p: tr,
                      node_inputs_cls=FakeInputs, free_motion=None, **kw)


def test_output_folder_refused_unless_empty_or_forced(tmp_path):
    from sil.outdir import OutDirError
    out = tmp_path / "o"
    _fake_run(_scn(), out)
    (out / "stale.txt").write_text("from an older run")
    with pytest.raises(OutDirError, match=r"o: folder is not empty.*--force"):
        _fake_run(_scn(), out)
    assert (out / "stale.txt").exists()                          # refused: nothing touched
    _fake_run(_scn(), out, force=True)
    assert not (out / "stale.txt").exists() and (out / "summary.json").exists()
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(OutDirError, match="exists and is not a folder"):
        _fake_run(_scn(), f)
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())    # no work folder left behind


def test_interrupted_run_is_complete_and_marked_partial(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(runner.RunFailed, match="interrupted"):
        _fake_run(_scn(), out, tr=FakeTransport([], fail_at=42, exc=KeyboardInterrupt()))
    s = json.loads((out / "summary.json").read_text())
    assert s["partial"] is True and s["status"] == "failed" and "converged_h" in s["incomplete_metrics"]
    assert (out / "timeseries.csv").exists() and (out / "config.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
    ok = _fake_run(_scn(), tmp_path / "p").summary
    assert ok["partial"] is False and ok["incomplete_metrics"] == []


def test_second_interrupt_while_writing_lets_the_results_finish(tmp_path, monkeypatch):
    """A Ctrl-C (SIGINT) arriving while the results are written is held until they are complete and in
    place, then raised: the folder has every file and its summary, nothing half-written beside it."""
    import os
    import signal as sig
    real = R.write_json
    sent = []

    def write_json_and_interrupt(path, obj):
        if not sent:
            sent.append(1)
            os.kill(os.getpid(), sig.SIGINT)        # delivered now; the harness must not stop here
        real(path, obj)
    monkeypatch.setattr(R, "write_json", write_json_and_interrupt)
    out = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt, match="completed first"):
        _fake_run(_scn(), out)
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    assert (out / "config.json").exists() and (out / "timeseries.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_timeout_is_checked_at_every_exchange(tmp_path):
    import time as _t

    class Slow(FakeTransport):
        def exchange(self, counter, t_s, inputs):
            _t.sleep(0.02)
            return super().exchange(counter, t_s, inputs)
    scn = S.from_dict({"run": {"name": "fake", "seed": 1, "duration_h": 1.0, "control_period_s": 1.0,
                               "attitude_source": "truth"}}, "fake.toml", plant_fields=False)
    t0 = _t.monotonic()
    with pytest.raises(runner.RunFailed, match="wall-clock timeout: 0.1 s"):
        _fake_run(scn, tmp_path / "o", tr=Slow([]), wall_timeout_s=0.1)
    assert _t.monotonic() - t0 < 3.0                 # a few cycles, not the 600 of the progress bar
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["partial"] is True


@pytest.mark.parametrize("signals", [("SIGINT", "SIGINT"), ("SIGTERM",)])
def test_cli_run_interrupted_by_signals_leaves_a_partial_folder(tmp_path, signals):
    """A real `python -m sil run` (short.toml, inproc) sent SIGINT twice or SIGTERM once mid-run: exit 130,
    a complete folder marked partial, no work folder beside it. 24 simulated hours, so that the run
    cannot end before the signals arrive (1.5 h ran to completion in 1.5 s once the loop got faster)."""
    import os
    import signal as sig
    import subprocess
    import sys
    import time as _t
    root = Path(__file__).resolve().parents[2]
    out = tmp_path / "o"
    p = subprocess.Popen([sys.executable, "-m", "sil", "run", "sil/scenarios/short.toml", "--out", str(out),
                          "--transport", "inproc", "--no-figures", "--hours", "24"], cwd=root,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         # a test suite started in the background inherits SIGINT ignored, and Python then
                         # installs no Ctrl-C handler: give the run the default disposition a terminal gives
                         preexec_fn=lambda: sig.signal(sig.SIGINT, sig.SIG_DFL))
    log = tmp_path / f".o.partial-{p.pid}" / "can.log"
    t0 = _t.monotonic()
    while not (log.exists() and log.stat().st_size > 100_000):    # the loop is running (frames logged)
        assert p.poll() is None and _t.monotonic() - t0 < 60.0, p.communicate()
        _t.sleep(0.05)
    for name in signals:
        p.send_signal(getattr(sig, name))
        _t.sleep(0.05)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    s = json.loads((out / "summary.json").read_text())
    assert s["partial"] is True and "interrupted" in s["error"]
    assert (out / "can.log.gz").exists() and not (out / "can.log").exists()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["o"], os.listdir(tmp_path)


def test_interrupt_while_a_row_is_recorded_leaves_no_half_row(tmp_path, monkeypatch):
    """SIGINT/SIGTERM can land between handing out a record row and filling it (inside plant.truth(),
    say): the record holds complete rows only, so the partial summary is still computed (a half row,
    t_s NaN, once made the metrics fail with 'zero-size array to reduction operation')."""
    real = runner._record_row
    calls = []

    def record_then_interrupt(row, C, t, *a):
        calls.append(t)
        if len(calls) == 5:
            row[C["x_m"]] = 1.0                         # part of the row written, t_s not yet
            raise KeyboardInterrupt()
        real(row, C, t, *a)
    monkeypatch.setattr(runner, "_record_row", record_then_interrupt)
    out = tmp_path / "o"
    with pytest.raises(runner.RunFailed, match="interrupted"):
        _fake_run(_scn(), out)
    ts = R.read_csv(out / "timeseries.csv")
    assert ts["t_s"].size == 4 and np.isfinite(ts["t_s"]).all() and np.array_equal(ts["t_s"], [0, 10, 20, 30])
    s = json.loads((out / "summary.json").read_text())
    assert s["partial"] is True and s["status"] == "failed"
