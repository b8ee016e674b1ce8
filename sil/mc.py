"""Monte Carlo campaigns on dask.distributed: one closed-loop run (inproc) per task.

    python -m sil mc CAMPAIGN.toml --out DIR [--scheduler tcp://HOST:8786 | --workers N]

The client (this process) derives every run's inputs from the campaign file (sil/campaign.py),
checks them all, then submits one task per unfinished run to an embedded LocalCluster (one
process per core, one thread each: the runs are CPU-bound) or to an existing scheduler. A worker
runs the scenario in a temporary folder and returns its row (the flattened summary.json), and the
timeseries / run folder when asked; the client alone writes DIR:

    DIR/campaign.json        what decides every run (campaign identity): a rerun compares it
    DIR/campaign.toml, DIR/scenario.toml   the files verbatim
    DIR/rows/run_NNNNNN.json one file per finished run (tmp + rename: complete or absent)
    DIR/runs.parquet         the table: one row per run, sorted by run id (pyarrow)
    DIR/mc_summary.json      the statistics
    DIR/report.md, DIR/fig_*.png   the report
    DIR/timeseries/run_NNNNNN.csv.gz   the worst --keep-worst runs and every failed run
    DIR/runs/run_NNNNNN/     whole run folders (--keep-runs)

A rerun with the same --out skips the runs that have a row (resume). A worker that dies is
replaced by its Nanny and the scheduler gives its run to another worker (up to
distributed.scheduler.allowed-failures times, then the run is a failed row); a row is keyed by the
run id and written once. A run that fails is a row with status failed and its error. Ctrl-C or
SIGTERM stops the campaign: the rows written so far are kept and the table, summary and report are
written from them, marked partial.
"""
from __future__ import annotations

import gzip
import hashlib
import json
import logging
import math
import os
import shutil
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from distributed.diagnostics.plugin import WorkerPlugin

from sil import campaign as C
from sil import outdir
from sil import results as R

STATE_FILE = "campaign.json"
ROWS_DIR = "rows"
TS_DIR = "timeseries"
RUNS_DIR = "runs"
TABLE = "runs.parquet"
SUMMARY = "mc_summary.json"
FORMAT = 1

# summary.json keys that are not per-run results (descriptions, host, files) or that are already
# columns (the axis values): left out of the table. realtime_factor varies with the machine like
# wall_s; wall_s stays (last column), realtime_factor is wall_s's reciprocal times sim_hours.
_NOT_METRICS = ("metrics_definition", "metrics_from", "model_error", "environment", "host", "can_log", "faults",
                "overrides", "incomplete_metrics", "scenario_file", "missed_tick_policy", "realtime_factor",
                "seed", "status", "error", "wall_s")
FIRST_COLUMNS = ("run_id", "seed", "status", "error")


class RunInterrupted(RuntimeError):
    """The worker running it was stopped (SIGINT/SIGTERM): not a result; dask retries it elsewhere."""


@dataclass(frozen=True)
class RunOptions:
    lib_sha256: str | None       # the client's flight library: a worker with another one refuses
    timeseries: bool             # return timeseries.csv (gzip) of an ok run (--keep-worst > 0)
    keep_run: bool               # return every file of the run folder (--keep-runs)


# ------------------------------------------------------------------ on the worker
def lib_sha256() -> str | None:
    from sil.transport import INPROC_LIB  # noqa: PLC0415
    try:
        return hashlib.sha256(INPROC_LIB.read_bytes()).hexdigest()
    except OSError:
        return None


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Scalar leaves of a nested dict as 'a.b.c' keys (lists are left out)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        elif v is None or isinstance(v, (bool, int, float, str)):
            out[key] = v
    return out


def make_row(spec: C.RunSpec, summary: Mapping[str, Any]) -> dict[str, Any]:
    """One row of the table: run id, seed, status, error, the axis values, --set items, metrics, wall_s."""
    row: dict[str, Any] = {"run_id": spec.run_id, "seed": spec.seed,
                           "status": summary.get("status", "failed"), "error": summary.get("error")}
    for k, v in spec.values.items():
        row[k] = json.dumps(v) if isinstance(v, (list, tuple)) else v
    row["overrides"] = json.dumps(list(spec.sets))
    metrics = {k: v for k, v in flatten(summary).items() if k.split(".")[0] not in _NOT_METRICS}
    row.update({k: metrics[k] for k in sorted(metrics)})
    row["wall_s"] = summary.get("wall_s")
    return R._jsonable(row)  # noqa: SLF001  (NaN -> None, as in summary.json)


