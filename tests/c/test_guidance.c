/* Drag-angle guidance (1)-(5): orbit rates, C1, u_max, the closed-form HCW
 * check of (5), allocation through (1), extreme attitudes, target
 * quaternion, alpha of an attitude, timing, faults. Also the orbital-frame
 * convention: the frame turns at +w0 about +y. */
#include "fsw_test.h"
#include "fsw_guidance.h"
#include "fsw_target.h"
#include "fsw_libm.h"

#define MU TEST_MU_M3_S2

static fsw_guid_state_t make(const fsw_guid_config_t *c)
{
    fsw_guid_state_t s;
    assert_int_equal(fsw_guid_init(&s, c), FSW_OK);
    return s;
}

static fsw_guid_in_t rel_in(double t, const double pos[3], const double vel[3], double r_m)
{
    fsw_guid_in_t in;
    in.t_ms = test_ms(t);
    in.rel_valid = true;
    in.rel_pos_m = test_vec(pos[0], pos[1], pos[2]);
    in.rel_vel_m_s = test_vec(vel[0], vel[1], vel[2]);
    in.executing = true;
    in.r_valid = true;
    in.r_norm_m = (fsw_real_t)r_m;
    return in;
}

/* HCW with constant u along x (paper (2)), in double. The paper lists the
 * constants of the free motion; with u != 0 the initial conditions need
 * C2 = zdot0/w - 2u/w^2 (and x gains 4u/w^2 - 3 u t^2 / 2), as derived in
 * docs/fsw-guidance.md and checked by test_closed_form_solves_hcw. */
typedef struct { double x, z, xd, zd; } hcw_t;

static hcw_t hcw_const_u(double w, double u, double x0, double z0, double xd0, double zd0, double t)
{
    const double C1 = xd0 / w + 2.0 * z0;
    const double C2 = zd0 / w - 2.0 * u / (w * w);
    const double C3 = -3.0 * z0 - 2.0 * xd0 / w;
    const double C4 = x0 - 2.0 * zd0 / w;
    const double s = sin(w * t), c = cos(w * t);
    hcw_t h;
    h.x = -3.0 * C1 * w * t + 2.0 * C2 * c - 2.0 * C3 * s + C4 + 4.0 * u / (w * w) - 1.5 * t * t * u;
    h.z = 2.0 * C1 + C2 * s + C3 * c + 2.0 * t * u / w;
    h.xd = -3.0 * C1 * w - 2.0 * C2 * w * s - 2.0 * C3 * w * c - 3.0 * t * u;
    h.zd = C2 * w * c - C3 * w * s + 2.0 * u / w;
    return h;
}

static void test_closed_form_solves_hcw(void **st)
{
    /* The reference itself: initial conditions reproduced, and
     * xdd + 2 w zd = u, zdd - 2 w xd - 3 w^2 z = 0 by central differences. */
    test_rng_t r = test_rng(51);
    const double w = 1.15e-3, h = 1.0;
    int k;
    for (k = 0; k < 50; ++k) {
        const double x0 = test_rng_range(&r, -500, 500), z0 = test_rng_range(&r, -50, 50);
        const double xd0 = test_rng_range(&r, -0.05, 0.05), zd0 = test_rng_range(&r, -0.05, 0.05);
        const double u = test_rng_range(&r, -4e-6, 4e-6), t = test_rng_range(&r, 10, 5000);
        const hcw_t a = hcw_const_u(w, u, x0, z0, xd0, zd0, 0.0);
        const hcw_t m = hcw_const_u(w, u, x0, z0, xd0, zd0, t - h), c = hcw_const_u(w, u, x0, z0, xd0, zd0, t),
                    p = hcw_const_u(w, u, x0, z0, xd0, zd0, t + h);
        const double xdd = (p.x - 2 * c.x + m.x) / (h * h), zdd = (p.z - 2 * c.z + m.z) / (h * h);
        assert_close(a.x, x0, 1e-9);
        assert_close(a.z, z0, 1e-10);
        assert_close(a.xd, xd0, 1e-13);
        assert_close(a.zd, zd0, 1e-13);
        /* Central differences: truncation h^2/6 |f'''| (first) and h^2/12
         * |f''''| (second derivative), with the oscillating terms' amplitude
         * K = 2 (|C2| + |C3|) (terms in u have no third derivative), plus
         * rounding of O(1e3 m) values: 1e-12 / h^2. */
        {
            const double K = 2.0 * (fabs(zd0 / w - 2.0 * u / (w * w)) + fabs(3.0 * z0 + 2.0 * xd0 / w));
            const double tol1 = h * h / 6.0 * K * w * w * w + 1e-12;
            const double tol2 = h * h / 12.0 * K * w * w * w * w + 1e-12 / (h * h) + 2.0 * w * tol1;
            assert_close((p.x - m.x) / (2 * h), c.xd, tol1);
            assert_close((p.z - m.z) / (2 * h), c.zd, tol1);
            assert_close(xdd + 2 * w * c.zd, u, tol2);
            assert_close(zdd - 2 * w * c.xd - 3 * w * w * c.z, 0.0, tol2 + 3 * w * w * 1e-12);
        }
    }
}

static void test_orbit_rates(void **st)
{
    fsw_real_t w, v;
    const double radii[] = {6.6e6, 6.711e6, 7.0e6, 4.2e7};
    size_t i;
    for (i = 0; i < sizeof radii / sizeof radii[0]; ++i) {
        assert_int_equal(fsw_guid_orbit_rates((fsw_real_t)radii[i], &w, &v), FSW_OK);
        /* sqrt and two divisions: 4 eps relative */
        assert_close(w, sqrt(MU / pow((double)(fsw_real_t)radii[i], 3)), 4 * FSW_TEST_EPS * 1.2e-3);
        assert_close(v, sqrt(MU / (double)(fsw_real_t)radii[i]), 4 * FSW_TEST_EPS * 8e3);
    }
    /* Table 1: V = 7.69 km/s at 340 km (the paper rounds with R_E ~ 6400 km) */
    assert_int_equal(fsw_guid_orbit_rates(FSW_C(6.711e6), &w, &v), FSW_OK);
    assert_close(v, 7.69e3, 0.03e3);
    /* bad radii: nominal values and an error */
    assert_int_equal(fsw_guid_orbit_rates((fsw_real_t)test_nan(), &w, &v), FSW_ERR_INPUT);
    assert_close(v, sqrt(MU / (FSW_R_EARTH_M_VALUE + FSW_PAPER_ALTITUDE_M_VALUE)), 4 * FSW_TEST_EPS * 8e3);
    assert_int_equal(fsw_guid_orbit_rates(FSW_C(1.0), &w, &v), FSW_ERR_INPUT);
    assert_int_equal(fsw_guid_orbit_rates((fsw_real_t)test_inf(), &w, &v), FSW_ERR_INPUT);
    assert_true(isfinite((double)w) && isfinite((double)v));
    assert_int_equal(fsw_guid_orbit_rates(FSW_C(7e6), NULL, &v), FSW_ERR_NULL);
}

