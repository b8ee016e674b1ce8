/* Magnetometer-only multiplicative EKF: public API and filter algebra (the
 * measurement update). Design, equations and constants: docs/fsw-ekf.md; the
 * other layers (config, model, health) are listed in fsw_ekf_internal.h.
 * The update exploits that each magnetometer axis touches 3 states. */
#include "fsw_ekf_internal.h"

/* Longest covariance/state sub-step: keeps |omega| h and the Taylor
 * transition matrix accurate (second order) at the rates the filter accepts. */
#define SUBSTEP_MAX_S FSW_C(1.0)

static bool field_plausible(const fsw_ekf_config_t *c, const fsw_vec3_t *b)
{
    fsw_real_t n;
    if (b == 0 || !fsw_vec3_isfinite(b)) {
        return false;
    }
    n = fsw_vec3_norm(b);
    return in_range(n, c->mag_min_T, c->mag_max_T);
}

fsw_status_t fsw_ekf_init(fsw_ekf_state_t *s, const fsw_ekf_config_t *cfg)
{
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    s->n_updates = 0;
    s->n_outliers = 0;
    s->n_input_rejects = 0;
    s->n_resets = 0;
    s->n_hyp_switches = 0;
    s->n_sign_resets = 0;
    s->n_aero_restarts = 0;
    s->prior_p1 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    s->prior_p2 = s->prior_p1;
    s->hyp = 0;
    s->omega0_rad_s = FSW_C(0.0);
    s->n2_rad2_s2 = FSW_C(0.0);
    s->orbit_valid = false;
    s->b_ctrl_age_s = FSW_C(0.0);
    s->b_ctrl_orb_uT = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    s->aero_rho_rel = FSW_C(1.0);
    if (fsw_ekf_config_check(cfg) != FSW_OK) {
        (void)fsw_ekf_config_default(&s->cfg);
        fsw_ekf_unseed(s, (uint8_t)FSW_EKF_OFF);
        return FSW_ERR_CONFIG;
    }
    s->cfg = *cfg;
    fsw_ekf_unseed(s, (uint8_t)FSW_EKF_INITIALISING);
    return FSW_OK;
}

fsw_status_t fsw_ekf_set_density(fsw_ekf_state_t *s, fsw_real_t rho_rel)
{
    if (s == 0) {
        return FSW_ERR_NULL;
    }
    if (s->status == (uint8_t)FSW_EKF_OFF) {
        return FSW_ERR_NOT_READY;
    }
    if (!(rho_rel >= FSW_C(1e-4) && rho_rel <= FSW_C(1e4))) {
        return FSW_ERR_INPUT;
    }
    s->aero_rho_rel = rho_rel;
    return FSW_OK;
}

/* ------------------------------------------------------------------ seed */

fsw_status_t fsw_ekf_seed(fsw_ekf_state_t *s, const fsw_quat_t *q_body_orb, const fsw_vec3_t *omega_rad_s,
                          fsw_real_t sigma_att_rad, fsw_real_t sigma_rate_rad_s)
{
    const fsw_ekf_config_t *c;
    fsw_quat_t qn;
    int i;
    if (s == 0 || q_body_orb == 0 || omega_rad_s == 0) {
        return FSW_ERR_NULL;
    }
    if (s->status == (uint8_t)FSW_EKF_OFF) {
        return FSW_ERR_NOT_READY;
    }
    c = &s->cfg;
    if (!fsw_quat_isfinite(q_body_orb) || !in_range(fsw_quat_norm(q_body_orb), FSW_C(0.9), FSW_C(1.1)) ||
        !fsw_vec3_isfinite(omega_rad_s) || !(fsw_vec3_norm(omega_rad_s) <= c->rate_max_rad_s) ||
        !in_range(sigma_att_rad, FSW_C(1e-5), FSW_C(2.0)) || !in_range(sigma_rate_rad_s, FSW_C(1e-7), FSW_C(0.5))) {
        return FSW_ERR_INPUT;
    }
    (void)fsw_quat_normalize(q_body_orb, &qn);
    fsw_ekf_unseed(s, (uint8_t)FSW_EKF_INITIALISING);
    s->q_body_orb = qn;
    s->omega_rad_s = *omega_rad_s;
    for (i = 0; i < 3; ++i) { /* P was zeroed by fsw_ekf_unseed */
        s->P[IA + i][IA + i] = sigma_att_rad * sigma_att_rad;
        s->P[IW + i][IW + i] = sigma_rate_rad_s * sigma_rate_rad_s;
        s->P[IB + i][IB + i] = (c->sigma0_bias_T * UT_PER_T) * (c->sigma0_bias_T * UT_PER_T);
        s->P[IT + i][IT + i] = dist1_var0(c);
        s->P[IX2 + i][IX2 + i] = dist2_var0(c);
    }
    fsw_ekf_seed_finish(s);
    return FSW_OK;
}

