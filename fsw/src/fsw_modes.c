/* Mode manager (fsw_modes.h). */
#include "fsw_modes.h"
#include "fsw_libm.h"

#define MODES_MAGIC 0x4d4f4445u /* "MODE" */
#define DEG FSW_C(0.017453292519943295)
/* Timers saturate (49.7 days, above any dwell): never wrap. */
#define T_CAP_MS 0xFFFFFFFFu

static void modes_q_config(fsw_modes_state_t *s);

fsw_status_t fsw_modes_config_default(fsw_modes_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->rate_acq_enter_rad_s = FSW_C(0.5) * DEG;
    cfg->rate_detumble_enter_rad_s = FSW_C(1.5) * DEG;
    cfg->acq_dwell_s = FSW_C(60.0);
    cfg->detumble_dwell_s = FSW_C(10.0);
    cfg->err_form_enter_rad = FSW_C(15.0) * DEG;
    cfg->err_form_exit_rad = FSW_C(120.0) * DEG;
    cfg->form_dwell_s = FSW_C(120.0);
    cfg->form_exit_dwell_s = FSW_C(10800.0);
    cfg->fault_reset_s = FSW_C(300.0);
    return FSW_OK;
}

static bool nonneg(fsw_real_t x)
{
    return x >= FSW_C(0.0) && fsw_isfinite(x);
}

static bool time_ok(fsw_real_t t_s)
{
    return t_s >= FSW_C(0.0) && t_s <= FSW_MODES_TIME_MAX_S;
}

fsw_status_t fsw_modes_config_check(const fsw_modes_config_t *c)
{
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    if (!nonneg(c->rate_acq_enter_rad_s) || !nonneg(c->rate_detumble_enter_rad_s)
        || !nonneg(c->acq_dwell_s) || !nonneg(c->detumble_dwell_s)
        || !nonneg(c->err_form_enter_rad) || !nonneg(c->err_form_exit_rad)
        || !nonneg(c->form_dwell_s) || !nonneg(c->form_exit_dwell_s) || !nonneg(c->fault_reset_s)) {
        return FSW_ERR_CONFIG;
    }
    if (!time_ok(c->acq_dwell_s) || !time_ok(c->detumble_dwell_s) || !time_ok(c->form_dwell_s)
        || !time_ok(c->form_exit_dwell_s) || !time_ok(c->fault_reset_s)) {
        return FSW_ERR_CONFIG;
    }
    if (!(c->rate_acq_enter_rad_s < c->rate_detumble_enter_rad_s)
        || !(c->err_form_enter_rad < c->err_form_exit_rad) || c->err_form_exit_rad > FSW_PI) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_modes_init(fsw_modes_state_t *s, const fsw_modes_config_t *cfg)
{
    fsw_status_t st;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_modes_config_check(cfg);
    if (st != FSW_OK) {
        s->magic = 0u;
        return st;
    }
    s->cfg = *cfg;
    /* Checked above: every time converts. */
    (void)fsw_time_ms_of_s(cfg->acq_dwell_s, &s->acq_dwell_ms);
    (void)fsw_time_ms_of_s(cfg->detumble_dwell_s, &s->detumble_dwell_ms);
    (void)fsw_time_ms_of_s(cfg->form_dwell_s, &s->form_dwell_ms);
    (void)fsw_time_ms_of_s(cfg->form_exit_dwell_s, &s->form_exit_dwell_ms);
    (void)fsw_time_ms_of_s(cfg->fault_reset_s, &s->fault_reset_ms);
    s->nominal = (uint8_t)FSW_MODE_DETUMBLE;
    s->t_cond_ms = 0u;
    s->t_rate_ms = 0u;
    s->t_fault_ms = 0u;
    modes_q_config(s);
    s->magic = MODES_MAGIC;
    return FSW_OK;
}

static uint32_t tick(uint32_t t_ms, uint32_t dt_ms)
{
    return (dt_ms > T_CAP_MS - t_ms) ? T_CAP_MS : t_ms + dt_ms;
}

static void set_nominal(fsw_modes_state_t *s, uint8_t m, bool *changed)
{
    if (s->nominal != m) {
        s->nominal = m;
        *changed = true;
    }
    s->t_cond_ms = 0u;
    s->t_rate_ms = 0u;
}

/* The threshold tests of one step, evaluated by the float or the fixed-point
 * front end; the ladder below sees only these. */
typedef struct {
    bool rate_ok, err_ok;      /* finite and >= 0 */
    bool rate_hi;              /* rate > rate_detumble_enter */
    bool rate_lo;              /* rate < rate_acq_enter */
    bool err_lo;               /* error < err_form_enter */
    bool err_hi;               /* error > err_form_exit */
} modes_cond_t;

static void advance(fsw_modes_state_t *s, const modes_cond_t *k, uint32_t dt, bool *changed)
{
    switch (s->nominal) {
    case FSW_MODE_DETUMBLE:
        s->t_cond_ms = (k->rate_ok && k->rate_lo) ? tick(s->t_cond_ms, dt) : 0u;
        if (s->t_cond_ms >= s->acq_dwell_ms && k->rate_ok && k->rate_lo) {
            set_nominal(s, (uint8_t)FSW_MODE_ACQUIRE, changed);
        }
        break;
    case FSW_MODE_ACQUIRE:
        s->t_cond_ms = (k->err_ok && k->err_lo) ? tick(s->t_cond_ms, dt) : 0u;
        if (s->t_cond_ms >= s->form_dwell_ms && k->err_ok && k->err_lo) {
            set_nominal(s, (uint8_t)FSW_MODE_FORMATION, changed);
        }
        break;
    case FSW_MODE_FORMATION:
        s->t_cond_ms = (k->err_ok && k->err_hi) ? tick(s->t_cond_ms, dt) : 0u;
        if (s->t_cond_ms >= s->form_exit_dwell_ms && k->err_ok && k->err_hi) {
            set_nominal(s, (uint8_t)FSW_MODE_ACQUIRE, changed);
        }
        break;
    default:
        /* Unreachable (init sets DETUMBLE); recover to the safe start. */
        set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, changed);
        break;
    }
}

