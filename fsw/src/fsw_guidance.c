/* Drag-angle guidance, paper (1)-(5) (fsw_guidance.h). */
#include "fsw_guidance.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define GUID_MAGIC 0x47554944u /* "GUID" */

/* Plausible orbit radius for the circular-orbit rates: below the surface
 * plus margin nothing flies; 5e7 m is beyond GEO, far outside this mission. */
#define R_MIN_M FSW_C(6.0e6)
#define R_MAX_M FSW_C(5.0e7)
#define R_NOMINAL_M ((fsw_real_t)(FSW_R_EARTH_M_VALUE + FSW_PAPER_ALTITUDE_M_VALUE)) /* Table 1: 340 km */

fsw_status_t fsw_guid_config_default(fsw_guid_config_t *cfg, uint8_t sat_index)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->sat_index = sat_index;
    cfg->alloc = (uint8_t)FSW_GUID_ALLOC_MAX_DRAG;
    cfg->dT_s = FSW_C(3600.0);
    cfg->rho_kg_m3 = FSW_C(1e-11);
    cfg->Ca = FSW_C(2.0);
    cfg->dS_m2 = FSW_C(0.02);
    cfg->mass_kg = FSW_C(3.0);
    cfg->r_nominal_m = R_NOMINAL_M;
    cfg->mean_drift = 0u;
    cfg->gain_learn = 0u;
    cfg->gain_min = FSW_C(0.2);
    cfg->gain_max = FSW_C(5.0);
    cfg->gain_memory_orbits = FSW_C(3.0);
    cfg->area_cos_m2 = FSW_C(0.0);
    cfg->area_sin_m2 = FSW_C(0.0);
    return (sat_index == 1u || sat_index == 2u) ? FSW_OK : FSW_ERR_CONFIG;
}

static bool in_range(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi; /* false for NaN */
}

