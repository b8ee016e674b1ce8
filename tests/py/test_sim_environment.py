"""The real environment in the plant: facet drag and torque, residual dipole, IGRF secular variation, NRLMSIS with the epoch's Earth rotation and interpolation, drag authority,
configuration errors. Each model against a closed form or an independent implementation."""
from __future__ import annotations

import dataclasses
import datetime as dt
import math

import numpy as np
import pytest

from sim import atmosphere, drag, drift, field, orbit
from sim import attitude as att
from sim import constants as c
from sim.plant import FormationPlant, PlantConfig, available_differential_accel, drag_area_extremes_m2
import reference_dynamics as rd

BOX = (0.10, 0.10, 0.34)
A_END, A_SIDE = 0.10 * 0.10, 0.10 * 0.34
RHO = 1e-11


def _q_flow_in_body(b_hat: np.ndarray) -> np.ndarray:
    """q_body_orb whose body axes see the orbital +x direction (the airflow on a circular orbit) as b_hat."""
    b = np.asarray(b_hat, float) / np.linalg.norm(b_hat)
    helper = np.array([0.0, 0.0, 1.0]) if abs(b[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    c2 = np.cross(helper, b)
    c2 /= np.linalg.norm(c2)
    c3 = np.cross(b, c2)
    A = np.column_stack([b, c2, c3])          # A_body_orb: its first column is x_orb in body axes
    return att.dcm_to_quat(A)


def _plant_with_flow(b_hats: list[np.ndarray], **kw: object) -> FormationPlant:
    """Two satellites on a circular orbit 10 m apart, at rest in their orbital frames, airflow b_hat in body."""
    base = dict(gravity_gradient=False, drag_model="facet", box_size_m=BOX, density_kg_m3=RHO,
                initial_rate_rad_s=(0.0, 0.0, 0.0))
    base.update(kw)
    plant = FormationPlant(PlantConfig(**base), np.random.default_rng(0))  # type: ignore[arg-type]
    r1, v1 = orbit.circular_state(340e3, 0.9, 0.0, 0.0)
    r2, v2 = orbit.relative_to_eci(r1, v1, np.array([-10.0, 0.0, 0.0]), np.zeros(3))
    plant.set_state(r_eci_m=np.stack([r1, r2]), v_eci_m_s=np.stack([v1, v2]),
                    q_body_orb=np.stack([_q_flow_in_body(b) for b in b_hats]), rate_body_orb_rad_s=np.zeros((2, 3)))
    return plant


def _flow(alpha: float, roll: float) -> np.ndarray:
    return np.array([math.sin(alpha) * math.cos(roll), math.sin(alpha) * math.sin(roll), math.cos(alpha)])


# ------------------------------------------------------------------ facet drag
@pytest.mark.parametrize("axis", range(6))
def test_facet_each_face_alone_closed_form(axis: int) -> None:
    """Flow along one face normal: only that plate is lit; drag area Cd_i A_i, force along -u, no torque
    about the box centre, and the torque about an offset centre of mass is -(com x F)."""
    cd = (1.8, 2.0, 2.1, 2.2, 2.3, 2.4)
    n = rd.FACE_NORMALS[axis]
    F, T, cda = rd.facet_drag(7700.0 * n, RHO, BOX, cd)
    area = drag.box_face_areas(BOX)[axis]
    assert cda == pytest.approx(cd[axis] * area, rel=1e-15)
    np.testing.assert_allclose(F, -0.5 * RHO * 7700.0 ** 2 * cd[axis] * area * n, rtol=1e-14)
    np.testing.assert_allclose(T, 0.0, atol=1e-25)        # centroid on the line of action
    com = np.array([0.003, -0.002, 0.01])
    _, Tc, _ = rd.facet_drag(7700.0 * n, RHO, BOX, cd, com)
    np.testing.assert_allclose(Tc, -np.cross(com, F), rtol=1e-12, atol=1e-22)
    # the kernel of the plant gives the same drag area for that attitude (the other satellite is a copy)
    plant = _plant_with_flow([n, n], facet_drag_coeff=cd, com_offset_m=tuple(com))
    tr = plant.truth()
    np.testing.assert_allclose(tr.drag_area_m2, cd[axis] * area, rtol=1e-9)


def test_facet_box_at_alpha_0_and_90_roll_0_and_45() -> None:
    """End-on: A_end; broadside face-on (roll 0): A_side; broadside at roll 45 deg: sqrt(2) A_side."""
    cases = {(0.0, 0.0): A_END, (90.0, 0.0): A_SIDE, (90.0, 45.0): math.sqrt(2.0) * A_SIDE}
    for (a, p), area in cases.items():
        u = _flow(math.radians(a), math.radians(p))
        _, _, cda = rd.facet_drag(7700.0 * u, RHO, BOX, 2.0)
        assert cda == pytest.approx(2.0 * area, rel=1e-12)
        assert float(rd.box_area_alpha_roll(math.radians(a), math.radians(p), BOX)) == pytest.approx(area, rel=1e-12)
    plant = _plant_with_flow([_flow(math.radians(90), 0.0), _flow(math.radians(90), math.radians(45))])
    tr = plant.truth()
    np.testing.assert_allclose(tr.drag_area_m2, [2 * A_SIDE, 2 * math.sqrt(2) * A_SIDE], rtol=1e-9)
    np.testing.assert_allclose(tr.alpha_rad, math.pi / 2, atol=1e-9)
    # what (1) hides: the area peaks below alpha = 90 deg (tan alpha* = |roll-projected side| / end)
    alpha = np.radians(np.linspace(0, 90, 9001))
    for p, expect in ((0.0, math.atan(A_SIDE / A_END)), (45.0, math.atan(math.sqrt(2) * A_SIDE / A_END))):
        peak = alpha[np.argmax(rd.box_area_alpha_roll(alpha, math.radians(p), BOX))]
        assert peak == pytest.approx(expect, abs=2e-4)
    assert math.degrees(math.atan(math.sqrt(2) * A_SIDE / A_END)) == pytest.approx(78.2, abs=0.1)


def test_facet_kernel_matches_the_plate_by_plate_reference() -> None:
    """Random attitudes, per-face coefficients and a centre-of-mass offset: the compiled model (one
    formula for the whole box) equals rd.facet_drag (a sum over the six plates) in force and torque."""
    rng = np.random.default_rng(5)
    cd = (2.0, 2.2, 1.9, 2.1, 2.4, 1.7)
    com = (0.004, -0.003, 0.012)
    for _ in range(20):
        b = rng.standard_normal((2, 3))
        plant = _plant_with_flow(list(b), facet_drag_coeff=cd, com_offset_m=com)
        tr = plant.truth()
        A_bo = att.quat_to_dcm(tr.q_body_orb)
        Aoe = orbit.orbital_frame_dcm(tr.r_eci_m, tr.v_eci_m_s)
        for i in range(2):
            v_body = A_bo[i] @ Aoe[i] @ tr.v_eci_m_s[i]
            F, T, cda = rd.facet_drag(v_body, RHO, BOX, cd, com)
            assert tr.drag_area_m2[i] == pytest.approx(cda, rel=1e-12)
            np.testing.assert_allclose(tr.aero_torque_Nm[i], T, rtol=1e-9, atol=1e-22)
            a_orb_x = (A_bo[i].T @ F)[0] / 3.0
            assert tr.drag_accel_m_s2[i] == pytest.approx(a_orb_x, rel=1e-9)


def test_facet_against_the_paper_law_where_they_coincide() -> None:
    """A 10 x 10 x 30 cm box is the paper's body (S0 = 0.01, S0 + dS = 0.03 m^2): end-on and face-on
    broadside both models give the same drag; between them the box has S0 cos a + S_side sin a
    against (1)'s S0 + dS sin a with S_side = S0 + dS: they differ by S0 (cos a + sin a - 1)."""
    box = (0.10, 0.10, 0.30)
    for alpha in (0.0, math.pi / 2, 0.6):
        u = _flow(alpha, 0.0)
        kw = dict(box_size_m=box, area_min_m2=0.01, area_delta_m2=0.02)
        fac = _plant_with_flow([u, u], **kw).truth()
        pap = _plant_with_flow([u, u], **{**kw, "drag_model": "paper"}).truth()
        expect = 0.01 * (math.cos(alpha) + math.sin(alpha) - 1.0)
        # atol: at alpha = 0 (1)'s sin(alpha) = sqrt(1 - cos^2) turns a 1e-16 rounding of cos into 1.5e-8
        np.testing.assert_allclose((fac.drag_accel_m_s2 - pap.drag_accel_m_s2) / pap.drag_accel_m_s2,
                                   expect / (0.01 + 0.02 * math.sin(alpha)), atol=1e-7)
        np.testing.assert_allclose(fac.alpha_rad, pap.alpha_rad, atol=1e-12)


def test_aerodynamic_torque_turns_the_body_as_euler_says() -> None:
    """Gravity gradient, field torque and drag on the orbit left aside, a body at rest under the facet
    torque of a 1 cm centre-of-mass offset gains omega = J^-1 tau dt in a short step."""
    u = _flow(math.radians(60), math.radians(20))
    h = 0.01
    dw = {}
    for com in ((0.0, 0.0, 0.0), (0.0, 0.0, 0.01)):
        plant = _plant_with_flow([u, u], com_offset_m=com)
        tau = plant.truth().aero_torque_Nm[0]
        w0 = plant.omega_body_rad_s[0]
        plant.step(np.zeros((2, 3)), h)
        dw[com] = plant.omega_body_rad_s[0] - w0       # includes the gyroscopic term of omega = A w_orb
    assert 1e-8 < np.linalg.norm(tau) < 1e-6                # ~2e-7 N m for 1 cm at 340 km, rho 1e-11
    J = np.diag(c.PAPER_INERTIA_KG_M2)
    np.testing.assert_allclose(dw[(0.0, 0.0, 0.01)] - dw[(0.0, 0.0, 0.0)], np.linalg.solve(J, tau) * h,
                               rtol=1e-3, atol=1e-12)        # tau_z = 0: a z offset has no moment about z


def test_paper_law_torque_only_with_a_centre_of_mass_offset() -> None:
    u = _flow(0.7, 0.0)
    assert np.all(_plant_with_flow([u, u], drag_model="paper").truth().aero_torque_Nm == 0.0)
    com = np.array([0.0, 0.0, 0.01])
    tr = _plant_with_flow([u, u], drag_model="paper", com_offset_m=tuple(com)).truth()
    q = 0.5 * RHO * tr.airspeed_m_s[0] ** 2 * 2.0 * (0.01 + 0.02 * math.sin(0.7))
    np.testing.assert_allclose(tr.aero_torque_Nm[0], q * np.cross(com, u), rtol=1e-9, atol=1e-20)


def test_box_drag_area_extremes_closed_form_and_sampled() -> None:
    cd = (2.0, 2.3, 1.9, 2.1, 2.4, 1.7)
    lo, hi = drag.box_cda_extremes(BOX, cd)
    cda = drag.box_face_cda(BOX, cd)
    assert lo == pytest.approx(cda.min())
    dirs = np.random.default_rng(3).standard_normal((20000, 3))
    sampled = [rd.facet_drag(7700.0 * d, RHO, BOX, cd)[2] for d in dirs]
    assert max(sampled) <= hi * (1 + 1e-12) and max(sampled) > 0.995 * hi
    assert min(sampled) >= lo * (1 - 1e-12)
    # the default box at Cd = 2: broadside at roll 45 deg, 0.098 m^2 (x1.64 the paper's Ca (S0 + dS))
    lo2, hi2 = drag_area_extremes_m2(PlantConfig(drag_model="facet"))
    assert (lo2, hi2) == pytest.approx((2 * A_END, 2 * math.sqrt(2 * A_SIDE ** 2 + A_END ** 2)))


def test_available_differential_acceleration() -> None:
    rho = np.array([1.0e-11, 1.2e-11])
    V = np.array([7700.0, 7701.0])
    q = 0.5 * rho * V ** 2
    paper = available_differential_accel(PlantConfig(), rho, V)
    assert paper == pytest.approx(0.5 * (q[0] + q[1]) * 2.0 * 0.02 / 3.0)
    lo, hi = drag_area_extremes_m2(PlantConfig(drag_model="facet"))
    assert available_differential_accel(PlantConfig(drag_model="facet"), rho, V) == pytest.approx(
        0.5 * (q[0] + q[1]) * (hi - lo) / 3.0)
    assert available_differential_accel(PlantConfig(drag=False), rho, V) == 0.0
    # the plant's truth at rho 1e-11: the validation page's 3.96e-6 m/s^2
    assert FormationPlant(PlantConfig(), np.random.default_rng(1)).truth().u_avail_m_s2 == pytest.approx(
        3.956e-6, rel=1e-3)


# ------------------------------------------------------------------ residual dipole
def test_residual_dipole_torque_acts_with_the_torquers_off() -> None:
    """m_res x B in the attitude dynamics, in both segments of the duty cycle (it is permanent)."""
    res = np.array([0.0, 0.0, 5e-3])
    out = []
    for frac in (1.0, 0.5):
        cfg = PlantConfig(gravity_gradient=False, drag=False, residual_dipole_Am2=tuple(res),
                          initial_rate_rad_s=(0.0, 0.0, 0.0), actuation_fraction=frac)
        plant = FormationPlant(cfg, np.random.default_rng(1))
        b = plant.truth().b_body_T[0]
        w0 = plant.omega_body_rad_s[0]
        plant.step(np.zeros((2, 3)), 0.02)
        out.append(plant.omega_body_rad_s[0] - w0)
        J = np.diag(c.PAPER_INERTIA_KG_M2)
        np.testing.assert_allclose(out[-1], np.linalg.solve(J, np.cross(res, b)) * 0.02, rtol=1e-3, atol=1e-14)
    np.testing.assert_allclose(out[0], out[1], rtol=1e-6)


# ------------------------------------------------------------------ IGRF secular variation
def test_igrf_secular_variation_matches_ppigrf_at_a_later_date() -> None:
    """Coefficients at epoch + SV t = the IGRF file at epoch + t (linear within its 5-year interval), and
    the compiled synthesis with them = ppigrf.igrf_gc at that date, at random points."""
    epoch = "2027-06-01T00:00:00"
    t = 40 * 86400.0
    later = field.parse_epoch(epoch) + dt.timedelta(seconds=t)
    c0 = field.igrf_coefficients(epoch, 13)
    sv = field.igrf_secular_variation(epoch, 13)
    c1 = field.igrf_coefficients(later, 13)
    np.testing.assert_allclose(c0.g_T + sv.g_T * t, c1.g_T, atol=1e-16)
    np.testing.assert_allclose(c0.h_T + sv.h_T * t, c1.h_T, atol=1e-16)
    assert np.max(np.abs(sv.g_T)) * 365.25 * 86400 > 5e-9          # tens of nT per year: not zero
    rng = np.random.default_rng(7)
    pts = rng.standard_normal((8, 3))
    pts *= (c.R_EARTH_M + rng.uniform(300e3, 600e3, (8, 1))) / np.linalg.norm(pts, axis=1, keepdims=True)
    adv = field.IgrfCoefficients(c0.g_T + sv.g_T * t, c0.h_T + sv.h_T * t, later)
    np.testing.assert_allclose(field.igrf_ecef(pts, adv), field.ppigrf_ecef(pts, later), atol=2e-13)


def test_plant_field_follows_the_secular_variation() -> None:
    """After 10 days the plant's IGRF is that of the later date (refreshed each minute), not the epoch's."""
    epoch = "2027-06-01T00:00:00"
    base = dict(field_model="igrf", epoch_utc=epoch, drag=False, gravity_gradient=False, max_step_s=10.0)
    runs = {}
    for sv in (True, False):
        plant = FormationPlant(PlantConfig(igrf_secular_variation=sv, **base), np.random.default_rng(1))
        plant.step(np.zeros((2, 3)), 10 * 86400.0)
        plant.step(np.zeros((2, 3)), 1.0)             # the refresh happens at the start of a step
        runs[sv] = plant
    p = runs[True]
    later = field.parse_epoch(epoch) + dt.timedelta(seconds=p.t_s - 1.0)
    coeffs = field.igrf_coefficients(later, 13)
    cfg = p.cfg
    expect = field.igrf_eci(p.r_eci_m, p.t_s, coeffs, cfg.theta0_rad)
    np.testing.assert_allclose(p.b_eci_T, expect, atol=2e-14)    # 1 s of SV: ~1e-14 T
    frozen = runs[False]
    diff = np.linalg.norm(frozen.b_eci_T - field.igrf_eci(frozen.r_eci_m, frozen.t_s,
                                                          field.igrf_coefficients(epoch, 13), cfg.theta0_rad), axis=1)
    assert np.all(diff < 1e-15)
    sv_effect = np.linalg.norm(expect - field.igrf_eci(p.r_eci_m, p.t_s, field.igrf_coefficients(epoch, 13),
                                                       cfg.theta0_rad), axis=1)
    assert np.all(sv_effect > 0.5e-9)            # 10 days of secular variation: a few nT


# ------------------------------------------------------------------ NRLMSIS
def test_nrlmsis_in_the_plant_equals_pymsis_at_the_satellite() -> None:
    import pymsis

    cfg = PlantConfig(atmosphere="nrlmsis", epoch_utc="2027-06-01T00:00:00", msis_f107_sfu=120.0,
                      msis_f107a_sfu=120.0, msis_ap=15.0)
    plant = FormationPlant(cfg, np.random.default_rng(3))
    r = plant.r_eci_m
    lat, lon, h = atmosphere.ecef_to_geodetic(field.eci_to_ecef(r, 0.0, field.gmst_rad(cfg.epoch_utc)))
    ref = pymsis.calculate(np.full(2, np.datetime64("2027-06-01T00:00:00")), np.degrees(lon), np.degrees(lat),
                           h / 1e3, f107s=[120.0] * 2, f107as=[120.0] * 2, aps=[[15.0] * 7] * 2)
    np.testing.assert_allclose(plant.truth().density_kg_m3, ref[:, pymsis.Variable.MASS_DENSITY], rtol=1e-9)
    assert cfg.theta0_rad == pytest.approx(field.gmst_rad(cfg.epoch_utc))


def test_nrlmsis_daily_history_takes_each_utc_day_its_row_and_refuses_a_day_past_it() -> None:
    """msis_daily: the epoch at 18:00, so t = 7 h is the next UTC day (row 1) and t = 31 h the day
    after (row 2, the last); the density equals pymsis with that row's indices, and differs from the
    row before (a storm day); a time past the last row is an error naming the key."""
    import pymsis

    rows = ((120.0, 130.0, 10.0), (150.0, 131.0, 80.0), (140.0, 132.0, 20.0))
    m = atmosphere.Msis("2025-06-01T18:00:00", 0.3, 100.0, 100.0, 4.0, daily=rows)
    r = np.array([[6.711e6, 0.0, 0.0], [0.0, 6.711e6, 1e5]])
    for t, row in ((3600.0, 0), (7.0 * 3600.0, 1), (31.0 * 3600.0, 2)):
        lat, lon, h = atmosphere.ecef_to_geodetic(field.eci_to_ecef(r, t, 0.3))
        date = np.datetime64("2025-06-01T18:00:00") + np.timedelta64(int(t), "s")
        f, fa, ap = rows[row]
        ref = pymsis.calculate(np.full(2, date), np.degrees(lon), np.degrees(lat), h / 1e3,
                               f107s=[f] * 2, f107as=[fa] * 2, aps=[[ap] * 7] * 2)[:, pymsis.Variable.MASS_DENSITY]
        np.testing.assert_allclose(m.density(r, t), ref, rtol=1e-9)
    assert not np.allclose(m.density(r, 7.0 * 3600.0),
                           atmosphere.Msis("2025-06-01T18:00:00", 0.3, *rows[0], daily=None).density(r, 7.0 * 3600.0),
                           rtol=1e-3, atol=0.0)
    with pytest.raises(ValueError, match="msis_daily: 3 daily rows"):
        m.density(r, 54.0 * 3600.0)
    assert atmosphere.days_spanned("2025-06-01T18:00:00", 54.0 * 3600.0) == 4
    assert atmosphere.days_spanned("2025-06-01T00:00:00", 720.0 * 3600.0) == 31
    with pytest.raises(ValueError, match=r"msis_daily\[1\]: F10.7"):
        PlantConfig(atmosphere="nrlmsis", msis_daily=((120.0, 120.0, 4.0), (20.0, 120.0, 4.0)))
    with pytest.raises(ValueError, match="msis_daily: expected rows of three"):
        PlantConfig(atmosphere="nrlmsis", msis_daily=((120.0, 120.0),))


def test_sun_direction_at_equinox_and_solstice() -> None:
    """March equinox 2027-03-20 20:25 UTC: the Sun on the vernal equinox (+x); June solstice
    2027-06-21 14:11 UTC: declination +23.44 deg."""
    s = field.sun_direction_eci("2027-03-20T20:25:00")
    assert math.degrees(math.atan2(s[1], s[0])) == pytest.approx(0.0, abs=0.02) and abs(s[2]) < 4e-4
    s = field.sun_direction_eci("2027-06-21T14:11:00")
    assert math.degrees(math.asin(s[2])) == pytest.approx(23.44, abs=0.02)


@pytest.mark.parametrize("theta0, bulge_in_afternoon", [(None, True), (0.0, False)])
def test_nrlmsis_day_night_bulge_faces_the_sun(theta0: float | None, bulge_in_afternoon: bool) -> None:
    """In the inertial frame the density maximum along an equatorial orbit must trail the Sun by
    2-4 h of local time (the thermospheric bulge). NRLMSIS places it by the date and the ECEF
    longitude, so that holds only when the Earth rotation angle at the epoch is its GMST (the
    plant's default); the old default of 0 put the bulge on the night side."""
    epoch = "2027-03-20T00:00:00"
    cfg = PlantConfig(epoch_utc=epoch, earth_rot_angle0_rad=theta0)
    m = atmosphere.Msis(epoch, cfg.theta0_rad, 120.0, 120.0, 15.0)
    w0 = float(orbit.mean_motion(c.R_EARTH_M + 340e3))
    t = np.arange(0.0, 2 * math.pi / w0, 30.0)
    r, _ = orbit.circular_state(340e3, 0.0, 0.0, w0 * t)
    rho = m.density(r, t)
    sun = field.sun_direction_eci(epoch, t)
    lst_h = (12.0 + np.degrees(np.arctan2(r[:, 1], r[:, 0]) - np.arctan2(sun[:, 1], sun[:, 0])) / 15.0) % 24.0
    assert (13.0 < lst_h[np.argmax(rho)] < 17.0) == bulge_in_afternoon
    assert rho.max() / rho.min() > 1.5


def test_nrlmsis_interpolation_error_is_small() -> None:
    """Linear interpolation between evaluations at the interval start and the predicted interval end,
    against evaluating at every sample, along one orbit (F10.7 120): measured max 0.0046 % at the
    default 10 s interval and 0.14 % at 60 s (bounds 2x); the zero-order hold it replaced had 0.74 %
    at 10 s (sim.bench.atmosphere_interp)."""
    for interval, bound in ((10.0, 1e-4), (60.0, 3e-3)):
        cfg = PlantConfig(atmosphere="nrlmsis", epoch_utc="2027-06-01T00:00:00", msis_f107_sfu=120.0,
                          msis_f107a_sfu=120.0, drag=False, gravity_gradient=False, msis_update_s=interval)
        plant = FormationPlant(cfg, np.random.default_rng(3))
        ref = atmosphere.Msis(cfg.epoch_utc, cfg.theta0_rad, 120.0, 120.0, 15.0)
        err = []
        for _ in range(5400):
            plant.step(np.zeros((2, 3)), 1.0)
            if plant.t_s % 7.0 == 0.0:
                tr = plant.truth()
                err.append(np.abs(tr.density_kg_m3 / ref.density(tr.r_eci_m, plant.t_s) - 1.0))
        assert 0.2 * bound < np.max(err) < bound     # an interpolation (not the model), and a good one
    # the predicted end of an interval is exact on a circular orbit
    w0 = float(orbit.mean_motion(c.R_EARTH_M + 340e3))
    pr = atmosphere.predict_position(*orbit.circular_state(340e3, 0.9, 0.0, 0.0), 60.0)
    np.testing.assert_allclose(pr, orbit.circular_state(340e3, 0.9, 0.0, w0 * 60.0)[0], atol=1e-6)


# ------------------------------------------------------------------ bad configuration
@pytest.mark.parametrize("kw, key", [
    (dict(box_size_m=(0.1, -0.1, 0.34)), "box_size_m"),
    (dict(box_size_m=(0.1, 0.1)), "box_size_m"),
    (dict(drag_model="cylinder"), "drag_model"),
    (dict(com_offset_m=(0.0, 0.0, 0.2)), "com_offset_m"),
    (dict(facet_drag_coeff=(2.0, 2.0, 2.0)), "facet_drag_coeff"),
    (dict(facet_drag_coeff=(2.0, 2.0, 2.0, 2.0, 2.0, -1.0)), "facet_drag_coeff"),
    (dict(residual_dipole_Am2=(0.0, 0.0, float("nan"))), "residual_dipole_Am2"),
    (dict(msis_f107_sfu=30.0), "msis_f107_sfu"),
    (dict(msis_f107a_sfu=900.0), "msis_f107a_sfu"),
    (dict(msis_version=1.0), "msis_version"),
    (dict(field_model="wmm"), "field_model"),
    (dict(atmosphere="jacchia"), "atmosphere"),
    (dict(mag_bias_T=(1.0, 0.0, 0.0)), "mag_bias_T"),
    (dict(mag_scale_error=(0.7, 0.0, 0.0)), "mag_scale_error"),
    (dict(gnss_outages_s=((1, 100.0, 50.0),)), "gnss_outages_s"),
    (dict(gnss_sigma_m=-1.0), "gnss_sigma_m"),
    (dict(drag_coeff=0.0), "drag_coeff"),
    (dict(earth_rot_angle0_rad=float("inf")), "earth_rot_angle0_rad"),
])
def test_bad_environment_values_name_the_key(kw: dict[str, object], key: str) -> None:
    with pytest.raises(ValueError, match=key):
        PlantConfig(**kw)  # type: ignore[arg-type]


# ------------------------------------------------------------------ navigation errors in the plant
def test_plant_navigation_errors_are_wired_and_absent_by_default() -> None:
    exact = FormationPlant(PlantConfig(), np.random.default_rng(2))
    s = exact.sensors()
    assert np.array_equal(s.r_eci_m, exact.r_eci_m) and np.array_equal(s.v_eci_m_s, exact.v_eci_m_s)
    assert s.gnss_valid is not None and s.gnss_valid.all() and s.rel_valid
    cfg = PlantConfig(gnss_sigma_m=5.0, gnss_sigma_m_s=0.05, rel_sigma_m=0.1, rel_sigma_m_s=1e-3,
                      gnss_outages_s=((1, 0.0, 2.0),))
    noisy = FormationPlant(cfg, np.random.default_rng(2))
    s = noisy.sensors()
    tr = noisy.truth()
    assert 0.0 < np.linalg.norm(s.r_eci_m - noisy.r_eci_m) < 100.0
    assert 0.0 < np.linalg.norm(s.rel_pos_m - tr.rel_pos_m) < 2.0
    assert list(s.gnss_valid) == [False, True] and not s.rel_valid       # sat 1 out: no relative solution
    noisy.step(np.zeros((2, 3)), 2.0)
    s = noisy.sensors()
    assert s.gnss_valid.all() and s.rel_valid
    # the launch and the attitude are those of the same seed without navigation errors
    np.testing.assert_array_equal(FormationPlant(PlantConfig(), np.random.default_rng(2)).r_eci_m,
                                  FormationPlant(cfg, np.random.default_rng(2)).r_eci_m)
