"""Attitude propagation benchmark (issue 3): one satellite's attitude with gravity
gradient and the inclined-dipole field, no control, for 1 h at 0.1 s steps, then
the same for a batch of 100 satellites. The orbit (two-body) is integrated with
the attitude in the same RK4 step, as in the plant. The batch runs twice: serially
(sim._kernels.propagate, as the plant does) and with the rows spread over the CPU cores
(sim._kernels.propagate_batch, bit-identical results).

    .venv/bin/python -m sim.bench.attitude_bench [--repeat N]

Prints wall time and real-time factor (simulated / wall). The first call compiles
(or loads the numba cache); it is timed separately and excluded.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from sim import _kernels as k
from sim import attitude as att
from sim import orbit
from sim.plant import PlantConfig, kernel_params

HOUR_S = 3600.0
DT_S = 0.1


def initial_states(n: int, rng: np.random.Generator) -> np.ndarray:
    r, v = orbit.circular_state(340e3, math.radians(51.6), 0.0, rng.uniform(0, 2 * math.pi, n))
    X = np.zeros((n, k.N_STATE))
    X[:, 0:3] = r
    X[:, 3:6] = v
    X[:, 6:10] = att.random_quaternion(rng, n)
    X[:, 10:13] = math.radians(1.0)
    return X


def run(n: int, repeat: int, parallel: bool = False) -> tuple[float, float]:
    P, G, H = kernel_params(PlantConfig(drag=False, gravity_gradient=True, field_model="inclined_dipole"))
    zeros = np.zeros((n, 3))
    rho = np.zeros(n)
    steps = int(round(HOUR_S / DT_S))
    prop = k.propagate_batch if parallel else k.propagate
    t0 = time.perf_counter()
    prop(initial_states(n, np.random.default_rng(0)), 0.0, DT_S, 1, zeros, zeros, rho, P, G, H)
    first = time.perf_counter() - t0
    best = math.inf
    for _ in range(repeat):
        X = initial_states(n, np.random.default_rng(0))
        t0 = time.perf_counter()
        prop(X, 0.0, DT_S, steps, zeros, zeros, rho, P, G, H)
        best = min(best, time.perf_counter() - t0)
        assert np.all(np.isfinite(X))
    return best, first


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed repetitions; the best is reported")
    args = ap.parse_args()
    for n, par in ((1, False), (100, False), (100, True)):
        wall, first = run(n, args.repeat, par)
        mode = "parallel" if par else "serial  "
        print(f"{n:3d} satellite(s) {mode}, 1 h at {DT_S} s ({int(HOUR_S / DT_S)} RK4 steps): wall {wall:.4f} s, "
              f"real-time factor {HOUR_S / wall:,.0f}, per satellite {wall / n * 1e3:.2f} ms "
              f"(first call incl. compile/cache load {first:.2f} s)")


if __name__ == "__main__":
    main()
