/* PD magnetic controller (12): S from the body-target DCM, the torque law,
 * direction-keeping saturation, faults, and the physics: a one-axis attitude
 * error's energy decreases and follows the linear closed form; the default
 * gains acquire the gravity-gradient-stable target in the paper's orbit.
 *
 * FSW_PD_SWEEP=1 build/host-double/tests/test_pd additionally prints the gain
 * sweep behind docs/fsw-pd.md (slow: ~1 min). */
#include "fsw_test.h"
#include <stdlib.h>
#include "fsw_pd.h"
#include "fsw_guidance.h"

static fsw_pd_state_t make(double k_w, double k_a, double m_max)
{
    fsw_pd_config_t c;
    fsw_pd_state_t s;
    c.k_w = (fsw_real_t)k_w;
    c.k_a = (fsw_real_t)k_a;
    c.m_max_Am2 = (fsw_real_t)m_max;
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    return s;
}

static fsw_pd_state_t make_default(void)
{
    fsw_pd_config_t c;
    fsw_pd_state_t s;
    assert_int_equal(fsw_pd_config_default(&c), FSW_OK);
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    return s;
}

static void test_config(void **st)
{
    fsw_pd_config_t c, d;
    fsw_pd_state_t s;
    assert_int_equal(fsw_pd_config_default(&c), FSW_OK);
    assert_int_equal(fsw_pd_config_check(&c), FSW_OK);
    assert_int_equal(fsw_pd_config_default(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_pd_init(NULL, &c), FSW_ERR_NULL);
    assert_int_equal(fsw_pd_init(&s, NULL), FSW_ERR_NULL);
    d = c; d.k_w = -FSW_C(1.0);
    assert_int_equal(fsw_pd_init(&s, &d), FSW_ERR_CONFIG);
    d = c; d.k_a = (fsw_real_t)test_nan();
    assert_int_equal(fsw_pd_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.m_max_Am2 = FSW_C(0.0);
    assert_int_equal(fsw_pd_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.m_max_Am2 = (fsw_real_t)test_inf();
    assert_int_equal(fsw_pd_config_check(&d), FSW_ERR_CONFIG);
}

static void test_default_gains_are_the_documented_design(void **st)
{
    /* docs/fsw-pd.md: k_a B0^2/(J_x w0^2) = 1 and k_w B0^2/(J_x w0) = 3 at
     * 340 km (B0 = mu_e / r^3), and the averaged loop figures quoted there. */
    fsw_pd_config_t c;
    test_plant_t p;
    double ea, ew, avg[3] = {0, 0, 0};
    int k, i;
    (void)fsw_pd_config_default(&c);
    tp_init_paper(&p);
    ea = c.k_a * p.b0_T * p.b0_T / (p.J[0] * p.w0 * p.w0);
    ew = c.k_w * p.b0_T * p.b0_T / (p.J[0] * p.w0);
    assert_close(ea, 1.0, 0.02);
    assert_close(ew, 3.0, 0.02);
    assert_close(c.m_max_Am2, 0.3, 0.3 * FSW_TEST_EPS);
    /* <|B|^2 I - B B^T> over the orbit of (14), in body axes of the alpha =
     * 90 deg target (x_b = y_orb, y_b = -x_orb, z_b = z_orb). */
    for (k = 0; k < 3600; ++k) {
        double b[3], bb, bo[3];
        p.t = k * (2 * TEST_PI / p.w0) / 3600.0;
        tp_field_ref(&p, p.t, bo);
        b[0] = bo[1];
        b[1] = -bo[0];
        b[2] = bo[2];
        bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
        for (i = 0; i < 3; ++i) {
            avg[i] += (bb - b[i] * b[i]) / 3600.0;
        }
    }
    for (i = 0; i < 3; ++i) {
        /* J th'' + k_w <.> th' + 2 k_a <.> th = 0 (control only; gravity
         * gradient adds 3 w0^2 dJ on x and y) */
        const double wn = sqrt(2.0 * c.k_a * avg[i] / p.J[i]);
        const double zeta = c.k_w * avg[i] / (2.0 * p.J[i] * wn);
        print_message("axis %d: <|B|^2 P> = %.3f B0^2, averaged omega_n = %.2f w0, zeta = %.2f\n", i,
                      avg[i] / (p.b0_T * p.b0_T), wn / p.w0, zeta);
        assert_true(wn > p.w0 && wn < 4.0 * p.w0);
        assert_true(zeta > 0.7 && zeta < 3.0);
    }
}

static void test_s_vector_closed_form(void **st)
{
    /* For A = R(n, phi) (frame rotation), A - A^T = -2 sin(phi) [n x], so
     * S = 2 sin(phi) n; small angles: S = 2 theta. A built in the test. */
    test_rng_t r = test_rng(41);
    int k;
    for (k = 0; k < 500; ++k) {
        const fsw_vec3_t n = test_rng_unit(&r);
        const double phi = test_rng_range(&r, -TEST_PI, TEST_PI);
        const double nd[3] = {n.v[0], n.v[1], n.v[2]};
        double rd[3][3];
        fsw_mat3_t a;
        fsw_vec3_t s;
        int i, j;
        tp_rot(nd, phi, rd);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                a.m[i][j] = (fsw_real_t)rd[i][j];
            }
        }
        s = fsw_pd_s_vector(&a);
        assert_vec_close(s, fsw_vec3_scale(&n, (fsw_real_t)(2.0 * sin(phi))), 8 * FSW_TEST_EPS);
    }
}

static void test_body_target_dcm(void **st)
{
    /* A_body_orb = R A_target_orb  =>  A_body_target = R. */
    test_rng_t r = test_rng(42);
    int k;
    for (k = 0; k < 200; ++k) {
        const fsw_quat_t qt = test_rng_quat(&r), dq = test_rng_quat(&r);
        const fsw_quat_t qb = fsw_quat_mul(&dq, &qt);
        const fsw_mat3_t a = fsw_pd_body_target_dcm(&qb, &qt);
        const fsw_mat3_t rr = fsw_quat_to_dcm(&dq);
        const fsw_mat3_t same = fsw_pd_body_target_dcm(&qt, &qt);
        const fsw_mat3_t id = fsw_mat3_identity();
        assert_mat_close(a, rr, 48 * FSW_TEST_EPS);
        assert_mat_close(same, id, 24 * FSW_TEST_EPS);
    }
}

static void test_torque_law(void **st)
{
    /* Unsaturated: m is perpendicular to B, the torque m x B is perpendicular
     * to B, and equals -|B|^2 (I - b b^T)(k_w Omega + k_a S) exactly (vector
     * identity (B x v) x B = |B|^2 v - B (B.v)). Relative tolerance on the
     * ~12 flops per component. */
    fsw_pd_state_t s = make(6.2e4, 24.0, 1e9);
    test_rng_t r = test_rng(43);
    int k;
    for (k = 0; k < 1000; ++k) {
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        fsw_vec3_t v, bv, expect, torque;
        double bn;
        in.b_body_T = test_rng_vec(&r, 5e-5);
        in.b_valid = true;
        in.q_body_orb = test_rng_quat(&r);
        in.q_target_orb = test_rng_quat(&r);
        in.rate_body_orb_rad_s = test_rng_vec(&r, 0.01);
        in.att_valid = true;
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        assert_false(o.saturated);
        bn = test_vnorm(&in.b_body_T);
        assert_close(test_vdot(&o.dipole_Am2, &in.b_body_T), 0.0, 32 * FSW_TEST_EPS * test_vnorm(&o.dipole_Am2) * bn + 1e-300);
        torque = fsw_vec3_cross(&o.dipole_Am2, &in.b_body_T);
        assert_close(test_vdot(&torque, &in.b_body_T), 0.0, 32 * FSW_TEST_EPS * test_vnorm(&torque) * bn + 1e-300);
        v = fsw_vec3_scale(&in.rate_body_orb_rad_s, FSW_C(6.2e4));
        {
            const fsw_vec3_t ks = fsw_vec3_scale(&o.s_vec, FSW_C(24.0));
            v = fsw_vec3_add(&v, &ks);
        }
        bv = fsw_vec3_scale(&in.b_body_T, (fsw_real_t)(test_vdot(&in.b_body_T, &v)));
        expect = fsw_vec3_scale(&v, (fsw_real_t)(bn * bn));
        expect = fsw_vec3_sub(&expect, &bv);
        expect = fsw_vec3_scale(&expect, -FSW_C(1.0));
        assert_vec_close(torque, expect, 64 * FSW_TEST_EPS * bn * bn * test_vnorm(&v));
        /* the reported error angle is the rotation angle between the two
         * (the PD normalises its inputs first, as done here) */
        {
            fsw_quat_t qb, qt;
            (void)fsw_quat_normalize(&in.q_body_orb, &qb);
            (void)fsw_quat_normalize(&in.q_target_orb, &qt);
            assert_close(o.att_err_rad, fsw_quat_angle_between(&qb, &qt), 0.0);
        }
    }
}

static void test_saturation_keeps_direction(void **st)
{
    fsw_pd_state_t unsat = make(6.2e4, 24.0, 1e9), sat = make(6.2e4, 24.0, 0.3);
    test_rng_t r = test_rng(44);
    int k, n_sat = 0;
    for (k = 0; k < 1000; ++k) {
        fsw_pd_in_t in;
        fsw_pd_out_t ou, os;
        double peak = 0.0;
        int i;
        in.b_body_T = test_rng_vec(&r, 5e-5);
        in.b_valid = true;
        in.q_body_orb = test_rng_quat(&r);
        in.q_target_orb = test_rng_quat(&r);
        in.rate_body_orb_rad_s = test_rng_vec(&r, 0.5); /* up to ~30 deg/s: saturates */
        in.att_valid = true;
        assert_int_equal(fsw_pd_step(&unsat, &in, &ou), FSW_OK);
        assert_int_equal(fsw_pd_step(&sat, &in, &os), FSW_OK);
        for (i = 0; i < 3; ++i) {
            peak = fmax(peak, fabs((double)os.dipole_Am2.v[i]));
        }
        assert_true(peak <= (double)FSW_C(0.3) * (1 + 2 * FSW_TEST_EPS));
        {
            const fsw_vec3_t c = fsw_vec3_cross(&ou.dipole_Am2, &os.dipole_Am2);
            assert_true(test_vnorm(&c) <= 16 * FSW_TEST_EPS * test_vnorm(&ou.dipole_Am2) * test_vnorm(&os.dipole_Am2) + 1e-300);
            assert_true(test_vdot(&ou.dipole_Am2, &os.dipole_Am2) >= 0.0);
        }
        if (os.saturated) {
            ++n_sat;
            assert_close(peak, (double)FSW_C(0.3), 2 * 0.3 * FSW_TEST_EPS);
            assert_true(os.faults & FSW_FAULT_CTRL_SAT);
        }
    }
    assert_true(n_sat > 100); /* the sample exercised the saturated branch */
}

/* ---- one-axis energy ------------------------------------------------- */

typedef struct {
    double e0, e_end, max_rise, theta_err_max;
    int strictly_decreasing;
} one_axis_t;

/* Body turning about principal axis ax only, field fixed in the reference
 * frame along the next axis (so B stays perpendicular to the rotation axis):
 * J th'' = -k_w B^2 th' - k_a B^2 2 sin(th). Energy
 * E = J th'^2 / 2 + 2 k_a B^2 (1 - cos th) has dE/dt = -k_w B^2 th'^2 <= 0.
 * sign = -1 flips the command (the check that the test can fail). */
static one_axis_t run_one_axis(int ax, double th0, double thd0, double b_T, double sign, int n_steps, int compare_linear)
{
    fsw_pd_config_t c;
    fsw_pd_state_t s;
    test_plant_t p;
    one_axis_t out;
    double n[3] = {0, 0, 0}, e_prev;
    const fsw_quat_t qt = fsw_quat_identity();
    int k, i;
    /* linear closed form of the same loop (continuous time) */
    double r1 = 0, r2 = 0, c1 = 0, c2 = 0;
    (void)fsw_pd_config_default(&c);
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    tp_init_paper(&p);
    p.w0 = 0.0;
    p.b0_T = 0.0;
    p.b_fixed_T[(ax + 1) % 3] = b_T;
    n[ax] = 1.0;
    tp_rot(n, th0, p.A);
    p.w[ax] = thd0;
    {
        const double J = p.J[ax], cd = c.k_w * b_T * b_T, kk = 2.0 * c.k_a * b_T * b_T;
        const double disc = cd * cd - 4.0 * J * kk;
        assert_true(disc > 0.0); /* the default gains are overdamped on one axis at 30 uT */
        r1 = (-cd + sqrt(disc)) / (2.0 * J);
        r2 = (-cd - sqrt(disc)) / (2.0 * J);
        c1 = (thd0 - r2 * th0) / (r1 - r2);
        c2 = th0 - c1;
    }
#define ENERGY(pp)                                                                                   \
    (0.5 * (pp).J[ax] * (pp).w[ax] * (pp).w[ax]                                                      \
     + 2.0 * c.k_a * b_T * b_T * (1.0 - 0.5 * ((pp).A[(ax + 1) % 3][(ax + 1) % 3] + (pp).A[(ax + 2) % 3][(ax + 2) % 3])))
    out.e0 = e_prev = ENERGY(p);
    out.max_rise = 0.0;
    out.theta_err_max = 0.0;
    out.strictly_decreasing = 1;
    for (k = 0; k < n_steps; ++k) {
        double b[3], m[3], om[3];
        const double dist[3] = {0, 0, 0};
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        double e;
        tp_field_body(&p, b);
        tp_rel_rate(&p, (const double(*)[3])p.A, p.w, om);
        in.b_body_T = test_vec(b[0], b[1], b[2]);
        in.b_valid = true;
        in.q_body_orb = tp_quat_of((const double(*)[3])p.A);
        in.att_valid = true;
        in.rate_body_orb_rad_s = test_vec(om[0], om[1], om[2]);
        in.q_target_orb = qt;
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        for (i = 0; i < 3; ++i) {
            m[i] = sign * o.dipole_Am2.v[i];
        }
        tp_advance(&p, m, dist, 1.0, 0.25);
        e = ENERGY(p);
        if (!(e < e_prev)) {
            out.strictly_decreasing = 0;
        }
        out.max_rise = fmax(out.max_rise, (e - e_prev) / out.e0);
        e_prev = e;
        if (compare_linear) {
            const double th = atan2(p.A[(ax + 1) % 3][(ax + 2) % 3], p.A[(ax + 1) % 3][(ax + 1) % 3]);
            const double lin = c1 * exp(r1 * p.t) + c2 * exp(r2 * p.t);
            out.theta_err_max = fmax(out.theta_err_max, fabs(th - lin));
        }
        /* the motion must stay about the one axis */
        assert_close(p.w[(ax + 1) % 3], 0.0, 1e-12);
        assert_close(p.w[(ax + 2) % 3], 0.0, 1e-12);
    }
#undef ENERGY
    out.e_end = e_prev;
    return out;
}

static void test_one_axis_energy_decreases(void **st)
{
    int ax;
    for (ax = 0; ax < 3; ++ax) {
        /* a few seconds from a 0.2 rad error moving away at 1e-3 rad/s:
         * the energy falls at every 1 s step with the right sign, rises with
         * the flipped one */
        const one_axis_t good = run_one_axis(ax, 0.2, 1e-3, 30e-6, 1.0, 10, 0);
        const one_axis_t flip = run_one_axis(ax, 0.2, 1e-3, 30e-6, -1.0, 10, 0);
        /* a small error over 3000 s against the linear closed form of
         * J th'' + k_w B^2 th' + 2 k_a B^2 th = 0. Differences: sin th vs th
         * (th0^3/6 ~ 2e-5 rad) and the 1 s hold against time constants of
         * >= 200 s (~0.5% of th0). */
        const one_axis_t lin = run_one_axis(ax, 0.05, 0.0, 30e-6, 1.0, 3000, 1);
        print_message("axis %d: 10 s energy ratio %.6f (flipped %.6f); 3000 s ratio %.2e, max rise/step %.1e e0, "
                      "max |th - linear| %.2e rad\n",
                      ax, good.e_end / good.e0, flip.e_end / flip.e0, lin.e_end / lin.e0, lin.max_rise, lin.theta_err_max);
        assert_true(good.strictly_decreasing);
        assert_true(good.e_end < good.e0);
        assert_true(flip.e_end > flip.e0);
        /* The 1 s hold makes the sampled loop's energy not exactly monotone:
         * a rise of order (omega_n dt)^4 ~ 1e-11 e0 where th' ~ 0 (measured
         * 3e-12); 1e-9 e0 bounds that and is 4 decades below the flipped loop. */
        assert_true(lin.max_rise <= 1e-9);
        assert_true(lin.e_end < 1e-2 * lin.e0);
        assert_true(lin.theta_err_max < 0.01 * 0.05);
    }
}

static void test_bad_inputs(void **st)
{
    fsw_pd_state_t s = make_default();
    fsw_pd_in_t good, in;
    fsw_pd_out_t o;
    good.b_body_T = test_vec(2e-5, -1e-5, 3e-5);
    good.b_valid = true;
    good.q_body_orb = fsw_quat_identity();
    good.q_target_orb = fsw_guid_target_quat(FSW_C(0.3));
    good.rate_body_orb_rad_s = test_vec(1e-3, 0, 0);
    good.att_valid = true;
    assert_int_equal(fsw_pd_step(&s, &good, &o), FSW_OK);

#define EXPECT_ZERO(mod, fault)                                                        \
    do {                                                                               \
        in = good;                                                                     \
        mod;                                                                           \
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_ERR_INPUT);                     \
        assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);                        \
        assert_true(o.faults & (fault));                                               \
        assert_true(test_vec_finite(&o.s_vec) && isfinite((double)o.att_err_rad));      \
    } while (0)
    EXPECT_ZERO(in.b_valid = false, FSW_FAULT_MAG_INVALID);
    EXPECT_ZERO(in.b_body_T.v[0] = (fsw_real_t)test_nan(), FSW_FAULT_MAG_INVALID);
    EXPECT_ZERO(in.b_body_T.v[2] = (fsw_real_t)test_inf(), FSW_FAULT_MAG_INVALID);
    EXPECT_ZERO(in.att_valid = false, FSW_FAULT_ATT_INVALID);
    EXPECT_ZERO(in.rate_body_orb_rad_s.v[1] = (fsw_real_t)test_nan(), FSW_FAULT_ATT_INVALID);
    EXPECT_ZERO(in.q_body_orb.w = (fsw_real_t)test_inf(), FSW_FAULT_ATT_INVALID);
    EXPECT_ZERO(in.q_target_orb.x = (fsw_real_t)test_nan(), FSW_FAULT_ATT_INVALID);
    EXPECT_ZERO((in.q_body_orb.x = in.q_body_orb.y = in.q_body_orb.z = in.q_body_orb.w = FSW_C(0.0)), FSW_FAULT_ATT_INVALID);
    /* a finite but absurd rate overflows k_w B x Omega: no trusted direction */
