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
    "NRLMSIS (10 s update)": {"atmosphere": "nrlmsis"},
    "actuation_fraction 0.8 (two segments)": {"actuation_fraction": 0.8},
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
