/* Mode manager: transitions with dwell times and hysteresis, the fault
 * fallbacks (SAFE / B-dot), the fault-persistence reset, bad numbers. */
#include "fsw_test.h"
#include "fsw_modes.h"
#include "fsw_cycle.h"

#define DEGR (TEST_DEG)

static fsw_modes_state_t make(void)
{
    fsw_modes_config_t c;
    fsw_modes_state_t s;
    assert_int_equal(fsw_modes_config_default(&c), FSW_OK);
    assert_int_equal(fsw_modes_init(&s, &c), FSW_OK);
    return s;
}

static fsw_modes_in_t good_in(double rate_deg_s, double err_deg)
{
    fsw_modes_in_t in;
    in.dt_ms = 1000u;
    in.b_valid = true;
    in.dbdt_valid = true;
    in.att_valid = true;
    in.rate_norm_rad_s = (fsw_real_t)(rate_deg_s * DEGR);
    in.att_err_rad = (fsw_real_t)(err_deg * DEGR);
    return in;
}

/* Run n steps of 1 s with the same input; returns the last output. */
static fsw_modes_out_t run(fsw_modes_state_t *s, const fsw_modes_in_t *in, int n)
{
    fsw_modes_out_t o;
    int k;
    memset(&o, 0, sizeof o);
    for (k = 0; k < n; ++k) {
        (void)fsw_modes_step(s, in, &o);
    }
    return o;
}

