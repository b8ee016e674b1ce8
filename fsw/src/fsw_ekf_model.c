/* EKF process model: the reference-state integration, the error-state
 * Jacobian blocks, the transition matrix and the covariance propagation with
 * its process noise (docs/fsw-ekf.md, "Dynamics"). */
#include "fsw_ekf_internal.h"
#include "fsw_math_inline.h"

/* A control field older than this (no update for that long) is not used for
 * m x B: the field turns ~0.13 deg/s in the orbital frame. */
#define B_CTRL_MAX_AGE_S FSW_C(30.0)

static fsw_vec3_t hadamard(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    fsw_vec3_t r;
    r.v[0] = a->v[0] * b->v[0];
    r.v[1] = a->v[1] * b->v[1];
    r.v[2] = a->v[2] * b->v[2];
    return r;
}

/* Right-hand side of (10) and (7): Omega = omega - A (0, w0, 0) (6);
 * J omega' = m x (A b_orb) + tau + 3 n^2 c x J c - omega x J omega, c = A e3 (13).
 * m x B and tau come in uN m (B in uT). */
static void ekf_deriv(const ekf_model_t *md, const fsw_quat_t *q, const fsw_vec3_t *w, fsw_quat_t *dq,
                      fsw_vec3_t *dw)
{
    const fsw_mat3_t A = fsw_quat_to_dcm_inl(q);
    fsw_vec3_t om, c, jc, jw, b, m, t;
    int i;
    /* written out: the compiler keeps a loop of three here, through the stack */
    c.v[0] = A.m[0][2];
    c.v[1] = A.m[1][2];
    c.v[2] = A.m[2][2];
    om.v[0] = w->v[0] - md->omega0 * A.m[0][1];
    om.v[1] = w->v[1] - md->omega0 * A.m[1][1];
    om.v[2] = w->v[2] - md->omega0 * A.m[2][1];
    *dq = fsw_quat_derivative_inl(q, &om);
    b = fsw_mat3_mul_vec_inl(&A, &md->b_orb_uT);
    m = fsw_vec3_cross_inl(&md->m_Am2, &b);
    if (md->dist[0] == (uint8_t)FSW_EKF_DIST_AERO || md->dist[1] == (uint8_t)FSW_EKF_DIST_AERO) {
        /* x_flow x p with x_flow = A e1 (first column) */
        fsw_vec3_t xf;
        xf.v[0] = A.m[0][0];
        xf.v[1] = A.m[1][0];
        xf.v[2] = A.m[2][0];
        t = fsw_vec3_cross_inl(&xf, &md->aero_uNm);
        m = fsw_vec3_add_inl(&m, &t);
    }
    jc = hadamard(&md->J, &c);
    jw = hadamard(&md->J, w);
    t = fsw_vec3_cross_inl(&c, &jc);
    jc = fsw_vec3_cross_inl(w, &jw);
    for (i = 0; i < 3; ++i) {
        dw->v[i] = (m.v[i] + md->tau_uNm.v[i]) * md->Jinv_u.v[i] +
                   (FSW_C(3.0) * md->n2 * t.v[i] - jc.v[i]) * md->Jinv.v[i];
    }
}

static fsw_quat_t quat_axpy(const fsw_quat_t *q, fsw_real_t a, const fsw_quat_t *d)
{
    fsw_quat_t r;
    r.x = q->x + a * d->x;
    r.y = q->y + a * d->y;
    r.z = q->z + a * d->z;
    r.w = q->w + a * d->w;
    return r;
}

