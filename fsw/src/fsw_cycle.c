/* One flight cycle: magnetometer filter -> attitude -> guidance -> modes ->
 * B-dot / PD -> outputs (fsw_cycle.h). */
#include "fsw_cycle.h"
#include "fsw_math.h"
#include "fsw_libm.h"
#include "fsw_hw.h"

#define CYCLE_MAGIC 0x4359434cu /* "CYCL" */
#define AGE_NEVER 0xffffffffu

static bool real_in(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi;
}

static fsw_vec3_t zero3(void)
{
    return fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
}

fsw_status_t fsw_cycle_init(fsw_cycle_state_t *s, const fsw_cycle_config_t *cfg)
{
    fsw_cycle_config_t c;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    s->magic = 0u;
    c = *cfg;
    if (fsw_cycle_derive(&c) != FSW_OK || fsw_cycle_config_check(&c) != FSW_OK
        || fsw_magfilter_init(&s->mag, &c.mag) != FSW_OK
        || fsw_bdot_init(&s->bdot, &c.bdot) != FSW_OK
        || fsw_pd_init(&s->pd, &c.pd) != FSW_OK
        || fsw_guid_init(&s->guid, &c.guid) != FSW_OK
        || fsw_modes_init(&s->modes, &c.modes) != FSW_OK
        || fsw_igrf_init(&s->igrf, &c.igrf) != FSW_OK
        || fsw_ekf_init(&s->ekf, &c.ekf) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    s->cfg = c;
    s->counter = 0u;
    (void)fsw_time_ms_of_s_exact(c.dt_s, &s->period_ms);   /* checked above */
    if (fsw_time_ms_of_s(c.ekf.dt_max_s, &s->ekf_step_max_ms) != FSW_OK || s->ekf_step_max_ms == 0u) {
        return FSW_ERR_CONFIG;
    }
    s->have_t = false;
    s->t_ms = 0u;
    s->elapsed_ms = s->period_ms;
    s->t_bad_ms = 0u;
    s->t_mismatch = 0u;
    s->mag_age = AGE_NEVER;
    s->att_age = AGE_NEVER;
    s->gnss_age = AGE_NEVER;
    s->rel_age = AGE_NEVER;
    s->mag_rejected = false;
    s->att_rejected = false;
    s->gnss_rejected = false;
    s->rel_rejected = false;
    s->mag_last.b_cal_T = zero3();
    s->mag_last.b_filt_T = zero3();
    s->mag_last.dbdt_T_s = zero3();
    s->mag_last.b_valid = false;
    s->mag_last.dbdt_valid = false;
    s->mag_last.faults = 0u;
    s->q_body_orb = fsw_quat_identity();
    s->rate_body_orb_rad_s = zero3();
    s->r_eci_m = zero3();
    s->v_eci_m_s = zero3();
    s->rel_pos_m = zero3();
    s->rel_vel_m_s = zero3();
    s->orb_ok = false;
    s->r_prop_m = zero3();
    s->v_prop_m_s = zero3();
    (void)fsw_ekf_get(&s->ekf, &s->ekf_out);
    s->magic = CYCLE_MAGIC;
    return FSW_OK;
}

/* ---- the cycle ---------------------------------------------------------- */

/* Periods of mission time in this cycle's elapsed time, at least one: a tick
 * that skipped cycles ages every input by what it skipped. */
static uint32_t periods_elapsed(const fsw_cycle_state_t *s)
{
    const uint32_t n = (s->elapsed_ms + s->period_ms / 2u) / s->period_ms;
    return (n == 0u) ? 1u : n;
}

static uint32_t age_next(const fsw_cycle_state_t *s, uint32_t age)
{
    const uint32_t n = periods_elapsed(s);
    return (age >= AGE_NEVER - n) ? AGE_NEVER : age + n;
}

static bool fresh(uint32_t age, uint32_t limit)
{
    return age != AGE_NEVER && age <= limit;
}

static void safe_out(fsw_cycle_out_t *out, uint32_t faults)
{
    out->dipole_Am2 = zero3();
    out->mode = (uint8_t)FSW_MODE_SAFE;
    out->faults = faults;
    out->q_target_orb = fsw_target_quat(FSW_C(0.5) * FSW_PI);
    out->q_est_orb = fsw_quat_identity();
    out->rate_est_rad_s = zero3();
    out->rate_ref_rad_s = zero3();
    out->alpha_req_rad = FSW_C(0.5) * FSW_PI;
    out->alpha_est_rad = FSW_C(0.0);
    out->c1_m = FSW_C(0.0);
    out->u_req_m_s2 = FSW_C(0.0);
    out->c1_raw_m = FSW_C(0.0);
    out->guid_gain = FSW_C(1.0);
    out->guid_gain_updates = 0u;
    out->guid_mean_valid = false;
    out->ekf_status = 0u;
    out->ekf_sigma_att_rad = FSW_C(0.0);
}

/* Time plausibility: a tick may skip some cycles, but not jump further
 * ahead than this; a time that does not advance, a larger jump or a step
 * backwards is refused (FSW_FAULT_TIME) and the time dead-reckoned by one
 * period until the source has been consistent for TIME_RESYNC_CYCLES (a
 * restarted harness), then adopted. */
#define TIME_JUMP_MAX_CYCLES 100u
#define TIME_RESYNC_CYCLES 10u

/* Dead reckoning saturates at the end of the representation (34.8 years). */
static fsw_time_ms_t time_add(fsw_time_ms_t t_ms, uint32_t d_ms)
{
    return (t_ms > FSW_TIME_MS_MAX - d_ms) ? FSW_TIME_MS_MAX : t_ms + d_ms;
}

static void step_time(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    /* Mission time comes with the tick (as from GNSS time). */
    const fsw_time_ms_t t = in->t_ms;
    const fsw_time_ms_t jump_max = (fsw_time_ms_t)TIME_JUMP_MAX_CYCLES * s->period_ms;
    const bool ok = t <= FSW_TIME_MS_MAX;
    s->elapsed_ms = s->period_ms;
    if (!s->have_t) {
        s->t_ms = ok ? t : 0u;
        if (!ok) {
            *faults |= FSW_FAULT_TIME;
        }
        s->have_t = true;
        s->t_mismatch = 0u;
        return;
    }
    if (ok && t > s->t_ms && t - s->t_ms <= jump_max) {
        s->elapsed_ms = (uint32_t)(t - s->t_ms);
        s->t_ms = t;
        s->t_mismatch = 0u;
        return;
    }
    *faults |= FSW_FAULT_TIME;
    if (ok) {
        const bool consistent = s->t_mismatch > 0u && t > s->t_bad_ms && t - s->t_bad_ms <= jump_max;
        s->t_mismatch = consistent ? s->t_mismatch + 1u : 1u;
        s->t_bad_ms = t;
        if (s->t_mismatch >= TIME_RESYNC_CYCLES) {
            /* The source moved for good: adopt it, and restart what keeps
             * time stamps (the filter would refuse "older" samples). The
             * satellite itself moved on by one period, not by the jump. */
            s->t_ms = t;
            s->t_mismatch = 0u;
            (void)fsw_magfilter_reset(&s->mag);
            s->mag_last.dbdt_valid = false;
            s->mag_last.dbdt_T_s = zero3();
            return;
        }
    } else {
        s->t_mismatch = 0u;
    }
    s->t_ms = time_add(s->t_ms, s->period_ms);
}

static void step_mag(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->mag_new) {
        fsw_magfilter_in_t mi;
        fsw_magfilter_out_t mo;
        mi.t_ms = s->t_ms;
        mi.b_raw_T = in->mag_body_T;
        if (fsw_magfilter_step(&s->mag, &mi, &mo) == FSW_OK) {
            s->mag_last = mo;
            s->mag_age = 0u;
            s->mag_rejected = false;
        } else {
            s->mag_rejected = true;
            s->mag_age = age_next(s, s->mag_age);
            *faults |= FSW_FAULT_MAG_INVALID;
        }
    } else {
        s->mag_age = age_next(s, s->mag_age);
    }
    if (!fresh(s->mag_age, s->cfg.mag_age_max_cycles)) {
        *faults |= FSW_FAULT_MAG_STALE;
        /* Next sample re-seeds: no derivative across an outage. */
        (void)fsw_magfilter_reset(&s->mag);
        s->mag_last.dbdt_valid = false;
        s->mag_last.dbdt_T_s = zero3();
    }
}

