"""Drag (1) sign and size, atmosphere models."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim import atmosphere, field, hcw, orbit
from sim import attitude as att
from sim import constants as c
from sim.plant import FormationPlant, PlantConfig
import reference_dynamics as rd


def _pair_at_attitudes(alpha1: float, alpha2: float, **kw: object) -> FormationPlant:
    """Two satellites 10 m apart on a circular orbit, each rotating with its orbital frame at alpha_i.

    With gravity gradient off and no disturbance the body spins about its max-inertia axis x = orbit
    normal at exactly the orbital rate, so alpha stays constant."""
    cfg = PlantConfig(gravity_gradient=False, **kw)  # type: ignore[arg-type]
    plant = FormationPlant(cfg, np.random.default_rng(0))
    r1, v1 = orbit.circular_state(340e3, 0.9, 0.0, 0.0)
    r2, v2 = orbit.relative_to_eci(r1, v1, np.array([-10.0, 0.0, 0.0]), np.zeros(3))
    plant.set_state(r_eci_m=np.stack([r1, r2]), v_eci_m_s=np.stack([v1, v2]),
                    q_body_orb=np.stack([att.target_quaternion(alpha1), att.target_quaternion(alpha2)]),
                    rate_body_orb_rad_s=np.zeros((2, 3)))
    return plant


def test_drag_force_1_and_differential_acceleration() -> None:
    f0 = rd.drag_force(0.0, 1e-11, 7700.0)
    f90 = rd.drag_force(math.pi / 2, 1e-11, 7700.0)
    assert f0 == pytest.approx(-0.5 * 2 * 1e-11 * 7700 ** 2 * 0.01)
    assert f90 == pytest.approx(-0.5 * 2 * 1e-11 * 7700 ** 2 * 0.03)
    assert rd.differential_accel(0.0, math.pi / 2, 1e-11, 7700.0) == pytest.approx((f90 - f0) / 3.0)
    assert rd.max_differential_accel(1e-11, 7700.0) == pytest.approx((f0 - f90) / 3.0)


def test_plant_drag_sign_relative_acceleration_of_sat2() -> None:
    """x-acceleration of sat 2 relative to sat 1 = -(1/2) Ca rho V^2 dS (sin a2 - sin a1)/m (constant rho)."""
    a1, a2 = 0.2, 1.3
    plant = _pair_at_attitudes(a1, a2)
    tr = plant.truth()
    np.testing.assert_allclose(tr.alpha_rad, [a1, a2], atol=1e-9)
    V = np.linalg.norm(plant.v_eci_m_s, axis=1)
    for i, a in enumerate((a1, a2)):
        assert tr.drag_accel_m_s2[i] == pytest.approx(rd.drag_force(a, 1e-11, V[i]) / 3.0, rel=1e-12)
    u = tr.drag_accel_m_s2[1] - tr.drag_accel_m_s2[0]
    assert u < 0.0    # sat 2 presents more area: it is slowed relative to sat 1
    assert u == pytest.approx(float(rd.differential_accel(a1, a2, 1e-11, V[0])), rel=1e-5)


def test_plant_differential_drag_moves_the_pair_as_hcw_constant_u() -> None:
    """(rel state with differential drag) - (same without) after 1500 s equals the forced HCW response."""
    a1, a2 = 0.2, 1.3
    out = []
    for diff in (True, False):
        plant = _pair_at_attitudes(a1, a2, differential_drag=diff)
        zero = np.zeros((2, 3))
        for _ in range(1500):
            plant.step(zero, 1.0)
        tr = plant.truth()
        out.append(np.concatenate([tr.rel_pos_m, tr.rel_vel_m_s]))
        np.testing.assert_allclose(tr.alpha_rad, [a1, a2], atol=1e-5)    # drag decay: frame speeds up slightly
    V = math.sqrt(c.MU_EARTH_M3_S2 / (c.R_EARTH_M + 340e3))
    u = float(rd.differential_accel(a1, a2, 1e-11, V))
    w0 = float(orbit.mean_motion(c.R_EARTH_M + 340e3))
    hp, hv = hcw.constant_u(np.zeros(3), np.zeros(3), w0, u, [1500.0])
    diff = out[0] - out[1]
    assert diff[0] < 0.0
    np.testing.assert_allclose(diff[:3], hp[0], rtol=0.01, atol=1e-4 * abs(hp[0][0]))
    np.testing.assert_allclose(diff[3:], hv[0], rtol=0.01, atol=1e-4 * abs(hv[0][0]))


def test_exponential_atmosphere_in_the_plant() -> None:
    plant = _pair_at_attitudes(0.0, 0.0, atmosphere="exponential")
    r = np.linalg.norm(plant.r_eci_m, axis=1)
    rho = rd.exponential_density(r - c.R_EARTH_M)
    assert rd.exponential_density(340e3) == pytest.approx(1e-11)
    assert rd.exponential_density(340e3 + 53.3e3) == pytest.approx(1e-11 / math.e)
    V = np.linalg.norm(plant.v_eci_m_s, axis=1)
    np.testing.assert_allclose(plant.truth().drag_accel_m_s2, rd.drag_force(0.0, rho, V) / 3.0, rtol=1e-12)


def test_corotating_atmosphere_changes_airflow() -> None:
    """The Earth-rotation wind (~0.4 km/s at 340 km) reduces the airspeed of a prograde orbit."""
    plant = _pair_at_attitudes(math.pi / 2, math.pi / 2, corotating_atmosphere=True)
    r, v = plant.r_eci_m, plant.v_eci_m_s
    v_rel = v - np.cross([0.0, 0.0, c.OMEGA_EARTH_RAD_S], r)
    z_b = np.einsum("nji,nj->ni", att.quat_to_dcm(plant.q_body_eci), np.tile([0.0, 0, 1], (2, 1)))
    a = rd.drag_accel_eci(v_rel, z_b, np.full(2, 1e-11))
    x_orb = orbit.orbital_frame_dcm(r, v)[:, 0]
    np.testing.assert_allclose(plant.truth().drag_accel_m_s2, np.sum(a * x_orb, axis=1), rtol=1e-12)
    assert np.all(np.linalg.norm(v_rel, axis=1) < np.linalg.norm(v, axis=1))


def test_geodetic_conversion_round_trip() -> None:
    lat, lon, h = math.radians(47.0), math.radians(-120.0), 340e3
    a, f = c.R_EARTH_M, c.WGS84_F
    e2 = f * (2 - f)
    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    r = np.array([(n + h) * math.cos(lat) * math.cos(lon), (n + h) * math.cos(lat) * math.sin(lon),
                  (n * (1 - e2) + h) * math.sin(lat)])
    la, lo, hh = atmosphere.ecef_to_geodetic(r)
    assert (float(la), float(lo), float(hh)) == pytest.approx((lat, lon, h), abs=1e-9 * a)


def test_nrlmsis_density_offline_with_explicit_indices() -> None:
    """pymsis with F10.7/Ap given: a plausible 340 km density, rising with solar activity."""
    r, _ = orbit.circular_state(340e3, 0.9, 0.0, np.array([0.0, 1.0]))
    low = atmosphere.Msis("2025-01-01T00:00:00", 0.0, 70.0, 70.0, 4.0).density(r, 0.0)
    high = atmosphere.Msis("2025-01-01T00:00:00", 0.0, 250.0, 250.0, 4.0).density(r, 0.0)
    assert np.all((1e-12 < low) & (low < high) & (high < 1e-10))
    assert np.all(high / low > 3.0)


def test_plant_with_nrlmsis_interpolates_between_evaluations() -> None:
    """Every msis_update_s the model is evaluated at the satellites and at their predicted positions
    at the interval's end; each step holds the straight line's value at its mid-point, and the drag
    uses it."""
    cfg = PlantConfig(atmosphere="nrlmsis", msis_update_s=10.0, gravity_gradient=False)
    plant = FormationPlant(cfg, np.random.default_rng(1))
    ref = atmosphere.Msis(cfg.epoch_utc, cfg.theta0_rad, 150.0, 150.0, 15.0)
    zero = np.zeros((2, 3))
    np.testing.assert_allclose(plant.truth().density_kg_m3, ref.density(plant.r_eci_m, 0.0), rtol=1e-12)
    r0, v0 = plant.r_eci_m, plant.v_eci_m_s
    rho_end = ref.density(atmosphere.predict_position(r0, v0, 10.0), 10.0)
    rho_start = ref.density(r0, 0.0)
    for k in range(10):
        plant.step(zero, 1.0)
        np.testing.assert_allclose(plant._rho, rho_start + (k + 0.5) / 10.0 * (rho_end - rho_start), rtol=1e-12)
    plant.step(zero, 1.0)                                  # a new interval from the true position at 10 s
    tr = plant.truth()
    assert np.all(np.abs(tr.density_kg_m3 / ref.density(plant.r_eci_m, plant.t_s) - 1.0) < 1e-3)
    V = np.linalg.norm(plant.v_eci_m_s, axis=1)
    np.testing.assert_allclose(tr.drag_accel_m_s2, rd.drag_force(tr.alpha_rad, tr.density_kg_m3, V) / 3.0,
                               rtol=1e-5)
    assert field.parse_epoch(cfg.epoch_utc).year == 2025