/* ---------------------------------------------------------------- update */

/* Cholesky factor of a symmetric 3x3 (lower); false if not positive definite. */
static bool chol3(const fsw_mat3_t *Sm, fsw_mat3_t *Lm)
{
    fsw_real_t d;
    d = Sm->m[0][0];
    if (!(d > FSW_C(0.0))) {
        return false;
    }
    Lm->m[0][0] = fsw_sqrt(d);
    Lm->m[1][0] = Sm->m[1][0] / Lm->m[0][0];
    Lm->m[2][0] = Sm->m[2][0] / Lm->m[0][0];
    d = Sm->m[1][1] - Lm->m[1][0] * Lm->m[1][0];
    if (!(d > FSW_C(0.0))) {
        return false;
    }
    Lm->m[1][1] = fsw_sqrt(d);
    Lm->m[2][1] = (Sm->m[2][1] - Lm->m[2][0] * Lm->m[1][0]) / Lm->m[1][1];
    d = Sm->m[2][2] - Lm->m[2][0] * Lm->m[2][0] - Lm->m[2][1] * Lm->m[2][1];
    if (!(d > FSW_C(0.0))) {
        return false;
    }
    Lm->m[2][2] = fsw_sqrt(d);
    Lm->m[0][1] = Lm->m[0][2] = Lm->m[1][2] = FSW_C(0.0);
    return true;
}

/* v <- L^-1 v */
static void solve_lower3(const fsw_mat3_t *Lm, fsw_real_t v[3])
{
    v[0] = v[0] / Lm->m[0][0];
    v[1] = (v[1] - Lm->m[1][0] * v[0]) / Lm->m[1][1];
    v[2] = (v[2] - Lm->m[2][0] * v[0] - Lm->m[2][1] * v[1]) / Lm->m[2][2];
}

/* v <- L^-T v */
static void solve_upper3t(const fsw_mat3_t *Lm, fsw_real_t v[3])
{
    v[2] = v[2] / Lm->m[2][2];
    v[1] = (v[1] - Lm->m[2][1] * v[2]) / Lm->m[1][1];
    v[0] = (v[0] - Lm->m[1][0] * v[1] - Lm->m[2][0] * v[2]) / Lm->m[0][0];
}

/* Field (uT) for the control torque over the next period, orbital axes: the
 * bias-corrected measurement when it was accepted, the model otherwise. */
static void set_ctrl_field(fsw_ekf_state_t *s, const fsw_vec3_t *b_body_corr_uT, const fsw_vec3_t *b_orb_uT)
{
    if (b_body_corr_uT != 0) {
        const fsw_mat3_t A = fsw_quat_to_dcm(&s->q_body_orb);
        s->b_ctrl_orb_uT = fsw_mat3_tmul_vec(&A, b_body_corr_uT);
    } else {
        s->b_ctrl_orb_uT = *b_orb_uT;
    }
    s->b_ctrl_age_s = FSW_C(0.0);
    s->b_ctrl_valid = true;
}

/* Rejects a sample whose measured or model field is implausible (true).
 * A plausible model still refreshes the control field, so the torque law
 * keeps a field while the magnetometer is out. */
