/* libFuzzer target: the flight cycle's inputs (fsw_cycle.c and every module
 * behind it), float build.
 *
 * Input: a config prefix, then cycles.
 *   config: byte 0 bit 0 the EKF attitude source, bits 1..2 the period (10 ms,
 *     0.1 s, 1 s, 5 s), bit 3 the onboard IGRF as the EKF's field; byte 1 a count (mod 4) of config keys to set, each a
 *     key index byte and a fuzzed value (set may refuse; init may refuse, and
 *     then every step must fall back to SAFE with zero dipole).
 *   cycle: a flags byte (mag, gnss, rel, att new; bit 4 plausible values),
 *     a time step selector (next period, k periods, duplicate, backwards,
 *     any 64-bit time), then the sensor values: near a nominal LEO sample or
 *     any bit pattern (NaN, inf, huge, subnormal).
 * Invariants after every step: FSW_OK (or FSW_ERR_CONFIG after a refused
 * init); every output finite; the dipole within the torquer's hard limit (and
 * within m_max_Am2 when no ACT_LIMIT fault); mode, alpha and the fault field
 * within their ranges; the cycle's time never beyond the representation. */
#include "fuzz_util.h"
#include "fsw_cycle.h"
#include "fsw_hw.h"

#define MAX_CYCLES 32u

static void check(const fsw_cycle_state_t *s, const fsw_cycle_out_t *o, int init_ok)
{
    static const fsw_real_t hw[3] = {FSW_HW_TORQUER_MAX_X_AM2, FSW_HW_TORQUER_MAX_Y_AM2, FSW_HW_TORQUER_MAX_Z_AM2};
    int i;
    for (i = 0; i < 3; ++i) {
        FUZZ_CHECK(fuzz_finite(o->dipole_Am2.v[i]));
        FUZZ_CHECK(fabs((double)o->dipole_Am2.v[i]) <= (double)hw[i]);
        if (init_ok && !(o->faults & FSW_FAULT_ACT_LIMIT)) {
            FUZZ_CHECK(fabs((double)o->dipole_Am2.v[i]) <= (double)s->cfg.m_max_Am2);
        }
        FUZZ_CHECK(fuzz_finite(o->rate_est_rad_s.v[i]));
    }
    FUZZ_CHECK(fuzz_finite(o->q_est_orb.x) && fuzz_finite(o->q_est_orb.y) && fuzz_finite(o->q_est_orb.z)
               && fuzz_finite(o->q_est_orb.w));
    FUZZ_CHECK(fuzz_finite(o->q_target_orb.x) && fuzz_finite(o->q_target_orb.y) && fuzz_finite(o->q_target_orb.z)
               && fuzz_finite(o->q_target_orb.w));
    FUZZ_CHECK(o->mode <= (uint8_t)FSW_MODE_FORMATION);
    FUZZ_CHECK(o->faults < (1u << 18));
    FUZZ_CHECK(o->alpha_req_rad >= FSW_C(0.0) && o->alpha_req_rad <= FSW_C(1.5708));
    FUZZ_CHECK(fuzz_finite(o->alpha_est_rad) && fuzz_finite(o->c1_m) && fuzz_finite(o->u_req_m_s2));
    FUZZ_CHECK(fuzz_finite(o->ekf_sigma_att_rad) && o->ekf_sigma_att_rad >= FSW_C(0.0));
    if (init_ok) {
        FUZZ_CHECK(s->t_ms <= FSW_TIME_MS_MAX);
    } else {
        FUZZ_CHECK(o->mode == (uint8_t)FSW_MODE_SAFE && (o->faults & FSW_FAULT_CONFIG));
        FUZZ_CHECK(o->dipole_Am2.v[0] == FSW_C(0.0) && o->dipole_Am2.v[1] == FSW_C(0.0)
                   && o->dipole_Am2.v[2] == FSW_C(0.0));
    }
}

