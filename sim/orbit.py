"""Orbits in ECI and the paper's orbital frame (numpy reference API).

ECI: Earth-centred inertial, z = Earth rotation axis (the plant needs no
precession/nutation over a 12 h scenario). Orbital frame of a satellite with
position r and velocity v (interfaces.md): z = r/|r| (radial out),
y = (r x v)/|r x v| (orbit normal), x = y x z (along-track, with the velocity).
The plant integrates two-body + optional J2 + drag with fixed-step RK4 in the
compiled kernel; see docs/sim.md for why RK4 with a fixed step.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import _kernels as k
from sim import constants as c

Array = NDArray[np.float64]


def mean_motion(radius_m: ArrayLike, mu: float = c.MU_EARTH_M3_S2) -> Array:
    """w0 = sqrt(mu / r^3)."""
    r = np.asarray(radius_m, dtype=float)
    return np.sqrt(mu / r ** 3)


def circular_state(altitude_m: float, inclination_rad: float, raan_rad: float = 0.0,
                   arg_lat_rad: ArrayLike = 0.0, mu: float = c.MU_EARTH_M3_S2,
                   r_earth_m: float = c.R_EARTH_M) -> tuple[Array, Array]:
    """ECI position and velocity on a circular orbit at argument of latitude u."""
    r0 = r_earth_m + altitude_m
    u = np.asarray(arg_lat_rad, dtype=float)
    v0 = np.sqrt(mu / r0)
    cO, sO = np.cos(raan_rad), np.sin(raan_rad)
    ci, si = np.cos(inclination_rad), np.sin(inclination_rad)
    node = np.array([cO, sO, 0.0])                # ascending node direction
    perp = np.array([-sO * ci, cO * ci, si])      # 90 deg ahead in the orbit plane
    cu, su = np.cos(u)[..., None], np.sin(u)[..., None]
    r = r0 * (cu * node + su * perp)
    v = v0 * (-su * node + cu * perp)
    return r, v


def orbital_frame_dcm(r_eci_m: ArrayLike, v_eci_m_s: ArrayLike) -> Array:
    """A_orb_eci (rows x, y, z of the orbital frame in ECI), shape (..., 3, 3) (the kernel's orbital_frame)."""
    r, v = np.broadcast_arrays(np.asarray(r_eci_m, dtype=float), np.asarray(v_eci_m_s, dtype=float))
    out = np.empty((r.size // 3, 3, 3))
    k.orbital_frame_rows(np.ascontiguousarray(r.reshape(-1, 3)), np.ascontiguousarray(v.reshape(-1, 3)), out)
    return out.reshape(r.shape[:-1] + (3, 3))


def orbital_frame_rate(r_eci_m: ArrayLike, v_eci_m_s: ArrayLike, a_eci_m_s2: ArrayLike | None = None) -> Array:
    """Angular velocity of the orbital frame in orbital axes: (0, h/r^2, r a_n/h) (the kernel's frame_rate).

    a_n = acceleration along the orbit normal (zero for two-body motion, and when a is None); the
    frame turns at +h/r^2 (= +w0 on a circular orbit) about +y.
    """
    r, v = np.broadcast_arrays(np.asarray(r_eci_m, dtype=float), np.asarray(v_eci_m_s, dtype=float))
    a = np.zeros(r.shape) if a_eci_m_s2 is None else np.broadcast_to(np.asarray(a_eci_m_s2, dtype=float), r.shape)
    out = np.empty((r.size // 3, 3))
    k.frame_rate_rows(np.ascontiguousarray(r.reshape(-1, 3)), np.ascontiguousarray(v.reshape(-1, 3)),
                      np.ascontiguousarray(a.reshape(-1, 3)), out)
    return out.reshape(r.shape)


def relative_to_eci(r1: ArrayLike, v1: ArrayLike, rel_pos_m: ArrayLike, rel_vel_m_s: ArrayLike,
                    a1: ArrayLike | None = None) -> tuple[Array, Array]:
    """ECI state of satellite 2 from its relative state (the inverse of the kernel's observe rel_pos / rel_vel)."""
    A = orbital_frame_dcm(r1, v1)
    w = orbital_frame_rate(r1, v1, a1)
    rho = np.asarray(rel_pos_m, dtype=float)
    dv = np.asarray(rel_vel_m_s, dtype=float) + np.cross(w, rho)
    r2 = np.asarray(r1, dtype=float) + np.einsum("...ji,...j->...i", A, rho)
    v2 = np.asarray(v1, dtype=float) + np.einsum("...ji,...j->...i", A, dv)
    return r2, v2


def _gravity_params(j2: bool) -> Array:
    """Kernel parameters of gravity alone: no drag, field or torque (attitude rows stay at rest)."""
    return k.pack_params({"MU": c.MU_EARTH_M3_S2, "RE": c.R_EARTH_M, "J2": c.J2_EARTH, "USE_J2": 1.0 if j2 else 0.0,
                          "RREF": c.IGRF_R_REF_M, "MASS": 1.0, "J": np.eye(3), "JINV": np.eye(3)}, partial=True)


def gravity_accel(r_eci_m: ArrayLike, j2: bool = False) -> Array:
    """The plant's gravity (kernel gravity_accel): -mu r / r^3 plus, optionally, J2 (Earth axis = ECI z)."""
    r = np.asarray(r_eci_m, dtype=float)
    rows = np.ascontiguousarray(r.reshape(-1, 3))
    out = np.empty_like(rows)
    k.gravity_rows(rows, _gravity_params(j2), out)
    return out.reshape(r.shape)


def propagate(r_eci_m: ArrayLike, v_eci_m_s: ArrayLike, dt_s: float, n_steps: int, j2: bool = False) -> tuple[Array, Array]:
    """Fixed-step RK4 of two-body (+J2) motion, no drag; rows propagate independently."""
    r = np.atleast_2d(np.asarray(r_eci_m, dtype=float))
    v = np.atleast_2d(np.asarray(v_eci_m_s, dtype=float))
    X = np.zeros((r.shape[0], k.N_STATE))
    X[:, 0:3] = r
    X[:, 3:6] = v
    X[:, 9] = 1.0
    P = _gravity_params(j2)
    zeros = np.zeros((r.shape[0], 3))
    gh = np.zeros((2, 2))
    k.propagate(X, 0.0, float(dt_s), int(n_steps), zeros, zeros, np.zeros(r.shape[0]), P, gh, gh)
    return X[:, 0:3].reshape(np.shape(r_eci_m)), X[:, 3:6].reshape(np.shape(v_eci_m_s))
