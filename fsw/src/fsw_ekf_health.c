/* EKF health: seeding attitude hypotheses from the first field, the trial,
 * convergence and divergence (docs/fsw-ekf.md, "Initialisation" and "Health"). */
#include "fsw_ekf_internal.h"

/* NIS samples are clipped before averaging so one wild sample cannot by
 * itself trip the divergence test, while a run of them still does. */
#define NIS_CLIP_FACTOR FSW_C(4.0)
/* CONVERGED is left only when the criteria are exceeded by this factor
 * (hysteresis, so telemetry does not chatter at the threshold). */
#define CONV_EXIT_FACTOR FSW_C(1.5)

/* sqrt of the largest eigenvalue of the symmetric PSD attitude block, by
 * power iteration from the largest diagonal axis: the Rayleigh quotient is
 * exact to second order in the iterate error, so three steps are enough for
 * telemetry and thresholds, at ~50 flops and no trigonometry. */
fsw_real_t fsw_ekf_att_sigma_max(const fsw_ekf_state_t *s)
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
        const fsw_real_t d = s->P[i][i];
        acc += d;
        if (!(d > FSW_C(0.0))) {
            diag_ok = false;
        }
    }
    return fsw_isfinite(acc) && diag_ok;
}

static fsw_real_t norm2(const fsw_vec3_t *a)
{
    return a->v[0] * a->v[0] + a->v[1] * a->v[1] + a->v[2] * a->v[2];
}

/* State outside its physical envelope, or P not finite: the estimate is
 * meaningless and has to be restarted. */
bool fsw_ekf_state_blown(const fsw_ekf_state_t *s)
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

/* Forget the estimate; the next valid sample seeds hypothesis `hyp`. */
void fsw_ekf_unseed(fsw_ekf_state_t *s, uint8_t status)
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
    s->aero_wrong_updates = 0;
    s->aero_restarted = false;
    s->aero_ref_m2 = FSW_C(0.0);
    s->converged_once = false;
}

/* What a reset keeps of a disturbance state for the next seed. A residual
 * dipole is a property of the satellite and the aerodynamic state's size
 * (F_drag |r_cp|) one of the air, not of the attitude that failed: kept as
 * the next seed's mean (its covariance restarts at sigma0), so the new
 * hypothesis does not have to learn them again from zero while the body is
 * detumbled. The aerodynamic state is kept as its size along aero_cp_m with
 * the sign drag gives it (after a slip it pointed the other way), or not at
 * all when the offset is unknown. A constant torque is not kept (the
 * paper's model: it restarts at zero as it always did). */
static fsw_vec3_t kept_prior(const fsw_ekf_state_t *s, uint8_t model, const fsw_vec3_t *p)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const fsw_real_t pmax = model_max(c, model);
    fsw_vec3_t out = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0)), u;
    fsw_real_t along;
    int i;
    if (!fsw_vec3_isfinite(p) || !(norm2(p) <= pmax * pmax)) {
        return out;
    }
    if (model == (uint8_t)FSW_EKF_DIST_DIPOLE) {
        return *p;
    }
    if (model != (uint8_t)FSW_EKF_DIST_AERO || fsw_vec3_normalize(&c->aero_cp_m, &u) != FSW_OK) {
        return out;
    }
    along = fsw_fabs(p->v[0] * u.v[0] + p->v[1] * u.v[1] + p->v[2] * u.v[2]);
    for (i = 0; i < 3; ++i) {
        out.v[i] = along * u.v[i];
    }
    return out;
}

void fsw_ekf_divergence(fsw_ekf_state_t *s, uint32_t *faults)
{
    s->prior_p1 = kept_prior(s, s->cfg.dist_model, &s->tau_uNm);
    s->prior_p2 = kept_prior(s, s->cfg.dist2_model, &s->dist2);
    s->n_resets++;
    s->hyp = (uint8_t)((s->hyp + 1u) % s->cfg.n_hyp);
    fsw_ekf_unseed(s, (uint8_t)FSW_EKF_DIVERGED);
    if (faults != 0) {
        *faults |= FSW_FAULT_EKF_DIVERGED;
    }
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
void fsw_ekf_seed_finish(fsw_ekf_state_t *s)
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
    s->aero_wrong_updates = 0;
    s->aero_restarted = false;
    s->aero_ref_m2 = FSW_C(0.0);
    s->converged_once = false;
    s->sigma_att_max_rad = fsw_ekf_att_sigma_max(s);
}

/* Attitude that maps the model field direction onto the measured one, with
 * hypothesis `hyp` for the rotation about it (which one sample cannot see). */
void fsw_ekf_seed_field(fsw_ekf_state_t *s, const fsw_vec3_t *b_body, const fsw_vec3_t *b_orb)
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
    s->tau_uNm = s->prior_p1;
    s->dist2 = s->prior_p2;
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
            s->P[IT + i][IT + i] = dist1_var0(c);
            s->P[IX2 + i][IX2 + i] = dist2_var0(c);
        }
    }
    fsw_ekf_seed_finish(s);
}

/* ---------------------------------------------------------------- health */

