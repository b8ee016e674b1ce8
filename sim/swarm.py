"""Swarm geometry and the linear (HCW) along-track model of slot phasing (issue 16).

Each satellite's state relative to the formation reference (the mean of the swarm):
    dx  along-track arc minus the mean arc, measured along satellite 1's orbit (m)
    c1  drift constant minus the mean's, C1 = (a - a_mean) / 2 (m): the pair's
        C1 = xdot/omega + 2 z of HCW, whose along-track drift is -3 omega C1 (-6 pi C1 per orbit)
and the model of a satellite steering e = dx - slot with its drag:
    e' = v = -3 omega c1,   c1' = u / omega,   so   e'' = -3 u,   |u| <= u_half
(u: its along-track acceleration minus the reference's; u_half: half its drag authority, about a
reference held at mid drag). The minimum time to a slot is the double integrator's bang-bang
solution (bang_bang_time), with A = 3 u_half.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import constants as c
from sim import drift

Array = NDArray[np.float64]


def along_track_state(r_eci_m: ArrayLike, v_eci_m_s: ArrayLike, j2: bool = False) -> tuple[Array, Array]:
    """(dx_m, c1_m), shape (n,), of every satellite relative to the swarm mean (module docstring).

    j2=False (a Keplerian world): the arc is the angle from satellite 1 in satellite 1's orbital
    plane times the mean radius; C1 from the osculating semi-major axis (vis-viva).
    j2=True: both from mean elements (sim.drift.mean_elements, first-order Brouwer), because under
    J2 the osculating semi-major axis swings with twice the argument of latitude, and the
    difference of that swing over a 5 km spacing is tens of metres of C1 (hundreds of metres of
    drift per orbit) that no control can or should remove. The arc is a_mean (d lam + cos i d raan)
    from satellite 1, the along-track angle of sim.drift; C1 is the HCW C1 of the secular drift
    rate, c1 = -(rate - mean rate) / (3 n), which is (a - a_mean) / 2 without J2."""
    r = np.asarray(r_eci_m, dtype=float)
    v = np.asarray(v_eci_m_s, dtype=float)
    if r.ndim != 2 or r.shape[1] != 3 or v.shape != r.shape or r.shape[0] < 2:
        raise ValueError(f"r_eci_m, v_eci_m_s: expected two (n >= 2, 3) arrays, got {r.shape} and {v.shape}")
    if j2:
        return _mean_along_track_state(r, v)
    rn = np.linalg.norm(r, axis=1)
    z1 = r[0] / rn[0]
    y1 = np.cross(r[0], v[0])
    y1 /= np.linalg.norm(y1)
    x1 = np.cross(y1, z1)
    theta = np.arctan2(r @ x1, r @ z1)
    arc = rn.mean() * theta
    a = 1.0 / (2.0 / rn - np.einsum("ij,ij->i", v, v) / c.MU_EARTH_M3_S2)
    return arc - arc.mean(), 0.5 * (a - a.mean())


def _mean_along_track_state(r: Array, v: Array) -> tuple[Array, Array]:
    m = drift.mean_elements(r, v)
    rates = drift.secular_rates(m)
    ci = np.cos(m.inc[0])
    dlam = np.mod(m.lam - m.lam[0] + np.pi, 2.0 * np.pi) - np.pi
    draan = np.mod(m.raan - m.raan[0] + np.pi, 2.0 * np.pi) - np.pi
    a_bar = float(np.mean(m.a))
    arc = a_bar * (dlam + ci * draan)
    rate = a_bar * (rates.lam_rate + ci * rates.raan_rate)
    n_bar = float(np.mean(rates.mean_motion))
    return arc - arc.mean(), -(rate - rate.mean()) / (3.0 * n_bar)


def bang_bang_time(e_m: ArrayLike, v_m_s: ArrayLike, a_max_m_s2: float) -> Array:
    """Minimum time (s) from (e, v) to (0, 0) for e'' = a, |a| <= A (closed form, vectorised).

    Above the switching curve e + v|v|/(2A) > 0 the optimal control is -A then +A:
    t = (v + 2 sqrt(v^2/2 + A e)) / A; below it the mirror image."""
    if not a_max_m_s2 > 0.0:
        raise ValueError(f"a_max_m_s2: must be > 0, got {a_max_m_s2!r}")
    e = np.asarray(e_m, dtype=float)
    v = np.asarray(v_m_s, dtype=float)
    A = float(a_max_m_s2)
    s = e + v * np.abs(v) / (2.0 * A)
    up = (v + 2.0 * np.sqrt(np.maximum(0.5 * v * v + A * e, 0.0))) / A
    down = (-v + 2.0 * np.sqrt(np.maximum(0.5 * v * v - A * e, 0.0))) / A
    return np.where(s > 0.0, up, down)


def bang_bang_path(e0_m: ArrayLike, v0_m_s: ArrayLike, a_max_m_s2: float, t_s: ArrayLike) -> Array:
    """e(t) (len(t), n) of the time-optimal bang-bang path of each (e0, v0) to (0, 0), then at rest."""
    e0 = np.atleast_1d(np.asarray(e0_m, dtype=float))
    v0 = np.atleast_1d(np.asarray(v0_m_s, dtype=float))
    t = np.asarray(t_s, dtype=float)[:, None]
    A = float(a_max_m_s2)
    T = bang_bang_time(e0, v0, A)
    s = e0 + v0 * np.abs(v0) / (2.0 * A)
    a1 = np.where(s > 0.0, -A, A)                 # first arc, then -a1
    t1 = 0.5 * (T - v0 / a1)                      # switch time: v0 + a1 t1 - a1 (T - t1) = 0
    t1 = np.clip(t1, 0.0, T)
    e1 = e0 + v0 * t1 + 0.5 * a1 * t1 ** 2
    v1 = v0 + a1 * t1
    tt = np.minimum(t, T)
    first = e0 + v0 * tt + 0.5 * a1 * tt ** 2
    d = tt - t1
    second = e1 + v1 * d - 0.5 * a1 * d ** 2
    return np.where(tt <= t1, first, second)


def own_half_authority_m_s2(density_kg_m3: float, airspeed_m_s: float, cda_min_m2: float, cda_max_m2: float,
                            mass_kg: float) -> float:
    """u_half = 1/2 (1/2 rho V^2 (CdA_max - CdA_min) / m): one satellite about a mid-drag reference."""
    return 0.5 * 0.5 * density_kg_m3 * airspeed_m_s ** 2 * (cda_max_m2 - cda_min_m2) / mass_kg


__all__ = ["along_track_state", "bang_bang_time", "bang_bang_path", "own_half_authority_m_s2"]
