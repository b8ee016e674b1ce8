/* The EKF source's navigation glue (fsw_cycle_parts.h): the orbit carried
 * between GNSS fixes, the orbital frame and the onboard model field the
 * magnetometer-only filter needs every cycle, and the filter's statuses as
 * the cycle's faults (docs/fsw-cycle.md, "Statuses and faults"). */
#include "fsw_cycle_parts.h"
#include "fsw_math.h"

/* Chunks of the EKF's longest step over which one cycle may carry the filter
 * after lost ticks: with the default 10 s step, 100 s (100 periods at 1 Hz). */
#define EKF_CATCHUP_MAX_STEPS 10u

/* Propagation with this cycle's orbit frame, or none. Its normal fallbacks
 * raise nothing: FSW_ERR_NOT_READY (not seeded yet: only the orbit rates are
 * kept) and, without a frame, FSW_ERR_INPUT (propagated on the last orbit
 * rates; the GNSS faults say why). FSW_ERR_NUMERIC is the divergence reset
 * (FSW_FAULT_EKF_DIVERGED, also raised by the filter); any other refusal is
 * a period the filter's config does not accept: FSW_FAULT_CONFIG. */
static void nav_predict_ms(fsw_cycle_state_t *s, const fsw_vec3_t *dipole_Am2, uint32_t dt_ms, uint32_t *faults)
{
    const fsw_status_t st = fsw_ekf_predict(&s->ekf, dipole_Am2, s->orb_ok ? &s->orb : NULL,
                                            fsw_time_span_s(dt_ms), faults);
    if (st == FSW_ERR_NUMERIC) {
        *faults |= FSW_FAULT_EKF_DIVERGED;
    } else if (st != FSW_OK && st != FSW_ERR_NOT_READY && !(st == FSW_ERR_INPUT && !s->orb_ok)) {
        *faults |= FSW_FAULT_CONFIG;
    }
}

/* The last cycle predicted one period; a tick that came later (lost ticks)
 * leaves the rest of the elapsed time. A dipole command holds for one period
 * (DIPOLE, docs/icd.md), so the torquers were off: carry the filter over it
 * with zero dipole before it takes this cycle's sample. Longer than the
 * chunks allow: the estimate is too old to carry, the filter restarts. */
static void nav_catch_up(fsw_cycle_state_t *s, uint32_t *faults)
{
    const fsw_vec3_t off = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    uint32_t left_ms, n = 0u;
    if (s->elapsed_ms <= s->period_ms) {
        return;
    }
    left_ms = s->elapsed_ms - s->period_ms;
    while (left_ms > 0u && n < EKF_CATCHUP_MAX_STEPS) {
        const uint32_t step_ms = (left_ms < s->ekf_step_max_ms) ? left_ms : s->ekf_step_max_ms;
        nav_predict_ms(s, &off, step_ms, faults);
        left_ms -= step_ms;
        ++n;
    }
    if (left_ms > 0u) {
        *faults |= fsw_cycle_fault_of(fsw_ekf_init(&s->ekf, &s->cfg.ekf), FSW_FAULT_CONFIG);
    }
}

/* The orbit of this cycle: a new fix replaces the carried one, a fresh one is
 * propagated over the elapsed time (refused beyond its longest span: the
 * orbit is older than this cycle, FSW_FAULT_GNSS_STALE); the frame follows. */
static void nav_carry_orbit(fsw_cycle_state_t *s, const fsw_inputs_valid_t *v, uint32_t *faults)
{
    if (v->gnss_new) {
        s->r_prop_m = s->r_eci_m;
        s->v_prop_m_s = s->v_eci_m_s;
    } else if (v->gnss && s->orb_ok) {
        *faults |= fsw_cycle_fault_of(fsw_orbit_propagate(&s->r_prop_m, &s->v_prop_m_s,
                                                          fsw_time_span_s(s->elapsed_ms)),
                                      FSW_FAULT_GNSS_STALE);
    }
    s->orb_ok = v->gnss && fsw_orbit_frame(&s->r_prop_m, &s->v_prop_m_s, &s->orb) == FSW_OK;
}

/* The density proxy (cfg.rho) is handed to the filter every RHO_INTERVAL_MS
 * of mission time: the density changes by about 1 % in 10 s along the orbit.
 * The bulge's axis follows the Sun, 0.4 deg in RHO_AXIS_INTERVAL_MS. */
#define RHO_INTERVAL_MS 10000u
#define RHO_AXIS_INTERVAL_MS 600000u
#define S_PER_DAY FSW_C(86400.0)

/* Whether interval has passed since t0 (a time that went back counts as due). */
static bool due(fsw_time_ms_t t, fsw_time_ms_t t0, uint32_t interval_ms)
{
    return t < t0 || t - t0 >= interval_ms;
}

/* A date or position the proxy refuses hands nothing: the filter keeps its
 * last factor (the orbit's own faults say why); a refused config cannot pass
 * fsw_cycle_init. */
