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

/* A_body_target from A_body_orb, which the step also hands to law 1. */
static fsw_mat3_t body_target_of(const fsw_mat3_t *a_bo, const fsw_quat_t *q_target_orb)
{
    const fsw_mat3_t a_to = fsw_quat_to_dcm(q_target_orb);
    const fsw_mat3_t a_ot = fsw_mat3_transpose(&a_to);
    return fsw_mat3_mul(a_bo, &a_ot);
}

fsw_mat3_t fsw_pd_body_target_dcm(const fsw_quat_t *q_body_orb, const fsw_quat_t *q_target_orb)
{
    const fsw_mat3_t a_bo = fsw_quat_to_dcm(q_body_orb);
    return body_target_of(&a_bo, q_target_orb);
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
                      const fsw_mat3_t *a, const fsw_quat_t *qt, fsw_real_t bb, fsw_real_t *e_int_new,
                      fsw_vec3_t *tau_Nm, fsw_vec3_t *ff_Nm, fsw_vec3_t *i_Nm)
{
    const fsw_pd_config_t *c = &s->cfg;
    const fsw_vec3_t *om = &in->rate_body_orb_rad_s;
    fsw_vec3_t n_b, g, f;
    fsw_real_t e, a_n, wn2, a_i, kin;
    int i;

    alpha_geometry(a, qt, om, &e, &n_b, &kin);
    alpha_known_accel(c, a, om, in->omega0_rad_s, &f, ff_Nm);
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
    fsw_mat3_t a, a_bo;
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

    a_bo = fsw_quat_to_dcm(&qb);
    a = body_target_of(&a_bo, &qt);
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
        alpha_law(s, in, &om_ref, &a_bo, &qt, bb, &e_new, &tau, &out->ff_torque_Nm, &out->i_torque_Nm);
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

/* Law 1's fixed-point step. Every product is of two operands below 2^16 in
 * magnitude, so it is one 32-bit multiply (MULS on the M0+) and every sum
 * stays below 2^31 (the bound is stated at each):
 *   quaternions, DCM, unit vectors (b, n_b, g, (zb_y, zb_z)/sx)  Q15
 *   angles (alpha, alpha_t, their difference)                    Q30 (CORDIC)
 *   rates Omega, the reference, w0   Q(fw): the largest in [2^13, 2^14]
 *                                    (up to 4 rad/s, where they are held)
 *   the field                        15 bits with a common exponent (only
 *                                    b = B/|B| and 1/|B| are used)
 *   everything else (accelerations, torques, the 2x2 system's right-hand
 *   sides and solution, the dipole)  m 2^e, |m| <= 2^30, narrowed to 15
 *                                    bits where it multiplies (pdx_t)
 *   the law's constants              15-bit significand and exponent
 *                                    (fsw_qm_k15), m_max 24 bits. */
#define QU 15          /* unit quantities */
#define PDQ_FW_MIN 12  /* rates: 4 rad/s = 2^14 in Q12 */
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
 * it) as n < (m + 1) 2^e on 32 bits */
#ifdef FSW_REAL_DOUBLE
#define PDQ_REF_MAX2_M 2748779070u
#else
#define PDQ_REF_MAX2_M 2748779265u
#endif
#define PDQ_REF_MAX2_E (-38)
/* sx > 1e-3 as sx^2 > 1e-6 in Q30 (1073.7) */
#define PDQ_SS_MIN 1073u

/* The cyclic successors of an axis (no division on the M0+). */
static const int PDQ_J[3] = {1, 2, 0};
static const int PDQ_K[3] = {2, 0, 1};

/* A value m 2^e, |m| <= 2^30. */
typedef struct {
    int32_t m;
    int e;
} pdx_t;

static pdx_t px(int32_t m, int e)
{
    pdx_t r;
    r.m = m;
    r.e = e;
    return r;
}

static int nbits(int32_t m) { return fsw_q_bitlen32((m < 0) ? 0u - (uint32_t)m : (uint32_t)m); }