void fsw_ekf_state_step(fsw_ekf_state_t *s, const ekf_model_t *md, fsw_real_t h)
{
    const fsw_real_t h2 = FSW_C(0.5) * h, h6 = h / FSW_C(6.0);
    const fsw_quat_t q0 = s->q_body_orb;
    const fsw_vec3_t w0 = s->omega_rad_s;
    fsw_quat_t k1q, k2q, k3q, k4q, qt;
    fsw_vec3_t k1w, k2w, k3w, k4w, wt;
    int i;
    ekf_deriv(md, &q0, &w0, &k1q, &k1w);
    qt = quat_axpy(&q0, h2, &k1q);
    for (i = 0; i < 3; ++i) {
        wt.v[i] = w0.v[i] + h2 * k1w.v[i];
    }
    ekf_deriv(md, &qt, &wt, &k2q, &k2w);
    qt = quat_axpy(&q0, h2, &k2q);
    for (i = 0; i < 3; ++i) {
        wt.v[i] = w0.v[i] + h2 * k2w.v[i];
    }
    ekf_deriv(md, &qt, &wt, &k3q, &k3w);
    qt = quat_axpy(&q0, h, &k3q);
    for (i = 0; i < 3; ++i) {
        wt.v[i] = w0.v[i] + h * k3w.v[i];
    }
    ekf_deriv(md, &qt, &wt, &k4q, &k4w);
    qt.x = q0.x + h6 * (k1q.x + FSW_C(2.0) * (k2q.x + k3q.x) + k4q.x);
    qt.y = q0.y + h6 * (k1q.y + FSW_C(2.0) * (k2q.y + k3q.y) + k4q.y);
    qt.z = q0.z + h6 * (k1q.z + FSW_C(2.0) * (k2q.z + k3q.z) + k4q.z);
    qt.w = q0.w + h6 * (k1q.w + FSW_C(2.0) * (k2q.w + k3q.w) + k4q.w);
    (void)fsw_quat_normalize(&qt, &s->q_body_orb);
    for (i = 0; i < 3; ++i) {
        s->omega_rad_s.v[i] = w0.v[i] + h6 * (k1w.v[i] + FSW_C(2.0) * (k2w.v[i] + k3w.v[i]) + k4w.v[i]);
    }
}

#if FSW_EKF_N != 15
#error "propagate_cov's column passes assume N = 15 states, of which the last 3 may be inactive"
#endif
/* (a negative array size stops the build if the second disturbance state is not states 12..14) */
typedef char ekf_dist2_is_last[(FSW_EKF_IX_DIST2 == 12) ? 1 : -1];

/* T = D P (6 x n) over the first n = 12 or 15 states, all six rows and three columns per pass: each
 * element of P is loaded once and each of D once per pass, and the 18 accumulators stay in FPU
 * registers (n is a multiple of 3). Each T_ij sums over k = 0..n-1 in order. The attitude and rate
 * columns go to X; the others are the new P_xy and go straight into P, with their mirror P_yx: a pass
 * reads only its own three columns of P, and the columns < 6 that the mirror writes are read by the
 * first two passes, before it. X has P's row stride, so both take the same stores. */
static void rows_times_p(fsw_real_t P[N][N], fsw_real_t D[6][N], int n, fsw_real_t X[6][N])
{
    int j, k, i;
    for (j = 0; j < n; j += 3) {
        const fsw_real_t *pk = &P[0][j];
        fsw_real_t *o = (j < 6) ? &X[0][j] : &P[0][j];
        fsw_real_t a0 = FSW_C(0.0), a1 = FSW_C(0.0), a2 = FSW_C(0.0), b0 = FSW_C(0.0), b1 = FSW_C(0.0);
        fsw_real_t b2 = FSW_C(0.0), c0 = FSW_C(0.0), c1 = FSW_C(0.0), c2 = FSW_C(0.0), d0 = FSW_C(0.0);
        fsw_real_t d1 = FSW_C(0.0), d2 = FSW_C(0.0), e0 = FSW_C(0.0), e1 = FSW_C(0.0), e2 = FSW_C(0.0);
        fsw_real_t f0 = FSW_C(0.0), f1 = FSW_C(0.0), f2 = FSW_C(0.0);
        for (k = 0; k < n; ++k, pk += N) {
            const fsw_real_t p0 = pk[0], p1 = pk[1], p2 = pk[2];
            const fsw_real_t da = D[0][k], db = D[1][k], dc = D[2][k], dd = D[3][k], de = D[4][k], df = D[5][k];
            a0 += da * p0;
            a1 += da * p1;
            a2 += da * p2;
            b0 += db * p0;
            b1 += db * p1;
            b2 += db * p2;
            c0 += dc * p0;
            c1 += dc * p1;
            c2 += dc * p2;
            d0 += dd * p0;
            d1 += dd * p1;
            d2 += dd * p2;
            e0 += de * p0;
            e1 += de * p1;
            e2 += de * p2;
            f0 += df * p0;
            f1 += df * p1;
            f2 += df * p2;
        }
        o[0] = a0;
        o[1] = a1;
        o[2] = a2;
        o[N] = b0;
        o[N + 1] = b1;
        o[N + 2] = b2;
        o[2 * N] = c0;
        o[2 * N + 1] = c1;
        o[2 * N + 2] = c2;
        o[3 * N] = d0;
        o[3 * N + 1] = d1;
        o[3 * N + 2] = d2;
        o[4 * N] = e0;
        o[4 * N + 1] = e1;
        o[4 * N + 2] = e2;
        o[5 * N] = f0;
        o[5 * N + 1] = f1;
        o[5 * N + 2] = f2;
        for (i = 0; i < 6 && j >= 6; ++i) {
            P[j][i] = o[i * N];
            P[j + 1][i] = o[i * N + 1];
            P[j + 2][i] = o[i * N + 2];
        }
    }
}