#ifdef FSW_REAL_DOUBLE
    EXPECT_ZERO(in.rate_body_orb_rad_s = test_vec(1e300, -1e300, 1e300); in.b_body_T = test_vec(1e300, 1e300, -1e300),
                FSW_FAULT_ATT_INVALID);
#else
    EXPECT_ZERO(in.rate_body_orb_rad_s = test_vec(3e38, -3e38, 3e38); in.b_body_T = test_vec(1e30, 1e30, -1e30),
                FSW_FAULT_ATT_INVALID);
#endif
#undef EXPECT_ZERO
    /* zero field: nothing to push against, zero dipole, no fault */
    in = good;
    in.b_body_T = test_vec(0, 0, 0);
    assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
    assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    /* non-unit quaternions are normalised: 2 q is the same attitude */
    in = good;
    in.q_target_orb.x *= FSW_C(2.0); in.q_target_orb.y *= FSW_C(2.0);
    in.q_target_orb.z *= FSW_C(2.0); in.q_target_orb.w *= FSW_C(2.0);
    {
        fsw_pd_out_t o2;
        assert_int_equal(fsw_pd_step(&s, &good, &o), FSW_OK);
        assert_int_equal(fsw_pd_step(&s, &in, &o2), FSW_OK);
        assert_vec_close(o2.dipole_Am2, o.dipole_Am2, 16 * FSW_TEST_EPS * test_vnorm(&o.dipole_Am2));
    }
    assert_int_equal(fsw_pd_step(NULL, &good, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_pd_step(&s, NULL, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_pd_step(&s, &good, NULL), FSW_ERR_NULL);
    {
        fsw_pd_state_t z;
        memset(&z, 0, sizeof z);
        assert_int_equal(fsw_pd_step(&z, &good, &o), FSW_ERR_CONFIG);
        assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    }
}

/* ---- closed loop in the paper's orbit ---------------------------------- */

static double jacobi_integral(const test_plant_t *p)
{
    /* torque-free motion in a circular orbit conserves
     * 1/2 Omega.J Omega + 3/2 w0^2 e3.J e3 - 1/2 w0^2 e2.J e2 (e2, e3: orbit
     * normal and radial in body axes) */
    double om[3], h = 0.0;
    int i;
    tp_rel_rate(p, (const double(*)[3])p->A, p->w, om);
    for (i = 0; i < 3; ++i) {
        h += 0.5 * p->J[i] * om[i] * om[i] + 1.5 * p->w0 * p->w0 * p->J[i] * p->A[i][2] * p->A[i][2]
           - 0.5 * p->w0 * p->w0 * p->J[i] * p->A[i][1] * p->A[i][1];
    }
    return h;
}

static void test_plant_conserves_jacobi_integral(void **st)
{
    /* The reference plant itself: kinematics, Euler (7) and gravity
     * gradient (13) are mutually consistent (a sign slip in any of them
     * breaks the integral at the 1e-3 level within an orbit). */
    test_plant_t p;
    double R[3][3], h0;
    const double n[3] = {0.3 / 0.9983, 0.5 / 0.9983, 0.81 / 0.9983}, m[3] = {0, 0, 0}, d[3] = {0, 0, 0};
    int i, j, k;
    tp_init_paper(&p);
    tp_rot(n, 0.7, R);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            p.A[i][j] = R[i][j];
        }
    }
    for (i = 0; i < 3; ++i) {
        p.w[i] = p.A[i][1] * p.w0 + 0.002 * (i - 1);
    }
    tp_orthonormalise(p.A);
    h0 = jacobi_integral(&p);
    for (k = 0; k < 20000; ++k) {
        tp_advance(&p, m, d, 1.0, 1.0);
    }
    print_message("plant: Jacobi integral relative change over 20000 s: %.1e\n", (jacobi_integral(&p) - h0) / fabs(h0));
    assert_close((jacobi_integral(&p) - h0) / fabs(h0), 0.0, 1e-10);
}

