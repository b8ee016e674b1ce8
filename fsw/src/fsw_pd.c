/* PD magnetic attitude controller, paper (12) (fsw_pd.h). */
#include "fsw_pd.h"
#include "fsw_math.h"
#include "fsw_libm.h"
#include "fsw_target.h"

#define PD_MAGIC 0x50445f43u /* "PD_C" */
/* |B|^2 below this (B < 0.1 nT) leaves nothing to push against: the terms
 * that divide by |B|^2 are skipped (zero dipole, as (12) gives for B = 0). */
#define PD_BB_MIN_T2 FSW_C(1e-20)

fsw_status_t fsw_pd_config_default(fsw_pd_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->k_w = FSW_C(6.2e4);
    cfg->k_a = FSW_C(24.0);
    cfg->m_max_Am2 = FSW_C(0.3);
    cfg->norm = 0u;
    cfg->b_ref_T = FSW_C(2.58e-5);
    cfg->gg_ff = 0u;
    cfg->inertia_kg_m2 = fsw_vec3(FSW_C(1.2e-2), FSW_C(1.1e-2), FSW_C(0.5e-2));
    cfg->k_i = FSW_C(0.0);
    cfg->i_max_Nm = FSW_C(1e-6);
    cfg->i_err_max_rad = FSW_C(0.5236);
    cfg->dt_s = FSW_C(1.0);
    cfg->reduced = 1u;
    cfg->law = 1u;
    cfg->alpha_wn_rad_s = FSW_C(0.02);
    cfg->alpha_zeta = FSW_C(0.8);
    cfg->alpha_eps = FSW_C(0.1);
    cfg->alpha_ti_s = FSW_C(0.0);
    cfg->alpha_q_roll = FSW_C(1.0);
    cfg->alpha_k_w = FSW_C(2.48e5);
    cfg->alpha_k_roll = FSW_C(0.0);
    return FSW_OK;
}

