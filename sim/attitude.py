"""Quaternion and rotation helpers (set-up, analysis, metrics) and the disturbance torque.

Conventions (interfaces.md, identical to fsw_math.c):
- quaternion q = [x, y, z, w], scalar last; A(q) = (w^2 - |v|^2) I + 2 v v^T - 2 w [v x]
  maps reference coordinates into body coordinates (A_body_ref);
- Shuster/Markley product: A(p (x) q) = A(p) A(q);
- kinematics (10) with the body rate relative to the reference frame in body axes.
The attitude dynamics ((6), (7), (10), (13)) exist once, in the compiled kernel
(sim/_kernels.py deriv); tests/py/reference_dynamics.py holds their numpy closed forms for the tests.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import _kernels as k
from sim import constants as c

Array = NDArray[np.float64]


def quat_mul(p: ArrayLike, q: ArrayLike) -> Array:
    """Shuster product: vec = p_w q_v + q_w p_v - p_v x q_v, w = p_w q_w - p_v . q_v."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pv, pw = p[..., :3], p[..., 3:4]
    qv, qw = q[..., :3], q[..., 3:4]
    vec = pw * qv + qw * pv - np.cross(pv, qv)
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([vec, w], axis=-1)


def quat_conj(q: ArrayLike) -> Array:
    q = np.asarray(q, dtype=float)
    return np.concatenate([-q[..., :3], q[..., 3:4]], axis=-1)


def quat_normalize(q: ArrayLike) -> Array:
    """Unit norm with w >= 0 (the representation fsw_quat_normalize returns)."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    s = np.where(q[..., 3:4] < 0.0, -1.0, 1.0)
    return q * s / n


def quat_to_dcm(q: ArrayLike) -> Array:
    """A(q) = (w^2 - |v|^2) I + 2 v v^T - 2 w [v x], shape (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    v = q[..., :3]
    w = q[..., 3]
    eye = np.eye(3)
    vvt = v[..., :, None] * v[..., None, :]
    vx = skew(v)
    return ((w * w - np.sum(v * v, axis=-1))[..., None, None] * eye + 2.0 * vvt
            - 2.0 * w[..., None, None] * vx)


def dcm_to_quat(a: ArrayLike) -> Array:
    """Inverse of quat_to_dcm (Shepperd, the kernel's dcm_quat), w >= 0, shape (..., 4)."""
    a = np.asarray(a, dtype=float)
    rows = np.ascontiguousarray(a.reshape(-1, 3, 3))
    out = np.empty((rows.shape[0], 4))
    k.dcm_quat_rows(rows, out)
    return out.reshape(a.shape[:-2] + (4,))


def skew(v: ArrayLike) -> Array:
    """[v x]: skew(v) @ u = v x u (note: the paper's W_v of (9) is -[v x])."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def quat_from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> Array:
    axis = np.asarray(axis, dtype=float)
    ang = np.asarray(angle_rad, dtype=float)[..., None]
    return np.concatenate([axis * np.sin(0.5 * ang), np.cos(0.5 * ang)], axis=-1)


def target_quaternion(alpha_rad: ArrayLike) -> Array:
    """q_target_orb of interfaces.md: z_t = cos(a) x_orb + sin(a) z_orb, x_t = y_orb, y_t = z_t x x_t."""
    a = np.asarray(alpha_rad, dtype=float)
    ca, sa = np.cos(a), np.sin(a)
    z = np.stack([ca, np.zeros_like(a), sa], -1)
    x = np.broadcast_to(np.array([0.0, 1.0, 0.0]), z.shape)
    y = np.cross(z, x)
    # rows of A_target_orb are the target axes in orbital coordinates
    return dcm_to_quat(np.stack([x, y, z], -2))


def random_quaternion(rng: np.random.Generator, size: int) -> Array:
    """Uniformly distributed rotations (normalised 4-D Gaussian), w >= 0."""
    return quat_normalize(rng.standard_normal((size, 4)))


DISTURBANCE_CASES = ("none", "gaussian", "const_gaussian", "const")


def disturbance_preset(case: str) -> tuple[float, float]:
    """(sigma per axis, constant per axis) in N m for the paper's three cases."""
    if case == "none":
        return 0.0, 0.0
    if case == "gaussian":
        return c.DIST_GAUSSIAN_SIGMA_NM, 0.0
    if case == "const_gaussian":
        return c.DIST_GAUSSIAN_SIGMA_NM, c.DIST_CONST_SMALL_NM
    if case == "const":
        return 0.0, c.DIST_CONST_LARGE_NM
    raise ValueError(f"disturbance: unknown case {case!r}; expected one of {DISTURBANCE_CASES}")


class DisturbanceTorque:
    """Unknown disturbance torque, body axes: constant vector + Gaussian sequence.

    The Gaussian part is piecewise constant: a new N(0, sigma^2) draw per axis every
    ``hold_s`` seconds (its correlation time). ``hold_s`` None means one draw per plant
    step. A hold shorter than the step is represented by one draw per step whose
    standard deviation is sigma sqrt(hold_s / dt): the sum of dt/hold_s independent
    draws each held hold_s gives the same angular impulse variance sigma^2 hold_s dt,
    so the rate random walk (what the attitude feels) is that of the finer sequence
    without integrating at hold_s. A hold longer than the step keeps the draw across
    steps until hold_s has elapsed.
    """

    def __init__(self, n: int, sigma_Nm: float, const_Nm: ArrayLike, rng: np.random.Generator,
                 hold_s: float | None = None) -> None:
        self.n = n
        self.sigma_Nm = float(sigma_Nm)
        self.const_Nm = np.broadcast_to(np.asarray(const_Nm, dtype=float), (n, 3)).copy()
        self.hold_s = None if hold_s is None else float(hold_s)
        self._rng = rng
        self._held = np.zeros((n, 3))
        self._held_left_s = 0.0

    def sample(self, dt_s: float | None = None) -> Array:
        """Torque to hold over the coming step of dt_s (needed when hold_s is set)."""
        if self.sigma_Nm <= 0.0:
            return self.const_Nm.copy()
        if self.hold_s is None or dt_s is None:
            return self.const_Nm + self.sigma_Nm * self._rng.standard_normal((self.n, 3))
        if self.hold_s < dt_s:
            scale = self.sigma_Nm * math.sqrt(self.hold_s / dt_s)
            return self.const_Nm + scale * self._rng.standard_normal((self.n, 3))
        if self._held_left_s <= 1e-9 * self.hold_s:
            self._held = self.sigma_Nm * self._rng.standard_normal((self.n, 3))
            self._held_left_s = self.hold_s
        self._held_left_s -= dt_s
        return self.const_Nm + self._held
