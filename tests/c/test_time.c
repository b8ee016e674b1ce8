/* Mission time helpers (fsw_time.h): spans to seconds, seconds to whole ms,
 * the control period's whole-ms rule. */
#include "fsw_test.h"
#include "fsw_time.h"

static void test_span_seconds(void **st)
{
    /* below 2^24 ms a span is the correctly rounded quotient */
    static const uint32_t exact[] = {0u, 1u, 10u, 100u, 1000u, 60000u, 3600000u, 16777215u};
    static const fsw_time_ms_t big[] = {UINT64_C(1) << 24, UINT64_C(1) << 32, UINT64_C(315576000000),
                                        FSW_TIME_MS_MAX};
    size_t i;
    (void)st;
    for (i = 0; i < sizeof exact / sizeof exact[0]; ++i) {
        const fsw_real_t want = (fsw_real_t)exact[i] / FSW_C(1000.0);
        assert_true(fsw_time_span_s(exact[i]) == want);
    }
    assert_true(fsw_time_span_s(1000u) == FSW_C(1.0) && fsw_time_span_s(10u) == FSW_C(0.01));
    /* above: within two roundings, also past 2^32 ms (the hi/lo split) and at the end of 40 bits */
    for (i = 0; i < sizeof big / sizeof big[0]; ++i) {
        const double want = (double)big[i] / 1000.0;
        assert_close(fsw_time_span_s(big[i]), want, 2 * FSW_TEST_EPS * want);
    }
}

static void test_seconds_to_ms(void **st)
{
    uint32_t ms = 7u;
    (void)st;
    assert_int_equal(fsw_time_ms_of_s(FSW_C(0.01), &ms), FSW_OK);
    assert_int_equal(ms, 10u);
    assert_int_equal(fsw_time_ms_of_s(FSW_C(600.0), &ms), FSW_OK);
    assert_int_equal(ms, 600000u);
    assert_int_equal(fsw_time_ms_of_s(FSW_C(1e6), &ms), FSW_OK);
    assert_int_equal(ms, 1000000000u);
    assert_int_equal(fsw_time_ms_of_s(FSW_C(0.0004), &ms), FSW_OK);   /* rounds to nearest */
    assert_int_equal(ms, 0u);
    assert_int_equal(fsw_time_ms_of_s(FSW_C(0.0006), &ms), FSW_OK);
    assert_int_equal(ms, 1u);
    /* no uint32_t, not a time: refused with 0 */
    assert_int_equal(fsw_time_ms_of_s(FSW_C(4.3e6), &ms), FSW_ERR_INPUT);
    assert_int_equal(ms, 0u);
    assert_int_equal(fsw_time_ms_of_s(-FSW_C(0.001), &ms), FSW_ERR_INPUT);
    assert_int_equal(fsw_time_ms_of_s((fsw_real_t)test_nan(), &ms), FSW_ERR_INPUT);
    assert_int_equal(fsw_time_ms_of_s((fsw_real_t)test_inf(), &ms), FSW_ERR_INPUT);
    assert_int_equal(fsw_time_ms_of_s(FSW_C(1.0), NULL), FSW_ERR_NULL);
}

static void test_period_must_be_whole_ms(void **st)
{
    static const double ok[] = {0.01, 0.02, 0.1, 0.25, 0.333, 1.0, 2.5, 59.999, 60.0};
    static const double bad[] = {0.0105, 0.1001, 1.0005, 59.9995};
    uint32_t ms;
    size_t i;
    (void)st;
    for (i = 0; i < sizeof ok / sizeof ok[0]; ++i) {
        assert_int_equal(fsw_time_ms_of_s_exact((fsw_real_t)ok[i], &ms), FSW_OK);
        assert_int_equal(ms, (uint32_t)llround(ok[i] * 1000.0));
    }
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        assert_int_equal(fsw_time_ms_of_s_exact((fsw_real_t)bad[i], &ms), FSW_ERR_INPUT);
        assert_int_equal(ms, 0u);
    }
}

/* The period index equals the division for every prior index a caller can hold: the one before,
 * the same, one behind, far behind and ahead (a time that jumped), 0, around 2^32 ms (where the
 * division needs 64 bits) and at the TICK frame's last millisecond. */
static void test_period_index_is_the_division(void **st)
{
    const uint32_t periods[4] = {1u, 1000u, 60000u, 300000u};
    const fsw_time_ms_t ts[8] = {0u, 1u, 59999u, 60000u, UINT64_C(0xFFFFFFFF), UINT64_C(0x100000000),
                                 UINT64_C(0x100000000) + 59999u, FSW_TIME_MS_MAX};
    int i, j, d;
    (void)st;
    for (i = 0; i < 4; ++i) {
        for (j = 0; j < 8; ++j) {
            const fsw_time_ms_t p = periods[i], k = ts[j] / p;
            const fsw_time_ms_t priors[7] = {0u, k, (k > 0u) ? k - 1u : 0u, k + 1u, k / 2u, k + 1000u, k * 2u + 7u};
            for (d = 0; d < 7; ++d) {
                assert_true(fsw_time_period_index(ts[j], priors[d], periods[i]) == k);
            }
        }
    }
    { /* a walk in 1 s steps across a bucket boundary past 2^32 ms, each call given the last result */
        fsw_time_ms_t t = UINT64_C(0x100000000) - 5000u, k = 0u;
        for (d = 0; d < 120; ++d, t += 1000u) {
            k = fsw_time_period_index(t, k, 60000u);
            assert_true(k == t / 60000u);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_span_seconds),
        cmocka_unit_test(test_seconds_to_ms),
        cmocka_unit_test(test_period_must_be_whole_ms),
        cmocka_unit_test(test_period_index_is_the_division),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
