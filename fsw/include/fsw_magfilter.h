/* Magnetometer filter: calibration, validation, first-order low-pass and the
 * time derivative of B for B-dot.
 *
 *   b_cal  = scale (b_raw - bias)                       [T, body axes]
 *   reject  non-finite, |b_cal| outside [b_min_T, b_max_T], or a jump
 *           |b_cal - b_prev| > spin_max_rad_s dt max(|b|) + 6 noise_T
 *   b_filt <- b_filt + a (b_cal - b_filt),  a = dt / (tau_s + dt)
 *   dB/dt   = (b_filt_k - b_filt_{k-1}) / dt, valid only for two consecutive
 *             accepted samples no more than gap_max_s apart.
 *
 * dt is the time between accepted samples, from the caller's integer mission
 * time (a span, so it is exact in float at any mission time), and the filter
 * stays correct when samples arrive irregularly. */
#ifndef FSW_MAGFILTER_H
#define FSW_MAGFILTER_H

#include "fsw_types.h"
#include "fsw_param.h"
#include "fsw_time.h"
#include "fsw_fix.h"

typedef struct {
    fsw_vec3_t bias_T;          /* subtracted first (hard iron + sensor offset) */
    fsw_mat3_t scale;           /* scale factor and misalignment (soft iron), applied after the bias */
    fsw_real_t b_min_T;         /* plausible |B| range: LEO field is 20..60 uT */
    fsw_real_t b_max_T;
    fsw_real_t tau_s;           /* low-pass time constant; 0 = no filtering */
    fsw_real_t gap_max_s;       /* longer gap between accepted samples resets dB/dt */
    fsw_real_t spin_max_rad_s;  /* jump test: largest body rate we believe; 0 disables the jump test */
    fsw_real_t noise_T;         /* 1-sigma sensor noise, widens the jump test */
    uint32_t spike_max_rejects; /* after this many consecutive jump rejections, accept and restart */
} fsw_magfilter_config_t;

typedef struct {
    fsw_time_ms_t t_ms;         /* sample time (mission time) */
    fsw_vec3_t b_raw_T;         /* raw reading, body axes */
} fsw_magfilter_in_t;

typedef struct {
    fsw_vec3_t b_cal_T;         /* calibrated last accepted sample (unfiltered: for the EKF) */
    fsw_vec3_t b_filt_T;        /* low-passed field (for the controllers) */
    fsw_vec3_t dbdt_T_s;        /* derivative of b_filt; zero when not valid */
    bool b_valid;               /* this sample was accepted */
    bool dbdt_valid;
    uint32_t faults;            /* FSW_FAULT_MAG_INVALID when this sample was rejected */
} fsw_magfilter_out_t;

/* The fixed-point step's configuration (set by init in every build) and its
 * history (docs/fixed-point.md): Q40 field, Q28 calibration, integer ms. */
typedef struct {
    bool ok;                    /* the configuration fits the formats */
    fsw_qvec3_t bias;
    fsw_q_t scale[3][3];
    uint64_t b_min2, b_max2;    /* squared |B| bounds, Q80 */
    uint32_t tau_ms, gap_max_ms;
    fsw_q_t spin_per_ms;        /* spin_max_rad_s / 1000, Q40 */
    fsw_q_t noise6;             /* JUMP_NOISE_SIGMAS noise_T, Q40 */
    fsw_qvec3_t b_cal_ref, b_filt, dbdt;
    uint32_t n_ref;             /* |b_cal_ref|, Q40 */
    uint32_t coef_dt_ms;        /* the dt the two coefficients are for; 0: none yet */
    fsw_q_t a;                  /* dt / (tau + dt), Q30 */
    uint32_t inv_dt;            /* 1000 / dt_ms [1/s] in Q(inv_sh), normalised to [2^29, 2^30) */
    int inv_sh;
} fsw_magfilter_q_t;

/* The fixed-point build accepts only what its formats hold: |bias| and
 * b_max below FSW_MAGFILTER_Q_B_MAX_T, |scale| entries below 8, gap_max
 * <= 60 s, spin_max < 1.9 rad/s, tau < 4.29e6 s. */
#define FSW_MAGFILTER_Q_B_MAX_T FSW_C(1.95e-3) /* below FSW_Q_FIELD_RANGE */
#define FSW_MAGFILTER_Q_GAP_MAX_MS 60000u

