"""Attitude conventions, kinematics and dynamics of sim/ against closed forms and fsw_math.c."""
from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sim import _kernels as k
from sim import attitude as att
from sim import orbit
from sim.plant import FormationPlant, PlantConfig
import reference_dynamics as rd

ROOT = Path(__file__).resolve().parents[2]


def _rand_q(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_dcm_formula_and_shuster_product() -> None:
    rng = np.random.default_rng(0)
    p, q = _rand_q(rng, 50), _rand_q(rng, 50)
    for qi in q:
        v, w = qi[:3], qi[3]
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        a = (w * w - v @ v) * np.eye(3) + 2 * np.outer(v, v) - 2 * w * vx
        np.testing.assert_allclose(att.quat_to_dcm(qi), a, atol=1e-15)
        np.testing.assert_allclose(np.array(k.quat_dcm(*qi)).reshape(3, 3), a, atol=1e-15)
    np.testing.assert_allclose(att.quat_to_dcm(att.quat_mul(p, q)), att.quat_to_dcm(p) @ att.quat_to_dcm(q),
                               atol=1e-14)
    # A maps reference coordinates into body: a body turned +90 deg about z sees the reference x axis at -y.
    qz = att.quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), math.pi / 2)
    np.testing.assert_allclose(att.quat_to_dcm(qz) @ [1.0, 0, 0], [0, -1.0, 0], atol=1e-15)
    # round trip, w >= 0, kernel and numpy agree
    back = att.dcm_to_quat(att.quat_to_dcm(q))
    np.testing.assert_allclose(back, att.quat_normalize(q), atol=1e-14)
    assert np.all(back[:, 3] >= 0)
    for qi in q:
        np.testing.assert_allclose(k.dcm_quat(*att.quat_to_dcm(qi).ravel()), att.quat_normalize(qi), atol=1e-14)


