"""True secular along-track drift of satellite 2 relative to satellite 1.

Why this module: the HCW drift constant C1 = x'/w + 2 z (sim.hcw.c1) taken from the
straight-line relative state (the plant's truth rel_pos / rel_vel) is only the linearised drift.
It misses the orbit's curvature (two satellites on the same circular orbit a chord x
apart have straight-line z = -x^2/(2 r), so C1 = -x^2/r, about -1 m at 2.6 km), and
under J2 the osculating state carries short-period terms (kilometres in the osculating
semi-major axis) so an instantaneous C1 is not the secular drift. Here:

* curvilinear_relative: arc-length relative coordinates (x = along-track arc,
  y = cross-track arc, z = radius difference) and their rates; c1_curvilinear.
* osculating_elements / mean_elements: non-singular elements and the first-order J2
  osculating -> mean map (Brouwer short-period terms in the form of Schaub & Junkins,
  "Analytical Mechanics of Space Systems", Appendix F, with Lyddane's non-singular
  reconstruction), well defined for e -> 0 and i -> 0.
* secular_rates / drift_rate_m_s / drift_m_per_orbit: the secular drift of the pair
  from the mean elements; c1_equivalent expresses it in the paper's C1 metres.
* measured_secular_drift: the drift measured from a recorded along-track series;
  drift_series: the per-row quantities for recorded ECI states (vectorised).

Frames and units: ECI with the Earth axis along z (J2 is zonal about z), sat 1's
orbital frame as in sim.orbit (x along-track, y orbit normal, z radial out), SI units.
HCW sign convention: x = -3 C1 w t, so drift per orbit = -6 pi C1.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import constants as c
from sim import orbit

Array = NDArray[np.float64]

_TWO_PI = 2.0 * np.pi


# ---- input checking -----------------------------------------------------------

def _vec3(name: str, value: ArrayLike) -> Array:
    """float array with a trailing axis of 3, or ValueError naming the argument."""
    a = np.asarray(value, dtype=float)
    if a.ndim < 1 or a.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {a.shape}")
    return a


def _states(**arrays: ArrayLike) -> list[Array]:
    """Check (..., 3) shapes and that the leading dimensions broadcast together."""
    out = [_vec3(name, value) for name, value in arrays.items()]
    try:
        np.broadcast_shapes(*(a.shape for a in out))
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(arrays, out))
        raise ValueError(f"state arrays do not broadcast: {shapes}") from None
    return out


# ---- curvilinear relative state ------------------------------------------------

def curvilinear_relative(r1: ArrayLike, v1: ArrayLike, r2: ArrayLike, v2: ArrayLike,
                         a1: ArrayLike | None = None) -> tuple[Array, Array]:
    """Curvilinear relative state of sat 2 w.r.t. sat 1, axes of sat 1's orbital frame.

    x = |r1| * (in-plane angle from r1 to sat 2's projection on sat 1's orbit plane,
    positive ahead), y = |r1| * (angle of r2 out of that plane, positive along the
    orbit normal), z = |r2| - |r1|. Why: these coordinates follow the orbit's curvature,
    so two satellites on one circular orbit have z = 0 and x = the arc between them
    (the straight-line z is -x^2/(2 r)), and C1 built from them is the true drift.
    Rates are analytic: sat 2's position in sat 1's rotating frame differentiated with
    the frame rate sim.orbit.orbital_frame_rate (a1 = sat 1's acceleration, needed only
    for the frame's roll about the radial under out-of-plane forces such as J2; None =
    two-body).
    """
    r1, v1, r2, v2 = _states(r1=r1, v1=v1, r2=r2, v2=v2)
    if a1 is not None:
        a1 = _vec3("a1", a1)
    A = orbit.orbital_frame_dcm(r1, v1)
    w = orbit.orbital_frame_rate(r1, v1, a1)
    p = np.einsum("...ij,...j->...i", A, r2)                 # sat 2 in sat 1's axes
    pd = np.einsum("...ij,...j->...i", A, v2) - np.cross(w, p)  # its rotating-frame rate
    X, Y, Z = p[..., 0], p[..., 1], p[..., 2]
    Xd, Yd, Zd = pd[..., 0], pd[..., 1], pd[..., 2]
    R1 = np.linalg.norm(r1, axis=-1)
    R1d = np.sum(r1 * v1, axis=-1) / R1
    R2 = np.linalg.norm(r2, axis=-1)
    R2d = np.sum(r2 * v2, axis=-1) / R2
    rho2 = X * X + Z * Z                                     # squared in-plane projection
    rho = np.sqrt(rho2)
    theta = np.arctan2(X, Z)                                 # sat 1 sits at X = 0, Z = |r1|
    phi = np.arctan2(Y, rho)
    theta_d = (Xd * Z - X * Zd) / rho2
    rho_d = (X * Xd + Z * Zd) / rho
    phi_d = (Yd * rho - Y * rho_d) / (rho2 + Y * Y)
    pos = np.stack([R1 * theta, R1 * phi, R2 - R1], axis=-1)
    vel = np.stack([R1d * theta + R1 * theta_d, R1d * phi + R1 * phi_d, R2d - R1d], axis=-1)
    return pos, vel


def c1_curvilinear(pos: ArrayLike, vel: ArrayLike, omega_rad_s: ArrayLike) -> Array:
    """C1 = x'/w + 2 z (m) of the curvilinear state: the HCW drift constant without the curvature error."""
    p = _vec3("pos", pos)
    v = _vec3("vel", vel)
    return v[..., 0] / np.asarray(omega_rad_s, dtype=float) + 2.0 * p[..., 2]


