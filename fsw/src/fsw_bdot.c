/* B-dot detumbling (fsw_bdot.h). */
#include "fsw_bdot.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define BDOT_MAGIC 0x42444f54u /* "BDOT" */

fsw_status_t fsw_bdot_config_default(fsw_bdot_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->gain_Am2_s_T = FSW_C(3e4);
    cfg->m_max_Am2 = FSW_C(0.3);
    cfg->spin_max_rad_s = FSW_C(0.1);
    return FSW_OK;
}

fsw_status_t fsw_bdot_config_check(const fsw_bdot_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (!(cfg->gain_Am2_s_T >= FSW_C(0.0) && fsw_isfinite(cfg->gain_Am2_s_T))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->m_max_Am2 > FSW_C(0.0) && fsw_isfinite(cfg->m_max_Am2))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->spin_max_rad_s >= FSW_C(0.0) && fsw_isfinite(cfg->spin_max_rad_s))) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_bdot_init(fsw_bdot_state_t *s, const fsw_bdot_config_t *cfg)
{
    fsw_status_t st;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_bdot_config_check(cfg);
    if (st != FSW_OK) {
        s->magic = 0u;
        return st;
    }
    s->cfg = *cfg;
    s->magic = BDOT_MAGIC;
    return FSW_OK;
}

fsw_status_t fsw_bdot_step(fsw_bdot_state_t *s, const fsw_bdot_in_t *in, fsw_bdot_out_t *out)
{
    fsw_vec3_t m, e;
    fsw_status_t st = FSW_OK;
    uint32_t faults = 0u;
    fsw_real_t spin;
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    out->dipole_Am2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    out->saturated = false;
    if (s->magic != BDOT_MAGIC) {
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }
    if (!in->dbdt_valid || !fsw_vec3_isfinite(&in->dbdt_T_s)) {
        out->faults = FSW_FAULT_MAG_INVALID;
        return FSW_ERR_INPUT;
    }
    e = in->dbdt_T_s;
    spin = fsw_vec3_isfinite(&in->spin_ref_rad_s) ? fsw_vec3_norm(&in->spin_ref_rad_s) : FSW_C(-1.0);
    if (!(spin >= FSW_C(0.0) && spin <= s->cfg.spin_max_rad_s)) {
        /* A bad reference must not stop detumbling: fall back to plain B-dot. */
        faults |= (uint32_t)FSW_FAULT_CONFIG;
        st = FSW_ERR_INPUT;
    } else if (spin > FSW_C(0.0)) {
        fsw_vec3_t wxb;
        if (!fsw_vec3_isfinite(&in->b_T)) {
            out->faults = FSW_FAULT_MAG_INVALID;
            return FSW_ERR_INPUT;
        }
        wxb = fsw_vec3_cross(&in->spin_ref_rad_s, &in->b_T);
        e = fsw_vec3_add(&e, &wxb);
    }
    m = fsw_vec3_scale(&e, -s->cfg.gain_Am2_s_T);
    /* Per axis, not direction-keeping: B-dot only needs each axis to oppose
     * its own dB/dt component, and clipping per axis keeps more authority. A
     * huge finite dB/dt times k can overflow to inf; the clamp maps it to
     * +-m_max with the right sign. */
    out->saturated = fsw_vec3_saturate_axis(&m, s->cfg.m_max_Am2, &out->dipole_Am2);
    out->faults = faults | (out->saturated ? (uint32_t)FSW_FAULT_CTRL_SAT : 0u);
    return st;
}

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_bdot_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_R("bdot_gain", fsw_bdot_config_t, gain_Am2_s_T, 0.0, 1e9)
};

const fsw_param_table_t fsw_bdot_params = FSW_PARAM_TABLE(PARAMS);
