"""One spacecraft model: the flight nodes' parameters come from [plant] and differ only by [model_error];
the real-environment scenario loads and records what ran."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sil import results as R
from sil import scenario as S
from sil import spacecraft as SC
from sim.plant import PlantConfig

ROOT = Path(__file__).resolve().parents[2]


def test_onboard_values_are_the_truth_without_model_error() -> None:
    cfg = PlantConfig(mass_kg=3.5, inertia_kg_m2=(0.02, 0.021, 0.007), drag_coeff=2.2, m_max_Am2=0.2,
                      mag_sigma_T=250e-9, actuation_fraction=0.8, density_kg_m3=2e-11, altitude_m=400e3,
                      earth_rot_angle0_rad=0.7)
    ob = SC.onboard_config(cfg)
    assert set(ob) == set(SC.MODEL_KEYS)
    assert (ob["guid_mass_kg"], ob["guid_Ca"], ob["m_max_Am2"], ob["guid_rho_kg_m3"]) == (3.5, 2.2, 0.2, 2e-11)
    assert (ob["inertia_x_kg_m2"], ob["inertia_y_kg_m2"], ob["inertia_z_kg_m2"]) == (0.02, 0.021, 0.007)
    assert ob["ekf_mag_sigma_T"] == ob["mag_noise_T"] == 250e-9 and ob["ekf_ctrl_duty"] == 0.8
    assert ob["earth_rot_angle0_rad"] == 0.7 and ob["guid_dS_m2"] == cfg.area_delta_m2
    assert ob["guid_r_nominal_m"] == pytest.approx(6378137.0 + 400e3)
    assert (ob["mag_bias_x_T"], ob["mag_bias_y_T"], ob["mag_bias_z_T"]) == (0.0, 0.0, 0.0)
    # the Earth rotation angle defaults to the epoch's GMST, on board as in the plant
    cfg2 = PlantConfig(epoch_utc="2027-06-01T00:00:00")
    assert SC.onboard_config(cfg2)["earth_rot_angle0_rad"] == pytest.approx(cfg2.theta0_rad)
    # a box: the guidance's dS is its face-on broadside minus end-on area
    assert SC.onboard_config(PlantConfig(drag_model="facet"))["guid_dS_m2"] == pytest.approx(0.034 - 0.01)
    # the centre of pressure (the box centre) relative to the centre of mass: none without an offset
    assert (ob["ekf_aero_cp_x_m"], ob["ekf_aero_cp_y_m"], ob["ekf_aero_cp_z_m"]) == (0.0, 0.0, 0.0)
    ob3 = SC.onboard_config(PlantConfig(drag_model="facet", com_offset_m=(0.002, 0.0, 0.01)))
    assert (ob3["ekf_aero_cp_x_m"], ob3["ekf_aero_cp_y_m"], ob3["ekf_aero_cp_z_m"]) == (-0.002, 0.0, -0.01)


def test_model_error_changes_only_what_it_names() -> None:
    cfg = PlantConfig(atmosphere="nrlmsis")
    me = SC.parse_model_error({"inertia_frac": [0.1, -0.1, 0.0], "density_kg_m3": 3e-12, "mass_frac": 0.05,
                               "drag_coeff_frac": -0.1, "mag_sigma_frac": 1.0, "mag_bias_T": [1e-6, 0, -2e-6],
                               "com_offset_m": [0.0, 0.0, 0.008]},
                              "[model_error]")
    base, ob = SC.onboard_config(cfg), SC.onboard_config(cfg, me)
    assert ob["inertia_x_kg_m2"] == pytest.approx(1.1 * base["inertia_x_kg_m2"])
    assert ob["inertia_y_kg_m2"] == pytest.approx(0.9 * base["inertia_y_kg_m2"])
    assert ob["inertia_z_kg_m2"] == base["inertia_z_kg_m2"]
    assert ob["guid_rho_kg_m3"] == 3e-12 and base["guid_rho_kg_m3"] == cfg.density_kg_m3
    assert ob["guid_mass_kg"] == pytest.approx(3.15) and ob["guid_Ca"] == pytest.approx(1.8)
    assert ob["ekf_mag_sigma_T"] == pytest.approx(600e-9)
    assert (ob["mag_bias_x_T"], ob["mag_bias_z_T"]) == (1e-6, -2e-6)
    assert ob["ekf_aero_cp_z_m"] == -0.008
    changed = {k for k in SC.MODEL_KEYS if ob[k] != base[k]}
    assert changed == {"inertia_x_kg_m2", "inertia_y_kg_m2", "guid_rho_kg_m3", "guid_mass_kg", "guid_Ca",
                       "ekf_mag_sigma_T", "mag_noise_T", "mag_bias_x_T", "mag_bias_z_T", "ekf_aero_cp_z_m"}
    rec = SC.model_error_record(cfg, me, (4e-12, 9e-12))
    assert rec["density_kg_m3"] == {"truth": {"model": "nrlmsis", "min_kg_m3": 4e-12, "max_kg_m3": 9e-12},
                                    "onboard": 3e-12}
    assert rec["field_model"] == {"truth": "inclined_dipole", "onboard": "inclined_dipole"}
    assert rec["com_offset_m"] == {"truth": [0.0, 0.0, 0.0], "onboard": [0.0, 0.0, 0.008]}


@pytest.mark.parametrize("raw, needle", [
    ({"inertia_frac": [0.1, 0.1]}, "inertia_frac"),
    ({"inertia_frac": [0.1, 0.1, -0.95]}, "inertia_frac"),
    ({"density_kg_m3": -1.0}, "density_kg_m3"),
    ({"density_kg_m3": "low"}, "density_kg_m3"),
    ({"mass_frac": float("nan")}, "mass_frac"),
    ({"mag_bias_T": [1.0, 0.0, 0.0]}, "mag_bias_T"),
    ({"com_offset_m": [0.0, 0.0, 0.5]}, "com_offset_m"),
    ({"com_offset_m": [0.0, float("inf"), 0.0]}, "com_offset_m"),
    ({"inertia_error": 0.1}, "unknown key"),
])
def test_bad_model_error_names_the_key(raw: dict[str, object], needle: str) -> None:
    with pytest.raises(SC.ModelErrorError, match=needle):
        SC.parse_model_error(raw, "[model_error]")


def test_fsw_may_not_set_a_spacecraft_model_value(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text('[run]\nname = "t"\nseed = 1\nduration_h = 0.1\ncontrol_period_s = 1.0\n'
                 'attitude_source = "truth"\n[fsw]\nguid_rho_kg_m3 = 2e-11\n')
    with pytest.raises(S.ScenarioError, match=r"\[fsw\] guid_rho_kg_m3: a spacecraft-model value.*\[model_error\]"):
        S.load(p)
    p.write_text('[run]\nname = "t"\nseed = 1\nduration_h = 0.1\ncontrol_period_s = 1.0\n'
                 'attitude_source = "truth"\n[model_error]\ndensity_kg_m3 = 2e-11\n')
    scn = S.load(p)
    assert scn.model_error["density_kg_m3"] == 2e-11
    scn = S.load(p, sets=["model_error.mass_frac=0.1"])
    assert scn.model_error["mass_frac"] == 0.1
    with pytest.raises(S.ScenarioError, match=r"\[model_error\] mass_frac"):
        S.load(p, sets=["model_error.mass_frac=20.0"])


def test_real_scenario_declares_the_real_environment() -> None:
    scn = S.load(ROOT / "sil/scenarios/real.toml")
    cfg = PlantConfig.from_dict(scn.plant_dict())
    assert (cfg.drag_model, cfg.field_model, cfg.atmosphere, cfg.j2, cfg.corotating_atmosphere) == (
        "facet", "igrf", "nrlmsis", True, True)
    assert cfg.igrf_degree == 13 and cfg.epoch_utc.startswith("2027-06-01")
    assert (cfg.msis_f107_sfu, cfg.msis_ap) == (120.0, 15.0)
    assert cfg.residual_dipole_Am2 == (0.0, 0.0, 5e-3) and cfg.com_offset_m == (0.0, 0.0, 0.01)
    assert cfg.mag_bias_T == (1e-6, 1e-6, 1e-6) and scn.duration_s == 24 * 3600.0
    env = SC.environment_record(cfg)
    assert env is not None and env["aero_torque"] and "IGRF-14 degree 13" in env["field"]
    assert "NRLMSIS" in env["density"] and env["drag_model"].startswith("facet")
    nodes = scn.node_configs(SC.onboard_config(cfg, scn.model_error))
    assert all(n["field_model"] == 1.0 and n["igrf_epoch_day"] == 881.0 for n in nodes)   # 2027-06-01
    rec = SC.model_error_record(cfg, scn.model_error, None, nodes[0])
    assert rec is not None and rec["field_model"] == {"truth": "igrf degree 13", "onboard": "igrf degree 13"}
    assert any("residual dipole" in x for x in rec["not_modelled_on_board"])
    # the centre of mass is believed 1 mm off laterally and 2 mm short of the truth's 1 cm
    assert rec["com_offset_m"] == {"truth": [0.0, 0.0, 0.01], "onboard": [0.001, -0.001, 0.008]}
    assert (nodes[0]["ekf_aero_cp_x_m"], nodes[0]["ekf_aero_cp_z_m"]) == (-0.001, -0.008)


def test_onboard_field_model_is_a_flight_choice_dated_by_the_epoch(tmp_path) -> None:
    """The node's IGRF date comes from the scenario epoch (the spacecraft model, not [fsw]); the model
    itself is [fsw] field_model; an epoch outside the flight table is refused by name."""
    assert SC.onboard_igrf_epoch_day("2025-01-01T00:00:00") == 0
    assert SC.onboard_igrf_epoch_day("2025-01-01T23:59:59") == 0             # whole days, as the node's clock
    assert SC.onboard_igrf_epoch_day("2026-01-01T00:00:00") == 365
    assert SC.onboard_config(PlantConfig(epoch_utc="2034-12-31T00:00:00"))["igrf_epoch_day"] == 3651.0
    assert SC.onboard_config(PlantConfig(epoch_utc="2020-03-01T00:00:00"))["igrf_epoch_day"] == 0.0   # clipped...
    with pytest.raises(ValueError, match=r"field_model = 1 .*epoch_utc.*2020-03-01"):
        SC.check_onboard_field({"field_model": 1.0}, "2020-03-01T00:00:00", "x.toml: [fsw]")   # ...and refused
    SC.check_onboard_field({"field_model": 0.0}, "2020-03-01T00:00:00", "x.toml: [fsw]")       # the dipole: any date
    assert SC.onboard_field_description({}) == "inclined_dipole"
    assert SC.onboard_field_description({"field_model": 1.0, "igrf_degree": 8.0}) == "igrf degree 8"
    p = tmp_path / "s.toml"
    p.write_text('[run]\nname = "t"\nseed = 1\nduration_h = 0.1\ncontrol_period_s = 1.0\n'
                 'attitude_source = "truth"\n[fsw]\nigrf_epoch_day = 3\n')
    with pytest.raises(S.ScenarioError, match=r"\[fsw\] igrf_epoch_day: a spacecraft-model value"):
        S.load(p)


def test_bound_time_closed_form() -> None:
    """Constant authority u: the bound is (|C1_0| - tol) w / u."""
    t = np.arange(0.0, 20000.0, 10.0)
    u = np.full(t.size, 4e-6)
    w = 1.147e-3
    b = R.bound_time(t, u, 22.7, 1.0, w)
    assert b == pytest.approx(21.7 * w / 4e-6, rel=1e-9)
    assert R.bound_time(t, u, -0.5, 1.0, w) == 0.0
    assert R.bound_time(t[:10], u[:10], 22.7, 1.0, w) is None          # the run is too short
    # authority that doubles halfway: the integral, not the start value, decides
    # (a step midway between two samples, where the trapezoid rule is exact)
    u2 = np.where(t < 3005.0, 2e-6, 4e-6)
    gain = 2e-6 * 3005.0 / w
    assert R.bound_time(t, u2, 22.7, 1.0, w) == pytest.approx(3005.0 + (21.7 - gain) * w / 4e-6, rel=1e-9)


def test_drift_metrics_use_the_true_drift() -> None:
    """converged_h on C1_true (mean-element drift), the linear C1 kept beside it; the final drift is
    measured over the last 3 orbits of the curvilinear along-track position."""
    orbit_s = 5480.0
    t = np.arange(0.0, 10 * orbit_s, 10.0)
    c1_true = np.where(t < 3 * orbit_s, 10.0, 0.2)
    drift_rate = -6 * math.pi * 0.2 / orbit_s                 # m/s of the final C1
    ts = {"t_s": t, "C1_m": np.where(t < 5 * orbit_s, 10.0, 0.1), "C1_true_m": c1_true,
          "drift_m_orbit": -6 * math.pi * c1_true, "x_curv_m": 100.0 + drift_rate * t + 30 * np.sin(2 * math.pi * t / orbit_s),
          "u_avail_m_s2": np.full(t.size, 4e-6), "rho1_kg_m3": np.full(t.size, 1e-11),
          "rho2_kg_m3": np.full(t.size, 1e-11)}
    out = R.drift_metrics(ts, orbit_s, 1.0)
    assert out["converged_h"] == pytest.approx(3 * orbit_s / 3600.0)
    assert out["drift"]["final_m_per_orbit"] == pytest.approx(-6 * math.pi * 0.2, rel=1e-9)
    assert out["drift"]["initial_m_per_orbit"] == pytest.approx(-60 * math.pi)
    assert out["bound_h"] == pytest.approx(9.0 * (2 * math.pi / orbit_s) / 4e-6 / 3600.0, rel=1e-6)
    assert R.drift_metrics({"t_s": t, "C1_m": ts["C1_m"]}, orbit_s, 1.0) == {}


@pytest.mark.parametrize("item, needle", [
    ("plant.box_size_m=[0.1, 0.1, -0.34]", r"\[plant\] box_size_m"),
    ('plant.drag_model="sphere"', r"\[plant\] drag_model: expected one of paper, facet"),
    ('plant.field_model="wmm"', r"\[plant\] field_model"),
    ('plant.atmosphere="jb2008"', r"\[plant\] atmosphere"),
    ("plant.msis_f107_sfu=20.0", r"\[plant\] msis_f107_sfu: must be >= 60"),
    ("plant.msis_f107a_sfu=500.0", r"\[plant\] msis_f107a_sfu: must be <= 400"),
    ("plant.com_offset_m=[0.0, 0.0, 0.5]", r"\[plant\] com_offset_m"),
    ("plant.gnss_outages_s=[[3, 0.0, 10.0]]", r"\[plant\] gnss_outages_s"),
    ('plant.epoch_utc="2040-01-01T00:00:00"', r"\[plant\] epoch_utc"),
])
def test_real_scenario_bad_values_name_the_key(item: str, needle: str) -> None:
    with pytest.raises(S.ScenarioError, match=needle):
        S.load(ROOT / "sil/scenarios/real.toml", sets=[item])
