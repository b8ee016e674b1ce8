/* Magnetometer-only multiplicative EKF. Design, equations and constants:
 * docs/fsw-ekf.md. Matrix work is written as fixed-size loops over the 12x12
 * covariance, exploiting that the bias and torque rows of the transition
 * matrix are identity and that each magnetometer axis touches 3 states. */
#include "fsw_ekf.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define N FSW_EKF_N
#define IA FSW_EKF_IX_ATT
#define IW FSW_EKF_IX_RATE
#define IB FSW_EKF_IX_BIAS
#define IT FSW_EKF_IX_TORQUE
#define IX2 FSW_EKF_IX_DIST2

/* Internal units of the bias (uT) and disturbance torque (uN m) states. */
#define UT_PER_T FSW_C(1e6)
#define T_PER_UT FSW_C(1e-6)
/* The dipole model's state is kept in mA m^2: with B in uT, p x B is then in nN m
 * (1e-3 uN m), and a typical 1e-3..1e-2 A m^2 residual is 1..10 in the state. */
#define MAM2_PER_AM2 FSW_C(1e3)
#define UNM_PER_MAM2_UT FSW_C(1e-3)

/* Covariance diagonal floors: below these the filter would trust itself more
 * than float arithmetic can represent a correction (1e-5 rad, 1e-7 rad/s,
 * 1 nT, 1e-11 N m), and a zero variance would make P singular. */
#define FLOOR_ATT FSW_C(1e-10)
#define FLOOR_RATE FSW_C(1e-14)
#define FLOOR_BIAS FSW_C(1e-6)
#define FLOOR_TAU FSW_C(1e-10)
/* Longest covariance/state sub-step: keeps |omega| h and the Taylor
 * transition matrix accurate (second order) at the rates the filter accepts. */
#define SUBSTEP_MAX_S FSW_C(1.0)
/* A control field older than this (no update for that long) is not used for
 * m x B: the field turns ~0.13 deg/s in the orbital frame. */
#define B_CTRL_MAX_AGE_S FSW_C(30.0)
/* NIS samples are clipped before averaging so one wild sample cannot by
 * itself trip the divergence test, while a run of them still does. */
#define NIS_CLIP_FACTOR FSW_C(4.0)
/* CONVERGED is left only when the criteria are exceeded by this factor
 * (hysteresis, so telemetry does not chatter at the threshold). */
#define CONV_EXIT_FACTOR FSW_C(1.5)

/* ---------------------------------------------------------------- config */

fsw_status_t fsw_ekf_config_default(fsw_ekf_config_t *c)
{
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    c->inertia_kg_m2 = fsw_vec3(FSW_C(1.2e-2), FSW_C(1.1e-2), FSW_C(0.5e-2));
    c->ctrl_duty = FSW_C(1.0);
    c->mag_sigma_T = FSW_C(300e-9);
    c->mag_min_T = FSW_C(5e-6);
    c->mag_max_T = FSW_C(1e-4);
    c->q_att_rad2_s = FSW_C(1e-12);
    c->q_torque_Nm2_s = FSW_C(1e-14);
    c->q_bias_T2_s = FSW_C(1e-18);
    c->q_tau_Nm2_s = FSW_C(1e-19);
    c->n_hyp = 4;
    c->sigma0_att_perp_rad = FSW_C(0.1);
    c->sigma0_att_about_rad = FSW_C(0.8);
    c->sigma0_rate_rad_s = FSW_C(0.02);
    c->sigma0_bias_T = FSW_C(1e-6);
    c->sigma0_tau_Nm = FSW_C(5e-7);
    c->dist_model = (uint8_t)FSW_EKF_DIST_CONST;
    c->dist2_model = (uint8_t)FSW_EKF_DIST_NONE;
    c->sigma0_dist2 = FSW_C(5e-7);
    c->q_dist2 = FSW_C(0.0);
    c->gate_nis = FSW_C(16.27);
    c->nis_window = FSW_C(50.0);
    c->trial_updates = 600;
    c->trial_nis_max = FSW_C(12.0);
    c->conv_sigma_rad = FSW_C(0.0524);
    c->conv_nis_max = FSW_C(6.0);
    c->conv_updates = 1800;
    c->div_nis = FSW_C(30.0);
    c->div_sigma_rad = FSW_C(0.7);
    c->max_rejects = 60;
    c->underweight = FSW_C(1.0);
    c->underweight_sigma_rad = FSW_C(0.02);
    c->use_sigma_rad = FSW_C(4.0);
    c->dt_max_s = FSW_C(10.0);
    c->rate_max_rad_s = FSW_C(0.35);
    c->bias_max_T = FSW_C(2e-5);
    c->tau_max_Nm = FSW_C(1e-5);
    c->dipole_max_Am2 = FSW_C(1.0);
    return FSW_OK;
}

