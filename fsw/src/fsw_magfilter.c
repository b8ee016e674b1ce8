/* Magnetometer filter; the maths is stated in fsw_magfilter.h. */
#include "fsw_magfilter.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define MAGFILTER_MAGIC 0x4d414746u /* "MAGF" */

/* A calibration matrix that changes volumes by more than this is not a
 * calibration; it is a configuration error. */
#define SCALE_DET_MIN FSW_C(1e-3)
#define SCALE_DET_MAX FSW_C(1e3)

/* Noise allowance of the jump test: the difference of two samples has a norm
 * of about sqrt(6) noise_T; 6 noise_T is exceeded by noise alone with
 * probability ~4e-4 (chi-square, 3 dof, at 18), and in practice never, since
 * the spin term spin_max * dt * |B| (15 uT at 1 s, 30 uT) dominates. */
#define JUMP_NOISE_SIGMAS FSW_C(6.0)

static fsw_vec3_t zero3(void)
{
    return fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
}

static fsw_real_t det3(const fsw_mat3_t *a)
{
    return a->m[0][0] * (a->m[1][1] * a->m[2][2] - a->m[1][2] * a->m[2][1])
         - a->m[0][1] * (a->m[1][0] * a->m[2][2] - a->m[1][2] * a->m[2][0])
         + a->m[0][2] * (a->m[1][0] * a->m[2][1] - a->m[1][1] * a->m[2][0]);
}

fsw_status_t fsw_magfilter_config_default(fsw_magfilter_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->bias_T = zero3();
    cfg->scale = fsw_mat3_identity();
    cfg->b_min_T = FSW_C(5e-6);
    cfg->b_max_T = FSW_C(80e-6);
    cfg->tau_s = FSW_C(2.0);
    cfg->gap_max_s = FSW_C(5.0);
    cfg->spin_max_rad_s = FSW_C(0.5);
    cfg->noise_T = FSW_C(300e-9);
    cfg->spike_max_rejects = 3u;
    return FSW_OK;
}

fsw_status_t fsw_magfilter_config_check(const fsw_magfilter_config_t *cfg)
{
    int i, j;
    fsw_real_t det;
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (!fsw_vec3_isfinite(&cfg->bias_T)) {
        return FSW_ERR_CONFIG;
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            if (!fsw_isfinite(cfg->scale.m[i][j])) {
                return FSW_ERR_CONFIG;
            }
        }
    }
    det = fsw_fabs(det3(&cfg->scale));
    if (!(det >= SCALE_DET_MIN && det <= SCALE_DET_MAX)) {
        return FSW_ERR_CONFIG;
    }
    /* Written as !(ok) so that NaN fails every test. */
    if (!(cfg->b_min_T > FSW_C(0.0) && cfg->b_max_T > cfg->b_min_T && fsw_isfinite(cfg->b_max_T))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->tau_s >= FSW_C(0.0) && fsw_isfinite(cfg->tau_s))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->gap_max_s > FSW_C(0.0) && fsw_isfinite(cfg->gap_max_s))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->spin_max_rad_s >= FSW_C(0.0) && fsw_isfinite(cfg->spin_max_rad_s))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->noise_T >= FSW_C(0.0) && fsw_isfinite(cfg->noise_T))) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_magfilter_init(fsw_magfilter_state_t *s, const fsw_magfilter_config_t *cfg)
{
    fsw_status_t st;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_magfilter_config_check(cfg);
    if (st != FSW_OK) {
        s->magic = 0u;
        return st;
    }
    s->cfg = *cfg;
    s->b_cal_ref_T = zero3();
    s->b_filt_T = zero3();
    s->magic = MAGFILTER_MAGIC;
#ifdef FSW_FIXED
    if (!fsw_magfilter_q_config(s)) {
        s->magic = 0u;
        return FSW_ERR_CONFIG;
    }
#else
    (void)fsw_magfilter_q_config(s);
#endif
    return fsw_magfilter_reset(s);
}

fsw_status_t fsw_magfilter_reset(fsw_magfilter_state_t *s)
{
    if (s == 0) {
        return FSW_ERR_NULL;
    }
    s->have_ref = false;
    s->chain = false;
    s->t_ref_ms = 0u;
    s->dbdt_T_s = zero3();
    s->spike_count = 0u;
    s->q.dbdt.v[0] = s->q.dbdt.v[1] = s->q.dbdt.v[2] = 0;
    return FSW_OK;
}