# ---- non-singular elements -------------------------------------------------------

class Elements(NamedTuple):
    """Non-singular orbital elements (arrays of equal leading shape), SI units.

    a (m), inc (rad), raan (rad; 0 by convention when i = 0, where it is undefined),
    u = argument of latitude (true, rad, from the node; from ECI x when i = 0),
    q1 = e cos(argp), q2 = e sin(argp), lam = mean argument of latitude argp + M (rad).
    Why these: e, argp, M and f are singular for the near-circular orbits here
    (e ~ 1e-4..1e-3 and e = 0 exactly for circular_state), q1, q2, u, lam are not.
    """

    a: Array
    inc: Array
    raan: Array
    u: Array
    q1: Array
    q2: Array
    lam: Array

    @property
    def e(self) -> Array:
        """Eccentricity."""
        return np.hypot(self.q1, self.q2)

    @property
    def p(self) -> Array:
        """Semi-latus rectum a (1 - e^2)."""
        return self.a * (1.0 - self.q1 ** 2 - self.q2 ** 2)


def _wrap(angle: Array) -> Array:
    return np.mod(angle, _TWO_PI)


def _equation_of_center(ecf: Array, esf: Array) -> Array:
    """f - M from e cos f and e sin f, without forming f (non-singular at e = 0).

    f - E = 2 atan(beta sin f / (1 + beta cos f)), beta = e / (1 + eta), and
    E - M = e sin E = eta e sin f / (1 + e cos f).
    """
    e2 = ecf ** 2 + esf ** 2
    eta = np.sqrt(1.0 - e2)
    b = 1.0 / (1.0 + eta)
    return 2.0 * np.arctan2(b * esf, 1.0 + b * ecf) + eta * esf / (1.0 + ecf)