static fsw_status_t ladder(fsw_modes_state_t *s, const fsw_modes_in_t *in, modes_cond_t k, fsw_modes_out_t *out)
{
    fsw_status_t st = FSW_OK;
    const uint32_t dt = in->dt_ms;
    bool changed = false;

    if (!in->b_valid || !in->att_valid) {
        s->t_cond_ms = 0u;
        s->t_rate_ms = 0u;
        s->t_fault_ms = tick(s->t_fault_ms, dt);
        if (s->t_fault_ms >= s->fault_reset_ms) {
            set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, &changed);
        }
    } else {
        s->t_fault_ms = 0u;
        if (!k.rate_ok || !k.err_ok) {
            /* A bad number blocks every advance, not only its own test. */
            st = FSW_ERR_INPUT;
            k.rate_ok = false;
            k.err_ok = false;
        }
        if (s->nominal != (uint8_t)FSW_MODE_DETUMBLE) {
            /* Losing control shows first as a rate: back to B-dot. */
            s->t_rate_ms = (k.rate_ok && k.rate_hi) ? tick(s->t_rate_ms, dt) : 0u;
            if (s->t_rate_ms >= s->detumble_dwell_ms && s->t_rate_ms > 0u) {
                set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, &changed);
            }
        }
        if (!changed) {
            advance(s, &k, dt, &changed);
        }
    }

    if (!in->b_valid) {
        out->mode = (uint8_t)FSW_MODE_SAFE;
    } else if (!in->att_valid || s->nominal == (uint8_t)FSW_MODE_DETUMBLE) {
        /* B-dot is the only controller without attitude, and it needs dB/dt. */
        out->mode = in->dbdt_valid ? (uint8_t)FSW_MODE_DETUMBLE : (uint8_t)FSW_MODE_SAFE;
    } else {
        out->mode = s->nominal;
    }
    out->nominal = s->nominal;
    out->changed = changed;
    return st;
}

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_modes_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_R("mode_rate_acq_enter_rad_s", fsw_modes_config_t, rate_acq_enter_rad_s, 0.0, 1.0),
    FSW_PARAM_R("mode_rate_detumble_enter_rad_s", fsw_modes_config_t, rate_detumble_enter_rad_s, 0.0, 1.0),
    FSW_PARAM_R("mode_acq_dwell_s", fsw_modes_config_t, acq_dwell_s, 0.0, 1e6),
    FSW_PARAM_R("mode_detumble_dwell_s", fsw_modes_config_t, detumble_dwell_s, 0.0, 1e6),
    FSW_PARAM_R("mode_err_form_enter_rad", fsw_modes_config_t, err_form_enter_rad, 0.0, 3.141592653589793),
    FSW_PARAM_R("mode_err_form_exit_rad", fsw_modes_config_t, err_form_exit_rad, 0.0, 3.141592653589793),
    FSW_PARAM_R("mode_form_dwell_s", fsw_modes_config_t, form_dwell_s, 0.0, 1e6),
    FSW_PARAM_R("mode_form_exit_dwell_s", fsw_modes_config_t, form_exit_dwell_s, 0.0, 1e6),
    FSW_PARAM_R("mode_fault_reset_s", fsw_modes_config_t, fault_reset_s, 0.0, 1e6)
};

