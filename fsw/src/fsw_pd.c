/* PD magnetic attitude controller, paper (12) (fsw_pd.h). */
#include "fsw_pd.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define PD_MAGIC 0x50445f43u /* "PD_C" */

fsw_status_t fsw_pd_config_default(fsw_pd_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->k_w = FSW_C(6.2e4);
    cfg->k_a = FSW_C(24.0);
    cfg->m_max_Am2 = FSW_C(0.3);
    return FSW_OK;
}

fsw_status_t fsw_pd_config_check(const fsw_pd_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (!(cfg->k_w >= FSW_C(0.0) && fsw_isfinite(cfg->k_w))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->k_a >= FSW_C(0.0) && fsw_isfinite(cfg->k_a))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->m_max_Am2 > FSW_C(0.0) && fsw_isfinite(cfg->m_max_Am2))) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_pd_init(fsw_pd_state_t *s, const fsw_pd_config_t *cfg)
{
    fsw_status_t st;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_pd_config_check(cfg);
    if (st != FSW_OK) {
        s->magic = 0u;
        return st;
    }
    s->cfg = *cfg;
    s->magic = PD_MAGIC;
    return FSW_OK;
}

fsw_vec3_t fsw_pd_s_vector(const fsw_mat3_t *a)
{
    /* Paper indices are 1-based: a23 = m[1][2]. */
    return fsw_vec3(a->m[1][2] - a->m[2][1], a->m[2][0] - a->m[0][2], a->m[0][1] - a->m[1][0]);
}

fsw_mat3_t fsw_pd_body_target_dcm(const fsw_quat_t *q_body_orb, const fsw_quat_t *q_target_orb)
{
    const fsw_mat3_t a_bo = fsw_quat_to_dcm(q_body_orb);
    const fsw_mat3_t a_to = fsw_quat_to_dcm(q_target_orb);
    const fsw_mat3_t a_ot = fsw_mat3_transpose(&a_to);
    return fsw_mat3_mul(&a_bo, &a_ot);
}

fsw_status_t fsw_pd_step(fsw_pd_state_t *s, const fsw_pd_in_t *in, fsw_pd_out_t *out)
{
    fsw_quat_t qb, qt;
    fsw_mat3_t a;
    fsw_vec3_t m_rate, m_att, m;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    out->dipole_Am2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    out->s_vec = out->dipole_Am2;
    out->att_err_rad = FSW_C(0.0);
    out->saturated = false;
    out->faults = 0u;
    if (s->magic != PD_MAGIC) {
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }
    if (!in->b_valid || !fsw_vec3_isfinite(&in->b_body_T)) {
        out->faults |= FSW_FAULT_MAG_INVALID;
    }
    if (!in->att_valid || !fsw_vec3_isfinite(&in->rate_body_orb_rad_s)
        || fsw_quat_normalize(&in->q_body_orb, &qb) != FSW_OK
        || fsw_quat_normalize(&in->q_target_orb, &qt) != FSW_OK) {
        out->faults |= FSW_FAULT_ATT_INVALID;
    }
    if (out->faults != 0u) {
        return FSW_ERR_INPUT;
    }

    a = fsw_pd_body_target_dcm(&qb, &qt);
    out->s_vec = fsw_pd_s_vector(&a);
    out->att_err_rad = fsw_quat_angle_between(&qb, &qt);

    m_rate = fsw_vec3_cross(&in->b_body_T, &in->rate_body_orb_rad_s);
    m_rate = fsw_vec3_scale(&m_rate, -s->cfg.k_w);
    m_att = fsw_vec3_cross(&in->b_body_T, &out->s_vec);
    m_att = fsw_vec3_scale(&m_att, -s->cfg.k_a);
    m = fsw_vec3_add(&m_rate, &m_att);
    if (!fsw_vec3_isfinite(&m)) {
        /* Only an absurd (finite) rate or field gets here: the product
         * overflowed, and no direction can be trusted. */
        out->faults = FSW_FAULT_ATT_INVALID;
        return FSW_ERR_INPUT;
    }
    /* Direction-keeping: scaling all axes together preserves m's direction,
     * hence m stays perpendicular to B and the torque keeps the PD's
     * direction; per-axis clipping would turn the torque. */
    out->saturated = fsw_vec3_saturate_dir(&m, s->cfg.m_max_Am2, &out->dipole_Am2);
    if (out->saturated) {
        out->faults |= FSW_FAULT_CTRL_SAT;
    }
    return FSW_OK;
}