typedef struct {
    double err_last_mean_deg, err_last_max_deg, t_settle_s;
} closed_loop_t;

/* PD (fsw) on the test plant: direct dipole (14), gravity gradient (13),
 * 340 km, 51.6 deg; start err0 away from the alpha target about a random
 * axis with a random relative rate; 1 Hz, dipole held. */
static closed_loop_t run_closed_loop(fsw_pd_state_t *s, test_rng_t *r, double alpha_rad, double err0_deg,
                                     double rate0_deg_s, double orbits, const double dist_Nm[3])
{
    test_plant_t p;
    const fsw_quat_t qt = fsw_guid_target_quat((fsw_real_t)alpha_rad);
    const fsw_mat3_t at = fsw_quat_to_dcm(&qt);
    double AT[3][3], R[3][3], n[3], om[3];
    closed_loop_t out;
    int i, j, k, steps, last, n_last = 0;
    tp_init_paper(&p);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            AT[i][j] = at.m[i][j];
        }
    }
    {
        const fsw_vec3_t u = test_rng_unit(r), w = test_rng_unit(r);
        for (i = 0; i < 3; ++i) {
            n[i] = u.v[i];
            om[i] = w.v[i] * rate0_deg_s * TEST_DEG;
        }
    }
    tp_rot(n, err0_deg * TEST_DEG, R);
    tp_matmul((const double(*)[3])R, (const double(*)[3])AT, p.A);
    for (i = 0; i < 3; ++i) {
        p.w[i] = om[i] + p.A[i][1] * p.w0;
    }
    steps = (int)(orbits * 2 * TEST_PI / p.w0);
    last = steps - (int)(2 * TEST_PI / p.w0);
    out.err_last_mean_deg = 0.0;
    out.err_last_max_deg = 0.0;
    out.t_settle_s = 0.0;
    for (k = 0; k < steps; ++k) {
        double b[3], m[3], e;
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        tp_field_body(&p, b);
        tp_rel_rate(&p, (const double(*)[3])p.A, p.w, om);
        in.b_body_T = test_vec(b[0], b[1], b[2]);
        in.b_valid = true;
        in.q_body_orb = tp_quat_of((const double(*)[3])p.A);
        in.att_valid = true;
        in.rate_body_orb_rad_s = test_vec(om[0], om[1], om[2]);
        in.q_target_orb = qt;
        (void)fsw_pd_step(s, &in, &o);
        for (i = 0; i < 3; ++i) {
            m[i] = o.dipole_Am2.v[i];
        }
        tp_advance(&p, m, dist_Nm, 1.0, 1.0);
        e = tp_angle_between((const double(*)[3])p.A, (const double(*)[3])AT) / TEST_DEG;
        if (e > 5.0) {
            out.t_settle_s = p.t;
        }
        if (k >= last) {
            out.err_last_mean_deg += e;
            out.err_last_max_deg = fmax(out.err_last_max_deg, e);
            ++n_last;
        }
    }
    out.err_last_mean_deg /= n_last;
    return out;
}

