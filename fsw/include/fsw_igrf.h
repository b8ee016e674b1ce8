/* Onboard IGRF: the internal geomagnetic field to a configurable degree, for
 * magnetometer-only attitude determination (docs/fsw-field.md, "IGRF").
 *
 * Potential (Schmidt semi-normalised Gauss coefficients g, h; a = 6371.2 km):
 *   V = a sum_{n=1..N} (a/r)^(n+1) sum_{m=0..n} (g_nm cos(m ph) + h_nm sin(m ph)) P_nm(cos th),  B = -grad V.
 * Coefficients: IGRF-14 from the generated table (fsw_igrf_table.h, from
 * ppigrf's coefficient file by fsw/igrf/gen.py): g(d) = g(2025.0) + (d / 1826)
 * x (g(2030.0) - g(2025.0)), d the whole days from 2025-01-01, the same linear
 * interpolation as the plant and ppigrf. The date is the configured epoch_day
 * plus the whole days of mission time (secular_variation = 1) or the epoch day
 * alone (0); past 2030-01-01 the predicted secular variation is extrapolated,
 * and past FSW_IGRF_DAY_MAX (2035) the coefficients hold.
 *
 * Synthesis (singularity-free, in Cartesian Earth-fixed components): with
 * u = r/|r|, rho = a/|r|, P_nm = sin^m Q_nm(u_z) and
 * sin^m (cos m ph, sin m ph) = (Re, Im) (u_x + i u_y)^m, every term is a
 * polynomial in u; Y_n(u) = sum_m Q_nm (g C_m + h S_m), G_n = its gradient
 * in u, and
 *   B = sum_n rho^(n+2) [((n+1) Y_n + u.G_n) u - G_n].
 * The Legendre recursion carries rho^(n+2) Q_nm (order m outer, degree n
 * inner), so every intermediate is of order one at any |r| the model accepts
 * (no r^(n+2), no factorials, no 1/sin th at the poles). Degree 1 is the
 * inclined dipole of fsw_field.h: (a/r)^3 [3 (m.u) u - m], m = (g11, h11, g10).
 *
 * Earth rotation: the ECI position is turned Earth-fixed by the fixed-point
 * Earth angle of fsw_field.h (fsw_field_earth_angle_of), so the angle keeps
 * float precision at any integer mission time; the field is turned back.
 *
 * Rate: fsw_igrf_track evaluates the model once per interval_ms, at the end
 * of the next interval (the position predicted with the Lagrange f, g series
 * of the two-body orbit), and interpolates linearly in ECI between
 * evaluations; consecutive segments join (the end of one is the start of the
 * next), so the output is continuous. No call makes more than one synthesis
 * (a new segment takes its start on one call and its end on the next), so the
 * worst cycle costs one synthesis and the average one per interval_ms /
 * period cycles, plus a few hundred instructions of checks and interpolation
 * (docs/fsw-field.md has the counts and the error against the interval).
 *
 * No heap, no recursion, no global mutable state: the configuration and the
 * interpolation segment live in the caller's fsw_igrf_state_t; the synthesis
 * functions are pure functions of the configuration and their inputs. */
#ifndef FSW_IGRF_H
#define FSW_IGRF_H

#include "fsw_types.h"
#include "fsw_param.h"
#include "fsw_time.h"
#include "fsw_orbit.h"
#include "fsw_igrf_table.h"

/* Highest degree the flight table holds (generated). */
#define FSW_IGRF_DEGREE_MAX FSW_IGRF_TABLE_DEGREE
/* Latest coefficient date, days from 2025-01-01: 2034-12-31, five years of
 * extrapolated secular variation past the table's last model. */
#define FSW_IGRF_DAY_MAX (2u * FSW_IGRF_TABLE_SPAN_DAYS)
/* Longest interpolation interval accepted (ms). */
#define FSW_IGRF_INTERVAL_MS_MAX 300000u

typedef struct {
    uint8_t degree;              /* N: 1..FSW_IGRF_DEGREE_MAX */
    uint8_t secular_variation;   /* 1: the coefficients advance with the days of mission time; 0: frozen at epoch_day */
    uint16_t epoch_day;          /* date of mission time 0: whole days since 2025-01-01, 0..FSW_IGRF_DAY_MAX */
    uint32_t interval_ms;        /* fsw_igrf_track: one evaluation per interval, linear in between; 0 = every call */
    fsw_real_t earth_rot_angle0_rad; /* Earth rotation angle at t = 0 (as fsw_field_config_t) */
} fsw_igrf_config_t;

