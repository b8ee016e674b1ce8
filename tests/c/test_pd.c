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
#include "fsw_target.h"

/* The paper's law (12) with no extension (law 0). */
static fsw_pd_config_t paper_config(void)
{
    fsw_pd_config_t c;
    assert_int_equal(fsw_pd_config_default(&c), FSW_OK);
    c.law = 0u;
    c.reduced = 0u;
    c.norm = 0u;
    c.gg_ff = 0u;
    c.k_i = FSW_C(0.0);
    return c;
}

static fsw_pd_state_t make(double k_w, double k_a, double m_max)
{
    fsw_pd_config_t c = paper_config();
    fsw_pd_state_t s;
    c.k_w = (fsw_real_t)k_w;
    c.k_a = (fsw_real_t)k_a;
    c.m_max_Am2 = (fsw_real_t)m_max;
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    return s;
}

static fsw_pd_state_t make_paper(void)
{
    fsw_pd_config_t c = paper_config();
    fsw_pd_state_t s;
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
        in.omega0_rad_s = FSW_C(1.148e-3);
        in.rate_ref_rad_s = test_vec(0, 0, 0);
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
        in.omega0_rad_s = FSW_C(0.0);
        in.rate_ref_rad_s = test_vec(0, 0, 0);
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
/* What the flight code would measure on the test plant: field, attitude and
 * relative rate, all valid. */
static void pd_in_from_plant(const test_plant_t *p, fsw_pd_in_t *in)
{
    double b[3], om[3];
    tp_field_body(p, b);
    tp_rel_rate(p, (const double(*)[3])p->A, p->w, om);
    in->b_body_T = test_vec(b[0], b[1], b[2]);
    in->b_valid = true;
    in->q_body_orb = tp_quat_of((const double(*)[3])p->A);
    in->att_valid = true;
    in->rate_body_orb_rad_s = test_vec(om[0], om[1], om[2]);
    in->rate_ref_rad_s = test_vec(0, 0, 0);
}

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
    c = paper_config();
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
        double m[3];
        const double dist[3] = {0, 0, 0};
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        double e;
        pd_in_from_plant(&p, &in);
        in.q_target_orb = qt;
        in.omega0_rad_s = FSW_C(0.0);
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
    good.q_target_orb = fsw_target_quat(FSW_C(0.3));
    good.rate_body_orb_rad_s = test_vec(1e-3, 0, 0);
    good.att_valid = true;
    good.omega0_rad_s = FSW_C(1.148e-3);
    good.rate_ref_rad_s = test_vec(0, 0, 0);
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
    /* Omega_z (roll rate about the long axis, relative to the orbital frame)
     * over the last orbit [rad/s] */
    double roll_last_mean, roll_last_min, roll_last_max;
    /* share of the last orbit with Omega_z within 0.15 deg/s of the law-1
     * roll reference (input rate_ref_rad_s) */
    double roll_last_frac_near_ref;
} closed_loop_t;

/* PD (fsw) on the test plant: direct dipole (14), gravity gradient (13),
 * 340 km, 51.6 deg; start err0 away from the alpha target about a random
 * axis with a random relative rate; 1 Hz, dipole held. */
static closed_loop_t run_loop(fsw_pd_state_t *s, test_rng_t *r, double alpha_rad, double err0_deg,
                              double rate0_deg_s, double orbits, const double dist_Nm[3], int alpha_only,
                              double roll_ref_rad_s)
{
    test_plant_t p;
    const fsw_quat_t qt = fsw_target_quat((fsw_real_t)alpha_rad);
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
    out.roll_last_mean = 0.0;
    out.roll_last_min = HUGE_VAL;
    out.roll_last_max = -HUGE_VAL;
    out.roll_last_frac_near_ref = 0.0;
    for (k = 0; k < steps; ++k) {
        double m[3], e;
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        pd_in_from_plant(&p, &in);
        in.rate_ref_rad_s = test_vec(0, 0, roll_ref_rad_s);
        if (alpha_only) {
            (void)fsw_target_nearest((fsw_real_t)alpha_rad, &in.q_body_orb, &in.q_target_orb);
        } else {
            in.q_target_orb = qt;
        }
        in.omega0_rad_s = (fsw_real_t)p.w0;
        (void)fsw_pd_step(s, &in, &o);
        for (i = 0; i < 3; ++i) {
            m[i] = o.dipole_Am2.v[i];
        }
        tp_advance(&p, m, dist_Nm, 1.0, 1.0);
        e = alpha_only
            ? fabs(atan2(sqrt(p.A[2][1] * p.A[2][1] + p.A[2][2] * p.A[2][2]), fabs(p.A[2][0])) - alpha_rad) / TEST_DEG
            : tp_angle_between((const double(*)[3])p.A, (const double(*)[3])AT) / TEST_DEG;
        if (e > 5.0) {
            out.t_settle_s = p.t;
        }
        if (k >= last) {
            tp_rel_rate(&p, (const double(*)[3])p.A, p.w, om);
            out.err_last_mean_deg += e;
            out.err_last_max_deg = fmax(out.err_last_max_deg, e);
            out.roll_last_mean += om[2];
            out.roll_last_min = fmin(out.roll_last_min, om[2]);
            out.roll_last_max = fmax(out.roll_last_max, om[2]);
            out.roll_last_frac_near_ref += (fabs(om[2] - roll_ref_rad_s) < 0.15 * TEST_DEG);
            ++n_last;
        }
    }
    out.err_last_mean_deg /= n_last;
    out.roll_last_mean /= n_last;
    out.roll_last_frac_near_ref /= n_last;
    return out;
}

