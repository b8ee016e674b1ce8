"""One spacecraft model: what the flight nodes believe, derived from the scenario's declaration.

A scenario declares the spacecraft and its environment once, in [plant] (the truth). The
flight nodes' physical parameters (mass, inertia, drag coefficient and area, torquer limit,
magnetometer noise and calibration, duty cycle, the density the guidance assumes, the Earth
rotation angle) are derived from that same declaration here, and differ from the truth only
through the scenario's [model_error] table. [fsw] holds tunings (gains, thresholds, filter
noise) and may not set these keys: a belief that differs from the truth must be stated as a
model error, so that summary.json can say what the flight code got wrong on purpose.

What the flight code cannot know at all (the residual dipole, the centre-of-mass offset, the
magnetometer's scale and alignment errors, GNSS errors, the truth field and density models) is
listed in the same record as "not modelled on board".
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from sil.tables import checked_table

# Node config keys owned by the spacecraft model (fsw_cycle_config_set names).
MODEL_KEYS = (
    "m_max_Am2", "guid_rho_kg_m3", "guid_Ca", "guid_dS_m2", "guid_mass_kg", "guid_r_nominal_m",
    "earth_rot_angle0_rad", "inertia_x_kg_m2", "inertia_y_kg_m2", "inertia_z_kg_m2",
    "ekf_mag_sigma_T", "mag_noise_T", "ekf_ctrl_duty", "mag_bias_x_T", "mag_bias_y_T", "mag_bias_z_T",
    "igrf_epoch_day", "guid_area_end_m2", "guid_area_side_m2", "guid_area_side2_m2",
    "ekf_aero_cp_x_m", "ekf_aero_cp_y_m", "ekf_aero_cp_z_m",
)

# The flight library's field models, chosen by the node key field_model (a flight choice, set in [fsw]):
# 0 the centred inclined dipole (fsw_field.c, IGRF-14 2025 degree 1, the default), 1 IGRF-14 to
# igrf_degree (fsw_igrf.c). The IGRF table's date range: whole days since 2025-01-01, up to 2034-12-31.
ONBOARD_FIELD_MODELS = {0: "inclined_dipole", 1: "igrf"}
ONBOARD_IGRF_DAY0 = "2025-01-01T00:00:00"
ONBOARD_IGRF_DAY_MAX = 3652
ONBOARD_IGRF_DEGREE_DEFAULT = 13


def onboard_igrf_epoch_day(epoch_utc: str) -> int:
    """Whole days from the onboard table's origin to the scenario epoch (what the node's clock gives it)."""
    from sim import field as fld  # noqa: PLC0415
    return (fld.parse_epoch(epoch_utc) - fld.parse_epoch(ONBOARD_IGRF_DAY0)).days


def onboard_field_description(node_cfg: Mapping[str, float]) -> str:
    """The model field the node's EKF uses, from its config (defaults as fsw_cycle_config_default)."""
    model = int(node_cfg.get("field_model", 0))
    if model == 1:
        degree = int(node_cfg.get("igrf_degree", ONBOARD_IGRF_DEGREE_DEFAULT))
        sv = int(node_cfg.get("igrf_secular_variation", 1))
        return f"igrf degree {degree}" + ("" if sv else " (secular variation frozen)")
    return ONBOARD_FIELD_MODELS.get(model, f"field_model {model}")


def check_onboard_field(node_cfg: Mapping[str, float], epoch_utc: str, where: str) -> None:
    """ValueError naming the keys when the onboard IGRF is chosen for an epoch its table does not cover."""
    if int(node_cfg.get("field_model", 0)) != 1:
        return
    day = onboard_igrf_epoch_day(epoch_utc)
    if not 0 <= day <= ONBOARD_IGRF_DAY_MAX:
        raise ValueError(f"{where}: field_model = 1 (onboard IGRF) needs [plant] epoch_utc from 2025-01-01 to "
                         f"2034-12-31 (the flight table's range), got {epoch_utc}")

# [model_error] keys: name -> (kind, default, doc). kind "vec3" = three numbers.
MODEL_ERROR_SPECS: dict[str, tuple[str, Any, str]] = {
    "inertia_frac": ("vec3", (0.0, 0.0, 0.0),
                     "fractional error of the onboard principal moments: J_onboard = J_true (1 + frac)"),
    "mass_frac": ("float", 0.0, "fractional error of the onboard mass"),
    "drag_coeff_frac": ("float", 0.0, "fractional error of the onboard drag coefficient"),
    "density_kg_m3": ("float", None, "density the onboard guidance assumes; default [plant] density_kg_m3 "
                                     "(the declared nominal; equal to the truth only for a constant atmosphere)"),
    "mag_sigma_frac": ("float", 0.0, "fractional error of the magnetometer noise the onboard filters assume"),
    "mag_bias_T": ("vec3", (0.0, 0.0, 0.0), "magnetometer bias the onboard calibration removes (sensor axes)"),
    "com_offset_m": ("vec3", None, "centre-of-mass offset from the box centre the flight code believes (body "
                                   "axes, m: the ground measurement); default [plant] com_offset_m"),
}


