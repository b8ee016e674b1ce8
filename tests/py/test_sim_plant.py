"""FormationPlant: API contract, determinism, configuration errors, kernel vs numpy models."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim import _kernels as k
from sim import field
from sim import attitude as att
from sim import constants as c
from sim.plant import FormationPlant, PlantConfig, SensorSample, TruthSample, free_relative_motion
import reference_dynamics as rd


def _run(seed: int, steps: int = 120, **kw: object) -> list[np.ndarray]:
    plant = FormationPlant(PlantConfig(disturbance="const_gaussian", **kw), np.random.default_rng(seed))  # type: ignore[arg-type]
    cmd_rng = np.random.default_rng(1234)
    out: list[np.ndarray] = []
    for _ in range(steps):
        s = plant.sensors()
        out += [s.mag_body_T, s.mag_valid.astype(float), s.rel_pos_m, s.q_body_orb]
        plant.step(cmd_rng.uniform(-0.5, 0.5, (2, 3)), 1.0)
    tr = plant.truth()
    out += [tr.q_body_orb, tr.rate_body_orb_rad_s, tr.rel_vel_m_s, tr.dipole_applied_Am2, tr.drag_accel_m_s2]
    return out


def test_same_seed_gives_identical_arrays_and_other_seeds_differ() -> None:
    a, b, other = _run(42), _run(42), _run(43)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert any(not np.array_equal(x, y) for x, y in zip(a, other))


def test_sample_types_shapes_and_copies() -> None:
    plant = FormationPlant(PlantConfig(), np.random.default_rng(0))
    assert plant.n_sats == 2 and plant.t_s == 0.0
    s = plant.sensors()
    assert isinstance(s, SensorSample)
    assert s.mag_body_T.shape == (2, 3) and s.mag_valid.shape == (2,) and s.mag_valid.dtype == bool
    assert s.r_eci_m.shape == (2, 3) and s.v_eci_m_s.shape == (2, 3)
    assert s.rel_pos_m.shape == (3,) and s.rel_vel_m_s.shape == (3,)
    assert s.q_body_orb.shape == (2, 4) and s.rate_body_orb_rad_s.shape == (2, 3)
    t = plant.truth()
    assert isinstance(t, TruthSample) and isinstance(t.c1_m, float)
    assert t.alpha_rad.shape == (2,) and t.drag_accel_m_s2.shape == (2,) and t.b_body_T.shape == (2, 3)
    assert np.all((t.alpha_rad >= 0) & (t.alpha_rad <= math.pi / 2))
    s.r_eci_m[:] = 0.0
    s.q_body_orb[:] = 0.0
    t.rel_pos_m[:] = 0.0
    np.testing.assert_array_equal(plant.sensors().r_eci_m, plant.r_eci_m)
    assert np.all(np.abs(np.linalg.norm(plant.truth().q_body_orb, axis=1) - 1) < 1e-12)
    plant.step(np.zeros((2, 3)), 0.5)
    plant.step(np.zeros((2, 3)), 2.5)
    assert plant.t_s == 3.0
    w0 = plant.omega0_rad_s
    assert plant.truth().c1_m == pytest.approx(plant.truth().rel_vel_m_s[0] / w0 + 2 * plant.truth().rel_pos_m[2],
                                               rel=1e-3)


def test_step_rejects_bad_commands_without_touching_the_state() -> None:
    plant = FormationPlant(PlantConfig(), np.random.default_rng(0))
    r = plant.r_eci_m
    with pytest.raises(ValueError, match="dipole_Am2"):
        plant.step(np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="dipole_Am2"):
        plant.step(np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]]), 1.0)
    with pytest.raises(ValueError, match="dipole_Am2"):
        plant.step(np.array([[0.0, np.inf, 0.0], [0.0, 0.0, 0.0]]), 1.0)
    for dt in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="dt_s"):
            plant.step(np.zeros((2, 3)), dt)
    np.testing.assert_array_equal(plant.r_eci_m, r)
    assert plant.t_s == 0.0


@pytest.mark.parametrize("key,value", [
    ("mass_kg", 0.0), ("mass_kg", float("nan")), ("mass_kg", "3"), ("altitude_m", 50e3),
    ("inertia_kg_m2", (1.0, 2.0)), ("inertia_kg_m2", (1.0, 1.0, 5.0)), ("inertia_kg_m2", (1.0, -1.0, 1.0)),
    ("atmosphere", "jacchia"), ("field_model", "wmm"), ("disturbance", "wind"), ("j2", 1),
    ("igrf_degree", 14), ("epoch_utc", "yesterday"), ("actuation_fraction", 0.0), ("actuation_fraction", 1.5),
    ("max_step_s", 0.0), ("mag_sigma_T", -1e-9), ("mag_dropout_prob", 2.0), ("n_sats", 1), ("n_sats", 65),
    ("initial_q_body_orb", (1.0, 1.0, 0.0, 0.0)), ("initial_rate_rad_s", (0.0, 0.0)), ("dist_sigma_Nm", -1.0),
    ("eject_sigma_m_s", -0.1), ("msis_ap", 1000.0), ("scale_height_m", 0.0),
])
def test_bad_config_values_raise_value_error_naming_the_field(key: str, value: object) -> None:
    with pytest.raises(ValueError, match=key):
        PlantConfig(**{key: value})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=key):
        PlantConfig.from_dict({key: value})


def test_from_dict_round_trip_and_unknown_keys() -> None:
    cfg = PlantConfig.from_dict({"inertia_kg_m2": [0.012, 0.011, 0.005], "j2": True, "altitude_m": 350000,
                                 "initial_q_body_orb": [[0, 0, 0, 1], [0, 0, 0, 1]]})
    assert cfg.inertia_kg_m2 == (0.012, 0.011, 0.005) and cfg.j2 and cfg.altitude_m == 350000
    assert PlantConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="densty_kg_m3"):
        PlantConfig.from_dict({"densty_kg_m3": 1e-11})
    with pytest.raises(ValueError, match="table"):
        PlantConfig.from_dict([("a", 1)])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="rng"):
        FormationPlant(PlantConfig(), 42)  # type: ignore[arg-type]


def test_full_inertia_tensor_is_accepted() -> None:
    J = np.array([[1.2e-2, 1e-4, 0.0], [1e-4, 1.1e-2, 0.0], [0.0, 0.0, 0.5e-2]])
    plant = FormationPlant(PlantConfig(inertia_kg_m2=tuple(J.ravel()), gravity_gradient=False),
                           np.random.default_rng(0))
    w = plant.omega_body_rad_s
    t0 = 0.5 * np.einsum("ni,ij,nj->n", w, J, w)
    for _ in range(100):
        plant.step(np.zeros((2, 3)), 1.0)
    w = plant.omega_body_rad_s
    np.testing.assert_allclose(0.5 * np.einsum("ni,ij,nj->n", w, J, w), t0, rtol=1e-10)
    nested = PlantConfig.from_dict({"inertia_kg_m2": J.tolist()})      # TOML array of arrays
    from sim.plant import kernel_params
    np.testing.assert_array_equal(kernel_params(nested)[0][k.P_J:k.P_J + 9], J.ravel())
    np.testing.assert_array_equal(kernel_params(PlantConfig())[0][k.P_J:k.P_J + 9],
                                  np.diag([1.2e-2, 1.1e-2, 0.5e-2]).ravel())


def test_kernel_parameter_layout_is_contiguous_and_filled_by_name() -> None:
    offsets = [k.PARAM_OFFSETS[name] for name, _, _ in k.PARAM_LAYOUT]
    sizes = [size for _, size, _ in k.PARAM_LAYOUT]
    assert offsets == list(np.cumsum([0] + sizes[:-1])) and k.P_SIZE == sum(sizes)
    for name, off in k.PARAM_OFFSETS.items():
        assert getattr(k, f"P_{name}") == off
    from sim.plant import kernel_params
    P = kernel_params(PlantConfig(mass_kg=7.5, residual_dipole_Am2=(0.1, -0.2, 0.3)))[0]
    assert P[k.P_MASS] == 7.5 and P.shape == (k.P_SIZE,)
    np.testing.assert_array_equal(P[k.P_RES_DIP:k.P_RES_DIP + 3], [0.1, -0.2, 0.3])
    full = {name: np.zeros(size) for name, size, _ in k.PARAM_LAYOUT}
    del full["MASS"]
    with pytest.raises(ValueError, match="missing \\['MASS'\\]"):
        k.pack_params(full)
    with pytest.raises(ValueError, match="unknown \\['MAS'\\]"):
        k.pack_params({"MAS": 1.0}, partial=True)
    with pytest.raises(ValueError, match="COM: expected 3"):
        k.pack_params({"COM": (0.0, 0.0)}, partial=True)


def test_free_relative_motion_is_the_same_launch_without_differential_drag() -> None:
    cfg = PlantConfig()
    t, pos, vel = free_relative_motion(cfg, 7, np.arange(0.0, 5500.0, 100.0))
    plant = FormationPlant(cfg, np.random.default_rng(7))
    tr = plant.truth()
    np.testing.assert_array_equal(pos[0], tr.rel_pos_m)
    np.testing.assert_array_equal(vel[0], tr.rel_vel_m_s)
    # no differential drag: after one orbit x has drifted by -3 C1 w0 T (HCW), within 1 %
    T = t[-1]
    w0 = plant.omega0_rad_s
    periodic_x = 2 * (vel[0][2] / w0) * (math.cos(w0 * T) - 1) + 2 * (3 * pos[0][2] + 2 * vel[0][0] / w0) * math.sin(w0 * T)
    assert pos[-1, 0] - pos[0, 0] == pytest.approx(-3 * tr.c1_m * w0 * T + periodic_x, rel=0.01)
    with pytest.raises(ValueError, match="t_grid"):
        free_relative_motion(cfg, 7, [10.0, 5.0])
    with pytest.raises(TypeError, match="PlantConfig"):
        free_relative_motion(cfg.to_dict(), 7, [0.0])  # type: ignore[arg-type]


def test_kernel_derivative_matches_the_numpy_models() -> None:
    """Every model switched on: J2, drag with co-rotating exponential atmosphere, IGRF, GG, m x B, disturbance."""
    cfg = PlantConfig(j2=True, atmosphere="exponential", corotating_atmosphere=True, field_model="igrf",
                      earth_rot_angle0_rad=0.3, altitude_m=300e3)
    plant = FormationPlant(cfg, np.random.default_rng(3))
    rng = np.random.default_rng(4)
    plant.set_state(q_body_orb=att.random_quaternion(rng, 2), omega_body_rad_s=rng.normal(0, 0.02, (2, 3)))
    t = 1234.5
    X = np.concatenate([plant.r_eci_m, plant.v_eci_m_s, plant.q_body_eci, plant.omega_body_rad_s], axis=1)
    m = np.array([0.2, -0.1, 0.3])
    tau = np.array([1e-7, -2e-7, 3e-7])
    d = np.empty(13)
    k.deriv(*k.earth_angle(t, plant._P), X[0], m, tau, 0.0, plant._P, plant._G, plant._H, d)

    r, v, q, w = X[0, 0:3], X[0, 3:6], X[0, 6:10], X[0, 10:13]
    J = np.diag(cfg.inertia_kg_m2)
    A = att.quat_to_dcm(q)
    v_rel = v - np.cross([0, 0, c.OMEGA_EARTH_RAD_S], r)
    rho = rd.exponential_density(np.linalg.norm(r) - c.R_EARTH_M)
    a = rd.gravity_accel(r, j2=True) + rd.drag_accel_eci(v_rel, A[2], np.array(rho))
    b_b = A @ field.igrf_eci(r, t, field.igrf_coefficients(cfg.epoch_utc), 0.3)
    u = A @ r / np.linalg.norm(r)
    torque = 3 * c.MU_EARTH_M3_S2 / np.linalg.norm(r) ** 3 * np.cross(u, J @ u) + np.cross(m, b_b) + tau
    np.testing.assert_allclose(d[0:3], v, rtol=1e-15)
    np.testing.assert_allclose(d[3:6], a, rtol=1e-12)
    np.testing.assert_allclose(d[6:10], rd.quat_derivative(q, w), atol=1e-17)
    np.testing.assert_allclose(d[10:13], rd.euler_rhs(w, J, torque), rtol=1e-9)


def test_parallel_batch_kernel_is_bit_identical_to_serial() -> None:
    from sim.bench.attitude_bench import initial_states
    from sim.plant import kernel_params

    P, G, H = kernel_params(PlantConfig(j2=True))
    X1 = initial_states(5, np.random.default_rng(0))
    X2 = X1.copy()
    m = np.random.default_rng(1).uniform(-0.3, 0.3, (5, 3))
    z = np.zeros((5, 3))
    rho = np.full(5, 1e-11)
    k.propagate(X1, 10.0, 0.5, 40, m, z, rho, P, G, H)
    k.propagate_batch(X2, 10.0, 0.5, 40, m, z, rho, P, G, H)
    np.testing.assert_array_equal(X1, X2)
