/* Slot guidance of a swarm (fsw_slots.h). */
#include <stddef.h>
#include "fsw_slots.h"
#include "fsw_libm.h"
#include "fsw_math.h"

#define SLOTS_MAGIC 0x534C4F54u /* "SLOT" */

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_slots_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_U8("slot_mode", fsw_slots_config_t, enabled, 0.0, 1.0),
    FSW_PARAM_R("slot_target_m", fsw_slots_config_t, target_m, -1e6, 1e6),
    FSW_PARAM_R("slot_auth_frac", fsw_slots_config_t, auth_frac, 0.05, 1.0),
    FSW_PARAM_R("slot_lin_m", fsw_slots_config_t, lin_m, 1.0, 1e5),
    FSW_PARAM_R("slot_db_enter_m", fsw_slots_config_t, db_enter_m, 0.0, 1e5),
    FSW_PARAM_R("slot_db_exit_m", fsw_slots_config_t, db_exit_m, 0.0, 1e5),
    FSW_PARAM_R("slot_db_c1_m", fsw_slots_config_t, db_c1_m, 0.0, 1e4),
    FSW_PARAM_R("slot_isl_age_max_s", fsw_slots_config_t, isl_age_max_s, 1.0, 1e6),
    FSW_PARAM_R("slot_dx_max_m", fsw_slots_config_t, dx_max_m, 1.0, 1e7),
    FSW_PARAM_R("slot_c1_max_m", fsw_slots_config_t, c1_max_m, 1.0, 1e6),
    FSW_PARAM_R("slot_level_min", fsw_slots_config_t, level_min, 0.0, 1.0),
    FSW_PARAM_R("slot_level_max", fsw_slots_config_t, level_max, 0.0, 1.0),
    FSW_PARAM_R("slot_k_window_s", fsw_slots_config_t, k_window_s, 0.0, 1e6),
    FSW_PARAM_R("slot_k_min", fsw_slots_config_t, k_min, 0.05, 1.0),
    FSW_PARAM_U8("slot_hold_law", fsw_slots_config_t, hold_law, 0.0, 1.0),
    FSW_PARAM_R("slot_hold_tau_c_s", fsw_slots_config_t, hold_tau_c_s, 10.0, 1e6),
    FSW_PARAM_R("slot_hold_tau_e_s", fsw_slots_config_t, hold_tau_e_s, 10.0, 1e7),
    FSW_PARAM_R("slot_hold_drift_max_m", fsw_slots_config_t, hold_drift_max_m, 0.01, 1e4),
    FSW_PARAM_R("slot_hold_tau_d_s", fsw_slots_config_t, hold_tau_d_s, 0.0, 1e6)
};

const fsw_param_table_t fsw_slots_params = FSW_PARAM_TABLE(PARAMS);

static bool in_range(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi; /* false for NaN */
}

fsw_status_t fsw_slots_config_default(fsw_slots_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->enabled = 0u;
    cfg->target_m = FSW_C(0.0);
    cfg->auth_frac = FSW_C(0.8);
    cfg->lin_m = FSW_C(100.0);
    cfg->db_enter_m = FSW_C(50.0);
    cfg->db_exit_m = FSW_C(90.0);
    cfg->db_c1_m = FSW_C(0.5);
    cfg->isl_age_max_s = FSW_C(600.0);
    cfg->dx_max_m = FSW_C(2.0e5);
    cfg->c1_max_m = FSW_C(1.0e4);
    cfg->level_min = FSW_C(0.0);
    cfg->level_max = FSW_C(1.0);
    cfg->k_window_s = FSW_C(5400.0);
    cfg->k_min = FSW_C(0.2);
    cfg->hold_law = 1u;
    cfg->hold_tau_c_s = FSW_C(1800.0);
    cfg->hold_tau_e_s = FSW_C(7200.0);
    cfg->hold_drift_max_m = FSW_C(4.0);
    cfg->hold_tau_d_s = FSW_C(3600.0);
    return FSW_OK;
}

