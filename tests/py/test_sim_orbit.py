"""Orbit propagation, the orbital frame, relative state and HCW agreement."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim import attitude as att
from sim import constants as c
from sim import hcw, orbit
from sim.plant import FormationPlant, PlantConfig
import reference_dynamics as rd

W0 = float(orbit.mean_motion(c.R_EARTH_M + 340e3))


def test_orbital_frame_axes_and_rotation_plus_w0_about_plus_y() -> None:
    r, v = orbit.circular_state(340e3, 0.9, 0.4, 1.0)
    A = orbit.orbital_frame_dcm(r, v)
    np.testing.assert_allclose(A[2], r / np.linalg.norm(r), atol=1e-15)               # z radial out
    np.testing.assert_allclose(A[0], v / np.linalg.norm(v), atol=1e-12)               # x with velocity (circular)
    np.testing.assert_allclose(A @ A.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(A) == pytest.approx(1.0)
    h = 0.5
    rp, vp = orbit.propagate(r, v, h, 1)
    rm, vm = orbit.propagate(r, v, -h, 1)
    # A(t) obeys A' = -[w x] A with w the frame rate in its own axes (as a body frame does)
    adot = (orbit.orbital_frame_dcm(rp, vp) - orbit.orbital_frame_dcm(rm, vm)) / (2 * h)
    wx = -adot @ A.T
    w = np.array([wx[2, 1], wx[0, 2], wx[1, 0]])
    np.testing.assert_allclose(w, [0.0, W0, 0.0], atol=1e-10)
    np.testing.assert_allclose(orbit.orbital_frame_rate(r, v), [0.0, W0, 0.0], atol=1e-15)
    # d z_hat/dt = w0 x_hat
    zdot = (rp / np.linalg.norm(rp) - rm / np.linalg.norm(rm)) / (2 * h)
    np.testing.assert_allclose(zdot, W0 * A[0], atol=1e-10)


def test_rk4_two_body_accuracy_over_12_hours() -> None:
    """1 s RK4 on a 340 km circular orbit: position error after 12 h < 1e-4 m (measured 7e-6 m)."""
    r0, v0 = orbit.circular_state(340e3, 0.9, 0.0, 0.0)
    r, v = orbit.propagate(r0, v0, 1.0, 43200)
    re, ve = orbit.circular_state(340e3, 0.9, 0.0, W0 * 43200)
    assert np.linalg.norm(r - re) < 1e-4
    assert np.linalg.norm(v - ve) < 1e-7


def test_j2_acceleration_is_gradient_of_the_j2_potential() -> None:
    def potential(r: np.ndarray) -> float:
        rn = np.linalg.norm(r)
        s = r[2] / rn
        return c.MU_EARTH_M3_S2 / rn * (1 - c.J2_EARTH * (c.R_EARTH_M / rn) ** 2 * 0.5 * (3 * s * s - 1))

    r = np.array([3.1e6, -4.2e6, 4.4e6])
    h = 1.0
    grad = np.array([(potential(r + h * e) - potential(r - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(orbit.gravity_accel(r, j2=True), grad, rtol=1e-7)     # the kernel
    np.testing.assert_allclose(rd.gravity_accel(r, j2=True), grad, rtol=1e-7)        # the numpy reference
    np.testing.assert_allclose(orbit.gravity_accel(r, j2=True), rd.gravity_accel(r, j2=True), rtol=1e-14)
    # the kernel's propagation integrates that acceleration
    rr, vv = orbit.propagate(r, np.array([0.0, 0.0, 0.0]), 1e-3, 1, j2=True)
    np.testing.assert_allclose(vv / 1e-3, rd.gravity_accel(r, j2=True), rtol=1e-6)


@pytest.mark.parametrize("j2", [False, True])
def test_relative_velocity_is_the_rotating_frame_derivative(j2: bool) -> None:
    """rel_vel equals d/dt rel_pos (central differences of the propagated pair), J2 on or off."""
    cfg = PlantConfig(drag=False, j2=j2)
    plant = FormationPlant(cfg, np.random.default_rng(1))
    r1, v1 = orbit.circular_state(340e3, 0.9, 0.3, 0.7)
    r2, v2 = orbit.relative_to_eci(r1, v1, np.array([-300.0, 40.0, 25.0]), np.array([0.1, -0.05, 0.2]))
    r = np.stack([r1, r2])
    v = np.stack([v1, v2])
    h = 0.5
    rp, vp = orbit.propagate(r, v, h, 1, j2=j2)
    rm, vm = orbit.propagate(r, v, -h, 1, j2=j2)
    plant.set_state(r_eci_m=rp, v_eci_m_s=vp)
    pos_p = plant.truth().rel_pos_m
    plant.set_state(r_eci_m=rm, v_eci_m_s=vm)
    pos_m = plant.truth().rel_pos_m
    plant.set_state(r_eci_m=r, v_eci_m_s=v)
    tr = plant.truth()
    np.testing.assert_allclose(tr.rel_vel_m_s, (pos_p - pos_m) / (2 * h), atol=2e-7)
    # kernel and numpy reference agree (numpy given the same acceleration of satellite 1)
    a1 = orbit.gravity_accel(r1, j2=j2)
    p_np, v_np = rd.relative_state(r1, v1, r2, v2, a1)
    np.testing.assert_allclose(tr.rel_pos_m, p_np, atol=1e-8)
    np.testing.assert_allclose(tr.rel_vel_m_s, v_np, atol=1e-11)
    # and the inverse map round-trips
    r2b, v2b = orbit.relative_to_eci(r1, v1, p_np, v_np, a1)
    np.testing.assert_allclose(r2b, r2, atol=1e-8)
    np.testing.assert_allclose(v2b, v2, atol=1e-11)


def _nonlinear_vs_hcw(scale: float) -> np.ndarray:
    cfg = PlantConfig(drag=False, gravity_gradient=False)
    plant = FormationPlant(cfg, np.random.default_rng(2))
    r1, v1 = orbit.circular_state(340e3, 0.9, 0.3, 0.2)
    p0 = np.array([-50.0, 20.0, 10.0]) * scale
    u0 = np.array([0.01, 0.005, 0.02]) * scale
    r2, v2 = orbit.relative_to_eci(r1, v1, p0, u0)
    plant.set_state(r_eci_m=np.stack([r1, r2]), v_eci_m_s=np.stack([v1, v2]))
    period = 2 * math.pi / W0
    n = int(round(period))
    zero = np.zeros((2, 3))
    for _ in range(n):
        plant.step(zero, period / n)
    hp, hv = hcw.free(p0, u0, W0, [period])
    tr = plant.truth()
    return np.concatenate([tr.rel_pos_m - hp[0], tr.rel_vel_m_s - hv[0]])


def test_nonlinear_relative_motion_matches_hcw_over_one_orbit() -> None:
    """55 m separation, circular reference, two-body: |position error| after one orbit < 5 cm
    (measured 3.3 cm) and < 5e-6 m/s in velocity; the error is the quadratic nonlinearity
    (ten times the separation -> 100 times the error), not a frame or sign mistake."""
    e1 = _nonlinear_vs_hcw(1.0)
    e10 = _nonlinear_vs_hcw(10.0)
    assert np.linalg.norm(e1[:3]) < 0.05
    assert np.linalg.norm(e1[3:]) < 5e-6
    assert np.linalg.norm(e10[:3]) / np.linalg.norm(e1[:3]) == pytest.approx(100.0, rel=0.05)


def test_orbit_alpha_and_rate_truth_for_target_attitude() -> None:
    """A satellite held at the target attitude (rotating with its orbital frame) reports alpha and Omega = 0."""
    cfg = PlantConfig(drag=False)
    plant = FormationPlant(cfg, np.random.default_rng(3))
    q = np.stack([att.target_quaternion(0.3), att.target_quaternion(1.2)])
    plant.set_state(q_body_orb=q, rate_body_orb_rad_s=np.zeros((2, 3)))
    tr = plant.truth()
    np.testing.assert_allclose(tr.alpha_rad, [0.3, 1.2], atol=1e-6)     # airflow = v, ~1e-7 off x_orb
    np.testing.assert_allclose(tr.rate_body_orb_rad_s, 0.0, atol=1e-15)
    np.testing.assert_allclose(np.abs(np.sum(tr.q_body_orb * q, axis=1)), 1.0, atol=1e-12)
    # absolute rate is A (0, w_orb, 0): the orbit normal is body x for these targets
    np.testing.assert_allclose(plant.omega_body_rad_s[:, 0], np.linalg.norm(np.cross(plant.r_eci_m, plant.v_eci_m_s),
                               axis=1) / np.linalg.norm(plant.r_eci_m, axis=1) ** 2, rtol=1e-12)
