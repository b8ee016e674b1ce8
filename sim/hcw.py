"""Hill-Clohessy-Wiltshire relative motion (paper's HCW system and its solution (2)).

Frame: the paper's orbital frame (x along-track, y orbit normal, z radial out),
relative state = satellite 2 minus satellite 1, rates seen in the rotating frame.

    x'' + 2 w z' = u,   y'' + w^2 y = 0,   z'' - 2 w x' - 3 w^2 z = 0

Constant-u solution (2). The paper writes it with the free-motion constants C_i;
it satisfies the initial conditions only when C2 carries the forced part,
C2 = z'(0)/w - 2u/w^2 (with the free-motion C2 = z'(0)/w, x(0) would be off by
4u/w^2). constants() returns that C2; for u = 0 everything reduces to the paper's
free-motion constants. The drift constant obeys C1(t) = C1(0) + u t / w, which is
what makes (5) u = -w C1 / dT close the trajectory after dT.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def c1(rel_pos_m: ArrayLike, rel_vel_m_s: ArrayLike, omega_rad_s: float) -> Array:
    """Drift constant C1 = x'/w + 2 z (m); the trajectory is closed iff C1 = 0."""
    p = np.asarray(rel_pos_m, dtype=float)
    v = np.asarray(rel_vel_m_s, dtype=float)
    return v[..., 0] / omega_rad_s + 2.0 * p[..., 2]


def constants(rel_pos_m: ArrayLike, rel_vel_m_s: ArrayLike, omega_rad_s: float, u_m_s2: float = 0.0) -> Array:
    """C1..C6 of (2) from the initial state, shape (..., 6) (C2 includes -2u/w^2, see module doc)."""
    p = np.asarray(rel_pos_m, dtype=float)
    v = np.asarray(rel_vel_m_s, dtype=float)
    w = omega_rad_s
    x0, y0, z0 = p[..., 0], p[..., 1], p[..., 2]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([vx / w + 2.0 * z0,
                     vz / w - 2.0 * u_m_s2 / w ** 2,
                     -3.0 * z0 - 2.0 * vx / w,
                     x0 - 2.0 * vz / w,
                     vy / w,
                     y0], axis=-1)


def constant_u(rel_pos_m: ArrayLike, rel_vel_m_s: ArrayLike, omega_rad_s: float, u_m_s2: float,
               t_s: ArrayLike) -> tuple[Array, Array]:
    """State at times t (shape (len(t), 3) each) under constant along-track u, solution (2)."""
    C = constants(rel_pos_m, rel_vel_m_s, omega_rad_s, u_m_s2)
    t = np.asarray(t_s, dtype=float)[..., None]
    w = omega_rad_s
    u = u_m_s2
    C1, C2, C3, C4, C5, C6 = (C[..., i] for i in range(6))
    s, co = np.sin(w * t), np.cos(w * t)
    x = -3.0 * C1 * w * t + 2.0 * C2 * co - 2.0 * C3 * s + C4 + 4.0 * u / w ** 2 - 1.5 * t ** 2 * u
    y = C5 * s + C6 * co
    z = 2.0 * C1 + C2 * s + C3 * co + 2.0 * t * u / w
    xd = -3.0 * C1 * w - 2.0 * C2 * w * s - 2.0 * C3 * w * co - 3.0 * t * u
    yd = C5 * w * co - C6 * w * s
    zd = C2 * w * co - C3 * w * s + 2.0 * u / w
    return np.concatenate([x, y, z], axis=-1), np.concatenate([xd, yd, zd], axis=-1)


def free(rel_pos_m: ArrayLike, rel_vel_m_s: ArrayLike, omega_rad_s: float, t_s: ArrayLike) -> tuple[Array, Array]:
    """Free motion (u = 0), the paper's first solution."""
    return constant_u(rel_pos_m, rel_vel_m_s, omega_rad_s, 0.0, t_s)


def required_u(c1_m: ArrayLike, omega_rad_s: float, dT_s: float) -> Array:
    """(5): u = -w C1 / dT, the constant control that zeroes C1 after dT."""
    return -omega_rad_s * np.asarray(c1_m, dtype=float) / dT_s


def system_matrix(omega_rad_s: float) -> Array:
    """A of d/dt [x y z x' y' z'] = A s + [u 0 0 ...] (for numerical cross-checks)."""
    w = omega_rad_s
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    A[3, 5] = -2.0 * w
    A[4, 1] = -w * w
    A[5, 3] = 2.0 * w
    A[5, 2] = 3.0 * w * w
    return A
