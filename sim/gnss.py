"""GNSS receiver and relative-navigation errors, vectorised over satellites.

Without this module the plant hands the flight nodes the exact ECI state
("GNSS") and the exact relative state ("inter-satellite link"). Here each is
corrupted by a first-order Gauss-Markov error per axis,

    e(t + dt) = phi e(t) + sqrt(1 - phi^2) sigma N(0, 1),   phi = exp(-dt / tau),

started from its stationary distribution N(0, sigma^2).
Why Gauss-Markov and not white noise: a GNSS navigation solution's errors
(broadcast ephemeris and clock, residual ionosphere, multipath, the receiver's
own filter) are correlated over minutes. White noise at the 1 s control rate
would average down in any downstream filter sqrt(N) times faster than the real
error does, and overstate the navigation accuracy. The first-order process has
a bounded stationary std sigma and an autocorrelation exp(-|lag| / tau); the
discretisation above is exact, so the statistics do not depend on the step.
tau = 0 (corr_s = 0) is the white limit: a fresh independent draw per
measurement (like the magnetometer's eta), and advance() draws nothing.

Draws: each receiver has its own Generator. sigma = 0 gives the exact value
and draws no random number at all (not even the initial state), so adding a
receiver with zero sigmas moves no stream. Order: position then velocity,
(n, 3) each, at construction (initial state) and in advance() (or in
measure() when white).

Not modelled: anisotropic errors (GNSS vertical/radial errors are larger than
horizontal ones), correlation between position and velocity errors (velocity
comes from Doppler, not from differentiating the position fix, so the two are
treated as independent), latency, cold-start time-to-first-fix.
"""
from __future__ import annotations

import math
import numbers
from typing import Any, Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

OUTAGES_KEY = "gnss_outages_s"


def _as_list(x: Any, message: str) -> list[Any]:
    """x as a list if it is a sequence (not text), else ValueError(message)."""
    if isinstance(x, (str, bytes)):
        raise ValueError(message)
    try:
        return list(x)
    except TypeError:
        raise ValueError(message) from None


def validate_outages(rows: Iterable[Any] | None, n_sats: int) -> tuple[tuple[int, float, float], ...]:
    """Check outage rows (sat, start_s, end_s) and return them normalised to (int, float, float).

    sat is 1-based, 0 = every satellite; the window is half-open [start_s, end_s)
    with 0 <= start_s < end_s, both finite. None or an empty sequence = no outage.
    Raises ValueError naming gnss_outages_s and the offending row.
    """
    if rows is None:
        return ()
    rows_list = _as_list(rows, f"{OUTAGES_KEY}: expected a sequence of (sat, start_s, end_s) rows, got {rows!r}")
    out: list[tuple[int, float, float]] = []
    for i, row in enumerate(rows_list):
        where = f"{OUTAGES_KEY}: row {i} {row!r}"
        vals = _as_list(row, f"{where}: expected (sat, start_s, end_s)")
        if len(vals) != 3:
            raise ValueError(f"{where}: expected 3 values (sat, start_s, end_s), got {len(vals)}")
        if not all(isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_)) for x in vals):
            raise ValueError(f"{where}: values must be numbers")
        sat_f, start, end = (float(x) for x in vals)
        if not all(math.isfinite(x) for x in (sat_f, start, end)):
            raise ValueError(f"{where}: values must be finite")
        if not sat_f.is_integer() or not 0 <= sat_f <= n_sats:
            raise ValueError(f"{where}: sat must be an integer in 0..{n_sats} (1-based, 0 = every satellite)")
        if start < 0.0:
            raise ValueError(f"{where}: start_s must be >= 0")
        if not start < end:
            raise ValueError(f"{where}: start_s must be < end_s")
        out.append((int(sat_f), start, end))
    return tuple(out)