static bool update_input_rejected(fsw_ekf_state_t *s, const fsw_vec3_t *b_meas_body_T,
                                  const fsw_vec3_t *b_model_orb_T, uint32_t *faults)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const bool model_ok = field_plausible(c, b_model_orb_T);
    const bool meas_ok = field_plausible(c, b_meas_body_T);
    if (meas_ok && model_ok) {
        return false;
    }
    s->n_input_rejects++;
    if (!meas_ok && faults != 0) {
        *faults |= FSW_FAULT_MAG_INVALID;
    }
    if (model_ok && s->seeded) {
        const fsw_vec3_t bo = fsw_vec3_scale(b_model_orb_T, UT_PER_T);
        set_ctrl_field(s, 0, &bo);
    }
    return true;
}

/* Predicted measurement and its Jacobian H = [ [bp x]  0  I  0 ]:
 * A_true b = (I - [dtheta x]) A b = bp + bp x dtheta.
 * Returns the innovation z and the skew block Bx of H. */
static void predicted_measurement(const fsw_ekf_state_t *s, const fsw_vec3_t *bm, const fsw_vec3_t *bo,
                                  fsw_vec3_t *z, fsw_mat3_t *Bx)
{
    const fsw_mat3_t A = fsw_quat_to_dcm(&s->q_body_orb);
    const fsw_vec3_t bp = fsw_mat3_mul_vec(&A, bo);
    int i;
    *Bx = fsw_skew(&bp);
    for (i = 0; i < 3; ++i) {
        z->v[i] = bm->v[i] - bp.v[i] - s->bias_uT.v[i];
    }
}

/* U = P H^T (rows of the n active states) and S = H U + R. H is sparse (two
 * skew entries and one bias 1 per row), so both are formed from Bx without
 * building H. */
static void innovation_cov(const fsw_ekf_state_t *s, const fsw_mat3_t *Bx, fsw_real_t r, int n, fsw_real_t U[N][3],
                           fsw_mat3_t *S)
{
    int i, j, a;
    for (i = 0; i < n; ++i) {
        const fsw_real_t p0 = s->P[i][IA], p1 = s->P[i][IA + 1], p2 = s->P[i][IA + 2];
        for (a = 0; a < 3; ++a) {
            U[i][a] = p0 * Bx->m[a][0] + p1 * Bx->m[a][1] + p2 * Bx->m[a][2] + s->P[i][IB + a];
        }
    }
    /* upper triangle mirrored, so S is exactly symmetric for the factor */
    for (a = 0; a < 3; ++a) {
        for (j = a; j < 3; ++j) {
            S->m[a][j] = Bx->m[a][0] * U[IA][j] + Bx->m[a][1] * U[IA + 1][j] + Bx->m[a][2] * U[IA + 2][j] +
                         U[IB + a][j];
            S->m[j][a] = S->m[a][j];
        }
    }
    for (a = 0; a < 3; ++a) {
        S->m[a][a] += r;
    }
}

/* NIS = z^T S^-1 z through the Cholesky factor L of S (kept for the gain).
 * False when the factor fails: P has lost definiteness. */
static bool innovation_nis(const fsw_mat3_t *S, const fsw_vec3_t *z, fsw_mat3_t *L, fsw_real_t *nis)
{
    fsw_real_t y[3];
    if (!chol3(S, L)) {
        return false;
    }
    y[0] = z->v[0];
    y[1] = z->v[1];
    y[2] = z->v[2];
    solve_lower3(L, y);
    *nis = y[0] * y[0] + y[1] * y[1] + y[2] * y[2];
    return true;
}

/* Outlier: the state and covariance are left as they were; only the
 * counters, the fault and the control field (from the model) move. */
static fsw_status_t update_gated(fsw_ekf_state_t *s, fsw_real_t nis, const fsw_vec3_t *bo, uint32_t *faults)
{
    s->n_outliers++;
    if (s->consecutive_rejects < 0xFFFFu) {
        s->consecutive_rejects++;
    }
    if (faults != 0) {
        *faults |= FSW_FAULT_EKF_OUTLIER;
    }
    set_ctrl_field(s, 0, bo);
    return fsw_ekf_health(s, nis, faults) ? FSW_ERR_NUMERIC : FSW_OK;
}

