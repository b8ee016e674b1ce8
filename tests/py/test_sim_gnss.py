"""GNSS receiver and relative-navigation error models (sim/gnss.py).

Tolerances are 5 standard errors of the estimator (stated per test), so a
correct model fails about once in 10^6 per check, and a wrong discretisation
(e.g. Euler phi = 1 - dt/tau) or a wrong sigma is many standard errors off.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from sim.gnss import GnssReceiver, RelativeNav, validate_outages

R0 = np.array([6.7e6, -1.2e6, 0.3e6])
V0 = np.array([1.1e3, 7.5e3, 0.4e3])


def _truth(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.tile(R0, (n, 1)), np.tile(V0, (n, 1))


def _errors(rx: GnssReceiver, t_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    r, v = _truth(rx.n)
    rm, vm, _ = rx.measure(r, v, t_s)
    return rm - r, vm - v


def _rms_tol(n_samples: int) -> float:
    """5 standard errors of a RMS estimate relative to sigma: 5 / sqrt(2 N)."""
    return 5.0 / math.sqrt(2.0 * n_samples)


def test_stationary_std_at_start_and_after_many_steps() -> None:
    """Initialised from the stationary distribution and stays there under advance()."""
    n = 20000
    rx = GnssReceiver(n, 5.0, 0.05, 300.0, (), np.random.default_rng(10))
    # R0 ~ 7e6 m: r_meas - r carries ~1e-9 m of rounding, negligible against 5 m
    tol = _rms_tol(n)                                     # per axis: 2.5 %
    for _ in range(2):
        ep, ev = _errors(rx)
        np.testing.assert_allclose(np.sqrt((ep ** 2).mean(axis=0)), 5.0, rtol=tol)
        np.testing.assert_allclose(np.sqrt((ev ** 2).mean(axis=0)), 0.05, rtol=tol)
        np.testing.assert_allclose(ep.mean(axis=0), 0.0, atol=5 * 5.0 / math.sqrt(n))
        # axes independent: correlation coefficients within 5 / sqrt(N)
        c = np.corrcoef(np.hstack([ep, ev]).T)
        assert np.abs(c - np.eye(6)).max() < 5.0 / math.sqrt(n)
        for _ in range(40):                                # 40 x 60 s = 8 tau
            rx.advance(60.0)


@pytest.mark.parametrize("dt_s", [1.0, 60.0, 600.0])
def test_lag_k_autocorrelation_is_exp_minus_lag_over_tau(dt_s: float) -> None:
    """Ensemble correlation of e(0) and e(k dt) across satellites = exp(-k dt / tau).

    Standard error of a correlation estimate over N pairs: (1 - rho^2) / sqrt(N);
    tolerance 5 of them (plus 1e-12 for rho ~ 1 at dt = 1 s).
    dt = 600 s = 2 tau checks the discretisation is exact, not Euler.
    """
    n, tau = 20000, 300.0
    rx = GnssReceiver(n, 5.0, 0.05, tau, (), np.random.default_rng(11))
    p0, v0 = (e.ravel() for e in _errors(rx))
    big_n = p0.size
    for k in range(1, 6):
        rx.advance(dt_s)
        pk, vk = (e.ravel() for e in _errors(rx))
        rho = math.exp(-k * dt_s / tau)
        se = (1.0 - rho ** 2) / math.sqrt(big_n)
        for a, b in ((p0, pk), (v0, vk)):
            assert np.corrcoef(a, b)[0, 1] == pytest.approx(rho, abs=5 * se + 1e-12)
        # stationary std unchanged by the step
        np.testing.assert_allclose(math.sqrt((pk ** 2).mean()), 5.0, rtol=_rms_tol(big_n))


def test_many_small_steps_equal_one_long_step_in_distribution() -> None:
    """Exact discretisation: 100 x 3 s and 1 x 300 s give the same correlation exp(-1)."""
    n = 20000
    rho = math.exp(-1.0)
    se = (1.0 - rho ** 2) / math.sqrt(3 * n)
    for steps, dt in ((100, 3.0), (1, 300.0)):
        rx = GnssReceiver(n, 5.0, 0.0, 300.0, (), np.random.default_rng(12))
        p0 = _errors(rx)[0].ravel()
        for _ in range(steps):
            rx.advance(dt)
        p1 = _errors(rx)[0].ravel()
        assert np.corrcoef(p0, p1)[0, 1] == pytest.approx(rho, abs=5 * se)


def test_white_case_is_uncorrelated_and_fresh_per_sample() -> None:
    n = 20000
    g = np.random.default_rng(13)
    rx = GnssReceiver(n, 5.0, 0.05, 0.0, (), g)
    state = g.bit_generator.state
    rx.advance(1.0)                                        # white: nothing to propagate, nothing drawn
    assert g.bit_generator.state == state
    p0, v0 = (e.ravel() for e in _errors(rx))
    p1, v1 = (e.ravel() for e in _errors(rx))              # same t, no advance: still a fresh draw
    big_n = p0.size
    for a, b, s in ((p0, p1, 5.0), (v0, v1, 0.05)):
        assert abs(np.corrcoef(a, b)[0, 1]) < 5.0 / math.sqrt(big_n)   # 5 SE of rho = 0: 0.016
        np.testing.assert_allclose(math.sqrt((b ** 2).mean()), s, rtol=_rms_tol(big_n))


def test_outage_windows_are_half_open_per_satellite_and_for_all() -> None:
    rx = GnssReceiver(3, 5.0, 0.05, 100.0, [(1, 10.0, 20.0), (0, 30.0, 31.0), (3, 15.0, 40.0)],
                      np.random.default_rng(14))
    before = np.nextafter

    def valid(t: float) -> list[bool]:
        r, v = _truth(3)
        return rx.measure(r, v, t)[2].tolist()

    assert valid(0.0) == [True, True, True]
    assert valid(before(10.0, -np.inf)) == [True, True, True]
    assert valid(10.0) == [False, True, True]              # start included
    assert valid(before(15.0, -np.inf)) == [False, True, True]
    assert valid(15.0) == [False, True, False]
    assert valid(before(20.0, -np.inf)) == [False, True, False]
    assert valid(20.0) == [True, True, False]              # end excluded
    assert valid(before(30.0, -np.inf)) == [True, True, False]
    assert valid(30.0) == [False, False, False]            # sat 0 = every satellite
    assert valid(before(31.0, -np.inf)) == [False, False, False]
    assert valid(31.0) == [True, True, False]
    assert valid(40.0) == [True, True, True]
    # the values are still returned during an outage (and carry the error)
    r, v = _truth(3)
    rm, vm, ok = rx.measure(r, v, 12.0)
    assert not ok[0] and np.all(np.isfinite(rm)) and np.all(rm[0] != r[0]) and np.all(vm[0] != v[0])


def test_zero_sigma_is_exact_and_draws_nothing() -> None:
    g = np.random.default_rng(15)
    state = g.bit_generator.state
    rx = GnssReceiver(2, 0.0, 0.0, 300.0, [(2, 0.0, 5.0)], g)
    rn = RelativeNav(0.0, 0.0, 300.0, g)
    white = GnssReceiver(2, 0.0, 0.0, 0.0, (), g)
    r, v = _truth(2)
    r[1, 0] = -0.0                                         # even the sign of a zero survives
    for t in (0.0, 1.0, 7.0):
        for x in (rx, white):
            rm, vm, ok = x.measure(r, v, t)
            assert rm.tobytes() == r.tobytes() and vm.tobytes() == v.tobytes()
            assert rm is not r and vm is not v
        pm, pv, _ = rn.measure(r[0], v[0], ok)
        assert pm.tobytes() == r[0].tobytes() and pv.tobytes() == v[0].tobytes()
        rx.advance(1.0)
        rn.advance(1.0)
        white.advance(1.0)
    assert g.bit_generator.state == state
    # one sigma zero: that quantity exact, the other noisy
    rx = GnssReceiver(2, 0.0, 0.05, 300.0, (), np.random.default_rng(16))
    rm, vm, _ = rx.measure(r, v, 0.0)
    assert rm.tobytes() == r.tobytes() and np.all(vm != v)


@pytest.mark.parametrize("row, why", [
    ((1, 10.0), "expected 3 values"),
    ((1, 10.0, 20.0, 30.0), "expected 3 values"),
    ((1, float("nan"), 20.0), "finite"),
    ((1, 10.0, float("inf")), "finite"),
    ((1, 20.0, 20.0), "start_s must be < end_s"),
    ((1, 25.0, 20.0), "start_s must be < end_s"),
    ((1, -1.0, 20.0), "start_s must be >= 0"),
    ((3, 10.0, 20.0), "sat must be an integer in 0..2"),
    ((-1, 10.0, 20.0), "sat must be an integer in 0..2"),
    ((1.5, 10.0, 20.0), "sat must be an integer in 0..2"),
    (("1", 10.0, 20.0), "must be numbers"),
    ((True, 10.0, 20.0), "must be numbers"),
    (5.0, "expected (sat, start_s, end_s)"),
])
def test_validate_outages_names_the_key_and_the_row(row: object, why: str) -> None:
    rows = [(0, 0.0, 1.0), row]
    with pytest.raises(ValueError, match=re.escape(f"gnss_outages_s: row 1 {row!r}") + ".*" + re.escape(why)):
        validate_outages(rows, 2)
    with pytest.raises(ValueError, match="gnss_outages_s"):
        GnssReceiver(2, 1.0, 0.1, 60.0, rows, np.random.default_rng(0))


def test_validate_outages_normalises_good_rows() -> None:
    rows = np.array([[0, 0, 1], [2, 5.5, 7]])
    assert validate_outages(rows, 2) == ((0, 0.0, 1.0), (2, 5.5, 7.0))
    assert validate_outages([[np.int64(1), 1, 2.0]], 2) == ((1, 1.0, 2.0),)
    assert validate_outages((), 2) == () and validate_outages(None, 2) == ()
    with pytest.raises(ValueError, match="gnss_outages_s: expected a sequence"):
        validate_outages("1, 0, 5", 2)


def test_bad_parameters_are_rejected() -> None:
    g = np.random.default_rng(0)
    with pytest.raises(ValueError, match="gnss_sigma_m"):
        GnssReceiver(2, -1.0, 0.1, 60.0, (), g)
    with pytest.raises(ValueError, match="gnss_corr_s"):
        GnssReceiver(2, 1.0, 0.1, float("nan"), (), g)
    with pytest.raises(ValueError, match="rel_sigma_m_s"):
        RelativeNav(0.1, float("inf"), 60.0, g)
    rx = GnssReceiver(2, 1.0, 0.1, 60.0, (), g)
    with pytest.raises(ValueError, match="r_eci_m"):
        rx.measure(np.zeros((3, 3)), np.zeros((2, 3)), 0.0)
    with pytest.raises(ValueError, match="dt_s"):
        rx.advance(-1.0)


def test_determinism_for_a_seed() -> None:
    def run(seed: int) -> bytes:
        rx = GnssReceiver(2, 5.0, 0.05, 120.0, [(1, 3.0, 4.0)], np.random.default_rng(seed))
        rn = RelativeNav(0.05, 0.001, 120.0, np.random.default_rng(seed + 1))
        out = []
        r, v = _truth(2)
        for i in range(10):
            rm, vm, ok = rx.measure(r, v, float(i))
            pm, pv, pok = rn.measure(r[0] - r[1], v[0] - v[1], ok)
            out += [rm, vm, ok.astype(float), pm, pv, np.array([float(pok)])]
            rx.advance(1.0)
            rn.advance(1.0)
        return np.concatenate([np.ravel(x) for x in out]).tobytes()

    assert run(17) == run(17)
    assert run(17) != run(18)


def test_relative_nav_valid_only_when_both_receivers_are() -> None:
    rn = RelativeNav(0.05, 0.001, 60.0, np.random.default_rng(19))
    p, v = np.array([0.0, 0.0, 1000.0]), np.array([0.1, 0.0, 0.0])
    assert [rn.measure(p, v, g)[2] for g in ([True, True], [False, True], [True, False], [False, False])] == \
        [True, False, False, False]
    pm, vm, ok = rn.measure(p, v, np.array([False, True]))
    assert not ok and pm.shape == (3,) and np.all(pm != p) and np.all(vm != v)   # values still returned
    with pytest.raises(ValueError, match="gnss_valid"):
        rn.measure(p, v, [True])


def test_relative_nav_time_series_std_and_lag1_autocorrelation() -> None:
    """One RelativeNav over N = 20,000 steps of dt = tau / 5 (an AR(1) with phi = exp(-0.2)).

    RMS: var(mean e^2) = 2 sigma^4 / N (1 + phi^2) / (1 - phi^2) for an AR(1), so the
    RMS has relative SE 0.5 sqrt(2 / N (1 + phi^2) / (1 - phi^2)) (pooled over 3 axes).
    Lag-1 sample autocorrelation: Bartlett variance (1 - phi^2) / N.
    """
    n_steps, tau, dt = 20000, 50.0, 10.0
    phi = math.exp(-dt / tau)
    rn = RelativeNav(0.05, 0.002, tau, np.random.default_rng(20))
    p, v = np.array([10.0, -200.0, 1000.0]), np.array([0.1, 0.0, -0.02])
    ep = np.empty((n_steps, 3))
    ev = np.empty((n_steps, 3))
    for i in range(n_steps):
        pm, vm, _ = rn.measure(p, v, [True, True])
        ep[i], ev[i] = pm - p, vm - v
        rn.advance(dt)
    big_n = 3 * n_steps
    rms_se = 0.5 * math.sqrt(2.0 / big_n * (1 + phi ** 2) / (1 - phi ** 2))
    for e, s in ((ep, 0.05), (ev, 0.002)):
        assert math.sqrt((e ** 2).mean()) == pytest.approx(s, rel=5 * rms_se)       # 5 SE = 3.3 %
        r1 = np.mean([np.corrcoef(e[:-1, j], e[1:, j])[0, 1] for j in range(3)])
        assert r1 == pytest.approx(phi, abs=5 * math.sqrt((1 - phi ** 2) / big_n))   # 5 SE = 0.012
