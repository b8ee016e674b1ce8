"""The flight code in the real environment, one truth option at a time: the validation table.

    .venv/bin/python -m sil.switches [--out out/switches] [--jobs 2] [--sources truth ekf] [--only NAME ...]

Runs paper.toml (12 h) with each environment switch alone, the paper's last combined row, and
real.toml (24 h), with the true attitude and with the onboard EKF, in parallel processes (inproc,
no figures), and prints a markdown table of what each run's summary.json says: whether the formation
was built (converged_h on the true drift), converged_h, the physical bound bound_h, the final measured
drift, and how far the nodes got (first FORMATION-mode time, EKF convergence). Each row is one
`python -m sil run` (the command is printed under the table).
"""
from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

PAPER = "sil/scenarios/paper.toml"
REAL = "sil/scenarios/real.toml"
_GMST = 'plant.earth_rot_angle0_rad="gmst"'

# name -> (scenario, --set items, what it switches on)
CASES: dict[str, tuple[str, tuple[str, ...], str]] = {
    "paper": (PAPER, (), "none (paper.toml: inclined dipole, rho 1e-11, axisymmetric drag, no J2)"),
    "igrf": (PAPER, ('plant.field_model="igrf"',), "IGRF-14 degree 13 truth field"),
    "igrf-onboard": (PAPER, ('plant.field_model="igrf"', "fsw.field_model=1"),
                     "IGRF-14 degree 13 truth field, onboard IGRF (field_model 1)"),
    "j2": (PAPER, ("plant.j2=true",), "J2 (J2-consistent launch)"),
    "msis120": (PAPER, ('plant.atmosphere="nrlmsis"', "plant.msis_f107_sfu=120.0", "plant.msis_f107a_sfu=120.0",
                        _GMST), "NRLMSIS 2.1, F10.7 = 120, Ap 15"),
    "msis70": (PAPER, ('plant.atmosphere="nrlmsis"', "plant.msis_f107_sfu=70.0", "plant.msis_f107a_sfu=70.0",
                       _GMST), "NRLMSIS 2.1, F10.7 = 70 (solar minimum)"),
    "corot": (PAPER, ("plant.corotating_atmosphere=true",), "co-rotating atmosphere"),
    "facet": (PAPER, ('plant.drag_model="facet"',), "facet box 10 x 10 x 34 cm (no torque: centred)"),
    "com": (PAPER, ("plant.com_offset_m=[0.0, 0.0, 0.01]",), "aerodynamic torque, centre of mass 1 cm off (paper law)"),
    "dipole": (PAPER, ("plant.residual_dipole_Am2=[0.0, 0.0, 5e-3]",), "residual dipole 5e-3 A m^2"),
    "magbias": (PAPER, ("plant.mag_bias_T=[1e-6, 1e-6, 1e-6]",), "magnetometer bias 1 uT per axis"),
    "magcal": (PAPER, ("plant.mag_scale_error=[0.01, -0.01, 0.005]", "plant.mag_misalignment_rad=[0.0087, 0.0, 0.0]"),
               "magnetometer scale errors 1 %, misalignment 0.5 deg"),
    "gnss": (PAPER, ("plant.gnss_sigma_m=5.0", "plant.gnss_sigma_m_s=0.05", "plant.gnss_corr_s=300.0",
                     "plant.rel_sigma_m=0.1", "plant.rel_sigma_m_s=0.001"),
             "GNSS 5 m / 5 cm/s, relative 0.1 m / 1 mm/s (300 s correlation)"),
    "combined": (PAPER, ('plant.field_model="igrf"', "plant.j2=true", 'plant.atmosphere="nrlmsis"',
                         "plant.msis_f107_sfu=120.0", "plant.msis_f107a_sfu=120.0", _GMST,
                         "plant.corotating_atmosphere=true"), "IGRF, J2, NRLMSIS (F10.7 120), co-rotating"),
    "combined-onboard": (PAPER, ('plant.field_model="igrf"', "plant.j2=true", 'plant.atmosphere="nrlmsis"',
                                 "plant.msis_f107_sfu=120.0", "plant.msis_f107a_sfu=120.0", _GMST,
                                 "plant.corotating_atmosphere=true", "fsw.field_model=1"),
                         "IGRF, J2, NRLMSIS (F10.7 120), co-rotating; onboard IGRF"),
    "dipole-states": (PAPER, ('plant.field_model="igrf"', "fsw.field_model=1",
                              "plant.residual_dipole_Am2=[0.0, 0.0, 5e-3]", "fsw.ekf_dist_model=1",
                              "fsw.ekf_sigma0_tau_Nm=1e-2"),
                      "IGRF, onboard IGRF, residual dipole 5e-3 A m^2; EKF residual-dipole state"),
    "com-states": (PAPER, ('plant.field_model="igrf"', "fsw.field_model=1", "plant.com_offset_m=[0.0, 0.0, 0.01]",
                           "fsw.ekf_dist_model=2", "fsw.ekf_sigma0_tau_Nm=1e-6", "fsw.ekf_q_tau_Nm2_s=1e-18"),
                   "IGRF, onboard IGRF, CoM 1 cm; EKF aerodynamic-torque state"),
    "real": (REAL, (), "real.toml (24 h): all of the above with the facet box, CoM offset, dipole, magnetometer "
                       "bias; onboard IGRF"),
    "real-dipole": (REAL, ("fsw.field_model=0",), "real.toml (24 h) with the onboard inclined dipole"),
}


