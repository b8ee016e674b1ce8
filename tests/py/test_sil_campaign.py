"""Monte Carlo campaigns on dask.distributed (sil/campaign.py, sil/mc.py): real short closed-loop runs
(sil/scenarios/short.toml for 0.3 simulated hours) on LocalClusters of 1 and 2 worker processes."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sil import campaign as C
from sil import mc

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "sil/scenarios/short.toml"
HOURS = 0.3
RUNS = 6

CAMPAIGN = f"""
[campaign]
name = "t"
scenario = "{SHORT}"
runs = {RUNS}
master_seed = 11
hours = {HOURS}
set = ["metrics.alpha_settle_h=0.05"]

[axes."plant.eject_sigma_m_s"]
dist = "uniform"
low = 0.005
high = 0.03

[axes.fsw.guid_dT_s]
values = [300.0, 450.0]

[axes."plant.density_kg_m3"]
dist = "loguniform"
low = 5e-11
high = 2e-10
"""


@pytest.fixture(autouse=True)
def _restore_signal_handlers():
    """cli.main ignores SIGINT/SIGTERM once its results are written (as `sil run` does): give this pytest
    process its handlers back, so that later tests and their children see Ctrl-C as usual."""
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in old.items():
        signal.signal(s, h)


def _lib_or_skip() -> None:
    from sil.transport import INPROC_LIB
    if not INPROC_LIB.exists():
        pytest.skip(f"{INPROC_LIB} not built (make can)")


def _write(tmp: Path, text: str, name: str = "camp.toml") -> Path:
    p = tmp / name
    p.write_text(text, encoding="utf-8")
    return p


def _frame(path: Path) -> dict[str, list]:
    """The table as columns, wall_s (machine-dependent) dropped."""
    import pyarrow.parquet as pq
    t = pq.read_table(path)
    return {c: t.column(c).to_pylist() for c in t.column_names if c != "wall_s"}


def _types(path: Path) -> dict[str, str]:
    import pyarrow.parquet as pq
    return {f.name: str(f.type) for f in pq.read_schema(path)}


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The campaign run uninterrupted on 2 workers: its table, the campaign file and the folder."""
    _lib_or_skip()
    tmp = tmp_path_factory.mktemp("ref")
    camp_path = _write(tmp, CAMPAIGN)
    out = tmp / "out2"
    res = mc.run_campaign(C.load(camp_path), out, workers=2, progress=False, keep_worst=2)
    assert not res.interrupted and res.summary["finished"] == RUNS
    return {"frame": _frame(out / mc.TABLE), "types": _types(out / mc.TABLE), "camp": camp_path, "out": out,
            "summary": res.summary}