/* The drag-sign test. The aerodynamic state is p = F_drag r_cp: the drag
 * force F_drag is positive whatever the attitude and r_cp (centre of
 * pressure minus centre of mass) is fixed in the body, so p can only point
 * along r_cp. A filter that has slipped about the field (the rotation about
 * B is seen only through the dynamics; docs/fsw-ekf.md, "Health") explains
 * the samples with a wrong attitude whose flow axis turns the torque around,
 * and its aerodynamic state then points against r_cp. True when the state's
 * component along r_cp has been below -3 sigma for more than
 * aero_sign_updates consecutive updates. */
#define AERO_SIGN_SIGMA FSW_C(3.0)
static bool aero_sign_failed(fsw_ekf_state_t *s)
{
    const fsw_ekf_config_t *c = &s->cfg;
    const bool a1 = c->dist_model == (uint8_t)FSW_EKF_DIST_AERO;
    const bool a2 = c->dist2_model == (uint8_t)FSW_EKF_DIST_AERO;
    fsw_vec3_t u;
    fsw_real_t along = FSW_C(0.0), var = FSW_C(0.0);
    int i, j;
    if ((!a1 && !a2) || c->aero_sign_updates == 0u || fsw_vec3_normalize(&c->aero_cp_m, &u) != FSW_OK) {
        return false;
    }
    for (i = 0; i < 3; ++i) {
        along += u.v[i] * ((a1 ? s->tau_uNm.v[i] : FSW_C(0.0)) + (a2 ? s->dist2.v[i] : FSW_C(0.0)));
        for (j = 0; j < 3; ++j) {
            /* u^T P u over the aerodynamic slots (both, with their cross terms, when both are) */
            const fsw_real_t p = (a1 ? s->P[IT + i][IT + j] : FSW_C(0.0)) +
                                 (a2 ? s->P[IX2 + i][IX2 + j] : FSW_C(0.0)) +
                                 ((a1 && a2) ? s->P[IT + i][IX2 + j] + s->P[IX2 + i][IT + j] : FSW_C(0.0));
            var += u.v[i] * p * u.v[j];
        }
    }
    /* var >= 0 for a PSD P; a negative rounding is taken as 0 (the test then needs along < 0) */
    if (along < -AERO_SIGN_SIGMA * fsw_sqrt((var > FSW_C(0.0)) ? var : FSW_C(0.0))) {
        if (s->aero_wrong_updates < 0xFFFFu) {
            s->aero_wrong_updates++;
        }
    } else {
        s->aero_wrong_updates = 0;
    }
    return s->aero_wrong_updates > c->aero_sign_updates;
}

/* Before a hypothesis has been CONVERGED, the first failure of the drag-sign test restarts only the
 * aerodynamic state, at its size along r_cp with drag's sign and its initial variance, uncorrelated.
 * A hypothesis seeded tens of degrees off learns that state during its trial, while its attitude is
 * still wrong, and the state's small covariance keeps it on the wrong side of r_cp after the attitude
 * is right: some of real.toml's slow first convergences were such hypotheses, reset a few degrees
 * from the truth (docs/fsw-ekf.md, "Health"). A wrong attitude turns the restarted state around
 * again, and the second failure resets the filter; once CONVERGED, the first one does, as before
 * (the confident slip the test is for). */
static void aero_restart(fsw_ekf_state_t *s)
{
    const fsw_ekf_config_t *c = &s->cfg;
    int k, i, j;
    for (k = 0; k < 2; ++k) {
        const uint8_t model = (k == 0) ? c->dist_model : c->dist2_model;
        const int b = (k == 0) ? IT : IX2;
        fsw_vec3_t *p = (k == 0) ? &s->tau_uNm : &s->dist2;
        const fsw_real_t var0 = (k == 0) ? dist1_var0(c) : dist2_var0(c);
        if (model != (uint8_t)FSW_EKF_DIST_AERO) {
            continue;
        }
        *p = kept_prior(s, model, p);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < N; ++j) {
                s->P[b + i][j] = FSW_C(0.0);
                s->P[j][b + i] = FSW_C(0.0);
            }
            s->P[b + i][b + i] = var0;
        }
    }
    s->aero_wrong_updates = 0;
    s->aero_restarted = true;
    s->n_aero_restarts++;
}

/* Health bookkeeping after a processed (accepted or gated) sample.
 * Returns true when the filter was reset for divergence.
 * CONVERGED needs conv_updates consecutive samples with sigma_att below
 * conv_sigma_rad and a consistent NIS average: an EKF started in the wrong
 * basin shrinks its covariance and keeps a normal NIS for many minutes
 * (the rotation about the field is only seen through the slow turn of the
 * field and the dynamics), so a short test declares false convergence. */
bool fsw_ekf_health(fsw_ekf_state_t *s, fsw_real_t nis, uint32_t *faults)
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
            fsw_ekf_unseed(s, (uint8_t)FSW_EKF_INITIALISING);
            return false;
        }
        if (s->phase_updates < c->trial_updates) {
            return false;
        }
        s->status = (uint8_t)FSW_EKF_CONVERGING;
    }
    if (s->nis_avg > c->div_nis || s->consecutive_rejects > c->max_rejects || sig > c->div_sigma_rad) {
        fsw_ekf_divergence(s, faults);
        return true;
    }
    if (aero_sign_failed(s)) {
        if (!s->aero_restarted && !s->converged_once) {
            aero_restart(s);
        } else {
            s->n_sign_resets++;
            fsw_ekf_divergence(s, faults);
            return true;
        }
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