/* A value from its parts, as an operand of xmul and xadd (which take
 * pointers: a struct split between registers and the stack would give the
 * M0+ an epilogue through a register, which the stack analysis cannot follow). */
#define PX(m_, e_) (&(const pdx_t){(m_), (e_)})

/* a b: both narrowed to |m| <= 2^15 (rounded), the product <= 2^30. */
static pdx_t xmul(const pdx_t *a, const pdx_t *b)
{
    int32_t am = a->m, bm = b->m;
    int e = a->e + b->e;
    const int ka = nbits(am) - 15, kb = nbits(bm) - 15;
    if (ka > 0) {
        am = fsw_q_rs32(am, ka);
        e += ka;
    }
    if (kb > 0) {
        bm = fsw_q_rs32(bm, kb);
        e += kb;
    }
    return px(am * bm, e);
}

/* a + b on the larger exponent plus one: each part <= 2^29, the sum <= 2^30. */
static pdx_t xadd(const pdx_t *a, const pdx_t *b)
{
    int e;
    if (a->m == 0) {
        return *b;
    }
    if (b->m == 0) {
        return *a;
    }
    e = ((a->e > b->e) ? a->e : b->e) + 1;
    return px(fsw_q_rs32(a->m, e - a->e) + fsw_q_rs32(b->m, e - b->e), e);
}

/* n values on one exponent with the largest magnitude in [2^(bits-1), 2^bits]
 * (rounded; all zero: exponent 0). */
static int xblock(const pdx_t *v, int n, int bits, int32_t *m)
{
    int top = -30000, i, e;
    for (i = 0; i < n; ++i) {
        if (v[i].m != 0) {
            const int t = v[i].e + nbits(v[i].m);
            top = (t > top) ? t : top;
        }
    }
    if (top == -30000) {
        for (i = 0; i < n; ++i) {
            m[i] = 0;
        }
        return 0;
    }
    e = top - bits;
    for (i = 0; i < n; ++i) {
        /* |v| < 2^top: a left shift stays below 2^bits */
        m[i] = fsw_q_sh32(v[i].m, e - v[i].e);
    }
    return e;
}

/* round(m r 2^-n) on magnitudes, |m| r < 2^32, n >= 2. */
static int32_t mulr(int32_t m, uint32_t r, int n)
{
    const uint32_t u = ((m < 0) ? 0u - (uint32_t)m : (uint32_t)m) * r;
    const uint32_t v = (n >= 33) ? 0u : ((u >> (n - 1)) + 1u) >> 1;
    return (m < 0) ? -(int32_t)v : (int32_t)v;
}

#define KX(k_) PX((k_).m, (k_).e)

/* Law 1's constants, in every build; ok only where the formats hold them:
 * J_max/J_min <= 1024, q_roll >= 1 and eps <= 1 (the 2x2 system's entries
 * below 2), the rate damping below 1 N m s/rad. The constants are rounded to
 * 15 bits (the double-precision reference of the tests uses the same). */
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
        (void)fsw_qm_k15(jmin / j[i], &q->jn[i]);
        (void)fsw_qm_k15((j[kk] - j[jj]) / j[i], &q->c[i]);
        (void)fsw_qm_k15(j[i], &q->j[i]);
        (void)fsw_qm_k15(kw, &q->kw[i]);
    }
    (void)fsw_qm_k15(kw - c->alpha_k_roll * c->b_ref_T * c->b_ref_T, &q->kw[2]);
    (void)fsw_qm_k15(jmin, &q->jmin);
    (void)fsw_qm_k15(c->alpha_wn_rad_s * c->alpha_wn_rad_s, &q->wn2);
    (void)fsw_qm_k15(FSW_C(2.0) * c->alpha_zeta * c->alpha_wn_rad_s, &q->z2wn);
    (void)fsw_qm_k15(FSW_C(1.0) + c->alpha_eps, &q->eps1);
    (void)fsw_qm_k15(FSW_C(1.0) / c->alpha_q_roll, &q->iq);
    (void)fsw_qm_k(c->m_max_Am2, &q->m_max);
    q->ok = 1u;
}

