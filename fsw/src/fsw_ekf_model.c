/* EKF process model: the reference-state integration, the error-state
 * Jacobian blocks, the transition matrix and the covariance propagation with
 * its process noise (docs/fsw-ekf.md, "Dynamics"). */
#include "fsw_ekf_internal.h"

/* A control field older than this (no update for that long) is not used for
 * m x B: the field turns ~0.13 deg/s in the orbital frame. */
#define B_CTRL_MAX_AGE_S FSW_C(30.0)

static fsw_vec3_t hadamard(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    return fsw_vec3(a->v[0] * b->v[0], a->v[1] * b->v[1], a->v[2] * b->v[2]);
}

/* Right-hand side of (10) and (7): Omega = omega - A (0, w0, 0) (6);
 * J omega' = m x (A b_orb) + tau + 3 n^2 c x J c - omega x J omega, c = A e3 (13).
 * m x B and tau come in uN m (B in uT). */
static void ekf_deriv(const ekf_model_t *md, const fsw_quat_t *q, const fsw_vec3_t *w, fsw_quat_t *dq,
                      fsw_vec3_t *dw)
{
    const fsw_mat3_t A = fsw_quat_to_dcm(q);
    fsw_vec3_t om, c, jc, jw, b, m, t;
    int i;
    for (i = 0; i < 3; ++i) {
        c.v[i] = A.m[i][2];
        om.v[i] = w->v[i] - md->omega0 * A.m[i][1];
    }
    *dq = fsw_quat_derivative(q, &om);
    b = fsw_mat3_mul_vec(&A, &md->b_orb_uT);
    m = fsw_vec3_cross(&md->m_Am2, &b);
    if (md->dist[0] == (uint8_t)FSW_EKF_DIST_AERO || md->dist[1] == (uint8_t)FSW_EKF_DIST_AERO) {
        /* x_flow x p with x_flow = A e1 (first column) */
        fsw_vec3_t xf;
        for (i = 0; i < 3; ++i) {
            xf.v[i] = A.m[i][0];
        }
        t = fsw_vec3_cross(&xf, &md->aero_uNm);
        m = fsw_vec3_add(&m, &t);
    }
    jc = hadamard(&md->J, &c);
    jw = hadamard(&md->J, w);
    t = fsw_vec3_cross(&c, &jc);
    jc = fsw_vec3_cross(w, &jw);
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

/* r = a b (3x3), by pointer: no struct copies in the per-cycle path. */
static void m3_mul(const fsw_mat3_t *a, const fsw_mat3_t *b, fsw_mat3_t *r)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r->m[i][j] = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
        }
    }
}

/* r = [a x][b x] = b a^T - (a . b) I, without forming the skew matrices. */
static void cross_cross(const fsw_vec3_t *a, const fsw_vec3_t *b, fsw_mat3_t *r)
{
    const fsw_real_t d = a->v[0] * b->v[0] + a->v[1] * b->v[1] + a->v[2] * b->v[2];
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r->m[i][j] = b->v[i] * a->v[j] - ((i == j) ? d : FSW_C(0.0));
        }
    }
}

/* The blocks of the error-state dynamics F at the start of a sub-step
 * (see fsw_ekf_cov_step):
 *   Ftt = -[w x];  Fww = J^-1 ([J w x] - [w x] J);  Fwb = -J^-1 [m x]
 *   Fwt = J^-1 3 n^2 ([c x] J - [J c x]) [c x]  (gravity gradient, c = A e3)
 *         - J^-1 [p_aero x][x_flow x]           (the aerodynamic model's torque turns with dtheta:
 *                                                x_flow_true = x_flow + [x_flow x] dtheta)
 *   Fwp[k] = J^-1 d tau / d p_k of disturbance state k. */
#if (FSW_EKF_N % 4) != 3
#error "propagate_cov's column passes assume N = 4 k + 3"
#endif