static bool quat_plausible(const fsw_quat_t *q, fsw_real_t tol)
{
    fsw_real_t n;
    if (!fsw_quat_isfinite(q)) {
        return false;
    }
    n = fsw_quat_norm(q);
    return fsw_fabs(n - FSW_C(1.0)) <= tol;
}

static void step_att_truth(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->att_new) {
        const fsw_real_t w = fsw_vec3_norm(&in->rate_body_orb_rad_s);
        fsw_quat_t q;
        if (quat_plausible(&in->q_body_orb, s->cfg.att_qnorm_tol)
            && fsw_quat_normalize(&in->q_body_orb, &q) == FSW_OK
            && fsw_vec3_isfinite(&in->rate_body_orb_rad_s) && w <= s->cfg.att_rate_max_rad_s) {
            s->q_body_orb = q;
            s->rate_body_orb_rad_s = in->rate_body_orb_rad_s;
            s->att_age = 0u;
            s->att_rejected = false;
            return;
        }
        s->att_rejected = true;
        *faults |= FSW_FAULT_ATT_INVALID;
    }
    s->att_age = age_next(s, s->att_age);
    if (s->att_age != AGE_NEVER && !s->att_rejected) {
        /* Hold by propagation: exact for a constant Omega, A(t+dt) = R(Omega dt) A(t). */
        const fsw_real_t w = fsw_vec3_norm(&s->rate_body_orb_rad_s);
        fsw_vec3_t axis;
        if (fsw_vec3_normalize(&s->rate_body_orb_rad_s, &axis) == FSW_OK) {
            const fsw_quat_t dq = fsw_quat_from_axis_angle(&axis, w * fsw_time_span_s(s->elapsed_ms));
            const fsw_quat_t q = fsw_quat_mul(&dq, &s->q_body_orb);
            (void)fsw_quat_normalize(&q, &s->q_body_orb);
        }
    }
}