static closed_loop_t run_closed_loop(fsw_pd_state_t *s, test_rng_t *r, double alpha_rad, double err0_deg,
                                     double rate0_deg_s, double orbits, const double dist_Nm[3])
{
    return run_loop(s, r, alpha_rad, err0_deg, rate0_deg_s, orbits, dist_Nm, 0, 0.0);
}

static void test_acquires_gravity_gradient_target(void **st)
{
    /* ACQUIRE: the alpha = 90 deg target (long axis radial, Lagrange
     * attitude) from up to 60 deg away with 0.3 deg/s, i.e. right after
     * B-dot (mode entry at 0.5 deg/s). Magnetic control acts only across B,
     * so this takes hours (the paper: "several hours"); measured with the
     * default gains, 18 of 20 random starts are below 5 deg over the 6th
     * orbit. The assertion is the statistic, not a picked seed. */
    fsw_pd_state_t s = make_paper();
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
            fsw_pd_state_t s = make_paper();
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

/* ---- extensions (docs/fsw-pd.md, "Extensions") ------------------------- */

static void hold_torque_ref(const fsw_quat_t *q, double w0, const double J[3], double M[3])
{
    /* w0^2 (e2 x J e2 - 3 e3 x J e3) in double from the DCM */
    const fsw_mat3_t a = fsw_quat_to_dcm(q);
    double e2[3], e3[3], je2[3], je3[3], g2[3], g3[3];
    int i;
    for (i = 0; i < 3; ++i) {
        e2[i] = a.m[i][1];
        e3[i] = a.m[i][2];
        je2[i] = J[i] * e2[i];
        je3[i] = J[i] * e3[i];
    }
    tp_cross(e2, je2, g2);
    tp_cross(e3, je3, g3);
    for (i = 0; i < 3; ++i) {
        M[i] = w0 * w0 * (g2[i] - 3.0 * g3[i]);
    }
}

static void test_hold_torque_keeps_body_fixed_in_orbit_frame(void **st)
{
    /* The hold torque is what Euler's equation needs for Omega' = 0 with
     * Omega = 0: the test plant's own dynamics (gravity gradient (13) and
     * omega x J omega), driven by it as a "disturbance", gives zero rate
     * change. It vanishes at the Lagrange attitude (alpha 90 target). */
    test_plant_t p;
    test_rng_t r = test_rng(61);
    int k, i, j;
    tp_init_paper(&p);
    for (k = 0; k < 200; ++k) {
        const fsw_quat_t q = test_rng_quat(&r);
        const fsw_mat3_t a = fsw_quat_to_dcm(&q);
        const fsw_vec3_t j3 = test_vec(p.J[0], p.J[1], p.J[2]);
        const fsw_vec3_t m = fsw_pd_hold_torque(&q, (fsw_real_t)p.w0, &j3);
        double A[3][3], w[3], dA[3][3], dw[3], mz[3] = {0, 0, 0}, M[3], om_dot[3], ref[3], scale;
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                A[i][j] = a.m[i][j];
            }
            w[i] = A[i][1] * p.w0;
            M[i] = m.v[i];
        }
        hold_torque_ref(&q, p.w0, p.J, ref);
        scale = p.w0 * p.w0 * 3.0 * p.J[0];
        assert_vec_close(m, test_vec(ref[0], ref[1], ref[2]), 64 * FSW_TEST_EPS * scale);
        tp_deriv(&p, 0.0, (const double(*)[3])A, w, mz, M, dA, dw);
        /* Omega' = w' - d(A e_y)/dt w0 = w' - dA[:,1] w0 */
        for (i = 0; i < 3; ++i) {
            om_dot[i] = dw[i] - dA[i][1] * p.w0;
            assert_close(om_dot[i], 0.0, 64 * FSW_TEST_EPS * scale / p.J[2] + 1e-300);
        }
    }
    {
        const fsw_quat_t q90 = fsw_target_quat((fsw_real_t)(0.5 * TEST_PI));
        const fsw_vec3_t j3 = test_vec(p.J[0], p.J[1], p.J[2]);
        const fsw_vec3_t m = fsw_pd_hold_torque(&q90, (fsw_real_t)p.w0, &j3);
        assert_true(test_vnorm(&m) <= 16 * FSW_TEST_EPS * p.w0 * p.w0 * p.J[0]);
    }
}

