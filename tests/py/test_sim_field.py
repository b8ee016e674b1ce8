"""Geomagnetic field models against ppigrf's IGRF and the paper's (14)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim import attitude as att
from sim import constants as c
from sim import field, orbit
from sim.plant import FormationPlant, PlantConfig
import reference_dynamics as rd

R340 = c.R_EARTH_M + 340e3
EPOCH = "2025-01-01T00:00:00"


@pytest.fixture(scope="module")
def igrf() -> field.IgrfCoefficients:
    return field.igrf_coefficients(EPOCH)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cosang = np.sum(a * b, axis=-1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    return np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))


def test_interface_dipole_coefficients_are_igrf14_2025(igrf: field.IgrfCoefficients) -> None:
    import ppigrf

    g, h = ppigrf.ppigrf.read_shc(ppigrf.ppigrf.shc_fn)
    row = [i for i, t in enumerate(g.index) if t.year == 2025][0]
    assert g[(1, 0)].iloc[row] * 1e-9 == pytest.approx(c.DIPOLE_G10_T, abs=0.05e-9)
    assert g[(1, 1)].iloc[row] * 1e-9 == pytest.approx(c.DIPOLE_G11_T, abs=0.05e-9)
    assert h[(1, 1)].iloc[row] * 1e-9 == pytest.approx(c.DIPOLE_H11_T, abs=0.05e-9)
    np.testing.assert_allclose([igrf.g_T[1, 0], igrf.g_T[1, 1], igrf.h_T[1, 1]],
                               [c.DIPOLE_G10_T, c.DIPOLE_G11_T, c.DIPOLE_H11_T], atol=1e-15)


@pytest.mark.parametrize("degree", [1, 13])
def test_compiled_synthesis_matches_ppigrf(igrf: field.IgrfCoefficients, degree: int) -> None:
    rng = np.random.default_rng(0)
    u = rng.standard_normal((300, 3))
    r = u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(6.5e6, 8.0e6, (300, 1))
    co = field.igrf_coefficients(EPOCH, degree)
    ours = field.igrf_ecef(r, co)
    ref = field.ppigrf_ecef(r, igrf.date, max_degree=degree)
    np.testing.assert_allclose(ours, ref, atol=1e-13)      # 1e-4 nT
    if degree == 1:   # degree-1 synthesis is the vector dipole formula
        np.testing.assert_allclose(field.dipole(r, field.DIPOLE_G_ECEF_T), ours, atol=1e-15)


def test_non_dipole_power_matches_the_lowes_spectrum(igrf: field.IgrfCoefficients) -> None:
    """Mean square of IGRF - dipole over the 340 km sphere equals the Lowes-Mauersberger sum
    sum_{n>=2} (n+1)(a/r)^(2n+4) sum_m (g^2 + h^2) (relative to n = 1), within sampling error."""
    a = c.IGRF_R_REF_M
    R = [(n + 1) * (a / R340) ** (2 * n + 4) * np.sum(igrf.g_T[n, :n + 1] ** 2 + igrf.h_T[n, :n + 1] ** 2)
         for n in range(1, 14)]
    predicted = sum(R[1:]) / R[0]
    rng = np.random.default_rng(1)
    u = rng.standard_normal((40000, 3))
    r = u / np.linalg.norm(u, axis=1, keepdims=True) * R340
    bi = field.igrf_ecef(r, igrf)
    bd = field.dipole(r, field.DIPOLE_G_ECEF_T)
    measured = np.mean(np.sum((bi - bd) ** 2, axis=1)) / np.mean(np.sum(bd ** 2, axis=1))
    assert measured == pytest.approx(predicted, rel=0.03)
    assert 0.05 < predicted < 0.12      # the non-dipole field is ~30 % rms of the dipole at 340 km


def test_inclined_dipole_vs_igrf_along_a_340_km_orbit(igrf: field.IgrfCoefficients) -> None:
    """12 h of a 51.6 deg, 340 km orbit with the Earth rotating, in ECI.

    Measured (python -m sim.bench.field_error): direction error rms 10.8 deg, max 36.2 deg;
    magnitude error rms 16 %, max 60 % (South Atlantic Anomaly). Bounds: rms direction
    < 12.5 deg, rms magnitude < 17.5 %, max direction < 40 deg. The same bounds reject a
    dipole turned the wrong way (rms 18.4 deg) or not turned at all (14.9 deg), and the
    direct dipole (13.4 deg), so they test the conventions, not only the code path.
    """
    t = np.arange(0.0, 43200.0, 20.0)
    w0 = float(orbit.mean_motion(R340))
    r, _ = orbit.circular_state(340e3, math.radians(51.6), 0.3, w0 * t)
    theta0 = 0.7
    bi = field.igrf_eci(r, t, igrf, theta0)

    def within(b: np.ndarray) -> bool:
        ang = _angle_deg(b, bi)
        mag = np.linalg.norm(b, axis=1) / np.linalg.norm(bi, axis=1) - 1.0
        return bool(np.sqrt(np.mean(ang ** 2)) < 12.5 and np.sqrt(np.mean(mag ** 2)) < 0.175 and ang.max() < 40.0)

    assert within(field.inclined_dipole_eci(r, t, theta0))
    assert not within(field.inclined_dipole_eci(r, -t, theta0))
    assert not within(field.inclined_dipole_eci(r, 0.0 * t, theta0))
    assert not within(field.direct_dipole_eci(r))


def test_direct_dipole_formula_14_matches_vector_form() -> None:
    inc = math.radians(51.6)
    u = np.linspace(0, 2 * math.pi, 37)
    r, v = orbit.circular_state(340e3, inc, 1.1, u)
    b_eci = field.direct_dipole_eci(r)
    b_orb = np.einsum("nij,nj->ni", orbit.orbital_frame_dcm(r, v), b_eci)
    np.testing.assert_allclose(b_orb, rd.direct_dipole_orb(u, inc, R340), atol=1e-15)
    # field points north at the equator (u = 0: B = B0 (sin i, cos i, 0) in orb = +z_eci)
    np.testing.assert_allclose(b_eci[0] / np.linalg.norm(b_eci[0]), [0, 0, 1], atol=1e-12)


def test_inclined_dipole_is_fixed_in_the_rotating_earth() -> None:
    r_ecef = np.array([4.0e6, -3.0e6, 4.5e6])
    b = []
    for t in (0.0, 1000.0, 30000.0):
        r_eci = field.ecef_to_eci(r_ecef, t, 0.2)
        b.append(field.eci_to_ecef(field.inclined_dipole_eci(r_eci, t, 0.2), t, 0.2))
    np.testing.assert_allclose(b[1], b[0], atol=1e-18)
    np.testing.assert_allclose(b[2], b[0], atol=1e-18)
    # theta grows with t at the Earth's rate, about +z (an ECEF point moves east in ECI)
    p1 = field.ecef_to_eci(np.array([1.0, 0, 0]), 1.0, 0.0)
    np.testing.assert_allclose(p1, [math.cos(c.OMEGA_EARTH_RAD_S), math.sin(c.OMEGA_EARTH_RAD_S), 0], atol=1e-15)


@pytest.mark.parametrize("model", ["inclined_dipole", "direct_dipole", "igrf"])
def test_plant_field_is_the_model_rotated_to_body(model: str, igrf: field.IgrfCoefficients) -> None:
    cfg = PlantConfig(field_model=model, earth_rot_angle0_rad=0.4, drag=False)
    plant = FormationPlant(cfg, np.random.default_rng(2))
    zero = np.zeros((2, 3))
    for _ in range(37):
        plant.step(zero, 1.0)
    r = plant.r_eci_m
    t = plant.t_s
    if model == "inclined_dipole":
        b = field.inclined_dipole_eci(r, t, 0.4)
    elif model == "direct_dipole":
        b = field.direct_dipole_eci(r)
    else:
        b = field.igrf_eci(r, t, igrf, 0.4)
    np.testing.assert_allclose(plant.b_eci_T, b, atol=1e-16)
    tr = plant.truth()
    b_orb = np.einsum("nij,nj->ni", orbit.orbital_frame_dcm(r, plant.v_eci_m_s), b)
    np.testing.assert_allclose(tr.b_body_T, np.einsum("nij,nj->ni", att.quat_to_dcm(tr.q_body_orb), b_orb),
                               atol=1e-14)


def test_gmst_helper() -> None:
    assert field.gmst_rad("2000-01-01T12:00:00") == pytest.approx(math.radians(280.46061837))
    # one sidereal day later the angle is back (to 1e-6 rad)
    d0 = field.gmst_rad("2025-03-01T00:00:00")
    assert field.gmst_rad("2025-03-01T23:56:04.0905") == pytest.approx(d0, abs=1e-6)
    with pytest.raises(ValueError, match="epoch_utc"):
        field.gmst_rad("noon")
