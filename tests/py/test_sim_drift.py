"""sim.drift: curvilinear relative state, J2 mean elements, secular drift (measured and predicted).

Every bound below is a measured figure with its margin stated next to it; the
measurements come from running this file's cases (x86-64, numpy 2.4).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim import constants as c
from sim import drift, hcw, orbit
import reference_dynamics as rd

MU = c.MU_EARTH_M3_S2
INC = math.radians(51.6)
R0 = c.R_EARTH_M + 340e3
W0 = float(orbit.mean_motion(R0))
RAAN, U0 = 0.4, 0.3


def _wrap_pi(x: np.ndarray) -> np.ndarray:
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


# ---- Keplerian drift ------------------------------------------------------------

@pytest.mark.parametrize("dr", [1.0, 10.0, 1e3, 50e3])
def test_keplerian_drift_per_orbit_is_a_T_dn(dr: float) -> None:
    """Circular r and r + dr: drift/orbit = a1 T1 (n2 - n1) (measured |error| <= 4e-8 m; bound 3e-7 m)."""
    r1, v1 = orbit.circular_state(340e3, INC, RAAN, U0)
    r2, v2 = orbit.circular_state(340e3 + dr, INC, RAAN, 1.9)
    n1, n2 = math.sqrt(MU / R0 ** 3), math.sqrt(MU / (R0 + dr) ** 3)
    expected = R0 * (2 * math.pi / n1) * (n2 - n1)
    got = float(drift.drift_m_per_orbit(r1, v1, r2, v2, j2=False))
    assert abs(got - expected) < 3e-7
    # same through the rate and the period
    rate = float(drift.drift_rate_m_s(r1, v1, r2, v2, j2=False))
    assert rate == pytest.approx(R0 * (n2 - n1), rel=1e-8, abs=1e-12)


@pytest.mark.parametrize("dr", [10.0, 1e3])
def test_keplerian_small_dr_is_minus_3_pi_dr_to_first_order(dr: float) -> None:
    """drift = -3 pi dr (1 - 5/4 dr/r + ...): (drift/(-3 pi dr) - 1)/(dr/r) = -1.25 (measured -1.24975, -1.24978)."""
    r1, v1 = orbit.circular_state(340e3, INC, RAAN, U0)
    r2, v2 = orbit.circular_state(340e3 + dr, INC, RAAN, U0 - 0.01)
    got = float(drift.drift_m_per_orbit(r1, v1, r2, v2, j2=False))
    slope = (got / (-3 * math.pi * dr) - 1.0) / (dr / R0)
    assert abs(slope + 1.25) < 1e-3


@pytest.mark.parametrize("rel_pos, rel_vel", [
    ([0.0, 0.0, 10.0], [0.0, 0.0, 0.0]),
    ([30.0, 5.0, -4.0], [0.02, 0.01, 0.03]),
    ([-200.0, 20.0, 3.0], [-0.05, 0.01, -0.02]),
])
def test_keplerian_drift_is_minus_6_pi_c1_for_small_hcw_separation(rel_pos: list[float], rel_vel: list[float]) -> None:
    """-6 pi C1 (sim.hcw, straight line) up to the curvature x^2/r and O(rho/r); curvilinear C1 without the curvature.

    Measured |d + 6 pi C1_line| = 7.0e-4, 1.5e-3, 0.104 m (the last is 0.93 x the curvature term
    6 pi x^2/r); what the curvature term leaves is <= 1.25 (rho/r) |d| (bound 2.5). Curvilinear:
    |d + 6 pi C1| = 7.0e-4, 9.2e-4, 9.1e-5 m = 1.25, 1.13, 0.004 (rho/r) |d| (bound 2.5), no curvature term.
    """
    r1, v1 = orbit.circular_state(340e3, INC, RAAN, U0)
    p, v = np.array(rel_pos), np.array(rel_vel)
    r2, v2 = orbit.relative_to_eci(r1, v1, p, v)
    d = float(drift.drift_m_per_orbit(r1, v1, r2, v2, j2=False))
    rho_r = np.linalg.norm(p) / R0
    c1_line = float(hcw.c1(p, v, W0))
    assert abs(d + 6 * math.pi * c1_line) <= 6 * math.pi * p[0] ** 2 / R0 + 2.5 * rho_r * abs(d)
    pos, vel = drift.curvilinear_relative(r1, v1, r2, v2)
    c1_curv = float(drift.c1_curvilinear(pos, vel, W0))
    assert abs(d + 6 * math.pi * c1_curv) <= 2.5 * rho_r * abs(d)
    assert float(drift.c1_equivalent(d)) == pytest.approx(-d / (6 * math.pi), rel=1e-15)


# ---- curvilinear coordinates --------------------------------------------------------

@pytest.mark.parametrize("raan, u", [(0.4, 0.3), (2.0, 4.0), (5.5, -1.2)])
def test_same_circular_orbit_curvilinear_z_zero_and_straight_line_c1_off_by_curvature(raan: float, u: float) -> None:
    """2.6 km apart on one circular orbit: z = 0 (to 4 ulp of r), x = -arc, C1 = 0; straight-line C1 = -x^2/r.

    Measured: |z| <= 2 ulp (1.9e-9 m), |x + 2600| <= 1e-9 m, |C1_curv| <= 3.7e-9 m (= 2 z; bound 1e-8);
    straight-line C1 = 2 r (cos(x/r) - 1)
    = -1.00623 m (the brief's "about -0.95 m" is x^2/r for r ~ 7100 km).
    """
    r1, v1 = orbit.circular_state(340e3, INC, raan, u)
    r2, v2 = orbit.circular_state(340e3, INC, raan, u - 2600.0 / R0)
    pos, vel = drift.curvilinear_relative(r1, v1, r2, v2)
    assert abs(pos[2]) <= 4 * np.spacing(R0)
    assert abs(pos[0] + 2600.0) < 1e-8
    assert abs(pos[1]) < 1e-8
    assert np.all(np.abs(vel) < 1e-10)
    assert abs(float(drift.c1_curvilinear(pos, vel, W0))) < 1e-8
    rho, rho_dot = rd.relative_state(r1, v1, r2, v2)
    c1_line = float(hcw.c1(rho, rho_dot, W0))
    assert c1_line == pytest.approx(2 * R0 * (math.cos(2600.0 / R0) - 1.0), abs=1e-8)
    assert c1_line == pytest.approx(-1.0062, abs=1e-4)
    assert rho[2] == pytest.approx(-2600.0 ** 2 / (2 * R0), rel=1e-6)       # straight-line z = -x^2/(2 r)


def test_curvilinear_coordinates_are_arcs_and_radius_difference() -> None:
    """Sat 2 placed at angles (theta, phi) from sat 1 and radius R2: x = R1 theta, y = R1 phi, z = R2 - R1."""
    r1, v1 = orbit.circular_state(340e3, INC, RAAN, U0)
    v1 = v1 * 1.0004 + 5.0 * r1 / np.linalg.norm(r1)                     # not circular: frame from r, v
    A = orbit.orbital_frame_dcm(r1, v1)
    R1 = np.linalg.norm(r1)
    for theta, phi, R2 in ((1e-3, 2e-4, R1 + 35.0), (-4e-4, -1e-3, R1 - 120.0), (0.2, 0.05, R1 + 1e3)):
        d = np.cos(phi) * (np.sin(theta) * A[0] + np.cos(theta) * A[2]) + np.sin(phi) * A[1]
        pos, _ = drift.curvilinear_relative(r1, v1, R2 * d, v1)
        np.testing.assert_allclose(pos, [R1 * theta, R1 * phi, R2 - R1], rtol=1e-12, atol=1e-8)


@pytest.mark.parametrize("j2", [False, True])
def test_curvilinear_rates_match_central_differences(j2: bool) -> None:
    """Analytic rates vs central differences (h = 0.5 s) of the propagated pair.

    Measured max error 8.5e-8 m/s (scales as h^2: 2.1e-8 at 0.25 s); bound 2e-7. Under J2 the frame
    rolls about the radial, so sat 1's acceleration must be passed: without it the y rate is off by
    1.3e-3 m/s and x' by 1.4e-4 m/s at y = 300 m (asserted > 1e-5, i.e. the test sees it).
    """
    r1, v1 = orbit.circular_state(340e3, INC, RAAN, U0)
    r2, v2 = orbit.relative_to_eci(r1, v1, np.array([-2600.0, 300.0, 50.0]), np.array([0.3, -0.2, 0.1]))
    r, v = np.stack([r1, r2]), np.stack([v1, v2])
    h = 0.5
    rp, vp = orbit.propagate(r, v, h, 1, j2=j2)
    rm, vm = orbit.propagate(r, v, -h, 1, j2=j2)
    pos_p, _ = drift.curvilinear_relative(rp[0], vp[0], rp[1], vp[1])
    pos_m, _ = drift.curvilinear_relative(rm[0], vm[0], rm[1], vm[1])
    fd = (pos_p - pos_m) / (2 * h)
    _, vel = drift.curvilinear_relative(r1, v1, r2, v2, a1=orbit.gravity_accel(r1, j2=j2))
    np.testing.assert_allclose(vel, fd, atol=2e-7)
    if j2:
        _, vel_2body = drift.curvilinear_relative(r1, v1, r2, v2)
        assert np.max(np.abs(vel_2body - fd)) > 1e-5


# ---- mean elements under J2 ------------------------------------------------------------

def _pair_states() -> tuple[np.ndarray, np.ndarray]:
    """Sat 1 and three partners: 10 m higher 2.6 km behind; same altitude, di = 1e-4 rad; a 0.5 m/s ejection."""
    r1, v1 = orbit.circular_state(340e3, INC, RAAN, U0)
    r2, v2 = orbit.circular_state(340e3 + 10.0, INC, RAAN, U0 - 2600.0 / R0)
    r3, v3 = orbit.circular_state(340e3, INC + 1e-4, RAAN, U0 - 2600.0 / R0)
    r4, v4 = orbit.relative_to_eci(r1, v1, np.array([-5.0, 0.0, 0.0]), np.array([-0.5, 0.02, 0.01]))
    return np.stack([r1, r2, r3, r4]), np.stack([v1, v2, v3, v4])


def _propagate_day(j2: bool, step_s: int = 10) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r, v = _pair_states()
    n = 86400 // step_s
    R = np.empty((n + 1,) + r.shape)
    V = np.empty_like(R)
    R[0], V[0] = r, v
    for k in range(n):
        r, v = orbit.propagate(r, v, 1.0, step_s, j2=j2)          # fixed-step RK4, 1 s
        R[k + 1], V[k + 1] = r, v
    return np.arange(n + 1) * float(step_s), R, V


@pytest.fixture(scope="module")
def day_j2() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return _propagate_day(j2=True)


@pytest.fixture(scope="module")
def day_kepler() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return _propagate_day(j2=False)


def test_mean_a_and_i_constant_over_a_day_while_osculating_a_swings_kilometres(day_j2) -> None:
    """1 day, J2, sat 1 of 340 km / 51.6 deg. Measured peak-to-peak: osculating a 12.10 km, mean a 11.37 m
    (second-order J2, periodic; trend -0.01 m/day), osculating i 7.14e-4 rad, mean i 4.3e-7 rad.
    Bounds: osc a > 10 km, mean a < 15 m, mean i < 6e-7 rad (~30 % margin). The pair's mean da moves
    by 0.020 m (bound 0.03 m) while the osculating da moves by 13 m.
    """
    _, R, V = day_j2
    osc = drift.osculating_elements(R[:, 0], V[:, 0])
    mean = drift.mean_elements(R[:, 0], V[:, 0])
    assert np.ptp(osc.a) > 10e3
    assert np.ptp(mean.a) < 15.0
    assert np.ptp(osc.inc) > 5e-4
    assert np.ptp(mean.inc) < 6e-7
    mean2 = drift.mean_elements(R[:, 1], V[:, 1])
    osc2 = drift.osculating_elements(R[:, 1], V[:, 1])
    assert np.ptp(mean2.a - mean.a) < 0.03
    assert np.ptp(osc2.a - osc.a) > 5.0


def test_secular_rates_match_the_mean_elements_of_the_propagated_orbit(day_j2) -> None:
    """Fitted rates of mean raan, argp, lam over 1 day vs secular_rates.

    Measured relative differences 8.1e-4 (raan), 2.6e-4 (argp, mean e = 7.5e-4), 3.3e-7 (lam): the
    O(J2^2) terms first-order theory leaves out. Bounds 2e-3, 1e-3, 1e-6. What the straight line leaves
    (peak-to-peak): mean raan 9.9e-7 rad, mean lam 1.3e-6 rad (bounds 2e-6, 3e-6) against 9.2e-4 and
    7.9e-4 rad for the osculating ones; mean e moves by 1.16e-6 (bound 2e-6), osculating e by 1.6e-3.
    """
    t, R, V = day_j2
    m = drift.mean_elements(R[:, 0], V[:, 0])
    s = drift.secular_rates(m)
    for angle, rate, bound, resid in ((m.raan, s.raan_rate, 2e-3, 2e-6),
                                      (np.arctan2(m.q2, m.q1), s.argp_rate, 1e-3, None),
                                      (m.lam, s.lam_rate, 1e-6, 3e-6)):
        y = np.unwrap(angle)
        fit = np.polyfit(t, y, 1)
        assert abs(fit[0] / np.mean(rate) - 1.0) < bound
        if resid is not None:
            assert np.ptp(y - np.polyval(fit, t)) < resid
    assert np.ptp(m.e) < 2e-6
    assert np.ptp(drift.osculating_elements(R[:, 0], V[:, 0]).e) > 1e-3


def test_without_j2_mean_elements_equal_osculating(day_kepler) -> None:
    _, R, V = day_kepler
    osc = drift.osculating_elements(R[::97], V[::97])
    for mean in (drift.mean_elements(R[::97], V[::97], j2_coeff=0.0),
                 drift.osc_to_mean(osc, 0.0, long_period=True)):
        np.testing.assert_allclose(mean.a, osc.a, rtol=1e-15)
        for x, y in ((mean.inc, osc.inc), (mean.raan, osc.raan), (mean.u, osc.u), (mean.lam, osc.lam)):
            np.testing.assert_allclose(_wrap_pi(x - y), 0.0, atol=1e-14)
        np.testing.assert_allclose(mean.q1, osc.q1, atol=1e-17)
        np.testing.assert_allclose(mean.q2, osc.q2, atol=1e-17)


# name, partner row, measured raw |meas - pred| per 3-orbit window (max), bound, and after scaling the
# prediction by <|r1|>/a1_mean (the along-track arc is measured at |r1|, whose mean over these windows
# is a1 (1 - 1.15e-4) under J2), measured, bound. Bounds are about twice the measured value.
J2_CASES = [
    ("10 m higher, 2.6 km behind", 1, 0.0094, 0.02, 0.0014, 0.003),
    ("di = 1e-4 rad (672 m cross-track)", 2, 0.0297, 0.06, 0.0284, 0.06),
    ("0.5 m/s ejection", 3, 1.193, 2.4, 0.250, 0.5),
]


@pytest.mark.parametrize("name, k, meas_raw, bound_raw, meas_corr, bound_corr", J2_CASES, ids=[c[0] for c in J2_CASES])
def test_j2_mean_element_drift_constant_and_equal_to_measured_drift(day_j2, name, k, meas_raw, bound_raw,
                                                                    meas_corr, bound_corr) -> None:
    """Free motion under J2 for 1 day: the mean-element drift per orbit is constant (measured ptp 0.19,
    0.13, 6.6 m/orbit on -69.5, 11.3, 8210 m/orbit; bounds 0.3, 0.2, 10) while the Keplerian drift of the
    osculating states swings by 125, 90, 4300 m/orbit (asserted > 50); and it agrees with
    measured_secular_drift of the curvilinear along-track position in every 3-orbit window (table above).
    """
    t, R, V = day_j2
    r1, v1, r2, v2 = R[:, 0], V[:, 0], R[:, k], V[:, k]
    T = float(drift.mean_period_s(drift.mean_elements(r1[0], v1[0])))
    pred = drift.drift_m_per_orbit(r1, v1, r2, v2, j2=True, orbit_s=T)
    assert np.ptp(pred) < {1: 0.3, 2: 0.2, 3: 10.0}[k]
    assert np.ptp(drift.drift_m_per_orbit(r1, v1, r2, v2, j2=False, orbit_s=T)) > 50.0
    series = drift.drift_series(r1, v1, r2, v2, j2=True, orbit_s=T)
    np.testing.assert_allclose(series.drift_m_per_orbit, pred, rtol=1e-15)
    a1 = drift.mean_elements(r1, v1).a
    step = t[1] - t[0]
    n_win = int(t[-1] // (3 * T))
    assert n_win == 5
    for j in range(1, n_win + 1):
        end = int((j * 3 * T) // step) + 1
        meas = drift.measured_secular_drift(t[:end], series.along_track_m[:end], T, 3)
        win = t[:end] >= t[end - 1] - 3 * T
        p = float(np.mean(pred[:end][win]))
        scale = float(np.mean(np.linalg.norm(r1[:end][win], axis=-1)) / np.mean(a1[:end][win]))
        assert abs(meas - p) < bound_raw, (j, meas, p)
        assert abs(meas - scale * p) < bound_corr, (j, meas, scale * p)


def test_keplerian_measured_drift_equals_predicted(day_kepler) -> None:
    """J2 off: prediction a1 T (n2 - n1) constant over the day, measured drift (last 3 orbits) equal to it.

    Measured: ptp <= 4.7e-6 m/orbit (RK4 + round-off; bound 2e-5); |measured - predicted| 5.4e-7, 4e-8,
    7.7e-3 m/orbit (bounds 1e-5, 1e-5, 0.015). The ejected partner (8220 m/orbit, e = 1.3e-4) oscillates
    at its own mean motion, 2e-4 off the fitted orbital frequency: that leakage is the 7.7e-3.
    """
    t, R, V = day_kepler
    T = 2 * math.pi / W0
    for k, bound in ((1, 1e-5), (2, 1e-5), (3, 0.015)):
        pred = drift.drift_m_per_orbit(R[:, 0], V[:, 0], R[:, k], V[:, k], j2=False, orbit_s=T)
        assert np.ptp(pred) < 2e-5
        x = drift.drift_series(R[:, 0], V[:, 0], R[:, k], V[:, k], j2=False, orbit_s=T).along_track_m
        assert abs(drift.measured_secular_drift(t, x, T, 3) - pred[-1]) < bound


# ---- the osc -> mean map's singular points ---------------------------------------------

def _elements(e: float, argp: float, inc: float = INC, raan: float = 0.3, u: float = 0.7) -> drift.Elements:
    q1, q2 = e * math.cos(argp), e * math.sin(argp)
    ecf, esf = q1 * math.cos(u) + q2 * math.sin(u), q1 * math.sin(u) - q2 * math.cos(u)
    lam = u - float(drift._equation_of_center(np.array(ecf), np.array(esf)))
    return drift.Elements(*(np.array(x, dtype=float) for x in (R0, inc, raan, u, q1, q2, lam)))


@pytest.mark.parametrize("long_period", [False, True])
def test_mean_map_is_continuous_at_e_zero(long_period: bool) -> None:
    """e = 0 exactly is finite, and e = 1e-12 in any argp direction gives the same mean elements.

    Measured differences at e = 1e-12: a 4.7e-9 m, angles 2e-12 rad, q 1e-12 (they scale with e);
    bounds 1e-7 m, 1e-11.
    """
    m0 = drift.osc_to_mean(_elements(0.0, 0.0), long_period=long_period)
    assert all(np.isfinite(x) for x in m0)
    for argp in (0.0, 1.0, 2.5, -2.0):
        m = drift.osc_to_mean(_elements(1e-12, argp), long_period=long_period)
        assert abs(m.a - m0.a) < 1e-7
        for x, y in ((m.inc, m0.inc), (m.raan, m0.raan), (m.u, m0.u), (m.lam, m0.lam)):
            assert abs(_wrap_pi(x - y)) < 1e-11
        assert abs(m.q1 - m0.q1) < 1e-11 and abs(m.q2 - m0.q2) < 1e-11


def test_mean_map_is_continuous_across_the_ascending_node() -> None:
    """Either side of the node the osculating u and the mean argument of latitude wrap at different
    instants (u = 1e-7 while lam = 2 pi - 1e-7 on an eccentric orbit); the map must not see the 2 pi.
    Without the wrap of f - M the mean raan jumped by 6e-3 rad and a pair straddling the node showed a
    spurious 3.3 m/orbit of drift."""
    r, v = orbit.circular_state(340e3, INC, 0.0, 0.0)
    r, v = orbit.propagate(r, v, 1.0, 1000, j2=True)             # an eccentric (J2) orbit
    k = np.cross(r, v)
    k /= np.linalg.norm(k)

    def turn(x: np.ndarray, ang: float) -> np.ndarray:
        """Rodrigues rotation about the orbit normal: moves the state along its (osculating) orbit plane."""
        return x * math.cos(ang) + np.cross(k, x) * math.sin(ang) + k * (k @ x) * (1 - math.cos(ang))

    u0 = float(drift.osculating_elements(r, v).u)
    means = [drift.mean_elements(turn(r, du - u0), turn(v, du - u0)) for du in (-1e-7, 1e-7)]
    m0, m1 = means
    assert abs(float(m1.a - m0.a)) < 1e-3
    assert abs(float(m1.inc - m0.inc)) < 1e-9
    assert abs(_wrap_pi(float(m1.raan - m0.raan))) < 1e-9
    assert abs(_wrap_pi(float(m1.lam - m0.lam) - 2e-7)) < 1e-9


def test_long_period_terms_vanish_at_e_zero_and_are_small_near_circular() -> None:
    """Brouwer's long-period terms are O(e) (in e) and O(e^2) (in the angles): none at e = 0; at e = 1e-3,
    argp = 1 the mean e moves by 2.5e-8 (bounds 1e-8..5e-8), lam by 8.9e-11 rad (bound 1e-9), a not at all.
    (At the states of the Basilisk comparison, e ~ 1.1e-3, the long-period de reaches 2e-7.)"""
    for field in drift.Elements._fields:
        assert getattr(drift.osc_to_mean(_elements(0.0, 0.0), long_period=True), field) == pytest.approx(
            getattr(drift.osc_to_mean(_elements(0.0, 0.0)), field), rel=1e-15, abs=1e-15)
    sp = drift.osc_to_mean(_elements(1e-3, 1.0))
    lp = drift.osc_to_mean(_elements(1e-3, 1.0), long_period=True)
    assert 1e-8 < abs(lp.e - sp.e) < 5e-8
    assert abs(_wrap_pi(lp.lam - sp.lam)) < 1e-9 and abs(lp.a - sp.a) == 0.0


@pytest.mark.parametrize("j2", [False, True])
def test_equatorial_orbit_drift_is_finite_and_continuous(j2: bool) -> None:
    """i = 0 exactly (raan undefined) gives a finite drift equal to the i -> 0 limit (measured rel. diff
    0 at i = 1e-9, 1.7e-10 at i = 1e-6; bound 1e-9); with J2 it differs from the Keplerian one (10 m
    higher: -94.89 vs -94.25 m/orbit)."""
    out = []
    for inc in (0.0, 1e-9, 1e-6):
        r1, v1 = orbit.circular_state(340e3, inc, 0.0, 1.0)
        r2, v2 = orbit.circular_state(340e3 + 10.0, inc, 0.0, 1.0 - 2600.0 / R0)
        d = float(drift.drift_m_per_orbit(r1, v1, r2, v2, j2=j2))
        assert np.isfinite(d)
        m = drift.mean_elements(r1, v1) if j2 else drift.osculating_elements(r1, v1)
        assert all(np.all(np.isfinite(x)) for x in m)
        out.append(d)
    assert out[1] == pytest.approx(out[0], rel=1e-9)
    assert out[2] == pytest.approx(out[0], rel=1e-9)
    if j2:
        assert abs(out[0] + 3 * math.pi * 10.0) > 0.3


def test_osculating_elements_of_a_known_orbit() -> None:
    """circular_state elements back, and an e = 1e-3 orbit's q1, q2, lam (Kepler's equation)."""
    r, v = orbit.circular_state(340e3, INC, RAAN, 2.0)
    el = drift.osculating_elements(r, v)
    assert el.a == pytest.approx(R0, rel=1e-14)
    assert el.inc == pytest.approx(INC, abs=1e-15)
    assert el.raan == pytest.approx(RAAN, abs=1e-14)
    assert el.u == pytest.approx(2.0, abs=1e-14) and el.lam == pytest.approx(2.0, abs=1e-12)
    assert el.e < 1e-15
    # perigee at argp = 0.8, true anomaly 1.2, e = 1e-3
    e, w, f, a = 1e-3, 0.8, 1.2, R0
    p = a * (1 - e * e)
    rn = p / (1 + e * math.cos(f))
    node = np.array([math.cos(RAAN), math.sin(RAAN), 0.0])
    perp = np.array([-math.sin(RAAN) * math.cos(INC), math.cos(RAAN) * math.cos(INC), math.sin(INC)])
    uu = w + f
    er, eu = math.cos(uu) * node + math.sin(uu) * perp, -math.sin(uu) * node + math.cos(uu) * perp
    vr, vu = math.sqrt(MU / p) * e * math.sin(f), math.sqrt(MU / p) * (1 + e * math.cos(f))
    el = drift.osculating_elements(rn * er, vr * er + vu * eu)
    E = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(f / 2))
    M = E - e * math.sin(E)
    assert el.a == pytest.approx(a, rel=1e-13)
    assert el.q1 == pytest.approx(e * math.cos(w), abs=1e-15) and el.q2 == pytest.approx(e * math.sin(w), abs=1e-15)
    assert el.u == pytest.approx(uu, abs=1e-13)
    assert el.lam == pytest.approx(w + M, abs=1e-13)
    m = drift.osc_to_mean(el, 0.0)
    assert m.u == pytest.approx(uu, abs=1e-13)                  # Kepler's equation solved back
    # i = 0: no node, the convention is raan = 0 and u from ECI x (atan2(0, -0.0) would give pi)
    # (u = 4 makes h_y = +0.0 there)
    el = drift.osculating_elements(*orbit.circular_state(340e3, 0.0, 0.0, 4.0))
    assert el.inc == 0.0 and el.raan == 0.0 and el.u == pytest.approx(4.0, abs=1e-14)


# ---- measured drift from a series ------------------------------------------------------------

def test_measured_drift_exact_for_drift_plus_orbital_harmonics_with_irregular_sampling() -> None:
    """x = c + b t + harmonics 1, 2 of the orbit: b T recovered exactly (measured error 0; bound 1e-9 m/orbit)
    from irregular rows with a gap and NaN rows; a plain straight-line fit of the same rows is off by
    61 m/orbit (asserted > 1 m): the harmonics are needed."""
    T = 5480.0
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 5 * T, 4000))
    t = t[(t < 3.2 * T) | (t > 3.5 * T)]                         # a gap inside the window
    w = 2 * math.pi / T
    b = -0.0125                                                    # m/s: -68.5 m/orbit
    x = 120.0 + b * t + 300.0 * np.sin(w * t + 0.3) + 40.0 * np.cos(2 * w * t - 1.0)
    x[::50] = np.nan
    got = drift.measured_secular_drift(t, x, T, 3)
    assert got == pytest.approx(b * T, abs=1e-9)
    ok = np.isfinite(x) & (t >= t[-1] - 3 * T)
    plain = np.polyfit(t[ok], x[ok], 1)[0] * T
    assert abs(plain - b * T) > 1.0


def test_measured_drift_of_constant_control_is_the_mid_window_rate() -> None:
    """x = -1.5 u t^2 (HCW under constant u): the fit returns the rate at the window centre (exact for a
    symmetric uniform window: measured error 6e-14 m/orbit, bound 1e-9)."""
    T, u = 5480.0, 2e-7
    t = np.arange(0.0, 6 * T, 10.0)
    x = -1.5 * u * t ** 2 + 50.0 * np.cos(2 * math.pi * t / T)
    got = drift.measured_secular_drift(t, x, T, 3)
    tc = 0.5 * (t[-1] + t[t >= t[-1] - 3 * T][0])
    assert got == pytest.approx(-3.0 * u * tc * T, abs=1e-9)


def test_measured_drift_is_nan_when_the_series_is_too_short() -> None:
    T = 5480.0
    t = np.arange(0.0, 2.9 * T, 10.0)
    x = 0.01 * t
    assert math.isnan(drift.measured_secular_drift(t, x, T, 3))
    assert drift.measured_secular_drift(t, x, T, 2) == pytest.approx(0.01 * T, rel=1e-12)
    assert math.isnan(drift.measured_secular_drift(t[:5], x[:5], T, 1))
    assert math.isnan(drift.measured_secular_drift(t, np.full_like(t, np.nan), T, 1))


# ---- shapes and speed -------------------------------------------------------------------------

def test_bad_shapes_raise_value_error_naming_the_argument() -> None:
    r, v = orbit.circular_state(340e3, INC)
    with pytest.raises(ValueError, match="r1"):
        drift.drift_rate_m_s(r[:2], v, r, v)
    with pytest.raises(ValueError, match="v2"):
        drift.drift_m_per_orbit(r, v, r, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="broadcast"):
        drift.drift_series(np.zeros((2, 3)) + r, np.zeros((2, 3)) + v, np.zeros((3, 3)) + r, np.zeros((3, 3)) + v)
    with pytest.raises(ValueError, match="a1"):
        drift.curvilinear_relative(r, v, r, v, a1=np.zeros(2))
    with pytest.raises(ValueError, match="pos"):
        drift.c1_curvilinear(np.zeros(2), np.zeros(3), W0)
    with pytest.raises(ValueError, match="r"):
        drift.osculating_elements(np.zeros((4, 2)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="t_s"):
        drift.measured_secular_drift(np.zeros((2, 5)), np.zeros((2, 5)), 5480.0)
    with pytest.raises(ValueError, match="x_along_m"):
        drift.measured_secular_drift(np.zeros(5), np.zeros(4), 5480.0)
    with pytest.raises(ValueError, match="orbit_s"):
        drift.measured_secular_drift(np.zeros(5), np.zeros(5), 0.0)
    with pytest.raises(ValueError, match="n_orbits"):
        drift.measured_secular_drift(np.zeros(5), np.zeros(5), 5480.0, 0)


def test_drift_series_is_the_per_row_functions_vectorised() -> None:
    """One value per row, equal to the scalar functions row by row. (Its speed, ~23 ms for 1e4 rows, is
    a benchmark figure in docs/sim.md, not asserted here: wall time on a shared machine is not a test.)"""
    n = 10_000
    u = np.linspace(0.0, 20.0, n)
    r1, v1 = orbit.circular_state(340e3, INC, RAAN, u)
    r2, v2 = orbit.circular_state(340e3 + 10.0, INC, RAAN, u - 4e-4)
    s = drift.drift_series(r1, v1, r2, v2)
    assert all(np.shape(x) == (n,) for x in s)
    assert all(np.all(np.isfinite(x)) for x in s)
    np.testing.assert_allclose(s.c1_equivalent_m, -s.drift_m_per_orbit / (6 * math.pi), rtol=1e-15)
    for k in (0, 1234, n - 1):
        d = float(drift.drift_m_per_orbit(r1[k], v1[k], r2[k], v2[k]))
        assert s.drift_m_per_orbit[k] == pytest.approx(d, rel=1e-12)
        pos, _ = drift.curvilinear_relative(r1[k], v1[k], r2[k], v2[k])
        assert s.along_track_m[k] == pytest.approx(float(pos[0]), rel=1e-12)