static void test_gg_feedforward_cancels_across_b(void **st)
{
    /* With k_w = k_a = 0 only the feed-forward acts: m x B is exactly the
     * hold torque at the target minus its component along B (m x B =
     * M - (M.b) b for m = B x M / |B|^2), and m stays perpendicular to B. */
    fsw_pd_config_t c = paper_config();
    fsw_pd_state_t s;
    test_rng_t r = test_rng(62);
    const double J[3] = {1.2e-2, 1.1e-2, 0.5e-2}, w0 = 1.148e-3;
    int k;
    c.k_w = FSW_C(0.0);
    c.k_a = FSW_C(0.0);
    c.gg_ff = 1u;
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    for (k = 0; k < 1000; ++k) {
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        fsw_vec3_t torque;
        double M[3], bn, mb, expect[3];
        int i;
        in.b_body_T = test_rng_vec(&r, 5e-5);
        in.b_valid = true;
        in.q_body_orb = test_rng_quat(&r);
        in.q_target_orb = fsw_target_quat((fsw_real_t)test_rng_range(&r, 0.0, 0.5 * TEST_PI));
        in.rate_body_orb_rad_s = test_rng_vec(&r, 0.01);
        in.att_valid = true;
        in.omega0_rad_s = (fsw_real_t)w0;
        in.rate_ref_rad_s = test_vec(0, 0, 0);
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        hold_torque_ref(&in.q_target_orb, w0, J, M);
        bn = test_vnorm(&in.b_body_T);
        mb = (M[0] * in.b_body_T.v[0] + M[1] * in.b_body_T.v[1] + M[2] * in.b_body_T.v[2]) / (bn * bn);
        for (i = 0; i < 3; ++i) {
            expect[i] = M[i] - mb * in.b_body_T.v[i];
        }
        torque = fsw_vec3_cross(&o.dipole_Am2, &in.b_body_T);
        assert_vec_close(torque, test_vec(expect[0], expect[1], expect[2]), 64 * FSW_TEST_EPS * 3.0 * w0 * w0 * J[0]);
        assert_close(test_vdot(&o.dipole_Am2, &in.b_body_T), 0.0, 32 * FSW_TEST_EPS * test_vnorm(&o.dipole_Am2) * bn + 1e-300);
    }
    /* no orbit rate: no feed-forward, zero dipole */
    {
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        in.b_body_T = test_vec(2e-5, -1e-5, 3e-5);
        in.b_valid = true;
        in.q_body_orb = fsw_quat_identity();
        in.q_target_orb = fsw_target_quat(FSW_C(0.5));
        in.rate_body_orb_rad_s = test_vec(0, 0, 0);
        in.att_valid = true;
        in.omega0_rad_s = (fsw_real_t)test_nan();
        in.rate_ref_rad_s = test_vec(0, 0, 0);
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    }
}

static void test_normalised_gains_invariant_to_field_scale(void **st)
{
    /* norm = 1: the torque m x B does not change when |B| is scaled (and
     * equals the un-normalised law's torque at |B| = b_ref); norm = 0: it
     * scales with |B|^2. */
    fsw_pd_config_t c = paper_config();
    fsw_pd_state_t sn, s0;
    test_rng_t r = test_rng(63);
    int k;
    c.norm = 1u;
    assert_int_equal(fsw_pd_init(&sn, &c), FSW_OK);
    c.norm = 0u;
    assert_int_equal(fsw_pd_init(&s0, &c), FSW_OK);
    for (k = 0; k < 500; ++k) {
        fsw_pd_in_t in, in2;
        fsw_pd_out_t o1, o2, oref;
        fsw_vec3_t t1, t2, tref;
        const double f = test_rng_range(&r, 0.2, 5.0);
        in.b_body_T = test_rng_unit(&r);
        in.b_body_T = fsw_vec3_scale(&in.b_body_T, c.b_ref_T);
        in.b_valid = true;
        in.q_body_orb = test_rng_quat(&r);
        in.q_target_orb = test_rng_quat(&r);
        in.rate_body_orb_rad_s = test_rng_vec(&r, 0.002);
        in.att_valid = true;
        in.omega0_rad_s = FSW_C(1.148e-3);
        in.rate_ref_rad_s = test_vec(0, 0, 0);
        in2 = in;
        in2.b_body_T = fsw_vec3_scale(&in.b_body_T, (fsw_real_t)f);
        assert_int_equal(fsw_pd_step(&sn, &in, &o1), FSW_OK);
        assert_int_equal(fsw_pd_step(&sn, &in2, &o2), FSW_OK);
        assert_int_equal(fsw_pd_step(&s0, &in, &oref), FSW_OK);
        assert_false(o1.saturated || o2.saturated);
        t1 = fsw_vec3_cross(&o1.dipole_Am2, &in.b_body_T);
        t2 = fsw_vec3_cross(&o2.dipole_Am2, &in2.b_body_T);
        tref = fsw_vec3_cross(&oref.dipole_Am2, &in.b_body_T);
        assert_vec_close(t2, t1, 64 * FSW_TEST_EPS * test_vnorm(&t1) + 1e-300);
        assert_vec_close(t1, tref, 64 * FSW_TEST_EPS * test_vnorm(&t1) + 1e-300);
        assert_int_equal(fsw_pd_step(&s0, &in2, &o2), FSW_OK);
        t2 = fsw_vec3_cross(&o2.dipole_Am2, &in2.b_body_T);
        t1 = fsw_vec3_scale(&tref, (fsw_real_t)(f * f));
        assert_vec_close(t2, t1, 64 * FSW_TEST_EPS * test_vnorm(&t1) + 1e-300);
    }
}