/* Gain K = U Sg^-1 and the error state dx = K z. While the attitude is
 * uncertain the gain is underweighted (Lear): Sg = (1 + beta) H P H^T + R,
 * which keeps the EKF from collapsing its covariance on a linearisation far
 * from the truth. L holds the factor of S on entry and is refactored for Sg
 * only when beta > 0. False when that factor fails. K has the n active rows;
 * an inactive state gets dx = 0 (its gain is exactly zero). */
static bool update_gain(const fsw_ekf_state_t *s, const fsw_mat3_t *S, fsw_real_t r, fsw_mat3_t *L, int n,
                        fsw_real_t U[N][3], const fsw_vec3_t *z, fsw_real_t K[N][3], fsw_real_t dx[N])
{
    const fsw_ekf_config_t *c = &s->cfg;
    const fsw_real_t beta = (s->sigma_att_max_rad > c->underweight_sigma_rad) ? c->underweight : FSW_C(0.0);
    int i, j, a;
    if (beta > FSW_C(0.0)) {
        fsw_mat3_t Sg;
        for (a = 0; a < 3; ++a) {
            for (j = 0; j < 3; ++j) {
                Sg.m[a][j] = S->m[a][j] + beta * (S->m[a][j] - ((a == j) ? r : FSW_C(0.0)));
            }
        }
        if (!chol3(&Sg, L)) {
            return false;
        }
    }
    for (i = n; i < N; ++i) {
        dx[i] = FSW_C(0.0);
    }
    for (i = 0; i < n; ++i) {
        fsw_real_t v[3];
        v[0] = U[i][0];
        v[1] = U[i][1];
        v[2] = U[i][2];
        solve_lower3(L, v);
        solve_upper3t(L, v);
        K[i][0] = v[0];
        K[i][1] = v[1];
        K[i][2] = v[2];
        dx[i] = v[0] * z->v[0] + v[1] * z->v[1] + v[2] * z->v[2];
    }
    return true;
}

/* (K_r, U_r) . (W_c, K_c), summed as two dot products of three */
static inline fsw_real_t joseph_term(fsw_real_t k0, fsw_real_t k1, fsw_real_t k2, fsw_real_t u0, fsw_real_t u1,
                                     fsw_real_t u2, const fsw_real_t z[6])
{
    return ((k0 * z[0] + k1 * z[1]) + k2 * z[2]) + ((u0 * z[3] + u1 * z[4]) + u2 * z[5]);
}

/* (a negative array size stops the build if the active state counts, 12 and 15, are not multiples of 3) */
typedef char ekf_joseph_rows_of_three[(IX2 % 3 == 0 && N % 3 == 0) ? 1 : -1];

/* Joseph form, valid for any gain (the underweighted one is not optimal):
 *   P+ = (I - K H) P (I - K H)^T + K R K^T = P - K U^T - U K^T + K S K^T
 *      = P - K W^T - U K^T,   W = U - K S   (so P+_ij = P_ij - (K_i, U_i) . (W_j, K_j)),
 * evaluated on the upper triangle and mirrored, so P stays exactly
 * symmetric, in one pass over the n active states (an inactive one has
 * K = U = 0: its rows of P would not change). */