/* A state that init did not accept: no field, the fault, FSW_ERR_CONFIG. */
static fsw_status_t unconfigured(fsw_magfilter_out_t *out)
{
    out->b_cal_T = zero3();
    out->b_filt_T = zero3();
    out->dbdt_T_s = zero3();
    out->b_valid = false;
    out->dbdt_valid = false;
    out->faults = FSW_FAULT_MAG_INVALID;
    return FSW_ERR_CONFIG;
}

static fsw_status_t reject(fsw_magfilter_state_t *s, fsw_magfilter_out_t *out)
{
    s->chain = false;
    s->dbdt_T_s = zero3();
    out->b_cal_T = s->b_cal_ref_T;
    out->b_filt_T = s->b_filt_T;
    out->dbdt_T_s = zero3();
    out->b_valid = false;
    out->dbdt_valid = false;
    out->faults = FSW_FAULT_MAG_INVALID;
    return FSW_ERR_INPUT;
}

fsw_status_t fsw_magfilter_step(fsw_magfilter_state_t *s, const fsw_magfilter_in_t *in,
                                fsw_magfilter_out_t *out)
{
    const fsw_magfilter_config_t *c;
    fsw_vec3_t d, b_cal;
    fsw_real_t n, dt = FSW_C(0.0);
    bool continue_ref;

#ifdef FSW_FIXED
    return fsw_magfilter_step_fix(s, in, out);
#endif
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != MAGFILTER_MAGIC) {
        return unconfigured(out);
    }
    c = &s->cfg;

    if (!fsw_vec3_isfinite(&in->b_raw_T)) {
        return reject(s, out);
    }
    d = fsw_vec3_sub(&in->b_raw_T, &c->bias_T);
    b_cal = fsw_mat3_mul_vec(&c->scale, &d);
    n = fsw_vec3_norm(&b_cal);
    /* A raw value near FLT_MAX can overflow in the calibration. */
    if (!fsw_isfinite(n) || n < c->b_min_T || n > c->b_max_T) {
        return reject(s, out);
    }

    continue_ref = false;
    if (s->have_ref) {
        if (in->t_ms <= s->t_ref_ms) {
            /* Time went backwards or a duplicate: dB/dt would divide by zero. */
            return reject(s, out);
        }
        dt = fsw_time_span_s(in->t_ms - s->t_ref_ms);
        continue_ref = (dt <= c->gap_max_s);
    }

    if (continue_ref && c->spin_max_rad_s > FSW_C(0.0)) {
        /* Chord of a vector of length |b| turned by w dt is 2|b|sin(w dt/2) <= w dt |b|. */
        const fsw_vec3_t jump = fsw_vec3_sub(&b_cal, &s->b_cal_ref_T);
        const fsw_real_t bref = fsw_vec3_norm(&s->b_cal_ref_T);
        const fsw_real_t bmax = (n > bref) ? n : bref;
        const fsw_real_t limit = c->spin_max_rad_s * dt * bmax + JUMP_NOISE_SIGMAS * c->noise_T;
        if (fsw_vec3_norm(&jump) > limit) {
            ++s->spike_count;
            if (s->spike_count >= c->spike_max_rejects) {
                /* The "spike" persists: believe the sensor and start over. */
                s->have_ref = false;
                s->spike_count = 0u;
            }
            return reject(s, out);
        }
    }
    s->spike_count = 0u;

    if (!continue_ref) {
        /* First sample or after a gap: re-seed rather than low-pass from a stale state. */
        s->b_filt_T = b_cal;
        s->dbdt_T_s = zero3();
        out->dbdt_valid = false;
    } else {
        const fsw_real_t a = dt / (c->tau_s + dt);
        const fsw_vec3_t prev = s->b_filt_T;
        fsw_vec3_t step = fsw_vec3_sub(&b_cal, &prev);
        step = fsw_vec3_scale(&step, a);
        s->b_filt_T = fsw_vec3_add(&prev, &step);
        if (s->chain) {
            const fsw_vec3_t db = fsw_vec3_sub(&s->b_filt_T, &prev);
            s->dbdt_T_s = fsw_vec3_scale(&db, FSW_C(1.0) / dt);
            out->dbdt_valid = fsw_vec3_isfinite(&s->dbdt_T_s);
            if (!out->dbdt_valid) {
                s->dbdt_T_s = zero3();
            }
        } else {
            s->dbdt_T_s = zero3();
            out->dbdt_valid = false;
        }
    }
    s->have_ref = true;
    s->chain = true;
    s->t_ref_ms = in->t_ms;
    s->b_cal_ref_T = b_cal;

    out->b_cal_T = b_cal;
    out->b_filt_T = s->b_filt_T;
    out->dbdt_T_s = s->dbdt_T_s;
    out->b_valid = true;
    out->faults = 0u;
    return FSW_OK;
}

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_magfilter_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_R("mag_bias_x_T", fsw_magfilter_config_t, bias_T.v[0], -1e-3, 1e-3),
    FSW_PARAM_R("mag_bias_y_T", fsw_magfilter_config_t, bias_T.v[1], -1e-3, 1e-3),
    FSW_PARAM_R("mag_bias_z_T", fsw_magfilter_config_t, bias_T.v[2], -1e-3, 1e-3),
    FSW_PARAM_R("mag_scale_xx", fsw_magfilter_config_t, scale.m[0][0], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_xy", fsw_magfilter_config_t, scale.m[0][1], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_xz", fsw_magfilter_config_t, scale.m[0][2], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_yx", fsw_magfilter_config_t, scale.m[1][0], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_yy", fsw_magfilter_config_t, scale.m[1][1], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_yz", fsw_magfilter_config_t, scale.m[1][2], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_zx", fsw_magfilter_config_t, scale.m[2][0], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_zy", fsw_magfilter_config_t, scale.m[2][1], -10.0, 10.0),
    FSW_PARAM_R("mag_scale_zz", fsw_magfilter_config_t, scale.m[2][2], -10.0, 10.0),
    FSW_PARAM_R("mag_b_min_T", fsw_magfilter_config_t, b_min_T, 1e-7, 1e-3),
    FSW_PARAM_R("mag_b_max_T", fsw_magfilter_config_t, b_max_T, 1e-7, 1e-3),
    FSW_PARAM_R("mag_tau_s", fsw_magfilter_config_t, tau_s, 0.0, 1000.0),
    FSW_PARAM_R("mag_gap_max_s", fsw_magfilter_config_t, gap_max_s, 1e-3, 1e4),
    FSW_PARAM_R("mag_spin_max_rad_s", fsw_magfilter_config_t, spin_max_rad_s, 0.0, 10.0),
    FSW_PARAM_R("mag_noise_T", fsw_magfilter_config_t, noise_T, 0.0, 1e-4),
    FSW_PARAM_U32("mag_spike_max_rejects", fsw_magfilter_config_t, spike_max_rejects, 1.0, 1000.0)
};

