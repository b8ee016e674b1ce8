"""Compiled inner loop of the truth plant (numba).

Why numba: the closed loop calls sensors() + step(1 s) 43,200 times per 12 h run.
The same RK4 step written as vectorised numpy over two satellites costs about
0.6 ms (python -m sim.bench.numpy_rk4_bench), four times the per-step budget,
because every numpy call on a (2, 3) array costs ~1 us of overhead. Compiled,
the whole step costs a few microseconds. These kernels are the plant's only copy of its
dynamics (orbit, attitude, drag, field); sim/ calls them for analysis too (orbit.gravity_accel,
field.dipole, ...). The tests compare them with independent numpy closed forms
(tests/py/reference_dynamics.py), ppigrf, and Basilisk-derived vectors.

All kernel code lives in this one module on purpose: numba's on-disk cache
(cache=True) is invalidated per source file, so a kernel split over several
modules could keep a stale compiled callee after an edit.

State row (13): r_eci (3) m, v_eci (3) m/s, q_body_eci (x, y, z, w) with
A(q) = A_body_eci, omega (3) = absolute body rate in body axes, rad/s.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# ---- parameter vector layout (float64 array P) -------------------------------
# The one table of the kernel's parameters, in order: (name, entries, meaning). The offsets
# P_<name> and P_SIZE follow from it once, at import, as plain module-level ints: numba
# freezes such globals into the compiled code as constants, so P[P_MU] costs what P[0] did.
# The plant fills P by name through pack_params (sim/plant.py kernel_params), never by index.
PARAM_LAYOUT: tuple[tuple[str, int, str], ...] = (
    ("MU", 1, "gravitational parameter of the Earth, m^3/s^2"),
    ("RE", 1, "equatorial radius of the Earth (J2, exponential atmosphere), m"),
    ("J2", 1, "J2 zonal coefficient"),
    ("USE_J2", 1, "1: J2 in the gravity"),
    ("OMEGA_E", 1, "Earth rotation rate, rad/s"),
    ("THETA0", 1, "ECEF -> ECI angle at t = 0, rad"),
    ("FIELD", 1, "FIELD_DIPOLE or FIELD_SH"),
    ("G", 3, "dipole Gauss vector (g11, h11, g10) in ECEF, T"),
    ("RREF", 1, "field reference radius, m"),
    ("DRAG_ON", 1, "1: drag force in the orbit"),
    ("DIFF_DRAG", 1, "1: area S0 + dS sin(alpha); 0: S0 for every satellite"),
    ("COROT", 1, "1: airflow relative to an atmosphere co-rotating with the Earth"),
    ("CA", 1, "drag coefficient of the paper's law (1)"),
    ("S0", 1, "smallest area of the paper's law, m^2"),
    ("DS", 1, "area added broadside in the paper's law, m^2"),
    ("MASS", 1, "mass, kg"),
    ("ATM", 1, "ATM_HELD (density per row from RHO) or ATM_EXP"),
    ("RHO_REF", 1, "exponential atmosphere: density at H_REF, kg/m^3"),
    ("H_REF", 1, "exponential atmosphere: reference altitude, m"),
    ("H_SCALE", 1, "exponential atmosphere: scale height, m"),
    ("GG_ON", 1, "1: gravity-gradient torque"),
    ("M_MAX", 1, "torquer saturation per axis, A m^2"),
    ("J", 9, "inertia tensor, row-major, kg m^2"),
    ("JINV", 9, "its inverse, row-major"),
    ("DRAG_MODEL", 1, "DRAG_PAPER or DRAG_FACET"),
    ("CDA", 6, "Cd x area of the faces +x, -x, +y, -y, +z, -z (facet model), m^2"),
    ("HALF", 3, "half edge lengths of the box, body x, y, z, m"),
    ("COM", 3, "centre of mass minus geometric centre, body axes, m"),
    ("AERO_TQ", 1, "1: aerodynamic torque about the centre of mass in the attitude dynamics"),
    ("RES_DIP", 3, "residual (permanent) magnetic dipole of the body, A m^2"),
)


def _layout_offsets(layout: tuple[tuple[str, int, str], ...]) -> tuple[dict[str, int], int]:
    offsets: dict[str, int] = {}
    at = 0
    for name, size, _ in layout:
        if name in offsets or size < 1:
            raise ValueError(f"PARAM_LAYOUT: {name!r} repeated or of size {size}")
        offsets[name] = at
        at += size
    return offsets, at


PARAM_OFFSETS, P_SIZE = _layout_offsets(PARAM_LAYOUT)
PARAM_SIZES = {name: size for name, size, _ in PARAM_LAYOUT}
globals().update({f"P_{name}": off for name, off in PARAM_OFFSETS.items()})


def pack_params(values: dict[str, object], partial: bool = False) -> np.ndarray:
    """The kernel's P from {name: value} (names of PARAM_LAYOUT, values of its sizes).

    Every name must be given unless partial (then the missing entries are 0): a parameter
    added to the layout and forgotten by a caller fails here rather than reading 0."""
    unknown = sorted(set(values) - set(PARAM_OFFSETS))
    missing = [] if partial else [name for name in PARAM_OFFSETS if name not in values]
    if unknown or missing:
        raise ValueError(f"kernel parameters: unknown {unknown}, missing {missing}")
    P = np.zeros(P_SIZE)
    for name, v in values.items():
        a = np.asarray(v, dtype=np.float64).ravel()
        if a.size != PARAM_SIZES[name]:
            raise ValueError(f"kernel parameter {name}: expected {PARAM_SIZES[name]} values, got {a.size}")
        P[PARAM_OFFSETS[name]:PARAM_OFFSETS[name] + a.size] = a
    return P

FIELD_DIPOLE = 0.0
FIELD_SH = 1.0
DRAG_PAPER = 0.0
DRAG_FACET = 1.0
ATM_HELD = 0.0
ATM_EXP = 1.0

N_STATE = 13
ROT_STEP_MAX_RAD = 0.2   # largest body rotation in one RK4 step of advance(), rad
ROT_NSUB_MAX = 1000      # at most this many times the max_step count (200 rad/s at 1 s: no structure spins so)

# columns of observe()'s env output
ENV_RHO = 0
ENV_AIRSPEED = 1
ENV_CDA = 2
ENV_TQ = 3            # 3 entries
ENV_SIZE = 6

# status codes returned by the kernels
OK = 0
ERR_DIPOLE_NONFINITE = 1
ERR_STATE_NONFINITE = 2


@njit(cache=True)
def quat_dcm(qx: float, qy: float, qz: float, qw: float):
    """A = (w^2 - |v|^2) I + 2 v v^T - 2 w [v x]  (fsw_quat_to_dcm)."""
    a00 = qw * qw + qx * qx - qy * qy - qz * qz
    a01 = 2.0 * (qx * qy + qw * qz)
    a02 = 2.0 * (qx * qz - qw * qy)
    a10 = 2.0 * (qx * qy - qw * qz)
    a11 = qw * qw - qx * qx + qy * qy - qz * qz
    a12 = 2.0 * (qy * qz + qw * qx)
    a20 = 2.0 * (qx * qz + qw * qy)
    a21 = 2.0 * (qy * qz - qw * qx)
    a22 = qw * qw - qx * qx - qy * qy + qz * qz
    return a00, a01, a02, a10, a11, a12, a20, a21, a22


@njit(cache=True)
def dcm_quat(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """Shepperd's method, w >= 0 (fsw_dcm_to_quat)."""
    tr = a00 + a11 + a22
    if tr >= a00 and tr >= a11 and tr >= a22:
        s = 2.0 * math.sqrt(1.0 + tr)
        qw = 0.25 * s
        qx = (a12 - a21) / s
        qy = (a20 - a02) / s
        qz = (a01 - a10) / s
    elif a00 >= a11 and a00 >= a22:
        s = 2.0 * math.sqrt(1.0 + a00 - a11 - a22)
        qx = 0.25 * s
        qw = (a12 - a21) / s
        qy = (a01 + a10) / s
        qz = (a02 + a20) / s
    elif a11 >= a22:
        s = 2.0 * math.sqrt(1.0 + a11 - a00 - a22)
        qy = 0.25 * s
        qw = (a20 - a02) / s
        qx = (a01 + a10) / s
        qz = (a12 + a21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + a22 - a00 - a11)
        qz = 0.25 * s
        qw = (a01 - a10) / s
        qx = (a02 + a20) / s
        qy = (a12 + a21) / s
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if qw < 0.0:
        n = -n
    return qx / n, qy / n, qz / n, qw / n