static void joseph_update(fsw_real_t P[N][N], fsw_real_t U[N][3], fsw_real_t K[N][3], const fsw_mat3_t *S, int n)
{
    fsw_real_t Z[N][6];
    const fsw_real_t s00 = S->m[0][0], s01 = S->m[0][1], s02 = S->m[0][2], s10 = S->m[1][0], s11 = S->m[1][1];
    const fsw_real_t s12 = S->m[1][2], s20 = S->m[2][0], s21 = S->m[2][1], s22 = S->m[2][2];
    int i, j;
    /* Z_j = (W_j, K_j) packed so the inner loop reads one contiguous row; S in registers */
    for (i = 0; i < n; ++i) {
        const fsw_real_t k0 = K[i][0], k1 = K[i][1], k2 = K[i][2];
        Z[i][0] = U[i][0] - (k0 * s00 + k1 * s10 + k2 * s20);
        Z[i][1] = U[i][1] - (k0 * s01 + k1 * s11 + k2 * s21);
        Z[i][2] = U[i][2] - (k0 * s02 + k1 * s12 + k2 * s22);
        Z[i][3] = k0;
        Z[i][4] = k1;
        Z[i][5] = k2;
    }
    /* Three rows per pass share each Z_j load (n = 12 or 15). An entry (r, c), r <= c, takes row r's
     * (K_r, U_r) and Z_c; the diagonal block first, then the columns right of it. */
    for (i = 0; i + 2 < n; i += 3) {
        fsw_real_t *ra = P[i], *rb = P[i + 1], *rc = P[i + 2];
        const fsw_real_t *za = Z[i], *zb = Z[i + 1], *zc = Z[i + 2];
        const fsw_real_t ka0 = K[i][0], ka1 = K[i][1], ka2 = K[i][2];
        const fsw_real_t ua0 = U[i][0], ua1 = U[i][1], ua2 = U[i][2];
        const fsw_real_t kb0 = K[i + 1][0], kb1 = K[i + 1][1], kb2 = K[i + 1][2];
        const fsw_real_t ub0 = U[i + 1][0], ub1 = U[i + 1][1], ub2 = U[i + 1][2];
        const fsw_real_t kc0 = K[i + 2][0], kc1 = K[i + 2][1], kc2 = K[i + 2][2];
        const fsw_real_t uc0 = U[i + 2][0], uc1 = U[i + 2][1], uc2 = U[i + 2][2];
        ra[i] -= joseph_term(ka0, ka1, ka2, ua0, ua1, ua2, za);
        ra[i + 1] -= joseph_term(ka0, ka1, ka2, ua0, ua1, ua2, zb);
        ra[i + 2] -= joseph_term(ka0, ka1, ka2, ua0, ua1, ua2, zc);
        rb[i + 1] -= joseph_term(kb0, kb1, kb2, ub0, ub1, ub2, zb);
        rb[i + 2] -= joseph_term(kb0, kb1, kb2, ub0, ub1, ub2, zc);
        rc[i + 2] -= joseph_term(kc0, kc1, kc2, uc0, uc1, uc2, zc);
        rb[i] = ra[i + 1];
        rc[i] = ra[i + 2];
        rc[i + 1] = rb[i + 2];
        for (j = i + 3; j < n; ++j) {
            const fsw_real_t *zj = Z[j];
            const fsw_real_t va = ra[j] - joseph_term(ka0, ka1, ka2, ua0, ua1, ua2, zj);
            const fsw_real_t vb = rb[j] - joseph_term(kb0, kb1, kb2, ub0, ub1, ub2, zj);
            const fsw_real_t vc = rc[j] - joseph_term(kc0, kc1, kc2, uc0, uc1, uc2, zj);
            ra[j] = va;
            rb[j] = vb;
            rc[j] = vc;
            P[j][i] = va;
            P[j][i + 1] = vb;
            P[j][i + 2] = vc;
        }
    }
    floor_diag(P);
}

/* Inject the error state into the reference, which is where the filter
 * keeps it between updates (the error state is implicitly reset to zero). */
static void inject_error_state(fsw_ekf_state_t *s, const fsw_real_t dx[N])
{
    fsw_quat_t dq, qn;
    int i;
    dq.x = FSW_C(0.5) * dx[IA];
    dq.y = FSW_C(0.5) * dx[IA + 1];
    dq.z = FSW_C(0.5) * dx[IA + 2];
    dq.w = FSW_C(1.0);
    qn = fsw_quat_mul(&dq, &s->q_body_orb);
    (void)fsw_quat_normalize(&qn, &s->q_body_orb);
    for (i = 0; i < 3; ++i) {
        s->omega_rad_s.v[i] += dx[IW + i];
        s->bias_uT.v[i] += dx[IB + i];
        s->tau_uNm.v[i] += dx[IT + i];
        s->dist2.v[i] += dx[IX2 + i];
    }
}