const fsw_param_table_t fsw_magfilter_params = FSW_PARAM_TABLE(PARAMS);

/* ---- Fixed point (fsw_fix.h, docs/fixed-point.md) ------------------------ */

bool fsw_magfilter_q_config(fsw_magfilter_state_t *s)
{
    const fsw_magfilter_config_t *c = &s->cfg;
    fsw_magfilter_q_t *q = &s->q;
    fsw_q_t bmin, bmax;
    int i, j;
    bool ok = fsw_qvec3_from_real(&c->bias_T, FSW_Q_FIELD, &q->bias) == FSW_OK;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            ok = ok && fsw_q_from_real(c->scale.m[i][j], FSW_Q_CAL, &q->scale[i][j]) == FSW_OK;
        }
    }
    ok = ok && c->b_max_T <= FSW_MAGFILTER_Q_B_MAX_T
        && fsw_q_from_real(c->b_min_T, FSW_Q_FIELD, &bmin) == FSW_OK
        && fsw_q_from_real(c->b_max_T, FSW_Q_FIELD, &bmax) == FSW_OK
        && fsw_time_ms_of_s(c->tau_s, &q->tau_ms) == FSW_OK
        && fsw_time_ms_of_s(c->gap_max_s, &q->gap_max_ms) == FSW_OK
        && q->gap_max_ms <= FSW_MAGFILTER_Q_GAP_MAX_MS
        && fsw_q_from_real(c->spin_max_rad_s * FSW_C(1e-3), FSW_Q_FIELD, &q->spin_per_ms) == FSW_OK
        && fsw_q_from_real(JUMP_NOISE_SIGMAS * c->noise_T, FSW_Q_FIELD, &q->noise6) == FSW_OK
        && q->tau_ms <= UINT32_MAX - FSW_MAGFILTER_Q_GAP_MAX_MS;
    if (ok) {
        q->b_min2 = (uint64_t)((int64_t)bmin * bmin);
        q->b_max2 = (uint64_t)((int64_t)bmax * bmax);
    }
    for (i = 0; i < 3; ++i) {
        q->b_cal_ref.v[i] = 0;
        q->b_filt.v[i] = 0;
        q->dbdt.v[i] = 0;
    }
    q->n_ref = 0u;
    q->coef_dt_ms = 0u;
    q->a = 0;
    q->inv_dt = 0u;
    q->inv_sh = 1;
    q->ok = ok;
    return ok;
}

