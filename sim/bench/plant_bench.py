"""Per-step cost of the composed FormationPlant as the SIL loop uses it:
one sensors() + one step(dipoles, 1.0 s) pair, n = 2, for each field/atmosphere option.

    .venv/bin/python -m sim.bench.plant_bench [--steps N]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from sim.plant import FormationPlant, PlantConfig

CASES = {
    "default (inclined dipole, constant rho)": {},
    "paper disturbance const_gaussian": {"disturbance": "const_gaussian"},
    "J2 + exponential atmosphere": {"j2": True, "atmosphere": "exponential"},
    "IGRF degree 13": {"field_model": "igrf"},
    "NRLMSIS (10 s interpolation)": {"atmosphere": "nrlmsis"},
    "actuation_fraction 0.8 (two segments)": {"actuation_fraction": 0.8},
    "facet box + aerodynamic torque": {"drag_model": "facet", "com_offset_m": (0.0, 0.0, 0.01)},
    "GNSS + relative-navigation errors": {"gnss_sigma_m": 5.0, "gnss_sigma_m_s": 0.05, "gnss_corr_s": 300.0,
                                          "rel_sigma_m": 0.1, "rel_sigma_m_s": 1e-3},
    "real.toml plant (all of the above but GNSS)": {
        "drag_model": "facet", "com_offset_m": (0.0, 0.0, 0.01), "residual_dipole_Am2": (0.0, 0.0, 5e-3),
        "field_model": "igrf", "atmosphere": "nrlmsis", "msis_f107_sfu": 120.0, "msis_f107a_sfu": 120.0,
        "corotating_atmosphere": True, "j2": True, "epoch_utc": "2027-06-01T00:00:00",
        "mag_bias_T": (1e-6, 1e-6, 1e-6)},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args()
    for name, kw in CASES.items():
        plant = FormationPlant(PlantConfig(**kw), np.random.default_rng(0))
        cmd = np.random.default_rng(1).uniform(-0.3, 0.3, (args.steps, 2, 3))
        for i in range(50):                      # warm-up (compile / cache load)
            plant.sensors()
            plant.step(cmd[i], 1.0)
        t0 = time.perf_counter()
        for i in range(args.steps):
            plant.sensors()
            plant.step(cmd[i], 1.0)
        per = (time.perf_counter() - t0) / args.steps
        print(f"{name:42s} {per * 1e6:7.1f} us per sensors()+step() pair -> 12 h (43200 steps) in "
              f"{per * 43200:5.2f} s")


if __name__ == "__main__":
    main()