fsw_status_t fsw_ekf_update(fsw_ekf_state_t *s, const fsw_vec3_t *b_meas_body_T, const fsw_vec3_t *b_model_orb_T,
                            uint32_t *faults)
{
    const fsw_ekf_config_t *c;
    fsw_mat3_t Bx, S, L;
    fsw_vec3_t bm, bo, z, bcorr;
    fsw_real_t dx[N], U[N][3], K[N][3];
    fsw_real_t r, nis;
    int i, n;

    if (s == 0) {
        return FSW_ERR_NULL;
    }
    if (s->status == (uint8_t)FSW_EKF_OFF) {
        return FSW_ERR_NOT_READY;
    }
    if (update_input_rejected(s, b_meas_body_T, b_model_orb_T, faults)) {
        return FSW_ERR_INPUT;
    }
    c = &s->cfg;
    bm = fsw_vec3_scale(b_meas_body_T, UT_PER_T);
    bo = fsw_vec3_scale(b_model_orb_T, UT_PER_T);
    if (!s->seeded) {
        fsw_ekf_seed_field(s, &bm, &bo);
        set_ctrl_field(s, &bm, &bo);
        return FSW_OK;
    }

    n = fsw_ekf_active_states(c);
    predicted_measurement(s, &bm, &bo, &z, &Bx);
    r = (c->mag_sigma_T * UT_PER_T) * (c->mag_sigma_T * UT_PER_T);
    innovation_cov(s, &Bx, r, n, U, &S);
    if (!innovation_nis(&S, &z, &L, &nis)) {
        fsw_ekf_divergence(s, faults);
        return FSW_ERR_NUMERIC;
    }
    if (!(nis <= c->gate_nis)) {
        return update_gated(s, nis, &bo, faults);
    }
    s->consecutive_rejects = 0;
    if (!update_gain(s, &S, r, &L, n, U, &z, K, dx)) {
        fsw_ekf_divergence(s, faults);
        return FSW_ERR_NUMERIC;
    }
    joseph_update(s->P, U, K, &S, n);
    inject_error_state(s, dx);
    s->n_updates++;
    s->sigma_att_max_rad = fsw_ekf_att_sigma_max(s);
    if (fsw_ekf_state_blown(s)) {
        fsw_ekf_divergence(s, faults);
        return FSW_ERR_NUMERIC;
    }
    for (i = 0; i < 3; ++i) {
        bcorr.v[i] = bm.v[i] - s->bias_uT.v[i];
    }
    set_ctrl_field(s, &bcorr, &bo);
    return fsw_ekf_health(s, nis, faults) ? FSW_ERR_NUMERIC : FSW_OK;
}

/* --------------------------------------------------------------- predict */

fsw_status_t fsw_ekf_predict(fsw_ekf_state_t *s, const fsw_vec3_t *dipole_Am2, const fsw_orbit_frame_t *orbit,
                             fsw_real_t dt_s, uint32_t *faults)
{
    const fsw_ekf_config_t *c;
    ekf_model_t md;
    fsw_status_t st = FSW_OK;
    int i, nsub;
    fsw_real_t h;

    if (s == 0) {
        return FSW_ERR_NULL;
    }
    if (s->status == (uint8_t)FSW_EKF_OFF) {
        return FSW_ERR_NOT_READY;
    }
    c = &s->cfg;
    if (!in_range(dt_s, FSW_C(1e-6), c->dt_max_s)) {
        return FSW_ERR_INPUT;
    }
    if (orbit != 0 && in_range(orbit->omega0_rad_s, FSW_C(0.0), FSW_C(1e-2)) &&
        in_range(orbit->n2_rad2_s2, FSW_C(0.0), FSW_C(1e-4))) {
        s->omega0_rad_s = orbit->omega0_rad_s;
        s->n2_rad2_s2 = orbit->n2_rad2_s2;
        s->orbit_valid = true;
    } else {
        st = FSW_ERR_INPUT;
    }
    s->b_ctrl_age_s += dt_s;
    if (!s->seeded) {
        return (st == FSW_OK) ? FSW_ERR_NOT_READY : st;
    }

    fsw_ekf_aero_rescale(s);
    if (!fsw_ekf_model_build(s, dipole_Am2, dt_s, &md)) {
        st = FSW_ERR_INPUT;
    }

    nsub = (int)(dt_s / SUBSTEP_MAX_S);
    if ((fsw_real_t)nsub * SUBSTEP_MAX_S < dt_s) {
        nsub++;
    }
    h = dt_s / (fsw_real_t)nsub;
    for (i = 0; i < nsub; ++i) {
        fsw_ekf_cov_step(s, &md, h);
        fsw_ekf_state_step(s, &md, h);
    }
    /* Covariance blow-up (e.g. a long magnetometer outage after the trial):
     * the attitude trace beyond 3 div_sigma^2 means the estimate no longer
     * says anything; restart rather than keep reporting it. */
    if (fsw_ekf_state_blown(s) ||
        (s->status >= (uint8_t)FSW_EKF_CONVERGING &&
         s->P[IA][IA] + s->P[IA + 1][IA + 1] + s->P[IA + 2][IA + 2] >
             FSW_C(3.0) * c->div_sigma_rad * c->div_sigma_rad)) {
        fsw_ekf_divergence(s, faults);
        return FSW_ERR_NUMERIC;
    }
    return st;
}