static fsw_time_ms_t next_time(fuzz_reader_t *r, fsw_time_ms_t t, uint32_t period_ms)
{
    const uint8_t sel = fuzz_u8(r);
    switch (sel % 8u) {
    case 0:
    case 1:
    case 2:
    case 3:
        return t + period_ms;
    case 4:
        return t + (fsw_time_ms_t)period_ms * (fsw_time_ms_t)(fuzz_u8(r) % 128u);   /* 0..127: dup, skips */
    case 5:
        return t - (fsw_time_ms_t)fuzz_u16(r);                                     /* backwards (or wrap) */
    case 6:
        return t + (fsw_time_ms_t)fuzz_u32(r);
    default:
        return fuzz_u64(r) >> (fuzz_u8(r) % 64u);                                  /* anywhere */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const uint32_t periods_ms[4] = {10u, 100u, 1000u, 5000u};
    static fsw_cycle_state_t s;
    fuzz_reader_t r = {data, size};
    fsw_cycle_config_t cfg;
    const uint8_t b0 = fuzz_u8(&r);
    const uint32_t period_ms = periods_ms[(b0 >> 1) & 3u];
    const unsigned n_set = fuzz_u8(&r) % 4u;
    fsw_time_ms_t t = 0u;
    unsigned i, k;
    int init_ok;
    FUZZ_CHECK(fsw_cycle_config_default(&cfg, 1u) == FSW_OK);
    FUZZ_CHECK(fsw_cycle_config_set(&cfg, "att_source", (b0 & 1u) ? FSW_C(1.0) : FSW_C(0.0)) == FSW_OK);
    FUZZ_CHECK(fsw_cycle_config_set(&cfg, "field_model", (b0 & 8u) ? FSW_C(1.0) : FSW_C(0.0)) == FSW_OK);
    FUZZ_CHECK(fsw_cycle_config_set(&cfg, "dt_s", (fsw_real_t)period_ms / FSW_C(1000.0)) == FSW_OK);
    for (i = 0u; i < n_set; ++i) {
        uint32_t nk = 0u;
        const char *key;
        fsw_real_t v, got;
        fsw_status_t st;
        while (fsw_cycle_config_key(nk) != NULL) {
            nk++;
        }
        key = fsw_cycle_config_key(fuzz_u8(&r) % nk);
        v = fuzz_real_near(&r, 1.0, 1e3);
        st = fsw_cycle_config_set(&cfg, key, v);
        /* set and its explanation agree */
        FUZZ_CHECK((st == FSW_OK) == (fsw_cycle_config_error(key, v) == NULL));
        FUZZ_CHECK(fsw_cycle_config_get(&cfg, key, &got) == FSW_OK && fuzz_finite(got));
    }
    init_ok = fsw_cycle_init(&s, &cfg) == FSW_OK;
    t = fuzz_u64(&r) >> (fuzz_u8(&r) % 64u);
    for (k = 0u; k < MAX_CYCLES && fuzz_left(&r) > 0u; ++k) {
        fsw_cycle_in_t in;
        fsw_cycle_out_t o;
        fsw_status_t st;
        const uint8_t fl = fuzz_u8(&r);
        const double sp = (fl & 16u) ? 1e-3 : 1.0;    /* plausible: small deviations */
        memset(&in, 0, sizeof in);
        t = next_time(&r, t, period_ms);
        in.t_ms = t;
        in.mag_new = (fl & 1u) != 0u;
        in.gnss_new = (fl & 2u) != 0u;
        in.rel_new = (fl & 4u) != 0u;
        in.att_new = (fl & 8u) != 0u;
        in.mag_body_T = fuzz_vec_near(&r, 2e-5, -1e-5, 2.5e-5, 3e-5 * sp);
        in.r_eci_m = fuzz_vec_near(&r, 6.711e6, 0.0, 0.0, 1e6 * sp);
        in.v_eci_m_s = fuzz_vec_near(&r, 0.0, 4790.0, 6037.0, 1e3 * sp);
        in.rel_pos_m = fuzz_vec_near(&r, 100.0, 0.0, 1.0, 1e3 * sp);
        in.rel_vel_m_s = fuzz_vec_near(&r, 0.001, 0.0, 0.0, 1.0 * sp);
        in.q_body_orb.x = fuzz_real_near(&r, 0.0, 0.5);
        in.q_body_orb.y = fuzz_real_near(&r, 0.0, 0.5);
        in.q_body_orb.z = fuzz_real_near(&r, 0.0, 0.5);
        in.q_body_orb.w = fuzz_real_near(&r, 0.7, 0.3);
        in.rate_body_orb_rad_s = fuzz_vec_near(&r, 0.0, 0.0, 0.0, 0.05);
        st = fsw_cycle_step(&s, &in, &o);
        FUZZ_CHECK(st == (init_ok ? FSW_OK : FSW_ERR_CONFIG));
        check(&s, &o, init_ok);
    }
    return 0;
}
