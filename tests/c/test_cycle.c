/* fsw_cycle: configuration by name, composition of the modules, input ages
 * and staleness, fallbacks, the EKF hook, and "no input produces a
 * non-finite output" (random garbage for many cycles). */
#include "fsw_test.h"
#include <stdlib.h>
#include "fsw_cycle.h"
#include "fsw_guidance.h"
#include "fsw_libm.h"
#include "fsw_hw.h"

static fsw_cycle_in_t quiet_in(double t_s)
{
    fsw_cycle_in_t in;
    memset(&in, 0, sizeof in);
    in.t_ms = test_ms(t_s);
    in.q_body_orb = fsw_quat_identity();
    return in;
}

/* A nominal sample set: field ~30 uT, LEO orbit, a relative state. */
static fsw_cycle_in_t nominal_in(double t_s, const fsw_vec3_t *b_body_T, const fsw_quat_t *q, const fsw_vec3_t *rate)
{
    fsw_cycle_in_t in = quiet_in(t_s);
    in.mag_new = true;
    in.mag_body_T = *b_body_T;
    in.gnss_new = true;
    in.r_eci_m = test_vec(6.711e6, 0.0, 0.0);
    in.v_eci_m_s = test_vec(0.0, 7707.0, 0.0);
    in.rel_new = true;
    in.rel_pos_m = test_vec(100.0, 0.0, 1.0);
    in.rel_vel_m_s = test_vec(0.001, 0.0, 0.0);
    in.att_new = true;
    in.q_body_orb = *q;
    in.rate_body_orb_rad_s = *rate;
    return in;
}

static void assert_out_sane(const fsw_cycle_out_t *o, double m_max)
{
    int i;
    assert_true(test_vec_finite(&o->dipole_Am2));
    for (i = 0; i < 3; ++i) {
        assert_true(fabs((double)o->dipole_Am2.v[i]) <= m_max * (1.0 + 2 * FSW_TEST_EPS));
    }
    assert_true(o->mode <= (uint8_t)FSW_MODE_FORMATION);
    assert_true(test_quat_finite(&o->q_target_orb));
    assert_true(test_quat_finite(&o->q_est_orb));
    assert_true(test_vec_finite(&o->rate_est_rad_s));
    assert_true(isfinite((double)o->alpha_req_rad) && o->alpha_req_rad >= 0.0 && o->alpha_req_rad <= 1.5708);
    assert_true(isfinite((double)o->alpha_est_rad));
    assert_true(isfinite((double)o->c1_m));
    assert_true(isfinite((double)o->u_req_m_s2));
    assert_true(isfinite((double)o->ekf_sigma_att_rad));
}

static fsw_cycle_state_t make(uint8_t node)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    assert_int_equal(fsw_cycle_config_default(&cfg, node), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    return s;
}