static bool in_range(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi; /* false for NaN */
}

fsw_status_t fsw_ekf_config_check(const fsw_ekf_config_t *c)
{
    int i;
    bool ok = true;
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    for (i = 0; i < 3; ++i) {
        ok = ok && in_range(c->inertia_kg_m2.v[i], FSW_C(1e-5), FSW_C(10.0));
    }
    ok = ok && in_range(c->ctrl_duty, FSW_C(1e-3), FSW_C(1.0));
    ok = ok && in_range(c->mag_sigma_T, FSW_C(1e-9), FSW_C(1e-5));
    ok = ok && in_range(c->mag_min_T, FSW_C(0.0), FSW_C(1e-4));
    ok = ok && in_range(c->mag_max_T, c->mag_min_T + FSW_C(1e-7), FSW_C(1e-3));
    ok = ok && in_range(c->q_att_rad2_s, FSW_C(0.0), FSW_C(1e-2));
    ok = ok && in_range(c->q_torque_Nm2_s, FSW_C(0.0), FSW_C(1e-8));
    ok = ok && in_range(c->q_bias_T2_s, FSW_C(0.0), FSW_C(1e-12));
    ok = ok && in_range(c->q_tau_Nm2_s, FSW_C(0.0), FSW_C(1e-10));
    ok = ok && c->n_hyp >= 1 && c->n_hyp <= 8;
    ok = ok && in_range(c->sigma0_att_perp_rad, FSW_C(1e-4), FSW_C(1.0));
    ok = ok && in_range(c->sigma0_att_about_rad, FSW_C(1e-4), FSW_C(2.0));
    ok = ok && in_range(c->sigma0_rate_rad_s, FSW_C(1e-6), FSW_C(0.5));
    ok = ok && in_range(c->sigma0_bias_T, FSW_C(1e-9), FSW_C(1e-4));
    ok = ok && ((c->dist_model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? in_range(c->sigma0_tau_Nm, FSW_C(1e-8), FSW_C(1.0))
                                                               : in_range(c->sigma0_tau_Nm, FSW_C(1e-11), FSW_C(1e-4)));
    ok = ok && c->dist_model < (uint8_t)FSW_EKF_DIST_NONE && c->dist2_model < (uint8_t)FSW_EKF_DIST_COUNT;
    ok = ok && ((c->dist2_model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? in_range(c->sigma0_dist2, FSW_C(1e-8), FSW_C(1.0))
                                                                : in_range(c->sigma0_dist2, FSW_C(1e-11), FSW_C(1e-4)));
    ok = ok && in_range(c->q_dist2, FSW_C(0.0), FSW_C(1e-10));
    ok = ok && in_range(c->gate_nis, FSW_C(3.0), FSW_C(1e4));
    ok = ok && in_range(c->nis_window, FSW_C(1.0), FSW_C(1e4));
    ok = ok && c->trial_updates >= 1;
    ok = ok && in_range(c->trial_nis_max, FSW_C(3.0), FSW_C(1e4));
    ok = ok && in_range(c->conv_sigma_rad, FSW_C(1e-4), FSW_C(1.0));
    ok = ok && in_range(c->conv_nis_max, FSW_C(1.0), FSW_C(1e4));
    ok = ok && c->conv_updates >= 1;
    ok = ok && in_range(c->div_nis, c->conv_nis_max, FSW_C(1e5));
    ok = ok && in_range(c->div_sigma_rad, c->conv_sigma_rad, FSW_C(4.0));
    ok = ok && c->max_rejects >= 1;
    ok = ok && in_range(c->underweight, FSW_C(0.0), FSW_C(10.0));
    ok = ok && in_range(c->underweight_sigma_rad, FSW_C(0.0), FSW_C(4.0));
    ok = ok && in_range(c->use_sigma_rad, FSW_C(1e-4), FSW_C(4.0));
    ok = ok && in_range(c->dt_max_s, FSW_C(1e-3), FSW_C(10.0));
    ok = ok && in_range(c->rate_max_rad_s, FSW_C(1e-3), FSW_C(1.0));
    ok = ok && in_range(c->bias_max_T, FSW_C(1e-8), FSW_C(1e-3));
    ok = ok && in_range(c->tau_max_Nm, FSW_C(1e-9), FSW_C(1e-2));
    ok = ok && in_range(c->dipole_max_Am2, FSW_C(1e-3), FSW_C(1e2));
    return ok ? FSW_OK : FSW_ERR_CONFIG;
}

/* --------------------------------------------------------------- helpers */

/* sqrt of the largest eigenvalue of the symmetric PSD attitude block, by
 * power iteration from the largest diagonal axis: the Rayleigh quotient is
 * exact to second order in the iterate error, so three steps are enough for
 * telemetry and thresholds, at ~50 flops and no trigonometry. */
static fsw_real_t att_sigma_max(const fsw_ekf_state_t *s)
{
    fsw_real_t v[3] = {FSW_C(0.0), FSW_C(0.0), FSW_C(0.0)};
    fsw_real_t w[3], num, den;
    int it, i, j, imax = 0;
    for (i = 1; i < 3; ++i) {
        if (s->P[IA + i][IA + i] > s->P[IA + imax][IA + imax]) {
            imax = i;
        }
    }
    v[imax] = FSW_C(1.0);
    for (i = 0; i < 3; ++i) {
        v[i] += FSW_C(0.1); /* off any exact null direction of the start axis */
    }
    num = FSW_C(0.0);
    den = FSW_C(1.0);
    for (it = 0; it < 3; ++it) {
        fsw_real_t n2 = FSW_C(0.0);
        for (i = 0; i < 3; ++i) {
            w[i] = FSW_C(0.0);
            for (j = 0; j < 3; ++j) {
                w[i] += s->P[IA + i][IA + j] * v[j];
            }
        }
        num = w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
        den = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        for (i = 0; i < 3; ++i) {
            n2 += w[i] * w[i];
        }
        if (!(n2 > FSW_C(0.0))) {
            break;
        }
        n2 = FSW_C(1.0) / fsw_sqrt(n2);
        for (i = 0; i < 3; ++i) {
            v[i] = w[i] * n2;
        }
    }
    if (!(den > FSW_C(0.0)) || !(num > FSW_C(0.0))) {
        return FSW_C(0.0);
    }
    return fsw_sqrt(num / den);
}

/* State units per SI unit of a disturbance state of this model (uN m per N m, or mA m^2 per A m^2). */
static fsw_real_t model_unit(uint8_t model)
{
    return (model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? MAM2_PER_AM2 : UT_PER_T;
}

static fsw_real_t dist_unit(const fsw_ekf_config_t *c)
{
    return model_unit(c->dist_model);
}

/* Limit of a disturbance state's norm, in state units. */
static fsw_real_t model_max(const fsw_ekf_config_t *c, uint8_t model)
{
    return (model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? c->dipole_max_Am2 * MAM2_PER_AM2 : c->tau_max_Nm * UT_PER_T;
}

/* Initial variance of the second disturbance state (a NONE state keeps the floor). */
static fsw_real_t dist2_var0(const fsw_ekf_config_t *c)
{
    const fsw_real_t sg = c->sigma0_dist2 * model_unit(c->dist2_model);
    return (c->dist2_model == (uint8_t)FSW_EKF_DIST_NONE) ? FLOOR_TAU : sg * sg;
}

/* Written as "below the floor" so that a NaN stays NaN and is caught by
 * state_finite instead of being silently replaced by the floor. */
static void floor_one(fsw_real_t *p, fsw_real_t floor)
{
    if (*p < floor) {
        *p = floor;
    }
}

static void floor_diag(fsw_real_t P[N][N])
{
    int i;
    for (i = 0; i < 3; ++i) {
        floor_one(&P[IA + i][IA + i], FLOOR_ATT);
        floor_one(&P[IW + i][IW + i], FLOOR_RATE);
        floor_one(&P[IB + i][IB + i], FLOOR_BIAS);
        floor_one(&P[IT + i][IT + i], FLOOR_TAU);
        floor_one(&P[IX2 + i][IX2 + i], FLOOR_TAU);
    }
}

/* One accumulated sum carries any NaN or inf of the state or of the
 * diagonal of P (NaN propagates, inf - inf is NaN). Off-diagonal entries are
 * not summed: every propagation mixes them into the diagonal, so a bad one
 * is caught at the next predict at a seventh of the cost. */
static bool state_finite(const fsw_ekf_state_t *s)
{
    const fsw_quat_t *q = &s->q_body_orb;
    fsw_real_t acc = q->x + q->y + q->z + q->w;
    bool diag_ok = true;
    int i;
    for (i = 0; i < 3; ++i) {
        acc += s->omega_rad_s.v[i] + s->bias_uT.v[i] + s->tau_uNm.v[i] + s->dist2.v[i];
    }
    for (i = 0; i < N; ++i) {
        acc += s->P[i][i];
        diag_ok = diag_ok && s->P[i][i] > FSW_C(0.0);
    }
    return fsw_isfinite(acc) && diag_ok;
}

static fsw_real_t norm2(const fsw_vec3_t *a)
{
    return a->v[0] * a->v[0] + a->v[1] * a->v[1] + a->v[2] * a->v[2];
}

/* State outside its physical envelope, or P not finite: the estimate is
 * meaningless and has to be restarted. */
static bool state_blown(const fsw_ekf_state_t *s)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const fsw_real_t bmax = c->bias_max_T * UT_PER_T;
    const fsw_real_t tmax = model_max(c, c->dist_model), tmax2 = model_max(c, c->dist2_model);
    if (!state_finite(s)) {
        return true;
    }
    return !(norm2(&s->omega_rad_s) <= c->rate_max_rad_s * c->rate_max_rad_s) ||
           !(norm2(&s->bias_uT) <= bmax * bmax) || !(norm2(&s->tau_uNm) <= tmax * tmax) ||
           !(norm2(&s->dist2) <= tmax2 * tmax2);
}

static bool field_plausible(const fsw_ekf_config_t *c, const fsw_vec3_t *b)
{
    fsw_real_t n;
    if (b == 0 || !fsw_vec3_isfinite(b)) {
        return false;
    }
    n = fsw_vec3_norm(b);
    return in_range(n, c->mag_min_T, c->mag_max_T);
}

/* Forget the estimate; the next valid sample seeds hypothesis `hyp`. */
static void ekf_unseed(fsw_ekf_state_t *s, uint8_t status)
{
    int i, j;
    s->seeded = false;
    s->status = status;
    s->q_body_orb = fsw_quat_identity();
    s->omega_rad_s = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    s->bias_uT = s->omega_rad_s;
    s->tau_uNm = s->omega_rad_s;
    s->dist2 = s->omega_rad_s;
    for (i = 0; i < N; ++i) {
        for (j = 0; j < N; ++j) {
            s->P[i][j] = FSW_C(0.0);
        }
    }
    s->b_ctrl_valid = false;
    s->nis_last = FSW_C(0.0);
    s->nis_avg = FSW_C(0.0);
    s->sigma_att_max_rad = FSW_C(0.0);
    s->phase_updates = 0;
    s->good_updates = 0;
    s->consecutive_rejects = 0;
    s->converged_once = false;
}

static void ekf_divergence(fsw_ekf_state_t *s, uint32_t *faults)
{
    s->n_resets++;
    s->hyp = (uint8_t)((s->hyp + 1u) % s->cfg.n_hyp);
    ekf_unseed(s, (uint8_t)FSW_EKF_DIVERGED);
    if (faults != 0) {
        *faults |= FSW_FAULT_EKF_DIVERGED;
    }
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
    s->hyp = 0;
    s->omega0_rad_s = FSW_C(0.0);
    s->n2_rad2_s2 = FSW_C(0.0);
    s->orbit_valid = false;
    s->b_ctrl_age_s = FSW_C(0.0);
    s->b_ctrl_orb_uT = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    if (fsw_ekf_config_check(cfg) != FSW_OK) {
        (void)fsw_ekf_config_default(&s->cfg);
        ekf_unseed(s, (uint8_t)FSW_EKF_OFF);
        return FSW_ERR_CONFIG;
    }
    s->cfg = *cfg;
    ekf_unseed(s, (uint8_t)FSW_EKF_INITIALISING);
    return FSW_OK;
}

/* ------------------------------------------------------------------ seed */

/* Unit vector of a, or `fallback` when a is too short to have a direction. */
static fsw_vec3_t unit_or(const fsw_vec3_t *a, const fsw_vec3_t *fallback)
{
    fsw_vec3_t u;
    if (fsw_vec3_normalize(a, &u) != FSW_OK) {
        return *fallback;
    }
    return u;
}

/* Common tail of every seed: P floored, health counters restarted. */
static void seed_finish(fsw_ekf_state_t *s)
{
    floor_diag(s->P);
    s->seeded = true;
    s->status = (uint8_t)FSW_EKF_INITIALISING;
    /* A consistent filter averages NIS = 3 (degrees of freedom). */
    s->nis_avg = FSW_C(3.0);
    s->nis_last = FSW_C(3.0);
    s->phase_updates = 0;
    s->good_updates = 0;
    s->consecutive_rejects = 0;
    s->converged_once = false;
    s->sigma_att_max_rad = att_sigma_max(s);
}

/* Attitude that maps the model field direction onto the measured one, with
 * hypothesis `hyp` for the rotation about it (which one sample cannot see). */
static void ekf_seed(fsw_ekf_state_t *s, const fsw_vec3_t *b_body, const fsw_vec3_t *b_orb)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const fsw_vec3_t ex = fsw_vec3(FSW_C(1.0), FSW_C(0.0), FSW_C(0.0));
    const fsw_vec3_t ey = fsw_vec3(FSW_C(0.0), FSW_C(1.0), FSW_C(0.0));
    fsw_vec3_t t1, t2, t3, s1, s2, s3, aux, tmp, o_orb;
    fsw_mat3_t A;
    fsw_real_t phi, cp, sp;
    int i, j;

    t1 = unit_or(b_orb, &ex);
    aux = (fsw_fabs(t1.v[1]) < FSW_C(0.9)) ? ey : ex;
    tmp = fsw_vec3_cross(&t1, &aux);
    t2 = unit_or(&tmp, &ey);
    t3 = fsw_vec3_cross(&t1, &t2);

    s1 = unit_or(b_body, &ex);
    aux = (fsw_fabs(s1.v[1]) < FSW_C(0.9)) ? ey : ex;
    tmp = fsw_vec3_cross(&s1, &aux);
    s2 = unit_or(&tmp, &ey);
    s3 = fsw_vec3_cross(&s1, &s2);
    phi = FSW_C(2.0) * FSW_PI * (fsw_real_t)s->hyp / (fsw_real_t)c->n_hyp;
    cp = fsw_cos(phi);
    sp = fsw_sin(phi);
    for (i = 0; i < 3; ++i) {
        const fsw_real_t a2 = cp * s2.v[i] + sp * s3.v[i];
        const fsw_real_t a3 = cp * s3.v[i] - sp * s2.v[i];
        s2.v[i] = a2;
        s3.v[i] = a3;
    }
    /* A = sum_k s_k t_k^T maps each orbital triad vector onto its body one. */
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            A.m[i][j] = s1.v[i] * t1.v[j] + s2.v[i] * t2.v[j] + s3.v[i] * t3.v[j];
        }
    }
    s->q_body_orb = fsw_dcm_to_quat(&A);
    /* Prior rate: at rest in the orbital frame (Omega = 0); after detumble the
     * residual Omega is well inside sigma0_rate. */
    o_orb = fsw_vec3(FSW_C(0.0), s->omega0_rad_s, FSW_C(0.0));
    s->omega_rad_s = fsw_mat3_mul_vec(&A, &o_orb);
    s->bias_uT = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    s->tau_uNm = s->bias_uT;
    s->dist2 = s->bias_uT;
    for (i = 0; i < N; ++i) {
        for (j = 0; j < N; ++j) {
            s->P[i][j] = FSW_C(0.0);
        }
    }
    {
        const fsw_real_t vp = c->sigma0_att_perp_rad * c->sigma0_att_perp_rad;
        const fsw_real_t va = c->sigma0_att_about_rad * c->sigma0_att_about_rad;
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                const fsw_real_t ss = s1.v[i] * s1.v[j];
                s->P[IA + i][IA + j] = va * ss + vp * (((i == j) ? FSW_C(1.0) : FSW_C(0.0)) - ss);
            }
            s->P[IW + i][IW + i] = c->sigma0_rate_rad_s * c->sigma0_rate_rad_s;
            s->P[IB + i][IB + i] = (c->sigma0_bias_T * UT_PER_T) * (c->sigma0_bias_T * UT_PER_T);
            s->P[IT + i][IT + i] = (c->sigma0_tau_Nm * dist_unit(c)) * (c->sigma0_tau_Nm * dist_unit(c));
            s->P[IX2 + i][IX2 + i] = dist2_var0(c);
        }
    }
    seed_finish(s);
}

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
    ekf_unseed(s, (uint8_t)FSW_EKF_INITIALISING);
    s->q_body_orb = qn;
    s->omega_rad_s = *omega_rad_s;
    for (i = 0; i < 3; ++i) { /* P was zeroed by ekf_unseed */
        s->P[IA + i][IA + i] = sigma_att_rad * sigma_att_rad;
        s->P[IW + i][IW + i] = sigma_rate_rad_s * sigma_rate_rad_s;
        s->P[IB + i][IB + i] = (c->sigma0_bias_T * UT_PER_T) * (c->sigma0_bias_T * UT_PER_T);
        s->P[IT + i][IT + i] = (c->sigma0_tau_Nm * dist_unit(c)) * (c->sigma0_tau_Nm * dist_unit(c));
        s->P[IX2 + i][IX2 + i] = dist2_var0(c);
    }
    seed_finish(s);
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