typedef struct {
    fsw_mat3_t Ftt, Fww, Fwb, Fwt;
    fsw_mat3_t Fwp[2];
    fsw_mat3_t Fwpd[2];   /* d Fwp / dt: the body-axes field or flow axis turns at -Omega */
    uint8_t model[2];
} ekf_jac_t;

static void jac_blocks(const ekf_model_t *md, const fsw_mat3_t *A, const fsw_vec3_t *w, ekf_jac_t *F)
{
    const fsw_real_t k3 = FSW_C(3.0) * md->n2;
    fsw_mat3_t t1, t2;
    fsw_vec3_t cz, jc, jw;
    int i, j;

    for (i = 0; i < 3; ++i) {
        cz.v[i] = A->m[i][2];
    }
    jc = hadamard(&md->J, &cz);
    jw = hadamard(&md->J, w);
    F->Ftt.m[0][0] = F->Ftt.m[1][1] = F->Ftt.m[2][2] = FSW_C(0.0);
    F->Ftt.m[0][1] = w->v[2];
    F->Ftt.m[0][2] = -w->v[1];
    F->Ftt.m[1][0] = -w->v[2];
    F->Ftt.m[1][2] = w->v[0];
    F->Ftt.m[2][0] = w->v[1];
    F->Ftt.m[2][1] = -w->v[0];
    t1 = fsw_skew(&jw);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            F->Fww.m[i][j] = md->Jinv.v[i] * (t1.m[i][j] + F->Ftt.m[i][j] * md->J.v[j]);
        }
    }
    t1 = fsw_skew(&md->m_Am2);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            F->Fwb.m[i][j] = -md->Jinv_u.v[i] * t1.m[i][j];
        }
    }
    t1 = fsw_skew(&cz);
    t2 = fsw_skew(&jc);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            t2.m[i][j] = t1.m[i][j] * md->J.v[j] - t2.m[i][j];
        }
    }
    m3_mul(&t2, &t1, &F->Fwt);
    for (i = 0; i < 3; ++i) {
        const fsw_real_t g = k3 * md->Jinv.v[i];
        for (j = 0; j < 3; ++j) {
            F->Fwt.m[i][j] *= g;
        }
    }
    if (md->dist[0] == (uint8_t)FSW_EKF_DIST_AERO || md->dist[1] == (uint8_t)FSW_EKF_DIST_AERO) {
        fsw_vec3_t xf;
        for (i = 0; i < 3; ++i) {
            xf.v[i] = A->m[i][0];
        }
        cross_cross(&md->aero_uNm, &xf, &t2);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                F->Fwt.m[i][j] -= md->Jinv_u.v[i] * t2.m[i][j];
            }
        }
    }
}

/* Fwp of one disturbance state: the constant model's J^-1 (uN m), the dipole's
 * -J^-1 [B x] / 1000 (mA m^2, B in body axes), the aerodynamic one's
 * J^-1 [x_flow x] (uN m); zero for NONE. Both vectors are fixed in orbital
 * axes, so in body axes they turn as u' = u x Omega, and so does Fwp (Fwpd). */
static void jac_dist(const ekf_model_t *md, const fsw_mat3_t *A, const fsw_vec3_t *w, uint8_t model, fsw_mat3_t *Fwp,
                     fsw_mat3_t *Fwpd)
{
    fsw_mat3_t t1;
    fsw_vec3_t u, om, ud;
    fsw_real_t g = FSW_C(1.0);
    int i, j;
    for (i = 0; i < 3; ++i) {
        Fwp->m[i][0] = Fwp->m[i][1] = Fwp->m[i][2] = FSW_C(0.0);
        Fwpd->m[i][0] = Fwpd->m[i][1] = Fwpd->m[i][2] = FSW_C(0.0);
    }
    if (model == (uint8_t)FSW_EKF_DIST_CONST) {
        for (i = 0; i < 3; ++i) {
            Fwp->m[i][i] = md->Jinv_u.v[i];
        }
        return;
    }
    if (model == (uint8_t)FSW_EKF_DIST_DIPOLE) {
        u = fsw_mat3_mul_vec(A, &md->b_orb_uT);
        g = -UNM_PER_MAM2_UT;
    } else if (model == (uint8_t)FSW_EKF_DIST_AERO) {
        for (i = 0; i < 3; ++i) {
            u.v[i] = A->m[i][0];
        }
    } else {
        return;
    }
    for (i = 0; i < 3; ++i) {
        om.v[i] = w->v[i] - md->omega0 * A->m[i][1];
    }
    ud = fsw_vec3_cross(&u, &om);
    t1 = fsw_skew(&u);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            Fwp->m[i][j] = g * md->Jinv_u.v[i] * t1.m[i][j];
        }
    }
    t1 = fsw_skew(&ud);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            Fwpd->m[i][j] = g * md->Jinv_u.v[i] * t1.m[i][j];
        }
    }
}