class ModelErrorError(ValueError):
    """A [model_error] value is unusable; the message names the key."""


def parse_model_error(raw: Any, where: str) -> dict[str, Any]:
    """Validate a [model_error] table; returns every key with its value or default."""
    raw = checked_table(raw, where, MODEL_ERROR_SPECS, ModelErrorError)
    out: dict[str, Any] = {}
    for key, (kind, default, _doc) in MODEL_ERROR_SPECS.items():
        v = raw.get(key, default)
        w = f"{where} {key}"
        if v is None:
            out[key] = None
            continue
        if kind == "vec3":
            if not (isinstance(v, (list, tuple)) and len(v) == 3 and all(_is_num(x) for x in v)):
                raise ModelErrorError(f"{w}: expected three finite numbers, got {v!r}")
            out[key] = tuple(float(x) for x in v)
        else:
            if not _is_num(v):
                raise ModelErrorError(f"{w}: expected a finite number, got {v!r}")
            out[key] = float(v)
    for key in ("inertia_frac",):
        if any(not -0.9 < x < 10.0 for x in out[key]):
            raise ModelErrorError(f"{where} {key}: each fraction must be in (-0.9, 10), got {out[key]!r}")
    for key in ("mass_frac", "drag_coeff_frac", "mag_sigma_frac"):
        if not -0.9 < out[key] < 10.0:
            raise ModelErrorError(f"{where} {key}: must be in (-0.9, 10), got {out[key]!r}")
    if out["density_kg_m3"] is not None and not 1e-16 <= out["density_kg_m3"] <= 1e-6:
        raise ModelErrorError(f"{where} density_kg_m3: must be in [1e-16, 1e-6] kg/m^3, got {out['density_kg_m3']!r}")
    if out["com_offset_m"] is not None and any(abs(x) > 0.1 for x in out["com_offset_m"]):
        raise ModelErrorError(f"{where} com_offset_m: |each axis| <= 0.1 m, got {out['com_offset_m']!r}")
    if any(abs(x) > 1e-3 for x in out["mag_bias_T"]):
        raise ModelErrorError(f"{where} mag_bias_T: |each axis| <= 1e-3 T, got {out['mag_bias_T']!r}")
    return out


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _is_plant_config(cfg: Any) -> bool:
    from sim.plant import PlantConfig  # noqa: PLC0415
    return isinstance(cfg, PlantConfig)


def onboard_drag_model(cfg: Any) -> dict[str, float]:
    """The flight guidance's drag law is the paper's (1), f = -1/2 Ca rho V^2 (S0 + dS sin alpha).

    For the paper model its dS is the declared one; for a box it is what the box shows broadside
    face-on (roll 0) minus end-on: A_side - A_end (0.034 - 0.01 = 0.024 m^2 for 10 x 10 x 34 cm)."""
    from sim import drag  # noqa: PLC0415
    if cfg.drag_model == "facet":
        a = drag.box_face_areas(cfg.box_size_m)
        return {"S0_m2": float(a[4]), "dS_m2": float(max(a[0], a[2]) - a[4])}
    return {"S0_m2": float(cfg.area_min_m2), "dS_m2": float(cfg.area_delta_m2)}


def onboard_box_faces(cfg: Any) -> dict[str, float]:
    """The box's faces the flight guidance's box law uses (fsw_cycle.h): the end face (across the long
    axis z), the side across body y (the one the flow meets at roll 0 in the guidance's target, whose
    body x is the orbit normal) and the side across x. All 0 for the paper's drag model: the guidance
    then uses the paper's law with dS."""
    from sim import drag  # noqa: PLC0415
    if cfg.drag_model != "facet":
        return {"guid_area_end_m2": 0.0, "guid_area_side_m2": 0.0, "guid_area_side2_m2": 0.0}
    a = drag.box_face_areas(cfg.box_size_m)
    return {"guid_area_end_m2": float(a[4]), "guid_area_side_m2": float(a[2]), "guid_area_side2_m2": float(a[0])}


def believed_com_offset_m(cfg: Any, me: Mapping[str, Any]) -> tuple[float, float, float]:
    """The centre-of-mass offset the flight code believes: [model_error] com_offset_m, else the plant's."""
    com = cfg.com_offset_m if me["com_offset_m"] is None else me["com_offset_m"]
    return (float(com[0]), float(com[1]), float(com[2]))


