/* Magnetometer filter: calibration, rejection, low-pass, dB/dt and its
 * valid flag. Field values are ~3e-5 T; relative tolerances of N eps are
 * scaled by the field magnitude. */
#include "fsw_test.h"
#include "fsw_magfilter.h"

static fsw_magfilter_state_t make(const fsw_magfilter_config_t *c)
{
    fsw_magfilter_state_t s;
    assert_int_equal(fsw_magfilter_init(&s, c), FSW_OK);
    return s;
}

static fsw_status_t feed(fsw_magfilter_state_t *s, double t, fsw_vec3_t b, fsw_magfilter_out_t *o)
{
    fsw_magfilter_in_t in;
    in.t_ms = test_ms(t);
    in.b_raw_T = b;
    return fsw_magfilter_step(s, &in, o);
}

static void test_config(void **st)
{
    fsw_magfilter_config_t c, d;
    fsw_magfilter_state_t s;
    assert_int_equal(fsw_magfilter_config_default(&c), FSW_OK);
    assert_int_equal(fsw_magfilter_config_check(&c), FSW_OK);
    assert_int_equal(fsw_magfilter_config_default(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_magfilter_config_check(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_magfilter_init(NULL, &c), FSW_ERR_NULL);
    assert_int_equal(fsw_magfilter_init(&s, NULL), FSW_ERR_NULL);
#define BAD(stmt)                                                              \
    do {                                                                       \
        d = c;                                                                 \
        stmt;                                                                  \
        assert_int_equal(fsw_magfilter_config_check(&d), FSW_ERR_CONFIG);     \
        assert_int_equal(fsw_magfilter_init(&s, &d), FSW_ERR_CONFIG);         \
    } while (0)
    BAD(d.bias_T.v[1] = (fsw_real_t)test_nan());
    BAD(d.scale.m[2][2] = (fsw_real_t)test_inf());
    BAD(d.scale.m[2][2] = FSW_C(0.0)); /* singular */
    BAD(d.scale = fsw_mat3_identity(); d.scale.m[0][0] = FSW_C(1e5)); /* not a calibration */
    BAD(d.b_min_T = FSW_C(0.0));
    BAD(d.b_max_T = d.b_min_T);
    BAD(d.b_max_T = (fsw_real_t)test_inf());
    BAD(d.tau_s = -FSW_C(1.0));
    BAD(d.tau_s = (fsw_real_t)test_nan());
    BAD(d.gap_max_s = FSW_C(0.0));
    BAD(d.spin_max_rad_s = -FSW_C(0.1));
    BAD(d.noise_T = (fsw_real_t)test_nan());
#undef BAD
}

static void test_calibration_recovers_field(void **st)
{
    /* raw = S^-1 B + bias with a scale/misalignment S near identity: the
     * filter must return B. S^-1 applied in double; the filter's float path
     * costs ~10 flops of roundoff relative to |B|. */
    test_rng_t r = test_rng(21);
    int k;
    for (k = 0; k < 200; ++k) {
        fsw_magfilter_config_t c;
        fsw_magfilter_state_t s;
        fsw_magfilter_out_t o;
        double S[3][3], Si[3][3], det;
        int i, j;
        const fsw_vec3_t b = fsw_vec3_scale(&(fsw_vec3_t){{(fsw_real_t)test_rng_range(&r, -1, 1),
                                                           (fsw_real_t)test_rng_range(&r, -1, 1),
                                                           (fsw_real_t)test_rng_range(&r, -1, 1)}},
                                            FSW_C(4e-5));
        const fsw_vec3_t bias = test_rng_vec(&r, 5e-6);
        double raw[3];
        (void)fsw_magfilter_config_default(&c);
        c.b_min_T = FSW_C(1e-9);
        c.b_max_T = FSW_C(1e-3);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                S[i][j] = (i == j ? 1.0 : 0.0) + test_rng_range(&r, -0.05, 0.05);
                c.scale.m[i][j] = (fsw_real_t)S[i][j];
            }
        }
        c.bias_T = bias;
        /* adjugate / det, with S taken as the rounded values the filter sees */
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                S[i][j] = (double)c.scale.m[i][j];
            }
        }
        det = S[0][0] * (S[1][1] * S[2][2] - S[1][2] * S[2][1]) - S[0][1] * (S[1][0] * S[2][2] - S[1][2] * S[2][0])
            + S[0][2] * (S[1][0] * S[2][1] - S[1][1] * S[2][0]);
        Si[0][0] = (S[1][1] * S[2][2] - S[1][2] * S[2][1]) / det;
        Si[0][1] = (S[0][2] * S[2][1] - S[0][1] * S[2][2]) / det;
        Si[0][2] = (S[0][1] * S[1][2] - S[0][2] * S[1][1]) / det;
        Si[1][0] = (S[1][2] * S[2][0] - S[1][0] * S[2][2]) / det;
        Si[1][1] = (S[0][0] * S[2][2] - S[0][2] * S[2][0]) / det;
        Si[1][2] = (S[0][2] * S[1][0] - S[0][0] * S[1][2]) / det;
        Si[2][0] = (S[1][0] * S[2][1] - S[1][1] * S[2][0]) / det;
        Si[2][1] = (S[0][1] * S[2][0] - S[0][0] * S[2][1]) / det;
        Si[2][2] = (S[0][0] * S[1][1] - S[0][1] * S[1][0]) / det;
        tp_matvec((const double(*)[3])Si, (const double[3]){b.v[0], b.v[1], b.v[2]}, raw);
        s = make(&c);
        assert_int_equal(feed(&s, 0.0, test_vec(raw[0] + bias.v[0], raw[1] + bias.v[1], raw[2] + bias.v[2]), &o), FSW_OK);
        assert_true(o.b_valid);
        /* float rounding of raw (|raw| ~ |B|) propagates through S: ~16 eps |B| */
        assert_vec_close(o.b_cal_T, b, 16 * FSW_TEST_EPS * 7e-5);
        assert_vec_close(o.b_filt_T, b, 16 * FSW_TEST_EPS * 7e-5); /* first sample seeds the low-pass */
        assert_false(o.dbdt_valid);
    }
}