static double alpha_of_dcm(const fsw_mat3_t *a)
{
    return atan2(sqrt((double)a->m[2][1] * a->m[2][1] + (double)a->m[2][2] * a->m[2][2]), fabs((double)a->m[2][0]));
}

static void test_nearest_target_keeps_alpha_and_is_nearest(void **st)
{
    /* For random attitudes and angles: the target's alpha is the one asked
     * for; the rotation from the body to it equals |alpha_body - alpha|,
     * which is a lower bound for any member of the family (a rotation by
     * phi moves the long axis by at most phi, and alpha by at most that),
     * so it is the nearest; the long axis keeps its end and its azimuth
     * about x_orb. Tolerance: acos-type losses near equal angles. */
    test_rng_t r = test_rng(64);
    const double tol = 2e3 * FSW_TEST_EPS + 1e-6 * (FSW_TEST_EPS > 1e-10);
    int k;
    for (k = 0; k < 2000; ++k) {
        const fsw_quat_t qb = test_rng_quat(&r);
        const double alpha = test_rng_range(&r, 0.0, 0.5 * TEST_PI);
        fsw_quat_t qt;
        fsw_mat3_t ab, at;
        double ab_alpha, at_alpha, ang, pb, pt, cross_az;
        assert_int_equal(fsw_target_nearest((fsw_real_t)alpha, &qb, &qt), FSW_OK);
        assert_close(fsw_quat_norm(&qt), 1.0, 8 * FSW_TEST_EPS);
        ab = fsw_quat_to_dcm(&qb);
        at = fsw_quat_to_dcm(&qt);
        ab_alpha = alpha_of_dcm(&ab);
        at_alpha = alpha_of_dcm(&at);
        assert_close(at_alpha, alpha, sqrt(tol));
        ang = fsw_quat_angle_between(&qb, &qt);
        assert_close(ang, fabs(ab_alpha - alpha), sqrt(tol));
        /* same end of the long axis and same azimuth about x_orb */
        assert_true((double)ab.m[2][0] * at.m[2][0] >= -tol);
        pb = sqrt((double)ab.m[2][1] * ab.m[2][1] + (double)ab.m[2][2] * ab.m[2][2]);
        pt = sqrt((double)at.m[2][1] * at.m[2][1] + (double)at.m[2][2] * at.m[2][2]);
        if (pb > 1e-2 && pt > 1e-2) {
            cross_az = ((double)ab.m[2][1] * at.m[2][2] - (double)ab.m[2][2] * at.m[2][1]) / (pb * pt);
            assert_close(cross_az, 0.0, sqrt(tol));
            assert_true((double)ab.m[2][1] * at.m[2][1] + (double)ab.m[2][2] * at.m[2][2] > 0.0);
        }
    }
    /* on the flow line the azimuth is the guidance's (radial): the guidance target */
    {
        fsw_quat_t qt;
        const fsw_quat_t q0 = fsw_target_quat(FSW_C(0.0)), g = fsw_target_quat(FSW_C(0.7));
        fsw_mat3_t at, ag;
        assert_int_equal(fsw_target_nearest(FSW_C(0.7), &q0, &qt), FSW_OK);
        at = fsw_quat_to_dcm(&qt);
        ag = fsw_quat_to_dcm(&g);
        assert_close(at.m[2][0], ag.m[2][0], 64 * FSW_TEST_EPS);
        assert_close(at.m[2][2], ag.m[2][2], 64 * FSW_TEST_EPS);
    }
    /* bad inputs */
    {
        fsw_quat_t qt, bad = fsw_quat_identity();
        const fsw_quat_t q = fsw_quat_identity();
        assert_int_equal(fsw_target_nearest((fsw_real_t)test_nan(), &q, &qt), FSW_ERR_INPUT);
        assert_true(test_quat_finite(&qt));
        bad.x = (fsw_real_t)test_inf();
        assert_int_equal(fsw_target_nearest(FSW_C(0.3), &bad, &qt), FSW_ERR_INPUT);
        assert_true(test_quat_finite(&qt));
        assert_int_equal(fsw_target_nearest(FSW_C(0.3), NULL, &qt), FSW_ERR_NULL);
        assert_int_equal(fsw_target_nearest(FSW_C(0.3), &q, NULL), FSW_ERR_NULL);
    }
}

