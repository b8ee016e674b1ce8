/* Onboard density proxy (fsw_density.h): the Sun against the 2025 equinoxes
 * and solstices (published instants, to the minute), the proxy's closed forms
 * (scale height, bulge, oblate Earth), and its refusals. How well it follows
 * NRLMSIS is tests/py/test_density_proxy.py. */
#include "fsw_test.h"
#include "fsw_density.h"

#define DEG (3.14159265358979323846 / 180.0)
/* days from J2000.0 of a 2025 instant: day of the year (1-based), hh:mm UTC */
static double days_2025(int doy, int hh, int mm)
{
    return 9131.5 + (double)(doy - 1) + ((double)hh + (double)mm / 60.0) / 24.0;
}

static void sun_ra_dec(double days, double *ra_deg, double *dec_deg)
{
    fsw_vec3_t s;
    assert_int_equal(fsw_density_sun_dir((fsw_real_t)days, &s), FSW_OK);
    assert_close(sqrt((double)fsw_vec3_dot(&s, &s)), 1.0, 16.0 * FSW_TEST_EPS);
    *ra_deg = atan2((double)s.v[1], (double)s.v[0]) / DEG;
    *dec_deg = asin((double)s.v[2]) / DEG;
}

static void test_sun_at_the_2025_seasons(void **st)
{
    /* Equinoxes: declination 0, right ascension 0 / 180 deg; solstices:
     * declination +-obliquity (23.44 deg), RA 90 / -90 deg. The formula is
     * good to about 0.01 deg; a minute of time is 7e-4 deg of longitude and
     * float days resolve 1.4 min here. Tolerances: 0.03 deg in declination,
     * 0.05 deg in RA (RA moves 1.09 times the longitude at the equinoxes). */
    static const struct { int doy, hh, mm; double ra, dec; } k[] = {
        {79, 9, 1, 0.0, 0.0},          /* 2025-03-20 09:01 */
        {172, 2, 42, 90.0, 23.436},    /* 2025-06-21 02:42 */
        {265, 18, 19, 180.0, 0.0},     /* 2025-09-22 18:19 */
        {355, 15, 3, -90.0, -23.436}}; /* 2025-12-21 15:03 */
    size_t i;
    (void)st;
    for (i = 0; i < sizeof k / sizeof k[0]; ++i) {
        double ra, dec, dra;
        sun_ra_dec(days_2025(k[i].doy, k[i].hh, k[i].mm), &ra, &dec);
        dra = fmod(ra - k[i].ra + 540.0, 360.0) - 180.0;
        print_message("2025 day %d %02d:%02d: Sun RA %.4f deg (%+.4f), dec %.4f deg (%+.4f)\n", k[i].doy, k[i].hh,
                      k[i].mm, ra, dra, dec, dec - k[i].dec);
        assert_true(fabs(dra) < 0.05);
        assert_true(fabs(dec - k[i].dec) < 0.03);
    }
}

static void test_proxy_closed_forms(void **st)
{
    /* f = exp(-(h - h_ref)/H) (1 + A cos psi), h over the oblate Earth. Float:
     * the altitude is a difference of radii near 6.7e6 m (ulp 0.5 m), 1e-5 of
     * H; expf and the products add a few ulp. */
    fsw_density_config_t c;
    fsw_vec3_t ax = test_vec(0.0, 1.0, 0.0);
    const double re = FSW_R_EARTH_M_VALUE, fl = FSW_EARTH_FLATTENING_VALUE;
    const double tol = 64.0 * FSW_TEST_EPS + 2e-5 * (sizeof(fsw_real_t) == 4u);
    fsw_real_t f;
    double r0;
    (void)st;
    assert_int_equal(fsw_density_config_default(&c), FSW_OK);
    r0 = re + (double)c.ref_alt_m;
    /* on the equator at h_ref, 90 deg from the bulge: 1 */
    {
        const fsw_vec3_t r = test_vec(r0, 0.0, 0.0);
        assert_int_equal(fsw_density_factor(&c, &r, &ax, &f), FSW_OK);
        assert_close(f, 1.0, tol);
    }
    /* one scale height up: e^-1; on the bulge's axis 1 + A, opposite 1 - A */
    {
        const fsw_vec3_t r = test_vec(r0 + (double)c.scale_height_m, 0.0, 0.0);
        const fsw_vec3_t rb = test_vec(0.0, r0, 0.0), rn = test_vec(0.0, -r0, 0.0);
        assert_int_equal(fsw_density_factor(&c, &r, &ax, &f), FSW_OK);
        assert_close(f, exp(-1.0), tol);
        assert_int_equal(fsw_density_factor(&c, &rb, &ax, &f), FSW_OK);
        assert_close(f, 1.0 + (double)c.bulge_amp, tol);
        assert_int_equal(fsw_density_factor(&c, &rn, &ax, &f), FSW_OK);
        assert_close(f, 1.0 - (double)c.bulge_amp, tol);
    }
    /* over the pole the Earth is 21 km shorter: h_ref there is r = Re (1 - fl) + h_ref */
    {
        const fsw_vec3_t r = test_vec(0.0, 0.0, re * (1.0 - fl) + (double)c.ref_alt_m);
        const fsw_vec3_t r_eq = test_vec(0.0, 0.0, r0);
        assert_int_equal(fsw_density_factor(&c, &r, &ax, &f), FSW_OK);
        assert_close(f, 1.0, tol);
        assert_int_equal(fsw_density_factor(&c, &r_eq, &ax, &f), FSW_OK);
        assert_close(f, exp(-re * fl / (double)c.scale_height_m), tol);
    }
    /* the lag turns the Sun east (counter-clockwise about z) */
    {
        fsw_vec3_t s, b;
        const double d = days_2025(172, 2, 42);
        assert_int_equal(fsw_density_sun_dir((fsw_real_t)d, &s), FSW_OK);
        assert_int_equal(fsw_density_bulge_axis(&c, (fsw_real_t)d, &b), FSW_OK);
        assert_close(atan2((double)b.v[1], (double)b.v[0]) - atan2((double)s.v[1], (double)s.v[0]),
                     (double)c.bulge_lag_rad, 1e-5);
        assert_close(b.v[2], s.v[2], 4.0 * FSW_TEST_EPS);
    }
    /* far above or below, the exponent is held at +-10: finite */
    {
        const fsw_vec3_t lo = test_vec(6.0e6, 0.0, 0.0), hi = test_vec(5.0e7, 0.0, 0.0);
        assert_int_equal(fsw_density_factor(&c, &lo, &ax, &f), FSW_OK);
        assert_close((double)f / exp(10.0), 1.0, tol);
        assert_int_equal(fsw_density_factor(&c, &hi, &ax, &f), FSW_OK);
        assert_close((double)f / exp(-10.0), 1.0, tol);
    }
}

