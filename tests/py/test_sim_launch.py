"""Launch (16) under J2: the launcher flies the satellites' dynamics, so a perfect launch drifts nowhere."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from sim import drift, orbit
from sim.plant import FormationPlant, PlantConfig
import reference_dynamics as rd


def _free_pair(cfg: PlantConfig, seed: int = 4) -> FormationPlant:
    return FormationPlant(dataclasses.replace(cfg, drag=False, gravity_gradient=False), np.random.default_rng(seed))


def test_perfect_launch_under_j2_has_no_secular_drift() -> None:
    """Zero ejection error, J2 on: the two satellites leave the same launcher trajectory, so their mean
    along-track drift is zero (measured over a day of free flight) and their radial relative velocity
    stays at the Keplerian value instead of the ~0.12 m/s a Keplerian launcher would inject."""
    kep = _free_pair(PlantConfig(eject_sigma_m_s=0.0, j2=False))
    j2 = _free_pair(PlantConfig(eject_sigma_m_s=0.0, j2=True))
    v_kep, v_j2 = kep.truth().rel_vel_m_s, j2.truth().rel_vel_m_s
    assert abs(v_j2[2] - v_kep[2]) < 2e-3                   # radial: the launcher's own J2 motion only
    r, v = j2.r_eci_m, j2.v_eci_m_s
    d0 = float(drift.drift_m_per_orbit(r[0], v[0], r[1], v[1]))
    assert abs(d0) < 0.05                                    # m per orbit (vs 18.85 for |C1| = 1 m)
    t, x = [], []
    for _ in range(24 * 6):
        j2.step(np.zeros((2, 3)), 600.0)
        r, v = j2.r_eci_m, j2.v_eci_m_s
        pos, _ = drift.curvilinear_relative(r[0], v[0], r[1], v[1])
        t.append(j2.t_s)
        x.append(pos[0])
    orbit_s = 2 * math.pi / j2.omega0_rad_s
    measured = drift.measured_secular_drift(np.array(t), np.array(x), orbit_s, n_orbits=12)
    assert abs(measured) < 0.05
    # what the consistent launcher avoids: a Keplerian launcher state for satellite 1, flown 10 s under J2,
    # against satellite 2 from the Keplerian launcher at t = 0
    w0 = j2.omega0_rad_s
    rl, vl = orbit.circular_state(340e3, math.radians(51.6), 0.0, -10.0 * w0)
    r0, v0 = orbit.circular_state(340e3, math.radians(51.6), 0.0, 0.0)
    e = np.array([0.5, 0.0, 0.0])
    r1, v1 = orbit.propagate(rl, vl + orbit.orbital_frame_dcm(rl, vl).T @ e, 1.0, 10, j2=True)
    _, rel_v = rd.relative_state(r1, v1, r0, v0 + orbit.orbital_frame_dcm(r0, v0).T @ e)
    assert abs(rel_v[2] - v_kep[2]) > 0.1                    # the spurious ~0.12 m/s radial velocity


def test_launch_without_j2_is_the_closed_form_circular_launcher() -> None:
    """Without J2 the launcher is the analytic circular orbit (unchanged from before J2 was consistent)."""
    cfg = PlantConfig(eject_sigma_m_s=0.0)
    plant = _free_pair(cfg)
    r0, v0 = orbit.circular_state(cfg.altitude_m, cfg.inclination_rad, 0.0, 0.0)
    A = orbit.orbital_frame_dcm(r0, v0)
    np.testing.assert_allclose(plant.r_eci_m[1], r0, atol=1e-9)
    np.testing.assert_allclose(plant.v_eci_m_s[1], v0 + A.T @ np.array([0.5, 0.0, 0.0]), atol=1e-12)
