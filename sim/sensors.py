"""Magnetometer (15) and magnetorquers, vectorised over satellites.

Magnetometer: B~ = M A B + dB + eta_B with M = (I + diag(s)) R(phi) the
calibration-error matrix (scale-factor errors s per sensor axis, misalignment
rotation vector phi from body to sensor axes), dB = dB_fixed + dB_rw the bias
(a deterministic residual, e.g. the satellite's own electronics, plus a random
initial bias that then walks: dB_rw' = eta_dB), eta_B white with sigma per
axis; the reading is clipped to +-full scale and quantised to the LSB. Default
LSB 14.6 nT and full scale 400 uT are those of a common 3-axis MEMS
magnetometer (LIS3MDL at +-4 gauss, 6842 LSB/gauss). A sample is invalid when it
was dropped (dropout probability) or an axis hit the full scale.
Magnetorquers: per-axis saturation of the commanded dipole at +-m_max.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import _kernels as k
from sim import attitude as att

Array = NDArray[np.float64]


def saturate_per_axis(dipole_Am2: ArrayLike, m_max_Am2: float) -> Array:
    return np.clip(np.asarray(dipole_Am2, dtype=float), -m_max_Am2, m_max_Am2)


def misalignment_dcm(rotvec_rad: ArrayLike) -> Array:
    """Exact DCM A_sensor_body of a rotation vector phi (axis * angle), shape (..., 3, 3).

    Same convention as attitude.quat_to_dcm (A maps body coordinates into sensor
    coordinates): A = cos(t) I + (1 - cos(t)) e e^T - sin(t) [e x] with t = |phi|,
    so a sensor frame turned +90 deg about body z reads (B_y, -B_x, B_z).
    Exact rather than I - [phi x] so that a large test angle is still a rotation.
    """
    phi = np.asarray(rotvec_rad, dtype=float)
    ang = np.linalg.norm(phi, axis=-1)
    safe = np.where(ang > 0.0, ang, 1.0)
    axis = np.where((ang > 0.0)[..., None], phi / safe[..., None], np.array([0.0, 0.0, 1.0]))
    return att.quat_to_dcm(att.quat_from_axis_angle(axis, ang))


def _per_sat(name: str, value: ArrayLike, n: int) -> Array:
    """A (3,) value for every satellite or one (n, 3) row per satellite -> (n, 3), finite."""
    a = np.asarray(value, dtype=float)
    if a.shape not in ((3,), (n, 3)):
        raise ValueError(f"{name}: expected shape (3,) or ({n}, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: must be finite, got {a.tolist()}")
    return np.array(np.broadcast_to(a, (n, 3)))


class Magnetometer:
    """n magnetometers with their own bias states; rng_noise and rng_bias are separate streams.

    Calibration errors (keyword arguments, sensor axes, a (3,) value for every
    satellite or (n, 3) per satellite; the defaults model none):
    bias_fixed_T is added to the random initial bias (so bias_T is the total
    bias and the random walk starts from it); scale_error s and
    misalignment_rad phi form M = (I + diag(s)) R(phi) applied to the true
    body field before bias, noise, clipping and quantisation. They stand for
    what is left after calibration; a misalignment in particular looks exactly
    like an attitude error to magnetometer-only attitude determination.
    Byte compatibility: with all three zero nothing is added or multiplied
    (not even 0.0 or I, which could flip the sign of a zero) and the random
    streams draw exactly as without them.
    """

    def __init__(self, n: int, sigma_T: float, lsb_T: float, full_scale_T: float, bias0_sigma_T: float,
                 bias_rw_T_rt_s: float, dropout_prob: float, rng_noise: np.random.Generator,
                 rng_bias: np.random.Generator, *, bias_fixed_T: ArrayLike = (0.0, 0.0, 0.0),
                 scale_error: ArrayLike = (0.0, 0.0, 0.0),
                 misalignment_rad: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        self.n = n
        self.sigma_T = float(sigma_T)
        self.lsb_T = float(lsb_T)
        self.full_scale_T = float(full_scale_T)
        self.bias_rw_T_rt_s = float(bias_rw_T_rt_s)
        self.dropout_prob = float(dropout_prob)
        self._rng_noise = rng_noise
        self._rng_bias = rng_bias
        self.bias_fixed_T = _per_sat("bias_fixed_T", bias_fixed_T, n)
        self.scale_error = _per_sat("scale_error", scale_error, n)
        self.misalignment_rad = _per_sat("misalignment_rad", misalignment_rad, n)
        if np.any(self.scale_error <= -1.0):
            raise ValueError(f"scale_error: must be > -1 (a gain of 1 + s > 0), got {self.scale_error.tolist()}")
        self.bias_T = bias0_sigma_T * rng_bias.standard_normal((n, 3))
        if np.any(self.bias_fixed_T != 0.0):
            self.bias_T += self.bias_fixed_T
        # M (n, 3, 3), or None when it is exactly the identity (skip the product: bytes unchanged)
        self.cal_matrix: Array | None = None
        if np.any(self.scale_error != 0.0) or np.any(self.misalignment_rad != 0.0):
            self.cal_matrix = (1.0 + self.scale_error)[:, :, None] * misalignment_dcm(self.misalignment_rad)
        self._no_drop = np.zeros(n, dtype=np.bool_)

    def measure(self, b_body_T: Array) -> tuple[Array, Array]:
        """Reading (n, 3) and valid flags (n,) for the true body-frame field."""
        noise = self._rng_noise.standard_normal((self.n, 3))
        drop = self._no_drop
        if self.dropout_prob > 0.0:
            drop = self._rng_noise.random(self.n) < self.dropout_prob
        b = b_body_T
        if self.cal_matrix is not None:
            # (n, 3, 1) -> (n, 3) reshape keeps it C-contiguous: the kernel's compiled signature is reused
            b = np.matmul(self.cal_matrix, np.asarray(b_body_T, dtype=float)[:, :, None]).reshape(self.n, 3)
        meas = np.empty((self.n, 3))
        valid = np.empty(self.n, dtype=np.bool_)
        k.mag_measure(b, self.bias_T, noise, self.sigma_T, self.lsb_T, self.full_scale_T, drop, meas, valid)
        return meas, valid

    def advance(self, dt_s: float) -> None:
        """Bias random walk over dt: dB += sigma_rw sqrt(dt) N(0, 1)."""
        if self.bias_rw_T_rt_s > 0.0:
            self.bias_T += (self.bias_rw_T_rt_s * math.sqrt(dt_s)) * self._rng_bias.standard_normal((self.n, 3))