static void test_integral_anti_windup(void **st)
{
    /* law 0 with k_i: a constant small error integrates until the integral
     * torque reaches i_max per axis, then stays there; an error beyond
     * i_err_max does not integrate; a saturated command does not integrate. */
    fsw_pd_config_t c = paper_config();
    fsw_pd_state_t s;
    fsw_pd_in_t in;
    fsw_pd_out_t o;
    const fsw_vec3_t ax = test_vec(0.6, 0.0, 0.8);
    const double imax = 2e-7;
    int k, i;
    c.k_i = FSW_C(0.05);
    c.i_max_Nm = (fsw_real_t)imax;
    c.i_err_max_rad = FSW_C(0.2);
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    in.b_body_T = test_vec(2e-5, -1e-5, 3e-5);
    in.b_valid = true;
    in.q_target_orb = fsw_quat_identity();
    in.q_body_orb = fsw_quat_from_axis_angle(&ax, FSW_C(0.1));
    in.rate_body_orb_rad_s = test_vec(0, 0, 0);
    in.att_valid = true;
    in.omega0_rad_s = FSW_C(1.148e-3);
    in.rate_ref_rad_s = test_vec(0, 0, 0);
    {
        /* first step: i_torque = k_i b_ref^2 S dt */
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        for (i = 0; i < 3; ++i) {
            assert_close(o.i_torque_Nm.v[i], c.k_i * c.b_ref_T * c.b_ref_T * o.s_vec.v[i] * c.dt_s,
                         64 * FSW_TEST_EPS * imax);
        }
    }
    for (k = 0; k < 200000; ++k) {
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        for (i = 0; i < 3; ++i) {
            assert_true(fabs((double)o.i_torque_Nm.v[i]) <= imax * (1.0 + 64 * FSW_TEST_EPS));
        }
    }
    /* S = 2 sin(0.1) ax: x and z components at the limit, y zero */
    assert_close(fabs((double)o.i_torque_Nm.v[0]), imax, 64 * FSW_TEST_EPS * imax);
    assert_close(fabs((double)o.i_torque_Nm.v[2]), imax, 64 * FSW_TEST_EPS * imax);
    assert_close(o.i_torque_Nm.v[1], 0.0, 64 * FSW_TEST_EPS * imax);
    /* beyond i_err_max: no change */
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    in.q_body_orb = fsw_quat_from_axis_angle(&ax, FSW_C(0.3));
    for (k = 0; k < 100; ++k) {
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
    }
    assert_vec_close(o.i_torque_Nm, test_vec(0, 0, 0), 0.0);
    /* saturated: no change */
    c.m_max_Am2 = FSW_C(1e-9);
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    in.q_body_orb = fsw_quat_from_axis_angle(&ax, FSW_C(0.1));
    for (k = 0; k < 100; ++k) {
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        assert_true(o.saturated);
    }
    assert_vec_close(o.i_torque_Nm, test_vec(0, 0, 0), 0.0);
}

static void test_alpha_law_torque(void **st)
{
    /* law 1 at rest (Omega = 0, no orbit rate: no damping, no feed-forward):
     * m is perpendicular to B and the torque gives the alpha axis n exactly
     * the acceleration -wn^2 (alpha - alpha_t) (to the softening eps, here
     * its minimum 1e-4) wherever B is not near g = J^-1 n; n, alpha and g are
     * computed here independently from the DCM. Roll weight 1. */
    fsw_pd_config_t c;
    fsw_pd_state_t s;
    test_rng_t r = test_rng(65);
    const double J[3] = {1.2e-2, 1.1e-2, 0.5e-2};
    const double qd = FSW_TEST_FIXED ? ldexp(1.0, -15) : 0.0;
    int k, n_checked = 0;
    (void)fsw_pd_config_default(&c);
    c.alpha_eps = FSW_C(1e-4);
    c.m_max_Am2 = FSW_C(1e9);
    assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
    for (k = 0; k < 2000; ++k) {
        fsw_pd_in_t in;
        fsw_pd_out_t o;
        fsw_mat3_t a;
        fsw_vec3_t torque;
        double alpha_t, alpha, zb[3], sx, sg, n_o[3], n_b[3], g[3], bh[3], bn, bxg[3], gn, acc;
        int i, j;
        in.b_body_T = test_rng_vec(&r, 5e-5);
        in.b_valid = true;
        in.q_body_orb = test_rng_quat(&r);
        alpha_t = test_rng_range(&r, 0.0, 0.5 * TEST_PI);
        in.q_target_orb = fsw_target_quat((fsw_real_t)alpha_t);
        in.rate_body_orb_rad_s = test_vec(0, 0, 0);
        in.att_valid = true;
        in.omega0_rad_s = FSW_C(0.0);
        in.rate_ref_rad_s = test_vec(0, 0, 0);
        assert_int_equal(fsw_pd_step(&s, &in, &o), FSW_OK);
        bn = test_vnorm(&in.b_body_T);
        /* the fixed-point law (-DFSW_FIXED) has b to 7 2^-15 (docs/fixed-point.md) */
        assert_close(test_vdot(&o.dipole_Am2, &in.b_body_T), 0.0,
                     (64 * FSW_TEST_EPS + 7.0 * qd) * test_vnorm(&o.dipole_Am2) * bn + 1e-300);
        a = fsw_quat_to_dcm(&in.q_body_orb);
        for (i = 0; i < 3; ++i) {
            zb[i] = a.m[2][i];
        }
        sx = sqrt(zb[1] * zb[1] + zb[2] * zb[2]);
        if (sx < 1e-2) {
            continue;
        }
        alpha = atan2(sx, fabs(zb[0]));
        sg = zb[0] < 0 ? -1.0 : 1.0;
        n_o[0] = 0.0;
        n_o[1] = -sg * zb[2] / sx;
        n_o[2] = sg * zb[1] / sx;
        for (i = 0; i < 3; ++i) {
            n_b[i] = 0.0;
            for (j = 0; j < 3; ++j) {
                n_b[i] += a.m[i][j] * n_o[j];
            }
            g[i] = n_b[i] / J[i];
            bh[i] = in.b_body_T.v[i] / bn;
        }
        tp_cross(bh, g, bxg);
        gn = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        if (sqrt(bxg[0] * bxg[0] + bxg[1] * bxg[1] + bxg[2] * bxg[2]) < 0.3 * gn) {
            continue;
        }
        torque = fsw_vec3_cross(&o.dipole_Am2, &in.b_body_T);
        acc = g[0] * torque.v[0] + g[1] * torque.v[1] + g[2] * torque.v[2];
        {
            const double want = -(double)c.alpha_wn_rad_s * c.alpha_wn_rad_s * (alpha - alpha_t);
            /* the fixed-point law's alpha and the target's from Q15 DCMs, each
             * within 9.5 2^-15 rad (docs/fixed-point.md), through wn^2 */
            assert_close(acc, want, 2e-3 * fabs(want) + (1e3 * FSW_TEST_EPS + 19.0 * qd) * (double)c.alpha_wn_rad_s * c.alpha_wn_rad_s);
        }
        ++n_checked;
    }
    assert_true(n_checked > 1000);
}

