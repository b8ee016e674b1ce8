"""Integration and model accuracy figures quoted in docs/sim.md (the tests assert bounds on them).

    .venv/bin/python -m sim.bench.accuracy
"""
from __future__ import annotations

import math

import numpy as np

from sim import attitude as att
from sim import constants as c
from sim import hcw, orbit
from sim.plant import FormationPlant, PlantConfig

R0 = c.R_EARTH_M + 340e3
W0 = float(orbit.mean_motion(R0))
ZERO = np.zeros((2, 3))


def rk4_orbit_error(dt: float) -> float:
    r0, v0 = orbit.circular_state(340e3, 0.9, 0.0, 0.0)
    r, _ = orbit.propagate(r0, v0, dt, int(round(43200 / dt)))
    re, _ = orbit.circular_state(340e3, 0.9, 0.0, W0 * 43200)
    return float(np.linalg.norm(r - re))


def torque_free_drift(max_step_s: float) -> tuple[float, float]:
    cfg = PlantConfig(drag=False, gravity_gradient=False, initial_rate_rad_s=(0.02, -0.03, 0.05),
                      max_step_s=max_step_s)
    p = FormationPlant(cfg, np.random.default_rng(3))
    J = np.diag(cfg.inertia_kg_m2)

    def inv() -> tuple[np.ndarray, np.ndarray]:
        w = p.omega_body_rad_s
        A = att.quat_to_dcm(p.q_body_eci)
        return np.einsum("nji,nj->ni", A, w @ J), 0.5 * np.einsum("ni,ij,nj->n", w, J, w)

    h0, t0 = inv()
    for _ in range(int(2 * math.pi / W0)):
        p.step(ZERO, 1.0)
    h1, t1 = inv()
    return (float(np.max(np.linalg.norm(h1 - h0, axis=1) / np.linalg.norm(h0, axis=1))),
            float(np.max(np.abs(t1 - t0) / t0)))


def hcw_error(scale: float) -> tuple[float, float]:
    p = FormationPlant(PlantConfig(drag=False, gravity_gradient=False), np.random.default_rng(2))
    r1, v1 = orbit.circular_state(340e3, 0.9, 0.3, 0.2)
    p0 = np.array([-50.0, 20.0, 10.0]) * scale
    u0 = np.array([0.01, 0.005, 0.02]) * scale
    r2, v2 = orbit.relative_to_eci(r1, v1, p0, u0)
    p.set_state(r_eci_m=np.stack([r1, r2]), v_eci_m_s=np.stack([v1, v2]))
    period = 2 * math.pi / W0
    n = int(round(period))
    for _ in range(n):
        p.step(ZERO, period / n)
    hp, _ = hcw.free(p0, u0, W0, [period])
    return float(np.linalg.norm(p0)), float(np.linalg.norm(p.truth().rel_pos_m - hp[0]))


def libration_error() -> float:
    q_t = att.target_quaternion(math.pi / 2)
    p = FormationPlant(PlantConfig(drag=False), np.random.default_rng(5))
    r, v = orbit.circular_state(340e3, math.radians(51.6), 0.0, np.array([0.0, 0.1]))
    q = att.quat_mul(att.quat_from_axis_angle(np.array([1.0, 0, 0]), math.radians(1.0)), q_t)
    p.set_state(r_eci_m=r, v_eci_m_s=v, q_body_orb=np.tile(q, (2, 1)), rate_body_orb_rad_s=np.zeros((2, 3)))
    J = PlantConfig().inertia_kg_m2
    w_pitch = W0 * math.sqrt(3 * (J[1] - J[2]) / J[0])
    n = int(3.2 * 2 * math.pi / w_pitch)
    pitch = np.empty(n)
    for i in range(n):
        a = att.quat_to_dcm(p.truth().q_body_orb[0])
        pitch[i] = math.atan2(a[1, 2], a[2, 2])
        p.step(ZERO, 1.0)
    s = np.sign(pitch)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    cross = idx + pitch[idx] / (pitch[idx] - pitch[idx + 1])
    return (2 * math.pi / (2 * np.mean(np.diff(cross)))) / w_pitch - 1


def main() -> None:
    for dt in (1.0, 2.0):
        print(f"two-body RK4, {dt:g} s steps, 12 h: position error {rk4_orbit_error(dt):.2e} m")
    for h in (1.0, 0.5):
        dh, dt = torque_free_drift(h)
        print(f"torque-free, |omega| 0.062 rad/s, one orbit, {h:g} s steps: dH/H {dh:.2e}, dT/T {dt:.2e}")
    for scale in (1.0, 10.0):
        sep, err = hcw_error(scale)
        print(f"nonlinear vs HCW after one orbit, {sep:6.1f} m separation: position error {err:.3e} m")
    print(f"GG pitch libration frequency, relative error {libration_error():.2e}")


if __name__ == "__main__":
    main()