def _run(name: str, source: str, out: Path) -> dict[str, Any]:
    from sil import runner  # noqa: PLC0415
    from sil import scenario as S  # noqa: PLC0415
    path, sets, _ = CASES[name]
    scn = S.load(path, sets=list(sets)).with_overrides(attitude_source=source)
    d = out / f"{name}-{source}"
    try:
        return runner.run(scn, d, "inproc", progress=False, figures=False, force=True).summary
    except runner.RunFailed as e:
        return {"status": "failed", "error": str(e)}


def _fmt(v: Any, f: str = ".2f") -> str:
    return "-" if v is None else format(v, f)


def _row(name: str, source: str, s: dict[str, Any]) -> str:
    if s.get("status") != "ok":
        return f"| {name} | {source} | run failed: {s.get('error')} | | | | |"
    built = "yes" if s.get("converged_h") is not None else "**no**"
    form = s.get("formation_mode_from_h") or {}
    fm = "/".join(_fmt(form.get(k), ".1f") for k in ("sat1", "sat2"))
    ekf = _fmt(s.get("ekf_converged_h"), ".2f") if source == "ekf" else ""
    d = s.get("drift") or {}
    return (f"| {name} | {source} | {built} | {_fmt(s.get('converged_h'))} | {_fmt(s.get('bound_h'))} | "
            f"{_fmt(d.get('final_m_per_orbit'), '+.1f')} | {_fmt((s.get('C1_true_m') or {}).get('final'), '+.2f')} | "
            f"{fm} | {ekf} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/switches"))
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--sources", nargs="+", default=["truth", "ekf"], choices=["truth", "ekf"])
    ap.add_argument("--only", nargs="+", choices=sorted(CASES), help="run only these cases")
    a = ap.parse_args()
    names = a.only or list(CASES)
    jobs = [(n, src) for n in names for src in a.sources]
    with ProcessPoolExecutor(max_workers=a.jobs) as ex:
        futs = {job: ex.submit(_run, *job, a.out) for job in jobs}
        res = {job: f.result() for job, f in futs.items()}
    print("| case | attitude | built | converged_h | bound_h | final drift [m/orbit] | C1_true final [m] | "
          "FORMATION from [h] sat1/sat2 | EKF converged [h] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for job in jobs:
        print(_row(*job, res[job]))
    print()
    for n in names:
        path, sets, what = CASES[n]
        opts = " ".join(f"--set '{x}'" for x in sets)
        print(f"- {n}: {what}: `python -m sil run {path} --out DIR --attitude-source SOURCE {opts}`".rstrip())


if __name__ == "__main__":
    main()
