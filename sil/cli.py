"""Command line of the SIL harness.

    python -m sil run SCENARIO --out DIR [--transport vcan|inproc|auto] [--hours H] [--seed S]
    python -m sil plot DIR
    python -m sil mc CAMPAIGN.toml --out DIR [--scheduler tcp://HOST:8786 | --workers N] [--runs N]
    python -m sil mc SCENARIO.toml --runs N --out DIR   (a seed sweep: seeds [run] seed + 0..N-1)
    python -m sil bench [SCENARIO] [--repeat N]     (timing: harness overhead, per-cycle split, full runs)
    python -m sil faults SCENARIO --out DIR [--seeds N] (fault campaign, sil/faultcampaign.py)

Exit status: 0 ok, 1 the run failed (message on stderr, partial results kept), 2 bad usage
or bad scenario file, 130 interrupted.
"""
from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path
from typing import Any


def _positive_float(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {s!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {s!r}")
    return v


def _seed(s: str) -> int:
    try:
        v = int(s, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {s!r}") from None
    if not 0 <= v < 2**63:
        raise argparse.ArgumentTypeError(f"must be in [0, 2^63), got {s!r}")
    return v


def _int_at_least(lo: int, s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {s!r}") from None
    if v < lo:
        raise argparse.ArgumentTypeError(f"must be >= {lo}, got {s!r}")
    return v


def _positive_int(s: str) -> int:
    return _int_at_least(1, s)


def _non_negative_int(s: str) -> int:
    return _int_at_least(0, s)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sil", description="magdrag software-in-the-loop harness")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="one closed-loop run of a scenario")
    r.add_argument("scenario", type=Path)
    r.add_argument("--out", type=Path, required=True, help="results folder (created; must be empty or absent)")
    r.add_argument("--force", action="store_true", help="clear a non-empty results folder first")
    r.add_argument("--transport", choices=("vcan", "inproc", "inproc-bus", "auto"), default="auto",
                   help="auto = vcan if vcan0 exists, else inproc (default); inproc-bus = inproc with the "
                        "frames over python-can's virtual bus (the same frames, slower)")
    r.add_argument("--hours", type=_positive_float, help="override [run] duration_h")
    r.add_argument("--seed", type=_seed, help="override [run] seed")
    r.add_argument("--attitude-source", choices=("truth", "ekf"), help="override [run] attitude_source")
    r.add_argument("--no-control", action="store_true", help="apply zero dipole (uncontrolled reference run)")
    r.add_argument("--fsw-build", choices=("float", "double", "fixed"), default="float",
                   help="the flight library the inproc transports load: float (default), double, or fixed "
                        "(-DFSW_FIXED: the fixed-point control path, docs/fixed-point.md); recorded in "
                        "summary.json's transport")
    r.add_argument("--timeout", type=_positive_float, metavar="S", help="fail the run after S s of wall time")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures (python -m sil plot DIR later)")
    r.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="override one scenario value (TOML syntax), e.g. --set plant.dist_hold_s=1.0 "
                        "--set fsw.pd_law=0; repeatable; recorded in summary.json")
    pl = sub.add_parser("plot", help="redraw the figures of a results folder from its files")
    pl.add_argument("dir", type=Path)
    m = sub.add_parser("mc", help="Monte Carlo campaign on dask.distributed (a campaign file, or a scenario "
                                   "file as a seed sweep; docs/sil.md)")
    m.add_argument("campaign", type=Path, help="campaign TOML ([campaign], [axes.KEY]) or a scenario TOML")
    m.add_argument("--out", type=Path, required=True,
                   help="results folder: created, or resumed when it holds the same campaign")
    m.add_argument("--runs", type=_positive_int,
                   help="number of runs (required with a scenario file; overrides [campaign] runs)")
    m.add_argument("--scheduler", metavar="tcp://HOST:8786", help="an existing dask scheduler "
                   "(default: an embedded LocalCluster)")
    m.add_argument("--workers", "--jobs", dest="workers", type=_positive_int,
                   help="worker processes of the embedded LocalCluster (default: one per core)")
    m.add_argument("--hours", type=_positive_float, help="override [run] duration_h of every run")
    m.add_argument("--seed", type=_seed, help="first seed of a scenario seed sweep (default: [run] seed)")
    m.add_argument("--attitude-source", choices=("truth", "ekf"), help="override [run] attitude_source")
    m.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="override one scenario value of every run (TOML syntax); repeatable")
    m.add_argument("--force", action="store_true", help="clear --out first and start over (default: resume the campaign in it)")
    m.add_argument("--retry-failed", action="store_true", help="on resume, rerun the runs that failed too")
    m.add_argument("--keep-runs", action="store_true", help="keep every run's folder under DIR/runs/")
    m.add_argument("--keep-worst", type=_non_negative_int, default=5, metavar="N",
                   help="keep the timeseries of the N worst runs (and of every failed run); default 5")
    m.add_argument("--no-progress", action="store_true")
    b = sub.add_parser("bench", help="time the harness: its own per-cycle cost (null plant and transport), "
                                     "where a cycle's time goes (plant, exchange, flight code, recording) "
                                     "and REPEAT full runs of a scenario")
    b.add_argument("scenario", type=Path, nargs="?", default=Path("sil/scenarios/paper.toml"))
    b.add_argument("--repeat", type=_positive_int, default=3)
    b.add_argument("--out", type=Path, default=Path("out/bench"))
    b.add_argument("--transport", choices=("vcan", "inproc", "inproc-bus", "auto"), default="inproc")
    b.add_argument("--hours", type=_positive_float, help="override [run] duration_h")
    return p


def _bench(args: argparse.Namespace) -> int:
    """Harness overhead with a null plant and transport, the per-cycle split, then full runs (sil/bench.py)."""
    from sil import bench  # noqa: PLC0415
    from sil import scenario as S  # noqa: PLC0415

    scn = S.load(args.scenario).with_overrides(hours=args.hours)
    return bench.main(scn, args.scenario.stem, args.out, args.transport, args.repeat)


def _build_factory(args: argparse.Namespace) -> Any:
    """The transport factory that loads the --fsw-build library (inproc transports only)."""
    from sil import runner  # noqa: PLC0415

    def factory(kind: str, node_configs: list[dict[str, float]], log_path: Path, **opts: Any) -> Any:
        if kind not in ("inproc", "inproc-bus"):
            raise ValueError(f"--fsw-build {args.fsw_build} needs an inproc transport, not {kind!r}")
        return runner.default_transport_factory(kind, node_configs, log_path, precision=args.fsw_build, **opts)
    return factory


def _ignore_further_interrupts() -> None:
    """Once a run's folder is complete, a late Ctrl-C / SIGTERM must not turn exit 130 into a traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _sigterm_to_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _print_swarm(sw: dict[str, Any], f: Any) -> None:
    """The swarm's lines: the plan, the time-optimal bound, when every satellite held its slot."""
    p = sw["plan"]
    col = p["collision_check"]
    print(f"swarm of {sw['n_sats']}: slots {', '.join(f'{x / 1e3:+.1f}' for x in p['slots_m'])} km "
          f"(order {p['order']}, {p['collision_swaps']} collision swaps; planned paths "
          f"{'safe' if col['safe'] else 'NOT safe'}: closest {f(col['min_separation_m'], '.0f')} m)")
    print(f"bound_h {f(sw['bound_h'])} h (closed-form bang-bang, farthest slot; min-time assignment "
          f"{f(p['min_time_bound_h'])} h); all within {sw['slot_tol_m']:g} m and "
          f"{sw['drift_tol_m_per_orbit']:g} m/orbit from {f(sw['all_reached_h'])} h "
          f"(x{f(sw['ratio_to_bound'])} the bound); ISL frames {sw['isl']['frames_sent']} sent, "
          f"{sw['isl']['frames_dropped']} in outages")
    worst = max(sw["sats"].items(), key=lambda kv: abs(kv[1]["final_err_m"] or 0.0))
    print(f"final: worst slot error {worst[0]} {f(worst[1]['final_err_m'], '+.1f')} m, "
          f"max |drift| {f(max(abs(v['final_drift_m_per_orbit'] or 0.0) for v in sw['sats'].values()), '.2f')} m/orbit")
    ca = sw.get("closest_approach")
    if ca is not None:
        print(f"closest approach (truth, every {f(ca['sample_interval_s'], 'g')} s of record): "
              f"{ca['distance_m']:.1f} m, sats {ca['pair'][0]} and {ca['pair'][1]} at {ca['t_h']:.2f} h")


def _print_summary(s: dict[str, Any], out: Path) -> None:
    c1 = s["C1_m"]
    a = s["alpha_error_deg"]
    def f(v: Any, fmt: str = ".2f") -> str:
        return "n/a" if v is None else format(v, fmt)
    print(f"transport {s['transport']}, attitude source {s['attitude_source']}, seed {s['seed']}, "
          f"{s['sim_hours']:.2f} h simulated in {s['wall_s']:.1f} s wall (x{f(s['realtime_factor'], '.0f')})")
    if "swarm" in s:
        _print_swarm(s["swarm"], f)
    elif "C1_true_m" in s:
        ct, d = s["C1_true_m"], s.get("drift") or {}
        print(f"true drift: C1_true {f(ct['initial'], '.3f')} m -> {f(ct['final'], '.3f')} m; converged "
              f"(|C1_true| < {s['C1_tol_m']:g} m) at {f(s['converged_h'])} h, physical bound {f(s.get('bound_h'))} h; "
              f"final drift {f(d.get('final_m_per_orbit'), '+.2f')} m/orbit")
        print(f"linear C1 (the paper's): {f(c1['initial'], '.3f')} m -> {f(c1['final'], '.3f')} m; "
              f"|C1| < {s['C1_tol_m']:g} m from {f(s.get('converged_h_C1_linear'))} h")
    else:
        print(f"C1 {f(c1['initial'], '.3f')} m -> {f(c1['final'], '.3f')} m; converged (|C1| < {s['C1_tol_m']:g} m) "
              f"at {f(s['converged_h'])} h")
    print(f"alpha error p50/p95: sat1 {f(a['sat1']['p50'])}/{f(a['sat1']['p95'])} deg, "
          f"sat2 {f(a['sat2']['p50'])}/{f(a['sat2']['p95'])} deg")
    if "attitude_est_error_deg" in s:
        e = s["attitude_est_error_deg"]
        print(f"EKF attitude error p50/p95: sat1 {f(e['sat1']['p50'])}/{f(e['sat1']['p95'])} deg, "
              f"sat2 {f(e['sat2']['p50'])}/{f(e['sat2']['p95'])} deg; converged at {f(s.get('ekf_converged_h'))} h")
    fr = s["frames"]
    print(f"frames tx {fr['tx']} rx {fr['rx']} bad {fr['bad']} missed ticks {fr['missed_ticks']}")
    print(f"results: {out.resolve()}/ (summary.json, timeseries.csv, figures *.png)")


def _mc(args: argparse.Namespace) -> int:
    from sil import campaign as C  # noqa: PLC0415
    from sil import mc  # noqa: PLC0415
    try:
        if args.scheduler is not None and args.workers is not None:
            raise C.CampaignError("--workers sizes the embedded LocalCluster; with --scheduler the cluster "
                                  "has the workers started on it (give one of the two)")
        camp = C.load(args.campaign)
        if camp.seed_sweep:
            if args.runs is None:
                raise C.CampaignError(f"{args.campaign}: a scenario file (no [campaign] table) is a seed sweep: "
                                      "give --runs N")
            camp = C.seed_sweep(camp, args.runs, args.seed)
        elif args.seed is not None:
            raise C.CampaignError(f"{args.campaign}: --seed is for a scenario seed sweep; a campaign file sets "
                                  "[campaign] first_seed (or an axis run.seed)")
        camp = camp.with_overrides(runs=None if camp.seed_sweep else args.runs, hours=args.hours,
                                   attitude_source=args.attitude_source, sets=args.set)
        res = mc.run_campaign(camp, args.out, scheduler=args.scheduler, workers=args.workers, force=args.force,
                              retry_failed=args.retry_failed, keep_runs=args.keep_runs,
                              keep_worst=args.keep_worst, progress=not args.no_progress)
    except C.CampaignError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    _ignore_further_interrupts()
    s = res.summary
    ch = s.get("converged_h")
    print(f"{s['campaign']}: {s['finished']}/{s['runs']} runs finished, {s['ok']} ok, {s['failed']} failed, "
          f"{s['converged']} converged" + (f" (converged_h p50 {ch['p50']:.2f} h, p95 {ch['p95']:.2f} h)" if ch else ""))
    inv = s["last_invocation"]
    if inv.get("new_runs"):
        print(f"this invocation: {inv['new_runs']} runs in {inv['wall_s']:.1f} s on {inv['workers']} workers "
              f"({inv['runs_per_hour']:.0f} runs/h)")
    print(f"results: {args.out.resolve()}/ (runs.parquet, mc_summary.json, report.md)")
    if res.interrupted or s["partial"]:
        print("error: interrupted: the table holds the finished runs (partial); rerun the same command to resume"
              if res.interrupted else "error: partial: some runs have no row (a stopped worker); rerun to resume",
              file=sys.stderr)
        return 130 if res.interrupted else 1
    return 0 if s["failed"] == 0 else 1


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "faults":                  # the fault campaign has its own parser
        from sil import faultcampaign  # noqa: PLC0415
        return faultcampaign.main(argv[1:])
    args = _parser().parse_args(argv)
    from sil import scenario as S  # noqa: PLC0415
    from sil.outdir import OutDirError  # noqa: PLC0415
    signal.signal(signal.SIGTERM, _sigterm_to_interrupt)
    try:
        if args.cmd == "bench":
            return _bench(args)
        if args.cmd == "plot":
            from sil import plots  # noqa: PLC0415
            if not (args.dir / "timeseries.csv").exists():
                print(f"error: {args.dir}: no timeseries.csv here (not a results folder of `python -m sil run`)",
                      file=sys.stderr)
                return 2
            for p in plots.draw_all(args.dir):
                print(p)
            return 0
        if args.cmd == "mc":
            return _mc(args)
        try:
            scn = S.load(args.scenario, sets=args.set).with_overrides(
                hours=args.hours, seed=args.seed, attitude_source=args.attitude_source)
        except S.ScenarioError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        if args.cmd == "run":
            from sil import runner  # noqa: PLC0415
            if args.no_control:
                scn = scn.with_overrides(control=False)
            try:
                try:
                    extra = {} if args.fsw_build == "float" else {"transport_factory": _build_factory(args)}
                    res = runner.run(scn, args.out, args.transport, progress=not args.no_progress,
                                     wall_timeout_s=args.timeout, figures=not args.no_figures, force=args.force,
                                     **extra)
                finally:
                    _ignore_further_interrupts()   # the results are in place: only printing is left
            except OutDirError as e:
                print(f"error: {e}", file=sys.stderr)
                return 2
            except runner.RunFailed as e:
                print(f"error: run failed: {e}", file=sys.stderr)
                return 130 if "interrupted" in str(e) else 1
            except ValueError as e:
                print(f"error: {e}", file=sys.stderr)
                return 2
            _print_summary(res.summary, args.out)
            return 0
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    return 2