def osculating_elements(r: ArrayLike, v: ArrayLike, mu: float = c.MU_EARTH_M3_S2) -> Elements:
    """Osculating non-singular elements of ECI states r, v (shape (..., 3)), elliptic orbits only."""
    r, v = _states(r=r, v=v)
    r, v = np.broadcast_arrays(r, v)
    rn = np.linalg.norm(r, axis=-1)
    h = np.cross(r, v)
    hn = np.linalg.norm(h, axis=-1)
    W = h / hn[..., None]
    sin_i = np.hypot(W[..., 0], W[..., 1])
    inc = np.arctan2(sin_i, W[..., 2])
    # i = 0 (or pi): no node; take ECI x as the reference direction (raan = 0). Without
    # the special case atan2(0, -0.0) would give raan = pi for an exactly equatorial orbit.
    equatorial = sin_i == 0.0
    raan = np.where(equatorial, 0.0, np.arctan2(W[..., 0], -W[..., 1]))
    node = np.stack([np.cos(raan), np.sin(raan), np.zeros_like(raan)], axis=-1)
    perp = np.cross(W, node)                                    # 90 deg ahead of the node, in plane
    u = np.arctan2(np.sum(r * perp, axis=-1), np.sum(r * node, axis=-1))
    ecc = np.cross(v, h) / mu - r / rn[..., None]               # eccentricity vector
    q1 = np.sum(ecc * node, axis=-1)
    q2 = np.sum(ecc * perp, axis=-1)
    a = 1.0 / (2.0 / rn - np.sum(v * v, axis=-1) / mu)
    ecf = q1 * np.cos(u) + q2 * np.sin(u)                       # e cos f
    esf = q1 * np.sin(u) - q2 * np.cos(u)                       # e sin f
    lam = u - _equation_of_center(ecf, esf)
    return Elements(a, inc, _wrap(raan), _wrap(u), q1, q2, _wrap(lam))


def _true_arg_lat(lam: Array, q1: Array, q2: Array) -> Array:
    """u from the mean argument of latitude (Kepler's equation, Newton; e < 0.1 here)."""
    e = np.hypot(q1, q2)
    w = np.arctan2(q2, q1)                          # 0 for e = 0: any value is right then
    M = lam - w
    E = M + e * np.sin(M)
    for _ in range(6):                               # e <= 1e-2: converged to round-off in 3
        E = E - (E - e * np.sin(E) - M) / (1.0 - e * np.cos(E))
    eta = np.sqrt(1.0 - e * e)
    b = e / (1.0 + eta)
    f = E + 2.0 * np.arctan2(b * np.sin(E), 1.0 - b * np.cos(E))
    return _wrap(w + f)


def mean_elements(r: ArrayLike, v: ArrayLike, j2_coeff: float = c.J2_EARTH,
                  long_period: bool = False) -> Elements:
    """Mean (Brouwer, first order in J2) non-singular elements of ECI states r, v."""
    return osc_to_mean(osculating_elements(r, v), j2_coeff, long_period=long_period)


