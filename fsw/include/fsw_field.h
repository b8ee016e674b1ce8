/* Onboard geomagnetic field model: the inclined (tilted) dipole, i.e. the
 * degree-1 terms of the IGRF expansion, with the Earth rotating under the ECI
 * frame. This is the "inclined field used in the Kalman filter" of the
 * paper's (15); its closed form is the paper's dipole formula
 *   B = mu_e / r^5 (k r^2 - 3 (k.r) r)
 * written with the Gauss coefficients m = (g11, h11, g10) (Earth-fixed):
 *   B = (R/r)^3 [3 (m.u) u - m],  u = r/|r|,
 * which is -grad of V = R (R/r)^2 (g10 cos(th) + (g11 cos(ph) + h11 sin(ph)) sin(th)).
 * Earth rotation: theta(t) = earth_rot_angle0_rad + FSW_FIELD_EARTH_RATE_RAD_S t
 * about ECI z; an Earth-fixed vector e appears in ECI as Rz(theta) e.
 *
 * The flight path takes the integer mission time (fsw_field_eci_at,
 * fsw_field_orb): the turns of the Earth are counted in 64-bit fixed point
 * (2^-64 revolution per unit, wrapping = whole turns), so theta keeps float
 * precision, 2e-7 rad, at any mission time. theta = rate t in float seconds
 * would round to 2e-3 rad after 10 years (t ~ 3e8 s, rate t ~ 2.3e4 rad). */
#ifndef FSW_FIELD_H
#define FSW_FIELD_H

#include "fsw_types.h"
#include "fsw_time.h"
#include "fsw_orbit.h"

/* Earth rotation rate, rad/s (IERS conventional value, the simulator's): the
 * one definition, a bare literal so that it can be typed (FSW_C) or folded
 * into the fixed-point rate at compile time. */
#define FSW_FIELD_EARTH_RATE_RAD_S_VALUE 7.2921150e-5

/* The onboard inclined dipole's defaults [nT]: IGRF-14 2025.0, degree 1 (the
 * plant's sim/constants.py DIPOLE_*_T, held equal by tests/py/test_sim_constants.py). */
#define FSW_FIELD_G10_NT_VALUE -29350.0
#define FSW_FIELD_G11_NT_VALUE -1410.3
#define FSW_FIELD_H11_NT_VALUE 4545.5

typedef struct {
    fsw_real_t g10_nT;              /* IGRF-14, epoch 2025: -29350.0 */
    fsw_real_t g11_nT;              /* -1410.3 */
    fsw_real_t h11_nT;              /* 4545.5 */
    fsw_real_t r_ref_m;             /* 6371.2e3 */
    fsw_real_t earth_rot_angle0_rad;/* Earth rotation angle at t = 0 (config key earth_rot_angle0_rad) */
} fsw_field_config_t;

/** @brief Fills the interfaces.md values (theta0 = 0).
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_field_config_default(fsw_field_config_t *cfg);
/** @brief FSW_OK when every member is finite, |m| in [1e3, 1e5] nT, r_ref in
 * [6.0e6, 7.0e6] m and |theta0| <= 1000 rad; else FSW_ERR_CONFIG.
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a member out of range; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_field_config_check(const fsw_field_config_t *cfg);

/** @brief Earth rotation angle at mission time t_ms, in [-pi, pi]: theta0 plus the
 * fixed-point turns (any t_ms; exact to float rounding).
 * @param[in] cfg   the field config (its earth_rot_angle0_rad, |theta0| <= 1000 rad);
 *                  NULL means theta0 = 0.
 * @param[in] t_ms  mission time [ms], any value.
 * @return theta [rad] in [-pi, pi]. */
fsw_real_t fsw_field_earth_angle(const fsw_field_config_t *cfg, fsw_time_ms_t t_ms);
/** @brief The same from theta0 alone, for the other field models (fsw_igrf.h):
 * theta0 finite with |theta0| <= 1000 rad (callers check it in their config).
 * @param[in] earth_rot_angle0_rad  theta at t = 0 [rad], finite, |theta0| <= 1000.
 * @param[in] t_ms                  mission time [ms], any value.
 * @return theta [rad] in [-pi, pi]. */
fsw_real_t fsw_field_earth_angle_of(fsw_real_t earth_rot_angle0_rad, fsw_time_ms_t t_ms);

/** @brief Field at r_eci_m at mission time t_ms, ECI axes, tesla. |r| must lie in
 * [FSW_ORBIT_R_MIN_M, FSW_ORBIT_R_MAX_M]; otherwise FSW_ERR_INPUT and
 * *b_eci_T is set to (0, 0, 0).
 * @param[in]  cfg      the field config, checked with fsw_field_config_check.
 * @param[in]  r_eci_m  position [m], ECI, finite, |r| in the orbit limits.
 * @param[in]  t_ms     mission time [ms], any value.
 * @param[out] b_eci_T  the field [T], ECI axes; (0, 0, 0) on any error but FSW_ERR_NULL.
 * @return FSW_OK; FSW_ERR_INPUT for a position not finite or out of range;
 *         FSW_ERR_CONFIG when cfg fails its check; FSW_ERR_NULL when a pointer
 *         is NULL (nothing written). */
fsw_status_t fsw_field_eci_at(const fsw_field_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_time_ms_t t_ms,
                              fsw_vec3_t *b_eci_T);

/** @brief The same at t_s seconds, theta = theta0 + rate t_s in fsw_real_t: for ground
 * tools and model checks (exact in the double build; in float it loses the
 * angle as above). t_s finite and within +-1e8 s, else FSW_ERR_INPUT.
 * @param[in]  cfg      the field config, checked with fsw_field_config_check.
 * @param[in]  r_eci_m  position [m], ECI, finite, |r| in the orbit limits.
 * @param[in]  t_s      time since theta0 [s], within +-1e8 s.
 * @param[out] b_eci_T  the field [T], ECI axes; (0, 0, 0) on any error but FSW_ERR_NULL.
 * @return FSW_OK; FSW_ERR_INPUT for t_s or the position out of range;
 *         FSW_ERR_CONFIG when cfg fails its check; FSW_ERR_NULL (nothing written). */
fsw_status_t fsw_field_eci(const fsw_field_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_real_t t_s,
                           fsw_vec3_t *b_eci_T);

/** @brief Field in the orbital frame of `orbit` (built by fsw_orbit_frame from the same
 * fix), at its position, at mission time t_ms: b_orb = A_orb_eci b_eci.
 * Errors as fsw_field_eci_at.
 * @param[in]  cfg      the field config.
 * @param[in]  orbit    the orbital frame (its r_eci_m and A_orb_eci are used).
 * @param[in]  t_ms     mission time [ms].
 * @param[out] b_orb_T  the field [T], orbital axes; (0, 0, 0) on error but FSW_ERR_NULL.
 * @return fsw_field_eci_at's status; FSW_ERR_NULL when a pointer is NULL (nothing written). */
fsw_status_t fsw_field_orb(const fsw_field_config_t *cfg, const fsw_orbit_frame_t *orbit, fsw_time_ms_t t_ms,
                           fsw_vec3_t *b_orb_T);

#endif /* FSW_FIELD_H */