/* Chunks of the EKF's longest step over which one cycle may carry the filter
 * after lost ticks: with the default 10 s step, 100 s (100 periods at 1 Hz). */
#define EKF_CATCHUP_MAX_STEPS 10u

/* The last cycle predicted one period; a tick that came later (lost ticks)
 * leaves the rest of the elapsed time. A dipole command holds for one period
 * (DIPOLE, docs/icd.md), so the torquers were off: carry the filter over it
 * with zero dipole before it takes this cycle's sample. Longer than the
 * chunks allow: the estimate is too old to carry, the filter restarts. */
static void ekf_catch_up(fsw_cycle_state_t *s, uint32_t *faults)
{
    const fsw_vec3_t off = zero3();
    uint32_t left_ms, n = 0u;
    if (s->elapsed_ms <= s->period_ms) {
        return;
    }
    left_ms = s->elapsed_ms - s->period_ms;
    while (left_ms > 0u && n < EKF_CATCHUP_MAX_STEPS) {
        const uint32_t step_ms = (left_ms < s->ekf_step_max_ms) ? left_ms : s->ekf_step_max_ms;
        (void)fsw_ekf_predict(&s->ekf, &off, s->orb_ok ? &s->orb : NULL, fsw_time_span_s(step_ms), faults);
        left_ms -= step_ms;
        ++n;
    }
    if (left_ms > 0u) {
        (void)fsw_ekf_init(&s->ekf, &s->cfg.ekf);
    }
}

/* Magnetometer-only attitude (docs/fsw-ekf.md): measurement with the torquers
 * off -> update -> (control) -> predict with the dipole just commanded. The
 * orbit is carried between GNSS fixes so the field model always has a frame. */