typedef struct {
    fsw_magfilter_config_t cfg;
    fsw_magfilter_q_t q;
    bool have_ref;              /* last accepted sample is a usable reference (jump test, low-pass state) */
    bool chain;                 /* the previous sample was accepted: the next accepted one yields dB/dt */
    fsw_time_ms_t t_ref_ms;     /* time of the last accepted sample */
    fsw_vec3_t b_cal_ref_T;     /* last accepted calibrated sample */
    fsw_vec3_t b_filt_T;
    fsw_vec3_t dbdt_T_s;
    uint32_t spike_count;       /* consecutive jump rejections */
    uint32_t magic;             /* set by init: step refuses an uninitialised state */
} fsw_magfilter_state_t;

/** @brief Identity calibration, |B| in [5, 80] uT, tau 2 s, gap 5 s, spin 0.5 rad/s,
 * noise 300 nT (Table 1), 3 consecutive spikes.
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_magfilter_config_default(fsw_magfilter_config_t *cfg);
/** @brief FSW_OK or FSW_ERR_CONFIG (non-finite, b_min <= 0, b_max <= b_min, tau < 0,
 * gap <= 0, spin < 0, noise < 0, singular or non-finite scale).
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a rule above; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_magfilter_config_check(const fsw_magfilter_config_t *cfg);
/** @brief Initialises the filter with an empty history (fsw_magfilter_reset).
 * @param[out] s    the state, caller-owned; holds a copy of cfg and its fixed-point form.
 * @param[in]  cfg  the config, checked with fsw_magfilter_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s marked uninitialised) when cfg fails its
 *         check or, in the -DFSW_FIXED build, does not fit the fixed-point
 *         formats; FSW_ERR_NULL when s or cfg is NULL (nothing written). */
fsw_status_t fsw_magfilter_init(fsw_magfilter_state_t *s, const fsw_magfilter_config_t *cfg);
/** @brief Forget the history (next accepted sample re-seeds the low-pass). The
 * cycle calls this when the magnetometer goes stale.
 * @param[in,out] s  the state; its configuration is kept.
 * @return FSW_OK; FSW_ERR_NULL when s is NULL. */
fsw_status_t fsw_magfilter_reset(fsw_magfilter_state_t *s);
/** @brief Process one new sample.
 * @param[in,out] s    the state, initialised by fsw_magfilter_init.
 * @param[in]     in   the sample: mission time [ms] and raw body-axis field [T].
 * @param[out]    out  calibrated and filtered field [T], dB/dt [T/s], validity and faults.
 * @return FSW_OK when accepted (dB/dt may still be not valid: see out->dbdt_valid).
 *         FSW_ERR_INPUT when rejected (non-finite, out of range, jump, or t_ms not
 *         after the last accepted sample): b_valid and dbdt_valid false, dbdt zero,
 *         b_cal/b_filt hold the last accepted values (zero if none), and the next
 *         accepted sample cannot yield dB/dt (two consecutive accepted samples are
 *         needed). FSW_ERR_NULL: nothing written. FSW_ERR_CONFIG: state not
 *         initialised, out zeroed and not valid. */
fsw_status_t fsw_magfilter_step(fsw_magfilter_state_t *s, const fsw_magfilter_in_t *in,
                                fsw_magfilter_out_t *out);
/** @brief The same step in fixed point (docs/fixed-point.md), same contract; what
 * fsw_magfilter_step runs in the -DFSW_FIXED build. FSW_ERR_CONFIG (as
 * uninitialised) when the configuration does not fit the formats; raw axes
 * beyond +-1.95 mT are rejected as out of range.
 * @param[in,out] s    the state, initialised by fsw_magfilter_init.
 * @param[in]     in   as for fsw_magfilter_step.
 * @param[out]    out  as for fsw_magfilter_step.
 * @return as fsw_magfilter_step. */
fsw_status_t fsw_magfilter_step_fix(fsw_magfilter_state_t *s, const fsw_magfilter_in_t *in,
                                    fsw_magfilter_out_t *out);
/** @brief Fills s->q from s->cfg (init calls it); false when it does not fit.
 * @param[in,out] s  the state, its cfg set, not NULL (not checked); s->q is written.
 * @return true when every member fits its fixed-point format (s->q.ok). */
bool fsw_magfilter_q_config(fsw_magfilter_state_t *s);

/* The magnetometer filter's keys (mag_*). */
extern const fsw_param_table_t fsw_magfilter_params;

#endif /* FSW_MAGFILTER_H */