static void test_u_max_table1(void **st)
{
    /* Ca rho V^2 dS / (2 m) = 2 * 1e-11 * V^2 * 0.02 / 6 ~ 3.96e-6 m/s^2 */
    fsw_guid_config_t c;
    fsw_real_t w, v;
    (void)fsw_guid_config_default(&c, 1u);
    (void)fsw_guid_orbit_rates(c.r_nominal_m, &w, &v);
    assert_close(fsw_guid_u_max(&c, v), 2.0 * 1e-11 * (double)v * v * 0.02 / 6.0, 8 * FSW_TEST_EPS * 4e-6);
    assert_close(fsw_guid_u_max(&c, v), 3.96e-6, 0.01e-6);
}

static void test_c1(void **st)
{
    /* Near: the straight-line xdot/w + 2 z to O(separation / r). */
    const fsw_vec3_t pos = test_vec(120.0, 3.0, -4.0), vel = test_vec(0.01, 0.2, -0.3);
    const double r = 6718137.0, a = r - 4.0;
    const double lin = 0.01 / 1e-3 + 2.0 * -4.0;
    const double curv = r * (a * 0.01 - 120.0 * -0.3) / (a * a + 120.0 * 120.0) / 1e-3
                        + 2.0 * (sqrt(a * a + 120.0 * 120.0 + 9.0) - r);
    assert_close(fsw_guid_c1(&pos, &vel, FSW_C(1e-3), FSW_C(6718137.0)), curv, 1e-4);
    assert_close(curv, lin, 0.01);
}

static void test_c1_curvilinear_far_apart(void **st)
{
    /* Two satellites on one circular orbit of radius r, 2.6 km of arc apart, have no drift. In
     * satellite 1's rotating frame satellite 2 is at rest at x = r sin(th), z = r (cos th - 1): the
     * straight-line xdot/w + 2 z is 2 r (cos th - 1) = -1.006 m, the curvilinear C1 is 0
     * (as sim/drift.py's, tests/py/test_sim_drift.py). */
    const double r = 6718137.0, th = 2600.0 / r;
    const fsw_vec3_t pos = test_vec(r * sin(th), 0.0, r * (cos(th) - 1.0));
    const fsw_vec3_t vel = test_vec(0.0, 0.0, 0.0);
    assert_close(2.0 * r * (cos(th) - 1.0), -1.006, 0.001);
    assert_close(fsw_guid_c1(&pos, &vel, FSW_C(1.1469e-3), FSW_C(6718137.0)), 0.0, 0.02);
}

static void test_constant_u_zeroes_c1_under_hcw(void **st)
{
    /* (5): the guidance's u, applied constant for dT through the closed form
     * (2), brings C1(dT) = xd(dT)/w + 2 z(dT) to zero. The closed form gives
     * C1(dT) = C1(0) + u dT / w exactly, so what remains is the rounding of
     * u in fsw_real_t (a few eps of w|C1|/dT) and of the double evaluation
     * of (2) at |x| ~ 1e3 m: 32 eps (|xd0|/w + 2|z0|) + 1e-9 m. */
    test_rng_t r = test_rng(52);
    fsw_guid_config_t c;
    int k;
    (void)fsw_guid_config_default(&c, 1u);
    for (k = 0; k < 500; ++k) {
        fsw_guid_state_t s = make(&c);
        fsw_guid_out_t o;
        const double r_m = test_rng_range(&r, 6.6e6, 6.9e6);
        double pos[3], vel[3], w;
        fsw_real_t wr, vr;
        fsw_guid_in_t in;
        hcw_t e;
        (void)fsw_guid_orbit_rates((fsw_real_t)r_m, &wr, &vr);
        w = sqrt(MU / pow((double)(fsw_real_t)r_m, 3));
        /* |C1| up to ~8 m keeps u below u_max at dT = 3600 s */
        pos[0] = test_rng_range(&r, -1000, 1000);
        pos[1] = test_rng_range(&r, -100, 100);
        pos[2] = test_rng_range(&r, -2, 2);
        vel[0] = test_rng_range(&r, -0.004, 0.004);
        vel[1] = test_rng_range(&r, -0.1, 0.1);
        vel[2] = test_rng_range(&r, -0.05, 0.05);
        in = rel_in(100.0, pos, vel, r_m);
        /* the inputs as fsw_real_t see them */
        pos[0] = in.rel_pos_m.v[0]; pos[2] = in.rel_pos_m.v[2];
        vel[0] = in.rel_vel_m_s.v[0]; vel[2] = in.rel_vel_m_s.v[2];
        assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
        assert_true(o.updated && o.active);
        assert_false(o.saturated);
        e = hcw_const_u(w, (double)o.u_req_m_s2, pos[0], pos[2], vel[0], vel[2], (double)c.dT_s);
        {
            /* the guidance's C1 is the curvilinear one (test_c1); in the linear HCW world of (2) it
             * removes exactly that: C1(dT) = C1(0) - C1_curvilinear(0) */
            const double c1_0 = vel[0] / w + 2.0 * pos[2];
            const double rr = (double)(fsw_real_t)r_m, a = rr + pos[2];
            const double h2 = pos[0] * pos[0] + in.rel_pos_m.v[1] * (double)in.rel_pos_m.v[1];
            const double c1_curv = rr * (a * vel[0] - pos[0] * vel[2]) / (a * a + pos[0] * pos[0]) / (double)wr
                                   + 2.0 * (sqrt(a * a + h2) - rr);
            const double c1_end = e.xd / w + 2.0 * e.z;
            const double scale = fabs(vel[0]) / w + 2 * fabs(pos[2]) + h2 / rr;
            assert_close(o.c1_m, c1_curv, 64 * FSW_TEST_EPS * scale + 1e-6);
            assert_true(fabs(c1_curv - c1_0) < 0.2);          /* x^2/r + x zdot/(r w) at |x| <= 1 km */
            assert_close(c1_end, c1_0 - c1_curv, 64 * FSW_TEST_EPS * scale + 1e-6);
            /* and without control C1 would not have moved */
            {
                const hcw_t f = hcw_const_u(w, 0.0, pos[0], pos[2], vel[0], vel[2], (double)c.dT_s);
                assert_close(f.xd / w + 2.0 * f.z, c1_0, 1e-9);
            }
        }
        /* The allocation realises exactly this u through (1) */
        assert_close(o.u_cmd_m_s2, o.u_req_m_s2, 16 * FSW_TEST_EPS * o.u_max_m_s2);
    }
}