typedef struct {
    fsw_igrf_config_t cfg;
    /* Interpolation segment of fsw_igrf_track: the field at seg_t0_ms and at
     * seg_t0_ms + cfg.interval_ms, ECI. */
    bool seg_ok;                 /* seg_b0_T holds the field at seg_t0_ms */
    bool seg_end_ok;             /* seg_b1_T holds the field at seg_t0_ms + interval_ms */
    fsw_time_ms_t seg_t0_ms;
    fsw_vec3_t seg_b0_T, seg_b1_T;
    fsw_real_t inv_interval_ms;  /* 1 / interval_ms */
    uint32_t syntheses;          /* model evaluations made by fsw_igrf_track (wraps; for tests and telemetry) */
    uint32_t magic;
} fsw_igrf_state_t;

/** @brief degree 13, secular_variation 1, epoch_day 0 (2025-01-01), interval_ms
 * 10000 (ten 1 s cycles), theta0 0.
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_igrf_config_default(fsw_igrf_config_t *cfg);
/** @brief FSW_OK when degree is in 1..FSW_IGRF_DEGREE_MAX, secular_variation 0 or 1,
 * epoch_day <= FSW_IGRF_DAY_MAX, interval_ms <= FSW_IGRF_INTERVAL_MS_MAX and
 * theta0 finite with |theta0| <= 1000 rad; else FSW_ERR_CONFIG.
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a rule above; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_igrf_config_check(const fsw_igrf_config_t *cfg);

/** @brief Coefficient date of mission time t_ms (days since 2025-01-01, capped at
 * FSW_IGRF_DAY_MAX). cfg must have passed fsw_igrf_config_check.
 * @param[in] cfg   the checked config, not NULL (not checked).
 * @param[in] t_ms  mission time [ms], any value.
 * @return the day, 0..FSW_IGRF_DAY_MAX (epoch_day alone without secular variation). */
uint32_t fsw_igrf_day(const fsw_igrf_config_t *cfg, fsw_time_ms_t t_ms);

/** @brief Field at the Earth-fixed position r_ecef_m, at the coefficients of mission
 * time t_ms, Earth-fixed components, tesla. |r| must be finite and in
 * [FSW_ORBIT_R_MIN_M, FSW_ORBIT_R_MAX_M]: else FSW_ERR_INPUT; a bad config
 * FSW_ERR_CONFIG; on any error *b_ecef_T = (0, 0, 0).
 * @param[in]  cfg       the config, checked here.
 * @param[in]  r_ecef_m  Earth-fixed position [m], finite, |r| in the orbit limits.
 * @param[in]  t_ms      mission time [ms] of the coefficients.
 * @param[out] b_ecef_T  the field [T], Earth-fixed axes; caller-owned.
 * @return FSW_OK; FSW_ERR_INPUT or FSW_ERR_CONFIG as above (zero field);
 *         FSW_ERR_NULL when a pointer is NULL (nothing written). */
fsw_status_t fsw_igrf_ecef(const fsw_igrf_config_t *cfg, const fsw_vec3_t *r_ecef_m, fsw_time_ms_t t_ms,
                           fsw_vec3_t *b_ecef_T);

/** @brief Field at the ECI position r_eci_m at mission time t_ms (Earth angle and
 * coefficients of t_ms), ECI components, tesla. Errors as fsw_igrf_ecef.
 * @param[in]  cfg      the config, checked here.
 * @param[in]  r_eci_m  ECI position [m], finite, |r| in the orbit limits.
 * @param[in]  t_ms     mission time [ms].
 * @param[out] b_eci_T  the field [T], ECI axes; caller-owned.
 * @return as fsw_igrf_ecef. */
fsw_status_t fsw_igrf_eci_at(const fsw_igrf_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_time_ms_t t_ms,
                             fsw_vec3_t *b_eci_T);

/** @brief Validates cfg (FSW_ERR_CONFIG: s unusable, every track call then fails
 * with FSW_ERR_CONFIG and a zero field) and starts with no segment.
 * @param[out] s    the state, caller-owned; holds a copy of cfg.
 * @param[in]  cfg  the config, checked with fsw_igrf_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s unusable); FSW_ERR_NULL when s or cfg is NULL
 *         (nothing written). */
