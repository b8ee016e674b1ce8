"""Geomagnetic field models: direct dipole (14), inclined dipole, IGRF.

Frames: ECI (z = Earth axis); ECEF turns with the Earth, ECEF -> ECI is a
rotation by theta(t) = theta0 + 7.2921150e-5 t about z (interfaces.md).
All fields in tesla.

- direct dipole (14): dipole antiparallel to the rotation axis (the paper gives its
  analytic form in the orbital frame); as a plant truth model it is the same vector
  formula as the inclined dipole with g = (0, 0, -mu_e / a^3).
- inclined dipole (default truth and the on-board model): IGRF-14 2025 degree-1
  coefficients g10, g11, h11 of interfaces.md, B = (a^3/r^5)(3 (g.r) r - r^2 g),
  g = (g11, h11, g10) in ECEF, a = 6371.2 km. (This is the paper's
  B = mu_e/r^5 (k r^2 - 3 (k.r) r) with k = -g/|g|, mu_e = a^3 |g|.)
- IGRF: Gauss coefficients of ppigrf's IGRF-14 file, linearly interpolated to the
  scenario epoch and advanced with their secular variation during the run (the plant
  refreshes them every minute; the field changes by < 0.5 nT per day at 340 km),
  evaluated by the compiled spherical-harmonic synthesis in sim/_kernels.py; ppigrf's
  own evaluator (igrf_gc) is the reference it is tested against.
The dipole functions here evaluate the plant's compiled field (sim/_kernels.py field_eci), so that
analysis and plant use one formula.
"""
from __future__ import annotations

import datetime as _dt
import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import _kernels as k
from sim import constants as c

Array = NDArray[np.float64]

DIPOLE_G_ECEF_T = np.array([c.DIPOLE_G11_T, c.DIPOLE_H11_T, c.DIPOLE_G10_T])


def earth_rotation_angle(t_s: ArrayLike, theta0_rad: float = 0.0) -> Array:
    return theta0_rad + c.OMEGA_EARTH_RAD_S * np.asarray(t_s, dtype=float)


def rot_z(angle_rad: ArrayLike) -> Array:
    """R such that v_eci = R v_ecef for the Earth rotated by angle about z."""
    a = np.asarray(angle_rad, dtype=float)
    ca, sa = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([ca, -sa, z], -1), np.stack([sa, ca, z], -1), np.stack([z, z, o], -1)], -2)


def eci_to_ecef(v_eci: ArrayLike, t_s: ArrayLike, theta0_rad: float = 0.0) -> Array:
    R = rot_z(earth_rotation_angle(t_s, theta0_rad))
    return np.einsum("...ji,...j->...i", R, np.asarray(v_eci, dtype=float))


def ecef_to_eci(v_ecef: ArrayLike, t_s: ArrayLike, theta0_rad: float = 0.0) -> Array:
    R = rot_z(earth_rotation_angle(t_s, theta0_rad))
    return np.einsum("...ij,...j->...i", R, np.asarray(v_ecef, dtype=float))


def _dipole_rows(r_m: ArrayLike, t_s: ArrayLike, g_T: ArrayLike, theta0_rad: float, omega_rad_s: float) -> Array:
    """The kernel's dipole (field_eci) at each position, g turned by theta0 + omega t about z."""
    r = np.asarray(r_m, dtype=float)
    rows = np.ascontiguousarray(r.reshape(-1, 3))
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(t_s, dtype=float), r.shape[:-1]).reshape(-1))
    P = k.pack_params({"FIELD": k.FIELD_DIPOLE, "G": g_T, "RREF": c.IGRF_R_REF_M, "THETA0": theta0_rad,
                       "OMEGA_E": omega_rad_s}, partial=True)
    gh = np.zeros((2, 2))
    out = np.empty_like(rows)
    k.field_rows(rows, t, P, gh, gh, out)
    return out.reshape(r.shape)


def dipole(r_m: ArrayLike, g_T: ArrayLike) -> Array:
    """B = (a^3/r^5) (3 (g.r) r - r^2 g), r and g in the same frame, a = IGRF_R_REF_M."""
    return _dipole_rows(r_m, 0.0, g_T, 0.0, 0.0)


def inclined_dipole_eci(r_eci_m: ArrayLike, t_s: ArrayLike, theta0_rad: float = 0.0,
                        g_ecef_T: ArrayLike = DIPOLE_G_ECEF_T) -> Array:
    """Inclined (tilted, centred) dipole with the Earth rotating, ECI (the plant's own evaluation)."""
    return _dipole_rows(r_eci_m, t_s, g_ecef_T, theta0_rad, c.OMEGA_EARTH_RAD_S)