static void test_config(void **st)
{
    fsw_modes_config_t c, d;
    fsw_modes_state_t s;
    assert_int_equal(fsw_modes_config_default(&c), FSW_OK);
    assert_int_equal(fsw_modes_config_check(&c), FSW_OK);
    assert_int_equal(fsw_modes_config_default(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_modes_init(NULL, &c), FSW_ERR_NULL);
    d = c; d.rate_acq_enter_rad_s = d.rate_detumble_enter_rad_s; /* no hysteresis */
    assert_int_equal(fsw_modes_init(&s, &d), FSW_ERR_CONFIG);
    d = c; d.err_form_enter_rad = d.err_form_exit_rad + FSW_C(0.1);
    assert_int_equal(fsw_modes_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.err_form_exit_rad = FSW_C(4.0); /* > pi */
    assert_int_equal(fsw_modes_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.acq_dwell_s = -FSW_C(1.0);
    assert_int_equal(fsw_modes_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.fault_reset_s = (fsw_real_t)test_nan();
    assert_int_equal(fsw_modes_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.form_dwell_s = (fsw_real_t)test_inf();
    assert_int_equal(fsw_modes_config_check(&d), FSW_ERR_CONFIG);
    /* the timers count ms in a uint32_t: a dwell beyond 1e6 s is refused, not wrapped */
    d = c; d.form_exit_dwell_s = FSW_C(1.1e6);
    assert_int_equal(fsw_modes_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.form_exit_dwell_s = FSW_MODES_TIME_MAX_S;
    assert_int_equal(fsw_modes_config_check(&d), FSW_OK);
}

static void test_nominal_progression_with_dwell(void **st)
{
    fsw_modes_state_t s = make();
    fsw_modes_in_t in;
    fsw_modes_out_t o;
    /* tumbling: stays in DETUMBLE */
    in = good_in(2.0, 90.0);
    o = run(&s, &in, 500);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* slow, but only for 59 s, then a blip: timer restarts */
    in = good_in(0.4, 90.0);
    o = run(&s, &in, 59);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    in = good_in(0.6, 90.0);
    o = run(&s, &in, 1);
    in = good_in(0.4, 90.0);
    o = run(&s, &in, 59);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    o = run(&s, &in, 1); /* 60 s continuous below 0.5 deg/s */
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    assert_true(o.changed);
    /* hysteresis: 1.0 deg/s is above the entry but below the exit threshold */
    in = good_in(1.0, 60.0);
    o = run(&s, &in, 1000);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    /* attitude error 14 deg for 120 s -> FORMATION */
    in = good_in(0.1, 14.0);
    o = run(&s, &in, 119);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_FORMATION);
    /* in FORMATION a large error is expected after a target step: it must
     * persist for the exit dwell (two orbits) above 120 deg to fall back */
    in = good_in(0.1, 100.0);
    o = run(&s, &in, 20000);
    assert_int_equal(o.mode, FSW_MODE_FORMATION);
    in = good_in(0.1, 130.0);
    o = run(&s, &in, 10799);
    assert_int_equal(o.mode, FSW_MODE_FORMATION);
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    /* losing control shows as a rate: 1.6 deg/s for 10 s -> DETUMBLE */
    in = good_in(1.6, 30.0);
    o = run(&s, &in, 9);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
}

static void test_formation_to_detumble_on_rate(void **st)
{
    fsw_modes_state_t s = make();
    fsw_modes_in_t in = good_in(0.1, 5.0);
    fsw_modes_out_t o = run(&s, &in, 60 + 120);
    assert_int_equal(o.mode, FSW_MODE_FORMATION);
    in = good_in(5.0, 5.0);
    o = run(&s, &in, 10);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
}

static void test_fault_fallbacks(void **st)
{
    fsw_modes_state_t s = make();
    fsw_modes_in_t in = good_in(0.1, 5.0);
    fsw_modes_out_t o = run(&s, &in, 180);
    assert_int_equal(o.mode, FSW_MODE_FORMATION);
    /* no valid B: SAFE (zero dipole), whatever else is valid */
    in.b_valid = false;
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    assert_int_equal(o.nominal, FSW_MODE_FORMATION);
    /* no attitude, dB/dt valid: B-dot */
    in = good_in(0.1, 5.0);
    in.att_valid = false;
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* no attitude and no dB/dt: SAFE */
    in.dbdt_valid = false;
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    /* a short outage keeps the nominal mode */
    in = good_in(0.1, 5.0);
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_FORMATION);
    /* an outage of fault_reset_s (300 s) restarts from DETUMBLE */
    in.att_valid = false;
    o = run(&s, &in, 299);
    assert_int_equal(o.nominal, FSW_MODE_FORMATION);
    o = run(&s, &in, 1);
    assert_int_equal(o.nominal, FSW_MODE_DETUMBLE);
    in = good_in(0.1, 5.0);
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* nominal DETUMBLE without dB/dt: nothing to run, SAFE */
    in.dbdt_valid = false;
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_SAFE);
    /* timers do not run during faults: fault for 59 s between good samples */
    s = make();
    in = good_in(0.1, 5.0);
    o = run(&s, &in, 30);
    in.att_valid = false;
    o = run(&s, &in, 59);
    in = good_in(0.1, 5.0);
    o = run(&s, &in, 59);
    assert_int_equal(o.nominal, FSW_MODE_DETUMBLE); /* the dwell restarted after the fault */
    o = run(&s, &in, 1);
    assert_int_equal(o.nominal, FSW_MODE_ACQUIRE);
}

static void test_bad_numbers_never_advance(void **st)
{
    fsw_modes_state_t s = make();
    fsw_modes_in_t in = good_in(0.1, 5.0);
    fsw_modes_out_t o;
    in.rate_norm_rad_s = (fsw_real_t)test_nan();
    assert_int_equal(fsw_modes_step(&s, &in, &o), FSW_ERR_INPUT);
    o = run(&s, &in, 1000);
    assert_int_equal(o.mode, FSW_MODE_DETUMBLE);
    /* NaN error in ACQUIRE: stays */
    in = good_in(0.1, 5.0);
    o = run(&s, &in, 60);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    in.att_err_rad = (fsw_real_t)test_nan();
    o = run(&s, &in, 1000);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    /* a negative rate is not a rate */
    in = good_in(0.1, 5.0);
    in.rate_norm_rad_s = -FSW_C(1.0);
    o = run(&s, &in, 1000);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    /* NULL, uninitialised */
    assert_int_equal(fsw_modes_step(NULL, &in, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_modes_step(&s, NULL, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_modes_step(&s, &in, NULL), FSW_ERR_NULL);
    {
        fsw_modes_state_t z;
        memset(&z, 0, sizeof z);
        assert_int_equal(fsw_modes_step(&z, &in, &o), FSW_ERR_CONFIG);
        assert_int_equal(o.mode, FSW_MODE_SAFE);
    }
}

/* The timers count integer ms of mission time: at the shortest period (10 ms)
 * the dwells end on exactly the step they should, also the 3 h exit dwell
 * (1,080,000 steps). A float timer adding 0.01 s steps is off by percent past
 * a few hours (0.01 rounds to a multiple of 2^-10 s there), so it fails here. */
static void test_dwells_exact_at_10_ms(void **st)
{
    fsw_modes_state_t s = make();
    fsw_modes_in_t in = good_in(0.1, 5.0);
    fsw_modes_out_t o;
    in.dt_ms = 10u;
    o = run(&s, &in, 5999);
    assert_int_equal(o.nominal, FSW_MODE_DETUMBLE);
    o = run(&s, &in, 1);                    /* 6000 x 10 ms = acq_dwell_s */
    assert_int_equal(o.nominal, FSW_MODE_ACQUIRE);
    o = run(&s, &in, 11999);
    assert_int_equal(o.nominal, FSW_MODE_ACQUIRE);
    o = run(&s, &in, 1);                    /* form_dwell_s = 120 s */
    assert_int_equal(o.nominal, FSW_MODE_FORMATION);
    in.att_err_rad = (fsw_real_t)(130.0 * DEGR);
    o = run(&s, &in, 1079999);
    assert_int_equal(o.nominal, FSW_MODE_FORMATION);
    o = run(&s, &in, 1);                    /* form_exit_dwell_s = 10800 s */
    assert_int_equal(o.nominal, FSW_MODE_ACQUIRE);
    /* a step of the whole uint32_t range saturates the fault timer, no wrap */
    in = good_in(0.1, 5.0);
    in.att_valid = false;
    in.dt_ms = 0xFFFFFFFFu;
    o = run(&s, &in, 3);
    assert_int_equal(s.t_fault_ms, 0xFFFFFFFFu);
    assert_int_equal(o.nominal, FSW_MODE_DETUMBLE);
}

static void test_zero_dwell_is_immediate(void **st)
{
    fsw_modes_config_t c;
    fsw_modes_state_t s;
    fsw_modes_in_t in = good_in(0.1, 5.0);
    fsw_modes_out_t o;
    (void)fsw_modes_config_default(&c);
    c.acq_dwell_s = FSW_C(0.0);
    c.form_dwell_s = FSW_C(0.0);
    assert_int_equal(fsw_modes_init(&s, &c), FSW_OK);
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_ACQUIRE);
    o = run(&s, &in, 1);
    assert_int_equal(o.mode, FSW_MODE_FORMATION);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config),
        cmocka_unit_test(test_nominal_progression_with_dwell),
        cmocka_unit_test(test_formation_to_detumble_on_rate),
        cmocka_unit_test(test_fault_fallbacks),
        cmocka_unit_test(test_bad_numbers_never_advance),
        cmocka_unit_test(test_zero_dwell_is_immediate),
        cmocka_unit_test(test_dwells_exact_at_10_ms),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
