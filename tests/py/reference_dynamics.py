"""Test-only numpy references of the plant's equations (the run-time plant is sim/_kernels.py).

Each function is the paper's or a textbook closed form written independently of the compiled
kernel, vectorised with numpy, so that tests can compare the kernel against it. Nothing under
sim/ or sil/ imports this module: the plant has one implementation of its dynamics, the kernel.

- attitude: kinematics (10), Euler's equations (7), gravity-gradient torque (13), m x B;
- drag: the exponential atmosphere, the paper's law (1) along-track and in vector form, and the facet (box) drag plate by
  plate, as Basilisk's facetDragDynamicEffector sums its plates;
- orbit: two-body + J2 acceleration, the relative state in sat 1's rotating orbital frame;
- field: the direct dipole (14) in the orbital frame.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import constants as c
from sim import orbit
from sim.attitude import quat_to_dcm, skew

Array = NDArray[np.float64]


# ---------------------------------------------------------------- attitude
def paper_w(v: ArrayLike) -> Array:
    """The paper's skew matrix W_v of (9) (= -[v x])."""
    return -skew(v)


def quat_derivative(q: ArrayLike, omega_rad_s: ArrayLike) -> Array:
    """(10): qdot = 1/2 (q0 Omega + W_Omega q), q0dot = -1/2 q . Omega."""
    q = np.asarray(q, dtype=float)
    w = np.asarray(omega_rad_s, dtype=float)
    qv, q0 = q[..., :3], q[..., 3:4]
    wq = np.einsum("...ij,...j->...i", paper_w(w), qv)
    return np.concatenate([0.5 * (q0 * w + wq), -0.5 * np.sum(qv * w, axis=-1, keepdims=True)], axis=-1)


def inertia_matrix(inertia_kg_m2: ArrayLike) -> Array:
    """(3,) principal moments or a full (3, 3) tensor -> (3, 3)."""
    j = np.asarray(inertia_kg_m2, dtype=float)
    return np.diag(j) if j.shape == (3,) else j


def euler_rhs(omega_rad_s: ArrayLike, inertia_kg_m2: ArrayLike, torque_Nm: ArrayLike) -> Array:
    """(7): J omega_dot + omega x J omega = M, solved for omega_dot."""
    w = np.asarray(omega_rad_s, dtype=float)
    J = inertia_matrix(inertia_kg_m2)
    h = np.einsum("ij,...j->...i", J, w)
    return np.einsum("ij,...j->...i", np.linalg.inv(J), np.asarray(torque_Nm, dtype=float) - np.cross(w, h))


def gravity_gradient_torque(q_body_orb: ArrayLike, inertia_kg_m2: ArrayLike, omega0_rad_s: float) -> Array:
    """(13): M_gr = 3 w0^2 (A e3) x J (A e3), e3 = radial unit vector in the orbital frame."""
    a = quat_to_dcm(q_body_orb)
    e = a[..., :, 2]
    J = inertia_matrix(inertia_kg_m2)
    return 3.0 * omega0_rad_s ** 2 * np.cross(e, np.einsum("ij,...j->...i", J, e))


def alpha_from_quat(q_body_orb: ArrayLike) -> Array:
    """Angle between the airflow (from +x_orb) and the body long axis, in [0, pi/2]."""
    a = quat_to_dcm(q_body_orb)
    return np.arccos(np.clip(np.abs(a[..., 2, 0]), 0.0, 1.0))


# ---------------------------------------------------------------- drag
def drag_force(alpha_rad: ArrayLike, rho_kg_m3: ArrayLike, speed_m_s: ArrayLike, ca: float = c.PAPER_DRAG_COEFF,
               area_min_m2: float = c.PAPER_AREA_MIN_M2, area_delta_m2: float = c.PAPER_AREA_DELTA_M2) -> Array:
    """(1): along-track drag force of one satellite, -1/2 Ca rho V^2 (dS sin(alpha) + S0), N (negative)."""
    a = np.asarray(alpha_rad, dtype=float)
    return -0.5 * ca * np.asarray(rho_kg_m3) * np.asarray(speed_m_s) ** 2 * (area_delta_m2 * np.sin(a) + area_min_m2)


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
    """Vector form of (1): a = -1/2 Ca rho |v| v (S0 + dS sin(alpha)) / m, cos(alpha) = |z_b . v|/|v|."""
    v = np.asarray(v_rel_eci_m_s, dtype=float)
    z = np.asarray(z_body_eci, dtype=float)
    spd = np.linalg.norm(v, axis=-1, keepdims=True)
    ca_ = np.clip(np.abs(np.sum(z * v, axis=-1, keepdims=True)) / spd, 0.0, 1.0)
    area = area_min_m2 + area_delta_m2 * np.sqrt(1.0 - ca_ ** 2)
    return -0.5 * ca * np.asarray(rho_kg_m3, dtype=float)[..., None] * area * spd * v / mass_kg