static void nav_density(fsw_cycle_state_t *s, uint32_t *faults)
{
    fsw_real_t f;
    fsw_status_t st;
    if (s->cfg.rho.enabled == 0u || !s->orb_ok || (s->rho_done && !due(s->t_ms, s->rho_t_ms, RHO_INTERVAL_MS))) {
        return;
    }
    if (!s->rho_axis_ok || due(s->t_ms, s->rho_axis_t_ms, RHO_AXIS_INTERVAL_MS)) {
        const fsw_real_t days = FSW_DENSITY_J2000_DAY0 + (fsw_real_t)s->cfg.igrf.epoch_day
                                + fsw_time_span_s(s->t_ms) / S_PER_DAY;
        st = fsw_density_bulge_axis(&s->cfg.rho, days, &s->rho_axis);
        s->rho_axis_ok = st == FSW_OK;
        s->rho_axis_t_ms = s->t_ms;
        *faults |= fsw_cycle_fault_of(st == FSW_ERR_INPUT ? FSW_OK : st, FSW_FAULT_CONFIG);
    }
    s->rho_done = true;
    s->rho_t_ms = s->t_ms;
    if (s->rho_axis_ok) {
        st = fsw_density_factor(&s->cfg.rho, &s->r_prop_m, &s->rho_axis, &f);
        if (st == FSW_OK) {
            st = fsw_ekf_set_density(&s->ekf, f);
        }
        *faults |= fsw_cycle_fault_of(st == FSW_ERR_INPUT ? FSW_OK : st, FSW_FAULT_CONFIG);
    }
}

/* Measurement update. The filter raises FSW_FAULT_MAG_INVALID for a refused
 * sample and FSW_FAULT_EKF_DIVERGED for a reset; a refused model field (the
 * sample fine) or a filter that is off is the config's: FSW_FAULT_CONFIG. */
static void nav_update(fsw_cycle_state_t *s, const fsw_vec3_t *b_orb_T, uint32_t *faults)
{
    uint32_t f = 0u;
    const fsw_status_t st = fsw_ekf_update(&s->ekf, &s->mag_last.b_cal_T, b_orb_T, &f);
    *faults |= f;
    if (st == FSW_ERR_NUMERIC) {
        *faults |= FSW_FAULT_EKF_DIVERGED;
    } else if (st != FSW_OK && !(st == FSW_ERR_INPUT && (f & (uint32_t)FSW_FAULT_MAG_INVALID) != 0u)) {
        *faults |= FSW_FAULT_CONFIG;
    }
}

fsw_status_t fsw_nav_get(fsw_cycle_state_t *s)
{
    /* FSW_ERR_NOT_READY: not seeded, the estimate reads identity and unusable. */
    const fsw_status_t st = fsw_ekf_get(&s->ekf, &s->ekf_out);
    return (st == FSW_OK || st == FSW_ERR_NOT_READY) ? FSW_OK : FSW_ERR_CONFIG;
}

/* Magnetometer-only attitude (docs/fsw-ekf.md): measurement with the torquers
 * off -> update -> (control) -> predict with the dipole just commanded. The
 * orbit is carried between GNSS fixes so the field model always has a frame. */
bool fsw_nav_attitude(fsw_cycle_state_t *s, const fsw_inputs_valid_t *v, uint32_t *faults)
{
    fsw_vec3_t b_orb_T;
    bool model_ok = false;
    nav_catch_up(s, faults);
    nav_carry_orbit(s, v, faults);
    nav_density(s, faults);
    if (s->orb_ok) {
        model_ok = ((s->cfg.field_model == (uint8_t)FSW_FIELD_MODEL_IGRF)
                        ? fsw_igrf_track_orb(&s->igrf, &s->orb, &s->v_prop_m_s, s->t_ms, &b_orb_T)
                        : fsw_field_orb(&s->cfg.field, &s->orb, s->t_ms, &b_orb_T)) == FSW_OK;
    }
    /* Calibrated, not low-passed: a filter lag would read as attitude error. */
    if (model_ok && v->mag_new) {
        nav_update(s, &b_orb_T, faults);
    }
    *faults |= fsw_cycle_fault_of(fsw_nav_get(s), FSW_FAULT_CONFIG);
    s->q_body_orb = s->ekf_out.q_body_orb;
    s->rate_body_orb_rad_s = s->ekf_out.rate_body_orb_rad_s;
    if (!s->ekf_out.usable) {
        *faults |= FSW_FAULT_ATT_INVALID;
        return false;
    }
    return true;
}

void fsw_nav_predict(fsw_cycle_state_t *s, const fsw_vec3_t *dipole_Am2, uint32_t *faults)
{
    /* Prior of the next cycle: the dipole held over exactly this period. */
    nav_predict_ms(s, dipole_Am2, s->period_ms, faults);
}