static void test_defaults_init(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    assert_int_equal(fsw_cycle_config_default(&cfg, 1u), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_int_equal(fsw_cycle_config_default(&cfg, 2u), FSW_OK);
    assert_int_equal(cfg.guid.sat_index, 2);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    /* a third satellite exists only in a swarm: its node needs the slot guidance */
    assert_int_equal(fsw_cycle_config_default(&cfg, 3u), FSW_OK);
    assert_int_equal(cfg.guid.sat_index, 2);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "slot_mode", FSW_C(1.0)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_int_equal(fsw_cycle_config_default(&cfg, 254u), FSW_OK);
    assert_int_equal(fsw_cycle_config_default(&cfg, 255u), FSW_ERR_CONFIG);
    assert_int_equal(cfg.node_id, 1);
    assert_int_equal(fsw_cycle_config_default(&cfg, 0u), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_default(NULL, 1u), FSW_ERR_NULL);
}

/* The registry is the modules' own tables: every row of each module's table
 * is a cycle key with the same range, and a value set by key lands in that
 * module's config at the row's offset; fsw_cycle_derive changes nothing on a
 * config that config_default or config_set built. */
static void test_module_tables_compose(void **st)
{
    struct group { fsw_param_table_t t; size_t offset, size; };
    fsw_cycle_config_t cfg, d;
    const struct group g[] = {
        {fsw_magfilter_params, offsetof(fsw_cycle_config_t, mag), sizeof(fsw_magfilter_config_t)},
        {fsw_bdot_params, offsetof(fsw_cycle_config_t, bdot), sizeof(fsw_bdot_config_t)},
        {fsw_pd_params, offsetof(fsw_cycle_config_t, pd), sizeof(fsw_pd_config_t)},
        {fsw_guid_params, offsetof(fsw_cycle_config_t, guid), sizeof(fsw_guid_config_t)},
        {fsw_modes_params, offsetof(fsw_cycle_config_t, modes), sizeof(fsw_modes_config_t)},
        {fsw_ekf_params, offsetof(fsw_cycle_config_t, ekf), sizeof(fsw_ekf_config_t)},
        {fsw_igrf_params, offsetof(fsw_cycle_config_t, igrf), sizeof(fsw_igrf_config_t)},
        {fsw_slots_params, offsetof(fsw_cycle_config_t, slots), sizeof(fsw_slots_config_t)},
        {fsw_density_params, offsetof(fsw_cycle_config_t, rho), sizeof(fsw_density_config_t)}};
    uint32_t i, n_keys = 0u, n_rows = 0u;
    size_t k;
    (void)st;
    while (fsw_cycle_config_key(n_keys) != NULL) {
        ++n_keys;
    }
    for (k = 0; k < sizeof g / sizeof g[0]; ++k) {
        assert_true(g[k].t.n > 0u);
        for (i = 0u; i < g[k].t.n; ++i) {
            const fsw_param_t *p = &g[k].t.rows[i];
            fsw_real_t lo, hi, v;
            const size_t bytes = (p->type == (uint8_t)FSW_PARAM_U8) ? 1u
                                 : (p->type == (uint8_t)FSW_PARAM_U16) ? 2u
                                 : (p->type == (uint8_t)FSW_PARAM_U32) ? 4u : sizeof(fsw_real_t);
            assert_true(p->offset + bytes <= g[k].size);
            assert_int_equal(fsw_cycle_config_range(p->key, &lo, &hi), FSW_OK);
            assert_true(lo == p->lo && hi == p->hi);
            (void)fsw_cycle_config_default(&cfg, 1u);
            assert_int_equal(fsw_cycle_config_set(&cfg, p->key, p->hi), FSW_OK);
            assert_int_equal(fsw_param_read(p, (const unsigned char *)&cfg + g[k].offset, &v), FSW_OK);
            assert_true(v == p->hi);
            d = cfg;
            assert_int_equal(fsw_cycle_derive(&d), FSW_OK);
            assert_memory_equal(&d, &cfg, sizeof cfg);
        }
        n_rows += g[k].t.n;
    }
    /* the rest are the cycle's own keys (node_id .. field_model) */
    assert_true(n_keys > n_rows);
    assert_int_equal(n_keys - n_rows, 25);
    (void)fsw_cycle_config_default(&cfg, 2u);
    d = cfg;
    assert_int_equal(fsw_cycle_derive(&d), FSW_OK);
    assert_memory_equal(&d, &cfg, sizeof cfg);
    assert_int_equal(fsw_cycle_derive(NULL), FSW_ERR_NULL);
}

static void test_config_keys(void **st)
{
    /* keys the SIL and the docs rely on by name */
    static const char *const required[] = {
        "node_id", "dt_s", "att_source", "m_max_Am2", "bdot_gain", "pd_k_w", "pd_k_a", "guid_dT_s",
        "guid_rho_kg_m3", "guid_Ca", "guid_dS_m2", "guid_mass_kg", "guid_alloc", "earth_rot_angle0_rad",
        "mag_tau_s", "mag_b_min_T", "mag_b_max_T", "mag_age_max_cycles", "att_age_max_cycles",
        "mode_rate_acq_enter_rad_s", "mode_err_form_enter_rad",
    };
    fsw_cycle_config_t cfg, before;
    fsw_real_t v;
    uint32_t i, j, n = 0;
    size_t r;
    (void)fsw_cycle_config_default(&cfg, 1u);
    for (r = 0; r < sizeof required / sizeof required[0]; ++r) {
        assert_int_equal(fsw_cycle_config_get(&cfg, required[r], &v), FSW_OK);
    }
    /* every key: unique, readable, its default writable back, and every
     * bad value refused with cfg unchanged */
    while (fsw_cycle_config_key(n) != NULL) {
        ++n;
    }
    assert_true(n >= 50);
    for (i = 0; i < n; ++i) {
        const char *k = fsw_cycle_config_key(i);
        for (j = i + 1; j < n; ++j) {
            assert_true(strcmp(k, fsw_cycle_config_key(j)) != 0);
        }
        assert_int_equal(fsw_cycle_config_get(&cfg, k, &v), FSW_OK);
        before = cfg;
        assert_int_equal(fsw_cycle_config_set(&cfg, k, v), FSW_OK);
        assert_memory_equal(&before, &cfg, sizeof cfg);
        assert_int_equal(fsw_cycle_config_set(&cfg, k, (fsw_real_t)test_nan()), FSW_ERR_CONFIG);
        assert_int_equal(fsw_cycle_config_set(&cfg, k, (fsw_real_t)test_inf()), FSW_ERR_CONFIG);
        assert_int_equal(fsw_cycle_config_set(&cfg, k, -(fsw_real_t)test_inf()), FSW_ERR_CONFIG);
        assert_int_equal(fsw_cycle_config_set(&cfg, k, FSW_C(1e30)), FSW_ERR_CONFIG);
        assert_memory_equal(&before, &cfg, sizeof cfg);
    }
    assert_null(fsw_cycle_config_key(n));
    if (getenv("FSW_CYCLE_PRINT_DEFAULTS") != NULL) {
        /* the defaults table of docs/fsw-cycle.md, as a --config file; the
         * struct sizes of its text as comment lines (scripts/docs/check.py) */
        print_message("# sizeof fsw_cycle_config_t = %u, fsw_cycle_state_t = %u, fsw_ekf_state_t = %u (%s)\n",
                      (unsigned)sizeof(fsw_cycle_config_t), (unsigned)sizeof(fsw_cycle_state_t),
                      (unsigned)sizeof(fsw_ekf_state_t), FSW_TEST_VARIANT);
        for (i = 0; i < n; ++i) {
            (void)fsw_cycle_config_get(&cfg, fsw_cycle_config_key(i), &v);
            print_message("%s = %.9g\n", fsw_cycle_config_key(i), (double)v);
        }
    }
    /* unknown keys and NULLs */
    assert_int_equal(fsw_cycle_config_set(&cfg, "no_such_key", FSW_C(1.0)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "", FSW_C(1.0)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "dt", FSW_C(1.0)), FSW_ERR_CONFIG);   /* prefix of dt_s */
    assert_int_equal(fsw_cycle_config_set(&cfg, "dt_s_", FSW_C(1.0)), FSW_ERR_CONFIG); /* longer */
    assert_int_equal(fsw_cycle_config_set(&cfg, "DT_S", FSW_C(1.0)), FSW_ERR_CONFIG);  /* case matters */
    assert_int_equal(fsw_cycle_config_get(&cfg, "no_such_key", &v), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(NULL, "dt_s", FSW_C(1.0)), FSW_ERR_NULL);
    assert_int_equal(fsw_cycle_config_set(&cfg, NULL, FSW_C(1.0)), FSW_ERR_NULL);
    assert_int_equal(fsw_cycle_config_get(&cfg, "dt_s", NULL), FSW_ERR_NULL);
    /* integer keys refuse fractions and out-of-range values */
    assert_int_equal(fsw_cycle_config_set(&cfg, "node_id", FSW_C(1.5)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "node_id", FSW_C(255.0)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "node_id", FSW_C(254.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "slot_mode", FSW_C(2.0)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "slot_auth_frac", FSW_C(0.0)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "guid_alloc", FSW_C(3.0)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "mag_age_max_cycles", FSW_C(0.0)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "guid_alloc", FSW_C(2.0)), FSW_OK);
    assert_int_equal(cfg.guid.alloc, 2);
    /* derived values follow their key */
    assert_int_equal(fsw_cycle_config_set(&cfg, "node_id", FSW_C(2.0)), FSW_OK);
    assert_int_equal(cfg.guid.sat_index, 2);
    assert_int_equal(fsw_cycle_config_set(&cfg, "m_max_Am2", FSW_C(0.2)), FSW_OK);
    assert_true(cfg.bdot.m_max_Am2 == FSW_C(0.2) && cfg.pd.m_max_Am2 == FSW_C(0.2));
    assert_int_equal(fsw_cycle_config_set(&cfg, "mag_scale_xy", FSW_C(0.01)), FSW_OK);
    assert_true(cfg.mag.scale.m[0][1] == FSW_C(0.01));
    assert_int_equal(fsw_cycle_config_set(&cfg, "mag_bias_z_T", FSW_C(2e-6)), FSW_OK);
    assert_true(cfg.mag.bias_T.v[2] == FSW_C(2e-6));
}

static void test_init_checks_cross_rules(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    (void)fsw_cycle_config_default(&cfg, 1u);
    /* each key is in range but together they are inconsistent: init refuses */
    assert_int_equal(fsw_cycle_config_set(&cfg, "mag_b_min_T", FSW_C(90e-6)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "mode_rate_acq_enter_rad_s", FSW_C(0.1)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "gnss_r_min_m", FSW_C(9e6)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    /* the EKF predicts one period per cycle: a period beyond its longest step is refused */
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "dt_s", FSW_C(20.0)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);                  /* truth source: fine */
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", FSW_C(1.0)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    /* dt_s must be a whole number of ms, also in a struct filled by hand */
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "dt_s", FSW_C(0.0105)), FSW_ERR_CONFIG);
    assert_true(cfg.dt_s == FSW_C(1.0));
    cfg.dt_s = FSW_C(0.0105);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    /* a struct filled by hand with an out-of-range value */
    (void)fsw_cycle_config_default(&cfg, 1u);
    cfg.dt_s = (fsw_real_t)test_nan();
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    /* ... and a refused init leaves a state that only commands zero */
    {
        fsw_cycle_out_t o;
        const fsw_cycle_in_t in = quiet_in(0.0);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_ERR_CONFIG);
        assert_int_equal(o.mode, FSW_MODE_SAFE);
        assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    }
}

/* The roll about the long axis is for the magnetometer-only filter: the cycle's
 * motion reference (given to the PD, B-dot and the modes) is it only with the
 * EKF source, and a step reports it. */
static void test_roll_only_with_the_ekf_source(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    fsw_cycle_out_t o;
    fsw_vec3_t ref;
    fsw_real_t v;
    const fsw_cycle_in_t in = quiet_in(0.0);
    (void)st;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_get(&cfg, "ekf_roll_rate_rad_s", &v), FSW_OK);
    assert_close(v, 1.5 * 3.14159265358979323846 / 180.0, 1e-6);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_true(cfg.att_source == (uint8_t)FSW_ATT_SOURCE_TRUTH);
    ref = fsw_cycle_motion_ref(&s.cfg);
    assert_vec_close(ref, test_vec(0, 0, 0), 0.0);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_vec_close(o.rate_ref_rad_s, test_vec(0, 0, 0), 0.0);
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", FSW_C(1.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "ekf_roll_rate_rad_s", FSW_C(-0.02)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    ref = fsw_cycle_motion_ref(&s.cfg);
    assert_true(ref.v[0] == FSW_C(0.0) && ref.v[1] == FSW_C(0.0) && ref.v[2] == FSW_C(-0.02));
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(memcmp(&o.rate_ref_rad_s, &ref, sizeof ref) == 0);
    /* beyond the key's range (0.05 rad/s): refused, config unchanged */
    assert_int_equal(fsw_cycle_config_set(&cfg, "ekf_roll_rate_rad_s", FSW_C(0.06)), FSW_ERR_CONFIG);
    assert_true(cfg.ekf_roll_rate_rad_s == FSW_C(-0.02));
}

/* ekf_roll_alpha_min_rad: the controller flies rest instead of the roll only in
 * FORMATION with a target alpha below the key (0, the default: never); the
 * other modes, the threshold itself, a NaN alpha and the truth source keep the
 * motion reference. */
static fsw_vec3_t roll_ref_of(const fsw_cycle_config_t *cfg, uint8_t mode, fsw_real_t alpha)
{
    fsw_vec3_t r = fsw_cycle_motion_ref(cfg);
    fsw_cycle_roll_ref(cfg, mode, alpha, &r);
    return r;
}

