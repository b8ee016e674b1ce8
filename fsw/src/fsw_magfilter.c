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
    s->magic = MAGFILTER_MAGIC;
    s->b_cal_ref_T = zero3();
    s->b_filt_T = zero3();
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
    return FSW_OK;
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

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != MAGFILTER_MAGIC) {
        out->b_cal_T = zero3();
        out->b_filt_T = zero3();
        out->dbdt_T_s = zero3();
        out->b_valid = false;
        out->dbdt_valid = false;
        out->faults = FSW_FAULT_MAG_INVALID;
        return FSW_ERR_CONFIG;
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