/* Health bookkeeping after a processed (accepted or gated) sample.
 * Returns true when the filter was reset for divergence.
 * CONVERGED needs conv_updates consecutive samples with sigma_att below
 * conv_sigma_rad and a consistent NIS average: an EKF started in the wrong
 * basin shrinks its covariance and keeps a normal NIS for many minutes
 * (the rotation about the field is only seen through the slow turn of the
 * field and the dynamics), so a short test declares false convergence. */
static bool ekf_health(fsw_ekf_state_t *s, fsw_real_t nis, uint32_t *faults)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const fsw_real_t clip = NIS_CLIP_FACTOR * c->gate_nis;
    const fsw_real_t sig = s->sigma_att_max_rad;
    const fsw_real_t nc = (nis > clip || !(nis == nis)) ? clip : nis;
    bool good;
    s->nis_last = nis;
    s->nis_avg += (nc - s->nis_avg) / c->nis_window;
    if (s->phase_updates < 0xFFFFu) {
        s->phase_updates++;
    }
    good = sig < c->conv_sigma_rad && s->nis_avg < c->conv_nis_max;
    if (!good) {
        s->good_updates = 0;
    } else if (s->good_updates < 0xFFFFu) {
        s->good_updates++;
    }
    if (s->status == (uint8_t)FSW_EKF_INITIALISING) {
        /* A hypothesis is judged once the average has had a window to form. */
        if ((fsw_real_t)s->phase_updates >= c->nis_window && s->nis_avg > c->trial_nis_max) {
            s->n_hyp_switches++;
            s->hyp = (uint8_t)((s->hyp + 1u) % c->n_hyp);
            ekf_unseed(s, (uint8_t)FSW_EKF_INITIALISING);
            return false;
        }
        if (s->phase_updates < c->trial_updates) {
            return false;
        }
        s->status = (uint8_t)FSW_EKF_CONVERGING;
    }
    if (s->nis_avg > c->div_nis || s->consecutive_rejects > c->max_rejects || sig > c->div_sigma_rad) {
        ekf_divergence(s, faults);
        return true;
    }
    if (s->status == (uint8_t)FSW_EKF_CONVERGED) {
        if (sig > CONV_EXIT_FACTOR * c->conv_sigma_rad || s->nis_avg > CONV_EXIT_FACTOR * c->conv_nis_max) {
            s->status = (uint8_t)FSW_EKF_CONVERGING;
        }
    } else if (s->good_updates >= c->conv_updates) {
        s->status = (uint8_t)FSW_EKF_CONVERGED;
        s->converged_once = true;
    }
    return false;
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