static void test_roll_off_near_alpha_zero(void **st)
{
    fsw_cycle_config_t cfg;
    const fsw_real_t a0 = FSW_C(0.1745);
    fsw_vec3_t r;
    uint8_t m;
    (void)st;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", FSW_C(1.0)), FSW_OK);
    assert_true(cfg.ekf_roll_alpha_min_rad == FSW_C(0.0));
    r = roll_ref_of(&cfg, (uint8_t)FSW_MODE_FORMATION, FSW_C(0.0));
    assert_true(r.v[2] == cfg.ekf_roll_rate_rad_s);
    assert_int_equal(fsw_cycle_config_set(&cfg, "ekf_roll_alpha_min_rad", a0), FSW_OK);
    r = roll_ref_of(&cfg, (uint8_t)FSW_MODE_FORMATION, FSW_C(0.17));
    assert_vec_close(r, test_vec(0, 0, 0), 0.0);
    r = roll_ref_of(&cfg, (uint8_t)FSW_MODE_FORMATION, a0);
    assert_true(r.v[2] == cfg.ekf_roll_rate_rad_s);
    r = roll_ref_of(&cfg, (uint8_t)FSW_MODE_FORMATION, (fsw_real_t)NAN);
    assert_true(r.v[2] == cfg.ekf_roll_rate_rad_s);
    for (m = 0u; m < (uint8_t)FSW_MODE_FORMATION; ++m) {
        r = roll_ref_of(&cfg, m, FSW_C(0.0));
        assert_true(r.v[0] == FSW_C(0.0) && r.v[1] == FSW_C(0.0) && r.v[2] == cfg.ekf_roll_rate_rad_s);
    }
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", FSW_C(0.0)), FSW_OK);
    r = roll_ref_of(&cfg, (uint8_t)FSW_MODE_ACQUIRE, FSW_C(0.0));
    assert_vec_close(r, test_vec(0, 0, 0), 0.0);
    /* NULL: nothing written, nothing read */
    r = test_vec(1, 2, 3);
    fsw_cycle_roll_ref(NULL, (uint8_t)FSW_MODE_FORMATION, FSW_C(0.0), &r);
    assert_vec_close(r, test_vec(1, 2, 3), 0.0);
    fsw_cycle_roll_ref(&cfg, (uint8_t)FSW_MODE_FORMATION, FSW_C(0.0), NULL);
    /* beyond the key's range (0 .. pi/2): refused, config unchanged */
    assert_int_equal(fsw_cycle_config_set(&cfg, "ekf_roll_alpha_min_rad", FSW_C(-0.1)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "ekf_roll_alpha_min_rad", FSW_C(1.6)), FSW_ERR_CONFIG);
    assert_true(cfg.ekf_roll_alpha_min_rad == a0);
}

/* ekf_aero_by_area hands the guidance's box faces to the EKF's aerodynamic
 * state (x: side2, y: side, z: end); off, or without faces, the EKF has none. */
