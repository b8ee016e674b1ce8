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


# ---------------------------------------------------------------- the box (facet model)
# Faces in the order of PlantConfig.facet_drag_coeff: +x, -x, +y, -y, +z, -z (outward normals).
FACE_NORMALS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])


def box_face_areas(box_size_m: ArrayLike) -> Array:
    """Areas (6,) of the faces +x, -x, +y, -y, +z, -z of a box with edges (lx, ly, lz)."""
    lx, ly, lz = np.asarray(box_size_m, dtype=float)
    return np.array([ly * lz, ly * lz, lx * lz, lx * lz, lx * ly, lx * ly])


def box_face_cda(box_size_m: ArrayLike, cd_faces: ArrayLike) -> Array:
    """Cd_i A_i (6,) of the six faces."""
    return box_face_areas(box_size_m) * np.broadcast_to(np.asarray(cd_faces, dtype=float), (6,))


def box_cda_extremes(box_size_m: ArrayLike, cd_faces: ArrayLike) -> tuple[float, float]:
    """(min, max) over all attitudes of the drag area sum_i Cd_i A_i max(0, n_i . u) of a convex box.

    In an octant of flow directions the lit faces are fixed, the drag area is c . |u| with
    c = (Cd A of the lit x, y and z faces): its maximum over unit u is |c| and its minimum is
    the smallest component (flow along that face's normal)."""
    cda = box_face_cda(box_size_m, cd_faces).reshape(3, 2)      # rows x, y, z; columns +, -
    hi = max(float(np.linalg.norm([cda[0, i], cda[1, j], cda[2, k]]))
             for i in (0, 1) for j in (0, 1) for k in (0, 1))
    return float(cda.min()), hi


def box_area_alpha_roll(alpha_rad: ArrayLike, roll_rad: ArrayLike, box_size_m: ArrayLike) -> Array:
    """Projected area of the box for a flow at alpha from body z and roll phi about z (closed form).

    Flow direction in body axes: (sin a cos phi, sin a sin phi, cos a), so
    A = A_x |sin a cos phi| + A_y |sin a sin phi| + A_z |cos a|."""
    a = np.asarray(alpha_rad, dtype=float)
    p = np.asarray(roll_rad, dtype=float)
    ax, _, ay, _, az, _ = box_face_areas(box_size_m)
    return ax * np.abs(np.sin(a) * np.cos(p)) + ay * np.abs(np.sin(a) * np.sin(p)) + az * np.abs(np.cos(a))


def facet_drag(v_rel_body_m_s: ArrayLike, rho_kg_m3: float, box_size_m: ArrayLike, cd_faces: ArrayLike,
               com_offset_m: ArrayLike = (0.0, 0.0, 0.0)) -> tuple[Array, Array, float]:
    """Reference facet drag, plate by plate: (force N, torque about the centre of mass N m, drag area m^2).

    v_rel_body: the satellite's velocity relative to the atmosphere in body axes. Plate i (outward
    normal n_i, centroid c_i) is lit when n_i . u > 0 and feels F_i = -1/2 rho |v|^2 Cd_i A_i (n_i . u) u,
    applied at c_i (flat-plate drag without lift or shadowing, as Basilisk's facetDragDynamicEffector)."""
    v = np.asarray(v_rel_body_m_s, dtype=float)
    speed = float(np.linalg.norm(v))
    u = v / speed
    half = 0.5 * np.asarray(box_size_m, dtype=float)
    com = np.asarray(com_offset_m, dtype=float)
    cda = box_face_cda(box_size_m, cd_faces)
    force = np.zeros(3)
    torque = np.zeros(3)
    area = 0.0
    for i in range(6):
        cos_inc = float(FACE_NORMALS[i] @ u)
        if cos_inc <= 0.0:
            continue
        f = -0.5 * rho_kg_m3 * speed ** 2 * cda[i] * cos_inc * u
        centroid = FACE_NORMALS[i] * half
        force += f
        torque += np.cross(centroid - com, f)
        area += cda[i] * cos_inc
    return force, torque, area
