"""Figures of one run, drawn from the files of its results folder only.

fig4_free_motion.png      free relative motion in Oxz (same launch, no control)    paper Fig. 4
fig5_controlled_xz.png    controlled relative motion in Oxz                         paper Fig. 5
fig6_c1.png               drift constant C1 over time (linear, curvilinear, true)   paper Fig. 6
fig7_alpha.png            required and actual angle to the airflow, both sats       paper Fig. 7
fig8_dipole_sat2.png      dipole moment of satellite 2                              paper Fig. 8
fig_att_est_error.png     per-axis attitude-estimation error with 3-sigma (EKF runs only)
fig_environment.png       true density at each satellite and the differential acceleration available
fig_swarm_slots.png       swarm runs: along-track offset of every satellite from the swarm mean, with its slot
fig_swarm_drift.png       swarm runs: drift of each satellite relative to the mean (m per orbit)
fig_swarm_modes.png       swarm runs: attitude mode of each satellite over time (a strip each)
fig_swarm_pearls.png      swarm runs: the final "string of pearls" (along-track, radial) with the slots
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sil import results as R  # noqa: E402

FIGURES = ("fig4_free_motion.png", "fig5_controlled_xz.png", "fig6_c1.png", "fig7_alpha.png",
           "fig8_dipole_sat2.png")
EKF_FIGURE = "fig_att_est_error.png"
ENV_FIGURE = "fig_environment.png"
SWARM_FIGURES = ("fig_swarm_slots.png", "fig_swarm_drift.png", "fig_swarm_modes.png", "fig_swarm_pearls.png")


def _has(ts: dict[str, np.ndarray], name: str) -> bool:
    return name in ts and bool(np.any(np.isfinite(ts[name])))


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _finish(fig: Any, ax: Any, path: Path, xlabel: str, ylabel: str, title: str,
            legend: dict[str, Any] | None = None) -> Path:
    """Label, grid, (legend) and title one axis; lay the figure out and save it."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend is not None:
        ax.legend(**legend)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def _title(summary: dict[str, Any], what: str) -> str:
    return (f"{what}\n{summary.get('scenario', '?')} seed {summary.get('seed', '?')}, "
            f"{summary.get('transport', '?')}, attitude {summary.get('attitude_source', '?')}")