static fsw_status_t reject_fix(fsw_magfilter_state_t *s, fsw_magfilter_out_t *out)
{
    s->chain = false;
    s->q.dbdt.v[0] = s->q.dbdt.v[1] = s->q.dbdt.v[2] = 0;
    out->b_cal_T = fsw_qvec3_to_real(&s->q.b_cal_ref, FSW_Q_FIELD);
    out->b_filt_T = fsw_qvec3_to_real(&s->q.b_filt, FSW_Q_FIELD);
    out->dbdt_T_s = zero3();
    out->b_valid = false;
    out->dbdt_valid = false;
    out->faults = FSW_FAULT_MAG_INVALID;
    return FSW_ERR_INPUT;
}

/* b_cal = scale (raw - bias); false when a component leaves Q40 (then |b_cal|
 * is above any accepted b_max). |d| < 2^31, |scale| < 2^31: each product
 * < 2^62, each term after the shift < 2^34, the sum < 2^36. */
static bool calibrate_fix(const fsw_magfilter_q_t *q, const fsw_qvec3_t *raw, fsw_qvec3_t *b_cal)
{
    fsw_qvec3_t d;
    int i, j;
    for (i = 0; i < 3; ++i) {
        d.v[i] = fsw_q_sub(raw->v[i], q->bias.v[i]);
    }
    for (i = 0; i < 3; ++i) {
        int64_t acc = 0;
        for (j = 0; j < 3; ++j) {
            acc += fsw_q_mul(q->scale[i][j], d.v[j], FSW_Q_CAL);
        }
        if (acc > (int64_t)FSW_Q_MAX || acc < (int64_t)FSW_Q_MIN) {
            return false;
        }
        b_cal->v[i] = (fsw_q_t)acc;
    }
    return true;
}

/* The jump test of the float step with |B| from the 2^-15 square root: true
 * when the jump is beyond the limit. Both fields are below 2^31 (b_max), so
 * a jump component is below 2^32; halved, its squared norm fits 64 unsigned
 * bits and is compared with the halved limit (2 pT resolution). */
static bool jump_fix(const fsw_magfilter_q_t *q, const fsw_qvec3_t *b_cal, uint32_t n, uint32_t dt_ms)
{
    fsw_qvec3_t half;
    const uint32_t bmax = (n > q->n_ref) ? n : q->n_ref;
    /* dt_ms <= 60000; spin_max dt [rad] in Q24: < 1.9e-3 x 60000 = 114, below 2^31; bmax < 2^31 */
    const int64_t spin_dt = fsw_q_rshift(fsw_q_smull(q->spin_per_ms, (int32_t)dt_ms), FSW_Q_FIELD - FSW_Q_RATE);
    const int64_t limit = fsw_q_rshift(fsw_q_smull((int32_t)spin_dt, (int32_t)bmax), FSW_Q_RATE) + q->noise6;
    int i;
    for (i = 0; i < 3; ++i) {
        half.v[i] = (fsw_q_t)fsw_q_rshift((int64_t)b_cal->v[i] - q->b_cal_ref.v[i], 1);
    }
    /* A halved limit of 2^32 or more is above any halved jump (< sqrt(3) 2^31). */
    return limit / 2 < ((int64_t)1 << 32)
        && fsw_q_norm2(&half) > (uint64_t)(limit / 2) * (uint64_t)(limit / 2);
}

/* Low-pass and derivative over dt_ms (> 0): the two coefficients are
 * divisions, redone only when dt changes (the cycle's period is fixed). */