/* P_xx <- D P D^T, P_xy <- (D P)_y, P_yy unchanged (x = att, rate; y = bias,
 * disturbances), over the first n = 12 or 15 states (fsw_ekf_active_states: an
 * inactive second disturbance state has zero columns in D and zero cross
 * covariances, so leaving it out changes no bit). P_xx is the upper triangle
 * of T D^T, mirrored; row i of T is X_i (columns < 6) and P_i (the others). */
static void propagate_cov(fsw_real_t P[N][N], fsw_real_t D[6][N], int n)
{
    fsw_real_t X[6][N];
    int i, j;
    rows_times_p(P, D, n, X);
    for (i = 0; i < 6; ++i) {
        const fsw_real_t *x = X[i], *y = P[i];
        const fsw_real_t t0 = x[0], t1 = x[1], t2 = x[2], t3 = x[3], t4 = x[4], t5 = x[5];
        const fsw_real_t t6 = y[6], t7 = y[7], t8 = y[8], t9 = y[9], t10 = y[10], t11 = y[11];
        const fsw_real_t t12 = y[12], t13 = y[13], t14 = y[14];
        for (j = i; j < 6; ++j) {
            const fsw_real_t *d = D[j];
            /* the last three terms are a separate group, so n = 12 sums exactly as n = 15 with zeros */
            fsw_real_t v = ((t0 * d[0] + t1 * d[1]) + (t2 * d[2] + t3 * d[3])) +
                           ((t4 * d[4] + t5 * d[5]) + (t6 * d[6] + t7 * d[7])) +
                           ((t8 * d[8] + t9 * d[9]) + (t10 * d[10] + t11 * d[11]));
            if (n > IX2) {
                v = v + ((t12 * d[12] + t13 * d[13]) + t14 * d[14]);
            }
            P[i][j] = v;
            P[j][i] = v;
        }
    }
}

/* Q: white torque noise q_w = q_torque / J^2 integrated through
 * dtheta' = d omega (h^3/3, h^2/2, h); bias and disturbance random walks; a
 * disturbance walk also feeds the rate through Fwp (first two terms of its
 * integral: Fwp Q Fwp^T h^3/3 and Fwp Q h^2/2). */
static void process_noise(fsw_ekf_state_t *s, const ekf_model_t *md, const fsw_mat3_t Fwp[2], fsw_real_t h)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const fsw_real_t hh = FSW_C(0.5) * h * h;
    const fsw_real_t h3 = h * h * h / FSW_C(3.0);
    const fsw_real_t u2 = model_unit(c->dist2_model);
    const fsw_real_t q2 = c->q_dist2 * (u2 * u2);
    int i, j, k, n;
    for (i = 0; i < 3; ++i) {
        const fsw_real_t qw = c->q_torque_Nm2_s * md->Jinv.v[i] * md->Jinv.v[i];
        const fsw_real_t qt = c->q_tau_Nm2_s * (dist_unit(c) * dist_unit(c));
        s->P[IA + i][IA + i] += c->q_att_rad2_s * h + qw * h3;
        s->P[IA + i][IW + i] += qw * hh;
        s->P[IW + i][IA + i] += qw * hh;
        if (md->dist[0] == (uint8_t)FSW_EKF_DIST_CONST) {
            s->P[IW + i][IW + i] += qw * h + qt * md->Jinv_u.v[i] * md->Jinv_u.v[i] * h3;
            s->P[IW + i][IT + i] += qt * md->Jinv_u.v[i] * hh;
            s->P[IT + i][IW + i] += qt * md->Jinv_u.v[i] * hh;
        } else {
            s->P[IW + i][IW + i] += qw * h;
        }
        s->P[IB + i][IB + i] += c->q_bias_T2_s * (UT_PER_T * UT_PER_T) * h;
        s->P[IT + i][IT + i] += qt * h;
        s->P[IX2 + i][IX2 + i] += q2 * h;
    }
    for (n = 0; n < 2; ++n) {
        const int ix = (n == 0) ? IT : IX2;
        const fsw_real_t q = (n == 0) ? c->q_tau_Nm2_s * (dist_unit(c) * dist_unit(c)) : q2;
        if ((n == 0 && md->dist[0] == (uint8_t)FSW_EKF_DIST_CONST) || md->dist[n] == (uint8_t)FSW_EKF_DIST_NONE ||
            !(q > FSW_C(0.0))) {
            continue;
        }
        /* each entry takes its terms in the order j = 0, 1, 2, summed in a register */
        for (i = 0; i < 3; ++i) {
            const fsw_real_t *f = Fwp[n].m[i];
            const fsw_real_t fq0 = f[0] * q, fq1 = f[1] * q, fq2 = f[2] * q;
            for (j = 0; j < 3; ++j) {
                const fsw_real_t fq = f[j] * q;
                s->P[IW + i][ix + j] += fq * hh;
                s->P[ix + j][IW + i] += fq * hh;
            }
            for (k = 0; k < 3; ++k) {
                const fsw_real_t *g = Fwp[n].m[k];
                fsw_real_t v = s->P[IW + i][IW + k];
                v += fq0 * g[0] * h3;
                v += fq1 * g[1] * h3;
                v += fq2 * g[2] * h3;
                s->P[IW + i][IW + k] = v;
            }
        }
    }
}