/* The first 6 rows of Phi = I + F h + (F h)^2 / 2 (the bias and disturbance
 * rows are the identity). */
static void transition_rows(const ekf_model_t *md, const fsw_mat3_t *A, const fsw_vec3_t *w, const ekf_jac_t *F,
                            fsw_real_t h, fsw_real_t D[6][N])
{
    const fsw_real_t hh = FSW_C(0.5) * h * h;
    fsw_mat3_t t1, t2;
    int i, j, k;
    /* Attitude rows. Ftt^2 = [w x]^2 = w w^T - |w|^2 I. */
    {
        const fsw_real_t w2 = w->v[0] * w->v[0] + w->v[1] * w->v[1] + w->v[2] * w->v[2];
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                const fsw_real_t id = (i == j) ? FSW_C(1.0) : FSW_C(0.0);
                const fsw_real_t f2 = w->v[i] * w->v[j] - id * w2;
                D[i][IA + j] = id + h * F->Ftt.m[i][j] + hh * (f2 + F->Fwt.m[i][j]);
                D[i][IW + j] = h * id + hh * (F->Ftt.m[i][j] + F->Fww.m[i][j]);
                D[i][IB + j] = hh * F->Fwb.m[i][j];
            }
        }
    }
    /* Rate rows. */
    m3_mul(&F->Fwt, &F->Ftt, &t1);
    m3_mul(&F->Fww, &F->Fwt, &t2);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            D[3 + i][IA + j] = h * F->Fwt.m[i][j] + hh * (t1.m[i][j] + t2.m[i][j]);
        }
    }
    /* Within the step the control field in body axes turns with the body
     * (it is held in orbital axes), so a rate error d omega turns it by
     * d omega t away from the true field and the torque error grows as
     * J^-1 [m x][B x] d omega t: h^2/2 J^-1 [m x][B x] in the rate block.
     * At the start of the step the body-axes field is the measurement, so
     * there is no first-order term in dtheta. */
    {
        const fsw_vec3_t bb = fsw_mat3_mul_vec(A, &md->b_orb_uT);
        m3_mul(&F->Fww, &F->Fww, &t1);
        cross_cross(&md->m_Am2, &bb, &t2);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                t1.m[i][j] += md->Jinv_u.v[i] * t2.m[i][j];
            }
        }
    }
    /* The bias error of the control field is frozen in orbital axes at the
     * update and turns in body axes at -Omega: + h^2/2 J^-1 [m x][Omega x]. */
    {
        fsw_mat3_t t3;
        fsw_vec3_t om;
        for (i = 0; i < 3; ++i) {
            om.v[i] = w->v[i] - md->omega0 * A->m[i][1];
        }
        cross_cross(&md->m_Am2, &om, &t3);
        m3_mul(&F->Fww, &F->Fwb, &t2);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                t2.m[i][j] += md->Jinv_u.v[i] * t3.m[i][j];
            }
        }
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            const fsw_real_t id = (i == j) ? FSW_C(1.0) : FSW_C(0.0);
            D[3 + i][IW + j] = id + h * F->Fww.m[i][j] + hh * (F->Fwt.m[i][j] + t1.m[i][j]);
            D[3 + i][IB + j] = h * F->Fwb.m[i][j] + hh * t2.m[i][j];
        }
    }
    /* Disturbance columns: h^2/2 Fwp in the attitude rows, h Fwp + h^2/2 (Fww Fwp + Fwp') in the rate rows
     * (the constant model's Fwp = J^-1 is diagonal and written out so). */
    for (k = 0; k < 2; ++k) {
        const int ix = (k == 0) ? IT : IX2;
        const fsw_mat3_t *Fwp = &F->Fwp[k];
        if (F->model[k] == (uint8_t)FSW_EKF_DIST_CONST) {
            for (i = 0; i < 3; ++i) {
                for (j = 0; j < 3; ++j) {
                    const fsw_real_t id = (i == j) ? FSW_C(1.0) : FSW_C(0.0);
                    D[i][ix + j] = hh * id * md->Jinv_u.v[i];
                    D[3 + i][ix + j] = (h * id + hh * F->Fww.m[i][j]) * md->Jinv_u.v[j];
                }
            }
            continue;
        }
        if (F->model[k] == (uint8_t)FSW_EKF_DIST_NONE) {
            for (i = 0; i < 3; ++i) {
                for (j = 0; j < 3; ++j) {
                    D[i][ix + j] = FSW_C(0.0);
                    D[3 + i][ix + j] = FSW_C(0.0);
                }
            }
            continue;
        }
        m3_mul(&F->Fww, Fwp, &t1);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                D[i][ix + j] = hh * Fwp->m[i][j];
                D[3 + i][ix + j] = h * Fwp->m[i][j] + hh * (t1.m[i][j] + F->Fwpd[k].m[i][j]);
            }
        }
    }
}