static void test_rejects_bad_samples(void **st)
{
    fsw_magfilter_config_t c;
    fsw_magfilter_state_t s;
    fsw_magfilter_out_t o;
    const fsw_vec3_t good = test_vec(20e-6, -10e-6, 25e-6);
    const fsw_vec3_t bad[] = {
        test_vec(test_nan(), 0, 0), test_vec(0, test_inf(), 0), test_vec(0, 0, -test_inf()),
        test_vec(1e-6, 1e-6, 1e-6),   /* |B| = 1.7 uT < 5 uT */
        test_vec(0, 0, 0),            /* zero vector */
        test_vec(70e-6, 70e-6, 0),    /* 99 uT > 80 uT */
        test_vec(3e38, 3e38, 3e38),   /* overflows |B| in float */
    };
    size_t i;
    (void)fsw_magfilter_config_default(&c);
    c.spin_max_rad_s = FSW_C(0.0); /* isolate the range tests */
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        s = make(&c);
        assert_int_equal(feed(&s, 0.0, good, &o), FSW_OK);
        assert_int_equal(feed(&s, 1.0, bad[i], &o), FSW_ERR_INPUT);
        assert_false(o.b_valid);
        assert_false(o.dbdt_valid);
        assert_true(o.faults & FSW_FAULT_MAG_INVALID);
        assert_true(test_vec_finite(&o.b_cal_T) && test_vec_finite(&o.b_filt_T) && test_vec_finite(&o.dbdt_T_s));
        assert_vec_close(o.b_cal_T, good, 0.0); /* holds the last accepted sample */
        assert_vec_close(o.dbdt_T_s, test_vec(0, 0, 0), 0.0);
    }
    /* Time not after the last accepted sample: duplicate or backwards. */
    s = make(&c);
    assert_int_equal(feed(&s, 5.0, good, &o), FSW_OK);
    assert_int_equal(feed(&s, 5.0, good, &o), FSW_ERR_INPUT);
    assert_int_equal(feed(&s, 4.0, good, &o), FSW_ERR_INPUT);
    /* NULLs and an uninitialised state */
    assert_int_equal(fsw_magfilter_step(NULL, NULL, NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_magfilter_reset(NULL), FSW_ERR_NULL);
    {
        fsw_magfilter_state_t z;
        memset(&z, 0, sizeof z);
        assert_int_equal(feed(&z, 0.0, good, &o), FSW_ERR_CONFIG);
        assert_false(o.b_valid);
        assert_true(test_vec_finite(&o.b_filt_T));
    }
}

