/* Orbital frame (interfaces.md conventions) and two-body propagation.
 * References are closed forms evaluated in double in the test. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "fsw_orbit.h"
#include "fsw_math.h"

#define MU FSW_MU_EARTH_M3_S2_VALUE
#define RE 6378137.0
#define PI 3.14159265358979323846

#ifdef FSW_REAL_DOUBLE
#define TOL_UNIT 1e-12   /* orthonormality */
#define TOL_REL 1e-12    /* relative, scalar quantities */
#else
/* float: 2^-24 = 6e-8 per rounding, a few dozen roundings per entry */
#define TOL_UNIT 2e-6
#define TOL_REL 2e-6
#endif

/* Circular orbit of radius a, inclination i, RAAN raan, argument of latitude u. */
static void circ_state(double a, double inc, double raan, double u, double r[3], double v[3])
{
    const double n = sqrt(MU / (a * a * a));
    const double P[3] = {cos(raan), sin(raan), 0.0};
    const double Q[3] = {-sin(raan) * cos(inc), cos(raan) * cos(inc), sin(inc)};
    int k;
    for (k = 0; k < 3; ++k) {
        r[k] = a * (cos(u) * P[k] + sin(u) * Q[k]);
        v[k] = a * n * (-sin(u) * P[k] + cos(u) * Q[k]);
    }
}

static fsw_vec3_t to_v(const double x[3])
{
    return fsw_vec3((fsw_real_t)x[0], (fsw_real_t)x[1], (fsw_real_t)x[2]);
}

/* xorshift64*: the test's own seeded generator (no global state). */
static double urand(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return (double)((*s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}

static void test_frame_orthonormal_and_axes(void **st)
{
    uint64_t seed = 0x1234567ULL;
    int trial;
    (void)st;
    for (trial = 0; trial < 200; ++trial) {
        double r[3], v[3], rn, vn;
        fsw_orbit_frame_t f;
        fsw_vec3_t rv, vv;
        int i, j;
        const double a = RE + 300e3 + 1500e3 * urand(&seed);
        circ_state(a, PI * urand(&seed), 2.0 * PI * urand(&seed), 2.0 * PI * urand(&seed), r, v);
        /* Make it eccentric: scale speed by 0.95..1.05 and tilt it a little radially. */
        for (i = 0; i < 3; ++i) {
            v[i] = v[i] * (0.95 + 0.1 * urand(&seed)) + 200.0 * (urand(&seed) - 0.5) * r[i] / a;
        }
        rv = to_v(r);
        vv = to_v(v);
        assert_int_equal(fsw_orbit_frame(&rv, &vv, &f), FSW_OK);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                const double d = (double)(f.A_orb_eci.m[i][0] * f.A_orb_eci.m[j][0] +
                                          f.A_orb_eci.m[i][1] * f.A_orb_eci.m[j][1] +
                                          f.A_orb_eci.m[i][2] * f.A_orb_eci.m[j][2]);
                assert_true(fabs(d - (i == j ? 1.0 : 0.0)) < TOL_UNIT);
            }
        }
        {
            /* right-handed: x . (y x z) = +1 */
            const fsw_mat3_t *A = &f.A_orb_eci;
            const double det = (double)(A->m[0][0] * (A->m[1][1] * A->m[2][2] - A->m[1][2] * A->m[2][1]) -
                                        A->m[0][1] * (A->m[1][0] * A->m[2][2] - A->m[1][2] * A->m[2][0]) +
                                        A->m[0][2] * (A->m[1][0] * A->m[2][1] - A->m[1][1] * A->m[2][0]));
            assert_true(fabs(det - 1.0) < 4.0 * TOL_UNIT);
        }
        rn = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        vn = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        /* z along r; y normal to r and v; x has the velocity's sign (along-track) */
        for (i = 0; i < 3; ++i) {
            assert_true(fabs((double)f.A_orb_eci.m[2][i] - r[i] / rn) < TOL_UNIT);
        }
        {
            double yr = 0, yv = 0, xv = 0;
            for (i = 0; i < 3; ++i) {
                yr += (double)f.A_orb_eci.m[1][i] * r[i] / rn;
                yv += (double)f.A_orb_eci.m[1][i] * v[i] / vn;
                xv += (double)f.A_orb_eci.m[0][i] * v[i] / vn;
            }
            assert_true(fabs(yr) < TOL_UNIT && fabs(yv) < TOL_UNIT);
            assert_true(xv > 0.9);
        }
        assert_true(fabs((double)f.r_m - rn) < TOL_REL * rn);
        assert_true(fabs((double)f.speed_m_s - vn) < TOL_REL * vn);
        assert_true(fabs((double)f.n2_rad2_s2 - MU / (rn * rn * rn)) < 4.0 * TOL_REL * MU / (rn * rn * rn));
    }
}