# ------------------------------------------------------------------ parameter derivation (no simulation)
def test_run_values_depend_on_master_seed_and_run_id_only(tmp_path):
    camp = C.load(_write(tmp_path, CAMPAIGN))
    forward = [C.run_spec(camp, i) for i in range(RUNS)]
    order = np.random.default_rng(3).permutation(RUNS)
    shuffled = {int(i): C.run_spec(camp, int(i)) for i in order}
    assert [shuffled[i] for i in range(RUNS)] == forward
    # more runs (a grown campaign): the first RUNS are unchanged
    big = camp.with_overrides(runs=50)
    assert [C.run_spec(big, i) for i in range(RUNS)] == forward
    # another axis added, the axes listed in another order: the existing axes keep their draws
    extra = CAMPAIGN + '\n[axes."plant.mag_sigma_T"]\ndist = "normal"\nmean = 3e-7\nsigma = 5e-8\nlow = 1e-7\n'
    reordered = C.load(_write(tmp_path, extra, "extra.toml"))
    for i in range(RUNS):
        v = C.run_spec(reordered, i).values
        assert {k: v[k] for k in forward[i].values} == forward[i].values
        assert v["plant.mag_sigma_T"] >= 1e-7
    # the sweep alternates, the draws are in bounds and differ between runs; the seeds are distinct
    assert [s.values["fsw.guid_dT_s"] for s in forward] == [300.0, 450.0] * (RUNS // 2)
    eject = [s.values["plant.eject_sigma_m_s"] for s in forward]
    assert all(0.005 <= e <= 0.03 for e in eject) and len(set(eject)) == RUNS
    assert len({s.seed for s in forward}) == RUNS
    # another master seed: other values
    other = C.load(_write(tmp_path, CAMPAIGN.replace("master_seed = 11", "master_seed = 12"), "o.toml"))
    assert C.run_spec(other, 0).values["plant.eject_sigma_m_s"] != eject[0]
    assert C.run_spec(other, 0).seed != forward[0].seed



def test_a_linked_axis_takes_the_other_axis_value(tmp_path):
    """same_as: e.g. the 81-day F10.7 average equal to the day's value, run for run; and dist = "choice"
    (which lists values without being a sweep)."""
    linked = CAMPAIGN + '\n[axes."plant.msis_f107a_sfu"]\nsame_as = "plant.density_kg_m3"\n' + \
        '\n[axes."plant.epoch_utc"]\ndist = "choice"\nvalues = ["2026-03-01T00:00:00", "2029-12-01T06:00:00"]\n'
    camp = C.load(_write(tmp_path, linked, "linked.toml"))
    plain = C.load(_write(tmp_path, CAMPAIGN))
    for i in range(RUNS):
        v = C.run_spec(camp, i).values
        assert v["plant.msis_f107a_sfu"] == v["plant.density_kg_m3"]
        assert v["plant.epoch_utc"] in ("2026-03-01T00:00:00", "2029-12-01T06:00:00")   # a choice, not a sweep
        # the link draws nothing: the other axes keep their values
        assert {k: v[k] for k in C.run_spec(plain, i).values} == C.run_spec(plain, i).values


def test_values_reach_the_scenario_exactly_and_the_rerun_command_rebuilds_it(tmp_path):
    from sil import cli
    from sil import scenario as S
    camp = C.load(_write(tmp_path, CAMPAIGN))
    spec = C.run_spec(camp, 3)
    scn = C.scenario_of(camp, spec)
    assert scn.plant["eject_sigma_m_s"] == spec.values["plant.eject_sigma_m_s"]      # bit for bit
    assert scn.plant["density_kg_m3"] == spec.values["plant.density_kg_m3"]
    assert scn.fsw_common["guid_dT_s"] == 450.0 and scn.seed == spec.seed
    assert scn.alpha_settle_s == pytest.approx(0.05 * 3600) and scn.duration_s == pytest.approx(HOURS * 3600)
    # the rerun command, parsed by the CLI, builds the same scenario as `sil run` does
    import shlex
    argv = shlex.split(spec.rerun_command(camp))[3:]
    args = cli._parser().parse_args(argv)
    again = S.load(args.scenario, sets=args.set).with_overrides(hours=args.hours, seed=args.seed,
                                                                attitude_source=args.attitude_source)
    assert again == scn.__class__(**{**scn.__dict__, "path": again.path})


def test_a_scenario_file_is_a_seed_sweep(tmp_path):
    camp = C.seed_sweep(C.load(SHORT), 3, None)
    assert [C.run_spec(camp, i).seed for i in range(3)] == [1, 2, 3]
    assert C.seed_sweep(C.load(SHORT), 2, 40).first_seed == 40


@pytest.mark.parametrize("body, needle", [
    ('[campaign]\nscenario = "S"\nruns = 2\n', "master_seed: required key missing"),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\nrunz = 3\n', "unknown key(s) runz"),
    ('[campaign]\nscenario = "S"\nruns = 0\nmaster_seed = 1\n', "[campaign] runs: must be an integer >= 1"),
    ('[campaign]\nscenario = "nope.toml"\nruns = 2\nmaster_seed = 1\n', "scenario: cannot read"),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."plnt.x"]\nvalues = [1]\n', "'plnt.x' is not a scenario key"),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."plant.mass_kg"]\ndist = "gauss"\n', "dist: must be one of"),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."plant.mass_kg"]\ndist = "uniform"\nlow = 3\nhigh = 2\n',
     'plant.mass_kg"]: low 3.0 must be < high 2.0'),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."plant.mass_kg"]\ndist = "loguniform"\nlow = 0\nhigh = 2\n',
     "loguniform needs low > 0"),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."plant.mass_kg"]\ndist = "uniform"\nlow = 1\n',
     "needs high"),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."plant.no_such_key"]\nvalues = [1.0]\n',
     "unknown key(s) no_such_key"),                                 # the scenario's own check, via --set
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."run.record_interval_s"]\nvalues = [10.0, -1.0]\n',
     "run 1 (run.record_interval_s = -1.0"),                        # the second run's value is refused
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\nfirst_seed = 3\n[axes."run.seed"]\nvalues = [1, 2]\n',
     "run.seed is also an axis"),
    ('[campaign]\nscenario = "S"\nruns = 2\nmaster_seed = 1\n[axes."plant.mass_kg"]\nsame_as = "plant.nope"\n',
     "same_as: 'plant.nope' is not a sampled or swept axis"),
    ('[campaign\n', "not valid TOML"),
    ('x = 1\n', "no [campaign] table"),
])
def test_bad_campaign_files_are_refused_naming_the_key(tmp_path, capsys, body, needle):
    from sil import cli
    p = _write(tmp_path, body.replace('"S"', json.dumps(str(SHORT))))
    assert cli.main(["mc", str(p), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert needle in err, err
    assert not (tmp_path / "out").exists()                            # refused before anything was written


def test_bad_command_lines_and_output_folders(tmp_path, capsys):
    from sil import cli
    p = _write(tmp_path, CAMPAIGN)
    assert cli.main(["mc", str(SHORT), "--out", str(tmp_path / "o")]) == 2                 # a scenario needs --runs
    assert "give --runs N" in capsys.readouterr().err
    assert cli.main(["mc", str(p), "--out", str(tmp_path / "o"), "--seed", "3"]) == 2
    assert "first_seed" in capsys.readouterr().err
    assert cli.main(["mc", str(p), "--out", str(tmp_path / "o"), "--workers", "2",
                     "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "give one of the two" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert cli.main(["mc", str(p), "--out", str(tmp_path / "file")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    assert cli.main(["mc", str(p), "--out", str(tmp_path / "busy")]) == 2
    assert "not a campaign folder" in capsys.readouterr().err
    assert (tmp_path / "busy" / "notes.txt").read_text() == "mine"


def test_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    from sil import cli
    _lib_or_skip()
    import dask
    p = _write(tmp_path, CAMPAIGN)
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        assert cli.main(["mc", str(p), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9",
                         "--no-progress"]) == 2
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in capsys.readouterr().err


# ------------------------------------------------------------------ real campaigns
def test_table_is_the_same_for_1_and_2_workers(reference, tmp_path, capsys):
    """The reference ran on an embedded LocalCluster of 2 workers; this on an existing cluster of 1
    (`--scheduler`), through the command line."""
    from distributed import LocalCluster
    from sil import cli
    out = tmp_path / "out1"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert cli.main(["mc", str(reference["camp"]), "--out", str(out), "--scheduler", cluster.scheduler_address,
                         "--no-progress"]) == 0
    assert f"this invocation: {RUNS} runs" in capsys.readouterr().out
    res_summary = json.loads((out / mc.SUMMARY).read_text())
    assert res_summary["last_invocation"]["workers"] == 1 and reference["summary"]["last_invocation"]["workers"] == 2
    assert res_summary["last_invocation"]["scheduler"] == cluster.scheduler_address
    ref = reference["frame"]
    assert ref["run_id"] == list(range(RUNS)) and set(ref["status"]) == {"ok"}
    assert _frame(out / mc.TABLE) == ref
    assert _types(out / mc.TABLE) == reference["types"]
    # the table holds the axis values and the metrics, and the runs differ
    for col in ("seed", "plant.eject_sigma_m_s", "fsw.guid_dT_s", "plant.density_kg_m3", "converged_h", "bound_h",
                "C1_true_m.initial", "C1_m.final", "drift.final_m_per_orbit", "alpha_error_deg.sat1.p95"):
        assert col in ref, col
    assert len(set(ref["C1_true_m.initial"])) == RUNS
    assert ref["density_kg_m3.mean"] == pytest.approx(ref["plant.density_kg_m3"], rel=1e-12)
    # report, summary, figures; timeseries of the 2 worst runs only
    s = reference["summary"]
    conv = [v for v in ref["converged_h"] if v is not None]
    assert s["converged"] == len(conv) and (s["converged_h"] is None) == (not conv)
    assert s["converged_fraction"] == pytest.approx(len(conv) / RUNS) and s["failed"] == 0 and not s["partial"]
    rout = reference["out"]
    for f in ("report.md", mc.SUMMARY, "fig_mc_convergence_cdf.png", "fig_mc_converged_vs_c1.png",
              "fig_mc_converged_vs_axes.png", "fig_mc_errors.png"):
        assert (rout / f).stat().st_size > 0, f
    kept = sorted(p.name for p in (rout / mc.TS_DIR).iterdir())
    assert kept == [f"run_{i:06d}.csv.gz" for i in sorted(s["worst"])] and len(kept) == 2
    assert not (rout / mc.RUNS_DIR).exists()                       # no --keep-runs: no run folders


def _kill_own_worker_once(marker: str, camp: C.Campaign, spec: C.RunSpec, opts: mc.RunOptions) -> dict:
    """Run 2 kills the worker process running it, the first time (the marker file says it did)."""
    if spec.run_id == 2 and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os._exit(1)
    return mc.execute(camp, spec, opts)


def test_a_worker_killed_mid_campaign_loses_no_run_and_counts_none_twice(reference, tmp_path):
    import functools
    import cloudpickle
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    marker = tmp_path / "killed"
    out = tmp_path / "out"
    res = mc.run_campaign(C.load(reference["camp"]), out, workers=2, progress=False,
                          execute_fn=functools.partial(_kill_own_worker_once, str(marker)))
    assert marker.exists()                                        # a worker did die
    assert sorted(p.name for p in (out / mc.ROWS_DIR).iterdir()) == [f"run_{i:06d}.json" for i in range(RUNS)]
    assert _frame(out / mc.TABLE) == reference["frame"]            # every run once, status ok, same values
    assert res.summary["failed"] == 0
    row2 = json.loads((out / mc.ROWS_DIR / "run_000002.json").read_text())
    assert row2["worker"].split(":")[1] != marker.read_text()     # finished by another worker process


def _record(exc: BaseException | None) -> "logging.LogRecord":
    import logging
    info = (type(exc), exc, None) if exc is not None else None
    return logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, "heartbeat failed", None, info)


def test_an_embedded_worker_does_not_print_its_closed_scheduler_but_prints_other_errors():
    """A heartbeat in flight when the shutdown closes the embedded scheduler is logged by distributed
    with a traceback (seen on a Ctrl-C under load); that record, and only that kind, is dropped."""
    from distributed.comm.core import CommClosedError
    try:
        try:
            raise OSError("Stream is closed")
        except OSError as inner:
            raise CommClosedError("in <TCP (closed) heartbeat_worker>") from inner
    except CommClosedError as e:
        closed = e
    try:
        try:
            raise CommClosedError("closed")
        except CommClosedError:
            raise RuntimeError("retry gave up")         # the closed comm as the context, not the record's type
    except RuntimeError as e:
        wrapped = e
    assert mc._scheduler_gone(_record(closed)) and mc._scheduler_gone(_record(wrapped))
    assert not mc._scheduler_gone(_record(ValueError("a real worker error")))
    assert not mc._scheduler_gone(_record(None))
    import logging
    log = logging.getLogger("distributed.worker")
    before, sigint = list(log.filters), signal.getsignal(signal.SIGINT)
    try:
        mc.EmbeddedWorker().setup(None)
        assert log.filter(_record(ValueError("x"))) and not log.filter(_record(closed))
    finally:
        log.filters[:] = before
        signal.signal(signal.SIGINT, sigint)


def test_ctrl_c_leaves_a_partial_campaign_and_a_rerun_resumes_it(reference, tmp_path):
    """SIGINT to the whole process group (a terminal's Ctrl-C) once 2 rows exist, then the same command."""
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "sil", "mc", str(reference["camp"]), "--out", str(out), "--workers", "1",
           "--no-progress", "--keep-worst", "2"]
    # SIGINT at its default in the child, as a shell gives a foreground command (an in-process cli.main
    # of an earlier test leaves this process ignoring it, and an ignored signal is inherited)
    p = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if len(list((out / mc.ROWS_DIR).glob("run_*.json"))) >= 2 if (out / mc.ROWS_DIR).exists() else False:
            break
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGINT)
    so, se = p.communicate(timeout=120)
    assert p.returncode == 130, (so, se)
    assert "interrupted" in se and "Traceback" not in se, se
    s = json.loads((out / mc.SUMMARY).read_text())
    assert s["partial"] and s["interrupted"] and 2 <= s["finished"] < RUNS
    import pyarrow.parquet as pq
    t = pq.read_table(out / mc.TABLE)
    assert t.schema.metadata[b"partial"] == b"true" and t.num_rows == s["finished"]
    part = _frame(out / mc.TABLE)
    assert part["run_id"] == sorted(part["run_id"])
    assert "Partial" in (out / "report.md").read_text()
    done_before = {p.name: p.stat().st_mtime_ns for p in (out / mc.ROWS_DIR).glob("run_*.json")}
    # the rerun skips the finished runs and completes the table: identical to the uninterrupted one
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"this invocation: {RUNS - len(done_before)} runs" in r.stdout
    for name, mtime in done_before.items():
        assert (out / mc.ROWS_DIR / name).stat().st_mtime_ns == mtime      # not rerun, not rewritten
    assert _frame(out / mc.TABLE) == reference["frame"]
    assert pq.read_table(out / mc.TABLE).schema.metadata[b"partial"] == b"false"
    # a third run has nothing to do; a changed campaign is refused, --force starts over
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "this invocation" not in r.stdout
    changed = _write(tmp_path, CAMPAIGN.replace("high = 0.03", "high = 0.04"), "changed.toml")
    r = subprocess.run([sys.executable, "-m", "sil", "mc", str(changed), "--out", str(out), "--no-progress"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "different campaign (differs: axes)" in r.stderr, r.stderr
    assert _frame(out / mc.TABLE) == reference["frame"]                   # untouched


def test_a_failing_run_is_a_row_with_its_error_and_a_rerun_command(tmp_path, capsys):
    from sil import cli
    _lib_or_skip()
    p = _write(tmp_path, f"""
[campaign]
scenario = "{SHORT}"
runs = 2
master_seed = 5
first_seed = 7
hours = 0.05
[axes."fsw.guid_dT_s"]        # the flight library refuses -5 s when it configures the node: at run time
values = [300.0, -5.0]
""")
    out = tmp_path / "out"
    assert cli.main(["mc", str(p), "--out", str(out), "--workers", "1", "--no-progress", "--keep-worst", "0"]) == 1
    f = _frame(out / mc.TABLE)
    assert f["status"] == ["ok", "failed"] and f["seed"] == [7, 8] and f["fsw.guid_dT_s"] == [300.0, -5.0]
    assert f["error"][0] is None and "'guid_dT_s' = -5 rejected" in f["error"][1]
    s = json.loads((out / mc.SUMMARY).read_text())
    assert s["failed"] == 1 and s["failures"][0]["seed"] == 8
    cmd = s["failures"][0]["rerun"]
    assert "--seed 8" in cmd and "--set fsw.guid_dT_s=-5.0" in cmd
    assert cmd in (out / "report.md").read_text()
    # a rerun resumes (nothing to do); --force starts over
    capsys.readouterr()
    assert cli.main(["mc", str(p), "--out", str(out), "--workers", "1", "--no-progress", "--keep-worst", "0"]) == 1
    assert "this invocation" not in capsys.readouterr().out
    assert cli.main(["mc", str(p), "--out", str(out), "--workers", "1", "--no-progress", "--force"]) == 1
    assert "this invocation: 2 runs" in capsys.readouterr().out
    # the command reproduces the failure alone
    import shlex
    argv = shlex.split(cmd)[3:]
    argv[argv.index("--out") + 1] = str(tmp_path / "rerun")
    capsys.readouterr()
    assert cli.main(argv + ["--no-progress", "--no-figures"]) == 1
    assert "'guid_dT_s' = -5 rejected" in capsys.readouterr().err