/* The unit quaternion (w >= 0) in Q15; false where the float's
 * fsw_quat_normalize fails (NaN/inf, |q| < FSW_NORM_EPS, |q| overflowing). */
static bool quat_fix(const fsw_quat_t *q, int32_t u[4])
{
    fsw_real_t x[4];
    uint32_t n2 = 0u, r;
    int f, e, i;
    bool neg;
    /* element by element (an initialiser is a byte-wise memcpy on the M0+) */
    x[0] = q->x;
    x[1] = q->y;
    x[2] = q->z;
    x[3] = q->w;
    if (fsw_qm_from_real_block_bits(x, 4, QU, u, &f) != FSW_OK) {
        return false;
    }
    for (i = 0; i < 4; ++i) {
        /* below 2^15 each: the sum of the four squares fits 32 bits */
        u[i] = (u[i] > 32767) ? 32767 : (u[i] < -32767) ? -32767 : u[i];
        n2 += (uint32_t)(u[i] * u[i]);
    }
    if (fsw_qm_below(n2, -2 * f, PDQ_EPS2_M, PDQ_EPS2_E) || !fsw_qm_below(n2, -2 * f, 0x80000000u, PDQ_OVF_E)) {
        return false;
    }
    /* n2 in [2^28, 2^32): e in {30, 31}, |u| rho < 2^31 */
    r = fsw_qm_rsqrt16(n2, &e);
    neg = u[3] < 0; /* q and -q are one rotation; a w that rounds to 0 keeps its q */
    for (i = 0; i < 4; ++i) {
        u[i] = mulr(neg ? -u[i] : u[i], r, e - QU);
    }
    return true;
}

/* A(q) in Q15: each product <= 2^30 (|u| <= 2^15 + 2), a sum of four is
 * bounded by |u|^2 (the diagonal) or |u|^2 / 2 (the doubled terms). */
static void dcm_fix(const int32_t u[4], int32_t a[3][3], bool row2_only)
{
    const int32_t x = u[0], y = u[1], z = u[2], w = u[3];
    a[2][0] = fsw_q_rs32(x * z + w * y, QU - 1);
    a[2][1] = fsw_q_rs32(y * z - w * x, QU - 1);
    a[2][2] = fsw_q_rs32(w * w - x * x - y * y + z * z, QU);
    if (row2_only) {
        return;
    }
    a[0][0] = fsw_q_rs32(w * w + x * x - y * y - z * z, QU);
    a[0][1] = fsw_q_rs32(x * y + w * z, QU - 1);
    a[0][2] = fsw_q_rs32(x * z - w * y, QU - 1);
    a[1][0] = fsw_q_rs32(x * y - w * z, QU - 1);
    a[1][1] = fsw_q_rs32(w * w - x * x + y * y - z * z, QU);
    a[1][2] = fsw_q_rs32(y * z + w * x, QU - 1);
}

/* alpha = atan2(sx, |cx|) of a DCM's third row, Q30; *ss = sx^2 in Q30. */
static int32_t alpha_fix(int32_t a[3][3], uint32_t *ss)
{
    const int32_t cx = a[2][0];
    *ss = (uint32_t)(a[2][1] * a[2][1]) + (uint32_t)(a[2][2] * a[2][2]);
    return fsw_qm_atan2_q15((int32_t)fsw_qm_sqrt16(*ss), (cx < 0) ? -cx : cx);
}

/* S = 4 w_r v_r and the angle 2 atan2(|v_r|, |w_r|) of q_r = qb (x) qt^-1,
 * A(q_r) = A_body_target: the float's 2 acos(|qb.qt|) without its loss of
 * half the digits near 0. Each sum of four products is bounded by
 * |qb| |qt| <= 2^30 + 2^17. */