/* The frame turns at +omega0 about its own +y (the paper's (0, w0, 0)):
 * d/dt A_orb_eci = -[w x] A_orb_eci with w in orbital axes; measured by a
 * central difference of frames built from the closed-form circular orbit. */
static void test_frame_rate_sign(void **st)
{
    const double a = RE + 340e3, inc = 51.6 * PI / 180.0, raan = 0.7;
    const double n = sqrt(MU / (a * a * a));
    const double dt = 5.0;
    double rm[3], vm[3], rp[3], vp[3], r0[3], v0[3];
    fsw_orbit_frame_t fm, fp, f0;
    fsw_vec3_t x1, x2;
    double W[3][3], w[3];
    int i, j, k;
    (void)st;
    circ_state(a, inc, raan, 1.0 - n * dt, rm, vm);
    circ_state(a, inc, raan, 1.0 + n * dt, rp, vp);
    circ_state(a, inc, raan, 1.0, r0, v0);
    x1 = to_v(rm); x2 = to_v(vm);
    assert_int_equal(fsw_orbit_frame(&x1, &x2, &fm), FSW_OK);
    x1 = to_v(rp); x2 = to_v(vp);
    assert_int_equal(fsw_orbit_frame(&x1, &x2, &fp), FSW_OK);
    x1 = to_v(r0); x2 = to_v(v0);
    assert_int_equal(fsw_orbit_frame(&x1, &x2, &f0), FSW_OK);
    /* W = -(dA/dt) A^T = [w x] */
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            double s = 0.0;
            for (k = 0; k < 3; ++k) {
                const double d = ((double)fp.A_orb_eci.m[i][k] - (double)fm.A_orb_eci.m[i][k]) / (2.0 * dt);
                s += d * (double)f0.A_orb_eci.m[j][k];
            }
            W[i][j] = -s;
        }
    }
    w[0] = W[2][1];
    w[1] = W[0][2];
    w[2] = W[1][0];
    print_message("orbit frame rate from finite difference: (%.3e, %.6e, %.3e) rad/s, omega0 %.6e, n %.6e\n",
                  w[0], w[1], w[2], (double)f0.omega0_rad_s, n);
    assert_true(w[1] > 0.0);
    /* float frames differ by ~1e-3 rad over 10 s against rounding ~1e-7: 1e-4 relative */
    assert_true(fabs(w[1] - n) < 2e-4 * n);
    assert_true(fabs(w[0]) < 2e-4 * n && fabs(w[2]) < 2e-4 * n);
    assert_true(fabs((double)f0.omega0_rad_s - n) < 4.0 * TOL_REL * n);
}

static void test_frame_rejects_bad_input(void **st)
{
    const fsw_real_t nan = (fsw_real_t)NAN, inf = (fsw_real_t)INFINITY;
    const fsw_vec3_t r_ok = fsw_vec3(FSW_C(6.7e6), FSW_C(0.0), FSW_C(0.0));
    const fsw_vec3_t v_ok = fsw_vec3(FSW_C(0.0), FSW_C(7.7e3), FSW_C(0.0));
    const fsw_vec3_t bad_r[] = {
        fsw_vec3(nan, FSW_C(0.0), FSW_C(0.0)), fsw_vec3(inf, FSW_C(0.0), FSW_C(0.0)),
        fsw_vec3(FSW_C(5.9e6), FSW_C(0.0), FSW_C(0.0)), fsw_vec3(FSW_C(2e8), FSW_C(0.0), FSW_C(0.0)),
        fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0))};
    const fsw_vec3_t bad_v[] = {
        fsw_vec3(FSW_C(0.0), nan, FSW_C(0.0)), fsw_vec3(FSW_C(0.0), -inf, FSW_C(0.0)),
        fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0)), fsw_vec3(FSW_C(0.0), FSW_C(2e4), FSW_C(0.0)),
        fsw_vec3(FSW_C(7.7e3), FSW_C(0.0), FSW_C(0.0)) /* purely radial: no orbit normal */};
    fsw_orbit_frame_t f, ref;
    size_t i;
    (void)st;
    memset(&ref, 0x5a, sizeof ref);
    for (i = 0; i < sizeof bad_r / sizeof bad_r[0]; ++i) {
        f = ref;
        assert_int_equal(fsw_orbit_frame(&bad_r[i], &v_ok, &f), FSW_ERR_INPUT);
        assert_memory_equal(&f, &ref, sizeof f);
    }
    for (i = 0; i < sizeof bad_v / sizeof bad_v[0]; ++i) {
        f = ref;
        assert_int_equal(fsw_orbit_frame(&r_ok, &bad_v[i], &f), FSW_ERR_INPUT);
        assert_memory_equal(&f, &ref, sizeof f);
    }
    assert_int_equal(fsw_orbit_frame(NULL, &v_ok, &f), FSW_ERR_NULL);
    assert_int_equal(fsw_orbit_frame(&r_ok, NULL, &f), FSW_ERR_NULL);
    assert_int_equal(fsw_orbit_frame(&r_ok, &v_ok, NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_orbit_frame(&r_ok, &v_ok, &f), FSW_OK);
}