/* law 1 on the test plant: alpha error (not the full attitude error, which
 * this law leaves free) over the last orbit. */
static closed_loop_t run_alpha_loop(fsw_pd_state_t *s, test_rng_t *r, double alpha_rad, double err0_deg,
                                    double rate0_deg_s, double orbits, const double dist_Nm[3],
                                    double roll_ref_rad_s)
{
    return run_loop(s, r, alpha_rad, err0_deg, rate0_deg_s, orbits, dist_Nm, 1, roll_ref_rad_s);
}

static void test_alpha_law_closed_loop(void **st)
{
    /* The default (law 1) on the test plant (gravity gradient, direct dipole
     * field): 4 starts 20 deg away at 0.05 deg/s per angle, 3 orbits, with
     * and without the paper's constant 1e-7 N m per body axis; mean alpha
     * error over the 3rd orbit. Asserted where the law holds (alpha 0, 75,
     * 90 deg; with the constant torque 75 and 90 deg): the worst start below
     * 2 deg (no disturbance) and 10 deg (constant torque); (12) gives 40..88
     * deg for tilted targets (docs table). The other angles are printed, not
     * asserted: between about 10 and 60 deg the free rotation about the long
     * axis / the flow line can spin up and carry alpha away (the measured
     * limit in docs/fsw-pd.md). */
    static const struct { double alpha_deg; int held_free, held_dist; } cases[] = {
        {0.0, 1, 0}, {10.0, 0, 0}, {30.0, 0, 0}, {45.0, 0, 0}, {60.0, 0, 0}, {75.0, 1, 1}, {90.0, 1, 1}};
    size_t a;
    int k, d;
    for (d = 0; d < 2; ++d) {
        const double dv = d ? 1e-7 : 0.0;
        const double dist[3] = {dv, dv, dv};
        for (a = 0; a < sizeof cases / sizeof cases[0]; ++a) {
            test_rng_t r = test_rng(66);
            double worst = 0.0, mean = 0.0;
            for (k = 0; k < 4; ++k) {
                fsw_pd_state_t s = make_default();
                const closed_loop_t c = run_alpha_loop(&s, &r, cases[a].alpha_deg * TEST_DEG, 20.0, 0.05, 3.0, dist, 0.0);
                worst = fmax(worst, c.err_last_mean_deg);
                mean += c.err_last_mean_deg / 4.0;
            }
            print_message("law 1: alpha %4.0f deg, constant %.0e N m per axis: mean alpha error over orbit 3 %6.2f deg "
                          "(worst start %6.2f)%s\n", cases[a].alpha_deg, dv, mean, worst,
                          (d ? cases[a].held_dist : cases[a].held_free) ? "" : "  [limit, not asserted]");
            if (d ? cases[a].held_dist : cases[a].held_free) {
                assert_true(worst < (d ? 10.0 : 2.0));
            }
        }
    }
}