/* ----------------------------------------------------------------- query */

fsw_status_t fsw_ekf_get(const fsw_ekf_state_t *s, fsw_ekf_out_t *out)
{
    fsw_mat3_t A;
    int i;
    if (s == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    out->status = s->status;
    out->nis_avg = s->nis_avg;
    out->q_body_orb = s->q_body_orb;
    out->omega_rad_s = s->omega_rad_s;
    out->bias_T = fsw_vec3_scale(&s->bias_uT, T_PER_UT);
    out->tau_Nm = fsw_vec3_scale(&s->tau_uNm, (s->cfg.dist_model == (uint8_t)FSW_EKF_DIST_DIPOLE)
                                                  ? FSW_C(1.0) / MAM2_PER_AM2 : T_PER_UT);
    out->dist2 = fsw_vec3_scale(&s->dist2, FSW_C(1.0) / model_unit(s->cfg.dist2_model));
    out->sigma_att_max_rad = s->sigma_att_max_rad;
    out->usable = s->seeded && s->converged_once && s->sigma_att_max_rad < s->cfg.use_sigma_rad;
    if (!s->seeded) {
        out->q_body_orb = fsw_quat_identity();
        out->rate_body_orb_rad_s = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        out->omega_rad_s = out->rate_body_orb_rad_s;
        out->bias_T = out->rate_body_orb_rad_s;
        out->tau_Nm = out->rate_body_orb_rad_s;
        out->dist2 = out->rate_body_orb_rad_s;
        out->sigma_att_rad = out->rate_body_orb_rad_s;
        out->sigma_rate_rad_s = out->rate_body_orb_rad_s;
        out->sigma_att_max_rad = FSW_C(0.0);
        return FSW_ERR_NOT_READY;
    }
    A = fsw_quat_to_dcm(&s->q_body_orb);
    for (i = 0; i < 3; ++i) {
        out->rate_body_orb_rad_s.v[i] = s->omega_rad_s.v[i] - s->omega0_rad_s * A.m[i][1];
        out->sigma_att_rad.v[i] = fsw_sqrt(s->P[IA + i][IA + i]);
        out->sigma_rate_rad_s.v[i] = fsw_sqrt(s->P[IW + i][IW + i]);
    }
    return FSW_OK;
}

bool fsw_ekf_covariance_spd(const fsw_ekf_state_t *s)
{
    fsw_real_t L[N][N];
    int i, j, k;
    if (s == 0) {
        return false;
    }
    for (i = 0; i < N; ++i) {
        for (j = 0; j < N; ++j) {
            if (!(s->P[i][j] == s->P[j][i])) {
                return false;
            }
        }
    }
    for (j = 0; j < N; ++j) {
        fsw_real_t d = s->P[j][j];
        for (k = 0; k < j; ++k) {
            d -= L[j][k] * L[j][k];
        }
        if (!(d > FSW_C(0.0))) {
            return false;
        }
        L[j][j] = fsw_sqrt(d);
        for (i = j + 1; i < N; ++i) {
            fsw_real_t v = s->P[i][j];
            for (k = 0; k < j; ++k) {
                v -= L[i][k] * L[j][k];
            }
            L[i][j] = v / L[j][j];
        }
    }
    return true;
}
