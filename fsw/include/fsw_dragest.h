/* Drag authority from the satellite's own orbital energy (guidance gain_learn = 2).
 *
 * The guidance's differential authority is u_max = Ca rho A V^2 / (2 m) with an
 * assumed density (1e-11 kg/m^3); the real one is x0.3..x3 off over the solar
 * cycle. Closing the loop on the relative drift to learn it is biased (the
 * attitude lags the commands, docs/fsw-guidance.md); the satellite's own orbit
 * is not: in a two-body + J2 field the specific energy
 *     E = v^2/2 - mu/r + mu J2 R^2 P2(z/r) / r^3
 * is conserved but for drag, whose power per unit mass is
 *     dE/dt = -(1/2) Ca rho A(alpha) |v_rel| (v . v_rel) / m,  v_rel = v - w_E x r
 * (co-rotating atmosphere). With W the same power integrated with the assumed
 * density, k = -dE / dW over a window of GNSS fixes is the ratio of the true
 * to the assumed density x drag law: an open-loop measurement whatever the
 * relative motion does. Windows of 60 s buckets up to one orbital period
 * (the density's day/night variation averaged out), at least min_window_s;
 * a gap in the fixes or an invalid attitude restarts the window.
 *
 * Units: SI; mission time in ms. */
#ifndef FSW_DRAGEST_H
#define FSW_DRAGEST_H

#include "fsw_types.h"
#include "fsw_time.h"

/* Earth's J2 [-] (EGM96, the plant's sim/constants.py J2_EARTH). */
#define FSW_J2_EARTH_VALUE 1.08262668e-3

#define FSW_DRAGEST_BUCKET_MS 60000u
#define FSW_DRAGEST_BUCKETS 128

typedef struct {
    fsw_real_t rho_kg_m3;      /* assumed density (the guidance's) */
    fsw_real_t Ca;             /* drag coefficient */
    fsw_real_t mass_kg;
    fsw_real_t area_cos_m2;    /* A(alpha) = area_cos |cos alpha| + area_sin sin alpha */
    fsw_real_t area_sin_m2;
    fsw_real_t k_min, k_max;   /* bounds of the estimate */
    fsw_real_t min_window_s;   /* shortest window that gives an estimate (1200 s) */
    fsw_real_t fix_gap_max_s;  /* longer between fixes: the window restarts (10 s) */
} fsw_dragest_config_t;

typedef struct {
    fsw_time_ms_t t_ms;        /* mission time */
    bool fix_new;              /* a new, validated GNSS fix this cycle */
    fsw_vec3_t r_eci_m, v_eci_m_s;
    bool att_valid;            /* the attitude estimate is usable (alpha below) */
    fsw_real_t alpha_rad;      /* angle of the long axis to the flow, [0, pi/2] */
    fsw_real_t period_s;       /* orbital period (window length) */
} fsw_dragest_in_t;

typedef struct {
    fsw_real_t k;              /* true / assumed authority, clamped to [k_min, k_max]; 1 until valid */
    bool valid;                /* k is from a window of at least min_window_s */
    fsw_real_t window_s;       /* length of the window k is from */
    uint32_t updates;          /* estimates so far */
    uint32_t faults;           /* FSW_FAULT_GNSS_INVALID for a fix refused here, FSW_FAULT_ATT_INVALID for an alpha outside [0, pi/2] */
} fsw_dragest_out_t;

typedef struct {
    fsw_dragest_config_t cfg;
    bool have_fix;
    fsw_time_ms_t t_fix_ms;    /* time of the last fix used */
    fsw_real_t e0;             /* energy of the window's first fix (sums are kept relative to it) */
    fsw_real_t w;              /* modelled dissipation since the window's first fix [J/kg] */
    fsw_real_t p_last;         /* modelled power at the last fix [W/kg] */
    fsw_time_ms_t bucket_k;    /* t_ms / bucket of the bucket being filled */
    fsw_real_t cur_e, cur_w;   /* sums over the bucket being filled */
    uint16_t cur_n;
    uint16_t head, filled;
    fsw_real_t ring_e[FSW_DRAGEST_BUCKETS];   /* bucket means of E - e0 and of W */
    fsw_real_t ring_w[FSW_DRAGEST_BUCKETS];
    uint32_t ring_k[FSW_DRAGEST_BUCKETS];   /* bucket index, low 32 bits (differences wrap correctly) */
    fsw_real_t k;
    bool valid;
    fsw_real_t window_s;
    uint32_t updates;
    uint32_t magic;
} fsw_dragest_state_t;

/** @brief Defaults: rho 1e-11, Ca 2, m 3 kg, the rolling 3U's areas 0.01 / 0.0433 m^2, k in [0.2, 5],
 * window from 1200 s, fix gap 10 s.
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_dragest_config_default(fsw_dragest_config_t *cfg);

/** @brief Checks every member's range (areas > 0 for the side, >= 0 for the end).
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a member out of range or NaN; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_dragest_config_check(const fsw_dragest_config_t *cfg);

/** @brief Checks cfg, copies it and starts with no window (k = 1, not valid).
 * @param[out] s    the state, caller-owned.
 * @param[in]  cfg  the configuration (copied).
 * @return FSW_OK; FSW_ERR_CONFIG (state left unusable) for a bad cfg; FSW_ERR_NULL for NULL. */
fsw_status_t fsw_dragest_init(fsw_dragest_state_t *s, const fsw_dragest_config_t *cfg);

/** @brief One cycle: on a new fix, its energy and the modelled power enter the window; on a bucket
 * boundary, k is re-estimated from the oldest bucket of the window (at most one period back).
 * A fix with a non-finite or implausible state (|r| outside 6e6..5e7 m, |v| outside 1e3..2e4 m/s:
 * FSW_FAULT_GNSS_INVALID), an alpha outside [0, pi/2] or NaN with att_valid (FSW_FAULT_ATT_INVALID),
 * an invalid attitude or a gap beyond fix_gap_max_s restarts the window; k keeps its last value.
 * @param[in,out] s    the state (initialised).
 * @param[in]     in   this cycle's inputs.
 * @param[out]    out  the estimate (k = 1, valid false, FSW_FAULT_CONFIG when s is not initialised).
 * @return FSW_OK; FSW_ERR_CONFIG when s is not initialised; FSW_ERR_NULL for NULL. */
fsw_status_t fsw_dragest_step(fsw_dragest_state_t *s, const fsw_dragest_in_t *in, fsw_dragest_out_t *out);

/** @brief Specific orbital energy in a two-body + J2 field.
 * @param[in]  r_eci_m    position, ECI (z the Earth's axis) [m].
 * @param[in]  v_eci_m_s  velocity, ECI [m/s].
 * @param[out] e_J_kg     E [J/kg] (0 when false is returned).
 * @return true; false for a non-finite state or a zero position. */
bool fsw_dragest_energy(const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s, fsw_real_t *e_J_kg);

#endif /* FSW_DRAGEST_H */
