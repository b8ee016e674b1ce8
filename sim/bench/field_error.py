"""Inclined / direct dipole against IGRF-14 (degree 13) at 340 km: the figures quoted in
docs/sim.md and tests/py/test_sim_field.py.

    .venv/bin/python -m sim.bench.field_error

Along a 51.6 deg circular orbit for 12 h (20 s samples, Earth rotating) and over the
whole 340 km sphere (40,000 uniform points, ECEF).
"""
from __future__ import annotations

import math
import time

import numpy as np

from sim import constants as c
from sim import field, orbit


def stats(b: np.ndarray, ref: np.ndarray) -> str:
    cosang = np.sum(b * ref, axis=1) / np.linalg.norm(b, axis=1) / np.linalg.norm(ref, axis=1)
    ang = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
    mag = np.linalg.norm(b, axis=1) / np.linalg.norm(ref, axis=1) - 1
    return (f"direction rms {np.sqrt(np.mean(ang ** 2)):5.1f} deg, max {ang.max():5.1f} deg; "
            f"magnitude rms {100 * np.sqrt(np.mean(mag ** 2)):4.1f} %, max {100 * np.abs(mag).max():4.1f} %")


def main() -> None:
    co = field.igrf_coefficients("2025-01-01T00:00:00")
    r340 = c.R_EARTH_M + 340e3
    t = np.arange(0.0, 43200.0, 20.0)
    r, _ = orbit.circular_state(340e3, math.radians(51.6), 0.3, float(orbit.mean_motion(r340)) * t)
    bi = field.igrf_eci(r, t, co, 0.7)
    print("orbit 51.6 deg, 12 h, ECI:")
    print("  inclined dipole        ", stats(field.inclined_dipole_eci(r, t, 0.7), bi))
    print("  ... Earth turned -theta", stats(field.inclined_dipole_eci(r, -t, 0.7), bi))
    print("  ... Earth not turning  ", stats(field.inclined_dipole_eci(r, 0 * t, 0.7), bi))
    print("  direct dipole (14)     ", stats(field.direct_dipole_eci(r), bi))
    u = np.random.default_rng(1).standard_normal((40000, 3))
    rs = u / np.linalg.norm(u, axis=1, keepdims=True) * r340
    bs = field.igrf_ecef(rs, co)
    print("whole 340 km sphere:")
    print("  inclined dipole        ", stats(field.dipole(rs, field.DIPOLE_G_ECEF_T), bs))
    co2 = field.igrf_coefficients("2025-01-02T00:00:00")
    sv = np.linalg.norm(field.igrf_ecef(rs[:2000], co2) - bs[:2000], axis=1).max()
    print(f"IGRF-14 secular variation over one day at 340 km: max {sv * 1e9:.2f} nT")
    t0 = time.perf_counter()
    for _ in range(20):
        field.ppigrf_ecef(rs[:2], co.date)
    t_pp = (time.perf_counter() - t0) / 20
    G, H = co.kernel_arrays()
    from sim import _kernels as k
    k.sh_field_ecef(rs[0, 0], rs[0, 1], rs[0, 2], G, H, c.IGRF_R_REF_M)
    t0 = time.perf_counter()
    for i in range(20000):
        k.sh_field_ecef(rs[i, 0], rs[i, 1], rs[i, 2], G, H, c.IGRF_R_REF_M)
    t_k = (time.perf_counter() - t0) / 20000
    print(f"cost: ppigrf.igrf_gc {t_pp * 1e3:.1f} ms per call (2 points); compiled degree-13 synthesis "
          f"{t_k * 1e6:.2f} us per point (called from Python; less inside the kernel)")


if __name__ == "__main__":
    main()
