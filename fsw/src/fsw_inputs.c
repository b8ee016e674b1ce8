/* The cycle's inputs (fsw_cycle_parts.h): mission time, then each sensor
 * input checked for plausibility, aged in control periods of mission time and
 * declared stale past its limit (docs/fsw-cycle.md, "Inputs, ages and
 * fallbacks"). */
#include "fsw_cycle_parts.h"
#include "fsw_math.h"
#include "fsw_libm.h"

static fsw_vec3_t zero3(void)
{
    return fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
}

static bool real_in(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi;
}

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
    return (age >= FSW_CYCLE_AGE_NEVER - n) ? FSW_CYCLE_AGE_NEVER : age + n;
}

static bool fresh(uint32_t age, uint32_t limit)
{
    return age != FSW_CYCLE_AGE_NEVER && age <= limit;
}

void fsw_inputs_reset(fsw_cycle_state_t *s)
{
    s->have_t = false;
    s->t_ms = 0u;
    s->elapsed_ms = s->period_ms;
    s->t_bad_ms = 0u;
    s->t_mismatch = 0u;
    s->mag_age = FSW_CYCLE_AGE_NEVER;
    s->att_age = FSW_CYCLE_AGE_NEVER;
    s->gnss_age = FSW_CYCLE_AGE_NEVER;
    s->rel_age = FSW_CYCLE_AGE_NEVER;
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

void fsw_inputs_time(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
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
            *faults |= fsw_cycle_fault_of(fsw_magfilter_reset(&s->mag), FSW_FAULT_CONFIG);
            s->mag_last.dbdt_valid = false;
            s->mag_last.dbdt_T_s = zero3();
            return;
        }
    } else {
        s->t_mismatch = 0u;
    }
    s->t_ms = time_add(s->t_ms, s->period_ms);
}

void fsw_inputs_mag(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_inputs_valid_t *v, uint32_t *faults)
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
        *faults |= fsw_cycle_fault_of(fsw_magfilter_reset(&s->mag), FSW_FAULT_CONFIG);
        s->mag_last.dbdt_valid = false;
        s->mag_last.dbdt_T_s = zero3();
    }
    v->mag_new = s->mag_age == 0u && !s->mag_rejected;
    v->b = fresh(s->mag_age, s->cfg.mag_age_max_cycles) && !s->mag_rejected;
    v->dbdt = v->b && s->mag_last.dbdt_valid;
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

static void att_frame(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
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
    if (s->att_age != FSW_CYCLE_AGE_NEVER && !s->att_rejected) {
        /* Hold by propagation: exact for a constant Omega, A(t+dt) = R(Omega dt) A(t). */
        const fsw_real_t w = fsw_vec3_norm(&s->rate_body_orb_rad_s);
        fsw_vec3_t axis;
        if (fsw_vec3_normalize(&s->rate_body_orb_rad_s, &axis) == FSW_OK) {
            const fsw_quat_t dq = fsw_quat_from_axis_angle(&axis, w * fsw_time_span_s(s->elapsed_ms));
            const fsw_quat_t q = fsw_quat_mul(&dq, &s->q_body_orb);
            *faults |= fsw_cycle_fault_of(fsw_quat_normalize(&q, &s->q_body_orb), FSW_FAULT_ATT_INVALID);
        }
    }
}

bool fsw_inputs_att_truth(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    att_frame(s, in, faults);
    if (!fresh(s->att_age, s->cfg.att_age_max_cycles)) {
        *faults |= FSW_FAULT_ATT_STALE;
        return false;
    }
    return !s->att_rejected;
}

/* One input's bookkeeping: a new plausible sample is accepted (age 0); a new
 * implausible one is refused (the invalid fault; unusable until the next
 * accepted one); otherwise the input ages. Past its age limit: the stale
 * fault. Returns whether the input is usable: fresh and not refused. */
static bool input_step(const fsw_cycle_state_t *s, bool is_new, bool plausible, uint32_t *age, bool *rejected,
                       uint32_t age_max, uint32_t invalid_fault, uint32_t stale_fault, uint32_t *faults)
{
    if (is_new && plausible) {
        *age = 0u;
        *rejected = false;
    } else {
        if (is_new) {
            *rejected = true;
            *faults |= invalid_fault;
        }
        *age = age_next(s, *age);
    }
    if (!fresh(*age, age_max)) {
        *faults |= stale_fault;
        return false;
    }
    return !*rejected;
}

static bool gnss_plausible(const fsw_cycle_state_t *s, const fsw_cycle_in_t *in)
{
    const fsw_real_t r = fsw_vec3_norm(&in->r_eci_m);
    const fsw_real_t v = fsw_vec3_norm(&in->v_eci_m_s);
    return fsw_vec3_isfinite(&in->r_eci_m) && fsw_vec3_isfinite(&in->v_eci_m_s)
           && real_in(r, s->cfg.gnss_r_min_m, s->cfg.gnss_r_max_m)
           && real_in(v, s->cfg.gnss_v_min_m_s, s->cfg.gnss_v_max_m_s);
}

void fsw_inputs_gnss(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_inputs_valid_t *v, uint32_t *faults)
{
    const bool ok = in->gnss_new && gnss_plausible(s, in);
    if (ok) {
        s->r_eci_m = in->r_eci_m;
        s->v_eci_m_s = in->v_eci_m_s;
    }
    v->gnss = input_step(s, in->gnss_new, ok, &s->gnss_age, &s->gnss_rejected, s->cfg.gnss_age_max_cycles,
                         FSW_FAULT_GNSS_INVALID, FSW_FAULT_GNSS_STALE, faults);
    v->gnss_new = ok;
}

static bool rel_plausible(const fsw_cycle_state_t *s, const fsw_cycle_in_t *in)
{
    return fsw_vec3_isfinite(&in->rel_pos_m) && fsw_vec3_isfinite(&in->rel_vel_m_s)
           && fsw_vec3_norm(&in->rel_pos_m) <= s->cfg.rel_pos_max_m
           && fsw_vec3_norm(&in->rel_vel_m_s) <= s->cfg.rel_vel_max_m_s;
}

void fsw_inputs_rel(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_inputs_valid_t *v, uint32_t *faults)
{
    const bool ok = in->rel_new && rel_plausible(s, in);
    if (ok) {
        s->rel_pos_m = in->rel_pos_m;
        s->rel_vel_m_s = in->rel_vel_m_s;
    }
    /* a swarm node has no pair frames: fsw_slots judges its ISL instead */
    v->rel = input_step(s, in->rel_new, ok, &s->rel_age, &s->rel_rejected, s->cfg.rel_age_max_cycles,
                        FSW_FAULT_REL_INVALID, (s->cfg.slots.enabled != 0u) ? 0u : FSW_FAULT_REL_STALE, faults);
}
