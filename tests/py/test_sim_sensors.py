"""Magnetometer (15), magnetorquer saturation and the launch model (16)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim import attitude as att
from sim import launch, orbit
from sim.plant import FormationPlant, PlantConfig
from sim.sensors import Magnetometer, saturate_per_axis
import reference_dynamics as rd


def _mag(n: int, seed: int, **kw: float) -> Magnetometer:
    p = dict(sigma_T=300e-9, lsb_T=14.6e-9, full_scale_T=400e-6, bias0_sigma_T=0.0, bias_rw_T_rt_s=0.0,
             dropout_prob=0.0)
    p.update(kw)
    g = np.random.default_rng(seed).spawn(2)
    return Magnetometer(n, rng_noise=g[0], rng_bias=g[1], **p)  # type: ignore[arg-type]


def test_magnetometer_white_noise_statistics_and_quantisation() -> None:
    n = 40000
    m = _mag(n, 0)
    b = np.tile([21e-6, -3e-6, 35e-6], (n, 1))
    meas, valid = m.measure(b)
    assert valid.all()
    steps = meas / 14.6e-9
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)        # integer LSB counts
    err = meas - b
    sigma_eff = math.sqrt(300e-9 ** 2 + 14.6e-9 ** 2 / 12)                # + quantisation noise
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=5 * sigma_eff / math.sqrt(n) + 14.6e-9 / 2)
    np.testing.assert_allclose(err.std(axis=0), sigma_eff, rtol=0.02)   # 5 sigma of the estimator is 1.8 %
    cov = np.cov(err.T)
    assert np.max(np.abs(cov - np.diag(np.diag(cov)))) < 0.03 * sigma_eff ** 2   # independent axes


def test_magnetometer_bias_random_walk_grows_as_sqrt_t() -> None:
    n = 20000
    m = _mag(n, 1, bias0_sigma_T=200e-9, bias_rw_T_rt_s=2e-9)
    np.testing.assert_allclose(m.bias_T.std(axis=0), 200e-9, rtol=0.03)
    b0 = m.bias_T.copy()
    for _ in range(100):
        m.advance(1.0)
    m.advance(300.0)                       # one long step: same law
    walk = m.bias_T - b0
    np.testing.assert_allclose(walk.std(axis=0), 2e-9 * math.sqrt(400.0), rtol=0.03)
    np.testing.assert_allclose(walk.mean(axis=0), 0.0, atol=5 * 40e-9 / math.sqrt(n))
    # the bias appears in the reading
    meas, _ = m.measure(np.zeros((n, 3)))
    np.testing.assert_allclose((meas - m.bias_T).std(axis=0), 300e-9, rtol=0.03)


def test_magnetometer_full_scale_and_dropout_flag_invalid() -> None:
    m = _mag(4, 2, sigma_T=0.0)
    meas, valid = m.measure(np.array([[500e-6, 0, 0], [0, -450e-6, 0], [10e-6, 0, 0], [0, 0, 399e-6]]))
    assert valid.tolist() == [False, False, True, True]
    assert meas[0, 0] == pytest.approx(400e-6, abs=14.6e-9) and meas[1, 1] == pytest.approx(-400e-6, abs=14.6e-9)
    m = _mag(20000, 3, dropout_prob=0.1)
    _, valid = m.measure(np.zeros((20000, 3)))
    assert (~valid).mean() == pytest.approx(0.1, abs=5 * math.sqrt(0.09 / 20000))


def test_plant_magnetometer_is_rotated_field_plus_bias_plus_noise() -> None:
    cfg = PlantConfig(mag_bias0_sigma_T=1e-6, mag_bias_rw_T_rt_s=0.0)
    plant = FormationPlant(cfg, np.random.default_rng(4))
    b = plant.truth().b_body_T
    samples = np.array([plant.sensors().mag_body_T for _ in range(4000)])
    err = samples - b - plant.mag_bias_T
    assert np.abs(err.mean(axis=0)).max() < 5 * 300e-9 / math.sqrt(4000) + 7.3e-9
    np.testing.assert_allclose(err.std(axis=0), 300e-9, rtol=0.06)


def test_magnetorquers_saturate_per_axis() -> None:
    np.testing.assert_allclose(saturate_per_axis([[1.0, -1.0, 0.1]], 0.3), [[0.3, -0.3, 0.1]])
    plant = FormationPlant(PlantConfig(), np.random.default_rng(5))
    plant.step(np.array([[1.0, -1.0, 0.1], [0.0, 0.29, -0.31]]), 1.0)
    np.testing.assert_allclose(plant.truth().dipole_applied_Am2, [[0.3, -0.3, 0.1], [0.0, 0.29, -0.3]])


def test_actuation_fraction_scales_the_control_impulse() -> None:
    """Torquers on for half the period -> half the m x B angular impulse (GG off, B ~ constant over 1 s)."""
    m = np.array([[0.3, -0.2, 0.1], [0.0, 0.3, 0.3]])
    dw = []
    for frac in (1.0, 0.5):
        cfg = PlantConfig(gravity_gradient=False, initial_rate_rad_s=(0.0, 0.0, 0.0), actuation_fraction=frac)
        plant = FormationPlant(cfg, np.random.default_rng(6))
        w0 = plant.omega_body_rad_s
        plant.step(m, 1.0)
        dw.append(plant.omega_body_rad_s - w0)
    err = np.linalg.norm(dw[1] - 0.5 * dw[0], axis=1) / np.linalg.norm(0.5 * dw[0], axis=1)
    assert np.all(err < 5e-3)


def test_launch_model_mean_and_covariance_match_16() -> None:
    n = 40000
    dv = launch.sample_ejection(np.random.default_rng(7), 2, 0.5, 0.015, size=n).reshape(n, 6)
    np.testing.assert_allclose(dv.mean(axis=0), [0.5, 0, 0, 0.5, 0, 0], atol=5 * 0.015 / math.sqrt(n))
    cov = np.cov(dv.T)
    # 5 sigma of a variance estimate is 5 sqrt(2/n) = 3.5 %; of a covariance 5 sigma^2/sqrt(n)
    np.testing.assert_allclose(np.diag(cov), 0.015 ** 2, rtol=0.035)
    off = cov - np.diag(np.diag(cov))
    assert np.abs(off).max() < 5 * 0.015 ** 2 / math.sqrt(n)


def test_plant_initial_orbits_follow_the_launch_sequence() -> None:
    """Satellite 2 leaves the launcher at t = 0 with A^T dV2; satellite 1 left 10 s earlier."""
    cfg = PlantConfig(arg_lat0_rad=0.5, raan_rad=0.2)
    plant = FormationPlant(cfg, np.random.default_rng(8))
    dv = plant.launch_dv_m_s
    rl, vl = orbit.circular_state(340e3, cfg.inclination_rad, 0.2, 0.5)
    A = orbit.orbital_frame_dcm(rl, vl)
    np.testing.assert_allclose(plant.r_eci_m[1], rl, atol=1e-9)
    np.testing.assert_allclose(plant.v_eci_m_s[1], vl + A.T @ dv[1], atol=1e-12)
    # satellite 1 relative to the launcher: ~10 s of free flight from zero offset with dV1
    p, v = rd.relative_state(rl, vl, plant.r_eci_m[0], plant.v_eci_m_s[0])
    w0 = plant.omega0_rad_s
    from sim import hcw
    hp, hv = hcw.free(np.zeros(3), dv[0], w0, [10.0])
    np.testing.assert_allclose(p, hp[0], atol=1e-4)
    np.testing.assert_allclose(v, hv[0], atol=1e-6)
    # and the relative state the plant reports is consistent with both
    tr = plant.truth()
    np.testing.assert_allclose(tr.rel_pos_m, -hp[0], atol=2e-4)
    np.testing.assert_allclose(tr.rel_vel_m_s, dv[1] - hv[0], atol=2e-6)


def test_changing_one_random_purpose_leaves_the_others() -> None:
    """Enabling a disturbance or fixing the initial attitude does not change the launch or the sensor bias."""
    a = FormationPlant(PlantConfig(), np.random.default_rng(9))
    b = FormationPlant(PlantConfig(disturbance="gaussian", initial_q_body_orb=tuple(att.target_quaternion(1.0))),
                       np.random.default_rng(9))
    np.testing.assert_array_equal(a.launch_dv_m_s, b.launch_dv_m_s)
    np.testing.assert_array_equal(a.r_eci_m, b.r_eci_m)
    np.testing.assert_array_equal(a.v_eci_m_s, b.v_eci_m_s)
    np.testing.assert_array_equal(a.mag_bias_T, b.mag_bias_T)


# ---- calibration errors: M = (I + diag(scale_error)) R(misalignment), fixed bias ----------------------------------

def _mag_cal(n: int, seed: int, **kw: object) -> Magnetometer:
    """_mag with array-valued keywords (the calibration errors) allowed."""
    p: dict[str, object] = dict(sigma_T=300e-9, lsb_T=14.6e-9, full_scale_T=400e-6, bias0_sigma_T=0.0,
                                bias_rw_T_rt_s=0.0, dropout_prob=0.0)
    p.update(kw)
    g = np.random.default_rng(seed).spawn(2)
    return Magnetometer(n, rng_noise=g[0], rng_bias=g[1], **p)  # type: ignore[arg-type]


def _rodrigues_passive(phi: np.ndarray) -> np.ndarray:
    """Hand-built A_sensor_body: cos t I + (1 - cos t) e e^T - sin t [e x] (frame turned by phi)."""
    t = float(np.linalg.norm(phi))
    e = phi / t
    ex = np.array([[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]])
    return math.cos(t) * np.eye(3) + (1.0 - math.cos(t)) * np.outer(e, e) - math.sin(t) * ex


def _field(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-50e-6, 50e-6, (n, 3))


def test_magnetometer_reading_is_calibration_matrix_times_field_plus_bias() -> None:
    """Noise off (sigma 0, lsb 0): reading = M A B + (random initial bias + fixed bias), per satellite."""
    scale = np.array([[0.01, -0.02, 0.005], [-0.003, 0.0, 0.04]])
    phi = np.array([[0.01, -0.02, 0.03], [0.0, 0.05, 0.0]])
    fixed = np.array([1e-6, -1e-6, 0.5e-6])
    kw = dict(sigma_T=0.0, lsb_T=0.0, bias0_sigma_T=300e-9)
    plain = _mag_cal(2, 30, **kw)
    m = _mag_cal(2, 30, **kw, bias_fixed_T=fixed, scale_error=scale, misalignment_rad=phi)
    np.testing.assert_array_equal(m.bias_T, plain.bias_T + fixed)          # same random draw + fixed
    b = _field(2, 31)
    meas, valid = m.measure(b)
    assert valid.all()
    for i in range(2):
        M = np.diag(1.0 + scale[i]) @ _rodrigues_passive(phi[i])
        np.testing.assert_allclose(meas[i], M @ b[i] + plain.bias_T[i] + fixed, rtol=0, atol=1e-18)
        # small angles: R ~ I - [phi x] to O(phi^2) = 2.5e-3 rad^2 -> <= 2.5e-3 * 87 uT
        ex = np.array([[0, -phi[i, 2], phi[i, 1]], [phi[i, 2], 0, -phi[i, 0]], [-phi[i, 1], phi[i, 0], 0]])
        approx = np.diag(1.0 + scale[i]) @ (np.eye(3) - ex) @ b[i] + m.bias_T[i]
        assert np.abs(meas[i] - approx).max() < np.sum(phi[i] ** 2) * np.linalg.norm(b[i])
    # a (3,) value applies to every satellite
    m3 = _mag_cal(2, 30, **kw, scale_error=scale[0], misalignment_rad=phi[0])
    M0 = np.diag(1.0 + scale[0]) @ _rodrigues_passive(phi[0])
    np.testing.assert_allclose(m3.measure(b)[0], b @ M0.T + plain.bias_T, rtol=0, atol=1e-18)


def test_magnetometer_misalignment_90_deg_permutes_axes() -> None:
    """Sensor frame turned +90 deg about body z reads (B_y, -B_x, B_z); about x: (B_x, B_z, -B_y)."""
    b = np.array([[10e-6, 20e-6, 30e-6]])
    for phi, expect in (([0, 0, math.pi / 2], [20e-6, -10e-6, 30e-6]),
                        ([math.pi / 2, 0, 0], [10e-6, 30e-6, -20e-6]),
                        ([0, math.pi / 2, 0], [-30e-6, 20e-6, 10e-6])):
        m = _mag_cal(1, 32, sigma_T=0.0, lsb_T=0.0, misalignment_rad=phi)
        np.testing.assert_allclose(m.measure(b)[0][0], expect, rtol=0, atol=1e-20)
    # with a scale error the permuted component picks up the sensor axis' factor
    m = _mag_cal(1, 32, sigma_T=0.0, lsb_T=0.0, misalignment_rad=[0, 0, math.pi / 2],
             scale_error=[0.1, 0, 0])
    np.testing.assert_allclose(m.measure(b)[0][0], [22e-6, -10e-6, 30e-6], rtol=0, atol=1e-20)


def test_magnetometer_without_calibration_errors_is_bit_identical_to_the_old_path() -> None:
    """Zero errors: same bytes as the pre-calibration code path (same draws, kernel on the raw field)."""
    from sim import _kernels as kern
    n, steps = 3, 50
    kw = dict(sigma_T=300e-9, lsb_T=14.6e-9, full_scale_T=40e-6, bias0_sigma_T=500e-9, bias_rw_T_rt_s=1e-9,
              dropout_prob=0.2)
    b = _field(n, 33)
    b[0, 1] = -0.0
    # the old path, written out: bias0 N(n, 3) from rng_bias; noise N(n, 3) then dropout U(n) from rng_noise
    g_noise, g_bias = np.random.default_rng(34).spawn(2)
    bias = 500e-9 * g_bias.standard_normal((n, 3))
    ref = []
    for _ in range(steps):
        noise = g_noise.standard_normal((n, 3))
        drop = g_noise.random(n) < 0.2
        meas, valid = np.empty((n, 3)), np.empty(n, dtype=np.bool_)
        kern.mag_measure(b, bias, noise, 300e-9, 14.6e-9, 40e-6, drop, meas, valid)
        ref.append(meas.tobytes() + valid.tobytes())
        bias += (1e-9 * math.sqrt(1.0)) * g_bias.standard_normal((n, 3))
    for extra in ({}, dict(bias_fixed_T=[0.0, -0.0, 0.0], scale_error=np.zeros((n, 3)), misalignment_rad=[0, 0, 0])):
        m = _mag_cal(n, 34, **kw, **extra)
        assert m.cal_matrix is None
        got = []
        for _ in range(steps):
            meas, valid = m.measure(b)
            got.append(meas.tobytes() + valid.tobytes())
            m.advance(1.0)
        assert got == ref
        assert not all(v.endswith(b"\x01" * n) for v in ref)   # the case covers invalid samples too


def test_magnetometer_calibration_errors_do_not_change_the_random_draws() -> None:
    g_plain = np.random.default_rng(35).spawn(2)
    g_cal = np.random.default_rng(35).spawn(2)
    kw = dict(sigma_T=300e-9, lsb_T=14.6e-9, full_scale_T=400e-6, bias0_sigma_T=500e-9, bias_rw_T_rt_s=1e-9,
              dropout_prob=0.1)
    a = Magnetometer(2, rng_noise=g_plain[0], rng_bias=g_plain[1], **kw)  # type: ignore[arg-type]
    c = Magnetometer(2, rng_noise=g_cal[0], rng_bias=g_cal[1], **kw,  # type: ignore[arg-type]
                     bias_fixed_T=[1e-6, 1e-6, 1e-6], scale_error=[0.01, 0.02, -0.01],
                     misalignment_rad=[0.01, 0.0, -0.02])
    b = _field(2, 36)
    for _ in range(20):
        _, va = a.measure(b)
        _, vc = c.measure(b)
        np.testing.assert_array_equal(va, vc)              # same dropouts
        a.advance(1.0)
        c.advance(1.0)
    for ga, gc in zip(g_plain, g_cal):
        assert ga.bit_generator.state == gc.bit_generator.state
    np.testing.assert_allclose(c.bias_T - a.bias_T, 1e-6, rtol=1e-9)   # the walk started from bias0 + fixed


def test_magnetometer_rejects_bad_calibration_arguments() -> None:
    with pytest.raises(ValueError, match="scale_error"):
        _mag_cal(2, 37, scale_error=[-1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="misalignment_rad"):
        _mag_cal(2, 37, misalignment_rad=[0.0, 0.0])
    with pytest.raises(ValueError, match="bias_fixed_T"):
        _mag_cal(2, 37, bias_fixed_T=[float("nan"), 0.0, 0.0])
