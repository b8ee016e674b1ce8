"""What evaluating NRLMSIS only every msis_update_s costs: the plant's linear interpolation
(sim.atmosphere.MsisTrack: the model at the interval start and at the predicted interval end)
against the model evaluated at every 1 s sample, along one orbit of a 340 km, 51.6 deg circular
orbit; the zero-order hold it replaced is shown for comparison.

    .venv/bin/python -m sim.bench.atmosphere_interp [--intervals 10 30 60] [--f107 120] [--epoch ...]
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from sim import atmosphere, field, orbit
from sim import constants as c


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=float, nargs="+", default=[10.0, 30.0, 60.0])
    ap.add_argument("--f107", type=float, default=120.0)
    ap.add_argument("--ap", type=float, default=15.0)
    ap.add_argument("--epoch", default="2027-06-01T00:00:00")
    a = ap.parse_args()
    w0 = float(orbit.mean_motion(c.R_EARTH_M + 340e3))
    t = np.arange(0.0, 2 * math.pi / w0, 1.0)
    r, v = orbit.circular_state(340e3, math.radians(51.6), 0.0, w0 * t)
    m = atmosphere.Msis(a.epoch, field.gmst_rad(a.epoch), a.f107, a.f107, a.ap)
    exact = m.density(r, t)
    print(f"one orbit, F10.7 {a.f107:g}, Ap {a.ap:g}, {a.epoch}: rho {exact.min():.3e} .. {exact.max():.3e} kg/m^3 "
          f"(ratio {exact.max() / exact.min():.2f})")
    for dt in a.intervals:
        k = int(round(dt))
        interp = np.empty_like(exact)
        hold = np.empty_like(exact)
        for s in range(0, t.size, k):
            track = atmosphere.MsisTrack(m, dt)
            track.refresh(r[s:s + 1], v[s:s + 1], float(t[s]))
            seg = slice(s, min(s + k, t.size))
            interp[seg] = track.rho0 + (t[seg] - t[s]) / dt * (track.rho1 - track.rho0)
            hold[seg] = exact[s]
        ei = np.abs(interp / exact - 1.0)
        eh = np.abs(hold / exact - 1.0)
        print(f"interval {dt:4.0f} s: interpolation error max {100 * ei.max():.3f} %, mean {100 * ei.mean():.4f} %;"
              f" zero-order hold max {100 * eh.max():.2f} %, mean {100 * eh.mean():.3f} %")


if __name__ == "__main__":
    main()