static void test_saturation_gives_extreme_attitudes(void **st)
{
    /* |u| > u_max: the satellite that must drag more flies alpha = 90 deg,
     * the other alpha = 0, whatever the rule. u > 0 (satellite 2 must gain
     * along x w.r.t. 1) needs f2 - f1 > 0: satellite 1 drags more. */
    uint8_t rule;
    for (rule = 0; rule <= 2; ++rule) {
        fsw_guid_config_t c1, c2;
        fsw_guid_state_t s1, s2;
        fsw_guid_out_t o1, o2;
        const double pos[3] = {0, 0, -20.0}, vel[3] = {0, 0, 0}; /* C1 = -40 m: u = +w 40/dT >> u_max */
        fsw_guid_in_t in = rel_in(0.0, pos, vel, 6.711e6);
        (void)fsw_guid_config_default(&c1, 1u);
        (void)fsw_guid_config_default(&c2, 2u);
        c1.alloc = c2.alloc = rule;
        s1 = make(&c1);
        s2 = make(&c2);
        assert_int_equal(fsw_guid_step(&s1, &in, &o1), FSW_OK);
        assert_int_equal(fsw_guid_step(&s2, &in, &o2), FSW_OK);
        assert_true(o1.u_req_m_s2 > o1.u_max_m_s2);
        assert_true(o1.saturated && (o1.faults & FSW_FAULT_GUID_SAT));
        assert_close(o1.alpha_rad, 0.5 * TEST_PI, 4 * FSW_TEST_EPS);
        assert_close(o2.alpha_rad, 0.0, 0.0);
        assert_close(o1.u_cmd_m_s2, o1.u_max_m_s2, 4 * FSW_TEST_EPS * o1.u_max_m_s2);
        /* the other sign */
        {
            const double pos2[3] = {0, 0, 20.0};
            fsw_guid_in_t in2 = rel_in(0.0, pos2, vel, 6.711e6);
            s1 = make(&c1);
            s2 = make(&c2);
            (void)fsw_guid_step(&s1, &in2, &o1);
            (void)fsw_guid_step(&s2, &in2, &o2);
            assert_close(o1.alpha_rad, 0.0, 0.0);
            assert_close(o2.alpha_rad, 0.5 * TEST_PI, 4 * FSW_TEST_EPS);
            assert_close(o1.u_cmd_m_s2, -o1.u_max_m_s2, 4 * FSW_TEST_EPS * o1.u_max_m_s2);
        }
    }
}

static void test_allocation_reproduces_u(void **st)
{
    /* For every rule and |u| <= u_max: sin in [0, 1], -u_max (sin2 - sin1) = u
     * (1), and the rule's own property. */
    test_rng_t r = test_rng(53);
    const fsw_real_t umax = FSW_C(3.96e-6);
    int k;
    for (k = 0; k < 3000; ++k) {
        const uint8_t rule = (uint8_t)(k % 3);
        const fsw_real_t u = (fsw_real_t)(test_rng_range(&r, -1.0, 1.0) * umax);
        fsw_real_t s1, s2;
        const bool sat = fsw_guid_allocate(u, umax, rule, &s1, &s2);
        assert_false(sat);
        assert_true(s1 >= 0.0 && s1 <= 1.0 && s2 >= 0.0 && s2 <= 1.0);
        assert_close(-(double)umax * ((double)s2 - s1), u, 4 * FSW_TEST_EPS * umax);
        switch (rule) {
        case FSW_GUID_ALLOC_MAX_DRAG: assert_close(fmax(s1, s2), 1.0, 0.0); break;
        case FSW_GUID_ALLOC_MIN_DRAG: assert_close(fmin(s1, s2), 0.0, 0.0); break;
        default: assert_close((double)s1 + s2, 1.0, 2 * FSW_TEST_EPS); break;
        }
    }
    {   /* u = 0: max-drag flies both at 90 deg, min-drag both at 0, symmetric at 30 */
        fsw_real_t s1, s2;
        (void)fsw_guid_allocate(FSW_C(0.0), umax, FSW_GUID_ALLOC_MAX_DRAG, &s1, &s2);
        assert_true(s1 == FSW_C(1.0) && s2 == FSW_C(1.0));
        (void)fsw_guid_allocate(FSW_C(0.0), umax, FSW_GUID_ALLOC_MIN_DRAG, &s1, &s2);
        assert_true(s1 == FSW_C(0.0) && s2 == FSW_C(0.0));
        (void)fsw_guid_allocate(FSW_C(0.0), umax, FSW_GUID_ALLOC_SYMMETRIC, &s1, &s2);
        assert_true(s1 == FSW_C(0.5) && s2 == FSW_C(0.5));
    }
    {   /* bad inputs: the u = 0 allocation and "saturated" */
        fsw_real_t s1 = FSW_C(-7.0), s2 = FSW_C(-7.0);
        assert_true(fsw_guid_allocate((fsw_real_t)test_nan(), umax, 0u, &s1, &s2));
        assert_true(s1 == FSW_C(1.0) && s2 == FSW_C(1.0));
        assert_true(fsw_guid_allocate(FSW_C(1e-6), FSW_C(0.0), 0u, &s1, &s2));
        assert_true(s1 == FSW_C(1.0) && s2 == FSW_C(1.0));
        assert_true(fsw_guid_allocate(FSW_C(1e-6), (fsw_real_t)test_nan(), 0u, &s1, &s2));
        assert_true(fsw_guid_allocate((fsw_real_t)test_inf(), umax, 0u, &s1, &s2));
        assert_true(fsw_guid_allocate(FSW_C(1e-6), umax, 0u, NULL, &s2));
        /* unknown rule (refused by config_check) falls back to max-drag */
        assert_false(fsw_guid_allocate(FSW_C(0.0), umax, 9u, &s1, &s2));
        assert_true(s1 == FSW_C(1.0) && s2 == FSW_C(1.0));
    }
}

/* A 10 x 10 x 34 cm box rolling about its long axis: A(alpha) = A_c cos + A_s sin with the end face
 * A_c = 0.01 and the roll-averaged side A_s = 2/pi (0.034 + 0.034) m^2, largest at alpha_pk = 77 deg,
 * where the paper's sin law would have it at 90. Over the whole command range the alphas the box law
 * allocates, put through the test's own A(alpha), give exactly the clipped command, stay on the
 * monotonic branch [0, alpha_pk] (so a smaller command never has the wrong sign), and are monotonic
 * in u; the paper's law, applied to the same box, gets the sign of small commands wrong. */