@njit(cache=True)
def dcm_quat_rows(A, out):
    """dcm_quat of every matrix of A (n, 3, 3) into out (n, 4)."""
    for i in range(A.shape[0]):
        m = A[i]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = dcm_quat(m[0, 0], m[0, 1], m[0, 2], m[1, 0], m[1, 1], m[1, 2],
                                                              m[2, 0], m[2, 1], m[2, 2])


@njit(cache=True)
def gravity_accel(rx, ry, rz, P):
    """Two-body plus optional J2, ECI (Earth rotation axis = ECI z)."""
    r2 = rx * rx + ry * ry + rz * rz
    r = math.sqrt(r2)
    k = -P[P_MU] / (r2 * r)
    ax = k * rx
    ay = k * ry
    az = k * rz
    if P[P_USE_J2] != 0.0:
        re2 = P[P_RE] * P[P_RE]
        f = -1.5 * P[P_J2] * P[P_MU] * re2 / (r2 * r2 * r)
        zr2 = 5.0 * rz * rz / r2
        ax += f * rx * (1.0 - zr2)
        ay += f * ry * (1.0 - zr2)
        az += f * rz * (3.0 - zr2)
    return ax, ay, az


@njit(cache=True)
def density(r, rho_row, P):
    if P[P_ATM] == ATM_EXP:
        return P[P_RHO_REF] * math.exp(-(r - P[P_RE] - P[P_H_REF]) / P[P_H_SCALE])
    return rho_row