fsw_status_t fsw_slots_config_check(const fsw_slots_config_t *cfg)
{
    uint32_t i;
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    for (i = 0u; i < fsw_slots_params.n; ++i) {
        fsw_real_t v = FSW_C(0.0);
        (void)fsw_param_read(&fsw_slots_params.rows[i], cfg, &v);   /* cfg and the row are valid */
        if (!in_range(v, fsw_slots_params.rows[i].lo, fsw_slots_params.rows[i].hi)) {
            return FSW_ERR_CONFIG;
        }
    }
    if (cfg->db_exit_m < cfg->db_enter_m || fsw_fabs(cfg->target_m) > cfg->dx_max_m
        || !(cfg->level_max - cfg->level_min >= FSW_C(0.05))
        || (cfg->hold_law == 1u && cfg->hold_tau_e_s < cfg->hold_tau_c_s)) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_slots_init(fsw_slots_state_t *s, const fsw_slots_config_t *cfg)
{
    uint32_t i;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    s->magic = 0u;
    if (fsw_slots_config_check(cfg) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    s->cfg = *cfg;
    s->have = false;
    s->t_meas_ms = 0u;
    s->t_last_ms = 0u;
    s->e_m = FSW_C(0.0);
    s->c1_m = FSW_C(0.0);
    s->u_last_m_s2 = FSW_C(0.0);
    s->hold = false;
    s->k = FSW_C(1.0);
    s->d_m_s = FSW_C(0.0);
    s->d_have = false;
    s->win_have = false;
    s->win_t0_ms = 0u;
    s->win_c1_0_m = FSW_C(0.0);
    s->win_i_m = FSW_C(0.0);
    s->drift_int_m = FSW_C(0.0);
    s->have_bucket = false;
    s->bucket_k = 0u;
    s->cur_sum = FSW_C(0.0);
    s->cur_n = 0u;
    s->head = 0u;
    s->filled = 0u;
    for (i = 0u; i < FSW_SLOTS_BUCKETS; ++i) {
        s->ring_sum[i] = FSW_C(0.0);
        s->ring_n[i] = 0u;
    }
    s->magic = SLOTS_MAGIC;
    return FSW_OK;
}

fsw_real_t fsw_slots_accel(fsw_real_t e_m, fsw_real_t v_m_s, fsw_real_t a_max_m_s2, fsw_real_t lin_m)
{
    fsw_real_t tau_d, sw;
    if (!(a_max_m_s2 > FSW_C(0.0)) || !(lin_m > FSW_C(0.0)) || !fsw_isfinite(e_m) || !fsw_isfinite(v_m_s)) {
        return FSW_C(0.0);
    }
    tau_d = FSW_C(2.0) * fsw_sqrt(lin_m / a_max_m_s2);
    sw = e_m + v_m_s * fsw_fabs(v_m_s) / (FSW_C(2.0) * a_max_m_s2) + tau_d * v_m_s;
    return -a_max_m_s2 * fsw_clamp(sw / lin_m, FSW_C(-1.0), FSW_C(1.0));
}

/* The learned authority at an accepted measurement (c1 at t_meas): close the window when it is long
 * enough, update k if the commands asked for a measurable change, open the next. */
static void learn(fsw_slots_state_t *s, fsw_time_ms_t t_meas_ms, fsw_real_t c1_m)
{
    const fsw_slots_config_t *c = &s->cfg;
    if (!(c->k_window_s > FSW_C(0.0))) {
        return;
    }
    if (s->hold && c->hold_law == 1u) {
        s->win_have = false;                /* the regulator's d carries the mismatch; learn again outside */
        return;
    }
    if (s->win_have && t_meas_ms > s->win_t0_ms && fsw_time_span_s(t_meas_ms - s->win_t0_ms) < c->k_window_s) {
        return;
    }
    if (s->win_have && t_meas_ms > s->win_t0_ms && fsw_fabs(s->win_i_m) >= FSW_C(1.0)) {
        const fsw_real_t k_new = fsw_clamp((c1_m - s->win_c1_0_m) / s->win_i_m, c->k_min, FSW_C(1.5));
        s->k = fsw_clamp(s->k + FSW_C(0.5) * (k_new - s->k), c->k_min, FSW_C(1.5));
    }
    s->win_have = true;
    s->win_t0_ms = t_meas_ms;
    s->win_c1_0_m = c1_m;
    s->win_i_m = FSW_C(0.0);
}

/* One sample of q = e - D into the 60 s buckets; a gap of more than one bucket restarts the window. */
static void mean_push(fsw_slots_state_t *s, fsw_time_ms_t t_ms)
{
    const fsw_time_ms_t k = fsw_time_period_index(t_ms, s->bucket_k, FSW_SLOTS_BUCKET_MS);
    if (s->have_bucket && k != s->bucket_k) {
        if (k == s->bucket_k + 1u && s->cur_n > 0u) {
            s->ring_sum[s->head] = s->cur_sum;
            s->ring_n[s->head] = s->cur_n;
            s->head = (uint16_t)((s->head + 1u) % FSW_SLOTS_BUCKETS);
            if (s->filled < FSW_SLOTS_BUCKETS) {
                ++s->filled;
            }
        } else {
            s->filled = 0u;                 /* a gap: the window starts again */
        }
        s->cur_sum = FSW_C(0.0);
        s->cur_n = 0u;
    }
    s->have_bucket = true;
    s->bucket_k = k;
    s->cur_sum += s->e_m - s->drift_int_m;
    if (s->cur_n < 0xFFFFu) {
        ++s->cur_n;
    }
}

/* The orbit mean of e from the last period's buckets (false until a full period is in). */
static bool mean_error(const fsw_slots_state_t *s, fsw_real_t omega_rad_s, fsw_real_t *e_mean_m)
{
    fsw_real_t sum = FSW_C(0.0);
    uint32_t n = 0u, j, need;
    const fsw_real_t period_s = FSW_C(2.0) * FSW_PI / omega_rad_s;
    if (!(period_s > FSW_C(60.0)) || !(period_s < FSW_C(60.0) * (fsw_real_t)FSW_SLOTS_BUCKETS)) {
        return false;
    }
    need = (uint32_t)(period_s / FSW_C(60.0) + FSW_C(0.5));
    if (s->filled < need) {
        return false;
    }
    for (j = 0u; j < need; ++j) {
        const uint32_t idx = (s->head + FSW_SLOTS_BUCKETS - 1u - j) % FSW_SLOTS_BUCKETS;
        sum += s->ring_sum[idx];
        n += s->ring_n[idx];
    }
    if (n == 0u) {
        return false;
    }
    *e_mean_m = sum / (fsw_real_t)n + s->drift_int_m;
    return true;
}

static bool regulating(const fsw_slots_state_t *s)
{
    return s->hold && s->cfg.hold_law == 1u;
}

/* The hold regulator's disturbance observer at an accepted frame: the propagated c1 taken back
 * over the frame's age, against the measured one. Only from a base frame in this hold with every
 * cycle since executing (out of FORMATION the own drag is not the command). */
static void observe(fsw_slots_state_t *s, const fsw_slots_in_t *in, fsw_real_t age_s)
{
    const fsw_slots_config_t *c = &s->cfg;
    fsw_real_t rate, pred, bound;
    if (!regulating(s) || !(c->hold_tau_d_s > FSW_C(0.0))) {
        return;
    }
    if (s->d_have && in->executing && in->omega_rad_s > FSW_C(0.0) && in->u_max_m_s2 > FSW_C(0.0)) {
        rate = s->k * s->u_last_m_s2 / in->omega_rad_s + s->d_m_s;
        pred = s->c1_m - rate * age_s;
        bound = in->u_max_m_s2 / in->omega_rad_s;
        s->d_m_s = fsw_clamp(s->d_m_s + (in->c1_m - pred) / c->hold_tau_d_s, -bound, bound);
    }
    s->d_have = true;
}

/* A fresh frame: accepted (state reset to it, propagated over its age) or refused. */
static void take_frame(fsw_slots_state_t *s, const fsw_slots_in_t *in, uint32_t *faults)
{
    uint32_t age_ms = 0u;
    const fsw_slots_config_t *c = &s->cfg;
    if (!fsw_isfinite(in->dx_m) || !fsw_isfinite(in->c1_m) || !in_range(in->age_s, FSW_C(0.0), c->isl_age_max_s)
        || fsw_fabs(in->dx_m) > c->dx_max_m || fsw_fabs(in->c1_m) > c->c1_max_m
        || fsw_time_ms_of_s(in->age_s, &age_ms) != FSW_OK || (fsw_time_ms_t)age_ms > in->t_ms) {
        *faults |= FSW_FAULT_REL_INVALID;
        return;
    }
    if (s->have && fsw_time_span_s(in->t_ms - s->t_meas_ms) <= c->isl_age_max_s) {
        observe(s, in, in->age_s);
    } else {
        s->d_have = false;                  /* no recent base: the next frame is one */
    }
    s->have = true;
    s->t_meas_ms = in->t_ms - (fsw_time_ms_t)age_ms;
    s->e_m = (in->dx_m - c->target_m) - FSW_C(3.0) * in->omega_rad_s * in->c1_m * in->age_s;
    s->c1_m = in->c1_m;
    s->t_last_ms = in->t_ms;
    learn(s, s->t_meas_ms, in->c1_m);
}

fsw_status_t fsw_slots_step(fsw_slots_state_t *s, const fsw_slots_in_t *in, fsw_slots_out_t *out)
{
    uint32_t faults = 0u;
    fsw_real_t a_max, acc, v, u, neutral, e;
    bool mean_ok;
    const fsw_slots_config_t *c;
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    neutral = (s->magic == SLOTS_MAGIC) ? FSW_C(0.5) * (s->cfg.level_min + s->cfg.level_max) : FSW_C(0.5);
    out->level = neutral;
    out->u_cmd_m_s2 = FSW_C(0.0);
    out->err_m = FSW_C(0.0);
    out->err_raw_m = FSW_C(0.0);
    out->mean_valid = false;
    out->c1_m = FSW_C(0.0);
    out->valid = false;
    out->hold = false;
    out->k = (s->magic == SLOTS_MAGIC) ? s->k : FSW_C(1.0);
    out->dist_m_s = FSW_C(0.0);
    out->faults = 0u;
    if (s->magic != SLOTS_MAGIC) {
        return FSW_ERR_CONFIG;
    }
    c = &s->cfg;
    /* propagate the last state to now: own command while executing, drift always */
    if (s->have && in->t_ms > s->t_last_ms && fsw_isfinite(in->omega_rad_s) && in->omega_rad_s > FSW_C(0.0)) {
        const fsw_real_t dt = fsw_time_span_s(in->t_ms - s->t_last_ms);
        s->e_m += -FSW_C(3.0) * in->omega_rad_s * s->c1_m * dt;
        s->drift_int_m += -FSW_C(3.0) * in->omega_rad_s * s->c1_m * dt;
        if (in->executing) {
            s->c1_m += s->k * s->u_last_m_s2 * dt / in->omega_rad_s;
        } else {
            s->d_have = false;             /* the own drag was not the command: no base for the observer */
        }
        if (regulating(s)) {
            s->c1_m += s->d_m_s * dt;      /* the estimated reference motion */
        }
        s->win_i_m += s->u_last_m_s2 * dt / in->omega_rad_s;      /* commanded, executing or not */
        s->t_last_ms = in->t_ms;
    }
    if (in->isl_new) {
        take_frame(s, in, &faults);
    }
    s->u_last_m_s2 = FSW_C(0.0);
    if (!s->have || fsw_time_span_s(in->t_ms - s->t_meas_ms) > c->isl_age_max_s
        || !(in->omega_rad_s > FSW_C(0.0)) || !(in->u_max_m_s2 > FSW_C(0.0))) {
        s->hold = false;
        out->faults = faults | FSW_FAULT_REL_STALE;
        return FSW_OK;                      /* the neutral level */
    }
    mean_push(s, in->t_ms);
    e = s->e_m;
    mean_ok = mean_error(s, in->omega_rad_s, &e);
    if (s->hold) {
        s->hold = !(fsw_fabs(e) > c->db_exit_m
                    || (c->hold_law == 0u && fsw_fabs(s->c1_m) > FSW_C(2.0) * c->db_c1_m));
    } else {
        s->hold = fsw_fabs(e) < c->db_enter_m && fsw_fabs(s->c1_m) < c->db_c1_m;
        s->d_m_s = FSW_C(0.0);             /* a new hold: the observer starts again */
        s->d_have = false;
    }
    if (regulating(s)) {
        /* cascade (fsw_slots.h): wanted c1, then the wanted rate of c1, less the observed disturbance */
        const fsw_real_t c1_lim = c->hold_drift_max_m / (FSW_C(6.0) * FSW_PI);
        const fsw_real_t c1_ref = mean_ok
            ? fsw_clamp(e / (FSW_C(3.0) * in->omega_rad_s * c->hold_tau_e_s), -c1_lim, c1_lim) : FSW_C(0.0);
        const fsw_real_t rate = (c1_ref - s->c1_m) / c->hold_tau_c_s - s->d_m_s;
        u = in->omega_rad_s * rate / s->k;  /* commanded: the realised is k times it */
        out->level = fsw_clamp(neutral - u / in->u_max_m_s2, c->level_min, c->level_max);
        s->u_last_m_s2 = (neutral - out->level) * in->u_max_m_s2;
    } else if (!s->hold) {
        a_max = FSW_C(3.0) * s->k * c->auth_frac * FSW_C(0.5) * (c->level_max - c->level_min) * in->u_max_m_s2;
        v = -FSW_C(3.0) * in->omega_rad_s * s->c1_m;
        acc = fsw_slots_accel(e, v, a_max, c->lin_m);
        u = -acc / (FSW_C(3.0) * s->k);     /* commanded: the realised is k times it */
        out->level = fsw_clamp(neutral - u / in->u_max_m_s2, c->level_min, c->level_max);
        s->u_last_m_s2 = (neutral - out->level) * in->u_max_m_s2;
    }
    out->u_cmd_m_s2 = s->u_last_m_s2;
    out->err_m = e;
    out->err_raw_m = s->e_m;
    out->mean_valid = mean_ok;
    out->c1_m = s->c1_m;
    out->valid = true;
    out->hold = s->hold;
    out->k = s->k;
    out->dist_m_s = regulating(s) ? s->d_m_s : FSW_C(0.0);
    out->faults = faults;
    return FSW_OK;
}
