/* Mode manager: DETUMBLE -> ACQUIRE -> FORMATION, with hysteresis, dwell
 * times and safe fallbacks.
 *
 * Two layers:
 *  - the nominal mode, which only advances on sustained good conditions:
 *      DETUMBLE  -> ACQUIRE    |Omega| < rate_acq_enter for acq_dwell_s
 *      ACQUIRE   -> FORMATION  attitude error < err_form_enter for form_dwell_s
 *      FORMATION -> ACQUIRE    attitude error > err_form_exit for form_exit_dwell_s
 *      ACQUIRE/FORMATION -> DETUMBLE  |Omega| > rate_detumble_enter for detumble_dwell_s
 *    Timers only run while the attitude is valid; any dwell restarts when its
 *    condition breaks.
 *  - the effective mode, what actually runs this cycle:
 *      no valid B                    -> SAFE (zero dipole; no torque possible)
 *      no valid attitude, dB/dt valid -> DETUMBLE (B-dot needs no attitude)
 *      no valid attitude, no dB/dt    -> SAFE
 *      nominal DETUMBLE, no dB/dt      -> SAFE
 *      otherwise                     -> the nominal mode
 *    A fault (effective != nominal) lasting fault_reset_s sends the nominal
 *    mode back to DETUMBLE: after a long outage the rates are unknown. */
#ifndef FSW_MODES_H
#define FSW_MODES_H

#include "fsw_types.h"
#include "fsw_param.h"
#include "fsw_time.h"
#include "fsw_fix.h"

/* The modes; carried as uint8_t in the state and in the cycle's output. */
typedef enum {
    FSW_MODE_SAFE = 0,        /* zero dipole: input fault with no usable fallback */
    FSW_MODE_DETUMBLE = 1,    /* B-dot */
    FSW_MODE_ACQUIRE = 2,     /* PD to the acquisition attitude */
    FSW_MODE_FORMATION = 3    /* PD to the guidance target attitude */
} fsw_mode_t;

typedef struct {
    fsw_real_t rate_acq_enter_rad_s;      /* 0.5 deg/s */
    fsw_real_t rate_detumble_enter_rad_s; /* 1.5 deg/s */
    fsw_real_t acq_dwell_s;               /* 60 */
    fsw_real_t detumble_dwell_s;          /* 10 */
    fsw_real_t err_form_enter_rad;        /* 15 deg */
    fsw_real_t err_form_exit_rad;         /* 120 deg */
    fsw_real_t form_dwell_s;              /* 120 */
    fsw_real_t form_exit_dwell_s;         /* 10800 (two orbits) */
    fsw_real_t fault_reset_s;             /* 300 */
} fsw_modes_config_t;

/* Longest dwell or reset time accepted (its milliseconds must fit a uint32_t). */
#define FSW_MODES_TIME_MAX_S FSW_C(1e6)

typedef struct {
    uint32_t dt_ms;            /* mission time since the previous step */
    bool b_valid;
    bool dbdt_valid;
    bool att_valid;
    fsw_real_t rate_norm_rad_s; /* |Omega - Omega_ref|: the rate of the attitude in use relative to the
                                 * motion the controllers hold (the cycle's motion reference; rest = 0) */
    fsw_real_t att_err_rad;     /* error to the target of the current nominal mode */
} fsw_modes_in_t;

typedef struct {
    uint8_t mode;              /* effective fsw_mode_t */
    uint8_t nominal;           /* nominal fsw_mode_t */
    bool changed;              /* nominal mode changed this step */
} fsw_modes_out_t;

/* Timers count integer milliseconds of mission time (a float timer adding
 * 10 ms steps drifts by percent past a few hours); the dwells are the config's
 * seconds rounded to the millisecond at init. */
/* The thresholds of the fixed-point step, Q24 rad/s and rad (set by init). */
typedef struct {
    fsw_q_t rate_acq_enter, rate_detumble_enter, err_form_enter, err_form_exit;
} fsw_modes_q_t;

typedef struct {
    fsw_modes_config_t cfg;
    fsw_modes_q_t q;
    uint32_t acq_dwell_ms, detumble_dwell_ms, form_dwell_ms, form_exit_dwell_ms, fault_reset_ms;
    uint8_t nominal;
    uint32_t t_cond_ms;        /* time the current advance condition has held */
    uint32_t t_rate_ms;        /* time the rate has exceeded rate_detumble_enter */
    uint32_t t_fault_ms;       /* time in an input-fault fallback */
    uint32_t magic;
} fsw_modes_state_t;

/** @brief Fills the defaults (the values in the comments of fsw_modes_config_t).
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_modes_config_default(fsw_modes_config_t *cfg);
/** @brief Everything finite and >= 0, times <= FSW_MODES_TIME_MAX_S; rate_acq_enter <
 * rate_detumble_enter and err_form_enter < err_form_exit (the hysteresis),
 * error thresholds <= pi.
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG when a rule above fails; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_modes_config_check(const fsw_modes_config_t *cfg);
/** @brief Starts in nominal DETUMBLE (after separation rates are unknown).
 * @param[out] s    the state, caller-owned; holds a copy of cfg, the dwells in ms,
 *                  zero timers and the Q24 thresholds.
 * @param[in]  cfg  the config, checked with fsw_modes_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s marked uninitialised) when cfg fails its
 *         check; FSW_ERR_NULL when s or cfg is NULL (nothing written). */
fsw_status_t fsw_modes_init(fsw_modes_state_t *s, const fsw_modes_config_t *cfg);
/** @brief One step of the mode manager: timers advance by in->dt_ms, then the
 * nominal and the effective mode are decided (file comment).
 * @param[in,out] s    the state, initialised by fsw_modes_init.
 * @param[in]     in   this step's validity flags, rate [rad/s], error [rad], dt_ms.
 * @param[out]    out  effective and nominal mode, and whether the nominal changed.
 * @return FSW_OK; FSW_ERR_INPUT when, with B and attitude valid, rate or error is
 *         not finite or negative (treated as a condition not met): the mode never advances on bad numbers;
 *         FSW_ERR_CONFIG when not initialised (mode and nominal SAFE);
 *         FSW_ERR_NULL when a pointer is NULL (nothing written). */
fsw_status_t fsw_modes_step(fsw_modes_state_t *s, const fsw_modes_in_t *in, fsw_modes_out_t *out);
/** @brief The same step with the rate and error tests in Q24 (docs/fixed-point.md);
 * what fsw_modes_step runs in the -DFSW_FIXED build.
 * @param[in,out] s    the state, initialised by fsw_modes_init.
 * @param[in]     in   as for fsw_modes_step.
 * @param[out]    out  as for fsw_modes_step.
 * @return as fsw_modes_step. */
fsw_status_t fsw_modes_step_fix(fsw_modes_state_t *s, const fsw_modes_in_t *in, fsw_modes_out_t *out);

/* The mode manager's keys (mode_*). */
extern const fsw_param_table_t fsw_modes_params;

#endif /* FSW_MODES_H */