static void test_ekf_aero_faces_from_the_box(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    (void)st;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "guid_area_end_m2", FSW_C(0.01)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "guid_area_side_m2", FSW_C(0.034)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "guid_area_side2_m2", FSW_C(0.02)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_vec_close(s.cfg.ekf.aero_face_m2, test_vec(0, 0, 0), 0.0);
    assert_int_equal(fsw_cycle_config_set(&cfg, "ekf_aero_by_area", FSW_C(1.0)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_true(s.cfg.ekf.aero_face_m2.v[0] == FSW_C(0.02) && s.cfg.ekf.aero_face_m2.v[1] == FSW_C(0.034) &&
                s.cfg.ekf.aero_face_m2.v[2] == FSW_C(0.01));
    assert_int_equal(fsw_cycle_config_set(&cfg, "guid_area_end_m2", FSW_C(0.0)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_vec_close(s.cfg.ekf.aero_face_m2, test_vec(0, 0, 0), 0.0);
    assert_int_equal(fsw_cycle_config_set(&cfg, "ekf_aero_by_area", FSW_C(2.0)), FSW_ERR_CONFIG);
}

static void test_density_proxy_to_the_ekf(void **st)
{
    /* rho_proxy = 1 with the EKF source: from the first cycle with an orbit the filter holds the
     * proxy at the carried orbit (one GNSS fix, then propagated), refreshed every 10 s of mission
     * time and kept in between; dated by igrf_epoch_day and the mission time. Off (the default),
     * or with the truth source, the factor stays 1. The proxy's values are test_density's. */
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t *s = malloc(sizeof *s);
    const fsw_vec3_t b = test_vec(10e-6, 20e-6, -30e-6), rate = test_vec(0, 0, 0);
    const fsw_quat_t q = fsw_quat_identity();
    int k, pass;
    (void)st;
    assert_non_null(s);
    for (pass = 0; pass < 3; ++pass) {
        fsw_real_t f_last = FSW_C(0.0);
        (void)fsw_cycle_config_default(&cfg, 1u);
        assert_int_equal(fsw_cycle_config_set(&cfg, "att_source",
                                              pass == 2 ? (fsw_real_t)FSW_ATT_SOURCE_TRUTH
                                                        : (fsw_real_t)FSW_ATT_SOURCE_EKF), FSW_OK);
        assert_int_equal(fsw_cycle_config_set(&cfg, "igrf_epoch_day", FSW_C(900.0)), FSW_OK);
        if (pass != 1) {
            assert_int_equal(fsw_cycle_config_set(&cfg, "rho_proxy", FSW_C(1.0)), FSW_OK);
        }
        assert_int_equal(fsw_cycle_init(s, &cfg), FSW_OK);
        for (k = 0; k < 25; ++k) {
            fsw_cycle_in_t in = nominal_in(1000.0 + (double)k, &b, &q, &rate);
            fsw_cycle_out_t o;
            in.gnss_new = k == 0;
            in.att_new = false;
            assert_int_equal(fsw_cycle_step(s, &in, &o), FSW_OK);
            if (pass != 0) {
                assert_true(s->ekf.aero_rho_rel == FSW_C(1.0));
                continue;
            }
            if (k % 10 == 0) {
                fsw_vec3_t ax;
                fsw_real_t f;
                const double days = 9131.5 + 900.0 + (1000.0 + (double)k) / 86400.0;
                assert_int_equal(fsw_density_bulge_axis(&s->cfg.rho, (fsw_real_t)days, &ax), FSW_OK);
                assert_int_equal(fsw_density_factor(&s->cfg.rho, &s->r_prop_m, &ax, &f), FSW_OK);
                assert_close(s->ekf.aero_rho_rel / f, 1.0, 1e-5);
                assert_true(s->ekf.aero_rho_rel != f_last); /* the orbit moved 75 km */
                f_last = s->ekf.aero_rho_rel;
            } else {
                assert_true(s->ekf.aero_rho_rel == f_last);
            }
            assert_true((o.faults & (uint32_t)FSW_FAULT_CONFIG) == 0u);
        }
    }
    assert_int_equal(fsw_cycle_config_set(&cfg, "rho_bulge_amp", FSW_C(0.95)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cfg, "rho_scale_height_m", FSW_C(1e3)), FSW_ERR_CONFIG);
    free(s);
}

static void test_detumble_opposes_dbdt(void **st)
{
    fsw_cycle_state_t s = make(1u);
    fsw_cycle_out_t o;
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0.05, 0.0, 0.0); /* tumbling: stays in DETUMBLE */
    int k;
    for (k = 0; k < 20; ++k) {
        const double a = -0.05 * k; /* the field seen by a body turning at +0.05 rad/s about x */
        const fsw_vec3_t b = test_vec(10e-6, 30e-6 * cos(a), 30e-6 * sin(a));
        const fsw_cycle_in_t in = nominal_in((double)k, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_out_sane(&o, 0.3);
        if (k == 0) {
            /* one sample: no dB/dt yet, nothing safe to command */
            assert_int_equal(o.mode, FSW_MODE_SAFE);
            assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
        } else {
            /* dB/dt = -w x B = 1.5e-6 (0, sin a, -cos a) ... opposed by the dipole */
            const fsw_vec3_t dbdt = test_vec(0.0, sin(a), -cos(a));
            assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
            assert_true(test_vdot(&o.dipole_Am2, &dbdt) < 0.0);
        }
    }
}

/* B-dot driven hard (gain 1e9, a field turning at 0.05 rad/s) for n cycles:
 * the largest |dipole| component seen and the OR of the faults. */
static double bdot_hard(fsw_cycle_state_t *s, int k0, int n, uint32_t *faults)
{
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0.05, 0.0, 0.0);
    fsw_cycle_out_t o;
    double worst = 0.0;
    int k, i;
    *faults = 0u;
    for (k = k0; k < k0 + n; ++k) {
        const double a = -0.05 * k;
        const fsw_vec3_t b = test_vec(10e-6, 30e-6 * cos(a), 30e-6 * sin(a));
        const fsw_cycle_in_t in = nominal_in((double)k, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(s, &in, &o), FSW_OK);
        assert_false(o.faults & FSW_FAULT_TIME);
        assert_true(test_vec_finite(&o.dipole_Am2));
        for (i = 0; i < 3; ++i) {
            worst = fmax(worst, fabs((double)o.dipole_Am2.v[i]));
        }
        *faults |= o.faults;
    }
    return worst;
}

/* The torquer's limit belongs to the hardware port (fsw_hw.h): config may ask
 * for less, never for more, and a command beyond it never leaves the cycle. */
static void test_hard_actuator_limit(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    fsw_real_t lo, hi;
    uint32_t faults;
    double worst;
    const char *why;
    (void)st;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_true(cfg.m_max_Am2 <= FSW_HW_TORQUER_MAX_AM2);
    assert_int_equal(fsw_cycle_config_range("m_max_Am2", &lo, &hi), FSW_OK);
    assert_true(hi == FSW_HW_TORQUER_MAX_AM2 && lo > FSW_C(0.0));
    /* above the hardware: refused, cfg unchanged, with the reason */
    assert_int_equal(fsw_cycle_config_set(&cfg, "m_max_Am2", FSW_C(0.45)), FSW_ERR_CONFIG);
    assert_true(cfg.m_max_Am2 == FSW_C(0.3) && cfg.bdot.m_max_Am2 == FSW_C(0.3));
    why = fsw_cycle_config_error("m_max_Am2", FSW_C(0.45));
    assert_non_null(why);
    assert_non_null(strstr(why, "hard limit"));
    assert_null(fsw_cycle_config_error("m_max_Am2", FSW_HW_TORQUER_MAX_AM2));
    assert_string_equal(fsw_cycle_config_error("m_max_Am2", FSW_C(0.0)), "outside the key's range");
    assert_string_equal(fsw_cycle_config_error("no_such_key", FSW_C(0.0)), "unknown key");
    assert_string_equal(fsw_cycle_config_error("dt_s", FSW_C(0.0105)), "not a whole number of milliseconds");
    assert_string_equal(fsw_cycle_config_error("node_id", FSW_C(1.5)), "not an integer");
    assert_int_equal(fsw_cycle_config_set(&cfg, "m_max_Am2", FSW_HW_TORQUER_MAX_AM2), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "m_max_Am2", FSW_C(0.2)), FSW_OK);
    /* a hand-filled struct above it: init refuses */
    cfg.m_max_Am2 = FSW_C(0.45);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_ERR_CONFIG);
    /* the nominal cycle saturates at m_max (CTRL_SAT) and never reaches the clamp */
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "bdot_gain", FSW_C(1e9)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    worst = bdot_hard(&s, 0, 10, &faults);
    assert_true(worst == (double)FSW_C(0.3));
    assert_true(faults & FSW_FAULT_CTRL_SAT);
    assert_false(faults & FSW_FAULT_ACT_LIMIT);
    /* a corrupted limit in the state (a bit flip of the config copy): the
     * command that gets past it is clamped to the hardware and reported */
    s.cfg.m_max_Am2 = FSW_C(0.45);
    s.bdot.cfg.m_max_Am2 = FSW_C(0.45);
    worst = bdot_hard(&s, 10, 10, &faults);
    assert_true(worst == (double)FSW_HW_TORQUER_MAX_AM2);
    assert_true(faults & FSW_FAULT_ACT_LIMIT);
}

/* Every module status reaches the fault word: a module state that cannot
 * run (here: corrupted, as by a bit flip) is FSW_FAULT_CONFIG, not a silent
 * zero (docs/fsw-cycle.md, "Statuses and faults"). */
static void test_module_status_is_a_fault(void **st)
{
    fsw_cycle_state_t s;
    uint32_t faults;
    (void)st;
    /* B-dot runs in DETUMBLE */
    s = make(1u);
    (void)bdot_hard(&s, 0, 3, &faults);
    assert_false(faults & FSW_FAULT_CONFIG);
    s.bdot.magic = 0u;
    (void)bdot_hard(&s, 3, 3, &faults);
    assert_true(faults & FSW_FAULT_CONFIG);
    /* the guidance and the mode manager run every cycle */
    s = make(1u);
    s.guid.magic = 0u;
    (void)bdot_hard(&s, 0, 3, &faults);
    assert_true(faults & FSW_FAULT_CONFIG);
    s = make(1u);
    s.modes.magic = 0u;
    (void)bdot_hard(&s, 0, 3, &faults);
    assert_true(faults & FSW_FAULT_CONFIG);
}

static void test_staleness_and_ages(void **st)
{
    fsw_cycle_state_t s = make(1u);
    fsw_cycle_out_t o;
    const fsw_quat_t q = fsw_target_quat((fsw_real_t)(0.5 * TEST_PI));
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    fsw_cycle_in_t in;
    int k;
    /* nothing ever arrived: every input stale, SAFE */
    in = quiet_in(0.0);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    assert_true(o.faults & FSW_FAULT_MAG_STALE);
    assert_true(o.faults & FSW_FAULT_ATT_STALE);
    assert_true(o.faults & FSW_FAULT_GNSS_STALE);
    assert_true(o.faults & FSW_FAULT_REL_STALE);
    assert_out_sane(&o, 0.3);
    /* everything valid */
    for (k = 1; k < 5; ++k) {
        in = nominal_in((double)k, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    }
    assert_int_equal(o.faults & (FSW_FAULT_MAG_STALE | FSW_FAULT_ATT_STALE | FSW_FAULT_GNSS_STALE | FSW_FAULT_REL_STALE), 0);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* the magnetometer stops: held for mag_age_max_cycles (5), then stale -> SAFE */
    for (k = 5; k < 10; ++k) {
        in = nominal_in((double)k, &b, &q, &rate);
        in.mag_new = false;
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_false(o.faults & FSW_FAULT_MAG_STALE);
    }
    in = nominal_in(10.0, &b, &q, &rate);
    in.mag_new = false;
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_MAG_STALE);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    /* back: first sample re-seeds (no dB/dt), second gives B-dot again */
    in = nominal_in(11.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    in = nominal_in(12.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* a rejected magnetometer sample: that cycle is SAFE with MAG_INVALID */
    in = nominal_in(13.0, &b, &q, &rate);
    in.mag_body_T.v[1] = (fsw_real_t)test_nan();
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_MAG_INVALID);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    /* invalid GNSS / relative state are flagged and do not reset the age of the last good one */
    in = nominal_in(14.0, &b, &q, &rate);
    in.r_eci_m = test_vec(1.0, 0, 0);
    in.rel_pos_m = test_vec(1e9, 0, 0);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_GNSS_INVALID);
    assert_true(o.faults & FSW_FAULT_REL_INVALID);
    assert_false(o.faults & FSW_FAULT_GNSS_STALE);
    assert_out_sane(&o, 0.3);
}

static void test_attitude_hold_propagates(void **st)
{
    /* Between attitude frames the attitude in use is propagated with the
     * last rate: after n missing frames it equals dq(Omega n dt) (x) q. */
    fsw_cycle_state_t s = make(1u);
    fsw_cycle_out_t o;
    const fsw_quat_t q0 = fsw_target_quat(FSW_C(1.2));
    const fsw_vec3_t rate = test_vec(0.0, 0.002, 0.001);
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    fsw_cycle_in_t in = nominal_in(0.0, &b, &q0, &rate);
    int k;
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    for (k = 1; k <= 3; ++k) {
        in = nominal_in((double)k, &b, &q0, &rate);
        in.att_new = false;
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_false(o.faults & (FSW_FAULT_ATT_STALE | FSW_FAULT_ATT_INVALID));
    }
    {
        fsw_vec3_t n;
        fsw_quat_t dq, expect;
        (void)fsw_vec3_normalize(&rate, &n);
        dq = fsw_quat_from_axis_angle(&n, (fsw_real_t)(3.0 * test_vnorm(&rate)));
        expect = fsw_quat_mul(&dq, &q0);
        assert_quat_same_rotation(o.q_est_orb, expect, 32 * FSW_TEST_EPS);
        assert_vec_close(o.rate_est_rad_s, rate, 0.0);
    }
    /* an implausible frame is refused: non-unit quaternion, huge rate */
    in = nominal_in(4.0, &b, &q0, &rate);
    in.q_body_orb.w *= FSW_C(1.5);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_ATT_INVALID);
    in = nominal_in(5.0, &b, &q0, &rate);
    in.rate_body_orb_rad_s = test_vec(2.0, 0, 0);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_ATT_INVALID);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE); /* B-dot while the attitude is refused */
    /* frames stop: stale after att_age_max_cycles (5) */
    for (k = 6; k < 12; ++k) {
        in = nominal_in((double)k, &b, &q0, &rate);
        in.att_new = false;
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    }
    assert_true(o.faults & FSW_FAULT_ATT_STALE);
}