def test_kinematics_give_adot_equal_minus_omega_cross_a() -> None:
    rng = np.random.default_rng(1)
    for q, w in zip(_rand_q(rng, 20), rng.standard_normal((20, 3))):
        qd = rd.quat_derivative(q, w)
        h = 1e-6
        adot = (att.quat_to_dcm(q + h * qd) - att.quat_to_dcm(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(adot, -att.skew(w) @ att.quat_to_dcm(q), atol=1e-8)


class _Quat(ctypes.Structure):
    _fields_ = [("x", ctypes.c_double), ("y", ctypes.c_double), ("z", ctypes.c_double), ("w", ctypes.c_double)]


class _Vec(ctypes.Structure):
    _fields_ = [("v", ctypes.c_double * 3)]


class _Mat(ctypes.Structure):
    _fields_ = [("m", (ctypes.c_double * 3) * 3)]


@pytest.fixture(scope="module")
def fsw_math(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is part of the project's toolchain (scripts/setup.sh)"
    so = tmp_path_factory.mktemp("fsw") / "libfswmath.so"
    subprocess.run([cc, "-std=c99", "-O1", "-DFSW_REAL_DOUBLE", "-shared", "-fPIC", f"-I{ROOT}/fsw/include",
                    str(ROOT / "fsw/src/fsw_math.c"), "-o", str(so), "-lm"], check=True)
    lib = ctypes.CDLL(str(so))
    lib.fsw_quat_to_dcm.restype = _Mat
    lib.fsw_quat_to_dcm.argtypes = [ctypes.POINTER(_Quat)]
    lib.fsw_quat_mul.restype = _Quat
    lib.fsw_quat_mul.argtypes = [ctypes.POINTER(_Quat), ctypes.POINTER(_Quat)]
    lib.fsw_quat_derivative.restype = _Quat
    lib.fsw_quat_derivative.argtypes = [ctypes.POINTER(_Quat), ctypes.POINTER(_Vec)]
    lib.fsw_dcm_to_quat.restype = _Quat
    lib.fsw_dcm_to_quat.argtypes = [ctypes.POINTER(_Mat)]
    return lib


def test_numpy_conventions_match_fsw_math_c(fsw_math: ctypes.CDLL) -> None:
    rng = np.random.default_rng(2)
    for p, q, w in zip(_rand_q(rng, 30), _rand_q(rng, 30), rng.standard_normal((30, 3))):
        cq, cp = _Quat(*q), _Quat(*p)
        m = fsw_math.fsw_quat_to_dcm(ctypes.byref(cq))
        np.testing.assert_allclose(np.array([list(r) for r in m.m]), att.quat_to_dcm(q), atol=1e-15)
        r = fsw_math.fsw_quat_mul(ctypes.byref(cp), ctypes.byref(cq))
        np.testing.assert_allclose([r.x, r.y, r.z, r.w], att.quat_mul(p, q), atol=1e-15)
        d = fsw_math.fsw_quat_derivative(ctypes.byref(cq), ctypes.byref(_Vec((ctypes.c_double * 3)(*w))))
        np.testing.assert_allclose([d.x, d.y, d.z, d.w], rd.quat_derivative(q, w), atol=1e-15)
        a = att.quat_to_dcm(q)
        cm = _Mat(((ctypes.c_double * 3) * 3)(*[(ctypes.c_double * 3)(*row) for row in a]))
        e = fsw_math.fsw_dcm_to_quat(ctypes.byref(cm))
        np.testing.assert_allclose([e.x, e.y, e.z, e.w], att.dcm_to_quat(a), atol=1e-14)


def test_target_quaternion_is_the_interface_frame() -> None:
    for alpha in (0.0, 0.3, math.pi / 2):
        a = att.quat_to_dcm(att.target_quaternion(alpha))
        np.testing.assert_allclose(a[2], [math.cos(alpha), 0, math.sin(alpha)], atol=1e-15)   # z_t in orb
        np.testing.assert_allclose(a[0], [0, 1, 0], atol=1e-15)                               # x_t = y_orb
        assert rd.alpha_from_quat(att.target_quaternion(alpha)) == pytest.approx(alpha, abs=1e-7)


def _quiet_cfg(**kw: object) -> PlantConfig:
    base = dict(drag=False, disturbance="none", mag_bias0_sigma_T=0.0, mag_bias_rw_T_rt_s=0.0)
    base.update(kw)
    return PlantConfig(**base)  # type: ignore[arg-type]


def _torque_free_drift(max_step_s: float) -> tuple[float, float]:
    plant = FormationPlant(_quiet_cfg(gravity_gradient=False, initial_rate_rad_s=(0.02, -0.03, 0.05),
                                      max_step_s=max_step_s), np.random.default_rng(3))
    J = np.diag([1.2e-2, 1.1e-2, 0.5e-2])

    def invariants() -> tuple[np.ndarray, np.ndarray]:
        w = plant.omega_body_rad_s
        A = att.quat_to_dcm(plant.q_body_eci)
        h_in = np.einsum("nji,nj->ni", A, w @ J)       # A^T J w
        return h_in, 0.5 * np.einsum("ni,ij,nj->n", w, J, w)

    h0, t0 = invariants()
    zero = np.zeros((2, 3))
    for _ in range(int(2 * math.pi / plant.omega0_rad_s)):
        plant.step(zero, 1.0)
    h1, t1 = invariants()
    return (float(np.max(np.linalg.norm(h1 - h0, axis=1) / np.linalg.norm(h0, axis=1))),
            float(np.max(np.abs(t1 - t0) / t0)))


def test_torque_free_body_conserves_momentum_and_energy_over_an_orbit() -> None:
    """No torque, |omega| = 0.062 rad/s, one orbit: inertial H and T drift < 1e-7 (relative) at 1 s RK4
    steps (measured 4.5e-8 and 2.2e-8), and the drift is RK4 truncation: halving the step cuts it > 10x."""
    dh1, dt1 = _torque_free_drift(1.0)
    dh2, dt2 = _torque_free_drift(0.5)
    assert dh1 < 1e-7 and dt1 < 1e-7
    assert dh2 < dh1 / 10 and dt2 < dt1 / 10


def test_axisymmetric_torque_free_matches_closed_form() -> None:
    """J = diag(a, a, c): w3 constant, (w1, w2) turns at lambda = (c - a)/a w3 (checks the Euler sign)."""
    a, c3 = 1.1e-2, 0.5e-2
    cfg = _quiet_cfg(gravity_gradient=False, inertia_kg_m2=(a, a, c3), initial_rate_rad_s=(0.01, 0.0, 0.05))
    plant = FormationPlant(cfg, np.random.default_rng(4))
    zero = np.zeros((2, 3))
    T = 600.0
    for _ in range(600):
        plant.step(zero, 1.0)
    lam = (c3 - a) / a * 0.05
    w = plant.omega_body_rad_s[0]
    # w1 + i w2 = w_perp exp(i lam t) with this sign of lam
    np.testing.assert_allclose(w, [0.01 * math.cos(lam * T), 0.01 * math.sin(lam * T), 0.05], atol=1e-11)


def test_a_fast_tumble_is_integrated_with_shorter_steps() -> None:
    """A free body spun up to 3 rad/s (a steady torque does that in hours) stepped at 1 s: the plant
    shortens its RK4 steps to |omega| h <= 0.2 rad (h = 1/15 s) and still matches the torque-free closed
    form. Its phase error is RK4's truncation, N (lam h)^5 / 120 = 1.2e-3 rad after the 9,000 steps (lam h =
    0.109): bound 3e-3 rad. At one 1 s step (|omega| h = 3) RK4 is at its stability limit: the state was lost."""
    a, c3, w3, wp = 1.1e-2, 0.5e-2, 3.0, 0.3
    cfg = _quiet_cfg(gravity_gradient=False, inertia_kg_m2=(a, a, c3), initial_rate_rad_s=(wp, 0.0, w3))
    plant = FormationPlant(cfg, np.random.default_rng(4))
    zero = np.zeros((2, 3))
    T = 600.0
    for _ in range(600):
        plant.step(zero, 1.0)
    lam = (c3 - a) / a * w3
    w = plant.omega_body_rad_s[0]
    assert np.all(np.isfinite(w))
    # RK4's amplitude error: N (lam h)^6 / 144 = 1.1e-4 relative, 3.3e-5 rad/s (without the shorter
    # steps the transverse rate decayed to 1e-26 rad/s)
    assert abs(w[2] - w3) < 1e-9 and abs(math.hypot(w[0], w[1]) - wp) < 1e-4
    phase_err = math.remainder(math.atan2(w[1], w[0]) - lam * T, 2 * math.pi)
    assert abs(phase_err) < 3e-3, phase_err


def test_gravity_gradient_pitch_libration_frequency() -> None:
    """Small pitch (about the orbit normal = body x) libration at w0 sqrt(3 (J_along - J_radial)/J_normal)."""
    cfg = _quiet_cfg(initial_q_body_orb=tuple(att.target_quaternion(math.pi / 2)))
    plant = FormationPlant(cfg, np.random.default_rng(5))
    r, v = orbit.circular_state(340e3, math.radians(51.6), 0.0, np.array([0.0, 0.1]))
    theta0 = math.radians(1.0)
    q_pitch = att.quat_mul(att.quat_from_axis_angle(np.array([1.0, 0, 0]), theta0), att.target_quaternion(math.pi / 2))
    plant.set_state(r_eci_m=r, v_eci_m_s=v, q_body_orb=np.tile(q_pitch, (2, 1)), rate_body_orb_rad_s=np.zeros((2, 3)))
    w0 = plant.omega0_rad_s
    J = np.array([1.2e-2, 1.1e-2, 0.5e-2])      # body x = orbit normal, y = along-track, z = radial
    w_pitch = w0 * math.sqrt(3 * (J[1] - J[2]) / J[0])
    n_steps = int(3.2 * 2 * math.pi / w_pitch)
    pitch = np.empty(n_steps)
    zero = np.zeros((2, 3))
    for i in range(n_steps):
        a = att.quat_to_dcm(plant.truth().q_body_orb[0])
        pitch[i] = math.atan2(a[1, 2], a[2, 2])     # rotation of the body about its x axis w.r.t. target
        plant.step(zero, 1.0)
    assert abs(pitch[0] - theta0) < 1e-9
    s = np.sign(pitch)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    crossings = idx + pitch[idx] / (pitch[idx] - pitch[idx + 1])     # linear interpolation, in steps of 1 s
    period = 2.0 * np.mean(np.diff(crossings))
    assert len(crossings) >= 5
    assert 2 * math.pi / period == pytest.approx(w_pitch, rel=5e-4)     # measured 7.6e-5
    assert np.max(np.abs(pitch)) < 1.05 * theta0     # stable: bounded libration


def test_gravity_gradient_torque_formula_13() -> None:
    """Kernel torque (3 mu/r^3 u x J u) equals (13) 3 w0^2 (A e3) x J (A e3) on a circular orbit."""
    rng = np.random.default_rng(6)
    J = np.array([1.2e-2, 1.1e-2, 0.5e-2])
    cfg = _quiet_cfg()
    plant = FormationPlant(cfg, rng)
    r, v = orbit.circular_state(340e3, 0.9, 0.2, np.array([0.3, 0.3]))
    q = _rand_q(rng, 2)
    plant.set_state(r_eci_m=r, v_eci_m_s=v, q_body_orb=q, omega_body_rad_s=np.zeros((2, 3)))
    X = np.concatenate([plant.r_eci_m, plant.v_eci_m_s, plant.q_body_eci, plant.omega_body_rad_s], axis=1)
    d = np.empty(13)
    k.deriv(*k.earth_angle(0.0, plant._P), X[0], np.zeros(3), np.zeros(3), 0.0, plant._P, plant._G, plant._H, d)
    w0 = orbit.mean_motion(np.linalg.norm(r[0]))
    expected = rd.gravity_gradient_torque(q[0], J, w0) / J
    np.testing.assert_allclose(d[10:13], expected, rtol=1e-9, atol=1e-20)


def test_control_torque_is_m_cross_b() -> None:
    """With GG off and zero rate, omega_dot = J^-1 (m x B_body)."""
    plant = FormationPlant(_quiet_cfg(gravity_gradient=False, initial_rate_rad_s=(0.0, 0.0, 0.0)),
                           np.random.default_rng(7))
    X = np.concatenate([plant.r_eci_m, plant.v_eci_m_s, plant.q_body_eci, plant.omega_body_rad_s], axis=1)
    m = np.array([0.1, -0.2, 0.3])
    d = np.empty(13)
    k.deriv(*k.earth_angle(0.0, plant._P), X[0], m, np.zeros(3), 0.0, plant._P, plant._G, plant._H, d)
    b = plant.truth().b_body_T[0]
    np.testing.assert_allclose(d[10:13], np.cross(m, b) / np.array([1.2e-2, 1.1e-2, 0.5e-2]), rtol=1e-12)


@pytest.mark.parametrize("case,sigma,const", [("gaussian", 5e-7, 0.0), ("const_gaussian", 5e-7, 1e-7),
                                              ("const", 0.0, 5e-7), ("none", 0.0, 0.0)])
def test_disturbance_cases(case: str, sigma: float, const: float) -> None:
    s, cst = att.disturbance_preset(case)
    assert (s, cst) == (sigma, const)
    d = att.DisturbanceTorque(20000, s, cst, np.random.default_rng(8))
    x = d.sample()
    np.testing.assert_allclose(x.mean(axis=0), const, atol=6 * sigma / math.sqrt(20000) + 1e-20)
    np.testing.assert_allclose(x.std(axis=0), sigma, rtol=0.03, atol=1e-12 * (const + sigma) + 1e-30)
    with pytest.raises(ValueError, match="disturbance"):
        att.disturbance_preset("solar")


def test_disturbance_hold_shorter_than_step_keeps_the_impulse_variance() -> None:
    """A 0.1 s redraw represented at a 1 s step: the angular impulse per step must have the
    variance of ten independent 0.1 s draws, sigma^2 h dt (checked against those draws)."""
    sigma, h, dt, n = 5e-7, 0.1, 1.0, 200000
    coarse = att.DisturbanceTorque(n, sigma, 0.0, np.random.default_rng(3), hold_s=h).sample(dt) * dt
    fine = (sigma * np.random.default_rng(4).standard_normal((round(dt / h), n, 3)) * h).sum(axis=0)
    expected = sigma**2 * h * dt
    # 600,000 samples: the variance estimate has a relative standard error of sqrt(2/6e5) = 0.18 %.
    assert np.var(coarse) == pytest.approx(expected, rel=0.01)
    assert np.var(fine) == pytest.approx(expected, rel=0.01)


def test_disturbance_hold_longer_than_step_is_held_then_redrawn() -> None:
    d = att.DisturbanceTorque(2, 5e-7, 1e-7, np.random.default_rng(5), hold_s=3.0)
    s = [d.sample(1.0) for _ in range(7)]
    assert np.array_equal(s[0], s[1]) and np.array_equal(s[1], s[2])
    assert not np.array_equal(s[2], s[3])
    assert np.array_equal(s[3], s[5]) and not np.array_equal(s[5], s[6])


def test_disturbance_hold_must_be_positive() -> None:
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="dist_hold_s"):
            PlantConfig(dist_hold_s=bad)