/* P <- Phi P Phi^T + Q over one sub-step h, Phi = I + F h + (F^2 + G) h^2 / 2 from
 * the state at the start of the step, with
 *   F = [ -[w x]   I     0     0     0   ]   rows: dtheta
 *       [  Fwt    Fww   Fwb  Fwp1  Fwp2  ]         d omega
 *       [   0      0     0     0     0   ]         d bias, d p1, d p2
 * (its first 6 rows: fsw_ekf_transition, generated by fsw/ekf/gen.py). */
void fsw_ekf_cov_step(fsw_ekf_state_t *s, const ekf_model_t *md, fsw_real_t h)
{
    const fsw_mat3_t A = fsw_quat_to_dcm(&s->q_body_orb);
    fsw_mat3_t Fwp[2];
    fsw_real_t D[6][N];
    fsw_ekf_transition(md, &A, &s->omega_rad_s, h, D, Fwp);
    propagate_cov(s->P, D, fsw_ekf_active_states(&s->cfg));
    process_noise(s, md, Fwp, h);
    floor_diag(s->P);
}

/* The model the sub-steps share for one period, built once so the
 * sub-steps do not redo it. The commanded dipole and a residual-dipole state
 * only act through a control field no older than B_CTRL_MAX_AGE_S (m x B);
 * the constant and aerodynamic states are summed per kind. False when the
 * commanded dipole was not finite: it is still used, clamped (NaN -> 0), so
 * the period is propagated and the caller reports the input. */
bool fsw_ekf_model_build(const fsw_ekf_state_t *s, const fsw_vec3_t *dipole_Am2, fsw_real_t dt_s,
                            ekf_model_t *md)
{
    const fsw_ekf_config_t *c = &s->cfg;
    bool dip, ok = true;
    int i;

    md->J = c->inertia_kg_m2;
    for (i = 0; i < 3; ++i) {
        md->Jinv.v[i] = FSW_C(1.0) / md->J.v[i];
        md->Jinv_u.v[i] = T_PER_UT * md->Jinv.v[i];
    }
    md->dist[0] = c->dist_model;
    md->dist[1] = c->dist2_model;
    md->m_Am2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    md->b_orb_uT = md->m_Am2;
    md->tau_uNm = md->m_Am2;
    md->aero_uNm = md->m_Am2;
    dip = md->dist[0] == (uint8_t)FSW_EKF_DIST_DIPOLE || md->dist[1] == (uint8_t)FSW_EKF_DIST_DIPOLE;
    if ((dipole_Am2 != 0 || dip) && s->b_ctrl_valid && s->b_ctrl_age_s <= B_CTRL_MAX_AGE_S + dt_s) {
        if (dipole_Am2 != 0) {
            for (i = 0; i < 3; ++i) {
                /* fsw_clamp maps NaN to 0, the same as the actuator driver does. */
                md->m_Am2.v[i] = c->ctrl_duty * fsw_clamp(dipole_Am2->v[i], -c->dipole_max_Am2, c->dipole_max_Am2);
            }
            if (!fsw_vec3_isfinite(dipole_Am2)) {
                ok = false;
            }
        }
        /* a residual dipole acts all period long, next to the duty-weighted command */
        for (i = 0; i < 3; ++i) {
            if (md->dist[0] == (uint8_t)FSW_EKF_DIST_DIPOLE) {
                md->m_Am2.v[i] += s->tau_uNm.v[i] / MAM2_PER_AM2;
            }
            if (md->dist[1] == (uint8_t)FSW_EKF_DIST_DIPOLE) {
                md->m_Am2.v[i] += s->dist2.v[i] / MAM2_PER_AM2;
            }
        }
        md->b_orb_uT = s->b_ctrl_orb_uT;
    }
    for (i = 0; i < 3; ++i) {
        if (md->dist[0] == (uint8_t)FSW_EKF_DIST_CONST) {
            md->tau_uNm.v[i] = s->tau_uNm.v[i];
        } else if (md->dist[0] == (uint8_t)FSW_EKF_DIST_AERO) {
            md->aero_uNm.v[i] = s->tau_uNm.v[i];
        }
        if (md->dist[1] == (uint8_t)FSW_EKF_DIST_CONST) {
            md->tau_uNm.v[i] += s->dist2.v[i];
        } else if (md->dist[1] == (uint8_t)FSW_EKF_DIST_AERO) {
            md->aero_uNm.v[i] += s->dist2.v[i];
        }
    }
    md->omega0 = s->omega0_rad_s;
    md->n2 = s->n2_rad2_s2;
    return ok;
}