static void test_dbdt_needs_two_consecutive(void **st)
{
    fsw_magfilter_config_t c;
    fsw_magfilter_state_t s;
    fsw_magfilter_out_t o;
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    (void)fsw_magfilter_config_default(&c);
    s = make(&c);
    assert_int_equal(feed(&s, 0.0, b, &o), FSW_OK);
    assert_false(o.dbdt_valid);
    assert_int_equal(feed(&s, 1.0, b, &o), FSW_OK);
    assert_true(o.dbdt_valid);
    /* a rejected sample breaks the chain: the next accepted one is not enough */
    assert_int_equal(feed(&s, 2.0, test_vec(test_nan(), 0, 0), &o), FSW_ERR_INPUT);
    assert_false(o.dbdt_valid);
    assert_int_equal(feed(&s, 3.0, b, &o), FSW_OK);
    assert_false(o.dbdt_valid);
    assert_int_equal(feed(&s, 4.0, b, &o), FSW_OK);
    assert_true(o.dbdt_valid);
    /* a gap longer than gap_max_s (5 s) re-seeds */
    assert_int_equal(feed(&s, 10.0, test_vec(30e-6, 0, 0), &o), FSW_OK);
    assert_false(o.dbdt_valid);
    assert_vec_close(o.b_filt_T, test_vec(30e-6, 0, 0), 0.0);
    assert_int_equal(feed(&s, 11.0, test_vec(30e-6, 0, 0), &o), FSW_OK);
    assert_true(o.dbdt_valid);
    /* reset (what the cycle does when the sensor goes stale) */
    assert_int_equal(fsw_magfilter_reset(&s), FSW_OK);
    assert_int_equal(feed(&s, 12.0, b, &o), FSW_OK);
    assert_false(o.dbdt_valid);
}

static void test_lowpass_step_response(void **st)
{
    /* y_k = y_inf + (y_0 - y_inf)(1 - a)^k, a = dt/(tau + dt), exactly for
     * the discrete filter; tau = 0 passes the input through. Each step adds
     * ~3 roundoffs of |B|: 64 eps |B| over 20 steps. */
    fsw_magfilter_config_t c;
    fsw_magfilter_state_t s;
    fsw_magfilter_out_t o;
    const double y0 = 20e-6, y1 = 40e-6, dt = 0.5;
    int k;
    (void)fsw_magfilter_config_default(&c);
    c.spin_max_rad_s = FSW_C(0.0);
    c.tau_s = FSW_C(2.0);
    s = make(&c);
    assert_int_equal(feed(&s, 0.0, test_vec(y0, 0, 0), &o), FSW_OK);
    for (k = 1; k <= 20; ++k) {
        const double a = dt / (2.0 + dt);
        const double expect = y1 + (y0 - y1) * pow(1.0 - a, k);
        assert_int_equal(feed(&s, k * dt, test_vec(y1, 0, 0), &o), FSW_OK);
        assert_close(o.b_filt_T.v[0], expect, 64 * FSW_TEST_EPS * y1);
        /* and dB/dt is the slope of the filtered signal */
        assert_close(o.dbdt_T_s.v[0], (expect - (y1 + (y0 - y1) * pow(1.0 - a, k - 1))) / dt,
                     64 * FSW_TEST_EPS * y1 / dt);
    }
    c.tau_s = FSW_C(0.0);
    s = make(&c);
    assert_int_equal(feed(&s, 0.0, test_vec(y0, 0, 0), &o), FSW_OK);
    assert_int_equal(feed(&s, 1.0, test_vec(y1, 0, 0), &o), FSW_OK);
    assert_close(o.b_filt_T.v[0], (fsw_real_t)y1, 2 * FSW_TEST_EPS * y1);
    assert_close(o.dbdt_T_s.v[0], y1 - y0, 4 * FSW_TEST_EPS * y1);
}

static void test_dbdt_of_ramp_with_irregular_sampling(void **st)
{
    /* B = B0 + c t sampled at random intervals: after the low-pass transient
     * (error ~ (1 - a)^k) the derivative equals c. Rounding: the slope is a
     * difference of two ~3e-5 values divided by dt >= 0.5 s. */
    fsw_magfilter_config_t c;
    fsw_magfilter_state_t s;
    fsw_magfilter_out_t o;
    test_rng_t r = test_rng(22);
    const fsw_vec3_t b0 = test_vec(20e-6, -15e-6, 10e-6), slope = test_vec(2e-8, -1e-8, 3e-8);
    double t = 0.0;
    int k;
    (void)fsw_magfilter_config_default(&c);
    c.tau_s = FSW_C(1.0);
    s = make(&c);
    for (k = 0; k < 80; ++k) {
        fsw_vec3_t bt = fsw_vec3_scale(&slope, (fsw_real_t)t);
        bt = fsw_vec3_add(&b0, &bt);
        assert_int_equal(feed(&s, t, bt, &o), FSW_OK);
        t += test_rng_range(&r, 0.5, 1.5);
        t = (double)test_ms(t) / 1000.0;   /* sample times are whole ms of mission time */
    }
    assert_true(o.dbdt_valid);
    /* The backward-Euler low-pass keeps a constant lag c tau for any dt, so
     * the slope is exact up to rounding (the transient decays as (2/3)^80). */
    assert_vec_close(o.dbdt_T_s, slope, 8 * FSW_TEST_EPS * 3e-5 / 0.5);
}