static void test_acquires_gravity_gradient_target(void **st)
{
    /* ACQUIRE: the alpha = 90 deg target (long axis radial, Lagrange
     * attitude) from up to 60 deg away with 0.3 deg/s, i.e. right after
     * B-dot (mode entry at 0.5 deg/s). Magnetic control acts only across B,
     * so this takes hours (the paper: "several hours"); measured with the
     * default gains, 18 of 20 random starts are below 5 deg over the 6th
     * orbit. The assertion is the statistic, not a picked seed. */
    fsw_pd_state_t s = make_default();
    test_rng_t r = test_rng(45);
    const double dist[3] = {0, 0, 0};
    int k, ok = 0;
    double settle_sum = 0.0;
    for (k = 0; k < 20; ++k) {
        const double err0 = test_rng_range(&r, 12.0, 60.0);
        const closed_loop_t c = run_closed_loop(&s, &r, 0.5 * TEST_PI, err0, 0.3, 6.0, dist);
        if (c.err_last_max_deg < 5.0) {
            ++ok;
            settle_sum += c.t_settle_s;
        }
    }
    print_message("acquisition, 20 starts (12..60 deg, 0.3 deg/s): %d below 5 deg in orbit 6, mean settling %.0f s\n",
                  ok, ok ? settle_sum / ok : 0.0);
    assert_true(ok >= 16);
    /* near the target it holds to a fraction of a degree */
    {
        int n_small = 0;
        for (k = 0; k < 6; ++k) {
            const closed_loop_t c = run_closed_loop(&s, &r, 0.5 * TEST_PI, 10.0, 0.02, 3.0, dist);
            n_small += (c.err_last_max_deg < 1.0);
        }
        assert_int_equal(n_small, 6);
    }
}