static void s_err_fix(const int32_t p[4], const int32_t t[4], fsw_pd_out_t *out)
{
    const int32_t qx = -t[0], qy = -t[1], qz = -t[2], qw = t[3];
    int32_t v[3], w;
    uint32_t n2 = 0u;
    int i;
    v[0] = fsw_q_rs32(p[3] * qx + qw * p[0] - p[1] * qz + p[2] * qy, QU);
    v[1] = fsw_q_rs32(p[3] * qy + qw * p[1] - p[2] * qx + p[0] * qz, QU);
    v[2] = fsw_q_rs32(p[3] * qz + qw * p[2] - p[0] * qy + p[1] * qx, QU);
    w = fsw_q_rs32(p[3] * qw - p[0] * qx - p[1] * qy - p[2] * qz, QU);
    for (i = 0; i < 3; ++i) {
        n2 += (uint32_t)(v[i] * v[i]);
        /* 4 w v in Q28 is w v in Q30 */
        out->s_vec.v[i] = fsw_q_to_real(w * v[i], 2 * QU - 2);
    }
    /* theta/2 in Q30 is theta in Q29 */
    out->att_err_rad = fsw_q_to_real(fsw_qm_atan2_q15((int32_t)fsw_qm_sqrt16(n2), (w < 0) ? -w : w), 29);
}

/* alpha_geometry in fixed point: n_b (Q15) and the centripetal term kin.
 * om: Omega in Q(fw), |om_i| <= 2^14. */