static void test_dbdt_sign_on_rotating_field(void **st)
{
    /* Body spinning at w in a fixed field: dB_body/dt = -w x B. The filtered
     * derivative lags by ~tau (phase w tau = 0.05 rad here), so it must align
     * with -w x B to better than cos(0.1). */
    fsw_magfilter_config_t c;
    fsw_magfilter_state_t s;
    fsw_magfilter_out_t o;
    const double w = 0.05; /* rad/s about body z */
    int k;
    (void)fsw_magfilter_config_default(&c);
    c.tau_s = FSW_C(1.0);
    s = make(&c);
    for (k = 0; k < 60; ++k) {
        const double a = -w * k; /* body turning +z: field turns -z in body axes */
        const fsw_vec3_t b = test_vec(30e-6 * cos(a), 30e-6 * sin(a), 10e-6);
        assert_int_equal(feed(&s, (double)k, b, &o), FSW_OK);
        if (k > 10) {
            const fsw_vec3_t wv = test_vec(0, 0, w);
            fsw_vec3_t expect = fsw_vec3_cross(&wv, &b);
            expect = fsw_vec3_scale(&expect, -FSW_C(1.0));
            assert_true(test_vdot(&o.dbdt_T_s, &expect) > cos(0.1) * test_vnorm(&o.dbdt_T_s) * test_vnorm(&expect));
        }
    }
}

static void test_spike_rejection_and_recovery(void **st)
{
    fsw_magfilter_config_t c;
    fsw_magfilter_state_t s;
    fsw_magfilter_out_t o;
    const fsw_vec3_t b = test_vec(20e-6, -10e-6, 25e-6);
    const fsw_vec3_t spike = test_vec(20e-6, 30e-6, 25e-6); /* 40 uT jump in 1 s, still in range */
    int k;
    (void)fsw_magfilter_config_default(&c);
    /* 0.25 s samples: spin 0.5 rad/s allows 0.125 |B| + 1.8 uT ~ 6 uT per sample */
    s = make(&c);
    assert_int_equal(feed(&s, 0.0, b, &o), FSW_OK);
    assert_int_equal(feed(&s, 0.25, b, &o), FSW_OK);
    assert_int_equal(feed(&s, 0.5, spike, &o), FSW_ERR_INPUT);
    assert_true(o.faults & FSW_FAULT_MAG_INVALID);
    assert_int_equal(feed(&s, 0.75, b, &o), FSW_OK); /* the spike did not move the reference */
    assert_false(o.dbdt_valid);
    assert_vec_close(o.b_cal_T, b, 0.0);
    /* a persistent step: rejected spike_max_rejects (3) times, then believed */
    for (k = 0; k < 3; ++k) {
        assert_int_equal(feed(&s, 1.0 + 0.25 * k, spike, &o), FSW_ERR_INPUT);
    }
    assert_int_equal(feed(&s, 1.75, spike, &o), FSW_OK);
    assert_vec_close(o.b_filt_T, spike, 0.0); /* re-seeded, not low-passed from the old value */
    assert_false(o.dbdt_valid);
    assert_int_equal(feed(&s, 2.0, spike, &o), FSW_OK);
    assert_true(o.dbdt_valid);
    /* noise at 300 nT never trips the jump test on a slow field */
    {
        test_rng_t r = test_rng(23);
        s = make(&c);
        for (k = 0; k < 2000; ++k) {
            const fsw_vec3_t n = test_vec(300e-9 * test_rng_normal(&r), 300e-9 * test_rng_normal(&r),
                                          300e-9 * test_rng_normal(&r));
            assert_int_equal(feed(&s, (double)k, fsw_vec3_add(&b, &n), &o), FSW_OK);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config),
        cmocka_unit_test(test_calibration_recovers_field),
        cmocka_unit_test(test_rejects_bad_samples),
        cmocka_unit_test(test_dbdt_needs_two_consecutive),
        cmocka_unit_test(test_lowpass_step_response),
        cmocka_unit_test(test_dbdt_of_ramp_with_irregular_sampling),
        cmocka_unit_test(test_dbdt_sign_on_rotating_field),
        cmocka_unit_test(test_spike_rejection_and_recovery),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