static bool step_att_ekf(fsw_cycle_state_t *s, uint32_t *faults)
{
    const bool gnss_new_ok = s->gnss_age == 0u && !s->gnss_rejected;
    const bool gnss_fresh = fresh(s->gnss_age, s->cfg.gnss_age_max_cycles) && !s->gnss_rejected;
    fsw_vec3_t b_orb_T;
    bool model_ok = false;
    ekf_catch_up(s, faults);
    if (gnss_new_ok) {
        s->r_prop_m = s->r_eci_m;
        s->v_prop_m_s = s->v_eci_m_s;
    } else if (gnss_fresh && s->orb_ok) {
        (void)fsw_orbit_propagate(&s->r_prop_m, &s->v_prop_m_s, fsw_time_span_s(s->elapsed_ms));
    }
    s->orb_ok = gnss_fresh && fsw_orbit_frame(&s->r_prop_m, &s->v_prop_m_s, &s->orb) == FSW_OK;
    if (s->orb_ok) {
        model_ok = ((s->cfg.field_model == (uint8_t)FSW_FIELD_MODEL_IGRF)
                        ? fsw_igrf_track_orb(&s->igrf, &s->orb, &s->v_prop_m_s, s->t_ms, &b_orb_T)
                        : fsw_field_orb(&s->cfg.field, &s->orb, s->t_ms, &b_orb_T)) == FSW_OK;
    }
    /* Calibrated, not low-passed: a filter lag would read as attitude error. */
    if (model_ok && s->mag_age == 0u && !s->mag_rejected) {
        (void)fsw_ekf_update(&s->ekf, &s->mag_last.b_cal_T, &b_orb_T, faults);
    }
    (void)fsw_ekf_get(&s->ekf, &s->ekf_out);
    s->q_body_orb = s->ekf_out.q_body_orb;
    s->rate_body_orb_rad_s = s->ekf_out.rate_body_orb_rad_s;
    if (!s->ekf_out.usable) {
        *faults |= FSW_FAULT_ATT_INVALID;
        return false;
    }
    return true;
}

static bool step_att(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        return step_att_ekf(s, faults);
    }
    step_att_truth(s, in, faults);
    if (!fresh(s->att_age, s->cfg.att_age_max_cycles)) {
        *faults |= FSW_FAULT_ATT_STALE;
        return false;
    }
    return !s->att_rejected;
}

static void step_gnss(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->gnss_new) {
        const fsw_real_t r = fsw_vec3_norm(&in->r_eci_m);
        const fsw_real_t v = fsw_vec3_norm(&in->v_eci_m_s);
        if (fsw_vec3_isfinite(&in->r_eci_m) && fsw_vec3_isfinite(&in->v_eci_m_s)
            && real_in(r, s->cfg.gnss_r_min_m, s->cfg.gnss_r_max_m)
            && real_in(v, s->cfg.gnss_v_min_m_s, s->cfg.gnss_v_max_m_s)) {
            s->r_eci_m = in->r_eci_m;
            s->v_eci_m_s = in->v_eci_m_s;
            s->gnss_age = 0u;
            s->gnss_rejected = false;
            return;
        }
        s->gnss_rejected = true;
        *faults |= FSW_FAULT_GNSS_INVALID;
    }
    s->gnss_age = age_next(s, s->gnss_age);
}

static void step_rel(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->rel_new) {
        if (fsw_vec3_isfinite(&in->rel_pos_m) && fsw_vec3_isfinite(&in->rel_vel_m_s)
            && fsw_vec3_norm(&in->rel_pos_m) <= s->cfg.rel_pos_max_m
            && fsw_vec3_norm(&in->rel_vel_m_s) <= s->cfg.rel_vel_max_m_s) {
            s->rel_pos_m = in->rel_pos_m;
            s->rel_vel_m_s = in->rel_vel_m_s;
            s->rel_age = 0u;
            s->rel_rejected = false;
            return;
        }
        s->rel_rejected = true;
        *faults |= FSW_FAULT_REL_INVALID;
    }
    s->rel_age = age_next(s, s->rel_age);
}

static fsw_real_t finite_or(fsw_real_t x, fsw_real_t fallback)
{
    return fsw_isfinite(x) ? x : fallback;
}

/* Target attitude for alpha (fsw_target.h): pd_reduced, implied by pd_law 1
 * (which servoes alpha only), flies the nearest member of the alpha family. */
static fsw_quat_t cycle_target(const fsw_cycle_state_t *s, fsw_real_t alpha_rad)
{
    fsw_quat_t q;
    (void)fsw_target_select(alpha_rad, s->cfg.pd.reduced != 0u || s->cfg.pd.law == 1u, &s->q_body_orb, &q);
    return q;
}

/* The coils' own limit, independent of the config: cfg.m_max_Am2 never
 * exceeds it (set and init refuse), so a command beyond it means the state
 * was corrupted (a bit flip in the config copy, a code path that skipped the
 * saturation). Clamped per axis, and reported. */