def _xz(ax: Any, t_h: np.ndarray, x: np.ndarray, z: np.ndarray) -> None:
    ax.plot(x, z, lw=0.8)
    ax.plot(x[:1], z[:1], "go", label="start")
    ax.plot(x[-1:], z[-1:], "rs", label=f"end ({t_h[-1]:.1f} h)")
    ax.set_xlabel("x (along-track) [m]")
    ax.set_ylabel("z (radial) [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def draw_all(out_dir: Path) -> list[Path]:
    """Draw every figure whose data is in out_dir; returns the paths written."""
    out_dir = Path(out_dir)
    ts = R.read_csv(out_dir / "timeseries.csv")
    summary = R.read_json(out_dir / "summary.json") if (out_dir / "summary.json").exists() else {}
    t_h = ts["t_s"] / 3600.0
    written: list[Path] = []

    free_path = out_dir / "free_motion.csv"
    if free_path.exists():
        fr = R.read_csv(free_path)
        fig, ax = plt.subplots(figsize=(7, 5))
        _xz(ax, fr["t_s"] / 3600.0, fr["x_m"], fr["z_m"])
        ax.set_title(_title(summary, f"Free relative motion (no control), C1 = {fr['C1_m'][0]:.2f} m"), fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, out_dir / FIGURES[0]))

    fig, ax = plt.subplots(figsize=(7, 5))
    _xz(ax, t_h, ts["x_m"], ts["z_m"])
    ax.set_title(_title(summary, "Controlled relative motion"), fontsize=9)
    fig.tight_layout()
    written.append(_save(fig, out_dir / FIGURES[1]))

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t_h, ts["C1_m"], lw=1.0, label="C1 linear (truth, the paper's)")
    if _has(ts, "C1_true_m"):
        ax.plot(t_h, ts["C1_true_m"], lw=1.0, label="C1 true: -drift/(6 pi), mean elements")
        ax.plot(t_h, ts["C1_curv_m"], lw=0.6, ls=":", label="C1 curvilinear")
    for s in (1, 2):
        if np.any(np.isfinite(ts[f"C1_fsw{s}_m"])):
            ax.plot(t_h, ts[f"C1_fsw{s}_m"], lw=0.6, alpha=0.6, label=f"C1 onboard, sat {s}")
    tol = summary.get("C1_tol_m")
    if tol:
        ax.axhspan(-tol, tol, color="g", alpha=0.1, label=f"|C1| < {tol:g} m")
    conv = summary.get("converged_h")
    if conv is not None:
        ax.axvline(conv, color="g", ls="--", lw=0.8, label=f"converged {conv:.2f} h")
    bound = summary.get("bound_h")
    if bound is not None:
        ax.axvline(bound, color="k", ls=":", lw=0.8, label=f"physical bound {bound:.2f} h")
    written.append(_finish(fig, ax, out_dir / FIGURES[2], "t [h]", "C1 [m]",
                           _title(summary, "Relative drift C1 = xdot/omega + 2z"), {"fontsize": 8}))

    fig, axs = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for s, ax in zip((1, 2), axs):
        ax.plot(t_h, ts[f"alpha{s}_deg"], lw=0.6, label="actual (truth)")
        ax.plot(t_h, ts[f"alpha{s}_req_deg"], lw=1.2, label="required")
        ae = summary.get("alpha_error_deg", {}).get(f"sat{s}", {})
        extra = f"  |error| p50 {ae['p50']:.1f}, p95 {ae['p95']:.1f} deg" if ae.get("p50") is not None else ""
        ax.set_ylabel(f"alpha{s} [deg]")
        ax.set_ylim(-5, 95)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
        ax.set_title(f"satellite {s}{extra}", fontsize=9)
    axs[-1].set_xlabel("t [h]")
    fig.suptitle(_title(summary, "Angle between airflow and long axis"), fontsize=9)
    fig.tight_layout()
    written.append(_save(fig, out_dir / FIGURES[3]))

    fig, ax = plt.subplots(figsize=(8, 4))
    for c, name in zip("xyz", ("m2x_Am2", "m2y_Am2", "m2z_Am2")):
        ax.plot(t_h, ts[name], lw=0.5, label=f"m{c}")
    written.append(_finish(fig, ax, out_dir / FIGURES[4], "t [h]", "dipole [A m^2]",
                           _title(summary, "Magnetorquer dipole, satellite 2"), {"fontsize": 8}))

    if _has(ts, "rho1_kg_m3"):
        fig, axs = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        for s in (1, 2):
            axs[0].plot(t_h, ts[f"rho{s}_kg_m3"], lw=0.6, label=f"satellite {s}")
        axs[0].set_ylabel("density [kg/m^3]")
        axs[0].legend(fontsize=8)
        axs[0].set_title(str(summary.get("environment", {}).get("density", "")), fontsize=8)
        axs[1].plot(t_h, ts["u_avail_m_s2"] * 1e6, lw=0.6)
        axs[1].set_ylabel("u available [um/s^2]")
        axs[1].set_xlabel("t [h]")
        for ax in axs:
            ax.grid(True, alpha=0.3)
        fig.suptitle(_title(summary, "True density and differential acceleration available"), fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, out_dir / ENV_FIGURE))

    if summary.get("attitude_source") == "ekf" or np.any(ts["ekf_status1"][np.isfinite(ts["ekf_status1"])] > 0):
        fig, axs = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
        for col, s in enumerate((1, 2)):
            three = 3.0 * ts[f"ekf_sigma{s}_deg"]
            for r, c in enumerate("xyz"):
                ax = axs[r, col]
                ax.plot(t_h, ts[f"att_err{s}_{c}_deg"], lw=0.5, label=f"error {c}")
                ax.plot(t_h, three, "r", lw=0.6, label="+/-3 sigma (max axis)")
                ax.plot(t_h, -three, "r", lw=0.6)
                ax.set_ylim(-30, 30)
                ax.grid(True, alpha=0.3)
                ax.set_ylabel(f"{c} [deg]")
                if r == 0:
                    st = summary.get("attitude_est_error_deg", {}).get(f"sat{s}", {})
                    extra = f" |err| p50 {st['p50']:.2f}, p95 {st['p95']:.2f} deg" if st.get("p50") is not None else ""
                    ax.set_title(f"satellite {s}{extra}", fontsize=9)
                    ax.legend(fontsize=7, loc="upper right")
            axs[-1, col].set_xlabel("t [h]")
        fig.suptitle(_title(summary, "EKF attitude error (estimate vs truth, body axes)"), fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, out_dir / EKF_FIGURE))
    if _has(ts, "dx1_m"):
        written += draw_swarm(out_dir, ts, summary)
    return written


