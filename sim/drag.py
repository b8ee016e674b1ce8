"""Aerodynamic drag of a 3U CubeSat as a function of attitude (paper (1)).

Force on one satellite, along the airflow (opposite the velocity relative to the
atmosphere): f = -1/2 Ca rho V^2 (dS sin(alpha) + S0), alpha in [0, pi/2] the
angle between the airflow and the body long axis z_body. The area law is the
paper's (a box seen at alpha has S0 |cos a| + S_max |sin a|; the paper's linear
law differs from it by < 0.0042 m^2 and is kept so the plant matches the
guidance model). The drag torque (centre of pressure vs centre of mass offset)
is neglected, as in the paper; lift and the Earth-rotation wind are neglected
unless corotating_atmosphere is set.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import constants as c

Array = NDArray[np.float64]


def drag_force(alpha_rad: ArrayLike, rho_kg_m3: float, speed_m_s: float, ca: float = c.PAPER_DRAG_COEFF,
               area_min_m2: float = c.PAPER_AREA_MIN_M2, area_delta_m2: float = c.PAPER_AREA_DELTA_M2) -> Array:
    """Along-track drag force of one satellite (N, negative)."""
    a = np.asarray(alpha_rad, dtype=float)
    return -0.5 * ca * rho_kg_m3 * speed_m_s ** 2 * (area_delta_m2 * np.sin(a) + area_min_m2)


def differential_accel(alpha1_rad: ArrayLike, alpha2_rad: ArrayLike, rho_kg_m3: float, speed_m_s: float,
                       mass_kg: float = c.PAPER_MASS_KG, ca: float = c.PAPER_DRAG_COEFF,
                       area_delta_m2: float = c.PAPER_AREA_DELTA_M2) -> Array:
    """(1)/m: u = (f2 - f1)/m = -1/2 Ca rho V^2 dS (sin a2 - sin a1) / m."""
    return (-0.5 * ca * rho_kg_m3 * speed_m_s ** 2 * area_delta_m2
            * (np.sin(np.asarray(alpha2_rad, dtype=float)) - np.sin(np.asarray(alpha1_rad, dtype=float))) / mass_kg)


def max_differential_accel(rho_kg_m3: float, speed_m_s: float, mass_kg: float = c.PAPER_MASS_KG,
                           ca: float = c.PAPER_DRAG_COEFF, area_delta_m2: float = c.PAPER_AREA_DELTA_M2) -> float:
    """u_max = 1/2 Ca rho V^2 dS / m."""
    return 0.5 * ca * rho_kg_m3 * speed_m_s ** 2 * area_delta_m2 / mass_kg


def drag_accel_eci(v_rel_eci_m_s: ArrayLike, z_body_eci: ArrayLike, rho_kg_m3: ArrayLike,
                   mass_kg: float = c.PAPER_MASS_KG, ca: float = c.PAPER_DRAG_COEFF,
                   area_min_m2: float = c.PAPER_AREA_MIN_M2, area_delta_m2: float = c.PAPER_AREA_DELTA_M2) -> Array:
    """Vector form: a = -1/2 Ca rho |v| v (S0 + dS sin(alpha)) / m, cos(alpha) = |z_b . v|/|v|."""
    v = np.asarray(v_rel_eci_m_s, dtype=float)
    z = np.asarray(z_body_eci, dtype=float)
    spd = np.linalg.norm(v, axis=-1, keepdims=True)
    ca_ = np.clip(np.abs(np.sum(z * v, axis=-1, keepdims=True)) / spd, 0.0, 1.0)
    area = area_min_m2 + area_delta_m2 * np.sqrt(1.0 - ca_ ** 2)
    return -0.5 * ca * np.asarray(rho_kg_m3, dtype=float)[..., None] * area * spd * v / mass_kg