static void test_mode_progression_truth_attitude(void **st)
{
    /* Body at the ACQUIRE target with low rate: DETUMBLE for the 60 s dwell,
     * then ACQUIRE (PD, target alpha 90), then FORMATION after 120 s within
     * 15 deg. The PD dipole is perpendicular to B. */
    fsw_cycle_state_t s = make(1u);
    fsw_cycle_out_t o;
    const fsw_quat_t q = fsw_target_quat((fsw_real_t)(0.5 * TEST_PI));
    const fsw_vec3_t rate = test_vec(1e-4, 0, 0);
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    int k, t_acq = -1, t_form = -1;
    for (k = 0; k < 400; ++k) {
        const fsw_cycle_in_t in = nominal_in((double)k, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_out_sane(&o, 0.3);
        if (o.mode == FSW_MODE_ACQUIRE && t_acq < 0) {
            t_acq = k;
        }
        if (o.mode == FSW_MODE_FORMATION && t_form < 0) {
            t_form = k;
        }
        if (o.mode == FSW_MODE_ACQUIRE || o.mode == FSW_MODE_FORMATION) {
            assert_close(test_vdot(&o.dipole_Am2, &b), 0.0, 1e-3 * test_vnorm(&o.dipole_Am2) * test_vnorm(&b) + 1e-30);
        }
    }
    print_message("ACQUIRE at cycle %d, FORMATION at cycle %d\n", t_acq, t_form);
    /* first cycle has no dB/dt (SAFE), the dwell counts from cycle 0 with 1 s steps */
    assert_true(t_acq >= 59 && t_acq <= 61);
    assert_true(t_form >= t_acq + 119 && t_form <= t_acq + 121);
    /* in FORMATION the target is the guidance angle: C1 = 2 m -> u < 0 ->
     * satellite 1 drags less under max-drag (alpha below 90) */
    assert_true(o.c1_m > 0.0);
    assert_true(o.u_req_m_s2 < 0.0);
    assert_true(o.alpha_req_rad < 1.5707);
    {
        fsw_real_t a_est;
        assert_true(fsw_target_alpha_of_attitude(&o.q_est_orb, &a_est));
        assert_close(o.alpha_est_rad, a_est, 0.0);
    }
}

static void test_pair_of_nodes_agrees(void **st)
{
    /* Same inputs to node 1 and 2 in FORMATION: their alphas realise u through (1). */
    fsw_cycle_state_t s1 = make(1u), s2 = make(2u);
    fsw_cycle_out_t o1, o2;
    const fsw_quat_t q = fsw_target_quat((fsw_real_t)(0.5 * TEST_PI));
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    fsw_guid_config_t gc;
    fsw_real_t w, v;
    int k;
    for (k = 0; k < 200; ++k) {
        const fsw_cycle_in_t in = nominal_in((double)k, &b, &q, &rate);
        (void)fsw_cycle_step(&s1, &in, &o1);
        (void)fsw_cycle_step(&s2, &in, &o2);
    }
    assert_int_equal(o1.mode, FSW_MODE_FORMATION);
    assert_int_equal(o2.mode, FSW_MODE_FORMATION);
    assert_close(o1.u_req_m_s2, o2.u_req_m_s2, 0.0);
    (void)fsw_guid_config_default(&gc, 1u);
    (void)fsw_guid_orbit_rates(FSW_C(6.711e6), &w, &v);
    {
        const double umax = fsw_guid_u_max(&gc, v);
        const double realised = -umax * (sin((double)o2.alpha_req_rad) - sin((double)o1.alpha_req_rad));
        assert_close(realised, o1.u_req_m_s2, 16 * FSW_TEST_EPS * umax);
    }
}

static void test_ekf_needs_convergence_before_attitude(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    fsw_cycle_out_t o;
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    int k;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", FSW_C(1.0)), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    for (k = 0; k < 400; ++k) {
        const double a = 0.01 * k;
        const fsw_vec3_t b = test_vec(10e-6, 30e-6 * cos(a), 30e-6 * sin(a));
        const fsw_cycle_in_t in = nominal_in((double)k, &b, &q, &rate); /* truth frames are ignored */
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_true(o.faults & FSW_FAULT_ATT_INVALID);
        assert_true(o.mode == FSW_MODE_DETUMBLE || o.mode == FSW_MODE_SAFE);
        assert_out_sane(&o, 0.3);
    }
}

/* The EKF path end to end through the cycle: a slowly tumbling satellite
 * (the independent test plant: Euler (7), gravity gradient (13)) on an
 * inclined circular orbit, the magnetometer reading the onboard model field
 * rotated into the true body axes. The torquers are silenced (zero gains).
 * From gap_from_s on, every 600 s the cycle misses gap_periods ticks (lost
 * TICK frames) while the plant flies on; the tick after each gap is accepted
 * as a forward jump. Returns the first usable second, and the final and the
 * worst post-gap attitude error. */
typedef struct {
    int first_usable;
    double err_deg, worst_after_gap_deg;
    int n_gaps, n_after_gap;
} ekf_run_t;

typedef enum { FIELD_DIPOLE, FIELD_IGRF } field_kind_t;

static ekf_run_t ekf_cycle_run_fields(int gap_from_s, int gap_periods, field_kind_t truth, field_kind_t onboard)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    fsw_cycle_out_t o;
    test_plant_t p;
    const double r = 6.711e6, n = sqrt(TEST_MU_M3_S2 / (r * r * r)), inc = 0.9006;
    const double zero[3] = {0.0, 0.0, 0.0};
    const double d2r = 0.017453292519943295;
    ekf_run_t res = {-1, 180.0, 0.0, 0, 0};
    int i, k, skip = 0;
    memset(&p, 0, sizeof p);
    p.J[0] = 1.2e-2; p.J[1] = 1.1e-2; p.J[2] = 0.5e-2;
    p.w0 = n; p.wu = n; p.incl = inc; p.b0_T = 1.0; p.gg_scale = 1.0;
    for (i = 0; i < 3; ++i) { p.A[i][i] = 1.0; }
    p.w[0] = 0.4 * d2r; p.w[1] = -0.3 * d2r + n; p.w[2] = 0.5 * d2r;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", FSW_C(1.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "bdot_gain", FSW_C(0.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "pd_k_w", FSW_C(0.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "pd_k_a", FSW_C(0.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "field_model", (fsw_real_t)onboard), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    for (k = 0; k < 7200; ++k) {
        const double t = (double)k, c = cos(n * t), sn = sin(n * t);
        fsw_cycle_in_t in = quiet_in(t);
        fsw_orbit_frame_t orb;
        fsw_vec3_t b_orb;
        double bo[3], bb[3];
        fsw_quat_t q_true;
        const bool after_gap = skip == 0 && res.n_gaps > 0 && k == gap_from_s + 600 * (res.n_gaps - 1) + gap_periods;
        if (gap_periods > 0 && k >= gap_from_s && (k - gap_from_s) % 600 == 0) {
            skip = gap_periods;
            res.n_gaps++;
        }
        if (skip > 0) {
            --skip;
            tp_advance(&p, zero, zero, 1.0, 0.25);
            continue;
        }
        in.gnss_new = true;
        in.r_eci_m = test_vec(r * c, r * sn * cos(inc), r * sn * sin(inc));
        in.v_eci_m_s = test_vec(-r * n * sn, r * n * c * cos(inc), r * n * c * sin(inc));
        assert_int_equal(fsw_orbit_frame(&in.r_eci_m, &in.v_eci_m_s, &orb), FSW_OK);
        if (truth == FIELD_IGRF) {
            fsw_vec3_t b_eci;   /* degree 13 at every cycle: the onboard tracker interpolates over 10 s */
            assert_int_equal(fsw_igrf_eci_at(&cfg.igrf, &in.r_eci_m, test_ms(t), &b_eci), FSW_OK);
            b_orb = fsw_mat3_mul_vec(&orb.A_orb_eci, &b_eci);
        } else {
            assert_int_equal(fsw_field_orb(&cfg.field, &orb, test_ms(t), &b_orb), FSW_OK);
        }
        for (i = 0; i < 3; ++i) { bo[i] = (double)b_orb.v[i]; }
        tp_matvec(p.A, bo, bb);
        in.mag_new = true;
        in.mag_body_T = test_vec(bb[0], bb[1], bb[2]);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_out_sane(&o, 0.3);
        assert_false(o.faults & FSW_FAULT_TIME);
        q_true = tp_quat_of(p.A);
        res.err_deg = (double)fsw_quat_angle_between(&o.q_est_orb, &q_true) / d2r;
        if (after_gap) {
            res.n_after_gap++;
            res.worst_after_gap_deg = (res.err_deg > res.worst_after_gap_deg) ? res.err_deg : res.worst_after_gap_deg;
        }
        if (getenv("EKF_CYCLE_TRACE") && k % 300 == 0) {
            print_message("t %d status %d sigma %.2f deg err %.2f deg\n", k, o.ekf_status,
                          (double)o.ekf_sigma_att_rad / d2r, res.err_deg);
        }
        if (!(o.faults & FSW_FAULT_ATT_INVALID) && res.first_usable < 0) {
            res.first_usable = k;
            assert_int_equal(o.ekf_status, FSW_EKF_CONVERGED);
        }
        if (res.first_usable < 0) {
            assert_true(o.mode == FSW_MODE_DETUMBLE || o.mode == FSW_MODE_SAFE);
        }
        tp_advance(&p, zero, zero, 1.0, 0.25);
    }
    return res;
}