fsw_status_t fsw_guid_config_check(const fsw_guid_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (cfg->sat_index != 1u && cfg->sat_index != 2u) {
        return FSW_ERR_CONFIG;
    }
    if (cfg->alloc > (uint8_t)FSW_GUID_ALLOC_SYMMETRIC || cfg->mean_drift > 2u || cfg->gain_learn > 2u ||
        (cfg->gain_learn != 0u && cfg->mean_drift == 0u) ||
        (cfg->gain_learn == 2u && !(cfg->area_cos_m2 > FSW_C(0.0)))) {
        return FSW_ERR_CONFIG;
    }
    if (!in_range(cfg->gain_min, FSW_C(0.01), FSW_C(1.0)) || !in_range(cfg->gain_max, FSW_C(1.0), FSW_C(100.0)) ||
        !in_range(cfg->gain_memory_orbits, FSW_C(0.5), FSW_C(1000.0))) {
        return FSW_ERR_CONFIG;
    }
    /* Ranges: wide enough for any LEO drag case, narrow enough to catch a
     * unit slip (rho in g/cm^3, area in cm^2, mass in g). */
    if (!in_range(cfg->dT_s, FSW_C(1.0), FSW_C(1e6))
        || !in_range(cfg->rho_kg_m3, FSW_C(1e-16), FSW_C(1e-6))
        || !in_range(cfg->Ca, FSW_C(0.1), FSW_C(10.0))
        || !in_range(cfg->dS_m2, FSW_C(1e-4), FSW_C(100.0))
        || !in_range(cfg->mass_kg, FSW_C(0.1), FSW_C(1e4))
        || !in_range(cfg->r_nominal_m, R_MIN_M, R_MAX_M)
        || !in_range(cfg->area_cos_m2, FSW_C(0.0), FSW_C(100.0))
        || !in_range(cfg->area_sin_m2, FSW_C(0.0), FSW_C(100.0))
        || (cfg->area_cos_m2 > FSW_C(0.0) && !(cfg->area_sin_m2 >= FSW_C(1e-4)))) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_guid_orbit_rates(fsw_real_t r_m, fsw_real_t *omega_rad_s, fsw_real_t *v_m_s)
{
    fsw_status_t st = FSW_OK;
    fsw_real_t v;
    if (omega_rad_s == 0 || v_m_s == 0) {
        return FSW_ERR_NULL;
    }
    if (!in_range(r_m, R_MIN_M, R_MAX_M)) {
        r_m = R_NOMINAL_M;
        st = FSW_ERR_INPUT;
    }
    /* sqrt(mu/r)/r rather than sqrt(mu/r^3): r^3 ~ 3e20 is fine in float,
     * but the division first keeps every intermediate near 1e7. */
    v = fsw_sqrt(FSW_MU_EARTH_M3_S2 / r_m);
    *v_m_s = v;
    *omega_rad_s = v / r_m;
    return st;
}

fsw_real_t fsw_guid_c1(const fsw_vec3_t *rel_pos_m, const fsw_vec3_t *rel_vel_m_s, fsw_real_t omega_rad_s,
                       fsw_real_t r_m)
{
    /* The paper's C1 = xdot/w + 2 z, taken in curvilinear coordinates about satellite 1's radius r:
     * z_c = |r2| - r (the radius difference) and x_c = r atan2(x, r + z) (the along-track arc). In
     * straight-line coordinates z is short of z_c by ~x^2/(2 r): steering that C1 to zero leaves a true
     * drift growing with the square of the separation (a run-away over weeks, docs/fsw-guidance.md). */
    const fsw_real_t x = rel_pos_m->v[0];
    const fsw_real_t y = rel_pos_m->v[1];
    const fsw_real_t z = rel_pos_m->v[2];
    const fsw_real_t a = r_m + z;                          /* satellite 2's radial coordinate */
    const fsw_real_t h2 = x * x + y * y;
    const fsw_real_t zc = z + h2 / (fsw_sqrt(a * a + h2) + a);   /* |r2| - r without cancellation */
    const fsw_real_t xdc = r_m * (a * rel_vel_m_s->v[0] - x * rel_vel_m_s->v[2]) / (a * a + x * x);
    return xdc / omega_rad_s + FSW_C(2.0) * zc;
}

fsw_real_t fsw_guid_u_max(const fsw_guid_config_t *cfg, fsw_real_t v_m_s)
{
    /* Grouped so that no float intermediate underflows: rho V^2 ~ 6e-4. */
    if (cfg->area_cos_m2 > FSW_C(0.0)) {
        const fsw_real_t amax = fsw_sqrt(cfg->area_cos_m2 * cfg->area_cos_m2 + cfg->area_sin_m2 * cfg->area_sin_m2);
        return FSW_C(0.5) * cfg->Ca * (cfg->rho_kg_m3 * v_m_s * v_m_s) * (amax - cfg->area_cos_m2) / cfg->mass_kg;
    }
    return FSW_C(0.5) * cfg->Ca * (cfg->rho_kg_m3 * v_m_s * v_m_s) * cfg->dS_m2 / cfg->mass_kg;
}

bool fsw_guid_allocate(fsw_real_t u_m_s2, fsw_real_t u_max_m_s2, uint8_t alloc,
                       fsw_real_t *sin1, fsw_real_t *sin2)
{
    bool sat = false;
    fsw_real_t d; /* required sin2 - sin1 */
    if (sin1 == 0 || sin2 == 0) {
        return true;
    }
    if (!fsw_isfinite(u_m_s2) || !(u_max_m_s2 > FSW_C(0.0)) || !fsw_isfinite(u_max_m_s2)) {
        d = FSW_C(0.0);
        sat = true;
    } else {
        sat = fsw_fabs(u_m_s2) > u_max_m_s2;
        d = sat ? ((u_m_s2 > FSW_C(0.0)) ? -FSW_C(1.0) : FSW_C(1.0)) : -u_m_s2 / u_max_m_s2;
        d = fsw_clamp(d, -FSW_C(1.0), FSW_C(1.0));
    }
    switch (alloc) {
    case FSW_GUID_ALLOC_MIN_DRAG:
        if (d >= FSW_C(0.0)) {
            *sin1 = FSW_C(0.0);
            *sin2 = d;
        } else {
            *sin1 = -d;
            *sin2 = FSW_C(0.0);
        }
        break;
    case FSW_GUID_ALLOC_SYMMETRIC:
        *sin1 = FSW_C(0.5) - FSW_C(0.5) * d;
        *sin2 = FSW_C(0.5) + FSW_C(0.5) * d;
        break;
    case FSW_GUID_ALLOC_MAX_DRAG:
    default: /* config_check refuses other values; max-drag is the safe one */
        if (d >= FSW_C(0.0)) {
            *sin1 = FSW_C(1.0) - d;
            *sin2 = FSW_C(1.0);
        } else {
            *sin1 = FSW_C(1.0);
            *sin2 = FSW_C(1.0) + d;
        }
        break;
    }
    return sat;
}

/* The drift observer's state and covariance at zero (mean_drift 2). */
static void drift_kf_zero(fsw_guid_state_t *s)
{
    int i, j;
    for (i = 0; i < FSW_GUID_KF_N; ++i) {
        s->kf_x[i] = FSW_C(0.0);
        for (j = 0; j < FSW_GUID_KF_N; ++j) {
            s->kf_P[i][j] = FSW_C(0.0);
        }
    }
}

fsw_status_t fsw_guid_init(fsw_guid_state_t *s, const fsw_guid_config_t *cfg)
{
    fsw_status_t st;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_guid_config_check(cfg);
    if (st != FSW_OK) {
        s->magic = 0u;
        return st;
    }
    s->cfg = *cfg;
    /* dT_s <= 1e6 s (config_check): its ms fit a uint32_t; >= 1 s, so never 0. */
    (void)fsw_time_ms_of_s(cfg->dT_s, &s->dT_ms);
    s->active = false;
    s->pending = false;
    s->have_k = false;
    s->k_last = 0u;
    s->r_m = cfg->r_nominal_m;
    s->c1_m = FSW_C(0.0);
    s->u_req_m_s2 = FSW_C(0.0);
    s->saturated = false;
    (void)fsw_guid_allocate(FSW_C(0.0), FSW_C(1.0), cfg->alloc, &s->sin1, &s->sin2);
    s->c1_raw_m = FSW_C(0.0);
    s->i_m = FSW_C(0.0);
    s->have_t = false;
    s->t_last_ms = 0u;
    s->have_bucket = false;
    s->bucket_k = 0u;
    s->cur_sum = FSW_C(0.0);
    s->cur_n = 0u;
    s->head = 0u;
    s->filled = 0u;
    {
        int i;
        for (i = 0; i < FSW_GUID_BUCKETS; ++i) {
            s->ring_sum[i] = FSW_C(0.0);
            s->ring_n[i] = 0u;
        }
    }
    s->mean_valid = false;
    s->c1t_mean_m = FSW_C(0.0);
    s->win_c1_m = FSW_C(0.0);
    s->win_i_m = FSW_C(0.0);
    s->kf_init = false;
    s->kf_i_ref = FSW_C(0.0);
    s->kf_w = FSW_C(1.0);
    s->kf_cth = FSW_C(1.0);
    s->kf_sth = FSW_C(0.0);
    s->cur_ref = FSW_C(0.0);
    s->cur_sq = FSW_C(0.0);
    drift_kf_zero(s);
    {
        int i;
        for (i = 0; i < FSW_GUID_BUCKETS; ++i) {
            s->ring_isum[i] = FSW_C(0.0);
        }
    }
    s->cur_isum = FSW_C(0.0);
    s->rls_a = FSW_C(0.0);
    s->rls_k = FSW_C(1.0);
    /* prior: a unknown (100 m^2), k = 1 +- 1 */
    s->rls_P[0][0] = FSW_C(1e4);
    s->rls_P[0][1] = s->rls_P[1][0] = FSW_C(0.0);
    s->rls_P[1][1] = FSW_C(1.0);
    s->gain_updates = 0u;
    s->magic = GUID_MAGIC;
    return FSW_OK;
}

/* One RLS step of mean(C1) = a + k mean(I) with forgetting lambda; k is
 * clamped to its bounds and P kept below its prior (no wind-up while the
 * commands, hence I, stay still). */
static void gain_update(fsw_guid_state_t *s, fsw_real_t lambda)
{
    const fsw_real_t x = s->win_i_m, y = s->win_c1_m;
    const fsw_real_t p0 = s->rls_P[0][0] + s->rls_P[0][1] * x;   /* (P phi)_0, phi = (1, x) */
    const fsw_real_t p1 = s->rls_P[1][0] + s->rls_P[1][1] * x;
    const fsw_real_t den = lambda + p0 + p1 * x;
    fsw_real_t k0, k1, e;
    if (!(den > FSW_C(0.0)) || !fsw_isfinite(den)) {
        return;
    }
    k0 = p0 / den;
    k1 = p1 / den;
    e = y - (s->rls_a + s->rls_k * x);
    s->rls_a += k0 * e;
    s->rls_k = fsw_clamp(s->rls_k + k1 * e, s->cfg.gain_min, s->cfg.gain_max);
    {
        const fsw_real_t a00 = (s->rls_P[0][0] - k0 * p0) / lambda;
        const fsw_real_t a01 = (s->rls_P[0][1] - k0 * p1) / lambda;
        const fsw_real_t a11 = (s->rls_P[1][1] - k1 * p1) / lambda;
        s->rls_P[0][0] = fsw_clamp(a00, FSW_C(1e-6), FSW_C(1e4));
        s->rls_P[1][1] = fsw_clamp(a11, FSW_C(1e-8), FSW_C(1.0));
        s->rls_P[0][1] = s->rls_P[1][0] = a01;
    }
    if (s->gain_updates < 0xFFFFFFFFu) {
        s->gain_updates++;
    }
}

/* mean_drift 2: a Kalman filter over the 60 s buckets. The bucket mean of
 * C1 is the secular C1 plus the swing at once and twice the orbital rate,
 * and the secular C1 moves by k times what the commands' model says (dI):
 *   y = c + a1 cos th + b1 sin th + a2 cos 2th + b2 sin 2th + noise,
 *   c <- c + k dI (+ white drift), k, a, b random walks.
 * The swing is estimated instead of averaged out, so the secular C1 needs no
 * window (no half-period lag), and k is learned from every command,
 * weighted by its information, instead of only from long held ones. The
 * state c refers to I = kf_i_ref, re-referenced to each bucket's mean I, so
 * the measurement is linear in the state. Noise: the drift covers the
 * differential drag the model does not know (a peer off its allocation,
 * density day/night), k the density and pointing changing along the orbit. */
#define KF_Q_C1_M2_S FSW_C(5e-5)    /* secular C1: 0.5 m per orbit, 1 sigma */
#define KF_Q_K_PER_S FSW_C(2e-6)    /* k: 0.1 per orbit */
#define KF_Q_SWING_M2_S FSW_C(2e-6) /* swing amplitudes: 0.1 m per orbit */
#define KF_R_MIN_M2 FSW_C(2.5e-3)   /* bucket mean: at least 5 cm */
#define KF_SIGMA0_C1_M FSW_C(3.0)
#define KF_SIGMA0_K FSW_C(0.5)
#define KF_SIGMA0_SWING_M FSW_C(3.0)

/* Near the slot the observer's secular C1 is not the best estimate there is. The instantaneous C1
 * differs from the secular one by the swing, about 1 m per km of separation (docs/fsw-guidance.md),
 * so a pair 100 m apart measures its secular C1 to about 0.1 m at every sample, while the observer
 * lags the wander of the secular C1 by tenths of a metre and, after its first period, was seen up to
 * 2 m off (a first orbit's unmodelled change, the drag of a tumbling satellite before FORMATION,
 * taken for a swing). The law steers the two weighted by those errors: the swing's 1 m per km for
 * the instantaneous C1, 0.3 m for the observer. */
#define SWING_PER_M FSW_C(1e-3)
#define OBSERVER_SIGMA_M FSW_C(0.3)

/* Computed when the law plans (once an interval), not every cycle: between plans it only weights
 * the telemetered C1, and the cycle budget has no room for a division it does not need. */
static fsw_real_t c1_obs_weight(const fsw_vec3_t *rel_pos_m)
{
    const fsw_real_t v_sw = SWING_PER_M * SWING_PER_M * fsw_vec3_dot(rel_pos_m, rel_pos_m);
    const fsw_real_t v_obs = OBSERVER_SIGMA_M * OBSERVER_SIGMA_M;
    return v_sw / (v_sw + v_obs);
}

static fsw_real_t c1_observed(const fsw_guid_state_t *s)
{
    return s->kf_x[0] + s->kf_x[1] * (s->i_m - s->kf_i_ref);
}

/* The C1 the law steers once the observer is valid: the instantaneous C1 moved towards the observer's
 * by the weight of the last plan. */
static fsw_real_t c1_steered(const fsw_guid_state_t *s)
{
    return s->c1_raw_m + s->kf_w * (c1_observed(s) - s->c1_raw_m);
}

static void drift_kf_start(fsw_guid_state_t *s, fsw_real_t y, fsw_real_t i_mean)
{
    int i;
    drift_kf_zero(s);
    s->kf_x[0] = y;
    s->kf_x[1] = FSW_C(1.0);
    s->kf_P[0][0] = KF_SIGMA0_C1_M * KF_SIGMA0_C1_M;
    s->kf_P[1][1] = KF_SIGMA0_K * KF_SIGMA0_K;
    for (i = 2; i < FSW_GUID_KF_N; ++i) {
        s->kf_P[i][i] = KF_SIGMA0_SWING_M * KF_SIGMA0_SWING_M;
    }
    s->kf_i_ref = i_mean;
    s->kf_init = true;
}

/* c += k dI (F = I + dI e0 e1^T, exact), then the random walks over dt.
 * With a learned authority (gain_learn) k is that input, not a state. */
static void drift_kf_propagate(fsw_guid_state_t *s, fsw_real_t d_i, fsw_real_t dt_s)
{
    int i;
    if (s->cfg.gain_learn != 0u) {
        s->kf_x[1] = s->rls_k;
        for (i = 0; i < FSW_GUID_KF_N; ++i) {
            s->kf_P[1][i] = FSW_C(0.0);
            s->kf_P[i][1] = FSW_C(0.0);
        }
    }
    s->kf_x[0] += s->kf_x[1] * d_i;
    for (i = 0; i < FSW_GUID_KF_N; ++i) {
        s->kf_P[0][i] += d_i * s->kf_P[1][i];
    }
    for (i = 0; i < FSW_GUID_KF_N; ++i) {
        s->kf_P[i][0] += d_i * s->kf_P[i][1];
    }
    s->kf_P[0][0] += KF_Q_C1_M2_S * dt_s;
    if (s->cfg.gain_learn == 0u) {
        s->kf_P[1][1] += KF_Q_K_PER_S * dt_s;
    }
    for (i = 2; i < FSW_GUID_KF_N; ++i) {
        s->kf_P[i][i] += KF_Q_SWING_M2_S * dt_s;
    }
}

static void drift_kf_update(fsw_guid_state_t *s, fsw_real_t y, fsw_real_t r_m2)
{
    const fsw_real_t c1 = s->kf_cth, s1 = s->kf_sth;
    const fsw_real_t h[FSW_GUID_KF_N] = {FSW_C(1.0), FSW_C(0.0), c1, s1, c1 * c1 - s1 * s1, FSW_C(2.0) * s1 * c1};
    fsw_real_t ph[FSW_GUID_KF_N], sden = r_m2, e = y;
    int i, j;
    for (i = 0; i < FSW_GUID_KF_N; ++i) {
        ph[i] = FSW_C(0.0);
        for (j = 0; j < FSW_GUID_KF_N; ++j) {
            ph[i] += s->kf_P[i][j] * h[j];
        }
        sden += h[i] * ph[i];
        e -= h[i] * s->kf_x[i];
    }
    if (!(sden > FSW_C(0.0)) || !fsw_isfinite(sden) || !fsw_isfinite(e)) {
        return;
    }
    for (i = 0; i < FSW_GUID_KF_N; ++i) {
        s->kf_x[i] += ph[i] / sden * e;
    }
    /* P - P h h^T P / S, kept symmetric */
    for (i = 0; i < FSW_GUID_KF_N; ++i) {
        for (j = i; j < FSW_GUID_KF_N; ++j) {
            s->kf_P[i][j] -= ph[i] * ph[j] / sden;
            s->kf_P[j][i] = s->kf_P[i][j];
        }
    }
    s->kf_x[1] = fsw_clamp(s->kf_x[1], s->cfg.gain_min, s->cfg.gain_max);
}

/* One closed bucket (n samples, sum of C1, sum of I, sum of squares of C1
 * about its first sample) and the empty ones after it; a gap longer than the
 * ring restarts the observer. */
static void drift_kf_bucket(fsw_guid_state_t *s, uint16_t npush, fsw_real_t omega_rad_s)
{
    const fsw_real_t bucket_s = FSW_C(0.001) * (fsw_real_t)FSW_GUID_BUCKET_MS;
    const fsw_real_t dth = omega_rad_s * bucket_s;
    uint16_t i;
    if (npush >= (uint16_t)FSW_GUID_BUCKETS) {
        s->kf_init = false;
    }
    if (s->cur_n > 0u) {
        const fsw_real_t n = (fsw_real_t)s->cur_n;
        const fsw_real_t y = (s->cur_sum + s->cur_isum) / n, i_mean = s->cur_isum / n;
        const fsw_real_t dev = y - s->cur_ref;
        const fsw_real_t var = s->cur_sq / n - dev * dev;
        if (!s->kf_init) {
            drift_kf_start(s, y, i_mean);
        }
        drift_kf_propagate(s, i_mean - s->kf_i_ref, bucket_s);
        s->kf_i_ref = i_mean;
        drift_kf_update(s, y, (var / n > KF_R_MIN_M2) ? var / n : KF_R_MIN_M2);
    } else if (s->kf_init) {
        drift_kf_propagate(s, FSW_C(0.0), bucket_s);
    }
    for (i = 1u; i < npush && s->kf_init; ++i) {
        drift_kf_propagate(s, FSW_C(0.0), bucket_s);
    }
    {
        /* the phase turns by omega per bucket: a rotation of (cos, sin) from the series of the small
         * angle (|r| >= 6e6 m gives periods >= 4,600 s, |dth| <= 0.082 rad: the series' error below
         * 1e-13), renormalised; no libm call */
        const fsw_real_t d2 = dth * dth;
        const fsw_real_t cd = FSW_C(1.0) - d2 / FSW_C(2.0) * (FSW_C(1.0) - d2 / FSW_C(12.0) * (FSW_C(1.0) - d2 / FSW_C(30.0)));
        const fsw_real_t sd = dth * (FSW_C(1.0) - d2 / FSW_C(6.0) * (FSW_C(1.0) - d2 / FSW_C(20.0) * (FSW_C(1.0) - d2 / FSW_C(42.0))));
        fsw_real_t c = s->kf_cth, sn = s->kf_sth, nrm;
        for (i = 0u; i < npush; ++i) {
            const fsw_real_t c_new = c * cd - sn * sd;
            sn = sn * cd + c * sd;
            c = c_new;
        }
        nrm = fsw_sqrt(c * c + sn * sn);
        s->kf_cth = (nrm > FSW_C(0.5)) ? c / nrm : FSW_C(1.0);
        s->kf_sth = (nrm > FSW_C(0.5)) ? sn / nrm : FSW_C(0.0);
    }
    /* a state float arithmetic has broken restarts from the next bucket (the window mean meanwhile) */
    if (s->kf_init && !(fsw_isfinite(s->kf_x[0]) && fsw_isfinite(s->kf_x[1]) && fsw_isfinite(s->kf_P[0][0])
                        && s->kf_P[0][0] >= FSW_C(0.0))) {
        s->kf_init = false;
    }
}

/* Closes the bucket being filled into the ring (and empty ones for any
 * buckets skipped by a gap), then the window mean over the last orbital
 * period: valid when the ring holds a period and at least 80 % of its
 * buckets saw a relative state. */
static void mean_push(fsw_guid_state_t *s, fsw_time_ms_t k_new, fsw_real_t omega_rad_s)
{
    const fsw_time_ms_t gap = k_new - s->bucket_k;
    const uint16_t npush = (gap > (fsw_time_ms_t)FSW_GUID_BUCKETS) ? (uint16_t)FSW_GUID_BUCKETS : (uint16_t)gap;
    fsw_real_t period_b, sum = FSW_C(0.0);
    uint32_t n = 0u;
    uint16_t i, nw, nonempty = 0u;
    fsw_real_t isum = FSW_C(0.0);
    if (s->cfg.mean_drift == 2u) {
        drift_kf_bucket(s, npush, omega_rad_s);
    }
    for (i = 0u; i < npush; ++i) {
        s->ring_sum[s->head] = (i == 0u) ? s->cur_sum : FSW_C(0.0);
        s->ring_isum[s->head] = (i == 0u) ? s->cur_isum : FSW_C(0.0);
        s->ring_n[s->head] = (i == 0u) ? s->cur_n : 0u;
        s->head = (uint16_t)((s->head + 1u) % FSW_GUID_BUCKETS);
        if (s->filled < FSW_GUID_BUCKETS) {
            s->filled++;
        }
    }
    s->cur_sum = FSW_C(0.0);
    s->cur_isum = FSW_C(0.0);
    s->cur_n = 0u;
    s->bucket_k = k_new;
    /* buckets per orbital period, 1..FSW_GUID_BUCKETS */
    period_b = FSW_C(2.0) * FSW_PI / omega_rad_s / (FSW_C(0.001) * (fsw_real_t)FSW_GUID_BUCKET_MS);
    nw = (uint16_t)fsw_clamp(period_b + FSW_C(0.5), FSW_C(1.0), (fsw_real_t)FSW_GUID_BUCKETS);
    if (s->filled < nw) {
        s->mean_valid = false;
        return;
    }
    for (i = 0u; i < nw; ++i) {
        const uint16_t j = (uint16_t)((s->head + FSW_GUID_BUCKETS - 1u - i) % FSW_GUID_BUCKETS);
        sum += s->ring_sum[j];
        isum += s->ring_isum[j];
        n += s->ring_n[j];
        nonempty = (uint16_t)(nonempty + ((s->ring_n[j] > 0u) ? 1u : 0u));
    }
    s->mean_valid = n > 0u && (uint32_t)nonempty * 5u >= (uint32_t)nw * 4u;
    s->c1t_mean_m = s->mean_valid ? sum / (fsw_real_t)n : FSW_C(0.0);
    if (s->mean_valid) {
        s->win_i_m = isum / (fsw_real_t)n;
        s->win_c1_m = s->c1t_mean_m + s->win_i_m;
        if (s->cfg.gain_learn == 1u) {
            gain_update(s, FSW_C(1.0) - FSW_C(1.0) / (s->cfg.gain_memory_orbits * (fsw_real_t)nw));
        }
    }
}

/* The mean-drift bookkeeping of one step: integrate the commands' effect
 * over the time since the last step (the allocation in force then), close
 * a bucket on its boundary, add this step's C1 - I. */
static void mean_step(fsw_guid_state_t *s, const fsw_guid_in_t *in, bool rel_ok, fsw_real_t omega_rad_s,
                      fsw_real_t u_max)
{
    /* buckets close 5 s before each whole minute: not in the cycle that synthesises the onboard
     * IGRF (whole multiples of 10 s), the other once-a-minute cost of the cycle */
    const fsw_time_ms_t kb = fsw_time_period_index(in->t_ms + (fsw_time_ms_t)5000u, s->bucket_k, FSW_GUID_BUCKET_MS);
    if (s->have_t && in->t_ms > s->t_last_ms && in->executing) {
        /* through 32 bits: a 64-bit integer to float conversion is a soft-float call on the M4F */
        const fsw_time_ms_t d_ms = in->t_ms - s->t_last_ms;
        const uint32_t d32 = (d_ms > (fsw_time_ms_t)0xFFFFFFFFu) ? 0xFFFFFFFFu : (uint32_t)d_ms;
        const fsw_real_t dt_s = FSW_C(0.001) * (fsw_real_t)d32;
        s->i_m += (-u_max * (s->sin2 - s->sin1)) / omega_rad_s * dt_s;
    }
    s->have_t = true;
    s->t_last_ms = in->t_ms;
    if (!s->have_bucket) {
        s->bucket_k = kb;
        s->have_bucket = true;
    } else if (kb > s->bucket_k) {
        mean_push(s, kb, omega_rad_s);
    }
    if (rel_ok && s->cur_n < 0xFFFFu) {
        if (s->cfg.mean_drift == 2u) {
            if (s->cur_n == 0u) {
                s->cur_ref = s->c1_raw_m;
                s->cur_sq = FSW_C(0.0);
            }
            s->cur_sq += (s->c1_raw_m - s->cur_ref) * (s->c1_raw_m - s->cur_ref);
        }
        s->cur_sum += s->c1_raw_m - s->i_m;
        s->cur_isum += s->i_m;
        s->cur_n++;
    }
}

fsw_real_t fsw_guid_alpha_of_level(const fsw_guid_config_t *cfg, fsw_real_t level)
{
    const fsw_real_t s = fsw_clamp(level, FSW_C(0.0), FSW_C(1.0));
    fsw_real_t amax, a;
    if (cfg == 0 || !(cfg->area_cos_m2 > FSW_C(0.0))) {
        return fsw_asin(s);
    }
    amax = fsw_sqrt(cfg->area_cos_m2 * cfg->area_cos_m2 + cfg->area_sin_m2 * cfg->area_sin_m2);
    a = cfg->area_cos_m2 + s * (amax - cfg->area_cos_m2);
    /* A(alpha) = |A| cos(alpha - alpha_pk) on [0, alpha_pk] */
    return fsw_atan2(cfg->area_sin_m2, cfg->area_cos_m2) - fsw_acos(fsw_clamp(a / amax, FSW_C(0.0), FSW_C(1.0)));
}

/* Outputs of an unconfigured guidance (bad magic): a defined, inert
 * answer (both levels 1, alpha 90 deg, no command) flagged as a
 * configuration fault, so a caller that skipped init never flies garbage. */
static void guid_out_unconfigured(fsw_guid_out_t *out)
{
    out->sin1 = FSW_C(1.0);
    out->sin2 = FSW_C(1.0);
    out->alpha1_rad = FSW_C(0.5) * FSW_PI;
    out->alpha2_rad = out->alpha1_rad;
    out->alpha_rad = out->alpha1_rad;
    out->u_req_m_s2 = FSW_C(0.0);
    out->u_cmd_m_s2 = FSW_C(0.0);
    out->u_max_m_s2 = FSW_C(0.0);
    out->gain = FSW_C(1.0);
    out->gain_updates = 0u;
    out->c1_m = FSW_C(0.0);
    out->c1_raw_m = FSW_C(0.0);
    out->mean_valid = false;
    out->omega_rad_s = FSW_C(0.0);
    out->saturated = false;
    out->updated = false;
    out->active = false;
    out->faults = FSW_FAULT_CONFIG;
}

/* Outputs from the state after the step. u_max_eff (the model's bound
 * times the learned authority) is what the levels are scaled by when the
 * command is reported. */
static void guid_out_fill(const fsw_guid_state_t *s, fsw_real_t omega, fsw_real_t u_max_eff, fsw_guid_out_t *out)
{
    out->sin1 = s->sin1;
    out->sin2 = s->sin2;
    out->alpha1_rad = fsw_guid_alpha_of_level(&s->cfg, s->sin1);
    out->alpha2_rad = fsw_guid_alpha_of_level(&s->cfg, s->sin2);
    out->alpha_rad = (s->cfg.sat_index == 2u) ? out->alpha2_rad : out->alpha1_rad;
    out->u_req_m_s2 = s->u_req_m_s2;
    out->u_cmd_m_s2 = -u_max_eff * (s->sin2 - s->sin1);
    out->u_max_m_s2 = u_max_eff;
    /* the learned authority, or without learning the drift observer's estimate from its first bucket
     * (the allocation and the prediction use it once the observer steers) */
    out->gain = (s->cfg.gain_learn == 0u && s->cfg.mean_drift == 2u && s->kf_init) ? s->kf_x[1] : s->rls_k;
    out->gain_updates = s->gain_updates;
    out->c1_m = s->c1_m;
    out->c1_raw_m = s->c1_raw_m;
    out->mean_valid = s->mean_valid;
    out->omega_rad_s = omega;
    out->saturated = s->saturated;
    out->active = s->active;
    out->faults = s->saturated ? (uint32_t)FSW_FAULT_GUID_SAT : 0u;
}

fsw_status_t fsw_guid_step(fsw_guid_state_t *s, const fsw_guid_in_t *in, fsw_guid_out_t *out)
{
    fsw_real_t omega, v, u_max, u_max_eff;
    bool rel_ok, crossing;
    uint32_t k;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != GUID_MAGIC) {
        guid_out_unconfigured(out);
        return FSW_ERR_CONFIG;
    }

    if (in->r_valid && in_range(in->r_norm_m, R_MIN_M, R_MAX_M)) {
        s->r_m = in->r_norm_m;
    }
    (void)fsw_guid_orbit_rates(s->r_m, &omega, &v);
    u_max = fsw_guid_u_max(&s->cfg, v);
    u_max_eff = u_max;

    rel_ok = in->rel_valid && fsw_vec3_isfinite(&in->rel_pos_m) && fsw_vec3_isfinite(&in->rel_vel_m_s);
    if (rel_ok) {
        const fsw_real_t c1 = fsw_guid_c1(&in->rel_pos_m, &in->rel_vel_m_s, omega, s->r_m);
        if (fsw_isfinite(c1)) {
            s->c1_m = c1;
            s->c1_raw_m = c1;
        } else {
            rel_ok = false;
        }
    }
    if (s->cfg.mean_drift != 0u) {
        mean_step(s, in, rel_ok, omega, u_max);
        if (s->cfg.gain_learn == 2u) {
            s->rls_k = (in->gain_ext_valid && fsw_isfinite(in->gain_ext))
                           ? fsw_clamp(in->gain_ext, s->cfg.gain_min, s->cfg.gain_max) : FSW_C(1.0);
        }
        if (s->cfg.gain_learn != 0u) {
            u_max_eff = s->rls_k * u_max;
        } else if (s->cfg.mean_drift == 2u && s->kf_init && s->mean_valid) {
            /* the observer's authority: a deadbeat law that believes 1 where it is 2 only flips C1's sign */
            u_max_eff = s->kf_x[1] * u_max;
        }
        if (s->mean_valid) {
            /* the observer once it has seen a period (its swing resolved), weighted with the
             * instantaneous C1 by the separation; else the window's mean(C1) + k (I - mean(I)),
             * k = 1 without learning */
            if (s->cfg.mean_drift == 2u && s->kf_init) {
                s->c1_m = rel_ok ? c1_steered(s) : c1_observed(s);
            } else {
                s->c1_m = s->win_c1_m + s->rls_k * (s->i_m - s->win_i_m);
            }
        }
    }

    {
        /* Integer division: the boundary index is exact at any mission time
         * (a float t / dT loses the boundary once t has no fraction bits left). */
        const fsw_time_ms_t kq = fsw_time_period_index(in->t_ms, s->k_last, s->dT_ms);
        k = (kq > (fsw_time_ms_t)0xFFFFFFFFu) ? 0xFFFFFFFFu : (uint32_t)kq;
        crossing = !s->have_k || k != s->k_last;
    }

    out->updated = false;
    if (rel_ok && (!s->active || s->pending || crossing)) {
        if (s->cfg.mean_drift == 2u && s->kf_init && s->mean_valid) {
            s->kf_w = c1_obs_weight(&in->rel_pos_m);
            s->c1_m = c1_steered(s);
        }
        s->u_req_m_s2 = -omega * s->c1_m / s->cfg.dT_s;
        s->saturated = fsw_guid_allocate(s->u_req_m_s2, u_max_eff, s->cfg.alloc, &s->sin1, &s->sin2);
        s->active = true;
        s->pending = false;
        out->updated = true;
    } else if (crossing && s->have_k) {
        /* A boundary with no fresh relative state: stop pushing. */
        s->u_req_m_s2 = FSW_C(0.0);
        s->saturated = false;
        (void)fsw_guid_allocate(FSW_C(0.0), u_max, s->cfg.alloc, &s->sin1, &s->sin2);
        s->active = false;
        s->pending = true;
        out->updated = true;
    }
    if (crossing) {
        s->k_last = k;
        s->have_k = true;
    }

    guid_out_fill(s, omega, u_max_eff, out);
    return FSW_OK;
}

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_guid_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_R("guid_dT_s", fsw_guid_config_t, dT_s, 1.0, 1e6),
    FSW_PARAM_R("guid_rho_kg_m3", fsw_guid_config_t, rho_kg_m3, 1e-16, 1e-6),
    FSW_PARAM_R("guid_Ca", fsw_guid_config_t, Ca, 0.1, 10.0),
    FSW_PARAM_R("guid_dS_m2", fsw_guid_config_t, dS_m2, 1e-4, 100.0),
    FSW_PARAM_R("guid_mass_kg", fsw_guid_config_t, mass_kg, 0.1, 1e4),
    FSW_PARAM_U8("guid_alloc", fsw_guid_config_t, alloc, 0.0, 2.0),
    FSW_PARAM_U8("guid_mean_drift", fsw_guid_config_t, mean_drift, 0.0, 2.0),
    FSW_PARAM_U8("guid_gain_learn", fsw_guid_config_t, gain_learn, 0.0, 2.0),
    FSW_PARAM_R("guid_gain_min", fsw_guid_config_t, gain_min, 0.01, 1.0),
    FSW_PARAM_R("guid_gain_max", fsw_guid_config_t, gain_max, 1.0, 100.0),
    FSW_PARAM_R("guid_gain_memory_orbits", fsw_guid_config_t, gain_memory_orbits, 0.5, 1000.0),
    FSW_PARAM_R("guid_r_nominal_m", fsw_guid_config_t, r_nominal_m, 6.0e6, 5.0e7)
};

const fsw_param_table_t fsw_guid_params = FSW_PARAM_TABLE(PARAMS);