@njit(cache=True)
def airflow(rx, ry, rz, vx, vy, vz, P):
    """Velocity of the satellite relative to the atmosphere, ECI."""
    if P[P_COROT] != 0.0:
        we = P[P_OMEGA_E]
        return vx + we * ry, vy - we * rx, vz
    return vx, vy, vz


@njit(cache=True)
def aero(rx, ry, rz, vx, vy, vz, a00, a01, a02, a10, a11, a12, a20, a21, a22, rho_row, P):
    """Aerodynamic acceleration (ECI) and torque about the centre of mass (body axes) of one satellite.

    a00..a22 = A_body_eci. The force is along the airflow u (velocity relative to the
    atmosphere): a = -1/2 rho |u| u CdA / m, with the drag area CdA of the model:
    - DRAG_PAPER, (1): Ca (S0 + dS sin alpha), applied at the geometric centre;
    - DRAG_FACET: a convex box of six flat plates (no shadowing), each lit plate i
      (outward normal n_i . u > 0) adds Cd_i A_i cos(incidence) and pushes at its centroid
      c_i (as Basilisk's facet drag does). Torque = sum (c_i - com) x F_i.
    Returns (ax, ay, az, tx, ty, tz, sin alpha, cos alpha, CdA), alpha = angle between u and body z.
    """
    ux, uy, uz = airflow(rx, ry, rz, vx, vy, vz, P)
    spd = math.sqrt(ux * ux + uy * uy + uz * uz)
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    rho = density(r, rho_row, P)
    tx = 0.0
    ty = 0.0
    tz = 0.0
    if P[P_DRAG_MODEL] == DRAG_FACET:
        bx = (a00 * ux + a01 * uy + a02 * uz) / spd
        by = (a10 * ux + a11 * uy + a12 * uz) / spd
        bz = (a20 * ux + a21 * uy + a22 * uz) / spd
        cx = P[P_CDA] if bx > 0.0 else P[P_CDA + 1]
        cy = P[P_CDA + 2] if by > 0.0 else P[P_CDA + 3]
        cz = P[P_CDA + 4] if bz > 0.0 else P[P_CDA + 5]
        cda = cx * abs(bx) + cy * abs(by) + cz * abs(bz)
        ca = min(abs(bz), 1.0)
        sa = math.sqrt(1.0 - ca * ca)
        if P[P_AERO_TQ] != 0.0:
            # sum_i w_i c_i with w_i = Cd_i A_i |b_i| and c_i = sign(b_i) half_i e_i
            wx = cx * bx * P[P_HALF] - cda * P[P_COM]
            wy = cy * by * P[P_HALF + 1] - cda * P[P_COM + 1]
            wz = cz * bz * P[P_HALF + 2] - cda * P[P_COM + 2]
            q = -0.5 * rho * spd * spd
            tx = q * (wy * bz - wz * by)
            ty = q * (wz * bx - wx * bz)
            tz = q * (wx * by - wy * bx)
    else:
        ca = abs(a20 * ux + a21 * uy + a22 * uz) / spd
        if ca > 1.0:
            ca = 1.0
        sa = math.sqrt(1.0 - ca * ca)
        area = P[P_S0]
        if P[P_DIFF_DRAG] != 0.0:
            area += P[P_DS] * sa
        cda = P[P_CA] * area
        if P[P_AERO_TQ] != 0.0:
            # force at the geometric centre: torque = (0 - com) x F = q CdA com x b
            bx = (a00 * ux + a01 * uy + a02 * uz) / spd
            by = (a10 * ux + a11 * uy + a12 * uz) / spd
            bz = (a20 * ux + a21 * uy + a22 * uz) / spd
            q = 0.5 * rho * spd * spd * cda
            tx = q * (P[P_COM + 1] * bz - P[P_COM + 2] * by)
            ty = q * (P[P_COM + 2] * bx - P[P_COM] * bz)
            tz = q * (P[P_COM] * by - P[P_COM + 1] * bx)
        k = -0.5 * P[P_CA] * rho * area * spd / P[P_MASS]
        return k * ux, k * uy, k * uz, tx, ty, tz, sa, ca, cda
    k = -0.5 * rho * cda * spd / P[P_MASS]
    return k * ux, k * uy, k * uz, tx, ty, tz, sa, ca, cda