static void test_refusals(void **st)
{
    /* Config out of range, a date beyond +-20000 days, a position or axis
     * not finite or out of range, NULL: refused, the output untouched. */
    fsw_density_config_t c, b;
    const fsw_vec3_t ax = test_vec(0.0, 1.0, 0.0), r = test_vec(6.7e6, 0.0, 0.0);
    const fsw_vec3_t bad_r[] = {test_vec(test_nan(), 0, 0), test_vec(0, test_inf(), 0), test_vec(5.9e6, 0, 0),
                                test_vec(0, 0, 5.1e7)};
    const fsw_vec3_t bad_ax[] = {test_vec(0, test_nan(), 0), test_vec(0, 0.98, 0), test_vec(0, 0, 1.02)};
    const double bad_days[] = {test_nan(), test_inf(), -20001.0, 20001.0};
    fsw_real_t f = FSW_C(42.0);
    fsw_vec3_t s = test_vec(7, 7, 7);
    size_t i;
    (void)st;
    assert_int_equal(fsw_density_config_default(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_density_config_check(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_density_config_default(&c), FSW_OK);
    assert_int_equal(fsw_density_config_check(&c), FSW_OK);
    for (i = 0; i < 9u; ++i) {
        b = c;
        switch (i) {
        case 0: b.enabled = 2u; break;
        case 1: b.scale_height_m = FSW_C(4.9e3); break;
        case 2: b.scale_height_m = (fsw_real_t)test_nan(); break;
        case 3: b.ref_alt_m = FSW_C(2.1e6); break;
        case 4: b.bulge_amp = FSW_C(-0.01); break;
        case 5: b.bulge_amp = FSW_C(0.91); break;
        case 6: b.bulge_lag_rad = FSW_C(3.2); break;
        case 7: b.bulge_lag_rad = (fsw_real_t)test_inf(); break;
        default: b.ref_alt_m = FSW_C(99.0e3); break;
        }
        assert_int_equal(fsw_density_config_check(&b), FSW_ERR_CONFIG);
        assert_int_equal(fsw_density_factor(&b, &r, &ax, &f), FSW_ERR_CONFIG);
        assert_int_equal(fsw_density_bulge_axis(&b, FSW_C(9000.0), &s), FSW_ERR_CONFIG);
    }
    for (i = 0; i < sizeof bad_r / sizeof bad_r[0]; ++i) {
        assert_int_equal(fsw_density_factor(&c, &bad_r[i], &ax, &f), FSW_ERR_INPUT);
    }
    for (i = 0; i < sizeof bad_ax / sizeof bad_ax[0]; ++i) {
        assert_int_equal(fsw_density_factor(&c, &r, &bad_ax[i], &f), FSW_ERR_INPUT);
    }
    for (i = 0; i < sizeof bad_days / sizeof bad_days[0]; ++i) {
        assert_int_equal(fsw_density_sun_dir((fsw_real_t)bad_days[i], &s), FSW_ERR_INPUT);
        assert_int_equal(fsw_density_bulge_axis(&c, (fsw_real_t)bad_days[i], &s), FSW_ERR_INPUT);
    }
    assert_true(f == FSW_C(42.0));
    assert_true(s.v[0] == FSW_C(7.0) && s.v[1] == FSW_C(7.0) && s.v[2] == FSW_C(7.0));
    assert_int_equal(fsw_density_sun_dir(FSW_C(0.0), NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_density_bulge_axis(NULL, FSW_C(0.0), &s), FSW_ERR_NULL);
    assert_int_equal(fsw_density_factor(&c, NULL, &ax, &f), FSW_ERR_NULL);
    assert_int_equal(fsw_density_factor(&c, &r, &ax, NULL), FSW_ERR_NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sun_at_the_2025_seasons),
        cmocka_unit_test(test_proxy_closed_forms),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
