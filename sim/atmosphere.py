"""Atmospheric density models (kg/m^3).

- constant: Table 1, 1e-11 kg/m^3 (the paper's orbit-average at 340 km, GOST).
- exponential: rho = rho_ref exp(-(h - h_ref)/H) with h = |r| - R_E (spherical
  Earth); defaults rho_ref = 1e-11 at h_ref = 340 km and H = 53.3 km (the scale
  height of the exponential table of Vallado, "Fundamentals of Astrodynamics",
  for 300-350 km). Evaluated only inside the compiled kernel (density), at every RK4 stage.
- nrlmsis: NRLMSIS 2.x (2.1 default, 2.0) through pymsis with F10.7, F10.7a and Ap
  passed explicitly (pymsis would otherwise look up historical indices, possibly over
  the network). Geodetic position from ECEF (WGS-84), date = epoch + t, so the
  day/night bulge sits at the right local time when the plant's Earth rotation angle
  is the epoch's GMST (its default). The plant evaluates it every msis_update_s at
  each satellite's position and at the position it predicts for the end of the
  interval, and interpolates linearly in between (MsisTrack); one pymsis call
  costs ~50 us.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import constants as c
from sim import field

Array = NDArray[np.float64]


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


def days_spanned(epoch_utc: str, duration_s: float) -> int:
    """UTC days (rows of a daily index history) that [epoch, epoch + duration] touches."""
    ep = np.datetime64(field.parse_epoch(epoch_utc).replace(tzinfo=None), "us")
    sod = float((ep - ep.astype("datetime64[D]")) / np.timedelta64(1, "s"))
    return int(math.floor((sod + float(duration_s)) / 86400.0)) + 1


class Msis:
    """NRLMSIS 2.1 density at ECI positions.

    Space-weather indices: fixed for the run (f107_sfu, f107a_sfu, ap), or daily rows
    (f107 of the previous day, 81-day centred mean, daily Ap) for the UTC days from the epoch's
    day on (daily); a time beyond the last row is an error naming the key."""

    def __init__(self, epoch_utc: str, theta0_rad: float, f107_sfu: float, f107a_sfu: float, ap: float,
                 version: float = 2.1, daily: ArrayLike | None = None) -> None:
        import pymsis  # local import: only this option needs it

        self._pymsis = pymsis
        self.version = float(version)
        self.epoch = np.datetime64(field.parse_epoch(epoch_utc).replace(tzinfo=None), "us")
        self._sod_s = float((self.epoch - self.epoch.astype("datetime64[D]")) / np.timedelta64(1, "s"))
        self.theta0_rad = theta0_rad
        self.f107 = float(f107_sfu)
        self.f107a = float(f107a_sfu)
        self.ap = float(ap)
        d = np.zeros((0, 3)) if daily is None else np.asarray(daily, dtype=float).reshape(-1, 3)
        self.daily: Array | None = d if d.shape[0] else None

    def indices(self, t_s: Array) -> tuple[Array, Array, Array]:
        """(f107, f107a, ap) per time (s after the epoch)."""
        t = np.asarray(t_s, dtype=float)
        if self.daily is None:
            return np.full(t.shape, self.f107), np.full(t.shape, self.f107a), np.full(t.shape, self.ap)
        day = np.floor((self._sod_s + t) / 86400.0).astype(np.int64)
        if day.size and (int(day.max()) >= self.daily.shape[0] or int(day.min()) < 0):
            raise ValueError(f"msis_daily: {self.daily.shape[0]} daily rows from the epoch's day, but the run "
                             f"reached UTC day {int(day.max())} after it (t = {float(t.max()):.0f} s)")
        row = self.daily[day]
        return row[..., 0], row[..., 1], row[..., 2]

    def density(self, r_eci_m: ArrayLike, t_s: ArrayLike) -> Array:
        """Mass density (kg/m^3) at ECI positions (n, 3) and times t_s (scalar or (n,), s after the epoch)."""
        r = np.atleast_2d(np.asarray(r_eci_m, dtype=float))
        n = r.shape[0]
        t = np.broadcast_to(np.asarray(t_s, dtype=float), (n,))
        lat, lon, h = ecef_to_geodetic(field.eci_to_ecef(r, t, self.theta0_rad))
        dates = self.epoch + np.round(t * 1e6).astype(np.int64).astype("timedelta64[us]")
        kw = {} if self.version == 2.1 else {"version": self.version}
        f107, f107a, ap = self.indices(t)
        out = self._pymsis.calculate(dates, np.degrees(lon), np.degrees(lat), h / 1e3,
                                     f107s=f107, f107as=f107a,
                                     aps=np.repeat(ap[:, None], 7, axis=1), **kw)
        return np.asarray(out[..., self._pymsis.Variable.MASS_DENSITY], dtype=float).reshape(n)


def predict_position(r_eci_m: Array, v_eci_m_s: Array, dt_s: float) -> Array:
    """Where each satellite will be after dt_s: its position turned in its orbit plane at the
    instantaneous angular rate h/r^2, with the radius changed at its radial rate.

    Exact for a circular orbit; for the near-circular orbits here (e ~ 1e-3) the error over
    a minute is tens of metres, i.e. < 0.1 % of density at a 50 km scale height."""
    r = np.linalg.norm(r_eci_m, axis=-1, keepdims=True)
    rhat = r_eci_m / r
    h = np.cross(r_eci_m, v_eci_m_s)
    hn = np.linalg.norm(h, axis=-1, keepdims=True)
    that = np.cross(h / hn, rhat)
    th = hn / r ** 2 * dt_s
    rdot = np.sum(rhat * v_eci_m_s, axis=-1, keepdims=True)
    return (r + rdot * dt_s) * (np.cos(th) * rhat + np.sin(th) * that)


class MsisTrack:
    """NRLMSIS density along the satellites' tracks, evaluated every interval_s and interpolated.

    At the start of each interval the model is evaluated at the satellites' positions and at the
    positions predict_position() gives for the interval's end; in between, the density is the
    straight line through the two (error measured by sim.bench.atmosphere_hold)."""

    def __init__(self, msis: Msis, interval_s: float) -> None:
        self.msis = msis
        self.interval_s = float(interval_s)
        self.t0_s = 0.0
        self.t1_s = -1.0
        self.rho0: Array = np.zeros(0)
        self.rho1: Array = np.zeros(0)

    def refresh(self, r_eci_m: Array, v_eci_m_s: Array, t_s: float) -> None:
        n = r_eci_m.shape[0]
        r_end = predict_position(r_eci_m, v_eci_m_s, self.interval_s)
        t = np.concatenate([np.full(n, t_s), np.full(n, t_s + self.interval_s)])
        rho = self.msis.density(np.concatenate([r_eci_m, r_end]), t)
        self.t0_s, self.t1_s = t_s, t_s + self.interval_s
        self.rho0, self.rho1 = rho[:n], rho[n:]

    def due(self, t_s: float) -> bool:
        return t_s >= self.t1_s - 1e-9 * self.interval_s

    def at(self, t_s: float) -> Array:
        w = (t_s - self.t0_s) / self.interval_s
        return self.rho0 + w * (self.rho1 - self.rho0)