def execute(camp: C.Campaign, spec: C.RunSpec, opts: RunOptions) -> dict[str, Any]:
    """Worker: one run in a temporary folder; a failed run is a row, never an exception (except a
    stop of this worker, RunInterrupted, which is no result and is retried)."""
    from sil import runner  # noqa: PLC0415
    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    mine = lib_sha256()
    if opts.lib_sha256 is not None and mine != opts.lib_sha256:
        summary: dict[str, Any] = {"status": "failed", "error": (
            f"worker {worker}: its build/can/libfsw_inproc.so (sha256 {mine}) is not the client's "
            f"({opts.lib_sha256}); build the same commit on every worker")}
        return {"row": make_row(spec, summary), "summary": summary, "timeseries_gz": None, "files": None,
                "worker": worker}
    ts_gz: bytes | None = None
    files: dict[str, bytes] | None = None
    with tempfile.TemporaryDirectory(prefix="sil-mc-") as tmp:
        out = Path(tmp) / "run"
        try:
            scn = C.scenario_of(camp, spec)
            summary = runner.run(scn, out, "inproc", progress=False, figures=False, force=True).summary
        except runner.RunFailed as e:
            if "interrupted (Ctrl-C or SIGTERM)" in str(e):
                raise RunInterrupted(f"run {spec.run_id} interrupted on {worker}") from None
            summary = R.read_json(out / "summary.json") if (out / "summary.json").exists() else {}
            summary["status"] = "failed"
            summary.setdefault("error", str(e))
            if summary.get("error") is None:
                summary["error"] = str(e)
        except Exception as e:  # noqa: BLE001  (setup errors: a failed row, the campaign goes on)
            summary = {"status": "failed", "error": f"{type(e).__name__}: {e}"}
        if summary.get("wall_s") is None:
            summary["wall_s"] = time.perf_counter() - t0
        failed = summary.get("status") != "ok"
        if (opts.timeseries or failed) and (out / "timeseries.csv").exists():
            ts_gz = gzip.compress((out / "timeseries.csv").read_bytes(), compresslevel=6, mtime=0)
        if opts.keep_run and out.is_dir():
            files = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}
    return {"row": make_row(spec, summary), "summary": R._jsonable(summary),  # noqa: SLF001
            "timeseries_gz": ts_gz, "files": files, "worker": worker}


# ------------------------------------------------------------------ files of DIR
def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _write_json(path: Path, obj: Any) -> None:
    _atomic_write(path, (json.dumps(R._jsonable(obj), indent=1, allow_nan=False) + "\n").encode())  # noqa: SLF001


def row_path(out: Path, run_id: int) -> Path:
    return out / ROWS_DIR / f"run_{run_id:06d}.json"


def ts_path(out: Path, run_id: int) -> Path:
    return out / TS_DIR / f"run_{run_id:06d}.csv.gz"


def _identity(camp: C.Campaign, lib: str | None) -> dict[str, Any]:
    return {"format": FORMAT, **camp.identity(), "flight_library_sha256": lib}