static void test_box_allocation_sign_and_monotonic(void **st)
{
    fsw_guid_config_t c;
    const double ac = 0.01, as = 2.0 / 3.14159265358979 * 0.068;
    const double apk = atan2(as, ac), amax = sqrt(ac * ac + as * as);
    double prev1 = -1.0, prev2 = 10.0, worst = 0.0;
    int k, wrong_sign_paper = 0;
    (void)st;
    assert_int_equal(fsw_guid_config_default(&c, 1u), FSW_OK);
    c.area_cos_m2 = (fsw_real_t)ac;
    c.area_sin_m2 = (fsw_real_t)as;
    assert_int_equal(fsw_guid_config_check(&c), FSW_OK);
    {
        /* u_max is the box's whole range, A(alpha_pk) - A(0) */
        const double k_drag = 0.5 * (double)c.Ca * (double)c.rho_kg_m3 * 7700.0 * 7700.0 / (double)c.mass_kg;
        assert_true(fabs((double)fsw_guid_u_max(&c, FSW_C(7700.0)) - k_drag * (amax - ac)) < 1e-5 * k_drag * amax);
    }
    for (k = -200; k <= 200; ++k) {
        const double umax = 1e-5, u = umax * 1.5 * (double)k / 200.0;
        fsw_real_t s1, s2;
        double a1, a2, real, want;
        (void)fsw_guid_allocate((fsw_real_t)u, (fsw_real_t)umax, c.alloc, &s1, &s2);
        a1 = (double)fsw_guid_alpha_of_level(&c, s1);
        a2 = (double)fsw_guid_alpha_of_level(&c, s2);
        assert_true(a1 >= -1e-6 && a1 <= apk + 1e-5 && a2 >= -1e-6 && a2 <= apk + 1e-5);
        /* realised differential acceleration, in units of umax: -(A(a2) - A(a1)) / (A_pk - A_c) */
        real = -((ac * cos(a2) + as * sin(a2)) - (ac * cos(a1) + as * sin(a1))) / (amax - ac) * umax;
        want = fabs(u) > umax ? (u > 0 ? umax : -umax) : u;
        if (fabs(real - want) > worst) {
            worst = fabs(real - want);
        }
        /* monotonic: as u grows satellite 1 drags more (a1 up) and satellite 2 less (a2 down) */
        assert_true(a1 >= prev1 - 1e-6 && a2 <= prev2 + 1e-6);
        prev1 = a1;
        prev2 = a2;
        /* the paper's law on this box: alpha = asin(level) */
        if (u != 0.0 && fabs(u) < 0.2 * umax) {
            const double p1 = asin((double)s1), p2 = asin((double)s2);
            const double rp = -((ac * cos(p2) + as * sin(p2)) - (ac * cos(p1) + as * sin(p1)));
            wrong_sign_paper += (rp * u < 0.0) ? 1 : 0;
        }
    }
    print_message("box law: worst |u_real - u| %.2e of u_max over +-1.5 u_max, alpha_pk %.1f deg; the sin law on "
                  "the box: %d of the small commands with the wrong sign\n", worst / 1e-5, apk * 180.0 / 3.14159265358979,
                  wrong_sign_paper);
    assert_true(worst < 1e-4 * 1e-5);
    assert_true(wrong_sign_paper > 0);
    /* the paper's law is the box law's A_c = 0 case: level = sin(alpha) */
    c.area_cos_m2 = FSW_C(0.0);
    assert_true(fabs((double)fsw_guid_alpha_of_level(&c, FSW_C(0.5)) - asin(0.5)) < 1e-6);
    /* a box with no side is refused */
    c.area_cos_m2 = FSW_C(0.01);
    c.area_sin_m2 = FSW_C(0.0);
    assert_int_equal(fsw_guid_config_check(&c), FSW_ERR_CONFIG);
}

/* Mean drift: a toy world where C1 = c0 + (the guidance's own commands integrated, dC1/dt = u/w)
 * + 1 m at once and 0.6 m at twice the orbital rate (J2 and relative-eccentricity swings). The
 * instantaneous-C1 guidance chases the swing forever; the mean-drift guidance takes the secular
 * part to zero and, once it is there, commands almost nothing. While it does not fly the allocation
 * (executing false) its commands do not count. */
static double mean_drift_run_k(int mean_drift, int learn, double k_true, double sec0, double *late_u_rms,
                               double *late_c1_err, double *gain)
{
    fsw_guid_config_t c;
    fsw_guid_state_t s;
    fsw_guid_out_t o;
    const double r = 6.711e6, w = sqrt(MU / (r * r * r)), pos_x = 0.0;
    double sec = sec0, u2 = 0.0, err2 = 0.0, final_sec;
    int t, n = 0;
    assert_int_equal(fsw_guid_config_default(&c, 1u), FSW_OK);
    c.dT_s = FSW_C(600.0);
    c.mean_drift = (uint8_t)mean_drift;
    c.gain_learn = (uint8_t)learn;
    s = make(&c);
    for (t = 0; t < 12 * 5500; ++t) {
        const double per = 1.0 * sin(w * t) + 0.6 * sin(2.0 * w * t + 0.3);
        const double pos[3] = {pos_x, 0.0, 0.5 * (sec + per)}, vel[3] = {0.0, 0.0, 0.0};
        fsw_guid_in_t in = rel_in((double)t, pos, vel, r);
        assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
        /* the world: the realised acceleration is k_true times what the model gives (the believed
         * u_cmd over the learned gain) */
        sec += k_true * (double)o.u_cmd_m_s2 / (double)o.gain / w * 1.0;
        if (t > 8 * 5500) {
            u2 += (double)o.u_cmd_m_s2 * (double)o.u_cmd_m_s2;
            err2 += ((double)o.c1_m - sec) * ((double)o.c1_m - sec);
            ++n;
        }
    }
    final_sec = sec;
    *late_u_rms = sqrt(u2 / n);
    *late_c1_err = sqrt(err2 / n);
    *gain = (double)o.gain;
    return final_sec;
}

static double mean_drift_run(int mean_drift, double *late_u_rms, double *late_c1_err)
{
    double g;
    return mean_drift_run_k(mean_drift, 0, 1.0, 5.0, late_u_rms, late_c1_err, &g);
}

/* The authority the guidance believes is x0.4 and x2.5 off the truth (a density a solar cycle away
 * from the assumed one): without learning the deadbeat law at x2.5 over-corrects every interval
 * (C1 -> (1 - 2.5) C1: a growing oscillation, held only by the saturation) and at x0.4 it is slow;
 * the learned gain comes within 10 % of the truth and the secular C1 is taken to zero. */
static void test_learned_authority(void **st)
{
    const double ks[2] = {0.4, 2.5};
    int i;
    (void)st;
    for (i = 0; i < 2; ++i) {
        double u, e, g, u0, e0, g0, sec, sec0;
        sec = mean_drift_run_k(1, 1, ks[i], 30.0, &u, &e, &g);
        sec0 = mean_drift_run_k(1, 0, ks[i], 30.0, &u0, &e0, &g0);
        print_message("authority x%.1f: learned gain %.3f, secular C1 %.3f m at the end, C1 error %.3f m; "
                      "without learning: secular %.3f m, C1 error %.3f m\n", ks[i], g, sec, e, sec0, e0);
        assert_true(fabs(g - ks[i]) < 0.1 * ks[i]);
        assert_true(fabs(sec) < 0.05);
    }
}

/* The authority from outside (the orbit's energy, fsw_dragest.h), which needs the box law. */
static void authority_from_outside(fsw_guid_config_t *c)
{
    c->gain_learn = 2u;
    c->area_cos_m2 = FSW_C(0.01);
    c->area_sin_m2 = FSW_C(0.034);
}

/* The model's u_max at radius r. */
static double model_u_max(const fsw_guid_config_t *c, double r)
{
    fsw_real_t wf, vf;
    (void)fsw_guid_orbit_rates((fsw_real_t)r, &wf, &vf);
    return (double)fsw_guid_u_max(c, vf);
}

/* The realised authority is k_true times the model's (a density off the assumed one, or an attitude
 * that does not reach the commanded area), in the toy world of mean_drift_run_k, with the swing. With
 * mean_drift 1 the window mean of C1 - I lags the truth by (k_true - 1) times what the commands did over
 * the last half period: at x0.5 the law believes it is nearly there and eases off hours early. The
 * drift observer (mean_drift 2) estimates k with the secular C1 and the swing, and the allocation
 * believes its k. Optional: white noise of noise_m on every C1 sample (a relative navigation's) and an
 * outage of the relative state from 3 h for outage_s. Returns the last time |secular C1| was >= 1 m;
 * gain is the authority the guidance used at arrival (the first step with the mean valid within 2 m). */
