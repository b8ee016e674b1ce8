"""The report of a campaign: DIR/report.md with its PNG figures (matplotlib, Agg).

Figures: the convergence-time CDF against the physical bound's, converged_h against |C1_true(0)|,
against the mean density and against every numeric axis, the alpha and EKF attitude error
distributions. Then the failed runs, each with its seed, its --set items and the command that
reruns it alone.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sil import campaign as C

FIG_CDF = "fig_mc_convergence_cdf.png"
FIG_C1 = "fig_mc_converged_vs_c1.png"
FIG_AXES = "fig_mc_converged_vs_axes.png"
FIG_ERR = "fig_mc_errors.png"


def _plt() -> Any:
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    return plt


def _vals(recs: list[Mapping[str, Any]], key: str) -> np.ndarray:
    return np.array([r[key] if isinstance(r.get(key), (int, float)) and not isinstance(r.get(key), bool)
                     else np.nan for r in recs], float)


def _axis(ax: Any, xlabel: str, ylabel: str) -> None:
    """Labels, grid and a small legend of one axis."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)


def _save(fig: Any, path: Path) -> str:
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    _plt().close(fig)
    tmp.replace(path)
    return path.name


def figures(out: Path, camp: C.Campaign, recs: list[Mapping[str, Any]]) -> list[str]:
    plt = _plt()
    names: list[str] = []
    n = len(recs)
    if not n:
        return names
    conv, bound = _vals(recs, "converged_h"), _vals(recs, "bound_h")
    hours = max([h for h in _vals(recs, "sim_hours") if np.isfinite(h)] or [1.0])

    fig, ax = plt.subplots(figsize=(7, 4))
    for x, lab, st in ((conv, "converged_h (|C1_true| < tol for the rest of the run)", "-"),
                       (bound, "physical bound bound_h (full differential authority)", "--")):
        ok = np.sort(x[np.isfinite(x)])
        if ok.size:
            ax.step(np.r_[0.0, ok, hours], np.r_[0.0, np.arange(1, ok.size + 1), ok.size] / n, st, where="post",
                    label=f"{lab}: {ok.size}/{n}")
    ax.set_xlabel("time [h]")
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0, 1.02)
    ax.set_xlim(0, hours)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"{camp.name}: convergence time CDF over {n} runs ({hours:g} h each)", fontsize=9)
    fig.tight_layout()
    names.append(_save(fig, out / FIG_CDF))

    c10 = np.abs(_vals(recs, "C1_true_m.initial"))
    fig, ax = plt.subplots(figsize=(7, 4))
    m = np.isfinite(conv)
    ax.plot(c10[m], conv[m], "o", ms=4, label="converged")
    ax.plot(c10[~m], np.full((~m).sum(), hours), "x", color="C3", label=f"not converged (at {hours:g} h)")
    mb = np.isfinite(bound)
    ax.plot(c10[mb], bound[mb], ".", color="0.5", ms=3, label="bound_h")
    _axis(ax, "|C1_true(0)| [m]", "converged_h [h]")
    ax.set_title(f"{camp.name}: convergence time vs initial drift", fontsize=9)
    fig.tight_layout()
    names.append(_save(fig, out / FIG_C1))

    xs: list[tuple[str, np.ndarray]] = []
    rho = _vals(recs, "density_kg_m3.mean")
    if np.isfinite(rho).sum() > 1 and np.nanmax(rho) > np.nanmin(rho):
        xs.append(("mean density [kg/m^3]", rho))
    for k in C.axis_columns(camp):
        v = _vals(recs, k)
        if np.isfinite(v).sum() > 1 and np.nanmax(v) > np.nanmin(v):
            xs.append((k, v))
    if xs:
        xs = xs[:6]
        fig, axs = plt.subplots(1, len(xs), figsize=(3.2 * len(xs) + 1, 3.6), squeeze=False)
        for ax, (lab, v) in zip(axs[0], xs):
            ax.plot(v[m], conv[m], "o", ms=3)
            ax.plot(v[~m], np.full((~m).sum(), hours), "x", color="C3")
            ax.set_xlabel(lab, fontsize=8)
            ax.grid(True, alpha=0.3)
        axs[0, 0].set_ylabel("converged_h [h] (x: not converged)")
        fig.suptitle(f"{camp.name}: convergence time vs the varied inputs", fontsize=9)
        fig.tight_layout()
        names.append(_save(fig, out / FIG_AXES))

    panels = [(k, lab) for k, lab in (("alpha_error_deg.sat{s}.p95", "alpha error p95 [deg]"),
                                      ("attitude_est_error_deg.sat{s}.p95", "EKF attitude error p95 [deg]"))
              if any(np.isfinite(_vals(recs, k.format(s=s))).any() for s in (1, 2))]
    if panels:
        fig, axs = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
        for ax, (k, lab) in zip(axs[0], panels):
            for s in (1, 2):
                v = _vals(recs, k.format(s=s))
                v = v[np.isfinite(v)]
                if v.size:
                    ax.hist(v, bins=max(5, min(30, v.size // 2)), alpha=0.6, label=f"sat {s} ({v.size} runs)")
            _axis(ax, lab, "runs")
        fig.suptitle(f"{camp.name}: per-run error percentiles", fontsize=9)
        fig.tight_layout()
        names.append(_save(fig, out / FIG_ERR))
    return names


def _f(v: Any, fmt: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return format(v, fmt) if math.isfinite(v) else "-"
    return str(v)


def write(out: Path, camp: C.Campaign, rows: Mapping[int, Mapping[str, Any]], stats: Mapping[str, Any]) -> Path:
    recs = [rows[i]["row"] for i in sorted(rows)]
    figs = figures(out, camp, recs)
    L = [f"# Campaign {camp.name}", ""]
    if stats["partial"]:
        L += [f"**Partial**: {stats['finished']} of {stats['runs']} runs finished "
              f"({'interrupted; ' if stats.get('interrupted') else ''}rerun the same command to resume).", ""]
    L += [f"Scenario `{camp.scenario_path}`, {stats['runs']} runs, master seed {camp.master_seed}"
          + (f", seeds {camp.first_seed} + run id" if camp.first_seed is not None else "")
          + (f", {camp.hours:g} h each" if camp.hours else "")
          + (f", attitude source {camp.attitude_source}" if camp.attitude_source else "")
          + (f", every run with `{' '.join(camp.sets)}`" if camp.sets else "") + ".", ""]
    if camp.axes:
        L += ["| axis | draw |", "| --- | --- |"]
        for a in camp.axes:
            d = (", ".join(f"{k} {v}" for k, v in a.params.items()) if not a.sweep
                 else "sweep " + ", ".join(C.toml_value(p) for p in a.points))
            L.append(f"| `{a.key}` | {a.kind if not a.sweep else ''} {d} |")
        L.append("")
    ch, cb = stats.get("converged_h"), stats.get("converged_over_bound")
    L += ["| statistic | value |", "| --- | --- |",
          f"| finished / ok / failed | {stats['finished']} / {stats['ok']} / {stats['failed']} |",
          f"| converged | {stats['converged']} ({_f(stats['converged_fraction'])} of finished runs) |"]
    if ch:
        L.append(f"| converged_h p5 / p50 / p95 / max [h] | {ch['p5']:.2f} / {ch['p50']:.2f} / {ch['p95']:.2f} / "
                 f"{ch['max']:.2f} |")
    if cb:
        L.append(f"| converged_h / bound_h p50 / p95 | {cb['p50']:.2f} / {cb['p95']:.2f} |")
    for k in ("alpha_error_deg.sat1.p95", "alpha_error_deg.sat2.p95", "attitude_est_error_deg.sat1.p95",
              "attitude_est_error_deg.sat2.p95"):
        if stats.get(k):
            L.append(f"| {k} median / max [deg] | {stats[k]['p50']:.2f} / {stats[k]['max']:.2f} |")
    L.append("")
    for name in figs:
        L += [f"![{name}]({name})", ""]
    if stats["failures"]:
        L += ["## Failed runs", "", "| run | seed | --set | error |", "| --- | --- | --- | --- |"]
        for fl in stats["failures"]:
            r = rows[fl["run_id"]]["row"]
            sets = " ".join(json.loads(r["overrides"])) or "-"
            err = str(fl["error"]).replace("|", "\\|").replace("\n", " ")
            L.append(f"| {fl['run_id']} | {fl['seed']} | `{sets}` | {err} |")
        L += ["", "Each alone:", "", "```"] + [fl["rerun"] for fl in stats["failures"]] + ["```", ""]
    if stats["not_converged"]:
        L += ["## Not converged", "", ", ".join(f"run {r['run_id']} (seed {r['seed']})"
                                                for r in stats["not_converged"]), ""]
    if stats.get("worst"):
        kept = set(stats.get("timeseries_kept", []))
        L += ["## Worst runs", "", "| run | seed | converged_h | timeseries |", "| --- | --- | --- | --- |"]
        for i in stats["worst"]:
            r = rows[i]["row"]
            L.append(f"| {i} | {r['seed']} | {_f(r.get('converged_h'))} | "
                     + (f"`timeseries/run_{i:06d}.csv.gz`" if i in kept else "not kept (an earlier invocation)") + " |")
        L.append("")
    L += ["Table: `runs.parquet` (one row per run, sorted by run id); statistics: `mc_summary.json`.", ""]
    path = out / "report.md"
    tmp = path.with_name(".report.md.tmp")
    tmp.write_text("\n".join(L), encoding="utf-8")
    tmp.replace(path)
    return path
