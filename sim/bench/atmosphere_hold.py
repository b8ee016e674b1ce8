"""How much NRLMSIS density changes along a 340 km, 51.6 deg orbit between two samples of the
plant's zero-order hold (msis_update_s), for F10.7 = F10.7a = 150, Ap = 15 (the defaults).

    .venv/bin/python -m sim.bench.atmosphere_hold [--hold 10]
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from sim import atmosphere, field, orbit


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hold", type=float, default=10.0, help="hold interval, s")
    a = ap.parse_args()
    epoch = "2025-01-01T00:00:00"
    w0 = float(orbit.mean_motion(6378137.0 + 340e3))
    t = np.arange(0.0, 2 * math.pi / w0, a.hold)
    r, _ = orbit.circular_state(340e3, math.radians(51.6), 0.0, w0 * t)
    m = atmosphere.Msis(epoch, field.gmst_rad(epoch), 150.0, 150.0, 15.0)
    rho = np.array([m.density(r[i], t[i])[0] for i in range(t.size)])
    step = np.abs(np.diff(rho)) / rho[:-1]
    print(f"one orbit: rho {rho.min():.3e} .. {rho.max():.3e} kg/m^3 (ratio {rho.max() / rho.min():.2f}); "
          f"change over {a.hold:g} s: max {100 * step.max():.2f} %, mean {100 * step.mean():.2f} %")


if __name__ == "__main__":
    main()
