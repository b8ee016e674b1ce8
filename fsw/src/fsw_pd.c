/* PD magnetic attitude controller, paper (12) (fsw_pd.h). */
#include "fsw_pd.h"
#include "fsw_math.h"
#include "fsw_libm.h"
#include "fsw_target.h"

#define PD_MAGIC 0x50445f43u /* "PD_C" */
/* |B|^2 below this (B < 0.1 nT) leaves nothing to push against: the terms
 * that divide by |B|^2 are skipped (zero dipole, as (12) gives for B = 0). */
#define PD_BB_MIN_T2 FSW_C(1e-20)

static void pd_q_init(fsw_pd_q_t *q, const fsw_pd_config_t *c);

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
    pd_q_init(&s->q, cfg);
#ifdef FSW_FIXED
    if (cfg->law == 1u && cfg->alpha_ti_s == FSW_C(0.0) && s->q.ok == 0u) {
        /* law 1 beyond the fixed-point formats (docs/fixed-point.md) */
        s->magic = 0u;
        return FSW_ERR_CONFIG;
    }
#endif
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


/* The output of a step that commands nothing: zero dipole, torques and error,
 * no faults yet (both the float and the fixed-point steps start from it). */
static void pd_out_clear(fsw_pd_out_t *out)
{
    out->dipole_Am2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    out->s_vec = out->dipole_Am2;
    out->ff_torque_Nm = out->dipole_Am2;
    out->i_torque_Nm = out->dipole_Am2;
    out->att_err_rad = FSW_C(0.0);
    out->saturated = false;
    out->faults = 0u;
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

#ifdef FSW_FIXED
    if (s != 0 && s->magic == PD_MAGIC && s->q.ok != 0u) {
        return fsw_pd_step_fix(s, in, out);
    }
#endif
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    pd_out_clear(out);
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

/* ---- Fixed point (fsw_fixmath.h, docs/fixed-point.md) -------------------- */

/* Formats of law 1's fixed-point step. 64-bit intermediates (accelerations,
 * torques) are narrowed to 30 significant bits before they multiply. */
#define QU FSW_QM_UNIT  /* quaternions, DCM, unit vectors, angles: Q30 */
/* Rates [rad/s] in Q(fw), fw per step from the largest of Omega, its
 * reference and w0 (that one in [2^27, 2^28)): 28 bits at any rate, and the
 * sums (|w| <= (sqrt 3 + 1) max) and nd sx (2 |w|, in Q(fw - 1)) fit; fw <= 25
 * (4 rad/s), where larger rates are held to +-4 rad/s per axis. */
#define QW_MAX 25
#define QAC 44          /* angular accelerations [rad/s^2], 64-bit: LSB 5.7e-14, up to 1.3e5 */
#define QT 52           /* torques [N m], 64-bit: LSB 2.2e-16 N m, up to 512 N m */
#define QFF 44          /* the fed-forward torque (telemetry) [N m], 64-bit */
#define QS 29           /* S and the attitude error (up to 2 and pi) */
#define QM 29           /* the 2x2 system's entries (up to 2) */
#define PDQ_W_MAX ((fsw_q_t)1 << 30) /* 4 rad/s in Q28 */
/* FSW_NORM_EPS^2 = 1e-24, PD_BB_MIN_T2 = 1e-20 and 2^128 (2^1024) as m 2^e, m in [2^31, 2^32) */
#define PDQ_EPS2_M 2596148429u
#define PDQ_EPS2_E (-111)
#define PDQ_BB_MIN_M 3169126501u
#define PDQ_BB_MIN_E (-98)
#ifdef FSW_REAL_DOUBLE
#define PDQ_OVF_E (1024 - 31)
#else
#define PDQ_OVF_E (128 - 31)
#endif
/* |ref|^2 <= the float law's FSW_PD_RATE_REF_MAX^2 (rounded as it rounds
 * it) as n < (m + 1) 2^e on 32 bits, and sx > 1e-3 as sx^2 > 1e-6 in Q60 */
#ifdef FSW_REAL_DOUBLE
#define PDQ_REF_MAX2_M 2748779070u
#else
#define PDQ_REF_MAX2_M 2748779265u
#endif
#define PDQ_REF_MAX2_E (-38)
#define PDQ_SS_MIN INT64_C(1152921504607)

/* The cyclic successors of an axis (no division on the M0+). */
static const int PDQ_J[3] = {1, 2, 0};
static const int PDQ_K[3] = {2, 0, 1};

static fsw_q_t sat(int64_t x) { return fsw_q_sat64(x); }
static fsw_q_t mulq(fsw_q_t a, fsw_q_t b, int n) { return sat(fsw_q_mul(a, b, n)); }

/* Law 1's constants, in every build; ok only where the formats hold them:
 * J_max/J_min <= 1024 (Euler ratios, J_min/J_i), q_roll >= 1 and eps <= 1
 * (the 2x2 system's entries below 2), the rate damping below 1 N m s/rad
 * (torques of 4 rad/s stay far inside Q52). */
static void pd_q_init(fsw_pd_q_t *q, const fsw_pd_config_t *c)
{
    const fsw_real_t *j = c->inertia_kg_m2.v;
    const fsw_real_t b2 = c->b_ref_T * c->b_ref_T;
    const fsw_real_t kw = -c->alpha_k_w * c->b_ref_T * c->b_ref_T;
    fsw_real_t jmin = j[0], jmax = j[0];
    int i;
    bool ok = c->law == 1u && c->alpha_ti_s == FSW_C(0.0);
    for (i = 1; i < 3; ++i) {
        jmin = (j[i] < jmin) ? j[i] : jmin;
        jmax = (j[i] > jmax) ? j[i] : jmax;
    }
    ok = ok && jmax <= FSW_C(1024.0) * jmin && c->alpha_q_roll >= FSW_C(1.0) && c->alpha_eps <= FSW_C(1.0)
      && (c->alpha_k_w + c->alpha_k_roll) * b2 < FSW_C(1.0);
    (void)memset(q, 0, sizeof *q);
    if (!ok) {
        return;
    }
    for (i = 0; i < 3; ++i) {
        const int jj = PDQ_J[i], kk = PDQ_K[i];
        (void)fsw_q_from_real(jmin / j[i], QU, &q->jn[i]);
        (void)fsw_qm_k((j[kk] - j[jj]) / j[i], &q->c[i]);
        (void)fsw_qm_k(j[i], &q->j[i]);
        (void)fsw_qm_k(kw, &q->kw[i]);
    }
    (void)fsw_qm_k(kw - c->alpha_k_roll * c->b_ref_T * c->b_ref_T, &q->kw[2]);
    (void)fsw_qm_k(jmin, &q->jmin);
    (void)fsw_qm_k(c->alpha_wn_rad_s * c->alpha_wn_rad_s, &q->wn2);
    (void)fsw_qm_k(FSW_C(2.0) * c->alpha_zeta * c->alpha_wn_rad_s, &q->z2wn);
    (void)fsw_qm_k(FSW_C(1.0) + c->alpha_eps, &q->eps1);
    (void)fsw_qm_k(FSW_C(1.0) / c->alpha_q_roll, &q->iq);
    (void)fsw_qm_k(c->m_max_Am2, &q->m_max);
    q->ok = 1u;
}

/* The unit quaternion (w >= 0) in Q30; false where the float's
 * fsw_quat_normalize fails (NaN/inf, |q| < FSW_NORM_EPS, |q| overflowing). */
static bool quat_fix(const fsw_quat_t *q, fsw_q_t u[4])
{
    fsw_real_t x[4];
    uint64_t n2 = 0u;
    uint32_t r;
    int f, e, i;
    bool neg;
    /* element by element (an initialiser is a byte-wise memcpy on the M0+) */
    x[0] = q->x;
    x[1] = q->y;
    x[2] = q->z;
    x[3] = q->w;
    if (fsw_qm_from_real_block(x, 4, u, &f) != FSW_OK) {
        return false;
    }
    for (i = 0; i < 4; ++i) {
        n2 += (uint64_t)fsw_q_smull(u[i], u[i]); /* each <= 2^60 */
    }
    if (fsw_qm_below(n2, -2 * f, PDQ_EPS2_M, PDQ_EPS2_E) || !fsw_qm_below(n2, -2 * f, 0x80000000u, PDQ_OVF_E)) {
        return false;
    }
    r = fsw_qm_rsqrt(n2, &e);
    /* w >= 0 (q and -q are one rotation; a w that rounds to 0 keeps its q) */
    neg = u[3] < 0;
    for (i = 0; i < 4; ++i) {
        const int64_t p = fsw_q_smull(u[i], (int32_t)r);
        u[i] = sat(fsw_qm_shift(neg ? -p : p, e - QU));
    }
    return true;
}

/* A(q) in Q30 (each product <= 2^60, sums of four <= 2^62). */
static void dcm_fix(const fsw_q_t u[4], fsw_q_t a[3][3])
{
    const fsw_q_t x = u[0], y = u[1], z = u[2], w = u[3];
    const int64_t xx = fsw_q_smull(x, x), yy = fsw_q_smull(y, y), zz = fsw_q_smull(z, z), ww = fsw_q_smull(w, w);
    const int64_t xy = fsw_q_smull(x, y), xz = fsw_q_smull(x, z), yz = fsw_q_smull(y, z);
    const int64_t wx = fsw_q_smull(w, x), wy = fsw_q_smull(w, y), wz = fsw_q_smull(w, z);
    a[0][0] = sat(fsw_q_rshift(ww + xx - yy - zz, QU));
    a[0][1] = sat(fsw_q_rshift(xy + wz, QU - 1));
    a[0][2] = sat(fsw_q_rshift(xz - wy, QU - 1));
    a[1][0] = sat(fsw_q_rshift(xy - wz, QU - 1));
    a[1][1] = sat(fsw_q_rshift(ww - xx + yy - zz, QU));
    a[1][2] = sat(fsw_q_rshift(yz + wx, QU - 1));
    a[2][0] = sat(fsw_q_rshift(xz + wy, QU - 1));
    a[2][1] = sat(fsw_q_rshift(yz - wx, QU - 1));
    a[2][2] = sat(fsw_q_rshift(ww - xx - yy + zz, QU));
}

/* sqrt of a Q60 sum of squares, in Q30 (with its reciprocal's r 2^-e). */
static fsw_q_t sqrt_fix(uint64_t ss, uint32_t *r, int *e)
{
    *r = fsw_qm_rsqrt(ss, e);
    return sat(fsw_qm_mul64((int64_t)ss, 0, (int32_t)*r, *e, 0));
}

/* S = 4 w_r v_r and the angle 2 atan2(|v_r|, |w_r|) of q_r = qb (x) qt^-1,
 * A(q_r) = A_body_target: the float's 2 acos(|qb.qt|) without its loss of
 * half the digits near 0. */
static void s_err_fix(const fsw_q_t p[4], const fsw_q_t t[4], fsw_pd_out_t *out)
{
    const fsw_q_t qx = -t[0], qy = -t[1], qz = -t[2], qw = t[3];
    fsw_q_t v[3], w;
    uint64_t n2 = 0u;
    uint32_t r;
    int e, i;
    v[0] = sat(fsw_q_rshift(fsw_q_smull(p[3], qx) + fsw_q_smull(qw, p[0]) - fsw_q_smull(p[1], qz) + fsw_q_smull(p[2], qy), QU));
    v[1] = sat(fsw_q_rshift(fsw_q_smull(p[3], qy) + fsw_q_smull(qw, p[1]) - fsw_q_smull(p[2], qx) + fsw_q_smull(p[0], qz), QU));
    v[2] = sat(fsw_q_rshift(fsw_q_smull(p[3], qz) + fsw_q_smull(qw, p[2]) - fsw_q_smull(p[0], qy) + fsw_q_smull(p[1], qx), QU));
    w = sat(fsw_q_rshift(fsw_q_smull(p[3], qw) - fsw_q_smull(p[0], qx) - fsw_q_smull(p[1], qy) - fsw_q_smull(p[2], qz), QU));
    for (i = 0; i < 3; ++i) {
        n2 += (uint64_t)fsw_q_smull(v[i], v[i]);
        out->s_vec.v[i] = fsw_q_to_real(sat(fsw_q_mul(w, v[i], 2 * QU - 2 - QS)), QS);
    }
    /* 2 theta/2 in Q29 is theta/2 in Q30 */
    out->att_err_rad = fsw_q_to_real(fsw_qm_atan2_unit(sqrt_fix(n2, &r, &e), (w < 0) ? -w : w), QS);
}

/* alpha_geometry in fixed point: the alpha error e (Q30), n_b (Q30) and the
 * centripetal term kin (Q40). alpha_t is the target's alpha (Q30). */
static void geometry_fix(fsw_q_t a[3][3], fsw_q_t alpha_t, const fsw_q_t om[3], int fw, fsw_q_t *e,
                         fsw_q_t n_b[3], int64_t *kin)
{
    const fsw_q_t cx = a[2][0], sgn = (cx < 0) ? -1 : 1;
    const int64_t ss = fsw_q_smull(a[2][1], a[2][1]) + fsw_q_smull(a[2][2], a[2][2]);
    fsw_q_t n1, n2, sx;
    uint32_t r;
    int er, i;
    sx = sqrt_fix((uint64_t)ss, &r, &er);
    *e = fsw_qm_atan2_unit(sx, (cx < 0) ? -cx : cx) - alpha_t;
    *kin = 0;
    if (ss <= PDQ_SS_MIN) {
        n1 = -sgn * ((fsw_q_t)1 << QU);
        n2 = 0;
    } else {
        /* (zb_y, zb_z) / sx, a unit vector */
        const fsw_q_t u1 = sat(fsw_qm_shift(fsw_q_smull(a[2][1], (int32_t)r), er - QU));
        const fsw_q_t u2 = sat(fsw_qm_shift(fsw_q_smull(a[2][2], (int32_t)r), er - QU));
        fsw_q_t w[3], zd1, zd2, sd, p1, p2;
        n1 = -sgn * u2;
        n2 = sgn * u1;
        for (i = 0; i < 3; ++i) {
            w[i] = sat(fsw_q_rshift(fsw_q_smull(a[0][i], om[0]) + fsw_q_smull(a[1][i], om[1])
                                    + fsw_q_smull(a[2][i], om[2]), QU));
        }
        /* zd = w_orb x zb (y, z), sd = d sx / dt: |.| <= |w| < 2^29.5 */
        zd1 = sat(fsw_q_rshift(fsw_q_smull(w[2], a[2][0]) - fsw_q_smull(w[0], a[2][2]), QU));
        zd2 = sat(fsw_q_rshift(fsw_q_smull(w[0], a[2][1]) - fsw_q_smull(w[1], a[2][0]), QU));
        sd = sat(fsw_q_rshift(fsw_q_smull(u1, zd1) + fsw_q_smull(u2, zd2), QU));
        /* nd sx, up to 2 |w|: Q(fw - 1) */
        p1 = sat(fsw_q_rshift(fsw_q_smull(-sgn * zd2, (int32_t)1 << QU) - fsw_q_smull(n1, sd), QU + 1));
        p2 = sat(fsw_q_rshift(fsw_q_smull(sgn * zd1, (int32_t)1 << QU) - fsw_q_smull(n2, sd), QU + 1));
        /* (nd sx).w_orb / sx; |.| < 2^61 */
        *kin = fsw_qm_mul64(fsw_q_smull(p1, w[1]) + fsw_q_smull(p2, w[2]), 2 * fw - 1, (int32_t)r, er - QU, QAC);
    }
    for (i = 0; i < 3; ++i) {
        n_b[i] = sat(fsw_q_rshift(fsw_q_smull(a[i][1], n1) + fsw_q_smull(a[i][2], n2), QU));
    }
}

/* 0 < w0 < 0.1 (and finite), the float law's test: on a positive float's
 * bits, which order as integers (no soft-float compare). */
static bool w0_plausible(fsw_real_t w0)
{
#ifdef FSW_REAL_DOUBLE
    return fsw_isfinite(w0) && w0 > 0.0 && w0 < 0.1;
#else
    const fsw_real_t lim = FSW_C(0.1);
    uint32_t b, l;
    memcpy(&b, &w0, sizeof b);
    memcpy(&l, &lim, sizeof l);
    return b > 0u && b < l;
#endif
}

/* alpha_known_accel in fixed point: f and ff = -J f (Q40, Q44), with
 *   f_i = c_i (3 w0^2 e3_j e3_k - w_j w_k) - w0 (e2 x Omega)_i,
 * c_i = (J_k - J_j) / J_i, the Euler equation's form of
 * (3 w0^2 e3 x J e3 - w x J w) / J_i. */
static void known_fix(const fsw_pd_q_t *q, fsw_q_t a[3][3], const fsw_q_t om[3], int fw, fsw_real_t w0_rad_s,
                      int64_t f[3], int64_t ff[3])
{
    fsw_qk_t k0, k3;
    fsw_q_t w[3], x2[3];
    int i;
    f[0] = f[1] = f[2] = 0;
    ff[0] = ff[1] = ff[2] = 0;
    if (!w0_plausible(w0_rad_s)) {
        return;
    }
    (void)fsw_qm_k(w0_rad_s, &k0);
    /* 3 w0^2 to 30 bits: 3 m^2 < 2^50 */
    k3.m = (fsw_q_t)(((uint64_t)fsw_q_smull(k0.m, 3 * k0.m) + (UINT64_C(1) << 19)) >> 20);
    k3.e = 2 * k0.e + 20;
    for (i = 0; i < 3; ++i) {
        w[i] = sat((int64_t)om[i] + fsw_qm_kmul(&k0, a[i][1], QU, fw));
    }
    for (i = 0; i < 3; ++i) {
        const int j = PDQ_J[i], k = PDQ_K[i];
        x2[i] = sat(fsw_q_rshift(fsw_q_smull(a[j][1], om[k]) - fsw_q_smull(a[k][1], om[j]), QU));
    }
    for (i = 0; i < 3; ++i) {
        const int j = PDQ_J[i], k = PDQ_K[i];
        const int64_t t = fsw_qm_kmul64(&k3, fsw_q_smull(a[j][2], a[k][2]), 2 * QU, QAC)
                        - fsw_qm_shift(fsw_q_smull(w[j], w[k]), 2 * fw - QAC);
        f[i] = fsw_qm_kmul64(&q->c[i], t, QAC, QAC) - fsw_qm_kmul(&k0, x2[i], fw, QAC);
        ff[i] = -fsw_qm_kmul64(&q->j[i], f[i], QAC, QFF);
    }
}

/* alpha_torque in fixed point, with g = n_b / J written as s g_hat: the
 * system in (mu, s nu) has entries below 2 and right-hand sides that are
 * torques (r2 = a_n / s - g_hat.td), whatever the inertia's scale. */
static void torque_fix(const fsw_pd_q_t *q, const fsw_q_t bh[3], const fsw_q_t werr[3], int fw, const fsw_q_t n_b[3],
                       int64_t a_n, int64_t tau[3])
{
    fsw_q_t g[3], qb_[3], qg[3], tdn[3], m11, m12, m22;
    int64_t r[2], bd = 0, gd = 0, gg = 0, det;
    uint64_t ng2 = 0u;
    uint32_t rg;
    int eg, tds, i;
    for (i = 0; i < 3; ++i) {
        g[i] = mulq(n_b[i], q->jn[i], QU);
        ng2 += (uint64_t)fsw_q_smull(g[i], g[i]); /* >= 2^40: |n_b| = 1, J_min/J_i >= 2^-10 */
    }
    rg = fsw_qm_rsqrt(ng2, &eg);
    for (i = 0; i < 3; ++i) {
        g[i] = sat(fsw_qm_shift(fsw_q_smull(g[i], (int32_t)rg), eg - QU));
        tau[i] = fsw_qm_kmul(&q->kw[i], werr[i], fw, QT); /* td, |.| < 7 N m */
    }
    tds = fsw_qm_fit30(tau, 3);
    for (i = 0; i < 3; ++i) {
        tdn[i] = sat(fsw_qm_shift(tau[i], tds));
        bd += fsw_q_smull(bh[i], tdn[i]);
        gd += fsw_q_smull(g[i], tdn[i]);
        qb_[i] = bh[i];
        qg[i] = g[i];
    }
    qb_[2] = sat(fsw_qm_kmul(&q->iq, bh[2], QU, QU));
    qg[2] = sat(fsw_qm_kmul(&q->iq, g[2], QU, QU));
    /* a_n J_min / |g'|: J_min's 24 bits times 1/|g'| (<= 2^30), kept to 30 */
    {
        const fsw_q_t jg = (fsw_q_t)(((uint64_t)q->jmin.m * rg) >> 24);
        r[1] = fsw_qm_mul64(a_n, QAC, jg, eg - 54 - q->jmin.e, QT) - fsw_qm_shift(gd, QU - tds);
    }
    r[0] = -fsw_qm_shift(bd, QU - tds);
    bd = 0;
    gd = 0;
    for (i = 0; i < 3; ++i) {
        bd += fsw_q_smull(bh[i], qb_[i]);
        gd += fsw_q_smull(bh[i], qg[i]);
        gg += fsw_q_smull(g[i], qg[i]);
    }
    m11 = sat(fsw_q_rshift(bd, 2 * QU - QM));
    m12 = sat(fsw_q_rshift(gd, 2 * QU - QM));
    m22 = sat(fsw_qm_kmul(&q->eps1, sat(fsw_q_rshift(gg, QU)), QU, QM));
    det = fsw_q_smull(m11, m22) - fsw_q_smull(m12, m12);
    if (det > 0) {
        const int rs = fsw_qm_fit30(r, 2);
        const fsw_q_t r1 = sat(fsw_qm_shift(r[0], rs)), r2 = sat(fsw_qm_shift(r[1], rs));
        int ed, ms;
        const uint32_t rd = fsw_qm_recip((uint64_t)det, &ed);
        fsw_q_t mu, nu;
        r[0] = fsw_qm_mul64(fsw_q_smull(r1, m22) - fsw_q_smull(m12, r2), QT - rs + QM, (int32_t)rd, ed - 2 * QM, QT);
        r[1] = fsw_qm_mul64(fsw_q_smull(m11, r2) - fsw_q_smull(m12, r1), QT - rs + QM, (int32_t)rd, ed - 2 * QM, QT);
        ms = fsw_qm_fit30(r, 2);
        mu = sat(fsw_qm_shift(r[0], ms));
        nu = sat(fsw_qm_shift(r[1], ms));
        for (i = 0; i < 3; ++i) {
            tau[i] += fsw_qm_shift(fsw_q_smull(mu, qb_[i]) + fsw_q_smull(nu, qg[i]), QU - ms);
        }
    }
}

/* m = b_hat x tau / |B| (1/|B| = 2^fb rb 2^-eb) in its own format Q(fm)
 * (|m_i| <= 2^60 at any size), then fsw_vec3_saturate_dir: the largest axis
 * carries exactly +-m_max_Am2. */
static void dipole_fix(const fsw_pd_state_t *s, const fsw_q_t bh[3], const int64_t tau[3], uint32_t rb, int eb,
                       int fb, fsw_pd_out_t *out)
{
    fsw_q_t tn[3];
    int64_t c[3], m[3], peak = 0, lim;
    int ts, cs, fm, i;
    ts = fsw_qm_fit30(tau, 3);
    for (i = 0; i < 3; ++i) {
        tn[i] = sat(fsw_qm_shift(tau[i], ts));
    }
    for (i = 0; i < 3; ++i) {
        const int j = PDQ_J[i], k = PDQ_K[i];
        c[i] = fsw_q_smull(bh[j], tn[k]) - fsw_q_smull(bh[k], tn[j]);
    }
    cs = fsw_qm_fit30(c, 3);
    fm = (QU + QT - ts - cs) - fb + eb;
    for (i = 0; i < 3; ++i) {
        m[i] = fsw_q_smull(sat(fsw_qm_shift(c[i], cs)), (int32_t)rb);
        peak = (m[i] > peak) ? m[i] : (-m[i] > peak) ? -m[i] : peak;
    }
    /* m_max in Q(fm); beyond 2^61 it is above every |m_i| */
    lim = fsw_qm_shift(s->q.m_max.m, -(s->q.m_max.e + fm));
    if (peak <= lim) {
        for (i = 0; i < 3; ++i) {
            out->dipole_Am2.v[i] = fsw_qm_to_real64(m[i], fm);
        }
        return;
    }
    {
        /* lim < peak <= 2^60: m_i lim / peak in Q(fm) */
        int ep;
        const uint32_t rp = fsw_qm_recip((uint64_t)peak, &ep);
        for (i = 0; i < 3; ++i) {
            const fsw_q_t ratio = sat(fsw_qm_mul64(m[i], 0, (int32_t)rp, ep, QU));
            const int64_t v = fsw_qm_mul64(lim, fm, ratio, QU, fm);
            if (v >= lim || v <= -lim) {
                out->dipole_Am2.v[i] = (v > 0) ? s->cfg.m_max_Am2 : -s->cfg.m_max_Am2;
            } else {
                out->dipole_Am2.v[i] = fsw_qm_to_real64(v, fm);
            }
        }
    }
    out->saturated = true;
    out->faults |= FSW_FAULT_CTRL_SAT;
}

/* The inputs' faults as fsw_pd_step finds them; B with its own exponent,
 * the rates (Omega, the reference, w0 e2's w0) with theirs (fw). */
static fsw_status_t inputs_fix(const fsw_pd_in_t *in, fsw_q_t qb[4], fsw_q_t qt[4], fsw_q_t om[6], int *fw,
                               fsw_q_t bs[3], int *fb, fsw_status_t *bst, fsw_pd_out_t *out)
{
    fsw_real_t x[7];
    fsw_q_t q7[7];
    int fr, i;
    bool ref_ok;
    fsw_status_t sr;
    *bst = fsw_qm_from_real_block(in->b_body_T.v, 3, bs, fb);
    /* the reference first: refused, it counts as 0 in the rates' exponent */
    sr = fsw_qm_from_real_block(in->rate_ref_rad_s.v, 3, q7, &fr);
    ref_ok = sr == FSW_ERR_RANGE
          || (sr == FSW_OK
              && fsw_qm_below((uint64_t)fsw_q_smull(q7[0], q7[0]) + (uint64_t)fsw_q_smull(q7[1], q7[1])
                                  + (uint64_t)fsw_q_smull(q7[2], q7[2]),
                              -2 * fr, PDQ_REF_MAX2_M, PDQ_REF_MAX2_E));
    /* element by element: a loop becomes a byte-wise memcpy call on the M0+ */
    x[0] = in->rate_body_orb_rad_s.v[0];
    x[1] = in->rate_body_orb_rad_s.v[1];
    x[2] = in->rate_body_orb_rad_s.v[2];
    x[3] = ref_ok ? in->rate_ref_rad_s.v[0] : FSW_C(0.0);
    x[4] = ref_ok ? in->rate_ref_rad_s.v[1] : FSW_C(0.0);
    x[5] = ref_ok ? in->rate_ref_rad_s.v[2] : FSW_C(0.0);
    x[6] = w0_plausible(in->omega0_rad_s) ? in->omega0_rad_s : FSW_C(0.0);
    sr = fsw_qm_from_real_block(x, 7, q7, fw);
    if (!in->b_valid || *bst == FSW_ERR_INPUT) {
        out->faults |= FSW_FAULT_MAG_INVALID;
    }
    if (!in->att_valid || sr == FSW_ERR_INPUT || !quat_fix(&in->q_body_orb, qb) || !quat_fix(&in->q_target_orb, qt)) {
        out->faults |= FSW_FAULT_ATT_INVALID;
    }
    if (out->faults != 0u) {
        return FSW_ERR_INPUT;
    }
    fr = *fw;
    *fw -= 2; /* the largest in [2^27, 2^28) */
    if (sr == FSW_ERR_RANGE || *fw > 60) {
        *fw = 60; /* all zero, or below 2^-34 rad/s: any format holds them */
    }
    if (*fw <= QW_MAX) {
        /* beyond 4 rad/s: held there per axis (docs/fixed-point.md) */
        *fw = QW_MAX;
        for (i = 0; i < 7; ++i) {
            (void)fsw_q_from_real(x[i], QW_MAX, &q7[i]);
        }
        for (i = 0; i < 3; ++i) {
            q7[i] = (q7[i] > (1 << 27)) ? (1 << 27) : (q7[i] < -(1 << 27)) ? -(1 << 27) : q7[i];
        }
    } else if (sr == FSW_OK) {
        for (i = 0; i < 7; ++i) {
            q7[i] = sat(fsw_qm_shift(q7[i], fr - *fw));
        }
    }
    for (i = 0; i < 6; ++i) {
        om[i] = q7[i];
    }
    if (!ref_ok) {
        out->faults |= FSW_FAULT_CONFIG;
        return FSW_ERR_INPUT;
    }
    return FSW_OK;
}

fsw_status_t fsw_pd_step_fix(fsw_pd_state_t *s, const fsw_pd_in_t *in, fsw_pd_out_t *out)
{
    fsw_q_t qb[4], qt[4], a[3][3], om[6], bs[3], bh[3], n_b[3], e, alpha_t, nom, fn[3];
    int64_t kin, f[3], ff[3], tau[3], a_n, nf = 0;
    uint64_t n2 = 0u;
    uint32_t rb;
    int fb, eb, fw, fs, i;
    fsw_status_t st, bst;
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    pd_out_clear(out);
    if (s->magic != PD_MAGIC || s->q.ok == 0u) {
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }
    st = inputs_fix(in, qb, qt, om, &fw, bs, &fb, &bst, out);
    if (st == FSW_ERR_INPUT && (out->faults & FSW_FAULT_CONFIG) == 0u) {
        return st;
    }
    s_err_fix(qb, qt, out);
    for (i = 0; i < 3; ++i) {
        n2 += (uint64_t)fsw_q_smull(bs[i], bs[i]);
    }
    /* |B|^2 = n2 2^-2fb: below 1e-20 T^2 nothing to push against; beyond
     * the float's range no direction to trust (the float law's tests) */
    if (bst != FSW_OK || fsw_qm_below(n2, -2 * fb, PDQ_BB_MIN_M, PDQ_BB_MIN_E)) {
        return st;
    }
    if (!fsw_qm_below(n2, -2 * fb, 0x80000000u, PDQ_OVF_E)) {
        out->faults = FSW_FAULT_ATT_INVALID;
        return FSW_ERR_INPUT;
    }
    rb = fsw_qm_rsqrt(n2, &eb);
    for (i = 0; i < 3; ++i) {
        bh[i] = sat(fsw_qm_shift(fsw_q_smull(bs[i], (int32_t)rb), eb - QU));
    }
    dcm_fix(qt, a);
    {
        /* the target's alpha, as fsw_target_alpha_of_attitude */
        uint32_t r;
        int et;
        const fsw_q_t sxt = sqrt_fix((uint64_t)(fsw_q_smull(a[2][1], a[2][1]) + fsw_q_smull(a[2][2], a[2][2])), &r, &et);
        alpha_t = fsw_qm_atan2_unit(sxt, (a[2][0] < 0) ? -a[2][0] : a[2][0]);
    }
    dcm_fix(qb, a);
    geometry_fix(a, alpha_t, om, fw, &e, n_b, &kin);
    known_fix(&s->q, a, om, fw, in->omega0_rad_s, f, ff);
    nom = sat(fsw_q_rshift(fsw_q_smull(n_b[0], om[0]) + fsw_q_smull(n_b[1], om[1]) + fsw_q_smull(n_b[2], om[2]), QU));
    fs = fsw_qm_fit30(f, 3);
    for (i = 0; i < 3; ++i) {
        fn[i] = sat(fsw_qm_shift(f[i], fs));
        nf += fsw_q_smull(n_b[i], fn[i]);
        om[i] = sat((int64_t)om[i] - om[3 + i]);
        out->ff_torque_Nm.v[i] = fsw_qm_to_real64(ff[i], QFF);
    }
    a_n = -fsw_qm_kmul(&s->q.wn2, e, QU, QAC) - fsw_qm_kmul(&s->q.z2wn, nom, fw, QAC) - fsw_qm_shift(nf, QU - fs) - kin;
    torque_fix(&s->q, bh, om, fw, n_b, a_n, tau);
    dipole_fix(s, bh, tau, rb, eb, fb, out);
    return st;
}
