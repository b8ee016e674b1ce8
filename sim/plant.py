"""The truth plant of the formation: two satellites' orbits, attitudes, field,
drag, sensors and actuators, stepped by the SIL harness (interfaces.md).

Duty cycle of one control period dt_s: sensors() samples the magnetometer NOW
with the torquers off; step(dipole, dt_s) keeps the torquers off for
(1 - actuation_fraction) dt_s, then holds the saturated dipole for the rest.
Deterministic for a seed: the Generator passed in is split with spawn() into
child streams, one per purpose (launch, initial attitude, magnetometer noise,
magnetometer bias, disturbance torque), so e.g. enabling a disturbance does not
change the launch.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import _kernels as k
from sim import attitude as att
from sim import constants as c
from sim import drag
from sim import field as fld
from sim import launch, orbit
from sim.atmosphere import Msis, MsisTrack
from sim.gnss import GnssReceiver, RelativeNav, validate_outages
from sim.sensors import Magnetometer

Array = NDArray[np.float64]

FIELD_MODELS = ("inclined_dipole", "direct_dipole", "igrf")
ATMOSPHERES = ("constant", "exponential", "nrlmsis")
DRAG_MODELS = ("paper", "facet")
MSIS_VERSIONS = (2.0, 2.1)
# F10.7 (daily and 81-day mean) accepted for NRLMSIS: the model is fitted to data of solar cycles whose
# F10.7 spans ~65 (deep minimum) to ~300 sfu, with rare daily peaks near 400; beyond that it extrapolates.
MSIS_F107_RANGE_SFU = (60.0, 400.0)
FACE_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")
MAX_SATS = 64          # satellites of one plant: the harness's limit (sil.swarm.MAX_SATS, its in-library bus)


@dataclass(frozen=True)
class PlantConfig:
    """Every model parameter of the plant, SI units (angles in rad). Defaults: the paper's Table 1."""
    n_sats: int = 2
    # orbit of the launcher (circular) and the orbit model
    altitude_m: float = c.PAPER_ALTITUDE_M
    inclination_rad: float = math.radians(51.6)
    raan_rad: float = 0.0
    arg_lat0_rad: float = 0.0
    j2: bool = False
    # launch (16)
    launch_interval_s: float = c.PAPER_LAUNCH_INTERVAL_S
    eject_speed_m_s: float = c.PAPER_EJECT_SPEED_M_S
    eject_sigma_m_s: float = c.PAPER_EJECT_SIGMA_M_S
    # spacecraft
    mass_kg: float = c.PAPER_MASS_KG
    inertia_kg_m2: tuple[float, ...] = c.PAPER_INERTIA_KG_M2   # 3 principal moments or 9 (row-major tensor)
    area_min_m2: float = c.PAPER_AREA_MIN_M2
    area_delta_m2: float = c.PAPER_AREA_DELTA_M2
    drag_coeff: float = c.PAPER_DRAG_COEFF
    m_max_Am2: float = c.PAPER_M_MAX_AM2
    # the body as a box (facet drag model, aerodynamic torque, drag authority)
    box_size_m: tuple[float, float, float] = c.CUBESAT_3U_BOX_M     # edge lengths along body x, y, z
    com_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)       # centre of mass - box centre, body axes
    facet_drag_coeff: tuple[float, ...] | None = None   # Cd of faces +x, -x, +y, -y, +z, -z; None: drag_coeff
    residual_dipole_Am2: tuple[float, float, float] = (0.0, 0.0, 0.0)   # permanent body dipole (electronics)
    # drag and atmosphere
    drag: bool = True
    drag_model: str = "paper"              # paper: (1), area S0 + dS sin(alpha); facet: box of six plates
    aero_torque: bool = True               # torque of the drag about the centre of mass (zero if it is the centre)
    differential_drag: bool = True         # False: every satellite has area S0 whatever its attitude (paper model)
    corotating_atmosphere: bool = False    # True: airflow = v - omega_E x r (paper: False)
    atmosphere: str = "constant"
    density_kg_m3: float = c.PAPER_DENSITY_KG_M3       # constant value; exponential reference density
    density_ref_alt_m: float = c.PAPER_ALTITUDE_M
    scale_height_m: float = 53.3e3
    msis_f107_sfu: float = 150.0
    msis_f107a_sfu: float = 150.0
    msis_ap: float = 15.0
    msis_daily: tuple[Any, ...] = ()       # rows [f107_sfu, f107a_sfu, ap] per UTC day from the epoch's; () = the three above
    msis_update_s: float = 10.0            # NRLMSIS evaluated every this, linearly interpolated in between
    msis_version: float = 2.1
    # geomagnetic field and time
    field_model: str = "inclined_dipole"
    igrf_degree: int = 13
    igrf_secular_variation: bool = True    # IGRF coefficients follow their secular variation during the run
    direct_dipole_mu_e_T_m3: float = c.PAPER_MU_E_T_M3
    epoch_utc: str = "2025-01-01T00:00:00"
    earth_rot_angle0_rad: float | str | None = None   # ECEF -> ECI angle at t = 0; None or "gmst": GMST of epoch_utc
    # attitude
    gravity_gradient: bool = True
    disturbance: str = "none"              # none | gaussian | const_gaussian | const
    dist_sigma_Nm: float | None = None     # None: the case's value
    dist_const_Nm: tuple[float, float, float] | None = None   # body axes; None: the case's value on each axis
    dist_hold_s: float | None = None       # redraw interval (correlation time) of the Gaussian part; None: each step
    initial_rate_rad_s: tuple[float, float, float] = (c.PAPER_RATE0_RAD_S,) * 3   # absolute rate, body axes
    initial_q_body_orb: tuple[Any, ...] | None = None          # (4,) or (n, 4); None: uniformly random
    # magnetometer (15)
    mag_sigma_T: float = c.PAPER_MAG_SIGMA_T
    mag_lsb_T: float = 14.6e-9
    mag_full_scale_T: float = 400e-6
    mag_bias0_sigma_T: float = 500e-9
    mag_bias_rw_T_rt_s: float = 1e-9
    mag_dropout_prob: float = 0.0
    mag_bias_T: tuple[float, float, float] = (0.0, 0.0, 0.0)           # fixed bias, sensor axes, added to the draw
    mag_scale_error: tuple[float, float, float] = (0.0, 0.0, 0.0)      # fractional scale-factor error per axis
    mag_misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rotation vector body -> sensor axes
    # GNSS receiver (own ECI position/velocity) and relative navigation (sat 2 - sat 1 over the link)
    gnss_sigma_m: float = 0.0
    gnss_sigma_m_s: float = 0.0
    gnss_corr_s: float = 0.0               # Gauss-Markov correlation time of the errors; 0: white
    gnss_outages_s: tuple[Any, ...] = ()   # rows (sat 1-based or 0 = every satellite, start_s, end_s)
    rel_sigma_m: float = 0.0
    rel_sigma_m_s: float = 0.0
    # stepping
    actuation_fraction: float = 1.0
    max_step_s: float = 1.0

    def __post_init__(self) -> None:
        _validate(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "PlantConfig":
        """Build from a scenario table (e.g. TOML [plant]); unknown keys and bad values raise ValueError."""
        if not isinstance(d, Mapping):
            raise ValueError(f"plant config: expected a table of key = value, got {type(d).__name__}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"plant config: unknown key(s) {', '.join(unknown)}")
        kw = {key: _freeze(val) for key, val in d.items()}
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def theta0_rad(self) -> float:
        """Earth rotation angle at t = 0: the configured one, else the GMST of the epoch (sun-fixed local time)."""
        if self.earth_rot_angle0_rad is None or self.earth_rot_angle0_rad == "gmst":
            return fld.gmst_rad(self.epoch_utc)
        return float(self.earth_rot_angle0_rad)


def _freeze(v: Any) -> Any:
    if isinstance(v, (list, tuple, np.ndarray)):
        return tuple(_freeze(x) for x in v)
    return v


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _validate_msis_daily(rows: Any) -> None:
    if len(rows) == 0:
        return
    try:
        a = np.asarray(rows, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"msis_daily: expected rows of three numbers [f107_sfu, f107a_sfu, ap], got {rows!r}") from None
    if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
        raise ValueError(f"msis_daily: expected rows of three finite numbers [f107_sfu, f107a_sfu, ap], "
                         f"got shape {a.shape}")
    lo, hi = MSIS_F107_RANGE_SFU
    for j, (f, fa, ap) in enumerate(a):
        if not (lo <= f <= hi and lo <= fa <= hi and 0.0 <= ap <= 400.0):
            raise ValueError(f"msis_daily[{j}]: F10.7 and F10.7a in [{lo:g}, {hi:g}] sfu, Ap in [0, 400], "
                             f"got {list(map(float, (f, fa, ap)))}")


def _validate(cfg: PlantConfig) -> None:
    def real(name: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
             hi_open: bool = False) -> None:
        v = getattr(cfg, name)
        if not _is_real(v) or not math.isfinite(float(v)):
            raise ValueError(f"{name}: expected a finite number, got {v!r}")
        v = float(v)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise ValueError(f"{name}: must be {'>' if lo_open else '>='} {lo}, got {v}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise ValueError(f"{name}: must be {'<' if hi_open else '<='} {hi}, got {v}")

    def flag(name: str) -> None:
        if not isinstance(getattr(cfg, name), (bool, np.bool_)):
            raise ValueError(f"{name}: expected true/false, got {getattr(cfg, name)!r}")

    def choice(name: str, options: tuple[str, ...]) -> None:
        v = getattr(cfg, name)
        if v not in options:
            raise ValueError(f"{name}: expected one of {', '.join(options)}, got {v!r}")

    def vec(name: str, sizes: tuple[int, ...]) -> NDArray[np.float64]:
        v = getattr(cfg, name)
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected numbers, got {v!r}") from None
        if a.size not in sizes or a.ndim > 2 or not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: expected {' or '.join(map(str, sizes))} finite numbers, got {v!r}")
        return a

    if not isinstance(cfg.n_sats, (int, np.integer)) or isinstance(cfg.n_sats, bool) or not 2 <= cfg.n_sats <= MAX_SATS:
        raise ValueError(f"n_sats: an integer 2..{MAX_SATS} (the harness's in-library bus holds 64 nodes), got {cfg.n_sats!r}")
    real("altitude_m", 100e3, 2000e3)
    real("inclination_rad", 0.0, math.pi)
    real("raan_rad")
    real("arg_lat0_rad")
    real("launch_interval_s", 0.0)
    real("eject_speed_m_s", 0.0, 10.0)
    real("eject_sigma_m_s", 0.0, 1.0)
    real("mass_kg", 0.0, lo_open=True)
    real("area_min_m2", 0.0)
    real("area_delta_m2", 0.0)
    real("drag_coeff", 0.0, 10.0, lo_open=True)
    real("m_max_Am2", 0.0)
    real("density_kg_m3", 0.0)
    real("density_ref_alt_m", 0.0)
    real("scale_height_m", 0.0, lo_open=True)
    real("msis_f107_sfu", *MSIS_F107_RANGE_SFU)
    real("msis_f107a_sfu", *MSIS_F107_RANGE_SFU)
    real("msis_ap", 0.0, 400.0)
    real("msis_update_s", 0.0, lo_open=True)
    _validate_msis_daily(cfg.msis_daily)
    real("direct_dipole_mu_e_T_m3", 0.0, lo_open=True)
    if isinstance(cfg.earth_rot_angle0_rad, str) and cfg.earth_rot_angle0_rad != "gmst":
        raise ValueError(f'earth_rot_angle0_rad: expected a number (rad) or "gmst" (the epoch\'s GMST), '
                         f"got {cfg.earth_rot_angle0_rad!r}")
    if cfg.earth_rot_angle0_rad is not None and cfg.earth_rot_angle0_rad != "gmst":
        real("earth_rot_angle0_rad")
    real("mag_sigma_T", 0.0)
    real("mag_lsb_T", 0.0)
    real("mag_full_scale_T", 0.0, lo_open=True)
    real("mag_bias0_sigma_T", 0.0)
    real("mag_bias_rw_T_rt_s", 0.0)
    real("mag_dropout_prob", 0.0, 1.0)
    real("actuation_fraction", 0.0, 1.0, lo_open=True)
    real("max_step_s", 0.0, 10.0, lo_open=True)
    real("gnss_sigma_m", 0.0, 1e4)
    real("gnss_sigma_m_s", 0.0, 100.0)
    real("gnss_corr_s", 0.0, 1e6)
    real("rel_sigma_m", 0.0, 1e4)
    real("rel_sigma_m_s", 0.0, 100.0)
    for name in ("j2", "drag", "differential_drag", "corotating_atmosphere", "gravity_gradient", "aero_torque",
                 "igrf_secular_variation"):
        flag(name)
    choice("atmosphere", ATMOSPHERES)
    choice("field_model", FIELD_MODELS)
    choice("drag_model", DRAG_MODELS)
    if not _is_real(cfg.msis_version) or float(cfg.msis_version) not in MSIS_VERSIONS:
        raise ValueError(f"msis_version: expected one of {', '.join(map(str, MSIS_VERSIONS))} (NRLMSIS 2.x), "
                         f"got {cfg.msis_version!r}")
    box = vec("box_size_m", (3,))
    if np.any(box <= 0.0) or np.any(box > 10.0):
        raise ValueError(f"box_size_m: three edge lengths in (0, 10] m, got {cfg.box_size_m!r}")
    com = vec("com_offset_m", (3,))
    if np.any(np.abs(com) >= 0.5 * box):
        raise ValueError(f"com_offset_m: the centre of mass must lie inside the box (|offset| < half the edge "
                         f"{tuple(0.5 * box)} m), got {cfg.com_offset_m!r}")
    if cfg.facet_drag_coeff is not None:
        cd = vec("facet_drag_coeff", (6,))
        if np.any(cd < 0.0) or np.any(cd > 10.0):
            raise ValueError(f"facet_drag_coeff: six values in [0, 10] (faces {', '.join(FACE_NAMES)}), "
                             f"got {cfg.facet_drag_coeff!r}")
    res = vec("residual_dipole_Am2", (3,))
    if np.any(np.abs(res) > 10.0):
        raise ValueError(f"residual_dipole_Am2: |each axis| <= 10 A m^2, got {cfg.residual_dipole_Am2!r}")
    if np.any(np.abs(vec("mag_bias_T", (3,))) > 1e-3):
        raise ValueError(f"mag_bias_T: |each axis| <= 1e-3 T, got {cfg.mag_bias_T!r}")
    if np.any(np.abs(vec("mag_scale_error", (3,))) >= 0.5):
        raise ValueError(f"mag_scale_error: fractional errors with |each| < 0.5, got {cfg.mag_scale_error!r}")
    validate_outages(cfg.gnss_outages_s, cfg.n_sats)
    if np.linalg.norm(vec("mag_misalignment_rad", (3,))) > math.pi:
        raise ValueError(f"mag_misalignment_rad: a rotation vector of at most pi rad, got {cfg.mag_misalignment_rad!r}")
    choice("disturbance", att.DISTURBANCE_CASES)
    if not isinstance(cfg.igrf_degree, (int, np.integer)) or isinstance(cfg.igrf_degree, bool) \
            or not 1 <= cfg.igrf_degree <= 13:
        raise ValueError(f"igrf_degree: must be an integer 1..13, got {cfg.igrf_degree!r}")
    if not isinstance(cfg.epoch_utc, str):
        raise ValueError(f"epoch_utc: expected an ISO 8601 string, got {cfg.epoch_utc!r}")
    epoch = fld.parse_epoch(cfg.epoch_utc)
    if cfg.field_model == "igrf":
        fld.igrf_epoch_check(epoch)
    vec("inertia_kg_m2", (3, 9))
    J = inertia_tensor(cfg)
    if not np.allclose(J, J.T, rtol=0, atol=1e-12 * np.abs(J).max()) or np.any(np.linalg.eigvalsh(J) <= 0):
        raise ValueError(f"inertia_kg_m2: must be symmetric positive definite, got {cfg.inertia_kg_m2!r}")
    ev = np.linalg.eigvalsh(J)
    if ev[0] + ev[1] < ev[2] * (1 - 1e-12):
        raise ValueError(f"inertia_kg_m2: violates the triangle inequality of a rigid body: {cfg.inertia_kg_m2!r}")
    vec("initial_rate_rad_s", (3,))
    if cfg.dist_sigma_Nm is not None:
        real("dist_sigma_Nm", 0.0)
    if cfg.dist_const_Nm is not None:
        vec("dist_const_Nm", (3,))
    if cfg.dist_hold_s is not None:
        real("dist_hold_s", 0.0, lo_open=True)
    if cfg.initial_q_body_orb is not None:
        q = vec("initial_q_body_orb", (4, 4 * cfg.n_sats)).reshape(-1, 4)
        if np.any(np.abs(np.linalg.norm(q, axis=1) - 1.0) > 1e-6):
            raise ValueError(f"initial_q_body_orb: quaternions must have unit norm, got {cfg.initial_q_body_orb!r}")


@dataclass
class SensorSample:
    """What the satellites' sensors deliver at plant.t_s (arrays are fresh copies)."""
    mag_body_T: Array            # (n, 3) magnetometer reading: noise, bias random walk, quantised
    mag_valid: NDArray[np.bool_]  # (n,)
    r_eci_m: Array               # (n, 3) GNSS position (exact unless gnss_sigma_m > 0)
    v_eci_m_s: Array             # (n, 3) GNSS velocity (exact unless gnss_sigma_m_s > 0)
    rel_pos_m: Array             # (3,) sat 2 - sat 1 in sat 1's orbital frame (exact unless rel_sigma_m > 0)
    rel_vel_m_s: Array           # (3,) rate seen in sat 1's rotating orbital frame
    q_body_orb: Array            # (n, 4) truth ("star tracker"), A(q) = A_body_orb
    rate_body_orb_rad_s: Array   # (n, 3) truth Omega, body axes
    gnss_valid: NDArray[np.bool_] | None = None   # (n,) False during a GNSS outage
    rel_valid: bool = True                         # False when either satellite's GNSS is out


@dataclass
class TruthSample:
    t_s: float
    q_body_orb: Array            # (n, 4)
    rate_body_orb_rad_s: Array   # (n, 3)
    b_body_T: Array              # (n, 3) true field, body axes
    alpha_rad: Array             # (n,) angle between airflow and body z, [0, pi/2]
    rel_pos_m: Array             # (3,)
    rel_vel_m_s: Array           # (3,)
    c1_m: float                  # x'/w + 2 z with w = sqrt(mu/|r1|^3)
    dipole_applied_Am2: Array    # (n, 3) saturated dipole held over the last step
    drag_accel_m_s2: Array       # (n,) drag acceleration along each satellite's own x_orb (negative)
    r_eci_m: Array               # (n, 3) true position
    v_eci_m_s: Array             # (n, 3) true velocity
    density_kg_m3: Array         # (n,) true density at each satellite
    airspeed_m_s: Array          # (n,) speed relative to the atmosphere
    drag_area_m2: Array          # (n,) Cd x projected area now (facet: sum over the lit plates)
    aero_torque_Nm: Array        # (n, 3) aerodynamic torque about the centre of mass, body axes
    u_avail_m_s2: float          # differential acceleration available now (see FormationPlant.truth)


@dataclass
class _Obs:
    q: Array
    rate: Array
    b_body: Array
    b_eci: Array
    alpha: Array
    drag_x: Array
    rel_pos: Array
    rel_vel: Array
    c1: Array
    env: Array


def inertia_tensor(cfg: PlantConfig) -> Array:
    """(3, 3) inertia tensor from the 3 principal moments, 9 row-major values or a nested 3 x 3."""
    j = np.asarray(cfg.inertia_kg_m2, dtype=float)
    return np.diag(j.ravel()) if j.size == 3 else j.reshape(3, 3)


def kernel_params(cfg: PlantConfig) -> tuple[Array, Array, Array]:
    """(P, G, H) arrays of the compiled kernel for this configuration (P by name: _kernels.PARAM_LAYOUT)."""
    G = H = np.zeros((2, 2))
    if cfg.field_model == "igrf":
        G, H = fld.igrf_coefficients(cfg.epoch_utc, cfg.igrf_degree).kernel_arrays()
        g = np.zeros(3)
    elif cfg.field_model == "inclined_dipole":
        g = fld.DIPOLE_G_ECEF_T
    else:
        g = np.array([0.0, 0.0, -cfg.direct_dipole_mu_e_T_m3 / c.IGRF_R_REF_M ** 3])
    J = inertia_tensor(cfg)
    facet = cfg.drag_model == "facet"
    com = np.asarray(cfg.com_offset_m, dtype=float)
    s0 = cfg.area_min_m2
    if facet and not cfg.differential_drag:
        # the same drag for every attitude (Fig. 4's reference): the box's end-on drag area
        facet = False
        s0 = drag.box_cda_extremes(cfg.box_size_m, face_drag_coeffs(cfg))[0] / cfg.drag_coeff
    P = k.pack_params({
        "MU": c.MU_EARTH_M3_S2, "RE": c.R_EARTH_M, "J2": c.J2_EARTH, "USE_J2": float(cfg.j2),
        "OMEGA_E": c.OMEGA_EARTH_RAD_S, "THETA0": cfg.theta0_rad,
        "FIELD": k.FIELD_SH if cfg.field_model == "igrf" else k.FIELD_DIPOLE, "G": g, "RREF": c.IGRF_R_REF_M,
        "DRAG_ON": float(cfg.drag), "DIFF_DRAG": float(cfg.differential_drag),
        "COROT": float(cfg.corotating_atmosphere), "CA": cfg.drag_coeff, "S0": s0, "DS": cfg.area_delta_m2,
        "MASS": cfg.mass_kg, "ATM": k.ATM_EXP if cfg.atmosphere == "exponential" else k.ATM_HELD,
        "RHO_REF": cfg.density_kg_m3, "H_REF": cfg.density_ref_alt_m, "H_SCALE": cfg.scale_height_m,
        "GG_ON": float(cfg.gravity_gradient), "M_MAX": cfg.m_max_Am2, "J": J, "JINV": np.linalg.inv(J),
        "DRAG_MODEL": k.DRAG_FACET if facet else k.DRAG_PAPER,
        "CDA": drag.box_face_cda(cfg.box_size_m, face_drag_coeffs(cfg)),
        "HALF": 0.5 * np.asarray(cfg.box_size_m, dtype=float), "COM": com,
        # the paper's law pushes at the box centre: no torque unless the centre of mass is elsewhere
        "AERO_TQ": float(cfg.aero_torque and cfg.drag and (facet or bool(np.any(com != 0.0)))),
        "RES_DIP": cfg.residual_dipole_Am2,
    })
    return P, G, H


def face_drag_coeffs(cfg: PlantConfig) -> Array:
    """Cd of the faces +x, -x, +y, -y, +z, -z (facet model)."""
    if cfg.facet_drag_coeff is None:
        return np.full(6, float(cfg.drag_coeff))
    return np.asarray(cfg.facet_drag_coeff, dtype=float)


def drag_area_extremes_m2(cfg: PlantConfig) -> tuple[float, float]:
    """(min, max) over attitudes of the drag area Cd x A of the configured model, m^2.

    Paper (1): Ca S0 end-on and Ca (S0 + dS) broadside (alpha spans every attitude).
    Facet: the box's exact extremes (drag.box_cda_extremes), e.g. 0.02 and 0.098 m^2 for the
    default 10 x 10 x 34 cm box at Cd = 2 (broadside at roll 45 deg, alpha ~78 deg)."""
    if cfg.drag_model == "facet":
        lo, hi = drag.box_cda_extremes(cfg.box_size_m, face_drag_coeffs(cfg))
    else:
        lo, hi = cfg.drag_coeff * cfg.area_min_m2, cfg.drag_coeff * (cfg.area_min_m2 + cfg.area_delta_m2)
    return (lo, hi) if cfg.differential_drag else (lo, lo)


class FormationPlant:
    """Truth plant of the pair. See the module docstring for the duty cycle and seeding."""

    n_sats: int
    t_s: float

    def __init__(self, cfg: PlantConfig, rng: np.random.Generator) -> None:
        if not isinstance(cfg, PlantConfig):
            raise TypeError(f"cfg: expected PlantConfig, got {type(cfg).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng: expected numpy.random.Generator, got {type(rng).__name__}")
        self.cfg = cfg
        self.n_sats = n = cfg.n_sats
        self.t_s = 0.0
        # One child stream per purpose, in a fixed order; new purposes are appended so that the
        # existing streams (and every earlier result) stay as they were.
        rng_launch, rng_att, rng_mag_noise, rng_mag_bias, rng_dist, rng_gnss, rng_rel = rng.spawn(7)
        self._P, self._G, self._H = kernel_params(cfg)
        self._G0, self._H0 = self._G.copy(), self._H.copy()
        self._Gd = self._Hd = None
        self._sv_next_s = math.inf
        if cfg.field_model == "igrf" and cfg.igrf_secular_variation:
            self._Gd, self._Hd = fld.igrf_secular_variation(cfg.epoch_utc, cfg.igrf_degree).kernel_arrays()
            self._sv_next_s = 0.0
        r0 = c.R_EARTH_M + cfg.altitude_m
        self.omega0_rad_s = math.sqrt(c.MU_EARTH_M3_S2 / r0 ** 3)   # nominal mean motion of the launcher orbit

        self.launch_dv_m_s = launch.sample_ejection(rng_launch, n, cfg.eject_speed_m_s, cfg.eject_sigma_m_s)
        r, v = launch.initial_orbits(self.launch_dv_m_s, cfg.altitude_m, cfg.inclination_rad, cfg.raan_rad,
                                     cfg.arg_lat0_rad, cfg.launch_interval_s, cfg.j2)
        if cfg.initial_q_body_orb is None:
            q_bo = att.random_quaternion(rng_att, n)
        else:
            q_bo = np.broadcast_to(np.asarray(cfg.initial_q_body_orb, dtype=float).reshape(-1, 4), (n, 4))
        self._X = np.zeros((n, k.N_STATE))
        self._rho = np.full(n, cfg.density_kg_m3)
        self._msis: MsisTrack | None = None
        if cfg.atmosphere == "nrlmsis":
            self._msis = MsisTrack(Msis(cfg.epoch_utc, cfg.theta0_rad, cfg.msis_f107_sfu, cfg.msis_f107a_sfu,
                                        cfg.msis_ap, cfg.msis_version, cfg.msis_daily or None),
                                   cfg.msis_update_s)
        self.set_state(r_eci_m=r, v_eci_m_s=v, q_body_orb=q_bo)
        self._X[:, 10:13] = np.asarray(cfg.initial_rate_rad_s, dtype=float)
        if self._msis is not None:
            self._msis.refresh(self._X[:, 0:3], self._X[:, 3:6], 0.0)
            self._rho[:] = self._msis.at(0.0)

        sigma, const = att.disturbance_preset(cfg.disturbance)
        if cfg.dist_sigma_Nm is not None:
            sigma = cfg.dist_sigma_Nm
        const_v = np.full(3, const) if cfg.dist_const_Nm is None else np.asarray(cfg.dist_const_Nm, dtype=float)
        self._dist = att.DisturbanceTorque(n, sigma, const_v, rng_dist, cfg.dist_hold_s)
        self._mag = Magnetometer(n, cfg.mag_sigma_T, cfg.mag_lsb_T, cfg.mag_full_scale_T, cfg.mag_bias0_sigma_T,
                                 cfg.mag_bias_rw_T_rt_s, cfg.mag_dropout_prob, rng_mag_noise, rng_mag_bias,
                                 bias_fixed_T=cfg.mag_bias_T, scale_error=cfg.mag_scale_error,
                                 misalignment_rad=cfg.mag_misalignment_rad)
        # Navigation errors only when configured: the exact path costs nothing and draws nothing.
        self._gnss: GnssReceiver | None = None
        self._relnav: RelativeNav | None = None
        if cfg.gnss_sigma_m > 0 or cfg.gnss_sigma_m_s > 0 or cfg.gnss_outages_s:
            self._gnss = GnssReceiver(n, cfg.gnss_sigma_m, cfg.gnss_sigma_m_s, cfg.gnss_corr_s, cfg.gnss_outages_s,
                                      rng_gnss)
        if cfg.rel_sigma_m > 0 or cfg.rel_sigma_m_s > 0:
            self._relnav = RelativeNav(cfg.rel_sigma_m, cfg.rel_sigma_m_s, cfg.gnss_corr_s, rng_rel)
        self._m_applied = np.zeros((n, 3))
        self._all_valid = np.ones(n, dtype=np.bool_)
        self._dt_frac_off = 1.0 - cfg.actuation_fraction
        self._max_step = cfg.max_step_s

    # ------------------------------------------------------------------ API
    def sensors(self) -> SensorSample:
        """Sensor sample at t_s with the torquers off (draws new magnetometer noise each call)."""
        o = self._observe()
        meas, valid = self._mag.measure(o.b_body)
        X = self._X
        if self._gnss is None:
            r, v, gnss_ok = X[:, 0:3].copy(), X[:, 3:6].copy(), self._all_valid.copy()
        else:
            r, v, gnss_ok = self._gnss.measure(X[:, 0:3], X[:, 3:6], self.t_s)
        rel_p, rel_v = o.rel_pos[0], o.rel_vel[0]
        rel_ok = bool(gnss_ok[0] and gnss_ok[1])
        if self._relnav is not None:
            rel_p, rel_v, rel_ok = self._relnav.measure(rel_p, rel_v, gnss_ok)
        return SensorSample(meas, valid, r, v, rel_p, rel_v, o.q, o.rate, gnss_ok, rel_ok)

    def step(self, dipole_Am2: ArrayLike, dt_s: float) -> None:
        """Advance by dt_s holding the commanded dipole (n, 3), saturated per axis to m_max."""
        m = np.asarray(dipole_Am2, dtype=np.float64)
        if m.shape != (self.n_sats, 3):
            raise ValueError(f"dipole_Am2: expected shape ({self.n_sats}, 3), got {m.shape}")
        dt = float(dt_s)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt_s: must be a finite positive number of seconds, got {dt_s!r}")
        if self._msis is not None:
            if self._msis.due(self.t_s):
                self._msis.refresh(self._X[:, 0:3], self._X[:, 3:6], self.t_s)
            self._rho[:] = self._msis.at(self.t_s + 0.5 * dt)    # held over the step at its mid-point value
        if self.t_s >= self._sv_next_s:
            self._advance_field_coefficients()
        tau = self._dist.sample(dt)
        status = k.advance(self._X, self.t_s, dt * self._dt_frac_off, dt * (1.0 - self._dt_frac_off),
                           self._max_step, m, self._m_applied, tau, self._rho, self._P, self._G, self._H)
        if status == k.ERR_DIPOLE_NONFINITE:
            raise ValueError(f"dipole_Am2: non-finite command {m.tolist()}")
        if status != k.OK:
            raise FloatingPointError(f"plant state became non-finite at t = {self.t_s:.3f} s; the plant is unusable")
        self._mag.advance(dt)
        if self._gnss is not None:
            self._gnss.advance(dt)
        if self._relnav is not None:
            self._relnav.advance(dt)
        self.t_s += dt

    def truth(self) -> TruthSample:
        """Truth now. u_avail_m_s2: the along-track acceleration of sat 2 relative to sat 1 that the two
        can make at most, averaged over both signs, (a2_max - a1_min + a1_max - a2_min) / 2 with
        a_i = 1/2 rho_i |u_i|^2 CdA / m at the model's extreme drag areas (drag_area_extremes_m2)."""
        o = self._observe()
        rho, spd = o.env[:, k.ENV_RHO], o.env[:, k.ENV_AIRSPEED]
        return TruthSample(self.t_s, o.q, o.rate, o.b_body, o.alpha, o.rel_pos[0], o.rel_vel[0], float(o.c1[0]),
                           self._m_applied.copy(), o.drag_x, self._X[:, 0:3].copy(), self._X[:, 3:6].copy(),
                           rho.copy(), spd.copy(), o.env[:, k.ENV_CDA].copy(),
                           o.env[:, k.ENV_TQ:k.ENV_TQ + 3].copy(),
                           float(available_differential_accel(self.cfg, rho, spd)))

    def _advance_field_coefficients(self) -> None:
        """IGRF coefficients at the current time (secular variation), refreshed every minute.

        Over a minute the field at 340 km changes by < 1e-3 nT, far below the magnetometer's LSB."""
        assert self._Gd is not None and self._Hd is not None
        self._G[:] = self._G0 + self._Gd * self.t_s
        self._H[:] = self._H0 + self._Hd * self.t_s
        self._sv_next_s = self.t_s + 60.0

    # ------------------------------------------------------------ extras
    # copies of the state's columns (_kernels module docstring: the state row)
    r_eci_m = property(lambda self: self._X[:, 0:3].copy(), doc="(n, 3) true position, ECI, m")
    v_eci_m_s = property(lambda self: self._X[:, 3:6].copy(), doc="(n, 3) true velocity, ECI, m/s")
    q_body_eci = property(lambda self: self._X[:, 6:10].copy(), doc="(n, 4) q_body_eci (x, y, z, w)")
    omega_body_rad_s = property(lambda self: self._X[:, 10:13].copy(), doc="(n, 3) absolute rate, body axes, rad/s")

    @property
    def mag_bias_T(self) -> Array:
        return self._mag.bias_T.copy()

    @property
    def b_eci_T(self) -> Array:
        return self._observe().b_eci

    def set_state(self, r_eci_m: ArrayLike | None = None, v_eci_m_s: ArrayLike | None = None,
                  q_body_orb: ArrayLike | None = None, rate_body_orb_rad_s: ArrayLike | None = None,
                  omega_body_rad_s: ArrayLike | None = None) -> None:
        """Overwrite parts of the truth state (tests, scenario set-ups). Arrays are (n, 3)/(n, 4).

        Applied in order: orbit, then q_body_orb (relative to the new orbital frame), then the
        rate, given either relative to the orbital frame (Omega) or absolute (omega).
        """
        n = self.n_sats

        def arr(name: str, v: ArrayLike, width: int) -> Array:
            a = np.asarray(v, dtype=float)
            if a.shape != (n, width) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: expected finite array of shape ({n}, {width}), got {a.shape}")
            return a

        if rate_body_orb_rad_s is not None and omega_body_rad_s is not None:
            raise ValueError("set_state: give rate_body_orb_rad_s or omega_body_rad_s, not both")
        if q_body_orb is None:
            q_bo_keep = self._observe().q if np.all(np.linalg.norm(self._X[:, 6:10], axis=1) > 0.5) else None
        if r_eci_m is not None:
            self._X[:, 0:3] = arr("r_eci_m", r_eci_m, 3)
        if v_eci_m_s is not None:
            self._X[:, 3:6] = arr("v_eci_m_s", v_eci_m_s, 3)
        if q_body_orb is None:
            q_body_orb = q_bo_keep
        if q_body_orb is not None:
            q = arr("q_body_orb", q_body_orb, 4)
            q = q / np.linalg.norm(q, axis=1, keepdims=True)
            A_be = att.quat_to_dcm(q) @ orbit.orbital_frame_dcm(self._X[:, 0:3], self._X[:, 3:6])
            self._X[:, 6:10] = att.dcm_to_quat(A_be)
        if omega_body_rad_s is not None:
            self._X[:, 10:13] = arr("omega_body_rad_s", omega_body_rad_s, 3)
        if rate_body_orb_rad_s is not None:
            rel = arr("rate_body_orb_rad_s", rate_body_orb_rad_s, 3)
            self._X[:, 10:13] = 0.0
            frame_rate_in_body = -self._observe().rate      # Omega at omega = 0 is -A omega_orb
            self._X[:, 10:13] = rel + frame_rate_in_body

    def _observe(self) -> _Obs:
        n = self.n_sats
        o = _Obs(np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n),
                 np.empty((n - 1, 3)), np.empty((n - 1, 3)), np.empty(n - 1), np.empty((n, k.ENV_SIZE)))
        rho = self._rho if self._msis is None else self._msis.at(self.t_s)
        k.observe(self._X, self.t_s, rho, self._P, self._G, self._H, o.q, o.rate, o.b_body, o.b_eci,
                  o.alpha, o.drag_x, o.rel_pos, o.rel_vel, o.c1, o.env)
        return o


def available_differential_accel(cfg: PlantConfig, density_kg_m3: ArrayLike, airspeed_m_s: ArrayLike) -> Array:
    """Differential along-track acceleration the pair can make at most (m/s^2), symmetric in sign.

    density, airspeed: (..., 2) for sat 1 and sat 2. a_i(CdA) = 1/2 rho_i u_i^2 CdA / m; the result is
    (a2(max) - a1(min) + a1(max) - a2(min)) / 2 = 1/2 (q1 + q2)(CdA_max - CdA_min) / m, q_i = 1/2 rho_i u_i^2."""
    lo, hi = drag_area_extremes_m2(cfg)
    q = 0.5 * np.asarray(density_kg_m3, dtype=float) * np.asarray(airspeed_m_s, dtype=float) ** 2
    if not cfg.drag:
        return np.zeros(q.shape[:-1])
    return 0.5 * (q[..., 0] + q[..., 1]) * (hi - lo) / cfg.mass_kg


def free_relative_motion(cfg: PlantConfig, rng_seed: int, t_grid: ArrayLike) -> tuple[Array, Array, Array]:
    """Fig. 4: the same launch as FormationPlant(cfg, default_rng(rng_seed)) with no differential drag.

    Returns (t, rel_pos (len, 3), rel_vel (len, 3)) sampled at t_grid (non-decreasing, >= 0 s).
    """
    if not isinstance(cfg, PlantConfig):
        raise TypeError(f"cfg: expected sim.plant.PlantConfig, got {type(cfg).__name__}")
    t = np.asarray(t_grid, dtype=float)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)) or t[0] < 0.0 or np.any(np.diff(t) < 0.0):
        raise ValueError("t_grid: expected a non-empty 1-D array of finite, non-decreasing times >= 0 s")
    plant = FormationPlant(dataclasses.replace(cfg, differential_drag=False), np.random.default_rng(rng_seed))
    zero = np.zeros((plant.n_sats, 3))
    pos = np.empty((t.size, 3))
    vel = np.empty((t.size, 3))
    for i, ti in enumerate(t):
        if ti > plant.t_s:
            plant.step(zero, ti - plant.t_s)
        tr = plant.truth()
        pos[i], vel[i] = tr.rel_pos_m, tr.rel_vel_m_s
    return t, pos, vel


__all__ = ["PlantConfig", "FormationPlant", "SensorSample", "TruthSample", "free_relative_motion", "kernel_params"]