static bool lowpass_fix(fsw_magfilter_state_t *s, const fsw_qvec3_t *b_cal, uint32_t dt_ms)
{
    fsw_magfilter_q_t *q = &s->q;
    fsw_qvec3_t prev = q->b_filt;
    int i;
    if (dt_ms != q->coef_dt_ms) {
        const uint64_t den = (uint64_t)q->tau_ms + dt_ms;
        q->a = (fsw_q_t)((((uint64_t)dt_ms << FSW_Q_COEF) + den / 2u) / den);
        /* 1000 2^40 / dt_ms < 2^50, then kept to 30 bits: 2^-29 relative at any dt */
        uint64_t inv = (((uint64_t)FSW_TIME_MS_PER_S << 40) + dt_ms / 2u) / dt_ms;
        int sh = 40;
        while (inv >= ((uint64_t)1 << 30)) {
            inv = (inv + 1u) >> 1;
            --sh;
        }
        q->inv_dt = (uint32_t)inv;
        q->inv_sh = sh;
        q->coef_dt_ms = dt_ms;
    }
    for (i = 0; i < 3; ++i) {
        /* a <= 2^30 and |b_cal - b_filt| < 2^32: the product < 2^62; the
         * step alone may not fit 32 bits, the updated value (between the two) does. */
        q->b_filt.v[i] = (fsw_q_t)(prev.v[i]
                                   + fsw_q_rshift((int64_t)q->a * ((int64_t)b_cal->v[i] - prev.v[i]), FSW_Q_COEF));
    }
    if (!s->chain) {
        q->dbdt.v[0] = q->dbdt.v[1] = q->dbdt.v[2] = 0;
        return false;
    }
    for (i = 0; i < 3; ++i) {
        /* |db| < 2^32, inv_dt < 2^30, inv_sh in [19, 35] for dt in [1, 60000] ms */
        q->dbdt.v[i] = fsw_q_sat64(fsw_q_rshift(((int64_t)q->b_filt.v[i] - prev.v[i]) * (int64_t)q->inv_dt, q->inv_sh));
    }
    return true;
}

fsw_status_t fsw_magfilter_step_fix(fsw_magfilter_state_t *s, const fsw_magfilter_in_t *in,
                                    fsw_magfilter_out_t *out)
{
    fsw_magfilter_q_t *q;
    fsw_qvec3_t raw, b_cal;
    uint64_t n2;
    uint32_t n, dt_ms = 0u;
    bool continue_ref = false;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != MAGFILTER_MAGIC || !s->q.ok) {
        return unconfigured(out);
    }
    q = &s->q;
    if (fsw_qvec3_from_real(&in->b_raw_T, FSW_Q_FIELD, &raw) != FSW_OK || !calibrate_fix(q, &raw, &b_cal)) {
        return reject_fix(s, out);
    }
    n2 = fsw_q_norm2(&b_cal);
    if (n2 < q->b_min2 || n2 > q->b_max2) {
        return reject_fix(s, out);
    }
    if (s->have_ref) {
        if (in->t_ms <= s->t_ref_ms) {
            return reject_fix(s, out);
        }
        continue_ref = (in->t_ms - s->t_ref_ms) <= q->gap_max_ms;
        dt_ms = continue_ref ? (uint32_t)(in->t_ms - s->t_ref_ms) : 0u;
    }
    n = fsw_q_isqrt64(n2);
    if (continue_ref && q->spin_per_ms > 0 && jump_fix(q, &b_cal, n, dt_ms)) {
        ++s->spike_count;
        if (s->spike_count >= s->cfg.spike_max_rejects) {
            s->have_ref = false;
            s->spike_count = 0u;
        }
        return reject_fix(s, out);
    }
    s->spike_count = 0u;
    if (!continue_ref) {
        q->b_filt = b_cal;
        q->dbdt.v[0] = q->dbdt.v[1] = q->dbdt.v[2] = 0;
        out->dbdt_valid = false;
    } else {
        out->dbdt_valid = lowpass_fix(s, &b_cal, dt_ms);
    }
    s->have_ref = true;
    s->chain = true;
    s->t_ref_ms = in->t_ms;
    q->b_cal_ref = b_cal;
    q->n_ref = n;

    out->b_cal_T = fsw_qvec3_to_real(&b_cal, FSW_Q_FIELD);
    out->b_filt_T = fsw_qvec3_to_real(&q->b_filt, FSW_Q_FIELD);
    out->dbdt_T_s = fsw_qvec3_to_real(&q->dbdt, FSW_Q_FIELD);
    out->b_valid = true;
    out->faults = 0u;
    return FSW_OK;
}