def onboard_config(cfg: Any, model_error: Mapping[str, Any] | None = None) -> dict[str, float]:
    """Node config values of the spacecraft model (MODEL_KEYS) for a sim.plant.PlantConfig.

    Anything else (a test's stand-in plant config) gets no derived values."""
    if not _is_plant_config(cfg):
        return {}
    from sim import constants  # noqa: PLC0415
    from sim.plant import inertia_tensor  # noqa: PLC0415
    me = parse_model_error(model_error or {}, "[model_error]")
    J = np.diag(inertia_tensor(cfg)) * (1.0 + np.asarray(me["inertia_frac"]))
    rho = cfg.density_kg_m3 if me["density_kg_m3"] is None else me["density_kg_m3"]
    sigma = cfg.mag_sigma_T * (1.0 + me["mag_sigma_frac"])
    com = believed_com_offset_m(cfg, me)
    out = {
        "m_max_Am2": float(cfg.m_max_Am2),
        "guid_rho_kg_m3": float(rho),
        "guid_Ca": float(cfg.drag_coeff * (1.0 + me["drag_coeff_frac"])),
        "guid_dS_m2": onboard_drag_model(cfg)["dS_m2"],
        **onboard_box_faces(cfg),
        "guid_mass_kg": float(cfg.mass_kg * (1.0 + me["mass_frac"])),
        "guid_r_nominal_m": float(constants.R_EARTH_M + cfg.altitude_m),   # |r| until the first GNSS fix
        "earth_rot_angle0_rad": float(cfg.theta0_rad),                      # GNSS time gives GMST on board
        "inertia_x_kg_m2": float(J[0]), "inertia_y_kg_m2": float(J[1]), "inertia_z_kg_m2": float(J[2]),
        "ekf_mag_sigma_T": float(sigma), "mag_noise_T": float(sigma),
        "ekf_ctrl_duty": float(cfg.actuation_fraction),
        "mag_bias_x_T": me["mag_bias_T"][0], "mag_bias_y_T": me["mag_bias_T"][1], "mag_bias_z_T": me["mag_bias_T"][2],
        # the date the node's clock gives it (used by the onboard IGRF only; clipped into the key's range,
        # check_onboard_field refuses an IGRF node outside it)
        "igrf_epoch_day": float(min(max(onboard_igrf_epoch_day(cfg.epoch_utc), 0), ONBOARD_IGRF_DAY_MAX)),
        # the drag acts at the box centre (the paper law by definition; the facet box with one drag
        # coefficient on all faces because each face's area times its distance from the centre is the
        # same): the centre of pressure relative to the centre of mass is minus the offset the flight
        # code believes (its EKF's drag-sign test, fsw-ekf.md "Health")
        "ekf_aero_cp_x_m": 0.0 - com[0], "ekf_aero_cp_y_m": 0.0 - com[1], "ekf_aero_cp_z_m": 0.0 - com[2],
    }
    assert set(out) == set(MODEL_KEYS)
    return out


def environment_record(cfg: Any) -> dict[str, Any] | None:
    """summary.json "environment": the truth models of the run."""
    if not _is_plant_config(cfg):
        return None
    if cfg.field_model == "igrf":
        field = (f"IGRF-14 degree {cfg.igrf_degree} at {cfg.epoch_utc}"
                 + (" with secular variation" if cfg.igrf_secular_variation else " (frozen)"))
    elif cfg.field_model == "inclined_dipole":
        field = "inclined dipole (IGRF-14 2025 degree 1)"
    else:
        field = f"direct dipole (14), mu_e = {cfg.direct_dipole_mu_e_T_m3:g} T m^3"
    if cfg.atmosphere == "nrlmsis":
        indices = (f"F10.7 {cfg.msis_f107_sfu:g}, F10.7a {cfg.msis_f107a_sfu:g}, Ap {cfg.msis_ap:g}"
                   if not cfg.msis_daily else f"daily F10.7, F10.7a, Ap: {len(cfg.msis_daily)} days")
        density = (f"NRLMSIS {cfg.msis_version:g} ({indices} from {cfg.epoch_utc}), interpolated over "
                   f"{cfg.msis_update_s:g} s")
    elif cfg.atmosphere == "exponential":
        density = (f"exponential, {cfg.density_kg_m3:g} kg/m^3 at {cfg.density_ref_alt_m / 1e3:g} km, "
                   f"H = {cfg.scale_height_m / 1e3:g} km")
    else:
        density = f"constant {cfg.density_kg_m3:g} kg/m^3"
    return {
        "field": field, "density": density,
        "drag_model": ("facet box " + "x".join(f"{x * 100:g}" for x in cfg.box_size_m) + " cm"
                       if cfg.drag_model == "facet" else "paper (1), S0 + dS sin(alpha)"),
        "j2": bool(cfg.j2), "corotating": bool(cfg.corotating_atmosphere),
        "earth_rot_angle0_rad": float(cfg.theta0_rad), "epoch_utc": cfg.epoch_utc,
        "aero_torque": bool(cfg.aero_torque and cfg.drag and (cfg.drag_model == "facet"
                                                              or any(x != 0.0 for x in cfg.com_offset_m))),
        "com_offset_m": list(cfg.com_offset_m), "residual_dipole_Am2": list(cfg.residual_dipole_Am2),
    }