static void test_alpha_law_roll_rate_reference(void **st)
{
    /* law 1 with rate_ref_rad_s = (0, 0, +-1.5 deg/s): the rate damping holds
     * Omega_z (roll about the long axis, relative to the orbital frame) at
     * the reference instead of 0 while the alpha channel holds alpha; drag
     * sees only alpha, so the roll is free. Same runs as
     * test_alpha_law_closed_loop (4 starts 20 deg away, 0.05 deg/s, 3
     * orbits, no disturbance), measured over orbit 3, at the targets that
     * test asserts as held (90 and 75 deg); 60, 45 and 0 deg are printed only.
     * Measured (printed): the roll sits at the reference (within 0.15 deg/s)
     * 55..65% of the orbit; twice per orbit, when B comes near the plane of
     * the long axis and the alpha axis, a roll torque across B would also
     * turn alpha, the alpha channel wins and the roll dips (to ~0.1 deg/s),
     * so the orbit mean is 0.2..0.25 deg/s short of the reference. The alpha
     * error grows from 0.04..0.4 to ~1.6 deg: the spin's angular momentum has
     * to be turned with the orbital frame, a gyroscopic torque w0 J_z w_roll
     * = 1.5e-7 N m, as large as the paper's constant disturbance (1e-7 N m
     * per axis gives 3..6.5 deg at these targets, bound 10 deg there), plus
     * the dips. Bounds: worst-start alpha error over orbit 3 < 3 deg (2x the
     * measured 1.6, between the test_alpha_law_closed_loop bounds without
     * (2 deg) and with (10 deg) a disturbance); for every start the mean
     * Omega_z within 0.4 deg/s of the reference and Omega_z at it (+-0.15
     * deg/s) over at least 40% of the orbit; |Omega_z| < 3 deg/s throughout
     * (no run-away; measured 2.3). With the default reference 0 the same runs
     * keep |Omega_z| < 0.3 deg/s (measured 0.22) and the alpha error within
     * the 2 deg of the existing test: the spin is the reference's doing, and
     * its sign follows the reference's. At alpha 0 the reference makes the
     * loop run away (measured: alpha error ~45 deg, roll up to ~20 deg/s;
     * printed, not asserted: a limit of the flight law, not of this test). */
    static const struct { double alpha_deg; int asserted; const char *note; } cases[] = {
        {90.0, 1, ""}, {75.0, 1, ""}, {60.0, 0, "  [limit, not asserted]"}, {45.0, 0, "  [limit, not asserted]"},
        {0.0, 0, "  [not held with a roll reference, not asserted]"}};
    static const double refs_deg[] = {0.0, 1.5, -1.5};
    const double dist[3] = {0, 0, 0};
    size_t a, j;
    int k;
    for (a = 0; a < sizeof cases / sizeof cases[0]; ++a) {
        for (j = 0; j < sizeof refs_deg / sizeof refs_deg[0]; ++j) {
            const double ref = refs_deg[j] * TEST_DEG;
            test_rng_t r = test_rng(66);
            double worst = 0.0, rmean = 0.0, rmin = HUGE_VAL, rmax = -HUGE_VAL, fmin_near = 1.0;
            if (!cases[a].asserted && refs_deg[j] < 0.0) {
                continue;
            }
            for (k = 0; k < 4; ++k) {
                fsw_pd_config_t c;
                fsw_pd_state_t s;
                closed_loop_t cl;
                assert_int_equal(fsw_pd_config_default(&c), FSW_OK);
                assert_true(c.law == 1u);
                assert_int_equal(fsw_pd_init(&s, &c), FSW_OK);
                cl = run_alpha_loop(&s, &r, cases[a].alpha_deg * TEST_DEG, 20.0, 0.05, 3.0, dist, ref);
                worst = fmax(worst, cl.err_last_mean_deg);
                rmean += cl.roll_last_mean / 4.0;
                rmin = fmin(rmin, cl.roll_last_min);
                rmax = fmax(rmax, cl.roll_last_max);
                fmin_near = fmin(fmin_near, cl.roll_last_frac_near_ref);
                if (cases[a].asserted && ref != 0.0) {
                    assert_close(cl.roll_last_mean, ref, 0.4 * TEST_DEG);
                    assert_true(cl.roll_last_frac_near_ref >= 0.4);
                }
            }
            print_message("law 1, roll reference %+.1f deg/s, alpha %3.0f deg, orbit 3: alpha error (worst start) "
                          "%6.2f deg; Omega_z mean %+.3f in [%+.3f, %+.3f] deg/s, within 0.15 deg/s of the reference "
                          "%3.0f%% of the time (worst start)%s\n", refs_deg[j], cases[a].alpha_deg, worst,
                          rmean / TEST_DEG, rmin / TEST_DEG, rmax / TEST_DEG, 100.0 * fmin_near,
                          cases[a].note);
            if (cases[a].asserted) {
                if (ref == 0.0) {
                    assert_true(worst < 2.0);
                    assert_true(fmax(fabs(rmin), fabs(rmax)) < 0.3 * TEST_DEG);
                } else {
                    assert_true(worst < 3.0);
                    assert_true(fmax(fabs(rmin), fabs(rmax)) < 3.0 * TEST_DEG);
                }
            }
        }
    }
}