def _nonneg(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
    return v


class _GaussMarkov:
    """Independent first-order Gauss-Markov errors of one shape (see the module docstring)."""

    def __init__(self, shape: tuple[int, ...], sigma: float, tau_s: float, rng: np.random.Generator) -> None:
        self.shape = shape
        self.sigma = sigma
        self.tau_s = tau_s
        self._rng = rng
        self.active = sigma > 0.0
        self.white = tau_s == 0.0
        # coloured: the state, from the stationary distribution; white: no state
        self._x: Array | None = None
        if self.active and not self.white:
            self._x = sigma * rng.standard_normal(shape)

    def sample(self) -> Array | None:
        """The error now (a fresh draw if white); None when sigma = 0 (exact, nothing drawn)."""
        if not self.active:
            return None
        if self._x is None:
            return self.sigma * self._rng.standard_normal(self.shape)
        return self._x

    def advance(self, dt_s: float) -> None:
        if self._x is None or dt_s == 0.0:
            return
        r = dt_s / self.tau_s
        # sqrt(1 - phi^2) via expm1: accurate for dt << tau
        self._x *= math.exp(-r)
        self._x += (self.sigma * math.sqrt(-math.expm1(-2.0 * r))) * self._rng.standard_normal(self.shape)


def _dt(dt_s: float) -> float:
    dt = float(dt_s)
    if not (math.isfinite(dt) and dt >= 0.0):
        raise ValueError(f"dt_s: must be a finite number of seconds >= 0, got {dt_s!r}")
    return dt


def _add(x: ArrayLike, shape: tuple[int, ...], name: str, err: Array | None) -> Array:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    return a.copy() if err is None else a + err


class GnssReceiver:
    """n GNSS receivers: ECI position/velocity with Gauss-Markov errors and outage windows.

    sigma_m, sigma_m_s: stationary std per ECI axis of the position and velocity
    errors; corr_s: their correlation time (0 = white). outages: rows
    (sat, start_s, end_s), see validate_outages(); during an outage valid is
    False for that satellite but the (erroneous) values are still returned, and
    the error process keeps running (it is a function of time, not of fixes).
    """

    def __init__(self, n: int, sigma_m: float, sigma_m_s: float, corr_s: float,
                 outages: Iterable[Any] | None, rng: np.random.Generator) -> None:
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
            raise ValueError(f"n: must be an integer >= 1, got {n!r}")
        self.n = int(n)
        self.sigma_m = _nonneg("gnss_sigma_m", sigma_m)
        self.sigma_m_s = _nonneg("gnss_sigma_m_s", sigma_m_s)
        self.corr_s = _nonneg("gnss_corr_s", corr_s)
        self.outages = validate_outages(outages, self.n)
        o = np.array(self.outages, dtype=float).reshape(-1, 3)
        self._o_start = o[:, 1]
        self._o_end = o[:, 2]
        sat = o[:, 0].astype(np.int64)
        # (k, n): which satellites each outage row covers
        self._o_mask = (sat[:, None] == 0) | (sat[:, None] == np.arange(1, self.n + 1)[None, :])
        self._pos = _GaussMarkov((self.n, 3), self.sigma_m, self.corr_s, rng)
        self._vel = _GaussMarkov((self.n, 3), self.sigma_m_s, self.corr_s, rng)

    def valid_at(self, t_s: float) -> NDArray[np.bool_]:
        """(n,) False for the satellites inside an outage window [start, end) at t_s."""
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"t_s: must be finite, got {t_s!r}")
        if self._o_mask.shape[0] == 0:
            return np.ones(self.n, dtype=np.bool_)
        on = (self._o_start <= t) & (t < self._o_end)
        return ~self._o_mask[on].any(axis=0)

    def measure(self, r_eci_m: ArrayLike, v_eci_m_s: ArrayLike, t_s: float) -> tuple[Array, Array, NDArray[np.bool_]]:
        """(r_meas (n, 3) m, v_meas (n, 3) m/s, valid (n,)) for the true ECI state at t_s (fresh arrays)."""
        valid = self.valid_at(t_s)
        shape = (self.n, 3)
        r = _add(r_eci_m, shape, "r_eci_m", self._pos.sample())
        v = _add(v_eci_m_s, shape, "v_eci_m_s", self._vel.sample())
        return r, v, valid

    def advance(self, dt_s: float) -> None:
        """Propagate the error processes over dt_s (exact discretisation; nothing drawn if white or sigma 0)."""
        dt = _dt(dt_s)
        self._pos.advance(dt)
        self._vel.advance(dt)


class RelativeNav:
    """Relative position/velocity (sat 2 - sat 1, sat 1's orbital frame) from differential GNSS over the ISL.

    Same Gauss-Markov error process as GnssReceiver, on the 3-vectors, per axis
    of sat 1's orbital frame. Why a separate process instead of the difference
    of the two receivers' errors: a differential solution from both receivers'
    raw observables cancels the errors common to two satellites a few km apart
    (ephemeris, clocks, most of the ionosphere), so its error is much smaller
    than, and not the difference of, the absolute errors.
    Assumption: the relative solution needs both receivers' observables at the
    same epoch, so it is valid only when GNSS is valid on both satellite 1 and
    satellite 2; the inter-satellite link itself is assumed always up and
    without latency (link outages are not modelled).
    """

    def __init__(self, sigma_m: float, sigma_m_s: float, corr_s: float, rng: np.random.Generator) -> None:
        self.sigma_m = _nonneg("rel_sigma_m", sigma_m)
        self.sigma_m_s = _nonneg("rel_sigma_m_s", sigma_m_s)
        self.corr_s = _nonneg("corr_s", corr_s)
        self._pos = _GaussMarkov((3,), self.sigma_m, self.corr_s, rng)
        self._vel = _GaussMarkov((3,), self.sigma_m_s, self.corr_s, rng)

    def measure(self, rel_pos_m: ArrayLike, rel_vel_m_s: ArrayLike,
                gnss_valid: ArrayLike) -> tuple[Array, Array, bool]:
        """(rel_pos_meas (3,) m, rel_vel_meas (3,) m/s, valid) ; valid = GNSS valid on sats 1 and 2."""
        g = np.asarray(gnss_valid, dtype=np.bool_)
        if g.ndim != 1 or g.shape[0] < 2:
            raise ValueError(f"gnss_valid: expected shape (n,) with n >= 2, got {g.shape}")
        p = _add(rel_pos_m, (3,), "rel_pos_m", self._pos.sample())
        v = _add(rel_vel_m_s, (3,), "rel_vel_m_s", self._vel.sample())
        return p, v, bool(g[0] and g[1])

    def advance(self, dt_s: float) -> None:
        """Propagate the error processes over dt_s."""
        dt = _dt(dt_s)
        self._pos.advance(dt)
        self._vel.advance(dt)


__all__ = ["GnssReceiver", "RelativeNav", "validate_outages"]