def prepare_out(out: Path, camp: C.Campaign, lib: str | None, force: bool) -> None:
    """Create DIR, or check that it holds this campaign (resume); force clears it first (start over)."""
    if out.exists() and not out.is_dir():
        raise C.CampaignError(f"{out}: exists and is not a folder (give --out a folder path)")
    ident = _identity(camp, lib)
    if out.is_dir() and any(out.iterdir()):
        state = out / STATE_FILE
        why = None
        if not state.exists():
            why = f"{out}: folder is not empty and holds no {STATE_FILE} (not a campaign folder)"
        else:
            try:
                old = json.loads(state.read_text(encoding="utf-8"))["identity"]
            except (OSError, ValueError, KeyError, TypeError) as e:
                old, why = None, f"{out}/{STATE_FILE}: unreadable ({e})"
            if old is not None and old != ident:
                diff = sorted(k for k in set(old) | set(ident) if old.get(k) != ident.get(k))
                why = (f"{out}: holds the results of a different campaign (differs: {', '.join(diff)}); "
                       "a resume needs the same campaign, scenario, options and flight library")
        if force or why is not None:
            if not force:
                raise C.CampaignError(f"{why}; choose another --out, or --force to clear it first")
            try:
                shutil.rmtree(out)
            except OSError as e:
                raise C.CampaignError(f"{out}: cannot clear it: {e.strerror or e}") from None
    try:
        for d in (out, out / ROWS_DIR, out / TS_DIR):
            d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise C.CampaignError(f"{out}: cannot create the results folder: {e.strerror or e}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise C.CampaignError(f"{out}: not writable")
    for p in list((out / ROWS_DIR).glob(".*.tmp-*")) + list(out.glob(".*.tmp-*")):   # a killed client's
        p.unlink(missing_ok=True)
    if not (out / STATE_FILE).exists():
        _write_json(out / STATE_FILE, {"identity": ident, "campaign": camp.name,
                                       "campaign_file": str(camp.path), "created_unix": time.time()})
        if camp.text:
            _atomic_write(out / "campaign.toml", camp.text.encode())
        _atomic_write(out / "scenario.toml", camp.scenario_text.encode())


def load_rows(out: Path) -> dict[int, dict[str, Any]]:
    rows: dict[int, dict[str, Any]] = {}
    for p in sorted((out / ROWS_DIR).glob("run_*.json")):
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
            rows[int(rec["row"]["run_id"])] = rec
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise C.CampaignError(f"{p}: unreadable row file ({e}); delete it to rerun that run") from None
    return rows


# ------------------------------------------------------------------ the table
def _column(values: list[Any]) -> Any:
    import pyarrow as pa  # noqa: PLC0415
    vals = [v for v in values if v is not None]
    if not vals:
        return pa.array(values, type=pa.null())
    if all(isinstance(v, bool) for v in vals):
        return pa.array(values, type=pa.bool_())
    if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return pa.array(values, type=pa.int64())
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    return pa.array([None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in values],
                    type=pa.string())


def build_table(camp: C.Campaign, rows: Mapping[int, Mapping[str, Any]], partial: bool) -> Any:
    """One row per finished run, sorted by run id; columns: run id, seed, status, error, axes, the rest."""
    import pyarrow as pa  # noqa: PLC0415
    recs = [rows[i]["row"] for i in sorted(rows)]
    axes = C.axis_columns(camp)
    rest = sorted({k for r in recs for k in r} - set(FIRST_COLUMNS) - set(axes) - {"overrides", "wall_s"})
    cols = list(FIRST_COLUMNS) + axes + ["overrides"] + rest + ["wall_s"]
    arrays = [_column([r.get(c) for r in recs]) for c in cols]
    meta = {"campaign": camp.name, "runs": str(camp.runs), "partial": "true" if partial else "false",
            "master_seed": str(camp.master_seed)}
    return pa.Table.from_arrays(arrays, names=cols).replace_schema_metadata(meta)


def write_table(path: Path, table: Any) -> None:
    import pyarrow.parquet as pq  # noqa: PLC0415
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


# ------------------------------------------------------------------ statistics
def _pct(x: np.ndarray) -> dict[str, float] | None:
    if not x.size:
        return None
    q = np.percentile(x, [5, 50, 95])
    return {"min": float(x.min()), "p5": float(q[0]), "p50": float(q[1]), "p95": float(q[2]),
            "max": float(x.max()), "mean": float(x.mean()), "n": int(x.size)}


def badness(row: Mapping[str, Any]) -> tuple[int, float]:
    """Worse = larger: a run that did not converge (by its final |C1_true|), then the latest convergence."""
    conv = row.get("converged_h")
    if conv is None:
        c1 = row.get("C1_true_m.final", row.get("C1_m.final"))
        return (1, abs(c1) if isinstance(c1, (int, float)) else math.inf)
    return (0, float(conv))


def worst(rows: Mapping[int, Mapping[str, Any]], n: int) -> list[int]:
    ok = [i for i, r in rows.items() if r["row"]["status"] == "ok"]
    ok.sort(key=lambda i: (tuple(-x for x in badness(rows[i]["row"])), i))
    return ok[:n]


def statistics(camp: C.Campaign, rows: Mapping[int, Mapping[str, Any]]) -> dict[str, Any]:
    recs = [rows[i]["row"] for i in sorted(rows)]
    n = len(recs)
    ok = [r for r in recs if r["status"] == "ok"]
    conv = [r for r in ok if r.get("converged_h") is not None]
    ch = np.array([r["converged_h"] for r in conv], float)
    bound = np.array([r["bound_h"] for r in ok if r.get("bound_h") is not None], float)
    ratio = np.array([r["converged_h"] / r["bound_h"] for r in conv if r.get("bound_h")], float)
    out: dict[str, Any] = {
        "runs": camp.runs, "finished": n, "partial": n < camp.runs, "ok": len(ok), "failed": n - len(ok),
        "converged": len(conv),
        "converged_fraction": len(conv) / n if n else None,
        "converged_fraction_of_ok": len(conv) / len(ok) if ok else None,
        "converged_h": _pct(ch), "bound_h": _pct(bound), "converged_over_bound": _pct(ratio),
    }
    for key in ("alpha_error_deg.sat1.p95", "alpha_error_deg.sat2.p95", "attitude_est_error_deg.sat1.p95",
                "attitude_est_error_deg.sat2.p95", "C1_true_m.initial", "C1_true_m.final", "wall_s"):
        v = np.array([r[key] for r in ok if isinstance(r.get(key), (int, float))], float)
        out[key] = _pct(np.abs(v) if key.startswith("C1") else v)
    out["failures"] = [{"run_id": r["run_id"], "seed": r["seed"], "error": r["error"],
                        "rerun": C.RunSpec(r["run_id"], r["seed"], {}, tuple(json.loads(r["overrides"])))
                        .rerun_command(camp)} for r in recs if r["status"] != "ok"]
    out["not_converged"] = [{"run_id": r["run_id"], "seed": r["seed"], "C1_true_final_m": r.get("C1_true_m.final")}
                            for r in ok if r.get("converged_h") is None]
    return out


# ------------------------------------------------------------------ the campaign
@dataclass
class Outcome:
    summary: dict[str, Any]
    interrupted: bool
    table_path: Path


def _cluster(scheduler: str | None, workers: int | None, cluster_kwargs: Mapping[str, Any] | None) -> tuple[Any, Any]:
    from distributed import Client, LocalCluster  # noqa: PLC0415
    if scheduler is not None:
        try:       # the connect timeout: distributed.comm.timeouts.connect (30 s)
            return None, Client(scheduler)
        except (OSError, TimeoutError, ValueError) as e:
            raise C.CampaignError(f"--scheduler {scheduler}: cannot connect: {e}") from None
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    n = workers or cores or 1
    kw: dict[str, Any] = {"n_workers": n, "threads_per_worker": 1, "processes": True, "dashboard_address": None,
                          "silence_logs": logging.ERROR}
    kw.update(cluster_kwargs or {})
    # The embedded workers leave Ctrl-C to this process, which shuts them down: a terminal's SIGINT
    # reaches the whole process group. Ignored while they are spawned (a child keeps an ignored
    # signal ignored), and by a plugin in those the Nanny restarts later.
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        cluster = LocalCluster(**kw)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
    client = Client(cluster)
    client.register_plugin(EmbeddedWorker(), name="sil-embedded-worker")
    return cluster, client


def _scheduler_gone(record: logging.LogRecord) -> bool:
    """True for a worker's log record caused by its closed scheduler connection."""
    from distributed.comm.core import CommClosedError  # noqa: PLC0415
    exc = record.exc_info[1] if record.exc_info else None
    while exc is not None:
        if isinstance(exc, CommClosedError):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


class EmbeddedWorker(WorkerPlugin):
    """Worker plugin of the embedded cluster, whose scheduler lives and dies with this process.

    The worker ignores SIGINT (the client handles Ctrl-C and shuts the cluster down). A worker whose
    heartbeat is in flight when that shutdown closes the scheduler logs the closed connection with a
    traceback; in the embedded cluster that is the shutdown itself, not an error, so it is not printed.
    """

    def setup(self, worker: Any) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        logging.getLogger("distributed.worker").addFilter(lambda r: not _scheduler_gone(r))

    def teardown(self, worker: Any) -> None:
        pass


def _preflight(client: Any, lib: str | None) -> int:
    """The scheduler and every worker can import this project and run its flight library: else a clear
    error now (exit 2), not a campaign of failed rows. Returns the number of workers."""
    try:
        client.run_on_scheduler(lib_sha256)
    except Exception as e:  # noqa: BLE001  (whatever the scheduler raised: it cannot run our tasks)
        raise C.CampaignError(f"the dask scheduler cannot import this project ({type(e).__name__}: "
                              f"{str(e).splitlines()[0]}); start it from the repository checkout at the client's "
                              "commit with PYTHONPATH=$PWD (docs/sil.md)") from None
    try:
        shas = client.run(lib_sha256)
    except Exception as e:  # noqa: BLE001
        raise C.CampaignError(f"a dask worker cannot import this project ({type(e).__name__}: "
                              f"{str(e).splitlines()[0]}); start the workers from the repository checkout at the "
                              "client's commit with PYTHONPATH=$PWD (docs/sil.md)") from None
    bad = sorted(w for w, sha in shas.items() if lib is not None and sha != lib)
    if bad:
        raise C.CampaignError(f"worker(s) {', '.join(bad)}: build/can/libfsw_inproc.so differs from the client's "
                              f"(sha256 {lib}) or is missing; build the same commit there (make can)")
    return len(shas)


def _close(cluster: Any, client: Any) -> None:
    for obj in (client, cluster):
        if obj is None:
            continue
        try:
            obj.close(timeout=20)
        except (Exception, KeyboardInterrupt):  # noqa: BLE001  (shutting down after Ctrl-C: best effort)
            pass


def run_campaign(camp: C.Campaign, out: Path | str, *, scheduler: str | None = None, workers: int | None = None,
                 force: bool = False, retry_failed: bool = False, keep_runs: bool = False, keep_worst: int = 0,
                 progress: bool = True, retries: int = 2,
                 execute_fn: Callable[[C.Campaign, C.RunSpec, RunOptions], dict[str, Any]] = execute,
                 cluster_kwargs: Mapping[str, Any] | None = None) -> Outcome:
    """Run (or resume) the campaign into out; CampaignError for bad input before anything runs."""
    out = Path(out)
    if keep_worst < 0:
        raise C.CampaignError(f"--keep-worst must be >= 0, got {keep_worst}")
    specs = C.validate_all(camp)
    lib = lib_sha256()
    prepare_out(out, camp, lib, force)
    rows = load_rows(out)
    todo = [s for s in specs if s.run_id not in rows or (retry_failed and rows[s.run_id]["row"]["status"] != "ok")]
    opts = RunOptions(lib, keep_worst > 0, keep_runs)
    kept = {int(p.name[4:10]) for p in (out / TS_DIR).glob("run_*.csv.gz")}
    t0 = time.perf_counter()
    interrupted = False
    n_new = 0
    info: dict[str, Any] = {"scheduler": scheduler or "LocalCluster", "workers": None}
    in_range = {i: r for i, r in rows.items() if i < camp.runs}
    bar = None
    cluster = client = None
    try:
        if todo:
            from distributed import as_completed  # noqa: PLC0415
            from distributed.scheduler import KilledWorker  # noqa: PLC0415
            cluster, client = _cluster(scheduler, workers, cluster_kwargs)
            info["workers"] = _preflight(client, lib)
            if progress:
                from tqdm import tqdm  # noqa: PLC0415
                bar = tqdm(total=camp.runs, initial=len(in_range) - sum(1 for s in todo if s.run_id in in_range),
                           desc=camp.name, unit="run", dynamic_ncols=True)
            tag = hashlib.sha256(json.dumps(_identity(camp, lib), sort_keys=True).encode()).hexdigest()[:12]
            futs = {}
            for s in todo:
                f = client.submit(execute_fn, camp, s, opts, key=f"sil-run-{tag}-{s.run_id:07d}", retries=retries)
                futs[f.key] = (f, s)
            for f in as_completed([f for f, _ in futs.values()]):
                spec = futs[f.key][1]
                try:
                    res = f.result()
                except KilledWorker as e:
                    summ = {"status": "failed", "error": f"worker died running this run, every time it was "
                                                         f"tried (dask KilledWorker: {e})"}
                    res = {"row": make_row(spec, summ), "summary": summ, "timeseries_gz": None, "files": None}
                except RunInterrupted:
                    continue                       # no result: a later resume runs it
                except Exception as e:  # noqa: BLE001  (the task itself raised after its retries)
                    summ = {"status": "failed", "error": f"{type(e).__name__}: {e}"}
                    res = {"row": make_row(spec, summ), "summary": summ, "timeseries_gz": None, "files": None}
                f.release()
                _store(out, spec, res, rows, kept, keep_worst)
                n_new += 1
                if bar is not None:
                    done = [r for i, r in rows.items() if i < camp.runs]
                    nf = sum(1 for r in done if r["row"]["status"] != "ok")
                    bar.set_postfix_str(f"ok {len(done) - nf}, failed {nf}", refresh=False)
                    bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        _close(cluster, client)
    wall = time.perf_counter() - t0
    with outdir.deferred_interrupts():
        summary = _finish(out, camp, rows, kept, keep_worst, interrupted,
                          {**info, "new_runs": n_new, "wall_s": wall,
                           "runs_per_hour": n_new / wall * 3600.0 if n_new and wall > 0 else None})
    return Outcome(summary, interrupted, out / TABLE)


def _store(out: Path, spec: C.RunSpec, res: Mapping[str, Any], rows: dict[int, dict[str, Any]],
           kept: set[int], keep_worst: int) -> None:
    """Persist one finished run (the row last: a row on disk means everything of the run is in place)."""
    i = spec.run_id
    rec = json.loads(json.dumps({"row": res["row"], "summary": res.get("summary"), "worker": res.get("worker")},
                                allow_nan=False))
    row = rec["row"]
    ts = res.get("timeseries_gz")
    if ts is not None:
        keep = row["status"] != "ok"
        if not keep and keep_worst > 0:
            cand = {j: rows[j] for j in kept if j in rows and rows[j]["row"]["status"] == "ok"}
            cand[i] = rec
            keep = i in worst(cand, keep_worst)
            for j in set(cand) - set(worst(cand, keep_worst)) - {i}:
                ts_path(out, j).unlink(missing_ok=True)
                kept.discard(j)
        if keep:
            _atomic_write(ts_path(out, i), ts)
            kept.add(i)
    files = res.get("files")
    if files:
        dst = out / RUNS_DIR / f"run_{i:06d}"
        work = dst.with_name(f".{dst.name}.tmp-{os.getpid()}")
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        for name, data in files.items():
            (work / name).write_bytes(data)
        shutil.rmtree(dst, ignore_errors=True)
        os.replace(work, dst)
    _write_json(row_path(out, i), rec)
    rows[i] = rec


def _finish(out: Path, camp: C.Campaign, rows: dict[int, dict[str, Any]], kept: set[int], keep_worst: int,
            interrupted: bool, invocation: dict[str, Any]) -> dict[str, Any]:
    in_range = {i: r for i, r in rows.items() if i < camp.runs}
    partial = len(in_range) < camp.runs
    write_table(out / TABLE, build_table(camp, in_range, partial))
    want = set(worst(in_range, keep_worst)) | {i for i, r in in_range.items() if r["row"]["status"] != "ok"}
    for j in sorted(kept - want):
        if j in in_range:                              # a run outside --runs keeps its files
            ts_path(out, j).unlink(missing_ok=True)
            kept.discard(j)
    stats = statistics(camp, in_range)
    stats.update({"campaign": camp.name, "campaign_file": str(camp.path), "scenario": str(camp.scenario_path),
                  "master_seed": camp.master_seed, "first_seed": camp.first_seed, "hours": camp.hours,
                  "attitude_source": camp.attitude_source, "set": list(camp.sets),
                  "axes": [{"key": a.key, "kind": a.kind, **a.params, **({"points": list(a.points)} if a.sweep else {})}
                           for a in camp.axes],
                  "interrupted": interrupted, "missing_run_ids": _ranges(sorted(set(range(camp.runs)) - set(in_range))),
                  "rows_outside_runs": sorted(set(rows) - set(in_range)),
                  "worst": worst(in_range, keep_worst), "timeseries_kept": sorted(kept & set(in_range)),
                  "last_invocation": invocation})
    _write_json(out / SUMMARY, stats)
    from sil import mc_report  # noqa: PLC0415
    mc_report.write(out, camp, in_range, stats)
    return stats


def _ranges(ids: Sequence[int]) -> list[str]:
    """[0, 1, 2, 5] -> ['0-2', '5'] (a short list for a large campaign)."""
    out: list[str] = []
    for i in ids:
        if out and isinstance(out[-1], list) and out[-1][1] == i - 1:
            out[-1][1] = i
        else:
            out.append([i, i])  # type: ignore[arg-type]
    return [f"{a}-{b}" if a != b else f"{a}" for a, b in out]  # type: ignore[misc]
