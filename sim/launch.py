"""Launch model (16): satellites ejected from a launcher on a circular orbit.

Satellites separate along the launcher's +x_orb one after another, launch_interval_s
apart. Each satellite's ejection velocity in the launcher's orbital frame at its
ejection time is V0 = [Ve + dVx, dVy, dVz], every dV ~ N(0, sigma^2) independently.
Time origin: t = 0 is the last ejection; satellite k (0-based, of n) was ejected at
t = -(n - 1 - k) * interval and has flown freely (two-body, RK4) since then, so
every satellite is free at t = 0.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sim import constants as c
from sim import orbit

Array = NDArray[np.float64]


def sample_ejection(rng: np.random.Generator, n_sats: int, eject_speed_m_s: float = c.PAPER_EJECT_SPEED_M_S,
                    sigma_m_s: float = c.PAPER_EJECT_SIGMA_M_S, size: int | None = None) -> Array:
    """Ejection velocities (16) in the launcher orbital frame, shape (n_sats, 3) or (size, n_sats, 3)."""
    shape = (n_sats, 3) if size is None else (size, n_sats, 3)
    dv = sigma_m_s * rng.standard_normal(shape)
    dv[..., 0] += eject_speed_m_s
    return dv


def initial_orbits(ejection_m_s: Array, altitude_m: float, inclination_rad: float, raan_rad: float,
                   arg_lat0_rad: float, launch_interval_s: float, j2: bool = False) -> tuple[Array, Array]:
    """ECI r, v (n, 3) of every satellite at t = 0; arg_lat0 = launcher's argument of latitude at t = 0.

    The launcher is on the circular orbit of (altitude, inclination, raan) at t = 0 and flies the same
    dynamics as the satellites: without J2 its state at an ejection time is the closed-form circular
    orbit; with J2 it is propagated back from t = 0 under J2, so that every satellite leaves a launcher
    state of the same trajectory (a Keplerian launcher under J2 satellites would give each satellite a
    different spurious velocity, ~0.12 m/s radially over a 10 s interval)."""
    n = ejection_m_s.shape[0]
    r0 = c.R_EARTH_M + altitude_m
    w0 = float(np.sqrt(c.MU_EARTH_M3_S2 / r0 ** 3))
    r = np.empty((n, 3))
    v = np.empty((n, 3))
    rl0, vl0 = orbit.circular_state(altitude_m, inclination_rad, raan_rad, arg_lat0_rad)
    for k in range(n):
        t_ej = -(n - 1 - k) * launch_interval_s
        if not j2:
            rl, vl = orbit.circular_state(altitude_m, inclination_rad, raan_rad, arg_lat0_rad + w0 * t_ej)
        elif t_ej < 0.0:
            rl, vl = _flight(rl0, vl0, t_ej, True)
        else:
            rl, vl = rl0, vl0
        A = orbit.orbital_frame_dcm(rl, vl)
        rk, vk = rl, vl + A.T @ ejection_m_s[k]
        if t_ej < 0.0:
            rk, vk = _flight(rk, vk, -t_ej, j2)
        r[k], v[k] = rk, vk
    return r, v


def _flight(r: Array, v: Array, duration_s: float, j2: bool) -> tuple[Array, Array]:
    """Free flight for duration_s (negative: backwards) in steps of at most 1 s (two-body RK4, + J2)."""
    steps = max(1, int(np.ceil(abs(duration_s) / 1.0)))
    return orbit.propagate(r, v, duration_s / steps, steps, j2=j2)
