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
#ifdef FSW_FIXED
    if (!(cfg->m_max_Am2 < FSW_BDOT_Q_LIMIT && cfg->spin_max_rad_s < FSW_BDOT_Q_LIMIT)
        || (cfg->gain_Am2_s_T > FSW_C(0.0) && cfg->gain_Am2_s_T * FSW_Q_FIELD_RANGE < cfg->m_max_Am2)) {
        s->magic = 0u;
        return FSW_ERR_CONFIG;
    }
#endif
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
#ifdef FSW_FIXED
    return fsw_bdot_step_fix(s, in, out);
#endif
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

/* ---- Fixed point (fsw_fix.h, docs/fixed-point.md) ------------------------ */

/* spin_ref x B in Q40: |spin| < 2^31 (Q24), |B| < 2^31 (Q40), each product
 * < 2^62 and their difference < 2^63. */
static fsw_qvec3_t cross_fix(const fsw_qvec3_t *w, const fsw_qvec3_t *b)
{
    fsw_qvec3_t r;
    int i;
    for (i = 0; i < 3; ++i) {
        const int j = (i + 1) % 3, k = (i + 2) % 3;
        const int64_t p = fsw_q_smull(w->v[j], b->v[k]) - fsw_q_smull(w->v[k], b->v[j]);
        r.v[i] = fsw_q_sat64(fsw_q_rshift(p, FSW_Q_RATE));
    }
    return r;
}

/* -k e in Q24 for k = mant 2^e2 (|mant| < 2^24) and e in Q40 (|e| < 2^31):
 * the product < 2^55 is shifted by 16 - e2. Beyond +-limit (Q24) the result
 * is only its sign: +-(limit + 1). */
static int64_t gain_fix(fsw_q_t mant, int e2, fsw_q_t e, fsw_q_t limit)
{
    const int64_t p = -fsw_q_smull(mant, e);
    const int n = FSW_Q_FIELD - FSW_Q_DIPOLE - e2;
    if (p == 0) {
        return 0;
    }
    if (n < 1) {
        /* k >= 2^39: any non-zero product is beyond every limit */
        return (p > 0) ? (int64_t)limit + 1 : -(int64_t)limit - 1;
    }
    return (n > 62) ? 0 : fsw_q_rshift(p, n);
}

fsw_status_t fsw_bdot_step_fix(fsw_bdot_state_t *s, const fsw_bdot_in_t *in, fsw_bdot_out_t *out)
{
    fsw_qvec3_t e, w, b;
    fsw_q_t k_mant, m_max, spin_max;
    int k_e2, i;
    fsw_status_t st = FSW_OK;
    uint32_t faults = 0u;
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    out->dipole_Am2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    out->saturated = false;
    if (s->magic != BDOT_MAGIC || fsw_q_decode(s->cfg.gain_Am2_s_T, &k_mant, &k_e2) != FSW_OK) {
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }
    /* init checked both below 128 (a state corrupted beyond saturates) */
    (void)fsw_q_from_real(s->cfg.m_max_Am2, FSW_Q_DIPOLE, &m_max);
    (void)fsw_q_from_real(s->cfg.spin_max_rad_s, FSW_Q_RATE, &spin_max);
    if (k_mant != 0 && gain_fix(k_mant, k_e2, FSW_Q_MIN, m_max) <= (int64_t)m_max) {
        /* k times the largest dB/dt does not reach m_max: a saturated dB/dt
         * would give a smaller command than the float law's */
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }
    /* A finite dB/dt beyond Q40 saturates: k dB/dt is then beyond m_max with
     * the same sign, as in the float law. */
    if (!in->dbdt_valid || fsw_qvec3_from_real(&in->dbdt_T_s, FSW_Q_FIELD, &e) == FSW_ERR_INPUT) {
        out->faults = FSW_FAULT_MAG_INVALID;
        return FSW_ERR_INPUT;
    }
    /* A spin reference beyond Q24 (128 rad/s) is beyond any spin_max. */
    if (fsw_qvec3_from_real(&in->spin_ref_rad_s, FSW_Q_RATE, &w) != FSW_OK
        || ((w.v[0] != 0 || w.v[1] != 0 || w.v[2] != 0) && fsw_q_norm2(&w) > (uint64_t)fsw_q_smull(spin_max, spin_max))) {
        faults |= (uint32_t)FSW_FAULT_CONFIG;
        st = FSW_ERR_INPUT;
    } else if (w.v[0] != 0 || w.v[1] != 0 || w.v[2] != 0) {
        fsw_qvec3_t wxb;
        if (fsw_qvec3_from_real(&in->b_T, FSW_Q_FIELD, &b) == FSW_ERR_INPUT) {
            out->faults = FSW_FAULT_MAG_INVALID;
            return FSW_ERR_INPUT;
        }
        wxb = cross_fix(&w, &b);
        for (i = 0; i < 3; ++i) {
            e.v[i] = fsw_q_add(e.v[i], wxb.v[i]);
        }
    }
    for (i = 0; i < 3; ++i) {
        /* The clamp to m_max comes before any narrowing, and a clamped axis
         * carries the configured float limit itself (no rounding above it). */
        const int64_t m = gain_fix(k_mant, k_e2, e.v[i], m_max);
        /* At m_max (Q24) already: its float value may round above m_max_Am2. */
        if (m != 0 && (m >= (int64_t)m_max || m <= -(int64_t)m_max)) {
            out->dipole_Am2.v[i] = (m > 0) ? s->cfg.m_max_Am2 : -s->cfg.m_max_Am2;
            out->saturated = true;
        } else {
            out->dipole_Am2.v[i] = fsw_q_to_real((fsw_q_t)m, FSW_Q_DIPOLE);
        }
    }
    out->faults = faults | (out->saturated ? (uint32_t)FSW_FAULT_CTRL_SAT : 0u);
    return st;
}
