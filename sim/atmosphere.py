"""Atmospheric density models (kg/m^3).

- constant: Table 1, 1e-11 kg/m^3 (the paper's orbit-average at 340 km, GOST).
- exponential: rho = rho_ref exp(-(h - h_ref)/H) with h = |r| - R_E (spherical
  Earth); defaults rho_ref = 1e-11 at h_ref = 340 km and H = 53.3 km (the scale
  height of the exponential table of Vallado, "Fundamentals of Astrodynamics",
  for 300-350 km). Evaluated inside the compiled kernel at every RK4 stage.
- nrlmsis: NRLMSIS 2.1 through pymsis with F10.7, F10.7a and Ap passed
  explicitly (pymsis would otherwise look up historical indices, possibly over
  the network). Geodetic position from ECEF (WGS-84). The plant samples it at
  each satellite every msis_update_s and holds the value (zero-order hold);
  one pymsis call costs ~50 us for two points.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import constants as c
from sim import field

Array = NDArray[np.float64]


def exponential(altitude_m: ArrayLike, rho_ref_kg_m3: float = c.PAPER_DENSITY_KG_M3,
                h_ref_m: float = c.PAPER_ALTITUDE_M, scale_height_m: float = 53.3e3) -> Array:
    return rho_ref_kg_m3 * np.exp(-(np.asarray(altitude_m, dtype=float) - h_ref_m) / scale_height_m)


def ecef_to_geodetic(r_ecef_m: ArrayLike) -> tuple[Array, Array, Array]:
    """WGS-84 geodetic latitude (rad), longitude (rad), height (m); Bowring's iteration."""
    r = np.asarray(r_ecef_m, dtype=float)
    a = c.R_EARTH_M
    f = c.WGS84_F
    e2 = f * (2.0 - f)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - e2))
    for _ in range(5):
        n = a / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
        h = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1.0 - e2 * n / (n + h)))
    n = a / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    h = p / np.cos(lat) - n
    return lat, lon, h


class Msis:
    """NRLMSIS 2.1 density at ECI positions; space-weather indices fixed for the run."""

    def __init__(self, epoch_utc: str, theta0_rad: float, f107_sfu: float, f107a_sfu: float, ap: float) -> None:
        import pymsis  # local import: only this option needs it

        self._pymsis = pymsis
        self.epoch = np.datetime64(field.parse_epoch(epoch_utc).replace(tzinfo=None), "us")
        self.theta0_rad = theta0_rad
        self.f107 = float(f107_sfu)
        self.f107a = float(f107a_sfu)
        self.ap = float(ap)

    def density(self, r_eci_m: ArrayLike, t_s: float) -> Array:
        r = np.atleast_2d(np.asarray(r_eci_m, dtype=float))
        n = r.shape[0]
        lat, lon, h = ecef_to_geodetic(field.eci_to_ecef(r, t_s, self.theta0_rad))
        date = self.epoch + np.timedelta64(int(round(t_s * 1e6)), "us")
        out = self._pymsis.calculate(np.full(n, date), np.degrees(lon), np.degrees(lat), h / 1e3,
                                     f107s=np.full(n, self.f107), f107as=np.full(n, self.f107a),
                                     aps=np.full((n, 7), self.ap))
        return np.asarray(out[..., self._pymsis.Variable.MASS_DENSITY], dtype=float).reshape(n)