static void clamp_to_hardware(fsw_vec3_t *m_Am2, uint32_t *faults)
{
    static const fsw_real_t k_max_Am2[3] = {FSW_HW_TORQUER_MAX_X_AM2, FSW_HW_TORQUER_MAX_Y_AM2,
                                            FSW_HW_TORQUER_MAX_Z_AM2};
    int i;
    for (i = 0; i < 3; ++i) {
        if (m_Am2->v[i] > k_max_Am2[i]) {
            m_Am2->v[i] = k_max_Am2[i];
            *faults |= FSW_FAULT_ACT_LIMIT;
        } else if (m_Am2->v[i] < -k_max_Am2[i]) {
            m_Am2->v[i] = -k_max_Am2[i];
            *faults |= FSW_FAULT_ACT_LIMIT;
        }
    }
}

/* The controller of the effective mode: B-dot in DETUMBLE, the PD law in
 * ACQUIRE and FORMATION, zero in SAFE. Its faults are ORed into *faults. */
static fsw_vec3_t step_control(fsw_cycle_state_t *s, uint8_t mode, bool b_valid, bool dbdt_valid, bool att_valid,
                               const fsw_vec3_t *rate_ref, const fsw_quat_t *q_target, fsw_real_t omega0_rad_s,
                               uint32_t *faults)
{
    if (mode == (uint8_t)FSW_MODE_DETUMBLE) {
        fsw_bdot_in_t bi;
        fsw_bdot_out_t bo;
        bi.dbdt_T_s = s->mag_last.dbdt_T_s;
        bi.dbdt_valid = dbdt_valid;
        bi.b_T = s->mag_last.b_filt_T;
        bi.spin_ref_rad_s = *rate_ref;
        (void)fsw_bdot_step(&s->bdot, &bi, &bo);
        *faults |= bo.faults;
        return bo.dipole_Am2;
    }
    if (mode == (uint8_t)FSW_MODE_ACQUIRE || mode == (uint8_t)FSW_MODE_FORMATION) {
        fsw_pd_in_t pdi;
        fsw_pd_out_t po;
        pdi.b_body_T = s->mag_last.b_filt_T;
        pdi.b_valid = b_valid;
        pdi.q_body_orb = s->q_body_orb;
        pdi.rate_body_orb_rad_s = s->rate_body_orb_rad_s;
        pdi.att_valid = att_valid;
        pdi.q_target_orb = *q_target;
        pdi.omega0_rad_s = omega0_rad_s;
        pdi.rate_ref_rad_s = *rate_ref;
        (void)fsw_pd_step(&s->pd, &pdi, &po);
        *faults |= po.faults;
        return po.dipole_Am2;
    }
    return zero3();
}

/* Everything of *out but the dipole: mode, faults, attitudes, guidance and
 * EKF telemetry, each finite. */
static void fill_telemetry(const fsw_cycle_state_t *s, uint8_t mode, uint32_t faults, const fsw_quat_t *q_target,
                           fsw_real_t alpha_t, const fsw_guid_out_t *go, fsw_cycle_out_t *out)
{
    fsw_real_t a;
    out->mode = mode;
    out->faults = faults;
    out->q_target_orb = *q_target;
    out->q_est_orb = s->q_body_orb;
    out->rate_est_rad_s = s->rate_body_orb_rad_s;
    out->alpha_req_rad = finite_or(alpha_t, FSW_C(0.5) * FSW_PI);
    out->alpha_est_rad = fsw_target_alpha_of_attitude(&s->q_body_orb, &a) ? a : FSW_C(0.0);
    out->c1_m = finite_or(go->c1_m, FSW_C(0.0));
    out->u_req_m_s2 = finite_or(go->u_req_m_s2, FSW_C(0.0));
    out->c1_raw_m = finite_or(go->c1_raw_m, FSW_C(0.0));
    out->guid_gain = finite_or(go->gain, FSW_C(1.0));
    out->guid_gain_updates = go->gain_updates;
    out->guid_mean_valid = go->mean_valid;
    if (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        out->ekf_status = s->ekf_out.status;
        out->ekf_sigma_att_rad = finite_or(s->ekf_out.sigma_att_max_rad, FSW_C(0.0));
    } else {
        out->ekf_status = 0u;
        out->ekf_sigma_att_rad = FSW_C(0.0);
    }
}