static void test_sweep_for_docs(void **st)
{
    /* Not a check: the measurement behind the gain choice in docs/fsw-pd.md. */
    static const double ea[] = {0.3, 1.0, 3.0, 10.0, 30.0, 170.0}, ew[] = {1.0, 3.0, 10.0, 30.0, 100.0};
    static const double alphas_deg[] = {90.0, 60.0, 30.0, 0.0};
    test_plant_t p;
    const double dist0[3] = {0, 0, 0};
    size_t i, j, a;
    int k;
    if (getenv("FSW_PD_SWEEP") == NULL) {
        skip();
    }
    tp_init_paper(&p);
    print_message("gain sweep: ea = k_a B0^2/(J_x w0^2), ew = k_w B0^2/(J_x w0); 20 starts 12..60 deg, 0.3 deg/s, "
                  "alpha 90, 6 orbits\n");
    for (i = 0; i < sizeof ea / sizeof ea[0]; ++i) {
        for (j = 0; j < sizeof ew / sizeof ew[0]; ++j) {
            fsw_pd_state_t s = make(ew[j] * p.J[0] * p.w0 / (p.b0_T * p.b0_T),
                                    ea[i] * p.J[0] * p.w0 * p.w0 / (p.b0_T * p.b0_T), 0.3);
            test_rng_t r = test_rng(45);
            int ok = 0;
            double mean = 0.0;
            for (k = 0; k < 20; ++k) {
                const double err0 = test_rng_range(&r, 12.0, 60.0);
                const closed_loop_t c = run_closed_loop(&s, &r, 0.5 * TEST_PI, err0, 0.3, 6.0, dist0);
                ok += c.err_last_max_deg < 5.0;
                mean += c.err_last_mean_deg / 20.0;
            }
            print_message("  ea %5.1f ew %5.1f: %2d/20 below 5 deg, mean error over orbit 6 %6.1f deg\n", ea[i], ew[j], ok,
                          mean);
        }
    }
    print_message("other targets and disturbances, over a gain grid: 4 starts 20 deg away, 0.05 deg/s, 6 orbits, "
                  "mean error over orbit 6 [deg]\n");
    {
        static const double ea2[] = {0.5, 1.0, 3.0, 10.0, 100.0}, ew2[] = {1.0, 3.0, 10.0, 30.0};
        static const struct { double alpha_deg, dist_Nm; } cases[] = {{0.0, 0.0}, {45.0, 0.0}, {90.0, 2e-8}, {90.0, 1e-7}};
        size_t c;
        for (c = 0; c < sizeof cases / sizeof cases[0]; ++c) {
            const double d = cases[c].dist_Nm / sqrt(3.0);
            const double dist[3] = {d, d, d};
            print_message("  alpha %.0f deg, constant disturbance %.0e N m:\n", cases[c].alpha_deg, cases[c].dist_Nm);
            for (i = 0; i < sizeof ea2 / sizeof ea2[0]; ++i) {
                char line[256];
                int len = snprintf(line, sizeof line, "    ea %5.1f:", ea2[i]);
                for (j = 0; j < sizeof ew2 / sizeof ew2[0]; ++j) {
                    fsw_pd_state_t sg = make(ew2[j] * p.J[0] * p.w0 / (p.b0_T * p.b0_T),
                                             ea2[i] * p.J[0] * p.w0 * p.w0 / (p.b0_T * p.b0_T), 0.3);
                    test_rng_t r = test_rng(47);
                    double mean = 0.0;
                    int n;
                    for (n = 0; n < 4; ++n) {
                        const closed_loop_t cl = run_closed_loop(&sg, &r, cases[c].alpha_deg * TEST_DEG, 20.0, 0.05, 6.0, dist);
                        mean += cl.err_last_mean_deg / 4.0;
                    }
                    len += snprintf(line + len, sizeof line - (size_t)len, "  ew %4.0f -> %6.1f", ew2[j], mean);
                }
                print_message("%s\n", line);
            }
        }
    }
    print_message("default gains, other targets: 6 starts 20 deg away, 0.05 deg/s, 6 orbits\n");
    for (a = 0; a < sizeof alphas_deg / sizeof alphas_deg[0]; ++a) {
        for (k = 0; k < 2; ++k) {
            const double d = k ? 1e-7 : 0.0;
            const double dist[3] = {d / sqrt(3.0), d / sqrt(3.0), d / sqrt(3.0)};
            fsw_pd_state_t s = make_default();
            test_rng_t r = test_rng(46);
            double mean = 0.0, mx = 0.0;
            int n;
            for (n = 0; n < 6; ++n) {
                const closed_loop_t c = run_closed_loop(&s, &r, alphas_deg[a] * TEST_DEG, 20.0, 0.05, 6.0, dist);
                mean += c.err_last_mean_deg / 6.0;
                mx = fmax(mx, c.err_last_max_deg);
            }
            print_message("  alpha %4.0f deg, constant disturbance %.0e N m: mean error over orbit 6 %6.1f deg, max %6.1f deg\n",
                          alphas_deg[a], d, mean, mx);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config),
        cmocka_unit_test(test_default_gains_are_the_documented_design),
        cmocka_unit_test(test_s_vector_closed_form),
        cmocka_unit_test(test_body_target_dcm),
        cmocka_unit_test(test_torque_law),
        cmocka_unit_test(test_saturation_keeps_direction),
        cmocka_unit_test(test_one_axis_energy_decreases),
        cmocka_unit_test(test_bad_inputs),
        cmocka_unit_test(test_plant_conserves_jacobi_integral),
        cmocka_unit_test(test_acquires_gravity_gradient_target),
        cmocka_unit_test(test_sweep_for_docs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