def osc_to_mean(osc: Elements, j2_coeff: float = c.J2_EARTH, r_earth_m: float = c.R_EARTH_M,
                long_period: bool = False) -> Elements:
    """First-order J2 osculating -> mean map (Brouwer / Lyddane, Schaub & Junkins App. F).

    The first-order correction d(element) is evaluated on the osculating elements with
    gamma = -J2/2 (Re/a)^2 (the sign that takes osculating to mean). Short-period terms
    always; Brouwer's long-period terms (O(e J2), O(e^2 J2); singular at the critical
    inclination 63.4 deg, which is why they are off by default) with long_period=True.
    Why it is well defined at e = 0 and i = 0:
      * e, argp, M enter only as Lyddane's complex combination
        e' exp(iM') = (e + de + i e dM) exp(iM); every term of de and e dM that is not
        multiplied by e combines into a function of u alone, so the result is
        continuous at e = 0 and argp (= atan2(q2, q1), 0 for e = 0) may be anything;
      * i and raan enter as sin(i'/2) exp(i raan') = (sin(i/2) + cos(i/2) di/2
        + i sin(i/2) draan) exp(i raan), and the long-period di, written by Schaub with
        1/tan(i), is rewritten with 1 - 11c^2 - 40c^4/(1-5c^2) = s^2 (1-15c^2)/(1-5c^2)
        so it carries sin(i) instead;
      * the outputs are q1, q2, lam (non-singular); raan' is atan2(0, 0) = 0 at i = 0.
    With j2_coeff = 0 every correction is zero and the map is the identity.
    """
    a, inc, raan, u, q1, q2, lam = (np.asarray(x, dtype=float) for x in osc)
    a, inc, raan, u, q1, q2, lam = np.broadcast_arrays(a, inc, raan, u, q1, q2, lam)
    e2 = q1 * q1 + q2 * q2
    e = np.sqrt(e2)
    eta2 = 1.0 - e2
    eta = np.sqrt(eta2)
    w = np.arctan2(q2, q1)
    f = u - w
    M = lam - w
    ecf = q1 * np.cos(u) + q2 * np.sin(u)            # e cos f
    esf = q1 * np.sin(u) - q2 * np.cos(u)            # e sin f
    cf, sf = np.cos(f), np.sin(f)
    eqc = np.mod(u - lam + np.pi, _TWO_PI) - np.pi   # f - M in (-pi, pi]: u and lam wrap at the node apart
    ar = (1.0 + ecf) / eta2                          # a / r
    ci = np.cos(inc)
    c2 = ci * ci
    s2 = 1.0 - c2
    si = np.sin(inc)
    g = -0.5 * j2_coeff * (r_earth_m / a) ** 2       # gamma_2, osc -> mean sign
    gp = g / eta2 ** 2                               # gamma_2' = gamma_2 / eta^4
    c2u, s2u = np.cos(2.0 * u), np.sin(2.0 * u)
    # e cos(2w + f), e sin(2w + f) = e exp(i(u + w)); e cos/sin(2w + 3f) = e exp(i(3u - w))
    ec1 = q1 * np.cos(u) - q2 * np.sin(u)
    es1 = q1 * np.sin(u) + q2 * np.cos(u)
    ec3 = q1 * np.cos(3.0 * u) + q2 * np.sin(3.0 * u)
    es3 = q1 * np.sin(3.0 * u) - q2 * np.cos(3.0 * u)
    cwf, swf = np.cos(u + w), np.sin(u + w)          # cos/sin(2w + f)
    cw3, sw3 = np.cos(3.0 * u - w), np.sin(3.0 * u - w)  # cos/sin(2w + 3f)
    ar2e = ar * ar * eta2
    # the two combinations shared by (F.11) and (F.13)
    phi = eqc + esf                                  # f - M + e sin f
    trig = 3.0 * s2u + 3.0 * es1 + es3               # 3 sin 2u + 3 e sin(2w+f) + e sin(2w+3f)

    # (F.7) semi-major axis
    da = a * g * ((3.0 * c2 - 1.0) * (ar ** 3 - 1.0 / eta ** 3) + 3.0 * s2 * ar ** 3 * c2u)
    # (F.9) eccentricity, short period
    poly = 3.0 * cf + 3.0 * ecf * cf + ecf * ecf * cf   # 3 cos f + 3 e cos^2 f + e^2 cos^3 f
    de = 0.5 * eta2 * (g / eta ** 6 * ((3.0 * c2 - 1.0) * (e * eta + e / (1.0 + eta) + poly)
                                      + 3.0 * s2 * (e + poly) * c2u)
                       - gp * s2 * (3.0 * cwf + cw3))
    # (F.10) inclination, short period
    di = 0.5 * gp * ci * si * (3.0 * c2u + 3.0 * ec1 + ec3)
    # (F.11) M + argp + raan, short period
    dlon = (0.25 * gp * (-6.0 * (1.0 - 5.0 * c2) * phi + (3.0 - 5.0 * c2) * trig)
            - 0.5 * gp * ci * (6.0 * phi - trig))
    # (F.12) e * dM, short period
    edM = -0.25 * gp * eta ** 3 * (2.0 * (3.0 * c2 - 1.0) * (ar2e + ar + 1.0) * sf
                                   + 3.0 * s2 * ((1.0 - ar2e - ar) * swf
                                                 + (ar2e + ar + 1.0 / 3.0) * sw3))
    # (F.13) raan, short period
    draan = -0.5 * gp * ci * (6.0 * phi - trig)

    if long_period:
        d = 1.0 - 5.0 * c2
        F = s2 * (1.0 - 15.0 * c2) / d               # = 1 - 11c^2 - 40c^4/(1-5c^2)
        G = 1.0 - 33.0 * c2 - 200.0 * c2 ** 2 / d - 400.0 * c2 ** 3 / d ** 2
        e2c2w = q1 * q1 - q2 * q2                    # e^2 cos 2w
        e2s2w = 2.0 * q1 * q2                        # e^2 sin 2w
        e_safe = np.where(e > 0.0, e, 1.0)
        ec2w = e2c2w / e_safe                        # e cos 2w (0 at e = 0)
        es2w = e2s2w / e_safe                        # e sin 2w
        de1 = 0.125 * gp * eta2 * F * ec2w
        de = de + de1
        di = di - 0.125 * gp * ci * si * (1.0 - 15.0 * c2) / d * e2c2w    # -e de1 / (eta^2 tan i)
        c_node = -0.125 * gp * ci * (11.0 + 80.0 * c2 / d + 200.0 * c2 ** 2 / d ** 2) * e2s2w
        # the two sin 2w terms of (F.11) cancel at e = 0; their sum is e^2 sin 2w times this
        dlon = dlon + 0.125 * gp * e2s2w * (-(eta2 + eta + 1.0) / (1.0 + eta) * F - 0.5 * G) + c_node
        edM = edM + 0.125 * gp * eta ** 3 * F * es2w
        draan = draan + c_node

    # Lyddane's non-singular reconstruction (F.14)-(F.22)
    Z = (e + de + 1j * edM) * np.exp(1j * M)         # e' exp(i M')
    sh, ch = np.sin(0.5 * inc), np.cos(0.5 * inc)
    K = (sh + 0.5 * ch * di + 1j * sh * draan) * np.exp(1j * raan)   # sin(i'/2) exp(i raan')
    inc_m = 2.0 * np.arcsin(np.minimum(np.abs(K), 1.0))
    raan_m = np.angle(K)
    lam_m = lam + raan + dlon - raan_m               # (M + w + raan)' - raan'
    qm = np.exp(1j * lam_m) * np.conj(Z)             # e' exp(i w'), w' = lam' - M'
    q1m, q2m = qm.real, qm.imag
    return Elements(a + da, inc_m, _wrap(raan_m), _true_arg_lat(lam_m, q1m, q2m), q1m, q2m, _wrap(lam_m))