@njit(cache=True)
def dipole_field_eci(rx, ry, rz, c, s, P):
    """B = (a^3 / r^5) (3 (g.r) r - r^2 g), g = (g11, h11, g10) rotated ECEF -> ECI by theta(t).

    c, s = cos, sin of the Earth rotation angle theta(t) (computed once per stage time).
    """
    gx = c * P[P_G] - s * P[P_G + 1]
    gy = s * P[P_G] + c * P[P_G + 1]
    gz = P[P_G + 2]
    r2 = rx * rx + ry * ry + rz * rz
    r = math.sqrt(r2)
    a = P[P_RREF]
    f = a * a * a / (r2 * r2 * r)
    gr3 = 3.0 * (gx * rx + gy * ry + gz * rz)
    return f * (gr3 * rx - r2 * gx), f * (gr3 * ry - r2 * gy), f * (gr3 * rz - r2 * gz)


@njit(cache=True)
def sh_field_ecef(x, y, z, G, H, a):
    """Internal spherical-harmonic field, ECEF Cartesian, T.

    G, H: Schmidt semi-normalised Gauss coefficients [n, m] (T) already multiplied
    by the Schmidt factors, so the recursion below uses Gauss-normalised Legendre
    functions (the classic recursion in Wertz, Spacecraft Attitude Determination
    and Control, appendix H). Near the poles B_phi is taken with sin(theta)
    clamped to 1e-12 (no orbit here reaches it).
    """
    nmax = G.shape[0] - 1
    rho2 = x * x + y * y
    r = math.sqrt(rho2 + z * z)
    rho = math.sqrt(rho2)
    ct = z / r
    st = rho / r
    if rho > 0.0:
        cp = x / rho
        sp = y / rho
    else:
        cp = 1.0
        sp = 0.0
    Pn = np.zeros((nmax + 1, nmax + 1))
    dPn = np.zeros((nmax + 1, nmax + 1))
    cm = np.empty(nmax + 1)
    sm = np.empty(nmax + 1)
    cm[0] = 1.0
    sm[0] = 0.0
    for m in range(1, nmax + 1):
        cm[m] = cm[m - 1] * cp - sm[m - 1] * sp
        sm[m] = sm[m - 1] * cp + cm[m - 1] * sp
    Pn[0, 0] = 1.0
    for n in range(1, nmax + 1):
        for m in range(0, n + 1):
            if n == m:
                Pn[n, n] = st * Pn[n - 1, n - 1]
                dPn[n, n] = st * dPn[n - 1, n - 1] + ct * Pn[n - 1, n - 1]
            elif n == 1:
                Pn[1, 0] = ct
                dPn[1, 0] = -st
            else:
                k = ((n - 1) * (n - 1) - m * m) / ((2.0 * n - 1.0) * (2.0 * n - 3.0))
                Pn[n, m] = ct * Pn[n - 1, m] - k * Pn[n - 2, m]
                dPn[n, m] = ct * dPn[n - 1, m] - st * Pn[n - 1, m] - k * dPn[n - 2, m]
    ar = a / r
    arn = ar * ar
    br = 0.0
    bt = 0.0
    bp = 0.0
    for n in range(1, nmax + 1):
        arn *= ar
        for m in range(0, n + 1):
            gc = G[n, m] * cm[m] + H[n, m] * sm[m]
            br += (n + 1) * arn * gc * Pn[n, m]
            bt -= arn * gc * dPn[n, m]
            bp -= arn * m * (H[n, m] * cm[m] - G[n, m] * sm[m]) * Pn[n, m]
    bp /= max(st, 1e-12)
    bx = br * st * cp + bt * ct * cp - bp * sp
    by = br * st * sp + bt * ct * sp + bp * cp
    bz = br * ct - bt * st
    return bx, by, bz


@njit(cache=True)
def earth_angle(t, P):
    th = P[P_THETA0] + P[P_OMEGA_E] * t
    return math.cos(th), math.sin(th)


@njit(cache=True)
def field_eci(rx, ry, rz, c, s, P, G, H):
    """Field in ECI; c, s = cos, sin of the Earth rotation angle at this time."""
    if P[P_FIELD] == FIELD_SH:
        bex, bey, bez = sh_field_ecef(c * rx + s * ry, -s * rx + c * ry, rz, G, H, P[P_RREF])
        return c * bex - s * bey, s * bex + c * bey, bez
    return dipole_field_eci(rx, ry, rz, c, s, P)


@njit(cache=True)
def field_rows(R, T, P, G, H, out):
    """Field (ECI) of P's model at positions R (n, 3) and times T (n,): the plant's evaluation, for analysis."""
    for i in range(R.shape[0]):
        c, s = earth_angle(T[i], P)
        out[i, 0], out[i, 1], out[i, 2] = field_eci(R[i, 0], R[i, 1], R[i, 2], c, s, P, G, H)