/* Rows and columns ix..ix+2 of the symmetric P times r: each cross term is
 * scaled once and mirrored, the block's own terms by r^2. Inline with a
 * constant ix, so the loops index P directly. */
static inline void scale_block(fsw_real_t P[N][N], int ix, fsw_real_t r)
{
    const fsw_real_t r2 = r * r;
    int i, j;
    for (i = 0; i < N; ++i) {
        if (i == ix) {   /* the block's own rows: below, by r^2 */
            i += 2;
            continue;
        }
        {
            const fsw_real_t a = P[i][ix] * r, b = P[i][ix + 1] * r, c = P[i][ix + 2] * r;
            P[i][ix] = a;
            P[i][ix + 1] = b;
            P[i][ix + 2] = c;
            P[ix][i] = a;
            P[ix + 1][i] = b;
            P[ix + 2][i] = c;
        }
    }
    for (i = ix; i < ix + 3; ++i) {
        for (j = ix; j < ix + 3; ++j) {
            P[i][j] *= r2;
        }
    }
}

/* An aerodynamic state's value is the torque at the area the flow saw in the
 * last step. That area changes with alpha and, for a box, with the roll (x1.41
 * between a side face-on and edge-on, four times a roll turn), faster than a
 * random walk follows. With the box's faces known the state is carried over to
 * the area of the current estimate: the change of variables p' = r p, r =
 * A_now / A_last, with P's rows and columns of the block times r, so what the
 * filter learns is the torque per unit area and the model of a step is
 * unchanged. A density factor (fsw_ekf_set_density, 1 by default) multiplies
 * the area: the torque per unit area and unit density. */
void fsw_ekf_aero_rescale(fsw_ekf_state_t *s)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const fsw_real_t *fa = c->aero_face_m2.v;
    const fsw_quat_t *q = &s->q_body_orb;
    const bool first = c->dist_model == (uint8_t)FSW_EKF_DIST_AERO;
    fsw_vec3_t *p;
    fsw_real_t area, amax, r;
    if (!first && c->dist2_model != (uint8_t)FSW_EKF_DIST_AERO) {
        return;
    }
    /* the flow axis x_flow = A e1, the first column of fsw_quat_to_dcm */
    area = fa[0] * fsw_fabs(q->w * q->w + q->x * q->x - q->y * q->y - q->z * q->z) +
           fa[1] * fsw_fabs(FSW_C(2.0) * (q->x * q->y - q->w * q->z)) +
           fa[2] * fsw_fabs(FSW_C(2.0) * (q->x * q->z + q->w * q->y));
    /* No faces, or nearly edge-on to a plate (below 5 % of its largest face, where the ratio
     * would amplify the state's noise): keep the last area and scale nothing. NaN: the same. */
    amax = (fa[0] > fa[1]) ? fa[0] : fa[1];
    amax = (fa[2] > amax) ? fa[2] : amax;
    if (!(area > FSW_C(0.05) * amax)) {
        return;
    }
    area *= s->aero_rho_rel;
    if (s->aero_ref_m2 > FSW_C(0.0)) {
        r = area / s->aero_ref_m2;
        p = first ? &s->tau_uNm : &s->dist2;
        p->v[0] *= r;
        p->v[1] *= r;
        p->v[2] *= r;
        if (first) {
            scale_block(s->P, IT, r);
        } else {
            scale_block(s->P, IX2, r);
        }
    }
    s->aero_ref_m2 = area;
}