/* Propagation in 1 s steps (as the cycle does between GNSS fixes) against
 * the closed-form circular orbit. */
static void test_propagate_matches_circular_orbit(void **st)
{
    const double a = RE + 340e3, inc = 51.6 * PI / 180.0, raan = -1.2, u0 = 0.4;
    const double n = sqrt(MU / (a * a * a));
    double r[3], v[3], err = 0.0, verr = 0.0;
    fsw_vec3_t rv, vv;
    int k, i;
    (void)st;
    circ_state(a, inc, raan, u0, r, v);
    rv = to_v(r);
    vv = to_v(v);
    for (k = 1; k <= 600; ++k) {
        assert_int_equal(fsw_orbit_propagate(&rv, &vv, FSW_C(1.0)), FSW_OK);
    }
    circ_state(a, inc, raan, u0 + n * 600.0, r, v);
    for (i = 0; i < 3; ++i) {
        err += ((double)rv.v[i] - r[i]) * ((double)rv.v[i] - r[i]);
        verr += ((double)vv.v[i] - v[i]) * ((double)vv.v[i] - v[i]);
    }
    err = sqrt(err);
    verr = sqrt(verr);
    print_message("600 x 1 s propagation: position error %.3f m, velocity error %.2e m/s\n", err, verr);
#ifdef FSW_REAL_DOUBLE
    assert_true(err < 1e-3);
#else
    /* float: |r| = 6.7e6 m has a 0.5 m ulp, so every step rounds r (and v
     * by 5e-4 m/s); 600 such roundings random-walk into position as ~10 m
     * (measured 8.6 m). 40 m bounds that with margin and is still 250 times
     * below the 10 km that would move the field model by 0.5 %. */
    assert_true(err < 40.0);
#endif
    /* One 600 s call (60 internal 10 s steps) */
    circ_state(a, inc, raan, u0, r, v);
    rv = to_v(r);
    vv = to_v(v);
    assert_int_equal(fsw_orbit_propagate(&rv, &vv, FSW_C(600.0)), FSW_OK);
    circ_state(a, inc, raan, u0 + n * 600.0, r, v);
    err = 0.0;
    for (i = 0; i < 3; ++i) {
        err += ((double)rv.v[i] - r[i]) * ((double)rv.v[i] - r[i]);
    }
    err = sqrt(err);
    print_message("1 x 600 s propagation: position error %.3f m\n", err);
#ifdef FSW_REAL_DOUBLE
    assert_true(err < 1e-2); /* RK4 10 s steps: (n h)^5 r ~ 1e-3 m per step */
#else
    assert_true(err < 10.0); /* 60 roundings of r and v (measured 1.4 m) */
#endif
}

static void test_propagate_rejects_bad_input(void **st)
{
    fsw_vec3_t r = fsw_vec3(FSW_C(6.7e6), FSW_C(0.0), FSW_C(0.0));
    fsw_vec3_t v = fsw_vec3(FSW_C(0.0), FSW_C(7.7e3), FSW_C(0.0));
    const fsw_vec3_t r0 = r, v0 = v;
    (void)st;
    assert_int_equal(fsw_orbit_propagate(&r, &v, (fsw_real_t)NAN), FSW_ERR_INPUT);
    assert_int_equal(fsw_orbit_propagate(&r, &v, FSW_C(-1.0)), FSW_ERR_INPUT);
    assert_int_equal(fsw_orbit_propagate(&r, &v, FSW_C(601.0)), FSW_ERR_INPUT);
    assert_memory_equal(&r, &r0, sizeof r);
    assert_memory_equal(&v, &v0, sizeof v);
    v.v[1] = (fsw_real_t)INFINITY;
    assert_int_equal(fsw_orbit_propagate(&r, &v, FSW_C(1.0)), FSW_ERR_INPUT);
    assert_int_equal(fsw_orbit_propagate(NULL, &v, FSW_C(1.0)), FSW_ERR_NULL);
    v = v0;
    assert_int_equal(fsw_orbit_propagate(&r, &v, FSW_C(0.0)), FSW_OK);
    assert_memory_equal(&r, &r0, sizeof r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_frame_orthonormal_and_axes),
        cmocka_unit_test(test_frame_rate_sign),
        cmocka_unit_test(test_frame_rejects_bad_input),
        cmocka_unit_test(test_propagate_matches_circular_orbit),
        cmocka_unit_test(test_propagate_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