static ekf_run_t ekf_cycle_run(int gap_from_s, int gap_periods)
{
    return ekf_cycle_run_fields(gap_from_s, gap_periods, FIELD_DIPOLE, FIELD_DIPOLE);
}

/* field_model = IGRF: the cycle feeds the EKF the IGRF tracker's field. In an
 * IGRF world (degree 13, noise-free) it converges as the dipole path does in
 * a dipole world, the tracker's 10 s interpolation (0.004 deg) being far
 * inside the margin; the dipole model in the same world is off by the field's
 * ~11 deg rms of higher degrees, so the check fails if the selector is not
 * wired (or wired to the wrong model). */
static void test_ekf_with_the_onboard_igrf(void **st)
{
    const ekf_run_t igrf = ekf_cycle_run_fields(0, 0, FIELD_IGRF, FIELD_IGRF);
    const ekf_run_t dip = ekf_cycle_run_fields(0, 0, FIELD_IGRF, FIELD_DIPOLE);
    (void)st;
    print_message("EKF in an IGRF field: onboard IGRF usable after %d s, final error %.3f deg; onboard dipole "
                  "usable after %d s, final error %.3f deg\n", igrf.first_usable, igrf.err_deg, dip.first_usable,
                  dip.err_deg);
    assert_true(igrf.first_usable > 0);
    assert_true(igrf.err_deg < 0.5);
    assert_true(dip.first_usable < 0 || dip.err_deg > 2.0);
}

/* The cycle must hand the EKF the right frame, field, time and dipole for it
 * to converge, and must claim no attitude before the filter has converged. */
static void test_ekf_path_converges_through_cycle(void **st)
{
    const ekf_run_t r = ekf_cycle_run(0, 0);
    (void)st;
    print_message("EKF through the cycle: usable after %d s, final error %.3f deg\n", r.first_usable, r.err_deg);
    assert_true(r.first_usable > 0);
    /* Noise-free field from the onboard model itself: nothing but float
     * rounding and the filter's transients separate estimate and truth (the
     * trace shows 0.00 deg from 900 s on), so 0.5 deg is a wide margin that
     * still fails on any wiring error (wrong frame, time, field or sign). */
    assert_true(r.err_deg < 0.5);
}

/* Lost ticks after convergence: six gaps of 30 periods. The tick after a gap
 * is accepted as a 30 s forward jump, and the filter is carried over the 29 s
 * its last prediction did not cover (torquers off) before it takes the
 * sample. Without that it would take the sample 29 s of tumble (~20 deg at
 * 0.7 deg/s) behind; with it the first estimate after each gap is within the
 * same 0.5 deg as without gaps. */
static void test_ekf_carried_over_lost_ticks(void **st)
{
    const ekf_run_t r = ekf_cycle_run(3600, 30);
    (void)st;
    print_message("EKF over 30 s gaps: worst error after a gap %.4f deg, final %.4f deg (%d gaps)\n",
                  r.worst_after_gap_deg, r.err_deg, r.n_gaps);
    assert_true(r.first_usable > 0 && r.first_usable < 3600);
    assert_int_equal(r.n_gaps, 6);
    assert_int_equal(r.n_after_gap, 6);
    assert_true(r.worst_after_gap_deg < 0.5);
    assert_true(r.err_deg < 0.5);
}

/* The catch-up is bounded: EKF_CATCHUP_MAX_STEPS chunks of the filter's
 * longest step (here 2 s: 20 s). A 15-period jump is carried (the filter keeps
 * its history); a 30-period one is more than it may be carried over in one
 * cycle, so it restarts and re-seeds from this cycle's sample. */