/* P_xx <- D P D^T, P_xy <- (D P)_y, P_yy unchanged (x = att, rate; y = bias,
 * disturbances). T = D P (6 x N): rows i and i + 3 and four columns per pass,
 * so each P element loaded serves two multiply-adds and the eight accumulators
 * stay in FPU registers (about 3 instructions per multiply-add on the M4F at
 * -O2); the last N mod 4 columns in a second pass. Structural zeros of D are
 * multiplied anyway: cheaper than a second loop shape. */
static void propagate_cov(fsw_real_t P[N][N], fsw_real_t D[6][N])
{
    fsw_real_t T[6][N];
    int i, j, k, j0;
    for (i = 0; i < 3; ++i) {
        for (j0 = 0; j0 + 4 <= N; j0 += 4) {
            fsw_real_t a0 = FSW_C(0.0), a1 = FSW_C(0.0), a2 = FSW_C(0.0), a3 = FSW_C(0.0);
            fsw_real_t b0 = FSW_C(0.0), b1 = FSW_C(0.0), b2 = FSW_C(0.0), b3 = FSW_C(0.0);
            for (k = 0; k < N; ++k) {
                const fsw_real_t da = D[i][k], db = D[i + 3][k];
                const fsw_real_t *p = &P[k][j0];
                const fsw_real_t p0 = p[0], p1 = p[1], p2 = p[2], p3 = p[3];
                a0 += da * p0;
                a1 += da * p1;
                a2 += da * p2;
                a3 += da * p3;
                b0 += db * p0;
                b1 += db * p1;
                b2 += db * p2;
                b3 += db * p3;
            }
            T[i][j0] = a0;
            T[i][j0 + 1] = a1;
            T[i][j0 + 2] = a2;
            T[i][j0 + 3] = a3;
            T[i + 3][j0] = b0;
            T[i + 3][j0 + 1] = b1;
            T[i + 3][j0 + 2] = b2;
            T[i + 3][j0 + 3] = b3;
        }
        { /* the last N mod 4 = 3 columns in one pass */
            fsw_real_t a0 = FSW_C(0.0), a1 = FSW_C(0.0), a2 = FSW_C(0.0);
            fsw_real_t b0 = FSW_C(0.0), b1 = FSW_C(0.0), b2 = FSW_C(0.0);
            for (k = 0; k < N; ++k) {
                const fsw_real_t da = D[i][k], db = D[i + 3][k];
                const fsw_real_t *p = &P[k][j0];
                const fsw_real_t p0 = p[0], p1 = p[1], p2 = p[2];
                a0 += da * p0;
                a1 += da * p1;
                a2 += da * p2;
                b0 += db * p0;
                b1 += db * p1;
                b2 += db * p2;
            }
            T[i][j0] = a0;
            T[i][j0 + 1] = a1;
            T[i][j0 + 2] = a2;
            T[i + 3][j0] = b0;
            T[i + 3][j0 + 1] = b1;
            T[i + 3][j0 + 2] = b2;
        }
    }
    for (i = 0; i < 6; ++i) {
        const fsw_real_t *t = T[i];
        for (j = i; j < 6; ++j) {
            const fsw_real_t *d = D[j];
            /* written out: a fixed-length dot product the compiler keeps in registers */
            const fsw_real_t v = ((t[0] * d[0] + t[1] * d[1]) + (t[2] * d[2] + t[3] * d[3])) +
                                 ((t[4] * d[4] + t[5] * d[5]) + (t[6] * d[6] + t[7] * d[7])) +
                                 ((t[8] * d[8] + t[9] * d[9]) + (t[10] * d[10] + t[11] * d[11])) +
                                 ((t[12] * d[12] + t[13] * d[13]) + t[14] * d[14]);
            P[i][j] = v;
            P[j][i] = v;
        }
        for (j = 6; j < N; ++j) {
            P[i][j] = t[j];
            P[j][i] = t[j];
        }
    }
}