@njit(cache=True)
def gravity_rows(R, P, out):
    """gravity_accel of every row of R (n, 3)."""
    for i in range(R.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = gravity_accel(R[i, 0], R[i, 1], R[i, 2], P)


@njit(cache=True)
def deriv(cth, sth, x, m, tau, rho_row, P, G, H, d):
    """d = dx/dt for one state row (see module docstring); cth, sth = cos, sin theta(t)."""
    rx, ry, rz = x[0], x[1], x[2]
    vx, vy, vz = x[3], x[4], x[5]
    qx, qy, qz, qw = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = quat_dcm(qx, qy, qz, qw)
    ax, ay, az = gravity_accel(rx, ry, rz, P)
    atx = 0.0
    aty = 0.0
    atz = 0.0
    if P[P_DRAG_ON] != 0.0:
        dax, day, daz, atx, aty, atz, _, _, _ = aero(rx, ry, rz, vx, vy, vz, a00, a01, a02, a10, a11, a12,
                                                    a20, a21, a22, rho_row, P)
        ax += dax
        ay += day
        az += daz
    d[0] = vx
    d[1] = vy
    d[2] = vz
    d[3] = ax
    d[4] = ay
    d[5] = az
    # torques, body axes
    bex, bey, bez = field_eci(rx, ry, rz, cth, sth, P, G, H)
    bbx = a00 * bex + a01 * bey + a02 * bez
    bby = a10 * bex + a11 * bey + a12 * bez
    bbz = a20 * bex + a21 * bey + a22 * bez
    tx = m[1] * bbz - m[2] * bby + tau[0]
    ty = m[2] * bbx - m[0] * bbz + tau[1]
    tz = m[0] * bby - m[1] * bbx + tau[2]
    if P[P_AERO_TQ] != 0.0:
        tx += atx
        ty += aty
        tz += atz
    J = P[P_J:P_J + 9]
    if P[P_GG_ON] != 0.0:
        r2 = rx * rx + ry * ry + rz * rz
        r = math.sqrt(r2)
        ux = (a00 * rx + a01 * ry + a02 * rz) / r
        uy = (a10 * rx + a11 * ry + a12 * rz) / r
        uz = (a20 * rx + a21 * ry + a22 * rz) / r
        jx = J[0] * ux + J[1] * uy + J[2] * uz
        jy = J[3] * ux + J[4] * uy + J[5] * uz
        jz = J[6] * ux + J[7] * uy + J[8] * uz
        k = 3.0 * P[P_MU] / (r2 * r)
        tx += k * (uy * jz - uz * jy)
        ty += k * (uz * jx - ux * jz)
        tz += k * (ux * jy - uy * jx)
    hx = J[0] * wx + J[1] * wy + J[2] * wz
    hy = J[3] * wx + J[4] * wy + J[5] * wz
    hz = J[6] * wx + J[7] * wy + J[8] * wz
    ex = tx - (wy * hz - wz * hy)
    ey = ty - (wz * hx - wx * hz)
    ez = tz - (wx * hy - wy * hx)
    Ji = P[P_JINV:P_JINV + 9]
    d[10] = Ji[0] * ex + Ji[1] * ey + Ji[2] * ez
    d[11] = Ji[3] * ex + Ji[4] * ey + Ji[5] * ez
    d[12] = Ji[6] * ex + Ji[7] * ey + Ji[8] * ez
    # (10): qdot = 1/2 (q0 w + q x w), q0dot = -1/2 q.w
    d[6] = 0.5 * (qw * wx + qy * wz - qz * wy)
    d[7] = 0.5 * (qw * wy + qz * wx - qx * wz)
    d[8] = 0.5 * (qw * wz + qx * wy - qy * wx)
    d[9] = -0.5 * (qx * wx + qy * wy + qz * wz)


@njit(cache=True)
def _stage_angles(t, h, P, cs):
    cs[0], cs[1] = earth_angle(t, P)
    cs[2], cs[3] = earth_angle(t + 0.5 * h, P)
    cs[4], cs[5] = earth_angle(t + h, P)


@njit(cache=True)
def _block_angles(t0, h, b0, nb, P, cs):
    """_stage_angles of the steps b0 .. b0 + nb - 1 of length h from t0 into cs[0 .. nb - 1]."""
    for k in range(nb):
        _stage_angles(t0 + (b0 + k) * h, h, P, cs[k])


@njit(cache=True)
def _rk4_scratch():
    """Work rows k1, k2, k3, k4 and the stage state of _rk4_row."""
    return np.empty(N_STATE), np.empty(N_STATE), np.empty(N_STATE), np.empty(N_STATE), np.empty(N_STATE)


@njit(cache=True)
def _rk4_row(cs, h, x, m, tau, rho_row, P, G, H, k1, k2, k3, k4, xt):
    """One RK4 step; cs = (cos, sin) of theta at t, t + h/2, t + h (shared by all rows)."""
    deriv(cs[0], cs[1], x, m, tau, rho_row, P, G, H, k1)
    for j in range(N_STATE):
        xt[j] = x[j] + 0.5 * h * k1[j]
    deriv(cs[2], cs[3], xt, m, tau, rho_row, P, G, H, k2)
    for j in range(N_STATE):
        xt[j] = x[j] + 0.5 * h * k2[j]
    deriv(cs[2], cs[3], xt, m, tau, rho_row, P, G, H, k3)
    for j in range(N_STATE):
        xt[j] = x[j] + h * k3[j]
    deriv(cs[4], cs[5], xt, m, tau, rho_row, P, G, H, k4)
    for j in range(N_STATE):
        x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    qn = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    for j in range(6, 10):
        x[j] /= qn


@njit(cache=True)
def advance(X, t, dt_off, dt_on, max_step, M_cmd, M_applied, TAU, RHO, P, G, H):
    """Advance every row of X in place by dt_off (torquers off) then dt_on (M held).

    M_cmd is saturated per axis to +-P[P_M_MAX] into M_applied. The body's residual
    dipole P[P_RES_DIP] acts in both segments (it is permanent, not a torquer). Each
    segment is split into equal RK4 steps no longer than max_step, and more when a body turns by
    more than ROT_STEP_MAX_RAD in one. Returns a status code.
    """
    n = X.shape[0]
    mmax = P[P_M_MAX]
    for i in range(n):
        for j in range(3):
            c = M_cmd[i, j]
            if not math.isfinite(c):
                return ERR_DIPOLE_NONFINITE
            M_applied[i, j] = min(max(c, -mmax), mmax)
    k1, k2, k3, k4, xt = _rk4_scratch()
    res = P[P_RES_DIP:P_RES_DIP + 3]
    m_off = np.empty(3)
    m_on = np.empty(3)
    for j in range(3):
        m_off[j] = 0.0 + res[j]
    cs = np.empty(6)
    tt = t
    for seg in range(2):
        dur = dt_off if seg == 0 else dt_on
        if dur <= 0.0:
            continue
        nsub = int(math.ceil(dur / max_step - 1e-9))
        # A fast tumble (a free body under a steady torque spins up without bound) needs shorter
        # steps: RK4's error grows as (|omega| h)^4 and diverges near |omega| h ~ 3. The step count
        # follows the fastest row's rate at the segment start, so |omega| h stays <= ROT_STEP_MAX_RAD
        # (the accuracy of 0.2 rad/s at 1 s, docs/sim.md); below that rate nothing changes.
        w2max = 0.0
        for i in range(n):
            w2 = X[i, 10] * X[i, 10] + X[i, 11] * X[i, 11] + X[i, 12] * X[i, 12]
            if w2 > w2max:
                w2max = w2
        if w2max * dur * dur > ROT_STEP_MAX_RAD * ROT_STEP_MAX_RAD * nsub * nsub and math.isfinite(w2max):
            nsub = max(nsub, min(int(math.ceil(math.sqrt(w2max) * dur / ROT_STEP_MAX_RAD)), nsub * ROT_NSUB_MAX))
        if nsub < 1:
            nsub = 1
        h = dur / nsub
        for k in range(nsub):
            _stage_angles(tt + k * h, h, P, cs)
            for i in range(n):
                if seg == 0:
                    mi = m_off
                else:
                    for j in range(3):
                        m_on[j] = M_applied[i, j] + res[j]
                    mi = m_on
                _rk4_row(cs, h, X[i], mi, TAU[i], RHO[i], P, G, H, k1, k2, k3, k4, xt)
        tt += dur
    for i in range(n):
        for j in range(N_STATE):
            if not math.isfinite(X[i, j]):
                return ERR_STATE_NONFINITE
    return OK


_BLOCK = 4096   # steps per block of precomputed Earth-rotation angles (196 kB)


@njit(cache=True)
def propagate(X, t0, h, nsteps, M, TAU, RHO, P, G, H):
    """nsteps fixed RK4 steps of every row with M and TAU held (benchmarks, analysis, batches).

    Rows are independent, so each row runs through a block of steps at a time (its state stays
    in registers/L1), with the Earth-rotation angles of the block computed once for all rows.
    """
    n = X.shape[0]
    k1, k2, k3, k4, xt = _rk4_scratch()
    cs = np.empty((min(nsteps, _BLOCK), 6))
    for b0 in range(0, nsteps, _BLOCK):
        nb = min(_BLOCK, nsteps - b0)
        _block_angles(t0, h, b0, nb, P, cs)
        for i in range(n):
            for k in range(nb):
                _rk4_row(cs[k], h, X[i], M[i], TAU[i], RHO[i], P, G, H, k1, k2, k3, k4, xt)


@njit(cache=True, parallel=True)
def propagate_batch(X, t0, h, nsteps, M, TAU, RHO, P, G, H):
    """propagate with the rows spread over threads (Monte Carlo batches); bit-identical results."""
    n = X.shape[0]
    cs = np.empty((min(nsteps, _BLOCK), 6))
    for b0 in range(0, nsteps, _BLOCK):
        nb = min(_BLOCK, nsteps - b0)
        _block_angles(t0, h, b0, nb, P, cs)
        for i in prange(n):
            k1, k2, k3, k4, xt = _rk4_scratch()
            for k in range(nb):
                _rk4_row(cs[k], h, X[i], M[i], TAU[i], RHO[i], P, G, H, k1, k2, k3, k4, xt)


@njit(cache=True)
def orbital_frame(rx, ry, rz, vx, vy, vz):
    """Rows x, y, z of the orbital frame in ECI (interfaces.md) and |h|, |r|."""
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    zx, zy, zz = rx / r, ry / r, rz / r
    hx, hy, hz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    hn = math.sqrt(hx * hx + hy * hy + hz * hz)
    yx, yy, yz = hx / hn, hy / hn, hz / hn
    xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx
    return xx, xy, xz, yx, yy, yz, zx, zy, zz, hn, r


@njit(cache=True)
def frame_rate(hn, r, yx, yy, yz, ax, ay, az):
    """The orbital frame's rate (0, h/r^2, r a_n/h) in its own axes: returns (w_y, w_z).

    hn = |r x v|, r = |r|, y = the orbit normal (orbital_frame), a = the acceleration (a_n = a . y)."""
    an = ax * yx + ay * yy + az * yz
    return hn / (r * r), r * an / hn


@njit(cache=True)
def frame_rate_rows(R, V, A, out):
    """(0, w_y, w_z) of frame_rate for every state (R, V, acceleration A) (n, 3) into out (n, 3)."""
    for i in range(R.shape[0]):
        f = orbital_frame(R[i, 0], R[i, 1], R[i, 2], V[i, 0], V[i, 1], V[i, 2])
        out[i, 0] = 0.0
        out[i, 1], out[i, 2] = frame_rate(f[9], f[10], f[3], f[4], f[5], A[i, 0], A[i, 1], A[i, 2])


@njit(cache=True)
def orbital_frame_rows(R, V, out):
    """A_orb_eci (rows x, y, z of orbital_frame) of every state (R, V) (n, 3) into out (n, 3, 3)."""
    for i in range(R.shape[0]):
        f = orbital_frame(R[i, 0], R[i, 1], R[i, 2], V[i, 0], V[i, 1], V[i, 2])
        for j in range(9):
            out[i, j // 3, j % 3] = f[j]


@njit(cache=True)
def observe(X, t, RHO, P, G, H, q_bo, rate_bo, b_body, b_eci, alpha, drag_x, rel_pos, rel_vel, c1, env):
    """Truth quantities of every row; relative state of rows 1.. with respect to row 0.

    env (n, ENV_SIZE): density, airspeed |u|, drag area CdA and the aerodynamic torque
    (body axes) of each row (zero when P_AERO_TQ is off).

    q_bo: q_body_orb (A_body_orb = A_body_eci A_orb_eci^T); rate_bo: Omega = omega -
    A_body_orb omega_orb, with the orbital frame's own rate omega_orb = (0, h/r^2,
    r a_n / h) in orbital axes (a_n = non-central acceleration along the orbit
    normal: J2, drag). drag_x: drag acceleration along the satellite's own x_orb.
    rel_vel is the derivative seen in row 0's rotating orbital frame.
    """
    n = X.shape[0]
    cth, sth = earth_angle(t, P)
    ox0 = np.empty(n)
    oz0 = np.empty(n)
    frames = np.empty((n, 9))
    for i in range(n):
        x = X[i]
        rx, ry, rz, vx, vy, vz = x[0], x[1], x[2], x[3], x[4], x[5]
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = quat_dcm(x[6], x[7], x[8], x[9])
        xx, xy, xz, yx, yy, yz, zx, zy, zz, hn, r = orbital_frame(rx, ry, rz, vx, vy, vz)
        for j, v in enumerate((xx, xy, xz, yx, yy, yz, zx, zy, zz)):
            frames[i, j] = v
        ax, ay, az = gravity_accel(rx, ry, rz, P)
        dax, day, daz, atx, aty, atz, sa, ca, cda = aero(rx, ry, rz, vx, vy, vz, a00, a01, a02, a10, a11, a12,
                                                         a20, a21, a22, RHO[i], P)
        ux, uy, uz = airflow(rx, ry, rz, vx, vy, vz, P)
        env[i, ENV_RHO] = density(r, RHO[i], P)
        env[i, ENV_AIRSPEED] = math.sqrt(ux * ux + uy * uy + uz * uz)
        env[i, ENV_CDA] = cda
        env[i, ENV_TQ] = atx
        env[i, ENV_TQ + 1] = aty
        env[i, ENV_TQ + 2] = atz
        if P[P_DRAG_ON] == 0.0:
            dax = 0.0
            day = 0.0
            daz = 0.0
        ax += dax
        ay += day
        az += daz
        alpha[i] = math.atan2(sa, ca)
        drag_x[i] = dax * xx + day * xy + daz * xz
        w_y, w_z = frame_rate(hn, r, yx, yy, yz, ax, ay, az)
        ox0[i] = w_y
        oz0[i] = w_z
        # A_body_orb[i][j] = (row i of A_body_eci) . (row j of A_orb_eci)
        b00 = a00 * xx + a01 * xy + a02 * xz
        b01 = a00 * yx + a01 * yy + a02 * yz
        b02 = a00 * zx + a01 * zy + a02 * zz
        b10 = a10 * xx + a11 * xy + a12 * xz
        b11 = a10 * yx + a11 * yy + a12 * yz
        b12 = a10 * zx + a11 * zy + a12 * zz
        b20 = a20 * xx + a21 * xy + a22 * xz
        b21 = a20 * yx + a21 * yy + a22 * yz
        b22 = a20 * zx + a21 * zy + a22 * zz
        qx, qy, qz, qw = dcm_quat(b00, b01, b02, b10, b11, b12, b20, b21, b22)
        q_bo[i, 0] = qx
        q_bo[i, 1] = qy
        q_bo[i, 2] = qz
        q_bo[i, 3] = qw
        rate_bo[i, 0] = x[10] - (b01 * w_y + b02 * w_z)
        rate_bo[i, 1] = x[11] - (b11 * w_y + b12 * w_z)
        rate_bo[i, 2] = x[12] - (b21 * w_y + b22 * w_z)
        bex, bey, bez = field_eci(rx, ry, rz, cth, sth, P, G, H)
        b_eci[i, 0] = bex
        b_eci[i, 1] = bey
        b_eci[i, 2] = bez
        b_body[i, 0] = a00 * bex + a01 * bey + a02 * bez
        b_body[i, 1] = a10 * bex + a11 * bey + a12 * bez
        b_body[i, 2] = a20 * bex + a21 * bey + a22 * bez
    f = frames[0]
    w_y = ox0[0]
    w_z = oz0[0]
    r0 = math.sqrt(X[0, 0] ** 2 + X[0, 1] ** 2 + X[0, 2] ** 2)
    w0 = math.sqrt(P[P_MU] / (r0 * r0 * r0))
    for i in range(1, n):
        dx = X[i, 0] - X[0, 0]
        dy = X[i, 1] - X[0, 1]
        dz = X[i, 2] - X[0, 2]
        dvx = X[i, 3] - X[0, 3]
        dvy = X[i, 4] - X[0, 4]
        dvz = X[i, 5] - X[0, 5]
        px = f[0] * dx + f[1] * dy + f[2] * dz
        py = f[3] * dx + f[4] * dy + f[5] * dz
        pz = f[6] * dx + f[7] * dy + f[8] * dz
        # rotating-frame derivative: rho_dot = A dv - omega_orb x rho, omega_orb = (0, w_y, w_z)
        ux = f[0] * dvx + f[1] * dvy + f[2] * dvz - (w_y * pz - w_z * py)
        uy = f[3] * dvx + f[4] * dvy + f[5] * dvz - (w_z * px)
        uz = f[6] * dvx + f[7] * dvy + f[8] * dvz - (-w_y * px)
        rel_pos[i - 1, 0] = px
        rel_pos[i - 1, 1] = py
        rel_pos[i - 1, 2] = pz
        rel_vel[i - 1, 0] = ux
        rel_vel[i - 1, 1] = uy
        rel_vel[i - 1, 2] = uz
        c1[i - 1] = ux / w0 + 2.0 * pz
    return OK


@njit(cache=True)
def mag_measure(b_true, bias, noise, sigma, lsb, full_scale, drop, meas, valid):
    """(15): B~ = A B + dB + eta, clipped to +-full_scale, quantised to lsb.

    valid is False for a dropped sample or when any axis hits the full scale
    (a real sensor flags overflow); the clipped value is still reported.
    """
    n = b_true.shape[0]
    for i in range(n):
        ok = not drop[i]
        for j in range(3):
            v = b_true[i, j] + bias[i, j] + sigma * noise[i, j]
            if v >= full_scale:
                v = full_scale
                ok = False
            elif v <= -full_scale:
                v = -full_scale
                ok = False
            if lsb > 0.0:
                v = lsb * math.floor(v / lsb + 0.5)
            meas[i, j] = v
        valid[i] = ok