static double authority_run(int mean_drift, double k_true, double noise_m, double outage_s, double ext_k,
                            double *approach_err_rms, double *gain, double *final_sec)
{
    fsw_guid_config_t c;
    fsw_guid_state_t s;
    fsw_guid_out_t o;
    const double r = 6.711e6, w = sqrt(MU / (r * r * r));
    double sec = 30.0, err2 = 0.0, last_above = 0.0, u_model;
    int t, n = 0;
    uint32_t lcg = 12345u;
    bool arrived = false;
    assert_int_equal(fsw_guid_config_default(&c, 1u), FSW_OK);
    c.dT_s = FSW_C(600.0);
    c.mean_drift = (uint8_t)mean_drift;
    if (ext_k > 0.0) {
        authority_from_outside(&c);
    }
    u_model = model_u_max(&c, r);
    s = make(&c);
    *gain = 0.0;
    for (t = 0; t < 16 * 5500; ++t) {
        const double per = 1.0 * sin(w * t) + 0.6 * sin(2.0 * w * t + 0.3);
        double nz = 0.0, pos[3], vel[3] = {0.0, 0.0, 0.0};
        fsw_guid_in_t in;
        int k;
        for (k = 0; k < 12; ++k) { /* Irwin-Hall: unit variance */
            lcg = lcg * 1664525u + 1013904223u;
            nz += (double)(lcg >> 8) / 16777216.0;
        }
        /* 3 km apart along the track, where a swing of this size belongs (about 1 m per km): z puts
         * the curvilinear C1, 2 (|r2| - r), at the world's value */
        pos[0] = 3000.0;
        pos[1] = 0.0;
        pos[2] = sqrt(pow(r + 0.5 * (sec + per + noise_m * (nz - 6.0)), 2.0) - pos[0] * pos[0]) - r;
        in = rel_in((double)t, pos, vel, r);
        in.rel_valid = !(t >= 3 * 3600 && t < 3 * 3600 + outage_s);
        in.gain_ext_valid = ext_k > 0.0;
        in.gain_ext = (fsw_real_t)ext_k;
        assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
        assert_true(isfinite((double)o.c1_m) && isfinite((double)o.u_cmd_m_s2));
        /* the world: k_true times the model's acceleration for the levels flown */
        sec += -k_true * u_model * ((double)o.sin2 - (double)o.sin1) / w;
        if (fabs(sec) >= 1.0) {
            last_above = t;
        }
        /* the approach once the first window is in */
        if (t > 5600 && fabs(sec) > 2.0 && o.mean_valid) {
            err2 += ((double)o.c1_m - sec) * ((double)o.c1_m - sec);
            ++n;
        }
        if (!arrived && o.mean_valid && fabs(sec) <= 2.0) {
            arrived = true;
            *gain = (double)o.gain;
        }
    }
    *approach_err_rms = (n > 0) ? sqrt(err2 / n) : 0.0;
    *final_sec = sec;
    return last_above / 3600.0;
}

static void test_drift_observer_learns_the_realised_authority(void **st)
{
    const double ks[3] = {0.5, 1.0, 2.0};
    double h_obs[3], e1, g1, f1, h1;
    int i;
    (void)st;
    h1 = authority_run(1, 0.5, 0.0, 0.0, 0.0, &e1, &g1, &f1);
    for (i = 0; i < 3; ++i) {
        double e, g, f;
        h_obs[i] = authority_run(2, ks[i], 0.0, 0.0, 0.0, &e, &g, &f);
        print_message("drift observer, realised authority x%.1f: below 1 m for good at %.2f h, C1 estimate rms error "
                      "%.3f m on the approach, authority at arrival %.3f, final secular C1 %.3f m\n", ks[i], h_obs[i], e, g, f);
        assert_true(fabs(g - ks[i]) < 0.05 * ks[i]);
        assert_true(e < 0.05);
        assert_true(fabs(f) < 0.05);
    }
    print_message("window mean (mean_drift 1) at x0.5: below 1 m for good at %.2f h, C1 estimate rms error %.2f m\n",
                  h1, e1);
    assert_true(e1 > 1.0);
    assert_true(h_obs[0] < 0.8 * h1);
    /* the time to go scales as 1 / authority: the law uses what it learned */
    assert_true(h_obs[2] < h_obs[1] && h_obs[1] < h_obs[0]);
}

/* A relative navigation with 1 m of white noise per sample (x10 the bucket mean's floor) and a 40 min
 * outage of the relative state during the approach: the observer coasts through the outage (c moves
 * by k dI, the swing keeps its phase) and the estimate stays within a few tenths of a metre. */
static void test_drift_observer_noise_and_outage(void **st)
{
    double e, g, f, h;
    (void)st;
    h = authority_run(2, 0.5, 1.0, 2400.0, 0.0, &e, &g, &f);
    print_message("drift observer with 1 m noise and a 40 min outage: below 1 m for good at %.2f h, C1 estimate rms "
                  "error %.3f m, authority at arrival %.3f, final secular C1 %.3f m\n", h, e, g, f);
    assert_true(fabs(g - 0.5) < 0.1);
    assert_true(e < 0.3);
    assert_true(fabs(f) < 0.2);
}

/* With the authority measured elsewhere (gain_learn 2, the orbit's energy) the observer takes k as
 * given: with the right one (x2) it steers as with its own; with one 40 % short of the truth (1.2
 * where it is 2) the secular C1 still goes to zero, later but within twice the time. */
static void test_drift_observer_with_external_authority(void **st)
{
    double e, g, f, h, e_bad, g_bad, f_bad, h_bad;
    (void)st;
    h = authority_run(2, 2.0, 0.0, 0.0, 2.0, &e, &g, &f);
    h_bad = authority_run(2, 2.0, 0.0, 0.0, 1.2, &e_bad, &g_bad, &f_bad);
    print_message("drift observer with k from outside, truth x2: k 2.0 -> below 1 m for good at %.2f h (C1 rms error "
                  "%.3f m), k 1.2 -> %.2f h (%.3f m); final secular C1 %.3f / %.3f m\n", h, e, h_bad, e_bad, f, f_bad);
    assert_true(fabs(g - 2.0) < 1e-6 && fabs(g_bad - 1.2) < 1e-6);
    assert_true(fabs(f) < 0.05 && fabs(f_bad) < 0.05);
    assert_true(h < 2.5);
    /* the wrong k costs time, not the formation */
    assert_true(h < h_bad && h_bad < 2.0 * h);
}

/* The pair within a metre of the slot when the observer takes over (real_solar's low-bound runs): the
 * first 0.4 h the satellites tumble (not executing) and their drag moves C1 by 0.5 m, then the
 * attitude realises half the authority the given k says (ext 1.3, truth 0.65), 50 m apart with no
 * swing. The observer alone is then off by tenths of a metre after its first period; the steered C1
 * weighs the instantaneous one by the swing a 50 m separation allows (5 cm) and stays on the truth,
 * and the world's C1 stays within 1 m. The weighting: all instantaneous at 0 m, half at 300 m, the
 * observer's within 0.01 % at 30 km, set when the law plans and held until its next plan. */