def direct_dipole_eci(r_eci_m: ArrayLike, mu_e_T_m3: float = c.PAPER_MU_E_T_M3) -> Array:
    """Direct (axial) dipole in ECI: g = (0, 0, -mu_e / a^3)."""
    return dipole(r_eci_m, np.array([0.0, 0.0, -mu_e_T_m3 / c.IGRF_R_REF_M ** 3]))


# ---------------------------------------------------------------- IGRF ----
def parse_epoch(epoch_utc: str) -> _dt.datetime:
    """ISO 8601 UTC time ('2025-01-01T00:00:00', optional 'Z') -> naive UTC datetime."""
    s = epoch_utc.strip()
    if s.endswith("Z"):
        s = s[:-1]
    try:
        d = _dt.datetime.fromisoformat(s)
    except ValueError as e:
        raise ValueError(f"epoch_utc: not an ISO 8601 time: {epoch_utc!r}") from e
    if d.tzinfo is not None:
        d = d.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return d


def gmst_rad(epoch_utc: str | _dt.datetime) -> float:
    """Greenwich mean sidereal angle at a UTC time (IAU 1982 linear term, UT1 = UTC; ~0.1 s of time).

    The plant takes earth_rot_angle0_rad as given; set it to gmst_rad(epoch_utc) when the day/night
    side matters (NRLMSIS) so that ECEF longitudes and local solar time agree.
    """
    d = parse_epoch(epoch_utc) if isinstance(epoch_utc, str) else epoch_utc
    days = (d - _dt.datetime(2000, 1, 1, 12, 0, 0)).total_seconds() / 86400.0
    return float(np.radians((280.46061837 + 360.98564736629 * days) % 360.0))


def sun_direction_eci(epoch_utc: str | _dt.datetime, t_s: ArrayLike = 0.0) -> Array:
    """Unit vector to the Sun in ECI (mean equator and equinox of date), low-precision solar
    coordinates of the Astronomical Almanac (~0.01 deg over 1950-2050); t_s seconds after epoch.

    Used to check that the atmosphere's day/night side lines up with the inertial frame
    (NRLMSIS places its bulge by local solar time from the date and the ECEF longitude)."""
    d = parse_epoch(epoch_utc) if isinstance(epoch_utc, str) else epoch_utc
    n = (d - _dt.datetime(2000, 1, 1, 12, 0, 0)).total_seconds() / 86400.0 + np.asarray(t_s, float) / 86400.0
    L = np.radians(280.460 + 0.9856474 * n)
    g = np.radians(357.528 + 0.9856003 * n)
    lam = L + np.radians(1.915) * np.sin(g) + np.radians(0.020) * np.sin(2.0 * g)
    eps = np.radians(23.439 - 4.0e-7 * n)
    return np.stack([np.cos(lam), np.cos(eps) * np.sin(lam), np.sin(eps) * np.sin(lam)], axis=-1)


@dataclass(frozen=True)
class IgrfCoefficients:
    """Schmidt semi-normalised Gauss coefficients g[n, m], h[n, m] in T at one date."""
    g_T: Array
    h_T: Array
    date: _dt.datetime

    @property
    def degree(self) -> int:
        return self.g_T.shape[0] - 1

    def kernel_arrays(self) -> tuple[Array, Array]:
        """(G, H) with the Schmidt factors folded in, for _kernels.sh_field_ecef."""
        S = schmidt_factors(self.degree)
        return np.ascontiguousarray(self.g_T * S), np.ascontiguousarray(self.h_T * S)


def schmidt_factors(nmax: int) -> Array:
    S = np.zeros((nmax + 1, nmax + 1))
    S[0, 0] = 1.0
    for n in range(1, nmax + 1):
        S[n, 0] = S[n - 1, 0] * (2.0 * n - 1.0) / n
        for m in range(1, n + 1):
            S[n, m] = S[n, m - 1] * np.sqrt((n - m + 1.0) * (2.0 if m == 1 else 1.0) / (n + m))
    return S


@functools.lru_cache(maxsize=1)
def _igrf_table() -> tuple[list[_dt.datetime], Any, Any]:
    """ppigrf's IGRF-14 coefficient file, read once per process (pandas takes ~8 ms); read-only."""
    import ppigrf  # local import: only the IGRF option and the tests need it

    g_df, h_df = ppigrf.ppigrf.read_shc(ppigrf.ppigrf.shc_fn)
    times = [t.to_pydatetime() if hasattr(t, "to_pydatetime") else t for t in g_df.index]
    return times, g_df, h_df


def _igrf_bracket(date: _dt.datetime, times: list[_dt.datetime]) -> tuple[int, float]:
    """Index j of the 5-year interval [times[j], times[j+1]] holding date and the fraction into it."""
    if not times[0] <= date <= times[-1]:
        raise ValueError(f"epoch_utc: {date.isoformat()} outside the IGRF file ({times[0].date()} .. {times[-1].date()})")
    j = max(i for i in range(len(times)) if times[i] <= date)
    j = min(j, len(times) - 2)
    return j, (date - times[j]).total_seconds() / (times[j + 1] - times[j]).total_seconds()