# ---- secular J2 rates and the drift ----------------------------------------------

class SecularRates(NamedTuple):
    """Secular rates (rad/s) of the mean elements under J2 (Brouwer, first order)."""

    mean_motion: Array       # dM/dt = n (1 + 3/4 J2 (Re/p)^2 eta (3 cos^2 i - 1))
    argp_rate: Array         # dw/dt = 3/4 J2 (Re/p)^2 n (5 cos^2 i - 1)
    raan_rate: Array         # dRAAN/dt = -3/2 J2 (Re/p)^2 n cos i
    lam_rate: Array          # d(M + w)/dt, mean argument of latitude


def secular_rates(mean: Elements, j2_coeff: float = c.J2_EARTH, mu: float = c.MU_EARTH_M3_S2,
                  r_earth_m: float = c.R_EARTH_M) -> SecularRates:
    """Secular rates from mean elements; j2_coeff = 0 gives the Keplerian n, 0, 0, n."""
    a = np.asarray(mean.a, dtype=float)
    e2 = np.asarray(mean.q1, dtype=float) ** 2 + np.asarray(mean.q2, dtype=float) ** 2
    eta = np.sqrt(1.0 - e2)
    n = np.sqrt(mu / a ** 3)
    ci = np.cos(mean.inc)
    k = 0.75 * j2_coeff * (r_earth_m / (a * (1.0 - e2))) ** 2 * n
    dM = n + k * eta * (3.0 * ci * ci - 1.0)
    dw = k * (5.0 * ci * ci - 1.0)
    dO = -2.0 * k * ci
    return SecularRates(dM, dw, dO, dM + dw)