def model_error_record(cfg: Any, model_error: Mapping[str, Any] | None,
                       truth_density_kg_m3: tuple[float, float] | None = None,
                       node_cfg: Mapping[str, float] | None = None) -> dict[str, Any] | None:
    """summary.json "model_error": for each belief the truth and the onboard value.

    truth_density_kg_m3: (min, max) of the true density along the run, when known; node_cfg: the
    flight config of node 1 (its onboard field model), default the flight defaults."""
    if not _is_plant_config(cfg):
        return None
    from sim.plant import drag_area_extremes_m2, inertia_tensor  # noqa: PLC0415
    me = parse_model_error(model_error or {}, "[model_error]")
    ob = onboard_config(cfg, me)
    J = inertia_tensor(cfg)
    lo, hi = drag_area_extremes_m2(cfg)
    drag_onboard = onboard_drag_model(cfg)
    dens_truth: Any = cfg.density_kg_m3 if cfg.atmosphere == "constant" else cfg.atmosphere
    if truth_density_kg_m3 is not None and cfg.atmosphere != "constant":
        dens_truth = {"model": cfg.atmosphere, "min_kg_m3": truth_density_kg_m3[0],
                      "max_kg_m3": truth_density_kg_m3[1]}
    rec: dict[str, Any] = {
        "table": {k: (list(v) if isinstance(v, tuple) else v) for k, v in me.items()},
        "inertia_kg_m2": {"truth": J.tolist(), "onboard": [ob["inertia_x_kg_m2"], ob["inertia_y_kg_m2"],
                                                           ob["inertia_z_kg_m2"]]},
        "mass_kg": {"truth": cfg.mass_kg, "onboard": ob["guid_mass_kg"]},
        "drag_coeff": {"truth": cfg.drag_coeff if cfg.facet_drag_coeff is None else list(cfg.facet_drag_coeff),
                       "onboard": ob["guid_Ca"]},
        "drag_law": {"truth": cfg.drag_model, "truth_CdA_min_max_m2": [lo, hi],
                     "onboard": "paper (1)", "onboard_S0_dS_m2": [drag_onboard["S0_m2"], drag_onboard["dS_m2"]]},
        "density_kg_m3": {"truth": dens_truth, "onboard": ob["guid_rho_kg_m3"]},
        "field_model": {"truth": cfg.field_model + (f" degree {cfg.igrf_degree}" if cfg.field_model == "igrf" else ""),
                        "onboard": onboard_field_description(node_cfg or {})},
        "mag_sigma_T": {"truth": cfg.mag_sigma_T, "onboard": ob["ekf_mag_sigma_T"]},
        "mag_bias_T": {"truth_fixed": list(cfg.mag_bias_T), "truth_random_sigma": cfg.mag_bias0_sigma_T,
                       "onboard_calibration": list(me["mag_bias_T"])},
        "com_offset_m": {"truth": list(cfg.com_offset_m), "onboard": list(believed_com_offset_m(cfg, me))},
        "not_modelled_on_board": _unmodelled(cfg),
    }
    return rec


def _unmodelled(cfg: Any) -> list[str]:
    out = []
    if any(x != 0.0 for x in cfg.residual_dipole_Am2):
        out.append(f"residual dipole {list(cfg.residual_dipole_Am2)} A m^2")
    if any(x != 0.0 for x in cfg.com_offset_m):
        out.append(f"the aerodynamic torque of the centre-of-mass offset {list(cfg.com_offset_m)} m (known on "
                   "board as [model_error] com_offset_m; its size varies with the density and the attitude)")
    if any(x != 0.0 for x in cfg.mag_scale_error) or any(x != 0.0 for x in cfg.mag_misalignment_rad):
        out.append("magnetometer scale-factor / misalignment errors")
    if cfg.gnss_sigma_m > 0 or cfg.gnss_sigma_m_s > 0 or cfg.gnss_outages_s:
        out.append("GNSS errors and outages")
    if cfg.rel_sigma_m > 0 or cfg.rel_sigma_m_s > 0:
        out.append("relative-navigation errors")
    if cfg.j2:
        out.append("J2 (the guidance uses HCW)")
    if cfg.corotating_atmosphere:
        out.append("co-rotating atmosphere (the guidance assumes airflow = orbital velocity)")
    if cfg.disturbance != "none":
        out.append(f"disturbance torque '{cfg.disturbance}'")
    return out
