/* Drag authority from the satellite's own orbital energy (fsw_dragest.h). */
#include "fsw_dragest.h"
#include "fsw_constants.h"
#include "fsw_field.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define DRAGEST_MAGIC 0x44524147u /* "DRAG" */
#define R_EARTH_M ((fsw_real_t)FSW_R_EARTH_M_VALUE)
#define J2 ((fsw_real_t)FSW_J2_EARTH_VALUE)

static bool in_range(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi; /* false for NaN */
}

fsw_status_t fsw_dragest_config_default(fsw_dragest_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->rho_kg_m3 = FSW_C(1e-11);
    cfg->Ca = FSW_C(2.0);
    cfg->mass_kg = FSW_C(3.0);
    cfg->area_cos_m2 = FSW_C(0.01);     /* a 10 x 10 x 34 cm 3U rolling about its long axis: */
    cfg->area_sin_m2 = FSW_C(0.0433);   /* end face, 2/pi x the two sides (docs/fsw-guidance.md) */
    cfg->k_min = FSW_C(0.2);
    cfg->k_max = FSW_C(5.0);
    cfg->min_window_s = FSW_C(1200.0);
    cfg->fix_gap_max_s = FSW_C(10.0);
    return FSW_OK;
}

fsw_status_t fsw_dragest_config_check(const fsw_dragest_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (!in_range(cfg->rho_kg_m3, FSW_C(1e-16), FSW_C(1e-6)) || !in_range(cfg->Ca, FSW_C(0.1), FSW_C(10.0))
        || !in_range(cfg->mass_kg, FSW_C(0.1), FSW_C(1e4)) || !in_range(cfg->area_cos_m2, FSW_C(0.0), FSW_C(100.0))
        || !in_range(cfg->area_sin_m2, FSW_C(1e-4), FSW_C(100.0))
        || !in_range(cfg->k_min, FSW_C(0.01), FSW_C(1.0)) || !in_range(cfg->k_max, FSW_C(1.0), FSW_C(100.0))
        || !in_range(cfg->min_window_s, FSW_C(60.0), FSW_C(7200.0))
        || !in_range(cfg->fix_gap_max_s, FSW_C(1.0), FSW_C(600.0))) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

static void restart(fsw_dragest_state_t *s)
{
    s->have_fix = false;
    s->w = FSW_C(0.0);
    s->cur_e = FSW_C(0.0);
    s->cur_w = FSW_C(0.0);
    s->cur_n = 0u;
    s->filled = 0u;
    s->head = 0u;
}

fsw_status_t fsw_dragest_init(fsw_dragest_state_t *s, const fsw_dragest_config_t *cfg)
{
    fsw_status_t st;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    s->magic = 0u;
    st = fsw_dragest_config_check(cfg);
    if (st != FSW_OK) {
        return st;
    }
    s->cfg = *cfg;
    restart(s);
    s->t_fix_ms = 0u;
    s->e0 = FSW_C(0.0);
    s->p_last = FSW_C(0.0);
    s->bucket_k = 0u;
    s->k = FSW_C(1.0);
    s->valid = false;
    s->window_s = FSW_C(0.0);
    s->updates = 0u;
    s->magic = DRAGEST_MAGIC;
    return FSW_OK;
}

bool fsw_dragest_energy(const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s, fsw_real_t *e_J_kg)
{
    fsw_real_t r, sz, mu_r, p2;
    if (e_J_kg == 0 || r_eci_m == 0 || v_eci_m_s == 0) {
        return false;
    }
    *e_J_kg = FSW_C(0.0);
    r = fsw_vec3_norm(r_eci_m);
    if (!(r > FSW_C(0.0)) || !fsw_isfinite(r) || !fsw_vec3_isfinite(v_eci_m_s)) {
        return false;
    }
    sz = r_eci_m->v[2] / r;
    mu_r = FSW_MU_EARTH_M3_S2 / r;
    p2 = FSW_C(1.5) * sz * sz - FSW_C(0.5);
    /* (R/r)^2 as a ratio first: r^3 would be 3e20 in float, fine, but the ratio keeps it near 1 */
    *e_J_kg = FSW_C(0.5) * fsw_vec3_dot(v_eci_m_s, v_eci_m_s) - mu_r
              + mu_r * J2 * (R_EARTH_M / r) * (R_EARTH_M / r) * p2;
    return fsw_isfinite(*e_J_kg);
}

/* Modelled drag power per unit mass with the assumed density, W/kg (positive: energy lost). */
static fsw_real_t model_power(const fsw_dragest_config_t *c, const fsw_vec3_t *r, const fsw_vec3_t *v,
                              fsw_real_t alpha_rad)
{
    const fsw_vec3_t w_e = fsw_vec3(FSW_C(0.0), FSW_C(0.0), (fsw_real_t)FSW_FIELD_EARTH_RATE_RAD_S_VALUE);
    const fsw_vec3_t wxr = fsw_vec3_cross(&w_e, r);
    const fsw_vec3_t v_rel = fsw_vec3_sub(v, &wxr);
    const fsw_real_t area = c->area_cos_m2 * fsw_fabs(fsw_cos(alpha_rad)) + c->area_sin_m2 * fsw_sin(alpha_rad);
    /* grouped as (rho V)(V . V_rel)... so that no float intermediate underflows: rho ~ 1e-11 */
    return FSW_C(0.5) * c->Ca * (c->rho_kg_m3 * fsw_vec3_norm(&v_rel)) * fsw_vec3_dot(v, &v_rel) * area / c->mass_kg;
}

static bool fix_plausible(const fsw_dragest_in_t *in)
{
    return fsw_vec3_isfinite(&in->r_eci_m) && fsw_vec3_isfinite(&in->v_eci_m_s)
           && in_range(fsw_vec3_norm(&in->r_eci_m), FSW_C(6.0e6), FSW_C(5.0e7))
           && in_range(fsw_vec3_norm(&in->v_eci_m_s), FSW_C(1.0e3), FSW_C(2.0e4));
}

/* Bucket close: push the bucket's means, then estimate from the oldest bucket
 * within one period (and at least min_window_s back). */
static void push_and_estimate(fsw_dragest_state_t *s, fsw_real_t period_s)
{
    uint16_t i, best = 0u;
    bool found = false;
    fsw_real_t span_s = FSW_C(0.0);
    const uint16_t newest = s->head;
    /* An empty bucket (no fix since the last close) adds nothing: no new estimate. Estimating
     * anyway would take slot `head` as the newest, a slot outside the window (stale from an
     * earlier window, or never written). */
    if (s->cur_n == 0u) {
        return;
    }
    s->ring_e[s->head] = s->cur_e / (fsw_real_t)s->cur_n;
    s->ring_w[s->head] = s->cur_w / (fsw_real_t)s->cur_n;
    s->ring_k[s->head] = (uint32_t)(s->bucket_k & 0xFFFFFFFFu);
    s->head = (uint16_t)((s->head + 1u) % FSW_DRAGEST_BUCKETS);
    if (s->filled < FSW_DRAGEST_BUCKETS) {
        s->filled++;
    }
    s->cur_e = FSW_C(0.0);
    s->cur_w = FSW_C(0.0);
    s->cur_n = 0u;
    if (s->filled < 2u) {
        return;
    }
    for (i = 1u; i < s->filled; ++i) {
        const uint16_t j = (uint16_t)((newest + FSW_DRAGEST_BUCKETS - i) % FSW_DRAGEST_BUCKETS);
        const uint32_t dk = s->ring_k[newest] - s->ring_k[j];
        const uint32_t dk32 = (dk > (uint32_t)FSW_DRAGEST_BUCKETS) ? (uint32_t)FSW_DRAGEST_BUCKETS : dk;
        /* whole seconds per bucket: 0.001 x 60000 is 60.000004 in float, and 90 buckets would
         * then not fit a 5400 s period */
        const fsw_real_t span = (fsw_real_t)dk32 * (fsw_real_t)(FSW_DRAGEST_BUCKET_MS / 1000u);
        if (span > period_s) {
            break;
        }
        best = j;
        span_s = span;
        found = true;
    }
    if (found && span_s >= s->cfg.min_window_s) {
        const fsw_real_t dw = s->ring_w[newest] - s->ring_w[best];
        const fsw_real_t de = s->ring_e[best] - s->ring_e[newest];
        if (dw > FSW_C(0.0) && fsw_isfinite(de)) {
            s->k = fsw_clamp(de / dw, s->cfg.k_min, s->cfg.k_max);
            s->valid = true;
            s->window_s = span_s;
            s->updates++;
        }
    }
}

static void take_fix(fsw_dragest_state_t *s, const fsw_dragest_in_t *in)
{
    fsw_real_t e;
    const fsw_real_t p = model_power(&s->cfg, &in->r_eci_m, &in->v_eci_m_s, in->alpha_rad);
    (void)fsw_dragest_energy(&in->r_eci_m, &in->v_eci_m_s, &e); /* the fix is plausible: finite */
    if (s->have_fix) {
        const fsw_time_ms_t d_ms = in->t_ms - s->t_fix_ms;
        const uint32_t d32 = (d_ms > (fsw_time_ms_t)0xFFFFFFFFu) ? 0xFFFFFFFFu : (uint32_t)d_ms;
        const fsw_real_t dt_s = FSW_C(0.001) * (fsw_real_t)d32;
        if (in->t_ms <= s->t_fix_ms || dt_s > s->cfg.fix_gap_max_s) {
            restart(s);
        } else {
            s->w += FSW_C(0.5) * (p + s->p_last) * dt_s;   /* trapezoid between fixes */
        }
    }
    if (!s->have_fix) {
        s->e0 = e;
        s->bucket_k = in->t_ms / (fsw_time_ms_t)FSW_DRAGEST_BUCKET_MS;
        s->have_fix = true;
    }
    s->t_fix_ms = in->t_ms;
    s->p_last = p;
    if (s->cur_n < 0xFFFFu) {
        s->cur_e += e - s->e0;
        s->cur_w += s->w;
        s->cur_n++;
    }
}

static void out_fill(const fsw_dragest_state_t *s, uint32_t faults, fsw_dragest_out_t *out)
{
    out->k = s->k;
    out->valid = s->valid;
    out->window_s = s->window_s;
    out->updates = s->updates;
    out->faults = faults;
}

fsw_status_t fsw_dragest_step(fsw_dragest_state_t *s, const fsw_dragest_in_t *in, fsw_dragest_out_t *out)
{
    uint32_t faults = 0u;
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != DRAGEST_MAGIC) {
        out->k = FSW_C(1.0);
        out->valid = false;
        out->window_s = FSW_C(0.0);
        out->updates = 0u;
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }
    if (s->have_fix) {
        const fsw_time_ms_t kb = fsw_time_period_index(in->t_ms, s->bucket_k, FSW_DRAGEST_BUCKET_MS);
        if (kb > s->bucket_k) {
            push_and_estimate(s, in_range(in->period_s, FSW_C(600.0), FSW_C(7680.0)) ? in->period_s
                                                                                       : FSW_C(5400.0));
            s->bucket_k = kb;
        }
    }
    if (in->fix_new) {
        if (!in->att_valid) {
            restart(s);
        } else if (!in_range(in->alpha_rad, FSW_C(0.0), FSW_C(0.5) * FSW_PI)) {
            restart(s);   /* an attitude said usable but with an impossible alpha: its fault, not the fix's */
            faults |= FSW_FAULT_ATT_INVALID;
        } else if (!fix_plausible(in)) {
            restart(s);
            faults |= FSW_FAULT_GNSS_INVALID;
        } else {
            take_fix(s, in);
        }
    }
    out_fill(s, faults, out);
    return FSW_OK;
}