fsw_status_t fsw_cycle_step(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_cycle_out_t *out)
{
    uint32_t faults = 0u;
    bool att_valid, b_valid, dbdt_valid, gnss_valid, rel_valid;
    fsw_guid_in_t gi;
    fsw_guid_out_t go;
    fsw_modes_in_t mi;
    fsw_modes_out_t mo;
    fsw_real_t alpha_t;
    fsw_quat_t q_target;
    fsw_vec3_t rate_ref;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != CYCLE_MAGIC) {
        safe_out(out, FSW_FAULT_CONFIG);
        return FSW_ERR_CONFIG;
    }
    ++s->counter;

    step_time(s, in, &faults);
    step_mag(s, in, &faults);
    b_valid = fresh(s->mag_age, s->cfg.mag_age_max_cycles) && !s->mag_rejected;
    dbdt_valid = b_valid && s->mag_last.dbdt_valid;

    step_gnss(s, in, &faults);
    gnss_valid = fresh(s->gnss_age, s->cfg.gnss_age_max_cycles) && !s->gnss_rejected;
    if (!fresh(s->gnss_age, s->cfg.gnss_age_max_cycles)) {
        faults |= FSW_FAULT_GNSS_STALE;
    }

    att_valid = step_att(s, in, &faults);
    /* The motion every controller holds: the EKF source's roll (B-dot follows
     * it as a spin reference, law 1 as its roll reference), else rest. */
    rate_ref = fsw_cycle_motion_ref(&s->cfg);

    step_rel(s, in, &faults);
    rel_valid = fresh(s->rel_age, s->cfg.rel_age_max_cycles) && !s->rel_rejected;
    if (!fresh(s->rel_age, s->cfg.rel_age_max_cycles)) {
        faults |= FSW_FAULT_REL_STALE;
    }

    /* Guidance runs in every mode so that C1 is always in telemetry and the
     * interval boundaries stay aligned. */
    gi.t_ms = s->t_ms;
    gi.rel_valid = rel_valid;
    gi.rel_pos_m = s->rel_pos_m;
    gi.rel_vel_m_s = s->rel_vel_m_s;
    gi.executing = s->modes.nominal == (uint8_t)FSW_MODE_FORMATION;   /* as of the last cycle */
    gi.r_valid = gnss_valid;
    gi.r_norm_m = fsw_vec3_norm(&s->r_eci_m);
    (void)fsw_guid_step(&s->guid, &gi, &go);

    /* The mode decision uses the error to the target of the current nominal mode. */
    alpha_t = (s->modes.nominal == (uint8_t)FSW_MODE_FORMATION) ? go.alpha_rad : s->cfg.alpha_acq_rad;
    q_target = cycle_target(s, alpha_t);
    mi.dt_ms = s->elapsed_ms;
    mi.b_valid = b_valid;
    mi.dbdt_valid = dbdt_valid;
    mi.att_valid = att_valid;
    {
        const fsw_vec3_t dw = fsw_vec3_sub(&s->rate_body_orb_rad_s, &rate_ref);
        mi.rate_norm_rad_s = fsw_vec3_norm(&dw);
    }
    mi.att_err_rad = fsw_quat_angle_between(&s->q_body_orb, &q_target);
    (void)fsw_modes_step(&s->modes, &mi, &mo);
    if (mo.changed) {
        alpha_t = (mo.nominal == (uint8_t)FSW_MODE_FORMATION) ? go.alpha_rad : s->cfg.alpha_acq_rad;
        q_target = cycle_target(s, alpha_t);
    }

    out->dipole_Am2 = step_control(s, mo.mode, b_valid, dbdt_valid, att_valid, &rate_ref, &q_target,
                                   go.omega_rad_s, &faults);
    faults |= go.faults;

    /* Last line of defence: nothing non-finite or beyond the torquers leaves. */
    if (!fsw_vec3_isfinite(&out->dipole_Am2)) {
        out->dipole_Am2 = zero3();
    }
    (void)fsw_vec3_saturate_axis(&out->dipole_Am2, s->cfg.m_max_Am2, &out->dipole_Am2);
    clamp_to_hardware(&out->dipole_Am2, &faults);
    if (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        /* Prior of the next cycle: the dipole held over exactly this period. */
        (void)fsw_ekf_predict(&s->ekf, &out->dipole_Am2, s->orb_ok ? &s->orb : NULL,
                              fsw_time_span_s(s->period_ms), &faults);
    }

    fill_telemetry(s, mo.mode, faults, &q_target, alpha_t, &go, out);
    out->rate_ref_rad_s = rate_ref;
    return FSW_OK;
}