def _pair_mean(r1: ArrayLike, v1: ArrayLike, r2: ArrayLike, v2: ArrayLike,
               j2: bool) -> tuple[Elements, Elements, SecularRates, SecularRates]:
    r1, v1, r2, v2 = _states(r1=r1, v1=v1, r2=r2, v2=v2)
    j2c = c.J2_EARTH if j2 else 0.0
    m1 = mean_elements(r1, v1, j2c) if j2 else osculating_elements(r1, v1)
    m2 = mean_elements(r2, v2, j2c) if j2 else osculating_elements(r2, v2)
    return m1, m2, secular_rates(m1, j2c), secular_rates(m2, j2c)


def _drift_rate(m1: Elements, s1: SecularRates, s2: SecularRates) -> Array:
    # along-track separation ~ a (d lam + cos i d raan): the in-plane angle to sat 2's
    # projection on sat 1's plane, to first order in the differences
    ci = np.cos(m1.inc)
    return m1.a * ((s2.lam_rate + ci * s2.raan_rate) - (s1.lam_rate + ci * s1.raan_rate))


def drift_rate_m_s(r1: ArrayLike, v1: ArrayLike, r2: ArrayLike, v2: ArrayLike, j2: bool = True) -> Array:
    """Secular along-track drift rate of sat 2 w.r.t. sat 1 (m/s) from mean elements.

    a1_mean [(dlam2/dt + cos i1 dRAAN2/dt) - (dlam1/dt + cos i1 dRAAN1/dt)]; j2=False
    uses the osculating (= Keplerian mean) elements and Keplerian rates, a1 (n2 - n1).
    """
    m1, _, s1, s2 = _pair_mean(r1, v1, r2, v2, j2)
    return _drift_rate(m1, s1, s2)


def mean_period_s(mean: Elements, mu: float = c.MU_EARTH_M3_S2) -> Array:
    """2 pi / n of the mean semi-major axis: the 'orbit' of drift_m_per_orbit."""
    return _TWO_PI * np.sqrt(np.asarray(mean.a, dtype=float) ** 3 / mu)


def drift_m_per_orbit(r1: ArrayLike, v1: ArrayLike, r2: ArrayLike, v2: ArrayLike, j2: bool = True,
                      orbit_s: ArrayLike | None = None) -> Array:
    """Secular drift per orbit (m): drift_rate_m_s times orbit_s (default: sat 1's mean period 2 pi/n1).

    Under J2 the anomalistic, draconitic and Keplerian periods differ by ~1e-3; pass
    orbit_s to state the drift per the same orbit a measurement uses.
    """
    m1, _, s1, s2 = _pair_mean(r1, v1, r2, v2, j2)
    T = mean_period_s(m1) if orbit_s is None else np.asarray(orbit_s, dtype=float)
    return _drift_rate(m1, s1, s2) * T


def c1_equivalent(drift_m_per_orbit: ArrayLike) -> Array:
    """C1 (m) whose HCW drift is the given drift per orbit: x = -3 C1 w t -> C1 = -drift / (6 pi)."""
    return -np.asarray(drift_m_per_orbit, dtype=float) / (6.0 * np.pi)


# ---- measurement from a recorded series -------------------------------------------