static void test_alpha_roll_rate_input(void **st)
{
    /* |rate_ref| up to FSW_PD_RATE_REF_MAX_RAD_S (0.1 rad/s) accepted; beyond,
     * NaN or inf: rest held, FSW_FAULT_CONFIG, FSW_ERR_INPUT; law 0 does not
     * use it (bit identical output) */
    fsw_pd_config_t c;
    fsw_pd_state_t s0, s1;
    (void)st;
    assert_int_equal(fsw_pd_config_default(&c), FSW_OK);
    {
        fsw_pd_config_t p0 = paper_config();
        test_rng_t r = test_rng(67);
        int k;
        assert_int_equal(fsw_pd_init(&s0, &p0), FSW_OK);
        assert_int_equal(fsw_pd_init(&s1, &p0), FSW_OK);
        for (k = 0; k < 100; ++k) {
            fsw_pd_in_t in, in1;
            fsw_pd_out_t o0, o1;
            in.b_body_T = test_rng_vec(&r, 5e-5);
            in.b_valid = true;
            in.q_body_orb = test_rng_quat(&r);
            in.q_target_orb = test_rng_quat(&r);
            in.rate_body_orb_rad_s = test_rng_vec(&r, 0.01);
            in.att_valid = true;
            in.omega0_rad_s = FSW_C(1.148e-3);
            in.rate_ref_rad_s = test_vec(0, 0, 0);
            in1 = in;
            in1.rate_ref_rad_s = test_vec(0, 0, 1.5 * TEST_DEG);
            assert_int_equal(fsw_pd_step(&s0, &in, &o0), FSW_OK);
            assert_int_equal(fsw_pd_step(&s1, &in1, &o1), FSW_OK);
            assert_true(memcmp(&o0.dipole_Am2, &o1.dipole_Am2, sizeof o0.dipole_Am2) == 0);
        }
    }
    /* law 1: the reference changes the command (it is used); a refused one is rest */
    {
        static const double bad[][3] = {{0, 0, 0.2}, {0, 0, -0.2}, {0.08, 0.08, 0}};
        fsw_pd_in_t in;
        fsw_pd_out_t o0, o1, o2;
        size_t i;
        assert_int_equal(fsw_pd_init(&s0, &c), FSW_OK);
        assert_int_equal(fsw_pd_init(&s1, &c), FSW_OK);
        in.b_body_T = test_vec(2e-5, -1e-5, 1e-5);
        in.b_valid = true;
        in.q_target_orb = fsw_target_quat((fsw_real_t)(0.5 * TEST_PI));
        in.q_body_orb = in.q_target_orb;
        in.rate_body_orb_rad_s = test_vec(0, 0, 0);
        in.att_valid = true;
        in.omega0_rad_s = FSW_C(1.148e-3);
        in.rate_ref_rad_s = test_vec(0, 0, 0);
        assert_int_equal(fsw_pd_step(&s0, &in, &o0), FSW_OK);
        in.rate_ref_rad_s = test_vec(0, 0, 1.5 * TEST_DEG);
        assert_int_equal(fsw_pd_step(&s1, &in, &o1), FSW_OK);
        {
            /* the extra torque spins the body up about +z */
            const fsw_vec3_t t0 = fsw_vec3_cross(&o0.dipole_Am2, &in.b_body_T);
            const fsw_vec3_t t1 = fsw_vec3_cross(&o1.dipole_Am2, &in.b_body_T);
            assert_true((double)t1.v[2] - (double)t0.v[2] > 0.0);
        }
        in.rate_ref_rad_s = test_vec(0, 0, 0.1);
        assert_int_equal(fsw_pd_step(&s1, &in, &o2), FSW_OK);
        for (i = 0; i < sizeof bad / sizeof bad[0] + 2u; ++i) {
            assert_int_equal(fsw_pd_init(&s1, &c), FSW_OK);
            if (i < sizeof bad / sizeof bad[0]) {
                in.rate_ref_rad_s = test_vec(bad[i][0], bad[i][1], bad[i][2]);
            } else {
                in.rate_ref_rad_s = test_vec(0, 0, (i == sizeof bad / sizeof bad[0]) ? test_nan() : test_inf());
            }
            assert_int_equal(fsw_pd_step(&s1, &in, &o2), FSW_ERR_INPUT);
            assert_true((o2.faults & FSW_FAULT_CONFIG) != 0u);
            assert_true(memcmp(&o0.dipole_Am2, &o2.dipole_Am2, sizeof o0.dipole_Am2) == 0);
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
        cmocka_unit_test(test_hold_torque_keeps_body_fixed_in_orbit_frame),
        cmocka_unit_test(test_gg_feedforward_cancels_across_b),
        cmocka_unit_test(test_normalised_gains_invariant_to_field_scale),
        cmocka_unit_test(test_nearest_target_keeps_alpha_and_is_nearest),
        cmocka_unit_test(test_integral_anti_windup),
        cmocka_unit_test(test_alpha_law_torque),
        cmocka_unit_test(test_alpha_law_closed_loop),
        cmocka_unit_test(test_alpha_law_roll_rate_reference),
        cmocka_unit_test(test_alpha_roll_rate_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