fsw_status_t fsw_igrf_init(fsw_igrf_state_t *s, const fsw_igrf_config_t *cfg);
/** @brief Drops the segment: the next fsw_igrf_track evaluates both ends afresh
 * (e.g. after a GNSS fix moved the carried orbit).
 * @param[in,out] s  the state, initialised by fsw_igrf_init.
 * @return FSW_OK; FSW_ERR_CONFIG when s is not initialised; FSW_ERR_NULL when s is NULL. */
fsw_status_t fsw_igrf_reset(fsw_igrf_state_t *s);

/** @brief The field at (r, v) ECI at mission time t_ms, interpolated (ECI, tesla):
 *  - t in [t0, t0 + interval): from the segment, no synthesis (one, for its
 *    end, on the first call after the segment started);
 *  - t in [t0 + interval, t0 + 2 interval): the next segment starts where
 *    this one ended; one synthesis, at the position predicted for its end;
 *  - no segment, t before it or later: a new one starts at (r, t), one
 *    synthesis, and the output is the model itself.
 * interval_ms = 0: fsw_igrf_eci_at on every call. If the predicted end leaves the
 * accepted radii (only an orbit grazing 6000 km can), the segment holds its start value.
 * @param[in,out] s          the state, initialised by fsw_igrf_init.
 * @param[in]     r_eci_m    ECI position [m], as for fsw_igrf_ecef.
 * @param[in]     v_eci_m_s  ECI velocity [m/s], finite, |v| in
 *                           [FSW_ORBIT_V_MIN_M_S, FSW_ORBIT_V_MAX_M_S].
 * @param[in]     t_ms       mission time [ms], <= FSW_TIME_MS_MAX.
 * @param[out]    b_eci_T    the field [T], ECI axes; caller-owned.
 * @return FSW_OK; FSW_ERR_INPUT (zero field, state unchanged) for r, v or t out of
 *         range; FSW_ERR_CONFIG (zero field) when s is not initialised;
 *         FSW_ERR_NULL when a pointer is NULL (nothing written). */
fsw_status_t fsw_igrf_track(fsw_igrf_state_t *s, const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s,
                            fsw_time_ms_t t_ms, fsw_vec3_t *b_eci_T);

/** @brief fsw_igrf_track at the orbit frame's position, turned into that frame:
 * b_orb = A_orb_eci b_eci (the EKF's model field). Errors as fsw_igrf_track,
 * *b_orb_T = (0, 0, 0).
 * @param[in,out] s          the state, initialised by fsw_igrf_init.
 * @param[in]     orbit      the orbital frame (its r_eci_m and A_orb_eci).
 * @param[in]     v_eci_m_s  ECI velocity [m/s] of the same fix.
 * @param[in]     t_ms       mission time [ms].
 * @param[out]    b_orb_T    the field [T], orbital axes; caller-owned.
 * @return as fsw_igrf_track. */
fsw_status_t fsw_igrf_track_orb(fsw_igrf_state_t *s, const fsw_orbit_frame_t *orbit, const fsw_vec3_t *v_eci_m_s,
                                fsw_time_ms_t t_ms, fsw_vec3_t *b_orb_T);

/** @brief The two-body position after tau_s seconds from (r, v), by the Lagrange
 * f, g series to tau^4 (used by fsw_igrf_track for the end of a segment).
 * @param[in]  r_eci_m    ECI position [m], as for fsw_igrf_track.
 * @param[in]  v_eci_m_s  ECI velocity [m/s], as for fsw_igrf_track.
 * @param[in]  tau_s      time ahead [s], in [0, FSW_IGRF_INTERVAL_MS_MAX / 1000].
 * @param[out] r_out_m    the predicted position [m]; r on FSW_ERR_INPUT; caller-owned.
 * @return FSW_OK; FSW_ERR_INPUT (*r_out = r) for inputs out of range; FSW_ERR_NULL
 *         when a pointer is NULL (nothing written). */
fsw_status_t fsw_igrf_predict(const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s, fsw_real_t tau_s,
                              fsw_vec3_t *r_out_m);

/* The onboard IGRF's keys (igrf_*). */
extern const fsw_param_table_t fsw_igrf_params;

#endif /* FSW_IGRF_H */
