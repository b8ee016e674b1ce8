/* Mode manager (fsw_modes.h). */
#include "fsw_modes.h"
#include "fsw_libm.h"

#define MODES_MAGIC 0x4d4f4445u /* "MODE" */
#define DEG FSW_C(0.017453292519943295)
/* Timers saturate (49.7 days, above any dwell): never wrap. */
#define T_CAP_MS 0xFFFFFFFFu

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

fsw_status_t fsw_modes_step(fsw_modes_state_t *s, const fsw_modes_in_t *in, fsw_modes_out_t *out)
{
    const fsw_modes_config_t *c;
    fsw_status_t st = FSW_OK;
    uint32_t dt;
    bool rate_ok, err_ok, changed = false;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != MODES_MAGIC) {
        out->mode = (uint8_t)FSW_MODE_SAFE;
        out->nominal = (uint8_t)FSW_MODE_SAFE;
        out->changed = false;
        return FSW_ERR_CONFIG;
    }
    c = &s->cfg;
    dt = in->dt_ms;
    rate_ok = nonneg(in->rate_norm_rad_s);
    err_ok = nonneg(in->att_err_rad);

    if (!in->b_valid || !in->att_valid) {
        s->t_cond_ms = 0u;
        s->t_rate_ms = 0u;
        s->t_fault_ms = tick(s->t_fault_ms, dt);
        if (s->t_fault_ms >= s->fault_reset_ms) {
            set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, &changed);
        }
    } else {
        s->t_fault_ms = 0u;
        if (!rate_ok || !err_ok) {
            /* A bad number blocks every advance, not only its own test. */
            st = FSW_ERR_INPUT;
            rate_ok = false;
            err_ok = false;
        }
        if (s->nominal != (uint8_t)FSW_MODE_DETUMBLE) {
            /* Losing control shows first as a rate: back to B-dot. */
            s->t_rate_ms = (rate_ok && in->rate_norm_rad_s > c->rate_detumble_enter_rad_s)
                              ? tick(s->t_rate_ms, dt) : 0u;
            if (s->t_rate_ms >= s->detumble_dwell_ms && s->t_rate_ms > 0u) {
                set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, &changed);
            }
        }
        if (!changed) {
            switch (s->nominal) {
            case FSW_MODE_DETUMBLE:
                s->t_cond_ms = (rate_ok && in->rate_norm_rad_s < c->rate_acq_enter_rad_s)
                                  ? tick(s->t_cond_ms, dt) : 0u;
                if (s->t_cond_ms >= s->acq_dwell_ms && rate_ok && in->rate_norm_rad_s < c->rate_acq_enter_rad_s) {
                    set_nominal(s, (uint8_t)FSW_MODE_ACQUIRE, &changed);
                }
                break;
            case FSW_MODE_ACQUIRE:
                s->t_cond_ms = (err_ok && in->att_err_rad < c->err_form_enter_rad)
                                  ? tick(s->t_cond_ms, dt) : 0u;
                if (s->t_cond_ms >= s->form_dwell_ms && err_ok && in->att_err_rad < c->err_form_enter_rad) {
                    set_nominal(s, (uint8_t)FSW_MODE_FORMATION, &changed);
                }
                break;
            case FSW_MODE_FORMATION:
                s->t_cond_ms = (err_ok && in->att_err_rad > c->err_form_exit_rad)
                                  ? tick(s->t_cond_ms, dt) : 0u;
                if (s->t_cond_ms >= s->form_exit_dwell_ms && err_ok && in->att_err_rad > c->err_form_exit_rad) {
                    set_nominal(s, (uint8_t)FSW_MODE_ACQUIRE, &changed);
                }
                break;
            default:
                /* Unreachable (init sets DETUMBLE); recover to the safe start. */
                set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, &changed);
                break;
            }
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
