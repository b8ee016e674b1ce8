/* Inclined-dipole field model against independent references:
 *  - the direct dipole's closed form at pole and equator and the paper's (14);
 *  - the spherical-component formula of the degree-1 IGRF potential
 *    (B_r, B_theta, B_phi), evaluated in double, for the tilted dipole with
 *    the Earth rotating. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "fsw_field.h"
#include "fsw_orbit.h"
#include "fsw_math.h"
#include "fsw_time.h"

#define PI 3.14159265358979323846
#define MU FSW_MU_EARTH_M3_S2_VALUE
#define WE 7.2921150e-5

#ifdef FSW_REAL_DOUBLE
#define TOL_REL 1e-10
#else
/* A few tens of float roundings on quantities of order one, and the Earth
 * angle rounded at 6e-8 relative. */
#define TOL_REL 3e-6
#endif

static uint64_t rng_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ULL;
}

static double urand(uint64_t *s)
{
    return (double)(rng_next(s) >> 11) * (1.0 / 9007199254740992.0);
}

static double norm3(const double a[3])
{
    return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

static fsw_vec3_t to_v(const double x[3])
{
    return fsw_vec3((fsw_real_t)x[0], (fsw_real_t)x[1], (fsw_real_t)x[2]);
}

/* Reference: -grad of V = a (a/r)^2 [g10 cos th + (g11 cos ph + h11 sin ph) sin th]
 * in spherical components (th = colatitude, ph = east longitude, Earth-fixed),
 * turned into Cartesian Earth-fixed, then into ECI by Rz(theta_E). Tesla. */
static void ref_dipole_eci(double g10, double g11, double h11, double a, double theta_e, const double r_eci[3],
                           double b_eci[3])
{
    const double ce = cos(theta_e), se = sin(theta_e);
    double x[3], r, th, ph, f, br, bt, bp, b[3];
    /* ECI -> Earth-fixed: Rz(-theta) */
    x[0] = ce * r_eci[0] + se * r_eci[1];
    x[1] = -se * r_eci[0] + ce * r_eci[1];
    x[2] = r_eci[2];
    r = norm3(x);
    th = acos(x[2] / r);
    ph = atan2(x[1], x[0]);
    f = pow(a / r, 3.0);
    br = 2.0 * f * (g10 * cos(th) + (g11 * cos(ph) + h11 * sin(ph)) * sin(th));
    bt = f * (g10 * sin(th) - (g11 * cos(ph) + h11 * sin(ph)) * cos(th));
    bp = f * (g11 * sin(ph) - h11 * cos(ph));
    /* e_r, e_theta (south), e_phi (east) in Earth-fixed Cartesian */
    b[0] = br * sin(th) * cos(ph) + bt * cos(th) * cos(ph) - bp * sin(ph);
    b[1] = br * sin(th) * sin(ph) + bt * cos(th) * sin(ph) + bp * cos(ph);
    b[2] = br * cos(th) - bt * sin(th);
    b_eci[0] = 1e-9 * (ce * b[0] - se * b[1]);
    b_eci[1] = 1e-9 * (se * b[0] + ce * b[1]);
    b_eci[2] = 1e-9 * b[2];
}

static void direct_cfg(fsw_field_config_t *c)
{
    assert_int_equal(fsw_field_config_default(c), FSW_OK);
    c->g11_nT = FSW_C(0.0);
    c->h11_nT = FSW_C(0.0);
}

static void test_defaults_match_interfaces(void **st)
{
    fsw_field_config_t c;
    (void)st;
    assert_int_equal(fsw_field_config_default(&c), FSW_OK);
    assert_true(c.g10_nT == FSW_C(-29350.0) && c.g11_nT == FSW_C(-1410.3) && c.h11_nT == FSW_C(4545.5));
    assert_true(c.r_ref_m == FSW_C(6371.2e3) && FSW_FIELD_EARTH_RATE_RAD_S_VALUE == WE);
    assert_int_equal(fsw_field_config_check(&c), FSW_OK);
}

/* Axial dipole: B = (a/r)^3 [3 (m.u) u - m], m = g10 z: at the north pole
 * B = 2 g10 (a/r)^3 z (downwards, g10 < 0), at the equator B = -g10 (a/r)^3 z
 * (northwards); at the south pole the same ECI vector 2 g10 (a/r)^3 z, which
 * there points up, out of the Earth. */
static void test_direct_dipole_pole_equator(void **st)
{
    fsw_field_config_t c;
    const double a = 6371.2e3, g10 = -29350.0;
    const double rs[] = {6371.2e3, 6711.2e3, 8000.0e3};
    size_t k;
    (void)st;
    direct_cfg(&c);
    for (k = 0; k < 3; ++k) {
        const double f = pow(a / rs[k], 3.0) * 1e-9;
        const double pole[3] = {0.0, 0.0, rs[k]}, spole[3] = {0.0, 0.0, -rs[k]};
        const double eq[3] = {rs[k] * cos(1.0), rs[k] * sin(1.0), 0.0};
        fsw_vec3_t r, b;
        r = to_v(pole);
        assert_int_equal(fsw_field_eci(&c, &r, FSW_C(1234.0), &b), FSW_OK);
        assert_true(fabs((double)b.v[2] - 2.0 * g10 * f) < TOL_REL * fabs(2.0 * g10 * f));
        assert_true(fabs((double)b.v[0]) < TOL_REL * fabs(g10 * f) && fabs((double)b.v[1]) < TOL_REL * fabs(g10 * f));
        r = to_v(spole);
        assert_int_equal(fsw_field_eci(&c, &r, FSW_C(0.0), &b), FSW_OK);
        assert_true(fabs((double)b.v[2] - 2.0 * g10 * f) < TOL_REL * fabs(2.0 * g10 * f));
        r = to_v(eq);
        assert_int_equal(fsw_field_eci(&c, &r, FSW_C(0.0), &b), FSW_OK);
        assert_true(fabs((double)b.v[2] + g10 * f) < TOL_REL * fabs(g10 * f));
        assert_true(fabs((double)b.v[0]) < TOL_REL * fabs(g10 * f) && fabs((double)b.v[1]) < TOL_REL * fabs(g10 * f));
    }
    /* 340 km equator: |B| = 29350 (6371.2/6711.2)^3 = 25.1 uT, the paper's B0 scale */
}

/* The paper's (14): in the orbital frame of a circular orbit, the axial
 * dipole is B0 (cos u sin i, cos i, -2 sin u sin i), B0 = -g10 (a/r)^3. */
static void test_direct_dipole_matches_eq14(void **st)
{
    fsw_field_config_t c;
    const double a = 6371.2e3, R = 6711.2e3;
    const double n = sqrt(MU / (R * R * R));
    const double incs[] = {0.0, 0.3, 51.6 * PI / 180.0, 97.0 * PI / 180.0};
    const double raans[] = {0.0, 1.1, -2.5};
    double worst = 0.0;
    size_t ii, jj;
    int ku;
    (void)st;
    direct_cfg(&c);
    for (ii = 0; ii < 4; ++ii) {
        for (jj = 0; jj < 3; ++jj) {
            for (ku = 0; ku < 24; ++ku) {
                const double inc = incs[ii], raan = raans[jj], u = 2.0 * PI * ku / 24.0 + 0.05;
                const double P[3] = {cos(raan), sin(raan), 0.0};
                const double Q[3] = {-sin(raan) * cos(inc), cos(raan) * cos(inc), sin(inc)};
                const double B0 = 29350.0e-9 * pow(a / R, 3.0);
                const double ref[3] = {B0 * cos(u) * sin(inc), B0 * cos(inc), -2.0 * B0 * sin(u) * sin(inc)};
                double r[3], v[3];
                fsw_vec3_t rv, vv, b;
                fsw_orbit_frame_t fr;
                int k;
                for (k = 0; k < 3; ++k) {
                    r[k] = R * (cos(u) * P[k] + sin(u) * Q[k]);
                    v[k] = R * n * (-sin(u) * P[k] + cos(u) * Q[k]);
                }
                rv = to_v(r);
                vv = to_v(v);
                assert_int_equal(fsw_orbit_frame(&rv, &vv, &fr), FSW_OK);
                /* Earth rotation must not matter for the axial dipole */
                assert_int_equal(fsw_field_orb(&c, &fr, (fsw_time_ms_t)(977000 * ku), &b), FSW_OK);
                for (k = 0; k < 3; ++k) {
                    const double e = fabs((double)b.v[k] - ref[k]) / B0;
                    worst = (e > worst) ? e : worst;
                }
            }
        }
    }
    print_message("direct dipole vs (14): worst component error %.2e of B0\n", worst);
    assert_true(worst < TOL_REL);
}

/* Tilted dipole with Earth rotation vs the spherical-component reference,
 * at random points of 300..2000 km altitude and random times up to 12 h. */
static void test_inclined_dipole_vs_spherical_reference(void **st)
{
    fsw_field_config_t c;
    uint64_t seed = 0xfeedULL;
    double worst = 0.0;
    int k;
    (void)st;
    assert_int_equal(fsw_field_config_default(&c), FSW_OK);
    c.earth_rot_angle0_rad = FSW_C(1.3);
    for (k = 0; k < 500; ++k) {
        const double rr = 6.671e6 + 1.7e6 * urand(&seed);
        const double cth = 2.0 * urand(&seed) - 1.0, lam = 2.0 * PI * urand(&seed);
        const double r[3] = {rr * sqrt(1 - cth * cth) * cos(lam), rr * sqrt(1 - cth * cth) * sin(lam), rr * cth};
        const double t = 43200.0 * urand(&seed);
        fsw_vec3_t rv = to_v(r), b;
        double ref[3], bn, e = 0.0;
        int i;
        /* the reference takes the float-rounded position and time, so that
         * only the model's own arithmetic is compared */
        const double rf[3] = {(double)rv.v[0], (double)rv.v[1], (double)rv.v[2]};
        const double tf = (double)(fsw_real_t)t;
        ref_dipole_eci(-29350.0, -1410.3, 4545.5, 6371.2e3, 1.3 + WE * tf, rf, ref);
        assert_int_equal(fsw_field_eci(&c, &rv, (fsw_real_t)t, &b), FSW_OK);
        bn = norm3(ref);
        for (i = 0; i < 3; ++i) {
            e += ((double)b.v[i] - ref[i]) * ((double)b.v[i] - ref[i]);
        }
        e = sqrt(e) / bn;
        worst = (e > worst) ? e : worst;
    }
    print_message("inclined dipole vs spherical reference: worst relative error %.2e\n", worst);
    assert_true(worst < TOL_REL);
}

/* Earth rotation: an Earth-fixed point sees the same field at any time; a
 * fixed ECI point sees the tilted field repeat after one sidereal turn
 * (2 pi / w_E) and differ half a turn later. theta0 shifts time. */
static void test_earth_rotation(void **st)
{
    fsw_field_config_t c;
    const double R = 6.8e6, lat = 0.3, lon = 2.0;
    const double t1 = 5000.0;
    fsw_vec3_t r0, r1, b0, b1, b2, b3;
    double th = WE * t1, x[3];
    int i;
    (void)st;
    assert_int_equal(fsw_field_config_default(&c), FSW_OK);
    x[0] = R * cos(lat) * cos(lon);
    x[1] = R * cos(lat) * sin(lon);
    x[2] = R * sin(lat);
    r0 = to_v(x); /* Earth-fixed = ECI at t = 0 */
    r1 = fsw_vec3((fsw_real_t)(cos(th) * x[0] - sin(th) * x[1]), (fsw_real_t)(sin(th) * x[0] + cos(th) * x[1]),
                  (fsw_real_t)x[2]);
    assert_int_equal(fsw_field_eci(&c, &r0, FSW_C(0.0), &b0), FSW_OK);
    assert_int_equal(fsw_field_eci(&c, &r1, (fsw_real_t)t1, &b1), FSW_OK);
    /* b1 must be b0 rotated by Rz(th) */
    {
        const double e0 = (double)b1.v[0] - (cos(th) * (double)b0.v[0] - sin(th) * (double)b0.v[1]);
        const double e1 = (double)b1.v[1] - (sin(th) * (double)b0.v[0] + cos(th) * (double)b0.v[1]);
        const double e2 = (double)b1.v[2] - (double)b0.v[2];
        const double bn = (double)fsw_vec3_norm(&b0);
        assert_true(sqrt(e0 * e0 + e1 * e1 + e2 * e2) < 4.0 * TOL_REL * bn);
    }
    /* theta0 = w t1 at t = 0 equals theta0 = 0 at t = t1 */
    c.earth_rot_angle0_rad = (fsw_real_t)th;
    assert_int_equal(fsw_field_eci(&c, &r1, FSW_C(0.0), &b2), FSW_OK);
    for (i = 0; i < 3; ++i) {
        assert_true(fabs((double)b2.v[i] - (double)b1.v[i]) < 4.0 * TOL_REL * (double)fsw_vec3_norm(&b1));
    }
    /* half a sidereal turn later the tilt has swung to the other side */
    c.earth_rot_angle0_rad = FSW_C(0.0);
    assert_int_equal(fsw_field_eci(&c, &r0, (fsw_real_t)(PI / WE), &b3), FSW_OK);
    {
        double d = 0.0;
        for (i = 0; i < 3; ++i) {
            d += ((double)b3.v[i] - (double)b0.v[i]) * ((double)b3.v[i] - (double)b0.v[i]);
        }
        /* tilt ~9.7 deg: the direction swings by ~2 x 9.7 deg, |dB| > 0.2 |B| */
        assert_true(sqrt(d) > 0.2 * (double)fsw_vec3_norm(&b0));
    }
}

/* The flight path (integer mission time) against the double reference at 1,
 * 30, 365 and 3650 days: the angle is reduced in fixed point, so the float
 * build keeps float accuracy of the field at every one of them, and the angle
 * itself is within 3e-7 rad of theta0 + rate t (float resolution at pi). The
 * double build shows the fixed point's own limit: the rate rounded to 2^-64
 * turn per ms, 0.4 unit x 3.15e11 ms = 4.3e-8 rad at 3650 days. In float
 * seconds the angle was off by 1.3e-3 rad at 3650 days, 7e-5 rad at 365 days
 * (t rounded to ulp(3e8) = 32 s, rate t at ulp(2.3e4), the float rate's
 * 4.6e-8 relative error), and the seconds API refuses t > 1e8 s (3.2 years).
 * Also the seconds API against it at 12 h, and the last bit: t and t + 1 s at
 * 3650 days differ by rate x 1 s. */
static void test_mission_time_angle_after_years(void **st)
{
    static const uint64_t days[] = {0u, 1u, 30u, 365u, 3650u};
    fsw_field_config_t c;
    const double x[3] = {4.0e6, -3.0e6, 4.5e6};
    fsw_vec3_t r = to_v(x), b, b_s;
    double worst_b = 0.0, worst_a = 0.0;
    size_t i;
    int j;
    (void)st;
    assert_int_equal(fsw_field_config_default(&c), FSW_OK);
    c.earth_rot_angle0_rad = FSW_C(1.3);
    for (i = 0; i < sizeof days / sizeof days[0]; ++i) {
        for (j = 0; j < 4; ++j) {
            const uint64_t t_ms = days[i] * UINT64_C(86400000) + (uint64_t)j * UINT64_C(3599999) + 17u;
            /* reference angle: t split into whole days (exact) and the rest */
            const double t_d = (double)(t_ms / UINT64_C(86400000)), t_r = (double)(t_ms % UINT64_C(86400000)) / 1000.0;
            const double th = fmod(1.3 + WE * 86400.0 * t_d + WE * t_r, 2.0 * PI);
            double ref[3], e = 0.0, da;
            int k;
            ref_dipole_eci(-29350.0, -1410.3, 4545.5, 6371.2e3, th, x, ref);
            assert_int_equal(fsw_field_eci_at(&c, &r, t_ms, &b), FSW_OK);
            for (k = 0; k < 3; ++k) {
                e += ((double)b.v[k] - ref[k]) * ((double)b.v[k] - ref[k]);
            }
            e = sqrt(e) / norm3(ref);
            worst_b = (e > worst_b) ? e : worst_b;
            da = fabs(remainder((double)fsw_field_earth_angle(&c, t_ms) - th, 2.0 * PI));
            worst_a = (da > worst_a) ? da : worst_a;
        }
    }
    print_message("mission time 0..3650 days: worst angle error %.2e rad, worst field error %.2e relative\n",
                  worst_a, worst_b);
#ifdef FSW_REAL_DOUBLE
    assert_true(worst_a < 6e-8 && worst_b < 1e-7);
#else
    assert_true(worst_a < 3e-7 && worst_b < 3e-6);
#endif
    /* the seconds API (ground tools) agrees at 12 h */
    assert_int_equal(fsw_field_eci(&c, &r, FSW_C(43200.0), &b_s), FSW_OK);
    assert_int_equal(fsw_field_eci_at(&c, &r, UINT64_C(43200000), &b), FSW_OK);
    for (j = 0; j < 3; ++j) {
        assert_true(fabs((double)b.v[j] - (double)b_s.v[j]) < TOL_REL * (double)fsw_vec3_norm(&b));
    }
    /* one ms at 3650 days still turns the Earth by rate x 1 ms (7.3e-8 rad) */
    {
        const uint64_t t = UINT64_C(3650) * UINT64_C(86400000) + 123u;
        const double d = remainder((double)fsw_field_earth_angle(NULL, t + 1000u) -
                                   (double)fsw_field_earth_angle(NULL, t), 2.0 * PI);
        assert_true(fabs(d - WE) < 4e-7);
    }
}

/* Long mission times: the angle reduction keeps float sin/cos on [-pi, pi];
 * at t = 3e6 s (35 days) the float time itself rounds to 0.25 s (2e-5 rad). */
static void test_long_time_reduction(void **st)
{
    fsw_field_config_t c;
    const double x[3] = {4.0e6, -3.0e6, 4.5e6};
    const double t = 3.0e6;
    fsw_vec3_t r = to_v(x), b;
    double ref[3], e = 0.0;
    int i;
    (void)st;
    assert_int_equal(fsw_field_config_default(&c), FSW_OK);
    ref_dipole_eci(-29350.0, -1410.3, 4545.5, 6371.2e3, WE * (double)(fsw_real_t)t, x, ref);
    assert_int_equal(fsw_field_eci(&c, &r, (fsw_real_t)t, &b), FSW_OK);
    for (i = 0; i < 3; ++i) {
        e += ((double)b.v[i] - ref[i]) * ((double)b.v[i] - ref[i]);
    }
    e = sqrt(e) / norm3(ref);
    print_message("t = 3e6 s: relative error %.2e\n", e);
#ifdef FSW_REAL_DOUBLE
    assert_true(e < 1e-9);
#else
    /* w t = 219 rad in float: 1.5e-5 rad rounding, times the 0.17 tilt
     * lever, plus the reduction's 2 pi k rounding (~2e-5): 1e-5 bound */
    assert_true(e < 1e-5);
#endif
}

static void test_bad_inputs(void **st)
{
    fsw_field_config_t c, bad;
    fsw_orbit_frame_t fr;
    const fsw_vec3_t ok = fsw_vec3(FSW_C(6.7e6), FSW_C(0.0), FSW_C(0.0));
    const fsw_vec3_t vv = fsw_vec3(FSW_C(0.0), FSW_C(7.7e3), FSW_C(0.0));
    const fsw_vec3_t bads[] = {fsw_vec3((fsw_real_t)NAN, FSW_C(0.0), FSW_C(0.0)),
                               fsw_vec3(FSW_C(0.0), (fsw_real_t)INFINITY, FSW_C(0.0)),
                               fsw_vec3(FSW_C(1.0e6), FSW_C(0.0), FSW_C(0.0)),
                               fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0)),
                               fsw_vec3(FSW_C(3.0e8), FSW_C(0.0), FSW_C(0.0))};
    fsw_vec3_t b;
    size_t i;
    (void)st;
    assert_int_equal(fsw_field_config_default(&c), FSW_OK);
    for (i = 0; i < sizeof bads / sizeof bads[0]; ++i) {
        b = fsw_vec3(FSW_C(1.0), FSW_C(1.0), FSW_C(1.0));
        assert_int_equal(fsw_field_eci(&c, &bads[i], FSW_C(0.0), &b), FSW_ERR_INPUT);
        assert_true(b.v[0] == FSW_C(0.0) && b.v[1] == FSW_C(0.0) && b.v[2] == FSW_C(0.0));
    }
    assert_int_equal(fsw_field_eci(&c, &ok, (fsw_real_t)NAN, &b), FSW_ERR_INPUT);
    assert_int_equal(fsw_field_eci(&c, &ok, (fsw_real_t)INFINITY, &b), FSW_ERR_INPUT);
    assert_int_equal(fsw_field_eci(&c, &ok, FSW_C(2e8), &b), FSW_ERR_INPUT);
    assert_int_equal(fsw_field_eci(NULL, &ok, FSW_C(0.0), &b), FSW_ERR_NULL);
    assert_int_equal(fsw_field_eci(&c, &ok, FSW_C(0.0), NULL), FSW_ERR_NULL);
    bad = c;
    bad.g10_nT = (fsw_real_t)NAN;
    assert_int_equal(fsw_field_config_check(&bad), FSW_ERR_CONFIG);
    assert_int_equal(fsw_field_eci(&bad, &ok, FSW_C(0.0), &b), FSW_ERR_CONFIG);
    bad = c;
    bad.r_ref_m = FSW_C(1.0);
    assert_int_equal(fsw_field_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.g10_nT = FSW_C(0.0);
    bad.g11_nT = FSW_C(0.0);
    bad.h11_nT = FSW_C(0.0);
    assert_int_equal(fsw_field_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.earth_rot_angle0_rad = FSW_C(1001.0);
    assert_int_equal(fsw_field_config_check(&bad), FSW_ERR_CONFIG);
    assert_int_equal(fsw_field_eci_at(&bad, &ok, 0u, &b), FSW_ERR_CONFIG);
    assert_int_equal(fsw_orbit_frame(&ok, &vv, &fr), FSW_OK);
    assert_int_equal(fsw_field_orb(&c, &fr, 10000u, &b), FSW_OK);
    /* any mission time is a time: the end of the representation too */
    assert_int_equal(fsw_field_orb(&c, &fr, FSW_TIME_MS_MAX, &b), FSW_OK);
    assert_true(isfinite((double)b.v[0]) && isfinite((double)b.v[1]) && isfinite((double)b.v[2]));
    for (i = 0; i < sizeof bads / sizeof bads[0]; ++i) {
        b = fsw_vec3(FSW_C(1.0), FSW_C(1.0), FSW_C(1.0));
        assert_int_equal(fsw_field_eci_at(&c, &bads[i], 0u, &b), FSW_ERR_INPUT);
        assert_true(b.v[0] == FSW_C(0.0) && b.v[1] == FSW_C(0.0) && b.v[2] == FSW_C(0.0));
    }
    fr.r_eci_m = bads[2];
    assert_int_equal(fsw_field_orb(&c, &fr, 0u, &b), FSW_ERR_INPUT);
    assert_true(b.v[0] == FSW_C(0.0) && b.v[1] == FSW_C(0.0) && b.v[2] == FSW_C(0.0));
    assert_int_equal(fsw_field_orb(&c, NULL, 0u, &b), FSW_ERR_NULL);
    assert_int_equal(fsw_field_eci_at(NULL, &ok, 0u, &b), FSW_ERR_NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_match_interfaces),
        cmocka_unit_test(test_direct_dipole_pole_equator),
        cmocka_unit_test(test_direct_dipole_matches_eq14),
        cmocka_unit_test(test_inclined_dipole_vs_spherical_reference),
        cmocka_unit_test(test_earth_rotation),
        cmocka_unit_test(test_long_time_reduction),
        cmocka_unit_test(test_mission_time_angle_after_years),
        cmocka_unit_test(test_bad_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
