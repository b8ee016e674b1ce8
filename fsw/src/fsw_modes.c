/* Mode manager (fsw_modes.h). */
#include "fsw_modes.h"
#include "fsw_cycle.h"
#include "fsw_libm.h"

#define MODES_MAGIC 0x4d4f4445u /* "MODE" */
#define DEG FSW_C(0.017453292519943295)
/* Timers saturate here (~32 years): never inf, never wrap. */
#define T_CAP_S FSW_C(1e9)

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
    s->nominal = (uint8_t)FSW_MODE_DETUMBLE;
    s->t_cond_s = FSW_C(0.0);
    s->t_rate_s = FSW_C(0.0);
    s->t_fault_s = FSW_C(0.0);
    s->magic = MODES_MAGIC;
    return FSW_OK;
}

static fsw_real_t tick(fsw_real_t t, fsw_real_t dt)
{
    t += dt;
    return (t > T_CAP_S) ? T_CAP_S : t;
}

static void set_nominal(fsw_modes_state_t *s, uint8_t m, bool *changed)
{
    if (s->nominal != m) {
        s->nominal = m;
        *changed = true;
    }
    s->t_cond_s = FSW_C(0.0);
    s->t_rate_s = FSW_C(0.0);
}

fsw_status_t fsw_modes_step(fsw_modes_state_t *s, const fsw_modes_in_t *in, fsw_modes_out_t *out)
{
    const fsw_modes_config_t *c;
    fsw_status_t st = FSW_OK;
    fsw_real_t dt = FSW_C(0.0);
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
    if (nonneg(in->dt_s)) {
        dt = in->dt_s;
    } else {
        st = FSW_ERR_INPUT;
    }
    rate_ok = nonneg(in->rate_norm_rad_s);
    err_ok = nonneg(in->att_err_rad);

    if (!in->b_valid || !in->att_valid) {
        s->t_cond_s = FSW_C(0.0);
        s->t_rate_s = FSW_C(0.0);
        s->t_fault_s = tick(s->t_fault_s, dt);
        if (s->t_fault_s >= c->fault_reset_s) {
            set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, &changed);
        }
    } else {
        s->t_fault_s = FSW_C(0.0);
        if (!rate_ok || !err_ok) {
            /* A bad number blocks every advance, not only its own test. */
            st = FSW_ERR_INPUT;
            rate_ok = false;
            err_ok = false;
        }
        if (s->nominal != (uint8_t)FSW_MODE_DETUMBLE) {
            /* Losing control shows first as a rate: back to B-dot. */
            s->t_rate_s = (rate_ok && in->rate_norm_rad_s > c->rate_detumble_enter_rad_s)
                              ? tick(s->t_rate_s, dt) : FSW_C(0.0);
            if (s->t_rate_s >= c->detumble_dwell_s && s->t_rate_s > FSW_C(0.0)) {
                set_nominal(s, (uint8_t)FSW_MODE_DETUMBLE, &changed);
            }
        }
        if (!changed) {
            switch (s->nominal) {
            case FSW_MODE_DETUMBLE:
                s->t_cond_s = (rate_ok && in->rate_norm_rad_s < c->rate_acq_enter_rad_s)
                                  ? tick(s->t_cond_s, dt) : FSW_C(0.0);
                if (s->t_cond_s >= c->acq_dwell_s && rate_ok && in->rate_norm_rad_s < c->rate_acq_enter_rad_s) {
                    set_nominal(s, (uint8_t)FSW_MODE_ACQUIRE, &changed);
                }
                break;
            case FSW_MODE_ACQUIRE:
                s->t_cond_s = (err_ok && in->att_err_rad < c->err_form_enter_rad)
                                  ? tick(s->t_cond_s, dt) : FSW_C(0.0);
                if (s->t_cond_s >= c->form_dwell_s && err_ok && in->att_err_rad < c->err_form_enter_rad) {
                    set_nominal(s, (uint8_t)FSW_MODE_FORMATION, &changed);
                }
                break;
            case FSW_MODE_FORMATION:
                s->t_cond_s = (err_ok && in->att_err_rad > c->err_form_exit_rad)
                                  ? tick(s->t_cond_s, dt) : FSW_C(0.0);
                if (s->t_cond_s >= c->form_exit_dwell_s && err_ok && in->att_err_rad > c->err_form_exit_rad) {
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