def measured_secular_drift(t_s: ArrayLike, x_along_m: ArrayLike, orbit_s: float, n_orbits: int = 3) -> float:
    """Secular along-track drift (m per orbit) measured over the last n_orbits of a series.

    Least-squares fit of x = c0 + b t + sum_{k=1,2} (ck cos k w t + sk sin k w t),
    w = 2 pi / orbit_s, over t >= t_end - n_orbits orbit_s; returns b orbit_s.
    Why this estimator: the free relative motion is a drift plus oscillation at the
    orbital frequency (HCW C2, C3; eccentricity of the along-track arc scale) and its
    second harmonic (J2's 2u terms), and the fit is exact for that model whatever the
    sampling (irregular rows, gaps, NaN rows are dropped), uses every sample (less
    noise than differencing two one-orbit means), and, the window being symmetric
    about its centre, returns the drift rate at the window centre for a constant
    differential drag (quadratic x). A plain slope without the harmonics would be
    biased, since t and sin(w t) are not orthogonal over whole orbits. NaN if the
    finite samples do not cover n_orbits orbits (to within one sample step) or
    are fewer than 12.
    """
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x_along_m, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t_s must be 1-D, got shape {t.shape}")
    if x.shape != t.shape:
        raise ValueError(f"x_along_m must have the shape of t_s {t.shape}, got {x.shape}")
    if not (np.isfinite(orbit_s) and orbit_s > 0.0):
        raise ValueError(f"orbit_s must be positive and finite, got {orbit_s}")
    if int(n_orbits) != n_orbits or n_orbits < 1:
        raise ValueError(f"n_orbits must be a positive integer, got {n_orbits}")
    ok = np.isfinite(t) & np.isfinite(x)
    t, x = t[ok], x[ok]
    if t.size < 12:
        return float("nan")
    order = np.argsort(t, kind="stable")
    t, x = t[order], x[order]
    span = n_orbits * orbit_s
    step = float(np.median(np.diff(t)))
    if t[-1] - t[0] < span - step:                 # samples cover the window to within one step
        return float("nan")
    sel = t >= t[-1] - span
    t, x = t[sel], x[sel]
    if t.size < 12:
        return float("nan")
    tc = 0.5 * (t[0] + t[-1])
    tau = t - tc                                   # centred: conditioning, and b is the mid-window slope
    wt = _TWO_PI / orbit_s * tau
    D = np.stack([np.ones_like(tau), tau / orbit_s, np.cos(wt), np.sin(wt), np.cos(2 * wt), np.sin(2 * wt)],
                 axis=-1)
    coef, *_ = np.linalg.lstsq(D, x, rcond=None)
    return float(coef[1])


class DriftSeries(NamedTuple):
    """Per-row drift quantities of recorded states (see drift_series)."""

    along_track_m: Array      # curvilinear x (input of measured_secular_drift)
    c1_curvilinear_m: Array   # x'/w + 2 z in curvilinear coordinates, w = 2 pi / orbit
    drift_m_per_orbit: Array  # mean-element secular drift
    c1_equivalent_m: Array    # -drift / (6 pi)


def drift_series(r1: ArrayLike, v1: ArrayLike, r2: ArrayLike, v2: ArrayLike, j2: bool = True,
                 orbit_s: ArrayLike | None = None) -> DriftSeries:
    """Drift quantities for arrays of ECI states (shape (n, 3) each), one value per row.

    Vectorised over rows (~25 ms for 1e4 rows) so the SIL harness can evaluate a whole
    recorded run after it ends. orbit_s as in drift_m_per_orbit (default sat 1's mean
    period per row). The curvilinear rates take sat 1's gravity acceleration (J2 when
    j2) for the frame's roll: without it, under J2, x' is off by ~5e-7 rad/s times the
    cross-track offset (0.13 m of C1 at y = 300 m). Drag has no orbit-normal component
    in a still atmosphere, so leaving it out does not change the frame rate.
    """
    m1, _, s1, s2 = _pair_mean(r1, v1, r2, v2, j2)
    T = mean_period_s(m1) if orbit_s is None else np.asarray(orbit_s, dtype=float)
    drift = _drift_rate(m1, s1, s2) * T
    pos, vel = curvilinear_relative(r1, v1, r2, v2, a1=orbit.gravity_accel(np.asarray(r1, dtype=float), j2=j2))
    return DriftSeries(pos[..., 0], c1_curvilinear(pos, vel, _TWO_PI / T), drift, c1_equivalent(drift))