fsw_status_t fsw_pd_config_check(const fsw_pd_config_t *cfg)
{
    int i;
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
    if (cfg->norm > 1u || cfg->gg_ff > 1u || cfg->reduced > 1u || cfg->law > 1u) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->b_ref_T > FSW_C(1e-7) && cfg->b_ref_T < FSW_C(1e-3))) {
        return FSW_ERR_CONFIG;
    }
    for (i = 0; i < 3; ++i) {
        if (!(cfg->inertia_kg_m2.v[i] > FSW_C(0.0) && fsw_isfinite(cfg->inertia_kg_m2.v[i]))) {
            return FSW_ERR_CONFIG;
        }
    }
    if (!(cfg->k_i >= FSW_C(0.0) && fsw_isfinite(cfg->k_i))
        || !(cfg->i_max_Nm >= FSW_C(0.0) && fsw_isfinite(cfg->i_max_Nm))
        || !(cfg->i_err_max_rad >= FSW_C(0.0) && cfg->i_err_max_rad <= FSW_PI)
        || !(cfg->dt_s > FSW_C(0.0) && fsw_isfinite(cfg->dt_s))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->alpha_wn_rad_s > FSW_C(0.0) && cfg->alpha_wn_rad_s <= FSW_C(1.0))
        || !(cfg->alpha_zeta >= FSW_C(0.0) && cfg->alpha_zeta <= FSW_C(10.0))
        || !(cfg->alpha_eps > FSW_C(0.0) && cfg->alpha_eps <= FSW_C(10.0))
        || !(cfg->alpha_ti_s >= FSW_C(0.0) && cfg->alpha_ti_s <= FSW_C(1e6))
        || !(cfg->alpha_q_roll >= FSW_C(0.01) && cfg->alpha_q_roll <= FSW_C(1e4))
        || !(cfg->alpha_k_w >= FSW_C(0.0) && fsw_isfinite(cfg->alpha_k_w))
        || !(cfg->alpha_k_roll >= FSW_C(0.0) && fsw_isfinite(cfg->alpha_k_roll))) {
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
    s->s_int_s = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    s->e_int_rad_s = FSW_C(0.0);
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

fsw_vec3_t fsw_pd_hold_torque(const fsw_quat_t *q_att_orb, fsw_real_t omega0_rad_s,
                              const fsw_vec3_t *inertia_kg_m2)
{
    const fsw_mat3_t a = fsw_quat_to_dcm(q_att_orb);
    const fsw_real_t w2 = omega0_rad_s * omega0_rad_s;
    fsw_vec3_t e2, e3, je2, je3, g2, g3;
    int i;
    for (i = 0; i < 3; ++i) {
        e2.v[i] = a.m[i][1];
        e3.v[i] = a.m[i][2];
        je2.v[i] = inertia_kg_m2->v[i] * e2.v[i];
        je3.v[i] = inertia_kg_m2->v[i] * e3.v[i];
    }
    /* Held fixed in the orbital frame the body turns inertially at w0 e2,
     * so Euler's equation needs w0^2 e2 x J e2 = M_gg + M_ctrl. */
    g2 = fsw_vec3_cross(&e2, &je2);
    g3 = fsw_vec3_cross(&e3, &je3);
    g2 = fsw_vec3_scale(&g2, w2);
    g3 = fsw_vec3_scale(&g3, FSW_C(3.0) * w2);
    return fsw_vec3_sub(&g2, &g3);
}

/* Alpha, its error against the target's and the axis n_b (body) that
 * raises it, plus the centripetal term (A n_orb').Omega of alpha'':
 * alpha'' = n_b.Omega' + (A n_orb').Omega couples the free rates into alpha
 * away from 0 and 90 deg, so the law cancels it with the known part. */
static void alpha_geometry(const fsw_mat3_t *a, const fsw_quat_t *qt, const fsw_vec3_t *om, fsw_real_t *e,
                           fsw_vec3_t *n_b, fsw_real_t *kin)
{
    fsw_vec3_t zb, n_orb;
    fsw_real_t cx, sx, sgn, alpha, alpha_t;

    zb = fsw_vec3(a->m[2][0], a->m[2][1], a->m[2][2]);
    cx = zb.v[0];
    sgn = (cx < FSW_C(0.0)) ? -FSW_C(1.0) : FSW_C(1.0);
    sx = fsw_sqrt(zb.v[1] * zb.v[1] + zb.v[2] * zb.v[2]);
    alpha = fsw_atan2(sx, fsw_fabs(cx));
    if (!fsw_target_alpha_of_attitude(qt, &alpha_t)) {
        alpha_t = FSW_C(0.5) * FSW_PI;
    }
    /* x_orb x zb / |.|, signed for the folded end: turning about it raises alpha. */
    if (sx > FSW_C(1e-3)) {
        n_orb = fsw_vec3(FSW_C(0.0), -sgn * zb.v[2] / sx, sgn * zb.v[1] / sx);
    } else {
        n_orb = fsw_vec3(FSW_C(0.0), -sgn, FSW_C(0.0));
    }
    *n_b = fsw_mat3_mul_vec(a, &n_orb);
    *e = alpha - alpha_t;
    *kin = FSW_C(0.0);
    if (sx > FSW_C(1e-3)) {
        const fsw_vec3_t w_orb = fsw_mat3_tmul_vec(a, om);
        const fsw_vec3_t zd = fsw_vec3_cross(&w_orb, &zb);
        const fsw_real_t sd = (zb.v[1] * zd.v[1] + zb.v[2] * zd.v[2]) / sx;
        fsw_vec3_t nd = fsw_vec3(FSW_C(0.0), -sgn * zd.v[2] / sx - n_orb.v[1] * sd / sx,
                                 sgn * zd.v[1] / sx - n_orb.v[2] * sd / sx);
        *kin = fsw_vec3_dot(&nd, &w_orb);
    }
}

/* Known part f of Omega' (Euler in the orbital frame): gravity gradient,
 * gyroscopic and transport terms, so that the servo sees only the unknown;
 * ff_Nm = -J f is the torque that cancels it (telemetry). Both stay zero
 * without a plausible orbit rate. */
static void alpha_known_accel(const fsw_pd_config_t *c, const fsw_mat3_t *a, const fsw_vec3_t *om,
                              fsw_real_t omega0_rad_s, fsw_vec3_t *f, fsw_vec3_t *ff_Nm)
{
    int i;
    *f = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    *ff_Nm = *f;
    if (fsw_isfinite(omega0_rad_s) && omega0_rad_s > FSW_C(0.0) && omega0_rad_s < FSW_C(0.1)) {
        const fsw_real_t w0 = omega0_rad_s;
        fsw_vec3_t e2, e3, je3, w, jw, t1, t2;
        for (i = 0; i < 3; ++i) {
            e2.v[i] = a->m[i][1];
            e3.v[i] = a->m[i][2];
            je3.v[i] = c->inertia_kg_m2.v[i] * e3.v[i];
        }
        w = fsw_vec3_scale(&e2, w0);
        w = fsw_vec3_add(om, &w);
        for (i = 0; i < 3; ++i) {
            jw.v[i] = c->inertia_kg_m2.v[i] * w.v[i];
        }
        t1 = fsw_vec3_cross(&e3, &je3);
        *f = fsw_vec3_scale(&t1, FSW_C(3.0) * w0 * w0);
        t1 = fsw_vec3_cross(&w, &jw);
        *f = fsw_vec3_sub(f, &t1);
        t2 = fsw_vec3_cross(&e2, om);
        for (i = 0; i < 3; ++i) {
            f->v[i] = f->v[i] / c->inertia_kg_m2.v[i] - w0 * t2.v[i];
        }
        for (i = 0; i < 3; ++i) {
            ff_Nm->v[i] = -c->inertia_kg_m2.v[i] * f->v[i];
        }
    }
}

/* Integral acceleration of the alpha servo; *e_int_new is the candidate
 * integral, committed by the caller only when the torquers are not at
 * their limit. */
static fsw_real_t alpha_integral(const fsw_pd_state_t *s, fsw_real_t e, fsw_real_t wn2, fsw_real_t *e_int_new)
{
    const fsw_pd_config_t *c = &s->cfg;
    fsw_real_t j_min, a_i = FSW_C(0.0);
    int i;
    *e_int_new = s->e_int_rad_s;
    if (c->alpha_ti_s > FSW_C(0.0)) {
        j_min = c->inertia_kg_m2.v[0];
        for (i = 1; i < 3; ++i) {
            j_min = (c->inertia_kg_m2.v[i] < j_min) ? c->inertia_kg_m2.v[i] : j_min;
        }
        if (fsw_fabs(e) < c->i_err_max_rad) {
            /* Anti-windup: the integral acceleration stays within i_max / J_min. */
            const fsw_real_t lim = c->i_max_Nm * c->alpha_ti_s / (j_min * wn2);
            *e_int_new = fsw_clamp(*e_int_new + e * c->dt_s, -lim, lim);
        }
        a_i = wn2 * *e_int_new / c->alpha_ti_s;
    }
    return a_i;
}

/* tau = tau_d + Q^-1 (mu b + nu g): the torque closest to tau_d (rate
 * damping on every axis) in the metric Q = diag(1, 1, q_roll) with
 * b.tau = 0 and g.tau = a_n (softened by eps near b || g). q_roll > 1
 * keeps the alpha channel's corrections off the roll axis, which only
 * the weak damping would otherwise hold. */
static void alpha_torque(const fsw_pd_config_t *c, const fsw_vec3_t *b_body_T, fsw_real_t bb, const fsw_vec3_t *om,
                         const fsw_vec3_t *om_ref, const fsw_vec3_t *g, fsw_real_t a_n, fsw_vec3_t *tau_Nm)
{
    fsw_vec3_t bhat, tmp, td, qb_, qg, w_err;

    bhat = fsw_vec3_scale(b_body_T, FSW_C(1.0) / fsw_sqrt(bb));
    w_err = fsw_vec3_sub(om, om_ref);
    td = fsw_vec3_scale(&w_err, -c->alpha_k_w * c->b_ref_T * c->b_ref_T);
    td.v[2] -= c->alpha_k_roll * c->b_ref_T * c->b_ref_T * w_err.v[2];
    qb_ = bhat;
    qg = *g;
    qb_.v[2] /= c->alpha_q_roll;
    qg.v[2] /= c->alpha_q_roll;
    {
        const fsw_real_t m11 = fsw_vec3_dot(&bhat, &qb_);
        const fsw_real_t m12 = fsw_vec3_dot(&bhat, &qg);
        const fsw_real_t m22 = fsw_vec3_dot(g, &qg) * (FSW_C(1.0) + c->alpha_eps);
        const fsw_real_t r1 = -fsw_vec3_dot(&bhat, &td);
        const fsw_real_t r2 = a_n - fsw_vec3_dot(g, &td);
        const fsw_real_t det = m11 * m22 - m12 * m12;
        fsw_real_t mu = FSW_C(0.0), nu = FSW_C(0.0);
        if (det > FSW_C(0.0)) {
            mu = (r1 * m22 - m12 * r2) / det;
            nu = (m11 * r2 - m12 * r1) / det;
        }
        tmp = fsw_vec3_scale(&qb_, mu);
        *tau_Nm = fsw_vec3_add(&td, &tmp);
        tmp = fsw_vec3_scale(&qg, nu);
        *tau_Nm = fsw_vec3_add(tau_Nm, &tmp);
    }
}

/* Law 1 (alpha priority, docs/fsw-pd.md). Drag depends only on alpha, so one
 * angular acceleration matters: about n, the axis that turns the long axis
 * away from the flow line (alpha' = n.Omega). A torque tau across B gives it
 * the acceleration n.J^-1 tau = g.tau, g = J^-1 n; the smallest such tau is
 * along P g (P = I - b b^T), and exists whenever B is not along g, instead
 * of only on average over the field's sweep as for (12). The other direction
 * across B, h = b x g, does not touch alpha and damps the free rates. */
static void alpha_law(const fsw_pd_state_t *s, const fsw_pd_in_t *in, const fsw_vec3_t *om_ref,
                      const fsw_quat_t *qb, const fsw_quat_t *qt, fsw_real_t bb, fsw_real_t *e_int_new,
                      fsw_vec3_t *tau_Nm, fsw_vec3_t *ff_Nm, fsw_vec3_t *i_Nm)
{
    const fsw_pd_config_t *c = &s->cfg;
    const fsw_mat3_t a = fsw_quat_to_dcm(qb);
    const fsw_vec3_t *om = &in->rate_body_orb_rad_s;
    fsw_vec3_t n_b, g, f;
    fsw_real_t e, a_n, wn2, a_i, kin;
    int i;

    alpha_geometry(&a, qt, om, &e, &n_b, &kin);
    alpha_known_accel(c, &a, om, in->omega0_rad_s, &f, ff_Nm);
    wn2 = c->alpha_wn_rad_s * c->alpha_wn_rad_s;
    a_i = alpha_integral(s, e, wn2, e_int_new);
    a_n = -wn2 * e - FSW_C(2.0) * c->alpha_zeta * c->alpha_wn_rad_s * fsw_vec3_dot(&n_b, om)
        - fsw_vec3_dot(&n_b, &f) - kin - a_i;
    for (i = 0; i < 3; ++i) {
        g.v[i] = n_b.v[i] / c->inertia_kg_m2.v[i];
        i_Nm->v[i] = -a_i * c->inertia_kg_m2.v[i] * n_b.v[i];
    }
    alpha_torque(c, &in->b_body_T, bb, om, om_ref, &g, a_n, tau_Nm);
}

/* Law 0, the paper's PD (12) on the S vector, with its integral. Returns
 * whether the integral may be committed; *z_new is the candidate. */
static bool s_law(const fsw_pd_state_t *s, const fsw_pd_in_t *in, const fsw_quat_t *qt, fsw_real_t bb,
                  fsw_pd_out_t *out, fsw_vec3_t *z_new, fsw_vec3_t *m)
{
    fsw_vec3_t t_des, tmp;
    fsw_real_t scale;
    bool integrate;
    int i;

    /* Integral of S, only near the target (a guidance step would otherwise
     * wind it up) and clamped so that its torque at b_ref stays within i_max. */
    *z_new = s->s_int_s;
    integrate = s->cfg.k_i > FSW_C(0.0) && out->att_err_rad < s->cfg.i_err_max_rad;
    if (integrate) {
        const fsw_real_t lim = s->cfg.i_max_Nm / (s->cfg.k_i * s->cfg.b_ref_T * s->cfg.b_ref_T);
        for (i = 0; i < 3; ++i) {
            z_new->v[i] = fsw_clamp(z_new->v[i] + out->s_vec.v[i] * s->cfg.dt_s, -lim, lim);
        }
    }

    /* (12): m = -B x (k_w Omega + k_a S [+ k_i int S]) [x b_ref^2/|B|^2]. */
    t_des = fsw_vec3_scale(&in->rate_body_orb_rad_s, s->cfg.k_w);
    tmp = fsw_vec3_scale(&out->s_vec, s->cfg.k_a);
    t_des = fsw_vec3_add(&t_des, &tmp);
    tmp = fsw_vec3_scale(z_new, s->cfg.k_i);
    t_des = fsw_vec3_add(&t_des, &tmp);
    scale = (s->cfg.norm != 0u) ? -(s->cfg.b_ref_T * s->cfg.b_ref_T) / bb : -FSW_C(1.0);
    *m = fsw_vec3_cross(&in->b_body_T, &t_des);
    *m = fsw_vec3_scale(m, scale);
    if (s->cfg.gg_ff != 0u && fsw_isfinite(in->omega0_rad_s) && in->omega0_rad_s > FSW_C(0.0)
        && in->omega0_rad_s < FSW_C(0.1)) {
        /* m x B = M - (M.b) b for m = B x M / |B|^2: the part of the hold
         * torque across B is applied exactly; the part along B cannot be. */
        out->ff_torque_Nm = fsw_pd_hold_torque(qt, in->omega0_rad_s, &s->cfg.inertia_kg_m2);
        tmp = fsw_vec3_cross(&in->b_body_T, &out->ff_torque_Nm);
        tmp = fsw_vec3_scale(&tmp, FSW_C(1.0) / bb);
        *m = fsw_vec3_add(m, &tmp);
    }
    return integrate;
}

fsw_status_t fsw_pd_step(fsw_pd_state_t *s, const fsw_pd_in_t *in, fsw_pd_out_t *out)
{
    fsw_quat_t qb, qt;
    fsw_mat3_t a;
    fsw_vec3_t z_new, m;
    fsw_vec3_t om_ref;
    fsw_real_t bb, e_new;
    fsw_status_t st = FSW_OK;
    bool integrate;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    out->dipole_Am2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    out->s_vec = out->dipole_Am2;
    out->ff_torque_Nm = out->dipole_Am2;
    out->i_torque_Nm = out->dipole_Am2;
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
    om_ref = in->rate_ref_rad_s;
    if (!(fsw_vec3_dot(&om_ref, &om_ref) <= FSW_PD_RATE_REF_MAX_RAD_S * FSW_PD_RATE_REF_MAX_RAD_S)) {
        /* Beyond any reference the config allows, or not finite (NaN fails the
         * test, inf and overflow exceed it): hold rest instead. */
        om_ref = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        out->faults |= FSW_FAULT_CONFIG;
        st = FSW_ERR_INPUT;
    }

    a = fsw_pd_body_target_dcm(&qb, &qt);
    out->s_vec = fsw_pd_s_vector(&a);
    out->att_err_rad = fsw_quat_angle_between(&qb, &qt);
    bb = fsw_vec3_dot(&in->b_body_T, &in->b_body_T);
    if (bb < PD_BB_MIN_T2) {
        return st;
    }
    if (!fsw_isfinite(bb)) {
        /* An absurd (finite) field: |B|^2 overflowed, no direction to trust. */
        out->faults = FSW_FAULT_ATT_INVALID;
        return FSW_ERR_INPUT;
    }

    e_new = s->e_int_rad_s;
    if (s->cfg.law == 1u) {
        fsw_vec3_t tau;
        alpha_law(s, in, &om_ref, &qb, &qt, bb, &e_new, &tau, &out->ff_torque_Nm, &out->i_torque_Nm);
        m = fsw_vec3_cross(&in->b_body_T, &tau);
        m = fsw_vec3_scale(&m, FSW_C(1.0) / bb);
        integrate = s->cfg.alpha_ti_s > FSW_C(0.0);
        z_new = s->s_int_s;
    } else {
        integrate = s_law(s, in, &qt, bb, out, &z_new, &m);
    }
    if (!fsw_vec3_isfinite(&m)) {
        /* Only an absurd (finite) rate or field gets here: the product
         * overflowed, and no direction can be trusted. */
        out->faults = FSW_FAULT_ATT_INVALID;
        out->ff_torque_Nm = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        return FSW_ERR_INPUT;
    }
    /* Direction-keeping: scaling all axes together preserves m's direction,
     * hence m stays perpendicular to B and the torque keeps the PD's
     * direction; per-axis clipping would turn the torque. */
    out->saturated = fsw_vec3_saturate_dir(&m, s->cfg.m_max_Am2, &out->dipole_Am2);
    if (out->saturated) {
        out->faults |= FSW_FAULT_CTRL_SAT;
    } else if (integrate) {
        /* Anti-windup: no integration while the torquers are at their limit. */
        s->s_int_s = z_new;
        s->e_int_rad_s = e_new;
    }
    if (s->cfg.law == 0u) {
        out->i_torque_Nm = fsw_vec3_scale(&s->s_int_s, s->cfg.k_i * s->cfg.b_ref_T * s->cfg.b_ref_T);
    }
    return st;
}

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_pd_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_R("pd_k_w", fsw_pd_config_t, k_w, 0.0, 1e10),
    FSW_PARAM_R("pd_k_a", fsw_pd_config_t, k_a, 0.0, 1e9),
    FSW_PARAM_U8("pd_norm", fsw_pd_config_t, norm, 0.0, 1.0),
    FSW_PARAM_R("pd_b_ref_T", fsw_pd_config_t, b_ref_T, 1e-6, 1e-4),
    FSW_PARAM_U8("pd_gg_ff", fsw_pd_config_t, gg_ff, 0.0, 1.0),
    FSW_PARAM_R("pd_k_i", fsw_pd_config_t, k_i, 0.0, 1e9),
    FSW_PARAM_R("pd_i_max_Nm", fsw_pd_config_t, i_max_Nm, 0.0, 1e-3),
    FSW_PARAM_R("pd_i_err_max_rad", fsw_pd_config_t, i_err_max_rad, 0.0, 3.141592653589793),
    FSW_PARAM_U8("pd_reduced", fsw_pd_config_t, reduced, 0.0, 1.0),
    FSW_PARAM_U8("pd_law", fsw_pd_config_t, law, 0.0, 1.0),
    FSW_PARAM_R("pd_alpha_wn_rad_s", fsw_pd_config_t, alpha_wn_rad_s, 1e-5, 1.0),
    FSW_PARAM_R("pd_alpha_zeta", fsw_pd_config_t, alpha_zeta, 0.0, 10.0),
    FSW_PARAM_R("pd_alpha_eps", fsw_pd_config_t, alpha_eps, 1e-4, 10.0),
    FSW_PARAM_R("pd_alpha_ti_s", fsw_pd_config_t, alpha_ti_s, 0.0, 1e6),
    FSW_PARAM_R("pd_alpha_q_roll", fsw_pd_config_t, alpha_q_roll, 0.01, 1e4),
    FSW_PARAM_R("pd_alpha_k_roll", fsw_pd_config_t, alpha_k_roll, 0.0, 1e10),
    FSW_PARAM_R("pd_alpha_k_w", fsw_pd_config_t, alpha_k_w, 0.0, 1e10)
};

const fsw_param_table_t fsw_pd_params = FSW_PARAM_TABLE(PARAMS);