static void test_ekf_catch_up_is_bounded(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    fsw_cycle_out_t o;
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    uint32_t k, before;
    (void)st;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", FSW_C(1.0)), FSW_OK);
    cfg.ekf.dt_max_s = FSW_C(2.0);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_int_equal(s.ekf_step_max_ms, 2000u);
    for (k = 0u; k < 20u; ++k) {
        const double a = 0.01 * k;
        const fsw_vec3_t b = test_vec(10e-6, 30e-6 * cos(a), 30e-6 * sin(a));
        const fsw_cycle_in_t in = nominal_in((double)k, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    }
    /* samples the filter has processed since its init (accepted or gated) */
#define EKF_SEEN(st) ((st).ekf.n_updates + (st).ekf.n_outliers)
    before = EKF_SEEN(s);
    assert_true(before >= 10u);
    {
        const fsw_vec3_t b = test_vec(10e-6, 30e-6, 1e-6);
        fsw_cycle_in_t in = nominal_in(19.0 + 15.0, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_false(o.faults & FSW_FAULT_TIME);
        assert_true(EKF_SEEN(s) > before);                   /* carried: the same filter */
        in = nominal_in(34.0 + 30.0, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_false(o.faults & FSW_FAULT_TIME);
        assert_true(EKF_SEEN(s) <= 1u);                      /* restarted */
        assert_out_sane(&o, 0.3);
    }
}

static void test_bad_time_dead_reckons(void **st)
{
    fsw_cycle_state_t s = make(1u);
    fsw_cycle_out_t o;
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    fsw_cycle_in_t in = nominal_in(10.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    /* a duplicate time (the same tick time twice) is refused: dead-reckoned,
     * TIME raised, and the magnetometer sample is still used (no MAG_INVALID) */
    in = nominal_in(10.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_TIME);
    assert_false(o.faults & (FSW_FAULT_MAG_INVALID | FSW_FAULT_GNSS_INVALID));
    assert_true(s.t_ms == 11000u);
    in = nominal_in(5.0, &b, &q, &rate); /* backwards */
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_TIME);
    assert_true(s.t_ms == 12000u);
    /* the magnetometer kept its chain through the dead-reckoned times */
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* a single absurd jump ahead is refused ... */
    in = nominal_in(1e7, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_TIME);
    assert_true(s.t_ms == 13000u);
    /* ... as is a time beyond the representation (only an API caller can send one) */
    in.t_ms = FSW_TIME_MS_MAX + 1u;
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_TIME);
    assert_true(s.t_ms == 14000u);
    in = nominal_in(15.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_false(o.faults & FSW_FAULT_TIME);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* a forward jump within 100 periods is time that passed: accepted, no fault */
    in = nominal_in(15.0 + 100.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_false(o.faults & FSW_FAULT_TIME);
    assert_true(s.t_ms == 115000u && s.elapsed_ms == 100000u);
    in = nominal_in(115.0 + 100.001, &b, &q, &rate);   /* 1 ms too far */
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_TIME);
    assert_true(s.t_ms == 116000u);
    in = nominal_in(117.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    /* ... but a source that restarted at an earlier epoch is adopted after
     * 10 consistent ticks, and the magnetometer restarts with it */
    {
        int k;
        for (k = 0; k < 10; ++k) {
            in = nominal_in(2.0 + k, &b, &q, &rate);
            assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
            assert_true(o.faults & FSW_FAULT_TIME);
        }
        assert_true(s.t_ms == 11000u);
        for (k = 0; k < 3; ++k) {
            in = nominal_in(12.0 + k, &b, &q, &rate);
            assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
            assert_false(o.faults & (FSW_FAULT_TIME | FSW_FAULT_MAG_INVALID));
        }
        /* controlling again (ACQUIRE by now: the 100 s jump ran the acquisition dwell) */
        assert_true(o.mode != FSW_MODE_SAFE && s.mag_last.dbdt_valid);
        /* a restarted source that repeats its times is never consistent */
        for (k = 0; k < 30; ++k) {
            in = nominal_in(3.0, &b, &q, &rate);
            assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
            assert_true(o.faults & FSW_FAULT_TIME);
        }
        assert_true(s.t_ms == 44000u);
    }
    /* dead reckoning stops at the end of the representation instead of wrapping to 0 */
    s = make(1u);
    in = nominal_in(0.0, &b, &q, &rate);
    in.t_ms = FSW_TIME_MS_MAX - 1500u;
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_false(o.faults & FSW_FAULT_TIME);
    in.t_ms = FSW_TIME_MS_MAX + 1u;
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(s.t_ms == FSW_TIME_MS_MAX - 500u);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(s.t_ms == FSW_TIME_MS_MAX);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(s.t_ms == FSW_TIME_MS_MAX);
}

/* A config for the long-mission runs: period dt_ms, truth attitude. */
static fsw_cycle_state_t make_dt(uint32_t dt_ms, uint8_t att_source)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    assert_int_equal(fsw_cycle_config_default(&cfg, 1u), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "dt_s", (fsw_real_t)(dt_ms / 1000.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cfg, "att_source", (fsw_real_t)att_source), FSW_OK);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_int_equal(s.period_ms, dt_ms);
    return s;
}

/* Months in orbit: 1, 30, 365 and 3650 days after the epoch, at the shortest
 * period (10 ms) and at 0.1 s and 1 s, every tick is exactly k periods after
 * the epoch, accepted without a time fault, and the magnetometer filter gets
 * a dB/dt every cycle (B-dot keeps running). With time as float seconds the
 * ticks collapsed (0.1 s from day 12.7, 10 ms from day 1.7): the samples were
 * refused as not newer (MAG_INVALID) and B-dot gave zero. Each run also
 * crosses the next guidance boundary (dT = 3600 s) exactly on its tick. */
static void test_long_mission_time(void **st)
{
    static const uint32_t days[] = {1u, 30u, 365u, 3650u};
    static const uint32_t dts[] = {10u, 100u, 1000u};
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    size_t i, j;
    for (i = 0; i < sizeof days / sizeof days[0]; ++i) {
        for (j = 0; j < sizeof dts / sizeof dts[0]; ++j) {
            fsw_cycle_state_t s = make_dt(dts[j], 0u);
            const fsw_time_ms_t t0 = days[i] * TEST_DAY_MS - 50u * dts[j];
            fsw_cycle_out_t o;
            uint32_t k, n_dbdt = 0u, n_updates = 0u;
            for (k = 0u; k < 100u; ++k) {
                fsw_cycle_in_t in;
                /* a field that turns: dB/dt is a real derivative, not zero */
                const double a = 1e-3 * k;
                const fsw_vec3_t b = test_vec(20e-6 * cos(a), 20e-6 * sin(a), 25e-6);
                in = nominal_in(0.0, &b, &q, &rate);
                in.t_ms = t0 + (fsw_time_ms_t)k * dts[j];
                assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
                assert_false(o.faults & (FSW_FAULT_TIME | FSW_FAULT_MAG_INVALID | FSW_FAULT_MAG_STALE));
                assert_true(s.t_ms == in.t_ms);
                assert_int_equal(s.elapsed_ms, dts[j]);
                n_dbdt += s.mag_last.dbdt_valid;
                n_updates += s.guid.k_last == (uint32_t)(in.t_ms / 3600000u);
            }
            assert_int_equal(n_dbdt, 99u);            /* all but the seeding sample */
            assert_int_equal(n_updates, 100u);
            /* the run ends 50 periods past midnight: boundary days*24 was crossed */
            assert_int_equal(s.guid.k_last, days[i] * 24u);
            assert_true(o.mode != FSW_MODE_SAFE);
            assert_true(fabs((double)s.mag_last.dbdt_T_s.v[1]) > 0.0);
        }
    }
}

/* Twenty 10 ms ticks starting at t0: the filter's dB/dt at the end. */
static fsw_vec3_t dbdt_after_20_ticks(fsw_time_ms_t t0)
{
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    fsw_cycle_state_t s = make_dt(10u, 0u);
    fsw_cycle_out_t o;
    uint32_t k;
    for (k = 0u; k < 20u; ++k) {
        const double a = 1e-3 * k;
        const fsw_vec3_t b = test_vec(20e-6 * cos(a), 20e-6 * sin(a), 25e-6);
        fsw_cycle_in_t in = nominal_in(0.0, &b, &q, &rate);
        in.t_ms = t0 + (fsw_time_ms_t)k * 10u;
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_false(o.faults & (FSW_FAULT_TIME | FSW_FAULT_MAG_INVALID));
        assert_true(s.t_ms == in.t_ms && s.elapsed_ms == 10u);
    }
    assert_true(s.mag_last.dbdt_valid);
    return s.mag_last.dbdt_T_s;
}

/* Every boundary where a narrower time would wrap or lose its unit: 2^24 ms
 * (float-exact ms), 2^31 and 2^32 ms (an int32 / uint32 ms counter), 2^24 s
 * (float-exact seconds), 2^32 x 10 ms (a uint32 count of 10 ms ticks) and the
 * end of the TICK frame's 40 bits. Ticks every 10 ms across each: every one
 * accepted with elapsed exactly 10 ms, and the filter's dB/dt bit for bit the
 * one of the same samples at t = 0 (the derivative sees only spans). */
static void test_time_across_wraps(void **st)
{
    static const fsw_time_ms_t edges[] = {
        UINT64_C(1) << 24, UINT64_C(1) << 31, UINT64_C(1) << 32, UINT64_C(16777216000),
        UINT64_C(42949672960), FSW_TIME_MS_MAX - 99u};
    const fsw_vec3_t ref = dbdt_after_20_ticks(0u);
    size_t i;
    assert_true(ref.v[1] != FSW_C(0.0));
    for (i = 0; i < sizeof edges / sizeof edges[0]; ++i) {
        const fsw_vec3_t d = dbdt_after_20_ticks(edges[i] - 100u);
        assert_vec_close(d, ref, 0.0);
    }
}

/* A tick that skipped cycles (lost TICK frames) advances every timer by the
 * time that passed: the inputs age by the skipped periods (a 5-period limit
 * is exceeded by one jump of 6), the mode timers by the elapsed ms. */
static void test_forward_jump_ages_and_timers(void **st)
{
    fsw_cycle_state_t s = make(1u);
    fsw_cycle_out_t o;
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t rate = test_vec(0, 0, 0);
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    fsw_cycle_in_t in = nominal_in(100.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    in = nominal_in(101.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_int_equal(s.mag_age, 0u);
    /* 5 periods without a magnetometer sample: held, age 5 */
    in = nominal_in(106.0, &b, &q, &rate);
    in.mag_new = false;
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_int_equal(s.mag_age, 5u);
    assert_false(o.faults & (FSW_FAULT_MAG_STALE | FSW_FAULT_TIME));
    in = nominal_in(107.0, &b, &q, &rate);
    in.mag_new = false;
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    assert_true(o.faults & FSW_FAULT_MAG_STALE);
    /* the mode timers: nominal DETUMBLE with no attitude is a fault fallback;
     * 300 s of it (fault_reset_s) in three jumps of 100 s resets the nominal mode */
    s = make(1u);
    in = nominal_in(0.0, &b, &q, &rate);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
    s.modes.nominal = (uint8_t)FSW_MODE_ACQUIRE;
    {
        int k;
        for (k = 1; k <= 3; ++k) {
            in = nominal_in(100.0 * k, &b, &q, &rate);
            in.att_new = false;
            assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
            assert_false(o.faults & FSW_FAULT_TIME);
            assert_int_equal(s.modes.nominal, (k < 3) ? FSW_MODE_ACQUIRE : FSW_MODE_DETUMBLE);
        }
    }
}

static double garbage(test_rng_t *r)
{
    switch (test_rng_u64(r) % 8u) {
    case 0: return test_nan();
    case 1: return test_inf();
    case 2: return -test_inf();
    case 3: return test_rng_range(r, -1e30, 1e30);
    case 4: return 0.0;
    case 5: return test_rng_range(r, -1e-4, 1e-4);
    case 6: return test_rng_range(r, -1.0, 1.0);
    default: return test_rng_range(r, -1e7, 1e7);
    }
}

static void test_no_input_gives_nonfinite_output(void **st)
{
    /* 20000 cycles of random flags and values (NaN, inf, huge, tiny, zero,
     * plausible), interleaved with stretches of valid data so that every
     * mode is reached; times jitter and sometimes jump backwards. */
    test_rng_t r = test_rng(61);
    int node;
    for (node = 1; node <= 2; ++node) {
        fsw_cycle_state_t s = make((uint8_t)node);
        fsw_cycle_out_t o;
        int k, modes_seen = 0;
        for (k = 0; k < 20000; ++k) {
            fsw_cycle_in_t in;
            const bool valid_phase = ((k / 500) % 2) == 1;
            if (valid_phase) {
                const double a = 0.002 * k;
                const fsw_vec3_t b = test_vec(20e-6 * cos(a), 20e-6 * sin(a), 15e-6);
                const fsw_quat_t q = fsw_target_quat((fsw_real_t)(0.5 * TEST_PI));
                const fsw_vec3_t rate = test_vec(1e-4, 0, 0);
                in = nominal_in((double)k, &b, &q, &rate);
                if (test_rng_uniform(&r) < 0.002) {
                    in.mag_body_T.v[test_rng_u64(&r) % 3u] = (fsw_real_t)garbage(&r);
                }
            } else {
                int i;
                in = quiet_in(test_rng_uniform(&r) < 0.9 ? (double)k : garbage(&r));
                in.mag_new = test_rng_uniform(&r) < 0.7;
                in.gnss_new = test_rng_uniform(&r) < 0.7;
                in.rel_new = test_rng_uniform(&r) < 0.7;
                in.att_new = test_rng_uniform(&r) < 0.7;
                for (i = 0; i < 3; ++i) {
                    in.mag_body_T.v[i] = (fsw_real_t)(test_rng_uniform(&r) < 0.5 ? garbage(&r) : test_rng_range(&r, -4e-5, 4e-5));
                    in.r_eci_m.v[i] = (fsw_real_t)(test_rng_uniform(&r) < 0.5 ? garbage(&r) : test_rng_range(&r, -7e6, 7e6));
                    in.v_eci_m_s.v[i] = (fsw_real_t)(test_rng_uniform(&r) < 0.5 ? garbage(&r) : test_rng_range(&r, -8e3, 8e3));
                    in.rel_pos_m.v[i] = (fsw_real_t)garbage(&r);
                    in.rel_vel_m_s.v[i] = (fsw_real_t)garbage(&r);
                    in.rate_body_orb_rad_s.v[i] = (fsw_real_t)(test_rng_uniform(&r) < 0.5 ? garbage(&r) : test_rng_range(&r, -0.01, 0.01));
                }
                if (test_rng_uniform(&r) < 0.5) {
                    in.q_body_orb.x = (fsw_real_t)garbage(&r);
                    in.q_body_orb.y = (fsw_real_t)garbage(&r);
                    in.q_body_orb.z = (fsw_real_t)garbage(&r);
                    in.q_body_orb.w = (fsw_real_t)garbage(&r);
                } else {
                    in.q_body_orb = test_rng_quat(&r);
                }
            }
            assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
            assert_out_sane(&o, 0.3);
            modes_seen |= 1 << o.mode;
        }
        print_message("node %d: modes seen mask 0x%x\n", node, modes_seen);
        assert_int_equal(modes_seen, 0xf); /* SAFE, DETUMBLE, ACQUIRE, FORMATION all reached */
    }
}

static void test_closed_loop_detumble_to_acquire(void **st)
{
    /* The cycle on the test plant (Table 1 tumble [1, 1, 1] deg/s, truth
     * attitude frames, 300 nT noise): B-dot, then ACQUIRE within one orbit. */
    fsw_cycle_state_t s = make(1u);
    fsw_cycle_out_t o;
    test_plant_t p;
    test_rng_t r = test_rng(62);
    int k, i, t_acq = -1;
    tp_init_paper(&p);
    for (i = 0; i < 3; ++i) {
        p.w[i] = 1.0 * TEST_DEG;
    }
    for (k = 0; k < 5400 && t_acq < 0; ++k) {
        double b[3], om[3], m[3];
        const double dist[3] = {0, 0, 0};
        fsw_cycle_in_t in = quiet_in(p.t);
        tp_field_body(&p, b);
        tp_rel_rate(&p, (const double(*)[3])p.A, p.w, om);
        in.mag_new = true;
        in.mag_body_T = test_vec(b[0] + 300e-9 * test_rng_normal(&r), b[1] + 300e-9 * test_rng_normal(&r),
                                 b[2] + 300e-9 * test_rng_normal(&r));
        in.gnss_new = true;
        in.r_eci_m = test_vec(6.711e6, 0, 0);
        in.v_eci_m_s = test_vec(0, 7707.0, 0);
        in.att_new = true;
        in.q_body_orb = tp_quat_of((const double(*)[3])p.A);
        in.rate_body_orb_rad_s = test_vec(om[0], om[1], om[2]);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_out_sane(&o, 0.3);
        for (i = 0; i < 3; ++i) {
            m[i] = o.dipole_Am2.v[i];
        }
        tp_advance(&p, m, dist, 1.0, 0.5);
        if (o.mode == FSW_MODE_ACQUIRE) {
            t_acq = k;
        }
    }
    print_message("closed loop: ACQUIRE after %d s of B-dot\n", t_acq);
    assert_true(t_acq > 60 && t_acq < 5400);
}

static void test_null_and_uninit(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    fsw_cycle_out_t o;
    fsw_cycle_in_t in = quiet_in(0.0);
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_init(NULL, &cfg), FSW_ERR_NULL);
    assert_int_equal(fsw_cycle_init(&s, NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    assert_int_equal(fsw_cycle_step(NULL, &in, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_cycle_step(&s, NULL, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_cycle_step(&s, &in, NULL), FSW_ERR_NULL);
    memset(&s, 0, sizeof s);
    assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_ERR_CONFIG);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    assert_out_sane(&o, 0.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_init),
        cmocka_unit_test(test_config_keys),
        cmocka_unit_test(test_module_tables_compose),
        cmocka_unit_test(test_init_checks_cross_rules),
        cmocka_unit_test(test_roll_only_with_the_ekf_source),
        cmocka_unit_test(test_roll_off_near_alpha_zero),
        cmocka_unit_test(test_ekf_aero_faces_from_the_box),
        cmocka_unit_test(test_density_proxy_to_the_ekf),
        cmocka_unit_test(test_detumble_opposes_dbdt),
        cmocka_unit_test(test_module_status_is_a_fault),
        cmocka_unit_test(test_staleness_and_ages),
        cmocka_unit_test(test_hard_actuator_limit),
        cmocka_unit_test(test_long_mission_time),
        cmocka_unit_test(test_time_across_wraps),
        cmocka_unit_test(test_forward_jump_ages_and_timers),
        cmocka_unit_test(test_attitude_hold_propagates),
        cmocka_unit_test(test_mode_progression_truth_attitude),
        cmocka_unit_test(test_pair_of_nodes_agrees),
        cmocka_unit_test(test_ekf_needs_convergence_before_attitude),
        cmocka_unit_test(test_ekf_path_converges_through_cycle),
        cmocka_unit_test(test_ekf_with_the_onboard_igrf),
        cmocka_unit_test(test_ekf_carried_over_lost_ticks),
        cmocka_unit_test(test_ekf_catch_up_is_bounded),
        cmocka_unit_test(test_bad_time_dead_reckons),
        cmocka_unit_test(test_no_input_gives_nonfinite_output),
        cmocka_unit_test(test_closed_loop_detumble_to_acquire),
        cmocka_unit_test(test_null_and_uninit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