/* U = P H^T and S = H U + R. H is sparse (two skew entries and one bias 1
 * per row), so both are formed from Bx without building H. */
static void innovation_cov(const fsw_ekf_state_t *s, const fsw_mat3_t *Bx, fsw_real_t r, fsw_real_t U[N][3],
                           fsw_mat3_t *S)
{
    int i, j, a;
    for (i = 0; i < N; ++i) {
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
    return ekf_health(s, nis, faults) ? FSW_ERR_NUMERIC : FSW_OK;
}

/* Gain K = U Sg^-1 and the error state dx = K z. While the attitude is
 * uncertain the gain is underweighted (Lear): Sg = (1 + beta) H P H^T + R,
 * which keeps the EKF from collapsing its covariance on a linearisation far
 * from the truth. L holds the factor of S on entry and is refactored for Sg
 * only when beta > 0. False when that factor fails. */
static bool update_gain(const fsw_ekf_state_t *s, const fsw_mat3_t *S, fsw_real_t r, fsw_mat3_t *L,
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
    for (i = 0; i < N; ++i) {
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

/* Joseph form, valid for any gain (the underweighted one is not optimal):
 *   P+ = (I - K H) P (I - K H)^T + K R K^T = P - K U^T - U K^T + K S K^T
 *      = P - K W^T - U K^T,   W = U - K S   (so P+_ij = P_ij - (K_i, U_i) . (W_j, K_j)),
 * evaluated on the upper triangle and mirrored, so P stays exactly
 * symmetric, in one pass over P. */
static void joseph_update(fsw_real_t P[N][N], fsw_real_t U[N][3], fsw_real_t K[N][3], const fsw_mat3_t *S)
{
    fsw_real_t Z[N][6];
    int i, j, a;
    /* Z_j = (W_j, K_j) packed so the inner loop reads one contiguous row */
    for (i = 0; i < N; ++i) {
        for (a = 0; a < 3; ++a) {
            Z[i][a] = U[i][a] - (K[i][0] * S->m[0][a] + K[i][1] * S->m[1][a] + K[i][2] * S->m[2][a]);
            Z[i][3 + a] = K[i][a];
        }
    }
    /* Two rows per pass share each Z_j load. */
    for (i = 0; i + 1 < N; i += 2) {
        fsw_real_t *ra = P[i], *rb = P[i + 1];
        const fsw_real_t *za = Z[i], *zb = Z[i + 1];
        const fsw_real_t ka0 = K[i][0], ka1 = K[i][1], ka2 = K[i][2];
        const fsw_real_t ua0 = U[i][0], ua1 = U[i][1], ua2 = U[i][2];
        const fsw_real_t kb0 = K[i + 1][0], kb1 = K[i + 1][1], kb2 = K[i + 1][2];
        const fsw_real_t ub0 = U[i + 1][0], ub1 = U[i + 1][1], ub2 = U[i + 1][2];
        ra[i] -= ((ka0 * za[0] + ka1 * za[1]) + ka2 * za[2]) + ((ua0 * za[3] + ua1 * za[4]) + ua2 * za[5]);
        ra[i + 1] -= ((ka0 * zb[0] + ka1 * zb[1]) + ka2 * zb[2]) + ((ua0 * zb[3] + ua1 * zb[4]) + ua2 * zb[5]);
        rb[i] = ra[i + 1];
        rb[i + 1] -= ((kb0 * zb[0] + kb1 * zb[1]) + kb2 * zb[2]) + ((ub0 * zb[3] + ub1 * zb[4]) + ub2 * zb[5]);
        for (j = i + 2; j < N; ++j) {
            const fsw_real_t *zj = Z[j];
            const fsw_real_t z0 = zj[0], z1 = zj[1], z2 = zj[2], z3 = zj[3], z4 = zj[4], z5 = zj[5];
            const fsw_real_t va = ra[j] - (((ka0 * z0 + ka1 * z1) + ka2 * z2) + ((ua0 * z3 + ua1 * z4) + ua2 * z5));
            const fsw_real_t vb = rb[j] - (((kb0 * z0 + kb1 * z1) + kb2 * z2) + ((ub0 * z3 + ub1 * z4) + ub2 * z5));
            ra[j] = va;
            rb[j] = vb;
            P[j][i] = va;
            P[j][i + 1] = vb;
        }
    }
    if ((N % 2) != 0) { /* the last row's diagonal: its off-diagonal entries were written above */
        const fsw_real_t *za = Z[N - 1];
        P[N - 1][N - 1] -= ((K[N - 1][0] * za[0] + K[N - 1][1] * za[1]) + K[N - 1][2] * za[2]) +
                           ((U[N - 1][0] * za[3] + U[N - 1][1] * za[4]) + U[N - 1][2] * za[5]);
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
    int i;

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
        ekf_seed(s, &bm, &bo);
        set_ctrl_field(s, &bm, &bo);
        return FSW_OK;
    }

    predicted_measurement(s, &bm, &bo, &z, &Bx);
    r = (c->mag_sigma_T * UT_PER_T) * (c->mag_sigma_T * UT_PER_T);
    innovation_cov(s, &Bx, r, U, &S);
    if (!innovation_nis(&S, &z, &L, &nis)) {
        ekf_divergence(s, faults);
        return FSW_ERR_NUMERIC;
    }
    if (!(nis <= c->gate_nis)) {
        return update_gated(s, nis, &bo, faults);
    }
    s->consecutive_rejects = 0;
    if (!update_gain(s, &S, r, &L, U, &z, K, dx)) {
        ekf_divergence(s, faults);
        return FSW_ERR_NUMERIC;
    }
    joseph_update(s->P, U, K, &S);
    inject_error_state(s, dx);
    s->n_updates++;
    s->sigma_att_max_rad = att_sigma_max(s);
    if (state_blown(s)) {
        ekf_divergence(s, faults);
        return FSW_ERR_NUMERIC;
    }
    for (i = 0; i < 3; ++i) {
        bcorr.v[i] = bm.v[i] - s->bias_uT.v[i];
    }
    set_ctrl_field(s, &bcorr, &bo);
    return ekf_health(s, nis, faults) ? FSW_ERR_NUMERIC : FSW_OK;
}

/* --------------------------------------------------------------- predict */

typedef struct {
    fsw_vec3_t J;
    fsw_vec3_t Jinv;      /* 1/J, rad/s^2 per N m */
    fsw_vec3_t Jinv_u;    /* 1e-6/J, rad/s^2 per uN m */
    fsw_vec3_t m_Am2;     /* duty-weighted dipole: the period-averaged moment */
    fsw_vec3_t b_orb_uT;  /* control field, orbital axes (zero when unknown) */
    fsw_vec3_t tau_uNm;   /* sum of the constant-model states, uN m */
    fsw_vec3_t aero_uNm;  /* sum of the aerodynamic-model states p = F r_cp, uN m */
    uint8_t dist[2];      /* fsw_ekf_dist_t of the two disturbance states (the dipole ones are in m_Am2) */
    fsw_real_t omega0;
    fsw_real_t n2;
} ekf_model_t;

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

static void ekf_state_step(fsw_ekf_state_t *s, const ekf_model_t *md, fsw_real_t h)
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
 * (see ekf_cov_step):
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
static void ekf_cov_step(fsw_ekf_state_t *s, const ekf_model_t *md, fsw_real_t h)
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
static bool ekf_model_build(const fsw_ekf_state_t *s, const fsw_vec3_t *dipole_Am2, fsw_real_t dt_s,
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

    if (!ekf_model_build(s, dipole_Am2, dt_s, &md)) {
        st = FSW_ERR_INPUT;
    }

    nsub = (int)(dt_s / SUBSTEP_MAX_S);
    if ((fsw_real_t)nsub * SUBSTEP_MAX_S < dt_s) {
        nsub++;
    }
    h = dt_s / (fsw_real_t)nsub;
    for (i = 0; i < nsub; ++i) {
        ekf_cov_step(s, &md, h);
        ekf_state_step(s, &md, h);
    }
    /* Covariance blow-up (e.g. a long magnetometer outage after the trial):
     * the attitude trace beyond 3 div_sigma^2 means the estimate no longer
     * says anything; restart rather than keep reporting it. */
    if (state_blown(s) ||
        (s->status >= (uint8_t)FSW_EKF_CONVERGING &&
         s->P[IA][IA] + s->P[IA + 1][IA + 1] + s->P[IA + 2][IA + 2] >
             FSW_C(3.0) * c->div_sigma_rad * c->div_sigma_rad)) {
        ekf_divergence(s, faults);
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

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_ekf_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_R("inertia_x_kg_m2", fsw_ekf_config_t, inertia_kg_m2.v[0], 1e-5, 10.0),
    FSW_PARAM_R("inertia_y_kg_m2", fsw_ekf_config_t, inertia_kg_m2.v[1], 1e-5, 10.0),
    FSW_PARAM_R("inertia_z_kg_m2", fsw_ekf_config_t, inertia_kg_m2.v[2], 1e-5, 10.0),
    FSW_PARAM_R("ekf_ctrl_duty", fsw_ekf_config_t, ctrl_duty, 1e-3, 1.0),
    FSW_PARAM_R("ekf_mag_sigma_T", fsw_ekf_config_t, mag_sigma_T, 1e-9, 1e-5),
    FSW_PARAM_R("ekf_q_torque_Nm2_s", fsw_ekf_config_t, q_torque_Nm2_s, 0.0, 1e-8),
    FSW_PARAM_R("ekf_q_tau_Nm2_s", fsw_ekf_config_t, q_tau_Nm2_s, 0.0, 1e-8),
    FSW_PARAM_R("ekf_q_bias_T2_s", fsw_ekf_config_t, q_bias_T2_s, 0.0, 1e-10),
    FSW_PARAM_R("ekf_conv_sigma_rad", fsw_ekf_config_t, conv_sigma_rad, 1e-4, 1.0),
    FSW_PARAM_U16("ekf_conv_updates", fsw_ekf_config_t, conv_updates, 1.0, 60000.0),
    FSW_PARAM_R("ekf_gate_nis", fsw_ekf_config_t, gate_nis, 1.0, 1e4),
    FSW_PARAM_U8("ekf_n_hyp", fsw_ekf_config_t, n_hyp, 1.0, 8.0),
    FSW_PARAM_R("ekf_sigma0_tau_Nm", fsw_ekf_config_t, sigma0_tau_Nm, 1e-11, 1.0),
    FSW_PARAM_U8("ekf_dist_model", fsw_ekf_config_t, dist_model, 0.0, 2.0),
    FSW_PARAM_U8("ekf_dist2_model", fsw_ekf_config_t, dist2_model, 0.0, 3.0),
    FSW_PARAM_R("ekf_sigma0_dist2", fsw_ekf_config_t, sigma0_dist2, 1e-11, 1.0),
    FSW_PARAM_R("ekf_q_dist2", fsw_ekf_config_t, q_dist2, 0.0, 1e-10),
    FSW_PARAM_R("ekf_use_sigma_rad", fsw_ekf_config_t, use_sigma_rad, 1e-4, 4.0)
};

const fsw_param_table_t fsw_ekf_params = FSW_PARAM_TABLE(PARAMS);
