"""Magnetometer (15) and magnetorquers, vectorised over satellites.

Magnetometer: B~ = A B + dB + eta_B, dB' = eta_dB (bias random walk), eta_B white
with sigma per axis; the reading is clipped to +-full scale and quantised to the
LSB. Default LSB 14.6 nT and full scale 400 uT are those of a common 3-axis MEMS
magnetometer (LIS3MDL at +-4 gauss, 6842 LSB/gauss). A sample is invalid when it
was dropped (dropout probability) or an axis hit the full scale.
Magnetorquers: per-axis saturation of the commanded dipole at +-m_max.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import _kernels as k

Array = NDArray[np.float64]


def saturate_per_axis(dipole_Am2: ArrayLike, m_max_Am2: float) -> Array:
    return np.clip(np.asarray(dipole_Am2, dtype=float), -m_max_Am2, m_max_Am2)


class Magnetometer:
    """n magnetometers with their own bias states; rng_noise and rng_bias are separate streams."""

    def __init__(self, n: int, sigma_T: float, lsb_T: float, full_scale_T: float, bias0_sigma_T: float,
                 bias_rw_T_rt_s: float, dropout_prob: float, rng_noise: np.random.Generator,
                 rng_bias: np.random.Generator) -> None:
        self.n = n
        self.sigma_T = float(sigma_T)
        self.lsb_T = float(lsb_T)
        self.full_scale_T = float(full_scale_T)
        self.bias_rw_T_rt_s = float(bias_rw_T_rt_s)
        self.dropout_prob = float(dropout_prob)
        self._rng_noise = rng_noise
        self._rng_bias = rng_bias
        self.bias_T = bias0_sigma_T * rng_bias.standard_normal((n, 3))
        self._no_drop = np.zeros(n, dtype=np.bool_)

    def measure(self, b_body_T: Array) -> tuple[Array, Array]:
        """Reading (n, 3) and valid flags (n,) for the true body-frame field."""
        noise = self._rng_noise.standard_normal((self.n, 3))
        drop = self._no_drop
        if self.dropout_prob > 0.0:
            drop = self._rng_noise.random(self.n) < self.dropout_prob
        meas = np.empty((self.n, 3))
        valid = np.empty(self.n, dtype=np.bool_)
        k.mag_measure(b_body_T, self.bias_T, noise, self.sigma_T, self.lsb_T, self.full_scale_T, drop, meas, valid)
        return meas, valid

    def advance(self, dt_s: float) -> None:
        """Bias random walk over dt: dB += sigma_rw sqrt(dt) N(0, 1)."""
        if self.bias_rw_T_rt_s > 0.0:
            self.bias_T += (self.bias_rw_T_rt_s * math.sqrt(dt_s)) * self._rng_bias.standard_normal((self.n, 3))