static void test_steered_c1_near_the_slot(void **st)
{
    fsw_guid_config_t c;
    fsw_guid_state_t s;
    fsw_guid_out_t o;
    const double r = 6.711e6, w = sqrt(MU / (r * r * r)), k_true = 0.65;
    const double seps[3] = {0.0, 300.0, 30000.0};
    double sec = -1.8, obs_err_max = 0.0, steer_err_max = 0.0, sec_max = 0.0, u_model;
    int t, i;
    (void)st;
    assert_int_equal(fsw_guid_config_default(&c, 1u), FSW_OK);
    c.dT_s = FSW_C(300.0);
    c.mean_drift = 2u;
    authority_from_outside(&c);
    u_model = model_u_max(&c, r);
    s = make(&c);
    for (t = 0; t < 4 * 3600; ++t) {
        const double pos_x = 50.0;
        const double pos[3] = {pos_x, 0.0, sqrt(pow(r + 0.5 * sec, 2.0) - pos_x * pos_x) - r}, vel[3] = {0.0, 0.0, 0.0};
        fsw_guid_in_t in = rel_in((double)t, pos, vel, r);
        in.executing = t >= 1440;
        in.gain_ext_valid = true;
        in.gain_ext = FSW_C(1.3);
        assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
        if (in.executing) {
            sec += -k_true * u_model * ((double)o.sin2 - (double)o.sin1) / w;
        } else {
            sec -= 0.5 / 1440.0;
        }
        if (o.mean_valid) {
            const double c_obs = (double)s.kf_x[0] + (double)s.kf_x[1] * ((double)s.i_m - (double)s.kf_i_ref);
            obs_err_max = fmax(obs_err_max, fabs(c_obs - sec));
            if (o.updated) { /* the C1 each plan steers */
                steer_err_max = fmax(steer_err_max, fabs((double)o.c1_m - sec));
            }
            sec_max = fmax(sec_max, fabs(sec));
        }
    }
    print_message("near the slot: observer alone off by up to %.3f m, the steered C1 by %.3f m, |C1| up to %.3f m "
                  "after the handover, %.3f m at 4 h\n", obs_err_max, steer_err_max, sec_max, sec);
    assert_true(obs_err_max > 0.3);
    assert_true(steer_err_max < 0.1);
    assert_true(sec_max < 1.0 && fabs(sec) < 0.1);
    /* the weights, from the state after a planning step at each separation (t is on an interval's
     * boundary: 4 h is 48 intervals of 300 s), and held between plans: a cycle 1 s later at another
     * separation keeps the weight its plan set */
    for (i = 0; i < 3; ++i) {
        const double t_plan = (double)t + 300.0 * (double)i;
        double wgt = (1e-3 * seps[i]) * (1e-3 * seps[i]);
        int j;
        wgt = wgt / (wgt + 0.09);
        for (j = 0; j < 2; ++j) {
            const double pos[3] = {(j == 0) ? seps[i] : seps[i] + 5000.0, 0.0, 0.0}, vel[3] = {0.0, 0.0, 0.0};
            fsw_guid_in_t in = rel_in(t_plan + (double)j, pos, vel, r);
            double c_obs, want;
            in.gain_ext_valid = true;
            in.gain_ext = FSW_C(1.3);
            assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
            assert_true(o.updated == (j == 0));
            c_obs = (double)s.kf_x[0] + (double)s.kf_x[1] * ((double)s.i_m - (double)s.kf_i_ref);
            want = (double)o.c1_raw_m + wgt * (c_obs - (double)o.c1_raw_m);
            assert_true(fabs((double)o.c1_m - want) < 1e-4 + 1e-4 * fabs(want));
        }
    }
}

static void test_mean_drift_ignores_the_periodic_swing(void **st)
{
    double u_inst, e_inst, u_mean, e_mean, s_inst, s_mean;
    (void)st;
    s_inst = mean_drift_run(0, &u_inst, &e_inst);
    s_mean = mean_drift_run(1, &u_mean, &e_mean);
    print_message("instantaneous C1: secular %.3f m at the end, late rms command %.2e m/s^2, C1 error %.3f m; "
                  "mean drift: secular %.3f m, rms command %.2e m/s^2, C1 error %.3f m\n",
                  s_inst, u_inst, e_inst, s_mean, u_mean, e_mean);
    assert_true(fabs(s_mean) < 0.05);
    assert_true(e_mean < 0.05);
    assert_true(e_inst > 0.5);
    assert_true(u_mean < 0.1 * u_inst);
}

static void test_target_quaternion(void **st)
{
    /* Rows of A_target_orb: x_t = y_orb, y_t = z_t x x_t, z_t = cos a x + sin a z. */
    int k;
    for (k = 0; k <= 90; ++k) {
        const double a = k * TEST_DEG;
        const fsw_quat_t q = fsw_target_quat((fsw_real_t)a);
        const fsw_mat3_t m = fsw_quat_to_dcm(&q);
        fsw_real_t back;
        assert_close(fsw_quat_norm(&q), 1.0, 4 * FSW_TEST_EPS);
        assert_vec_close(test_vec(m.m[0][0], m.m[0][1], m.m[0][2]), test_vec(0, 1, 0), 16 * FSW_TEST_EPS);
        assert_vec_close(test_vec(m.m[2][0], m.m[2][1], m.m[2][2]), test_vec(cos(a), 0, sin(a)), 16 * FSW_TEST_EPS);
        assert_vec_close(test_vec(m.m[1][0], m.m[1][1], m.m[1][2]), test_vec(-sin(a), 0, cos(a)), 16 * FSW_TEST_EPS);
        assert_true(fsw_target_alpha_of_attitude(&q, &back));
        assert_close(back, a, 16 * FSW_TEST_EPS);
    }
    {   /* clamped and NaN-safe */
        const fsw_quat_t qn = fsw_target_quat((fsw_real_t)test_nan());
        const fsw_quat_t q90 = fsw_target_quat((fsw_real_t)(0.5 * TEST_PI));
        const fsw_quat_t qhi = fsw_target_quat(FSW_C(3.0));
        const fsw_quat_t qlo = fsw_target_quat(-FSW_C(1.0));
        const fsw_quat_t q0 = fsw_target_quat(FSW_C(0.0));
        assert_quat_same_rotation(qn, q90, 4 * FSW_TEST_EPS);
        assert_quat_same_rotation(qhi, q90, 4 * FSW_TEST_EPS);
        assert_quat_same_rotation(qlo, q0, 4 * FSW_TEST_EPS);
    }
}