/* Q: white torque noise q_w = q_torque / J^2 integrated through
 * dtheta' = d omega (h^3/3, h^2/2, h); bias and disturbance random walks; a
 * disturbance walk also feeds the rate through Fwp (first two terms of its
 * integral: Fwp Q Fwp^T h^3/3 and Fwp Q h^2/2). */
static void process_noise(fsw_ekf_state_t *s, const ekf_model_t *md, const ekf_jac_t *F, fsw_real_t h)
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
        if (F->model[0] == (uint8_t)FSW_EKF_DIST_CONST) {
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
        if ((n == 0 && F->model[0] == (uint8_t)FSW_EKF_DIST_CONST) || F->model[n] == (uint8_t)FSW_EKF_DIST_NONE ||
            !(q > FSW_C(0.0))) {
            continue;
        }
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                const fsw_real_t fq = F->Fwp[n].m[i][j] * q;
                s->P[IW + i][ix + j] += fq * hh;
                s->P[ix + j][IW + i] += fq * hh;
                for (k = 0; k < 3; ++k) {
                    s->P[IW + i][IW + k] += fq * F->Fwp[n].m[k][j] * h3;
                }
            }
        }
    }
}

/* P <- Phi P Phi^T + Q over one sub-step h, Phi = I + F h + (F h)^2 / 2 from
 * the state at the start of the step, with
 *   F = [ -[w x]   I     0     0     0   ]   rows: dtheta
 *       [  Fwt    Fww   Fwb  Fwp1  Fwp2  ]         d omega
 *       [   0      0     0     0     0   ]         d bias, d p1, d p2
 * (blocks: jac_blocks, jac_dist). */
void fsw_ekf_cov_step(fsw_ekf_state_t *s, const ekf_model_t *md, fsw_real_t h)
{
    const fsw_mat3_t A = fsw_quat_to_dcm(&s->q_body_orb);
    ekf_jac_t F;
    fsw_real_t D[6][N];
    int k;
    jac_blocks(md, &A, &s->omega_rad_s, &F);
    for (k = 0; k < 2; ++k) {
        F.model[k] = md->dist[k];
        jac_dist(md, &A, &s->omega_rad_s, md->dist[k], &F.Fwp[k], &F.Fwpd[k]);
    }
    transition_rows(md, &A, &s->omega_rad_s, &F, h, D);
    propagate_cov(s->P, D);
    process_noise(s, md, &F, h);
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