static pdx_t geometry_fix(int32_t a[3][3], uint32_t ss, const int32_t om[3], int fw, int32_t n_b[3])
{
    const int32_t sgn = (a[2][0] < 0) ? -1 : 1;
    int32_t n1, n2;
    pdx_t kin = px(0, 0);
    int i;
    if (ss <= PDQ_SS_MIN) {
        n1 = -sgn * (1 << QU);
        n2 = 0;
    } else {
        /* (zb_y, zb_z) / sx, a unit vector: 1/sx = rho 2^(15 - er), ss >= 2^10 so er - 15 >= 6 */
        int er;
        const uint32_t r = fsw_qm_rsqrt16(ss, &er);
        const int32_t u1 = mulr(a[2][1], r, er - QU), u2 = mulr(a[2][2], r, er - QU);
        int32_t w[3], zd1, zd2, sd, p1, p2;
        n1 = -sgn * u2;
        n2 = sgn * u1;
        for (i = 0; i < 3; ++i) {
            /* w_orb = A^T Omega: |.| <= |a col| |om| <= 2^29.8 before the shift */
            w[i] = fsw_q_rs32(a[0][i] * om[0] + a[1][i] * om[1] + a[2][i] * om[2], QU);
        }
        /* zd = w_orb x zb (y, z), sd = d sx / dt: |.| <= |w| <= 2^14.8 */
        zd1 = fsw_q_rs32(w[2] * a[2][0] - w[0] * a[2][2], QU);
        zd2 = fsw_q_rs32(w[0] * a[2][1] - w[1] * a[2][0], QU);
        sd = fsw_q_rs32(u1 * zd1 + u2 * zd2, QU);
        /* nd sx, up to 2 |w| <= 2^15.8 */
        p1 = -sgn * zd2 - fsw_q_rs32(n1 * sd, QU);
        p2 = sgn * zd1 - fsw_q_rs32(n2 * sd, QU);
        /* (nd sx).w_orb / sx: |p.w| <= 2 |w|^2 <= 1.5 2^30 */
        kin = xmul(PX(p1 * w[1] + p2 * w[2], -2 * fw), PX((int32_t)r, QU - er));
    }
    for (i = 0; i < 3; ++i) {
        n_b[i] = fsw_q_rs32(a[i][1] * n1 + a[i][2] * n2, QU);
    }
    return kin;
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

/* alpha_known_accel in fixed point: f and ff = -J f, with
 *   f_i = c_i (3 w0^2 e3_j e3_k - w_j w_k) - w0 (e2 x Omega)_i,
 * c_i = (J_k - J_j) / J_i. om: Omega in Q(fw), w0 = om[6] (0 when not plausible). */
static void known_fix(const fsw_pd_q_t *q, int32_t a[3][3], const int32_t om[7], int fw, bool w0_ok,
                      pdx_t f[3], fsw_pd_out_t *out)
{
    const int32_t w0 = om[6];
    int32_t w[3];
    int i;
    for (i = 0; i < 3; ++i) {
        f[i] = px(0, 0);
    }
    if (!w0_ok) {
        return;
    }
    for (i = 0; i < 3; ++i) {
        w[i] = om[i] + fsw_q_rs32(w0 * a[i][1], QU); /* <= 2^15 */
    }
    for (i = 0; i < 3; ++i) {
        const int j = PDQ_J[i], k = PDQ_K[i];
        /* e3_j e3_k <= 1/2, 3 w0^2 of it <= 1.5 2^27; w_j w_k <= 2^30 */
        const int32_t ee = fsw_q_rs32(a[j][2] * a[k][2], QU);
        const int32_t t = 3 * (fsw_q_rs32(w0 * ee, QU) * w0) - w[j] * w[k];
        /* (e2 x Omega)_i <= |om| <= 2^14.8 */
        const int32_t x2 = fsw_q_rs32(a[j][1] * om[k] - a[k][1] * om[j], QU);
        const pdx_t ct = xmul(KX(q->c[i]), PX(t, -2 * fw));
        pdx_t ff;
        f[i] = xadd(&ct, PX(-(w0 * x2), -2 * fw));
        ff = xmul(KX(q->j[i]), &f[i]);
        out->ff_torque_Nm.v[i] = fsw_qm_to_real32(-ff.m, ff.e);
    }
}

/* alpha_torque in fixed point, with g = n_b / J written as s g_hat: the
 * system in (mu, s nu) has entries below 2 and right-hand sides that are
 * torques (r2 = a_n / s - g_hat.td), whatever the inertia's scale. tau on
 * return: the torque, one exponent, |tau_i| <= 2^14. */
static int torque_fix(const fsw_pd_q_t *q, const int32_t bh[3], const int32_t om[7], int fw, const int32_t n_b[3],
                      const pdx_t *a_n, int32_t tau[3])
{
    pdx_t v[3], r1, r2, gd, t1, t2;
    int32_t g[3], td[3], qb_[3], qg[3], m11, m12, m22, det;
    uint32_t ng2 = 0u, rg;
    int eg, ge, te, i;
    for (i = 0; i < 3; ++i) {
        v[i] = px(n_b[i] * q->jn[i].m, q->jn[i].e - QU);
    }
    ge = xblock(v, 3, 14, g); /* |g'| >= J_min/J_max |n_b|: never all zero */
    for (i = 0; i < 3; ++i) {
        ng2 += (uint32_t)(g[i] * g[i]); /* <= 3 2^28 */
        /* werr = Omega - ref <= 2^15, k_w's 15 bits: <= 2^30 */
        v[i] = px(q->kw[i].m * (om[i] - om[3 + i]), q->kw[i].e - fw);
    }
    te = xblock(v, 3, 14, td);
    /* ng2 >= 2^26: eg >= 29 */
    rg = fsw_qm_rsqrt16(ng2, &eg);
    r1 = px(0, 0);
    gd = px(0, 0);
    for (i = 0; i < 3; ++i) {
        g[i] = mulr(g[i], rg, eg - QU);
        /* dot products of a unit vector with |td| <= sqrt 3 2^14: < 2^30 */
        r1.m -= bh[i] * td[i];
        gd.m += g[i] * td[i];
        qb_[i] = bh[i];
        qg[i] = g[i];
    }
    r1.e = te - QU;
    gd.e = te - QU;
    /* 1/q_roll <= 1: its 15 bits times a unit component, then back to Q15 */
    qb_[2] = fsw_q_rs32(q->iq.m * bh[2], -q->iq.e);
    qg[2] = fsw_q_rs32(q->iq.m * g[2], -q->iq.e);
    /* a_n J_min / |g'|, 1/|g'| = rho 2^-(eg + ge) */
    t1 = xmul(a_n, KX(q->jmin));
    t2 = xmul(&t1, PX((int32_t)rg, -eg - ge));
    gd.m = -gd.m;
    r2 = xadd(&t2, &gd);
    /* m11, m12 <= 1 in Q15, m22 = (1 + eps) g.Q^-1 g <= 2 in Q14 */
    m11 = fsw_q_rs32(bh[0] * qb_[0] + bh[1] * qb_[1] + bh[2] * qb_[2], QU);
    m12 = fsw_q_rs32(bh[0] * qg[0] + bh[1] * qg[1] + bh[2] * qg[2], QU);
    m22 = fsw_q_rs32(fsw_q_rs32(g[0] * qg[0] + g[1] * qg[1] + g[2] * qg[2], QU) * q->eps1.m, 1 - q->eps1.e);
    /* det in Q29: m11 m22 <= 2^30, m12^2 / 2 <= 2^29 */
    det = m11 * m22 - fsw_q_rs32(m12 * m12, 1);
    for (i = 0; i < 3; ++i) {
        v[i] = px(td[i], te);
    }
    if (det > 0) {
        int32_t rm[2];
        pdx_t rr[2], mu, nu, idet;
        int re, ed;
        const uint32_t rd = fsw_qm_recip16((uint32_t)det, &ed);
        const int32_t a11 = fsw_q_rs32(m11, 1), a12 = fsw_q_rs32(m12, 1);
        rr[0] = r1;
        rr[1] = r2;
        re = xblock(rr, 2, 14, rm);
        /* numerators in Q14 2^re: each product <= 2^29 */
        idet = px((int32_t)rd, 29 - ed);
        mu = xmul(PX(rm[0] * m22 - a12 * rm[1], re - 14), &idet);
        nu = xmul(PX(a11 * rm[1] - a12 * rm[0], re - 14), &idet);
        for (i = 0; i < 3; ++i) {
            t1 = xmul(&mu, PX(qb_[i], -QU));
            t2 = xmul(&nu, PX(qg[i], -QU));
            t1 = xadd(&t1, &t2);
            v[i] = xadd(&v[i], &t1);
        }
    }
    return xblock(v, 3, 14, tau);
}

/* m = b_hat x tau / |B| (1/|B| = rb 2^(fb - eb)), then fsw_vec3_saturate_dir:
 * the largest axis carries exactly +-m_max_Am2 and none exceeds it. */
static void dipole_fix(const fsw_pd_state_t *s, const int32_t bh[3], const int32_t tau[3], int te, uint32_t rb,
                       int eb, int fb, fsw_pd_out_t *out)
{
    pdx_t c[3];
    int32_t cm[3], m[3], peak = 0, lim;
    int ce, em, n, i;
    fsw_real_t mmax = s->cfg.m_max_Am2;
    uint32_t mb;
    for (i = 0; i < 3; ++i) {
        const int j = PDQ_J[i], k = PDQ_K[i];
        /* |b| |tau| <= 2^15 sqrt 3 2^14 < 2^30 */
        c[i] = px(bh[j] * tau[k] - bh[k] * tau[j], te - QU);
    }
    ce = xblock(c, 3, 15, cm);
    em = ce + fb - eb + 1;
    for (i = 0; i < 3; ++i) {
        m[i] = mulr(cm[i], rb, 1); /* |cm| rb <= 2^31 */
        peak = (m[i] > peak) ? m[i] : (-m[i] > peak) ? -m[i] : peak;
    }
    memcpy(&mb, &mmax, sizeof mb);
    /* m_max in units of 2^em (its 24 bits): beyond 2^30 it is above every |m_i| */
    n = s->q.m_max.e - em;
    lim = (n >= 7) ? INT32_MAX : (n >= 0) ? s->q.m_max.m * (1 << n) : fsw_q_rs32(s->q.m_max.m, -n);
    if (peak <= lim) {
        for (i = 0; i < 3; ++i) {
            out->dipole_Am2.v[i] = fsw_qm_to_real32(m[i], em);
        }
    } else {
        /* m_i m_max / peak; the peak's axis exactly +-m_max */
        int ep;
        const pdx_t ip = px((int32_t)fsw_qm_recip16((uint32_t)peak, &ep), 0);
        for (i = 0; i < 3; ++i) {
            if (m[i] == peak || m[i] == -peak) {
                out->dipole_Am2.v[i] = (m[i] > 0) ? mmax : -mmax;
            } else {
                const pdx_t t = xmul(PX(m[i], -ep), &ip);
                const pdx_t v = xmul(&t, KX(s->q.m_max));
                out->dipole_Am2.v[i] = fsw_qm_to_real32(v.m, v.e);
            }
        }
        out->saturated = true;
        out->faults |= FSW_FAULT_CTRL_SAT;
    }
    for (i = 0; i < 3; ++i) {
        /* none above m_max (the roundings): positive floats order as their bits */
        fsw_real_t x = out->dipole_Am2.v[i];
        uint32_t xb;
#ifdef FSW_REAL_DOUBLE
        if (fsw_fabs(x) > mmax) {
            out->dipole_Am2.v[i] = (x > 0.0) ? mmax : -mmax;
        }
        (void)xb;
        (void)mb;
#else
        memcpy(&xb, &x, sizeof xb);
        if ((xb & 0x7FFFFFFFu) > mb) {
            out->dipole_Am2.v[i] = (xb >> 31) ? -mmax : mmax;
        }
#endif
    }
}

/* The inputs' faults as fsw_pd_step finds them; B with its own exponent,
 * the rates (Omega, the reference, w0) with theirs (fw). */
static fsw_status_t inputs_fix(const fsw_pd_in_t *in, int32_t qb[4], int32_t qt[4], int32_t om[7], int *fw,
                               bool *w0_ok, int32_t bs[3], int *fb, fsw_status_t *bst, fsw_pd_out_t *out)
{
    fsw_real_t x[7];
    int32_t q7[7];
    int fr, i;
    bool ref_ok;
    fsw_status_t sr;
    *bst = fsw_qm_from_real_block_bits(in->b_body_T.v, 3, QU, bs, fb);
    /* the reference first: refused, it counts as 0 in the rates' exponent */
    sr = fsw_qm_from_real_block_bits(in->rate_ref_rad_s.v, 3, QU, q7, &fr);
    ref_ok = sr == FSW_ERR_RANGE
          || (sr == FSW_OK
              && fsw_qm_below((uint32_t)(q7[0] * q7[0]) + (uint32_t)(q7[1] * q7[1]) + (uint32_t)(q7[2] * q7[2]),
                              -2 * fr, PDQ_REF_MAX2_M, PDQ_REF_MAX2_E));
    *w0_ok = w0_plausible(in->omega0_rad_s);
    /* element by element: a loop becomes a byte-wise memcpy call on the M0+ */
    x[0] = in->rate_body_orb_rad_s.v[0];
    x[1] = in->rate_body_orb_rad_s.v[1];
    x[2] = in->rate_body_orb_rad_s.v[2];
    x[3] = ref_ok ? in->rate_ref_rad_s.v[0] : FSW_C(0.0);
    x[4] = ref_ok ? in->rate_ref_rad_s.v[1] : FSW_C(0.0);
    x[5] = ref_ok ? in->rate_ref_rad_s.v[2] : FSW_C(0.0);
    x[6] = *w0_ok ? in->omega0_rad_s : FSW_C(0.0);
    sr = fsw_qm_from_real_block_bits(x, 7, 14, om, fw);
    if (!in->b_valid || *bst == FSW_ERR_INPUT) {
        out->faults |= FSW_FAULT_MAG_INVALID;
    }
    if (!in->att_valid || sr == FSW_ERR_INPUT || !quat_fix(&in->q_body_orb, qb) || !quat_fix(&in->q_target_orb, qt)) {
        out->faults |= FSW_FAULT_ATT_INVALID;
    }
    if (out->faults != 0u) {
        return FSW_ERR_INPUT;
    }
    if (sr == FSW_ERR_RANGE) {
        *fw = 30; /* all zero (or subnormal): any format holds them */
    } else if (*fw < PDQ_FW_MIN) {
        /* beyond 4 rad/s: held there per axis (docs/fixed-point.md) */
        *fw = PDQ_FW_MIN;
        for (i = 0; i < 7; ++i) {
            (void)fsw_q_from_real(x[i], PDQ_FW_MIN, &om[i]);
            om[i] = (om[i] > (1 << 14)) ? (1 << 14) : (om[i] < -(1 << 14)) ? -(1 << 14) : om[i];
        }
    }
    if (!ref_ok) {
        out->faults |= FSW_FAULT_CONFIG;
        return FSW_ERR_INPUT;
    }
    return FSW_OK;
}

fsw_status_t fsw_pd_step_fix(fsw_pd_state_t *s, const fsw_pd_in_t *in, fsw_pd_out_t *out)
{
    int32_t qb[4], qt[4], a[3][3], om[7], bs[3], bh[3], n_b[3], tau[3], e, nf = 0, nom = 0, fm[3];
    pdx_t kin, f[3], a_n;
    uint32_t n2 = 0u, rb, ss;
    int fb, eb, fw, fe, te, i;
    bool w0_ok;
    fsw_status_t st, bst;
    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    pd_out_clear(out);
    if (s->magic != PD_MAGIC || s->q.ok == 0u) {
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }
    st = inputs_fix(in, qb, qt, om, &fw, &w0_ok, bs, &fb, &bst, out);
    if (st == FSW_ERR_INPUT && (out->faults & FSW_FAULT_CONFIG) == 0u) {
        return st;
    }
    s_err_fix(qb, qt, out);
    for (i = 0; i < 3; ++i) {
        n2 += (uint32_t)(bs[i] * bs[i]); /* <= 3 2^30 */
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
    /* n2 >= 2^28: eb in {30, 31} */
    rb = fsw_qm_rsqrt16(n2, &eb);
    for (i = 0; i < 3; ++i) {
        bh[i] = mulr(bs[i], rb, eb - QU);
    }
    /* the target's alpha, as fsw_target_alpha_of_attitude, then the body's */
    dcm_fix(qt, a, true);
    e = -alpha_fix(a, &ss);
    dcm_fix(qb, a, false);
    e += alpha_fix(a, &ss);
    kin = geometry_fix(a, ss, om, fw, n_b);
    known_fix(&s->q, a, om, fw, w0_ok, f, out);
    fe = xblock(f, 3, 14, fm);
    for (i = 0; i < 3; ++i) {
        /* a unit vector with |om| <= sqrt 3 2^14 and with |fm| <= sqrt 3 2^14 */
        nom += n_b[i] * om[i];
        nf += n_b[i] * fm[i];
    }
    {
        /* a_n = -(wn^2 e + 2 zeta wn n_b.Omega + n_b.f + kin) */
        const pdx_t t1 = xmul(KX(s->q.wn2), PX(e, -30)), t2 = xmul(KX(s->q.z2wn), PX(nom, -QU - fw));
        const pdx_t s12 = xadd(&t1, &t2), s34 = xadd(PX(nf, fe - QU), &kin);
        a_n = xadd(&s12, &s34);
        a_n.m = -a_n.m;
    }
    te = torque_fix(&s->q, bh, om, fw, n_b, &a_n, tau);
    dipole_fix(s, bh, tau, te, rb, eb, fb, out);
    return st;
}