static void test_alpha_of_any_attitude(void **st)
{
    /* alpha = acos |z_body . x_orb| computed independently; a rotation about
     * the flow axis x_orb does not change it; both ends of the long axis
     * give the same alpha. */
    test_rng_t r = test_rng(54);
    int k;
    for (k = 0; k < 1000; ++k) {
        const fsw_quat_t q = test_rng_quat(&r);
        const fsw_mat3_t a = fsw_quat_to_dcm(&q);
        /* body z in orbital axes is row 2 of A_body_orb */
        const double c = fabs((double)a.m[2][0]);
        const double expect = atan2(sqrt(fmax(0.0, 1.0 - c * c)), c);
        fsw_real_t alpha, alpha2, alpha3;
        const fsw_vec3_t xo = test_vec(1, 0, 0), yb = test_vec(0, 1, 0);
        const fsw_quat_t spin = fsw_quat_from_axis_angle(&xo, (fsw_real_t)test_rng_range(&r, -3, 3));
        const fsw_quat_t flip = fsw_quat_from_axis_angle(&yb, (fsw_real_t)TEST_PI);
        const fsw_quat_t q_spun = fsw_quat_mul(&q, &spin); /* A(q) A(spin): reference turned about x_orb */
        const fsw_quat_t q_flip = fsw_quat_mul(&flip, &q); /* body turned 180 deg about its y: z -> -z */
        assert_true(fsw_target_alpha_of_attitude(&q, &alpha));
        assert_true(alpha >= 0.0 && alpha <= (fsw_real_t)(0.5 * TEST_PI) * (1 + FSW_TEST_EPS));
        /* sqrt(1 - c^2) loses digits near c = 1: 1e-3 rad of margin there in float */
        assert_close(alpha, expect, 64 * FSW_TEST_EPS + (c > 0.999 ? sqrt(FSW_TEST_EPS) : 0.0));
        assert_true(fsw_target_alpha_of_attitude(&q_spun, &alpha2));
        assert_close(alpha2, alpha, 64 * FSW_TEST_EPS);
        assert_true(fsw_target_alpha_of_attitude(&q_flip, &alpha3));
        assert_close(alpha3, alpha, 64 * FSW_TEST_EPS);
    }
    {
        fsw_quat_t z = {FSW_C(0.0), FSW_C(0.0), FSW_C(0.0), FSW_C(0.0)};
        fsw_real_t a = FSW_C(-1.0);
        assert_false(fsw_target_alpha_of_attitude(&z, &a));
        assert_close(a, 0.5 * TEST_PI, 4 * FSW_TEST_EPS);
        z.w = (fsw_real_t)test_nan();
        assert_false(fsw_target_alpha_of_attitude(&z, &a));
        assert_false(fsw_target_alpha_of_attitude(NULL, &a));
        assert_false(fsw_target_alpha_of_attitude(&z, NULL));
    }
}

static void test_holds_for_dT_and_updates_on_boundaries(void **st)
{
    fsw_guid_config_t c;
    fsw_guid_state_t s;
    fsw_guid_out_t o;
    const double pos[3] = {0, 0, 1.0}, vel[3] = {0, 0, 0};
    const double pos2[3] = {0, 0, -1.5};
    fsw_guid_in_t in;
    double u_first;
    (void)fsw_guid_config_default(&c, 1u);
    c.dT_s = FSW_C(100.0);
    s = make(&c);
    /* no relative state yet: the u = 0 attitudes, not active */
    in = rel_in(5.0, pos, vel, 6.711e6);
    in.rel_valid = false;
    assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
    assert_false(o.active);
    assert_close(o.u_req_m_s2, 0.0, 0.0);
    assert_close(o.alpha_rad, 0.5 * TEST_PI, 4 * FSW_TEST_EPS);
    /* first valid relative state mid-interval: computed at once */
    in = rel_in(37.0, pos, vel, 6.711e6);
    assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
    assert_true(o.updated && o.active);
    u_first = o.u_req_m_s2;
    assert_true(u_first < 0.0); /* C1 = 2 m > 0: sat 2 must fall back */
    /* a different state inside the same interval does not change u ... */
    in = rel_in(99.0, pos2, vel, 6.711e6);
    assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
    assert_false(o.updated);
    assert_close(o.u_req_m_s2, u_first, 0.0);
    assert_close(o.c1_m, -3.0, 8 * FSW_TEST_EPS * 3.0); /* ... but C1 telemetry follows the latest state */
    /* crossing t = 100 (boundary k = 1) recomputes */
    in = rel_in(100.0, pos2, vel, 6.711e6);
    assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
    assert_true(o.updated);
    assert_true(o.u_req_m_s2 > 0.0);
    /* boundary without a valid relative state: u = 0, update pending */
    in = rel_in(200.5, pos2, vel, 6.711e6);
    in.rel_valid = false;
    assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
    assert_true(o.updated);
    assert_false(o.active);
    assert_close(o.u_req_m_s2, 0.0, 0.0);
    assert_close(o.alpha_rad, 0.5 * TEST_PI, 4 * FSW_TEST_EPS);
    /* the relative state comes back mid-interval: computed at once */
    in = rel_in(250.0, pos, vel, 6.711e6);
    assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
    assert_true(o.updated && o.active);
}

/* Boundaries stay exact years into the mission: at 3650 days (3.15e8 s, where
 * a float's step is 32 s) the update comes on the first tick at or after
 * k dT, not a tick earlier or a few later. dT = 600 s, ticks every 10 ms. */
static void test_boundaries_exact_after_years(void **st)
{
    static const uint32_t days[] = {1u, 30u, 365u, 3650u};
    const double pos[3] = {0, 0, 1.0}, vel[3] = {0, 0, 0};
    size_t i;
    (void)st;
    for (i = 0; i < sizeof days / sizeof days[0]; ++i) {
        fsw_guid_config_t c;
        fsw_guid_state_t s;
        fsw_guid_out_t o;
        fsw_guid_in_t in = rel_in(0.0, pos, vel, 6.711e6);
        const fsw_time_ms_t b = days[i] * TEST_DAY_MS + 600000u;   /* a multiple of dT */
        fsw_time_ms_t t;
        (void)fsw_guid_config_default(&c, 1u);
        c.dT_s = FSW_C(600.0);
        s = make(&c);
        in.t_ms = b - 30000u;
        assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
        assert_true(o.updated);                               /* the first relative state */
        for (t = b - 29990u; t < b; t += 10u) {
            in.t_ms = t;
            assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
            assert_false(o.updated);
        }
        in.t_ms = b;
        assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
        assert_true(o.updated);
        assert_int_equal(s.k_last, (uint32_t)(b / 600000u));
        in.t_ms = b + 10u;
        assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
        assert_false(o.updated);
    }
}

static void test_pair_agrees(void **st)
{
    /* Both nodes from the same relative state: each flies its own angle of
     * one allocation, and that pair realises u through (1). */
    test_rng_t r = test_rng(55);
    int k;
    for (k = 0; k < 200; ++k) {
        fsw_guid_config_t c1, c2;
        fsw_guid_state_t s1, s2;
        fsw_guid_out_t o1, o2;
        const double pos[3] = {test_rng_range(&r, -100, 100), 0, test_rng_range(&r, -5, 5)};
        const double vel[3] = {test_rng_range(&r, -0.01, 0.01), 0, test_rng_range(&r, -0.01, 0.01)};
        const fsw_guid_in_t in = rel_in(test_rng_range(&r, 0, 1e4), pos, vel, 6.711e6);
        (void)fsw_guid_config_default(&c1, 1u);
        (void)fsw_guid_config_default(&c2, 2u);
        c1.alloc = c2.alloc = (uint8_t)(k % 3);
        s1 = make(&c1);
        s2 = make(&c2);
        (void)fsw_guid_step(&s1, &in, &o1);
        (void)fsw_guid_step(&s2, &in, &o2);
        assert_close(o1.alpha_rad, o1.alpha1_rad, 0.0);
        assert_close(o2.alpha_rad, o2.alpha2_rad, 0.0);
        assert_close(o1.alpha2_rad, o2.alpha2_rad, 0.0);
        {
            const double realised = -(double)o1.u_max_m_s2 * (sin((double)o2.alpha_rad) - sin((double)o1.alpha_rad));
            const double want = fmax(-(double)o1.u_max_m_s2, fmin((double)o1.u_max_m_s2, (double)o1.u_req_m_s2));
            assert_close(realised, want, 16 * FSW_TEST_EPS * o1.u_max_m_s2);
        }
    }
}

