/* fsw_cycle: configuration by name, composition of the modules, input ages,
 * fallbacks, and "no input produces a non-finite output". */
#include "fsw_test.h"
#include <string.h>
#include "fsw_cycle.h"
#include "fsw_guidance.h"
#include "fsw_libm.h"

static fsw_cycle_in_t quiet_in(double t_s)
{
    fsw_cycle_in_t in;
    memset(&in, 0, sizeof in);
    in.t_s = (fsw_real_t)t_s;
    in.q_body_orb = fsw_quat_identity();
    return in;
}

/* A nominal sample set: field 30 uT, LEO orbit, a relative state. */
static fsw_cycle_in_t nominal_in(double t_s, const fsw_vec3_t *b_body_T, const fsw_quat_t *q,
                                 const fsw_vec3_t *rate)
{
    fsw_cycle_in_t in = quiet_in(t_s);
    in.mag_new = true;
    in.mag_body_T = *b_body_T;
    in.gnss_new = true;
    in.r_eci_m = test_vec(6.711e6, 0.0, 0.0);
    in.v_eci_m_s = test_vec(0.0, 7707.0, 0.0);
    in.rel_new = true;
    in.rel_pos_m = test_vec(100.0, 0.0, 5.0);
    in.rel_vel_m_s = test_vec(0.01, 0.0, 0.0);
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
        assert_true(fabs((double)o->dipole_Am2.v[i]) <= m_max);
    }
    assert_true(o->mode <= (uint8_t)FSW_MODE_FORMATION);
    assert_true(test_quat_finite(&o->q_target_orb));
    assert_true(test_quat_finite(&o->q_est_orb));
    assert_true(test_vec_finite(&o->rate_est_rad_s));
    assert_true(isfinite((double)o->alpha_req_rad));
    assert_true(isfinite((double)o->alpha_est_rad));
    assert_true(isfinite((double)o->c1_m));
    assert_true(isfinite((double)o->u_req_m_s2));
    assert_true(isfinite((double)o->ekf_sigma_att_rad));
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
    assert_int_equal(fsw_cycle_config_default(&cfg, 3u), FSW_ERR_CONFIG);
    assert_int_equal(cfg.node_id, 1);
    assert_int_equal(fsw_cycle_config_default(NULL, 1u), FSW_ERR_NULL);
}

static void test_detumble_opposes_dbdt(void **st)
{
    fsw_cycle_config_t cfg;
    fsw_cycle_state_t s;
    fsw_cycle_out_t o;
    fsw_quat_t q = fsw_quat_identity();
    fsw_vec3_t rate = test_vec(0.05, 0.0, 0.0); /* tumbling: stays in DETUMBLE */
    int k;
    (void)fsw_cycle_config_default(&cfg, 1u);
    assert_int_equal(fsw_cycle_init(&s, &cfg), FSW_OK);
    for (k = 0; k < 20; ++k) {
        /* B turning about body x at 0.05 rad/s */
        const double a = 0.05 * k;
        fsw_vec3_t b = test_vec(10e-6, 30e-6 * cos(a), 30e-6 * sin(a));
        fsw_cycle_in_t in = nominal_in((double)k, &b, &q, &rate);
        assert_int_equal(fsw_cycle_step(&s, &in, &o), FSW_OK);
        assert_out_sane(&o, 0.3);
        if (k >= 2) {
            /* dB/dt ~ (0, -sin a, cos a) * 1.5e-6: dipole must oppose it */
            const fsw_vec3_t dbdt = test_vec(0.0, -sin(a), cos(a));
            assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
            assert_true(test_vdot(&o.dipole_Am2, &dbdt) < 0.0);
        }
    }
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
        cmocka_unit_test(test_detumble_opposes_dbdt),
        cmocka_unit_test(test_null_and_uninit),
    };
    return cmocka_run_group_tests_name("cycle (" FSW_TEST_VARIANT ")", tests, NULL, NULL);
}
