/* Onboard density proxy: how the air density changes along the orbit, relative
 * to its own reference, for the EKF's aerodynamic disturbance state
 * (docs/fsw-ekf.md, "The density along the orbit"). Not an atmosphere model:
 * the level is unknown on board (the solar activity), only the shape of its
 * change is modelled,
 *
 *   f = exp(-(h - h_ref) / H) (1 + A cos psi),
 *
 * h the altitude over the oblate Earth (WGS-84 flattening, geocentric
 * latitude), H a scale height, psi the angle between the satellite's direction
 * and the diurnal bulge's axis: the Sun's direction turned east by a lag in
 * right ascension (the bulge peaks in the afternoon), both in the inertial
 * frame of the orbit (x at the equinox, z the Earth's axis: the frame the
 * Earth rotation angle is measured in). The Sun comes from the Astronomical
 * Almanac's low-precision formula (about 0.01 deg from 1950 to 2050). */
#ifndef FSW_DENSITY_H
#define FSW_DENSITY_H

#include "fsw_types.h"
#include "fsw_param.h"

/* Days from J2000.0 (2000-01-01T12:00) to 2025-01-01T00:00, day 0 of the
 * onboard IGRF table's epoch_day (UTC taken for TT: 69 s, 3e-4 deg of Sun). */
#define FSW_DENSITY_J2000_DAY0 FSW_C(9131.5)

typedef struct {
    uint8_t enabled;           /* 1: the cycle evaluates the proxy and hands it to the EKF */
    fsw_real_t scale_height_m; /* H */
    fsw_real_t ref_alt_m;      /* h_ref: the altitude of f = 1 + A cos psi */
    fsw_real_t bulge_amp;      /* A, in [0, 0.9]: day / night = (1 + A) / (1 - A) */
    fsw_real_t bulge_lag_rad;  /* the bulge's axis east of the Sun */
} fsw_density_config_t;

/** @brief Off; H 45 km at h_ref 340 km, A 0.3, lag 30 deg (textbook values for
 * 300..400 km: docs/fsw-ekf.md).
 * @param[out] c  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when c is NULL. */
fsw_status_t fsw_density_config_default(fsw_density_config_t *c);
/** @brief enabled 0 or 1, H in [5, 200] km, h_ref in [100, 2000] km, A in [0, 0.9],
 * lag in [-pi, pi].
 * @param[in] c  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG; FSW_ERR_NULL when c is NULL. */
fsw_status_t fsw_density_config_check(const fsw_density_config_t *c);
/** @brief The Sun's direction, inertial frame of date, unit vector.
 * @param[in]  days_j2000  days from J2000.0, finite, in [-20000, 20000].
 * @param[out] sun         the direction; unchanged on error.
 * @return FSW_OK; FSW_ERR_INPUT for a date out of range; FSW_ERR_NULL. */
fsw_status_t fsw_density_sun_dir(fsw_real_t days_j2000, fsw_vec3_t *sun);
/** @brief The bulge's axis: the Sun's direction turned by bulge_lag_rad about z.
 * @param[in]  c           the config, checked.
 * @param[in]  days_j2000  as for fsw_density_sun_dir.
 * @param[out] axis        unit vector; unchanged on error.
 * @return FSW_OK; FSW_ERR_INPUT; FSW_ERR_CONFIG for a bad config; FSW_ERR_NULL. */
fsw_status_t fsw_density_bulge_axis(const fsw_density_config_t *c, fsw_real_t days_j2000, fsw_vec3_t *axis);
/** @brief The proxy f at a position. The exponent is held to [-10, 10] (f stays
 * finite for any accepted position).
 * @param[in]  c        the config, checked.
 * @param[in]  r_eci_m  position [m], finite, |r| within 6.0e6 .. 5.0e7 m.
 * @param[in]  axis     the bulge's axis (fsw_density_bulge_axis), finite, |axis| in [0.99, 1.01].
 * @param[out] f        the factor (> 0); unchanged on error.
 * @return FSW_OK; FSW_ERR_INPUT for a position or axis out of range; FSW_ERR_CONFIG; FSW_ERR_NULL. */
fsw_status_t fsw_density_factor(const fsw_density_config_t *c, const fsw_vec3_t *r_eci_m, const fsw_vec3_t *axis,
                                fsw_real_t *f);

extern const fsw_param_table_t fsw_density_params;

#endif /* FSW_DENSITY_H */