static void test_config_and_null(void **st)
{
    fsw_guid_config_t c, d;
    fsw_guid_state_t s;
    fsw_guid_out_t o;
    fsw_guid_in_t in;
    const double pos[3] = {0, 0, 1}, vel[3] = {0, 0, 0};
    assert_int_equal(fsw_guid_config_default(&c, 1u), FSW_OK);
    assert_int_equal(fsw_guid_config_default(&d, 3u), FSW_ERR_CONFIG);
    assert_int_equal(fsw_guid_config_default(NULL, 1u), FSW_ERR_NULL);
    assert_int_equal(fsw_guid_config_check(NULL), FSW_ERR_NULL);
#define BAD(stmt)                                                         \
    do {                                                                  \
        d = c;                                                            \
        stmt;                                                             \
        assert_int_equal(fsw_guid_init(&s, &d), FSW_ERR_CONFIG);          \
    } while (0)
    BAD(d.sat_index = 0u);
    BAD(d.alloc = 3u);
    BAD(d.dT_s = FSW_C(0.0));
    BAD(d.dT_s = (fsw_real_t)test_nan());
    BAD(d.rho_kg_m3 = FSW_C(1e-3)); /* g/cm^3 slip */
    BAD(d.Ca = -FSW_C(2.0));
    BAD(d.dS_m2 = FSW_C(200.0)); /* cm^2 slip */
    BAD(d.mass_kg = FSW_C(3000.0) * FSW_C(10.0));
    BAD(d.r_nominal_m = FSW_C(6.711e3)); /* km slip */
#undef BAD
    s = make(&c);
    in = rel_in(0.0, pos, vel, 6.711e6);
    assert_int_equal(fsw_guid_step(NULL, &in, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_guid_step(&s, NULL, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_guid_step(&s, &in, NULL), FSW_ERR_NULL);
    {
        fsw_guid_state_t z;
        memset(&z, 0, sizeof z);
        assert_int_equal(fsw_guid_step(&z, &in, &o), FSW_ERR_CONFIG);
        assert_close(o.alpha_rad, 0.5 * TEST_PI, 4 * FSW_TEST_EPS);
        assert_close(o.u_req_m_s2, 0.0, 0.0);
    }
    /* bad relative state / radius: ignored, values stay finite */
    s = make(&c);
    in = rel_in(0.0, pos, vel, test_nan());
    in.rel_vel_m_s.v[0] = (fsw_real_t)test_inf();
    assert_int_equal(fsw_guid_step(&s, &in, &o), FSW_OK);
    assert_false(o.active);
    assert_true(isfinite((double)o.omega_rad_s) && isfinite((double)o.u_max_m_s2) && isfinite((double)o.c1_m));
}

static void test_orbital_frame_turns_positive_about_y(void **st)
{
    /* interfaces.md: z = r/|r|, y = r x v/|r x v|, x = y x z. For a circular
     * orbit the frame's angular velocity, from dA/dt = -[w x] A of
     * A_orb_eci, must be (0, +w0, 0) in orbital axes (paper (6)). */
    const double r0 = 6.711e6, w0 = sqrt(MU / (r0 * r0 * r0)), inc = 51.6 * TEST_DEG, h = 0.5;
    double A[3][3][3];
    int s, i;
    for (s = 0; s < 3; ++s) {
        const double t = 1234.0 + (s - 1) * h, u = w0 * t;
        /* position and velocity in ECI for an inclined circular orbit */
        const double rp[3] = {r0 * cos(u), r0 * sin(u) * cos(inc), r0 * sin(u) * sin(inc)};
        const double vp[3] = {-r0 * w0 * sin(u), r0 * w0 * cos(u) * cos(inc), r0 * w0 * cos(u) * sin(inc)};
        double z[3], y[3], x[3], n;
        for (i = 0; i < 3; ++i) {
            z[i] = rp[i] / r0;
        }
        tp_cross(rp, vp, y);
        n = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
        for (i = 0; i < 3; ++i) {
            y[i] /= n;
        }
        tp_cross(y, z, x);
        for (i = 0; i < 3; ++i) {
            A[s][0][i] = x[i];
            A[s][1][i] = y[i];
            A[s][2][i] = z[i];
        }
        if (s == 1) {
            /* x is along the velocity */
            assert_close(x[0] * vp[0] + x[1] * vp[1] + x[2] * vp[2], r0 * w0, 1e-6);
        }
    }
    {
        /* W = -(dA/dt) A^T = [w x]; w = (W21, W02, W10) */
        double W[3][3];
        int j, k;
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                W[i][j] = 0.0;
                for (k = 0; k < 3; ++k) {
                    W[i][j] -= (A[2][i][k] - A[0][i][k]) / (2 * h) * A[1][j][k];
                }
            }
        }
        /* central difference of a rotation at w0: truncation w0 (w0 h)^2 / 6 = 6e-11 */
        const double tol = w0 * (w0 * h) * (w0 * h) / 3.0 + 1e-14;
        assert_close(W[2][1], 0.0, tol);
        assert_close(W[0][2], w0, tol);
        assert_close(W[1][0], 0.0, tol);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_closed_form_solves_hcw),
        cmocka_unit_test(test_orbit_rates),
        cmocka_unit_test(test_u_max_table1),
        cmocka_unit_test(test_c1),
        cmocka_unit_test(test_c1_curvilinear_far_apart),
        cmocka_unit_test(test_constant_u_zeroes_c1_under_hcw),
        cmocka_unit_test(test_saturation_gives_extreme_attitudes),
        cmocka_unit_test(test_allocation_reproduces_u),
        cmocka_unit_test(test_box_allocation_sign_and_monotonic),
        cmocka_unit_test(test_mean_drift_ignores_the_periodic_swing),
        cmocka_unit_test(test_learned_authority),
        cmocka_unit_test(test_drift_observer_learns_the_realised_authority),
        cmocka_unit_test(test_drift_observer_noise_and_outage),
        cmocka_unit_test(test_drift_observer_with_external_authority),
        cmocka_unit_test(test_steered_c1_near_the_slot),
        cmocka_unit_test(test_target_quaternion),
        cmocka_unit_test(test_alpha_of_any_attitude),
        cmocka_unit_test(test_holds_for_dT_and_updates_on_boundaries),
        cmocka_unit_test(test_boundaries_exact_after_years),
        cmocka_unit_test(test_pair_agrees),
        cmocka_unit_test(test_config_and_null),
        cmocka_unit_test(test_orbital_frame_turns_positive_about_y),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