def exponential_density(altitude_m: ArrayLike, rho_ref_kg_m3: float = c.PAPER_DENSITY_KG_M3,
                        h_ref_m: float = c.PAPER_ALTITUDE_M, scale_height_m: float = 53.3e3) -> Array:
    """rho = rho_ref exp(-(h - h_ref) / H), h = |r| - R_E (the exponential atmosphere)."""
    return rho_ref_kg_m3 * np.exp(-(np.asarray(altitude_m, dtype=float) - h_ref_m) / scale_height_m)


# Faces in the order of PlantConfig.facet_drag_coeff: +x, -x, +y, -y, +z, -z (outward normals).
FACE_NORMALS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])


def box_area_alpha_roll(alpha_rad: ArrayLike, roll_rad: ArrayLike, box_size_m: ArrayLike) -> Array:
    """Projected area of the box for a flow at alpha from body z and roll phi about z (closed form).

    Flow direction in body axes: (sin a cos phi, sin a sin phi, cos a), so
    A = A_x |sin a cos phi| + A_y |sin a sin phi| + A_z |cos a|."""
    a = np.asarray(alpha_rad, dtype=float)
    p = np.asarray(roll_rad, dtype=float)
    lx, ly, lz = np.asarray(box_size_m, dtype=float)
    return ly * lz * np.abs(np.sin(a) * np.cos(p)) + lx * lz * np.abs(np.sin(a) * np.sin(p)) + lx * ly * np.abs(np.cos(a))


def facet_drag(v_rel_body_m_s: ArrayLike, rho_kg_m3: float, box_size_m: ArrayLike, cd_faces: ArrayLike,
               com_offset_m: ArrayLike = (0.0, 0.0, 0.0)) -> tuple[Array, Array, float]:
    """Facet drag plate by plate: (force N, torque about the centre of mass N m, drag area m^2).

    v_rel_body: the satellite's velocity relative to the atmosphere in body axes. Plate i (outward
    normal n_i, centroid c_i) is lit when n_i . u > 0 and feels F_i = -1/2 rho |v|^2 Cd_i A_i (n_i . u) u,
    applied at c_i (flat-plate drag without lift or shadowing, as Basilisk's facetDragDynamicEffector)."""
    v = np.asarray(v_rel_body_m_s, dtype=float)
    speed = float(np.linalg.norm(v))
    u = v / speed
    size = np.asarray(box_size_m, dtype=float)
    half = 0.5 * size
    com = np.asarray(com_offset_m, dtype=float)
    lx, ly, lz = size
    areas = np.array([ly * lz, ly * lz, lx * lz, lx * lz, lx * ly, lx * ly])
    cda = areas * np.broadcast_to(np.asarray(cd_faces, dtype=float), (6,))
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


# ---------------------------------------------------------------- orbit and field
def gravity_accel(r_eci_m: ArrayLike, j2: bool = False, mu: float = c.MU_EARTH_M3_S2,
                  r_earth_m: float = c.R_EARTH_M, j2_coeff: float = c.J2_EARTH) -> Array:
    """-mu r / r^3 plus, optionally, the J2 zonal term (Earth axis = ECI z)."""
    r = np.asarray(r_eci_m, dtype=float)
    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    a = -mu * r / rn ** 3
    if j2:
        z2 = 5.0 * (r[..., 2:3] / rn) ** 2
        f = -1.5 * j2_coeff * mu * r_earth_m ** 2 / rn ** 5
        a = a + f * r * np.concatenate([1.0 - z2, 1.0 - z2, 3.0 - z2], axis=-1)
    return a


def direct_dipole_orb(arg_lat_rad: ArrayLike, inclination_rad: float, radius_m: ArrayLike,
                      mu_e_T_m3: float = c.PAPER_MU_E_T_M3) -> Array:
    """(14): B_orb = mu_e/r^3 (cos u sin i, cos i, -2 sin u sin i), orbital frame."""
    u = np.asarray(arg_lat_rad, dtype=float)
    b0 = mu_e_T_m3 / np.asarray(radius_m, dtype=float) ** 3
    si, ci = np.sin(inclination_rad), np.cos(inclination_rad)
    return np.stack([b0 * np.cos(u) * si, b0 * ci * np.ones_like(u), -2.0 * b0 * np.sin(u) * si], -1)


def relative_state(r1: ArrayLike, v1: ArrayLike, r2: ArrayLike, v2: ArrayLike,
                   a1: ArrayLike | None = None) -> tuple[Array, Array]:
    """Satellite 2 minus satellite 1 in satellite 1's orbital frame; rates seen in that rotating frame
    (the kernel's observe rel_pos / rel_vel, in numpy)."""
    A = orbit.orbital_frame_dcm(r1, v1)
    w = orbit.orbital_frame_rate(r1, v1, a1)
    dr = np.asarray(r2, dtype=float) - np.asarray(r1, dtype=float)
    dv = np.asarray(v2, dtype=float) - np.asarray(v1, dtype=float)
    rho = np.einsum("...ij,...j->...i", A, dr)
    rho_dot = np.einsum("...ij,...j->...i", A, dv) - np.cross(w, rho)
    return rho, rho_dot