def _igrf_arrays(g_df: Any, h_df: Any, degree: int, weights: dict[int, float]) -> tuple[Array, Array]:
    g = np.zeros((degree + 1, degree + 1))
    h = np.zeros((degree + 1, degree + 1))
    for (n, m) in g_df.columns:
        if n <= degree:
            g[n, m] = sum(w * g_df[(n, m)].iloc[row] for row, w in weights.items())
            h[n, m] = sum(w * h_df[(n, m)].iloc[row] for row, w in weights.items())
    return g * 1e-9, h * 1e-9


def igrf_epoch_check(date: _dt.datetime) -> None:
    """ValueError naming epoch_utc when the IGRF-14 file does not cover the date."""
    _igrf_bracket(date, _igrf_table()[0])


def igrf_coefficients(epoch_utc: str | _dt.datetime, degree: int = 13) -> IgrfCoefficients:
    """IGRF-14 (ppigrf's coefficient file) linearly interpolated to the date, truncated to degree."""
    if not 1 <= degree <= 13:
        raise ValueError(f"igrf_degree: must be 1..13, got {degree}")
    date = parse_epoch(epoch_utc) if isinstance(epoch_utc, str) else epoch_utc
    times, g_df, h_df = _igrf_table()
    j, f = _igrf_bracket(date, times)
    g, h = _igrf_arrays(g_df, h_df, degree, {j: 1.0 - f, j + 1: f})
    return IgrfCoefficients(g, h, date)


def igrf_secular_variation(epoch_utc: str | _dt.datetime, degree: int = 13) -> IgrfCoefficients:
    """dg/dt, dh/dt (T/s) at the date: the slope of the IGRF-14 5-year interval that holds it.

    IGRF is linear in time within each 5-year interval (the last one, 2025-2030, is the
    predicted secular variation), so coefficients(epoch) + SV * t equals coefficients(epoch + t)
    exactly while epoch + t stays in the same interval."""
    if not 1 <= degree <= 13:
        raise ValueError(f"igrf_degree: must be 1..13, got {degree}")
    date = parse_epoch(epoch_utc) if isinstance(epoch_utc, str) else epoch_utc
    times, g_df, h_df = _igrf_table()
    j, _ = _igrf_bracket(date, times)
    span = (times[j + 1] - times[j]).total_seconds()
    g, h = _igrf_arrays(g_df, h_df, degree, {j: -1.0 / span, j + 1: 1.0 / span})
    return IgrfCoefficients(g, h, date)


def igrf_ecef(r_ecef_m: ArrayLike, coeffs: IgrfCoefficients) -> Array:
    """IGRF field at ECEF positions (compiled synthesis), ECEF components."""
    G, H = coeffs.kernel_arrays()
    r = np.asarray(r_ecef_m, dtype=float).reshape(-1, 3)
    out = np.empty_like(r)
    for i in range(r.shape[0]):
        out[i] = k.sh_field_ecef(r[i, 0], r[i, 1], r[i, 2], G, H, c.IGRF_R_REF_M)
    return out.reshape(np.shape(r_ecef_m))


def igrf_eci(r_eci_m: ArrayLike, t_s: ArrayLike, coeffs: IgrfCoefficients, theta0_rad: float = 0.0) -> Array:
    r_ecef = eci_to_ecef(r_eci_m, t_s, theta0_rad)
    return ecef_to_eci(igrf_ecef(r_ecef, coeffs), t_s, theta0_rad)


def ppigrf_ecef(r_ecef_m: ArrayLike, date: _dt.datetime, max_degree: int = 13) -> Array:
    """Reference: ppigrf.igrf_gc at ECEF positions (slow, ~ms per call), ECEF components, T."""
    import ppigrf

    r = np.asarray(r_ecef_m, dtype=float).reshape(-1, 3)
    rn = np.linalg.norm(r, axis=1)
    theta = np.degrees(np.arccos(r[:, 2] / rn))
    phi = np.degrees(np.arctan2(r[:, 1], r[:, 0]))
    br, bt, bp = ppigrf.igrf_gc(rn / 1e3, theta, phi, date, max_degree=max_degree)
    br, bt, bp = br[0], bt[0], bp[0]
    th, ph = np.radians(theta), np.radians(phi)
    st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
    b = np.stack([br * st * cp + bt * ct * cp - bp * sp,
                  br * st * sp + bt * ct * sp + bp * cp,
                  br * ct - bt * st], -1) * 1e-9
    return b.reshape(np.shape(r_ecef_m))