const fsw_param_table_t fsw_modes_params = FSW_PARAM_TABLE(PARAMS);

static bool modes_ready(fsw_modes_state_t *s, fsw_modes_out_t *out)
{
    if (s->magic != MODES_MAGIC) {
        out->mode = (uint8_t)FSW_MODE_SAFE;
        out->nominal = (uint8_t)FSW_MODE_SAFE;
        out->changed = false;
        return false;
    }
    return true;
}

fsw_status_t fsw_modes_step(fsw_modes_state_t *s, const fsw_modes_in_t *in, fsw_modes_out_t *out)
{
    const fsw_modes_config_t *c;
    modes_cond_t k;
#ifdef FSW_FIXED
    return fsw_modes_step_fix(s, in, out);
#endif
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (!modes_ready(s, out)) {
        return FSW_ERR_CONFIG;
    }
    c = &s->cfg;
    k.rate_ok = nonneg(in->rate_norm_rad_s);
    k.err_ok = nonneg(in->att_err_rad);
    k.rate_hi = in->rate_norm_rad_s > c->rate_detumble_enter_rad_s;
    k.rate_lo = in->rate_norm_rad_s < c->rate_acq_enter_rad_s;
    k.err_lo = in->att_err_rad < c->err_form_enter_rad;
    k.err_hi = in->att_err_rad > c->err_form_exit_rad;
    return ladder(s, in, k, out);
}

/* ---- Fixed point (fsw_fix.h, docs/fixed-point.md) ------------------------ */

/* The thresholds in Q24 (init, every build): all are below 128 rad/s or pi. */
static void modes_q_config(fsw_modes_state_t *s)
{
    const fsw_modes_config_t *c = &s->cfg;
    (void)fsw_q_from_real(c->rate_acq_enter_rad_s, FSW_Q_RATE, &s->q.rate_acq_enter);
    (void)fsw_q_from_real(c->rate_detumble_enter_rad_s, FSW_Q_RATE, &s->q.rate_detumble_enter);
    (void)fsw_q_from_real(c->err_form_enter_rad, FSW_Q_RATE, &s->q.err_form_enter);
    (void)fsw_q_from_real(c->err_form_exit_rad, FSW_Q_RATE, &s->q.err_form_exit);
}

fsw_status_t fsw_modes_step_fix(fsw_modes_state_t *s, const fsw_modes_in_t *in, fsw_modes_out_t *out)
{
    modes_cond_t k;
    fsw_q_t rate, err;
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (!modes_ready(s, out)) {
        return FSW_ERR_CONFIG;
    }
    /* A finite rate beyond Q24 saturates, still above every threshold. */
    k.rate_ok = fsw_q_nonneg(in->rate_norm_rad_s, FSW_Q_RATE, &rate);
    k.err_ok = fsw_q_nonneg(in->att_err_rad, FSW_Q_RATE, &err);
    k.rate_hi = rate > s->q.rate_detumble_enter;
    k.rate_lo = rate < s->q.rate_acq_enter;
    k.err_lo = err < s->q.err_form_enter;
    k.err_hi = err > s->q.err_form_exit;
    return ladder(s, in, k, out);
}