def draw_swarm(out_dir: Path, ts: dict[str, np.ndarray], summary: dict[str, Any]) -> list[Path]:
    """The swarm's four figures (module docstring)."""
    n = R.n_sats_of(ts)
    t_h = ts["t_s"] / 3600.0
    sw = summary.get("swarm", {})
    out: list[Path] = []
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(n, 2)))
    fig, ax = plt.subplots(figsize=(9, 5.5))
    for i in range(1, n + 1):
        ax.plot(t_h, ts[f"dx{i}_m"] / 1e3, lw=0.8, color=colours[i - 1], label=f"sat {i}")
        ax.axhline(np.nanmax(ts[f"slot{i}_m"]) / 1e3, color=colours[i - 1], lw=0.5, ls=":")
    if sw.get("bound_h") is not None:
        ax.axvline(sw["bound_h"], color="k", ls="--", lw=0.8, label=f"bound_h {sw['bound_h']:.1f} h")
    if sw.get("all_reached_h") is not None:
        ax.axvline(sw["all_reached_h"], color="g", ls="--", lw=0.8, label=f"all in slot {sw['all_reached_h']:.1f} h")
    out.append(_finish(fig, ax, out_dir / SWARM_FIGURES[0], "t [h]", "along-track offset from the swarm mean [km]",
                       _title(summary, "Along-track offsets (truth) and slots (dotted)"),
                       {"fontsize": 7, "ncol": 2, "loc": "upper left"}))

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i in range(1, n + 1):
        ax.plot(t_h, -6.0 * np.pi * ts[f"c1s{i}_m"], lw=0.7, color=colours[i - 1], label=f"sat {i}")
    tol = sw.get("drift_tol_m_per_orbit")
    if tol is not None:
        ax.axhspan(-tol, tol, color="g", alpha=0.15, label=f"+-{tol:g} m/orbit")
    out.append(_finish(fig, ax, out_dir / SWARM_FIGURES[1], "t [h]", "drift relative to the mean [m per orbit]",
                       _title(summary, "Drift of each satellite (-6 pi C1, truth)"),
                       {"fontsize": 7, "ncol": 2, "loc": "upper right"}))

    fig, ax = plt.subplots(figsize=(9, 0.35 * n + 1.5))
    modes = np.vstack([ts[f"mode{i}"] for i in range(1, n + 1)])
    im = ax.imshow(modes, aspect="auto", interpolation="nearest", cmap="viridis", vmin=0, vmax=3,
                   extent=(t_h[0], t_h[-1], n + 0.5, 0.5))
    cb = fig.colorbar(im, ax=ax, ticks=[0, 1, 2, 3])
    cb.ax.set_yticklabels(["SAFE", "DETUMBLE", "ACQUIRE", "FORMATION"], fontsize=7)
    ax.set_yticks(range(1, n + 1))
    ax.set_xlabel("t [h]")
    ax.set_ylabel("satellite")
    ax.set_title(_title(summary, "Attitude mode of each satellite"), fontsize=9)
    fig.tight_layout()
    out.append(_save(fig, out_dir / SWARM_FIGURES[2]))

    fig, ax = plt.subplots(figsize=(9, 3.5))
    last = np.flatnonzero(np.isfinite(ts["dx1_m"]))[-1]
    for i in range(1, n + 1):
        ax.plot(ts[f"slot{i}_m"][last] / 1e3, 0.0, "|", color="k", ms=14)
        ax.plot(ts[f"dx{i}_m"][last] / 1e3, 2.0 * ts[f"c1s{i}_m"][last], "o", color=colours[i - 1], ms=8)
        ax.annotate(str(i), (ts[f"dx{i}_m"][last] / 1e3, 2.0 * ts[f"c1s{i}_m"][last]), fontsize=7,
                    xytext=(0, 7), textcoords="offset points", ha="center")
    out.append(_finish(fig, ax, out_dir / SWARM_FIGURES[3], "along-track offset from the swarm mean [km]",
                       "mean radial offset 2 C1 [m]",
                       _title(summary, f"String of pearls at t = {t_h[last]:.1f} h (slots: bars)")))
    return out


def mc_histogram(conv_h: np.ndarray, n_runs: int, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(7, 4))
    ok = conv_h[np.isfinite(conv_h)]
    if ok.size:
        ax.hist(ok, bins=max(5, min(30, ok.size // 2)), color="C0", edgecolor="k")
    return _finish(fig, ax, path, "convergence time [h]", "runs", f"{title}\n{ok.size}/{n_runs} runs converged")
