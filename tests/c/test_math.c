/* fsw_math: quaternion algebra, DCM, skew (9), kinematics (10), guarded
 * normalisation and saturation.
 *
 * Tolerances: N * FSW_TEST_EPS where N bounds the rounding of the few dozen
 * flops behind each compared value (each flop adds at most one unit
 * roundoff; the values are O(1)), so the same claim holds in float and
 * double. Kinematics tolerances add the truncation error of the numerical
 * scheme, stated where used. */
#include "fsw_test.h"
#include "fsw_libm.h"

#define N_RANDOM 500

static fsw_mat3_t mat_of(const double a[3][3])
{
    fsw_mat3_t m;
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            m.m[i][j] = (fsw_real_t)a[i][j];
        }
    }
    return m;
}

static double det3(const fsw_mat3_t *a)
{
    return (double)a->m[0][0] * ((double)a->m[1][1] * a->m[2][2] - (double)a->m[1][2] * a->m[2][1])
         - (double)a->m[0][1] * ((double)a->m[1][0] * a->m[2][2] - (double)a->m[1][2] * a->m[2][0])
         + (double)a->m[0][2] * ((double)a->m[1][0] * a->m[2][1] - (double)a->m[1][1] * a->m[2][0]);
}

static void test_product_composes_dcm(void **st)
{
    /* A(p (x) q) = A(p) A(q): the convention everything else relies on.
     * Each entry: quaternion product (~7 flops) then DCM (~5) vs two DCMs
     * and a 3-term dot product: 32 eps covers it with margin. */
    test_rng_t r = test_rng(1);
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_quat_t p = test_rng_quat(&r), q = test_rng_quat(&r);
        const fsw_quat_t pq = fsw_quat_mul(&p, &q);
        const fsw_mat3_t a_pq = fsw_quat_to_dcm(&pq);
        const fsw_mat3_t a_p = fsw_quat_to_dcm(&p), a_q = fsw_quat_to_dcm(&q);
        const fsw_mat3_t prod = fsw_mat3_mul(&a_p, &a_q);
        assert_mat_close(a_pq, prod, 32 * FSW_TEST_EPS);
        /* |p (x) q| = |p||q| */
        assert_close(fsw_quat_norm(&pq), 1.0, 8 * FSW_TEST_EPS);
    }
}

static void test_conjugate_is_inverse(void **st)
{
    test_rng_t r = test_rng(2);
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_quat_t q = test_rng_quat(&r);
        const fsw_quat_t qc = fsw_quat_conj(&q);
        const fsw_quat_t e = fsw_quat_mul(&q, &qc);
        const fsw_mat3_t a = fsw_quat_to_dcm(&q), ac = fsw_quat_to_dcm(&qc);
        const fsw_mat3_t at = fsw_mat3_transpose(&a);
        assert_close(e.x, 0.0, 8 * FSW_TEST_EPS);
        assert_close(e.y, 0.0, 8 * FSW_TEST_EPS);
        assert_close(e.z, 0.0, 8 * FSW_TEST_EPS);
        assert_close(e.w, 1.0, 8 * FSW_TEST_EPS);
        assert_mat_close(ac, at, 0.0); /* the formula is exactly symmetric in the sign of the vector part */
    }
}

static void test_dcm_orthogonal(void **st)
{
    /* A A^T = I and det A = +1 on random unit quaternions; also for a
     * quaternion of norm 1 +- a few eps (as after normalisation). */
    test_rng_t r = test_rng(3);
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_quat_t q = test_rng_quat(&r);
        const fsw_mat3_t a = fsw_quat_to_dcm(&q);
        const fsw_mat3_t at = fsw_mat3_transpose(&a);
        const fsw_mat3_t aat = fsw_mat3_mul(&a, &at);
        const fsw_mat3_t id = fsw_mat3_identity();
        assert_mat_close(aat, id, 24 * FSW_TEST_EPS);
        assert_close(det3(&a), 1.0, 24 * FSW_TEST_EPS);
    }
}

static void test_quat_dcm_round_trip(void **st)
{
    /* Random attitudes plus each Shepperd branch forced: rotations of ~180
     * deg about x, y and z make w ~ 0 and one vector component dominant. */
    test_rng_t r = test_rng(4);
    int k;
    for (k = 0; k < N_RANDOM + 3; ++k) {
        fsw_quat_t q, q2, qn;
        fsw_mat3_t a;
        if (k < 3) {
            fsw_vec3_t ax = test_vec(k == 0, k == 1, k == 2);
            q = fsw_quat_from_axis_angle(&ax, (fsw_real_t)(TEST_PI - 0.01));
        } else {
            q = test_rng_quat(&r);
        }
        (void)fsw_quat_normalize(&q, &qn);
        a = fsw_quat_to_dcm(&qn);
        q2 = fsw_dcm_to_quat(&a);
        /* Shepperd divides by the largest component (>= 1/2): error within ~16 eps. */
        assert_quat_same_rotation(q2, qn, 16 * FSW_TEST_EPS);
        assert_true(q2.w >= 0.0);
    }
}

static void test_axis_angle_is_frame_rotation(void **st)
{
    /* fsw_quat_from_axis_angle against the frame-rotation matrix written
     * independently in the test (tp_rot), and fsw_quat_rotate against A v. */
    test_rng_t r = test_rng(5);
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_vec3_t n = test_rng_unit(&r);
        const double ang = test_rng_range(&r, -TEST_PI, TEST_PI);
        const double nd[3] = {n.v[0], n.v[1], n.v[2]};
        double rd[3][3];
        const fsw_quat_t q = fsw_quat_from_axis_angle(&n, (fsw_real_t)ang);
        const fsw_mat3_t a = fsw_quat_to_dcm(&q);
        const fsw_vec3_t v = test_rng_vec(&r, 1.0);
        const fsw_vec3_t av = fsw_mat3_mul_vec(&a, &v);
        const fsw_vec3_t qv = fsw_quat_rotate(&q, &v);
        const fsw_vec3_t atv = fsw_mat3_tmul_vec(&a, &av);
        tp_rot(nd, ang, rd);
        assert_mat_close(a, mat_of((const double(*)[3])rd), 16 * FSW_TEST_EPS);
        assert_vec_close(qv, av, 16 * FSW_TEST_EPS);
        assert_vec_close(atv, v, 32 * FSW_TEST_EPS); /* A^T A v = v */
    }
}

static void test_kinematics_finite_difference(void **st)
{
    /* (10) against a central difference of the exact motion for constant
     * Omega: q(t) = dq(Omega, t) (x) q0, which is A(t) = R(|W| t) A0, the
     * body turning at +Omega relative to the reference. Truncation error
     * h^2 |W|^3 / 6; rounding eps / h. */
    test_rng_t r = test_rng(6);
#ifdef FSW_REAL_DOUBLE
    const double h = 1e-5;
#else
    const double h = 1e-2;
#endif
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_vec3_t n = test_rng_unit(&r);
        const double wmag = test_rng_range(&r, 0.01, 1.0);
        const fsw_vec3_t om = fsw_vec3_scale(&n, (fsw_real_t)wmag);
        const fsw_quat_t q0 = test_rng_quat(&r);
        const double t = test_rng_range(&r, 0.0, 3.0);
        const fsw_quat_t dp = fsw_quat_from_axis_angle(&n, (fsw_real_t)(wmag * (t + h)));
        const fsw_quat_t dm = fsw_quat_from_axis_angle(&n, (fsw_real_t)(wmag * (t - h)));
        const fsw_quat_t d0 = fsw_quat_from_axis_angle(&n, (fsw_real_t)(wmag * t));
        const fsw_quat_t qp = fsw_quat_mul(&dp, &q0), qm = fsw_quat_mul(&dm, &q0), qt = fsw_quat_mul(&d0, &q0);
        const fsw_quat_t qd = fsw_quat_derivative(&qt, &om);
        const double tol = h * h * wmag * wmag * wmag / 6.0 + 64.0 * FSW_TEST_EPS / h;
        assert_close(qd.x, ((double)qp.x - qm.x) / (2 * h), tol);
        assert_close(qd.y, ((double)qp.y - qm.y) / (2 * h), tol);
        assert_close(qd.z, ((double)qp.z - qm.z) / (2 * h), tol);
        assert_close(qd.w, ((double)qp.w - qm.w) / (2 * h), tol);
    }
}

static void test_kinematics_integrates_to_rotation(void **st)
{
    /* Integrate (10) with RK4 for 2 s at |Omega| = 0.5 rad/s and compare the
     * DCM with the independent closed form R(n, |W| t) A0 from tp_rot.
     * RK4 error ~ (w h)^5 per step, negligible at h = 0.01; the float build
     * accumulates ~200 steps of roundoff: 400 eps. */
    test_rng_t r = test_rng(7);
    const double h = 0.01, T = 2.0;
    int k, s;
    for (k = 0; k < 20; ++k) {
        const fsw_vec3_t n = test_rng_unit(&r);
        const fsw_vec3_t om = fsw_vec3_scale(&n, FSW_C(0.5));
        fsw_quat_t q = test_rng_quat(&r);
        const fsw_mat3_t a0 = fsw_quat_to_dcm(&q);
        double rd[3][3], a0d[3][3], ad[3][3];
        const double nd[3] = {n.v[0], n.v[1], n.v[2]};
        int i, j;
        for (s = 0; s < (int)(T / h + 0.5); ++s) {
            const fsw_real_t hh = (fsw_real_t)h;
            fsw_quat_t k1 = fsw_quat_derivative(&q, &om), k2, k3, k4, t;
            t.x = q.x + FSW_C(0.5) * hh * k1.x; t.y = q.y + FSW_C(0.5) * hh * k1.y;
            t.z = q.z + FSW_C(0.5) * hh * k1.z; t.w = q.w + FSW_C(0.5) * hh * k1.w;
            k2 = fsw_quat_derivative(&t, &om);
            t.x = q.x + FSW_C(0.5) * hh * k2.x; t.y = q.y + FSW_C(0.5) * hh * k2.y;
            t.z = q.z + FSW_C(0.5) * hh * k2.z; t.w = q.w + FSW_C(0.5) * hh * k2.w;
            k3 = fsw_quat_derivative(&t, &om);
            t.x = q.x + hh * k3.x; t.y = q.y + hh * k3.y; t.z = q.z + hh * k3.z; t.w = q.w + hh * k3.w;
            k4 = fsw_quat_derivative(&t, &om);
            q.x += hh / FSW_C(6.0) * (k1.x + FSW_C(2.0) * k2.x + FSW_C(2.0) * k3.x + k4.x);
            q.y += hh / FSW_C(6.0) * (k1.y + FSW_C(2.0) * k2.y + FSW_C(2.0) * k3.y + k4.y);
            q.z += hh / FSW_C(6.0) * (k1.z + FSW_C(2.0) * k2.z + FSW_C(2.0) * k3.z + k4.z);
            q.w += hh / FSW_C(6.0) * (k1.w + FSW_C(2.0) * k2.w + FSW_C(2.0) * k3.w + k4.w);
        }
        tp_rot(nd, 0.5 * T, rd);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                a0d[i][j] = a0.m[i][j];
            }
        }
        tp_matmul((const double(*)[3])rd, (const double(*)[3])a0d, ad);
        {
            const fsw_mat3_t a = fsw_quat_to_dcm(&q);
            assert_mat_close(a, mat_of((const double(*)[3])ad), 1e-9 + 400 * FSW_TEST_EPS);
        }
    }
}

static void test_skew_matrices(void **st)
{
    /* (9): W_y v = v x y; fsw_skew(y) v = y x v; W_y = skew(y)^T. */
    test_rng_t r = test_rng(8);
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_vec3_t y = test_rng_vec(&r, 2.0), v = test_rng_vec(&r, 2.0);
        const fsw_mat3_t w = fsw_skew_paper(&y), sk = fsw_skew(&y);
        const fsw_mat3_t skt = fsw_mat3_transpose(&sk);
        const fsw_vec3_t wv = fsw_mat3_mul_vec(&w, &v), vy = fsw_vec3_cross(&v, &y);
        const fsw_vec3_t sv = fsw_mat3_mul_vec(&sk, &v), yv = fsw_vec3_cross(&y, &v);
        assert_vec_close(wv, vy, 16 * FSW_TEST_EPS);
        assert_vec_close(sv, yv, 16 * FSW_TEST_EPS);
        assert_mat_close(w, skt, 0.0);
    }
}

static void test_vec_basics(void **st)
{
    test_rng_t r = test_rng(9);
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_vec3_t a = test_rng_vec(&r, 3.0), b = test_rng_vec(&r, 3.0);
        const fsw_vec3_t c = fsw_vec3_cross(&a, &b);
        const fsw_vec3_t s = fsw_vec3_add(&a, &b), d = fsw_vec3_sub(&s, &b);
        /* a x b is orthogonal to a and b; |a x b|^2 + (a.b)^2 = |a|^2|b|^2.
         * Errors scale with the magnitudes: tolerances are relative to |a|^2|b| etc. */
        const double na = test_vnorm(&a), nb = test_vnorm(&b);
        assert_close(fsw_vec3_dot(&c, &a), 0.0, 16 * FSW_TEST_EPS * na * na * nb);
        assert_close(fsw_vec3_dot(&c, &b), 0.0, 16 * FSW_TEST_EPS * na * nb * nb);
        assert_close(test_vdot(&c, &c) + test_vdot(&a, &b) * test_vdot(&a, &b),
                     test_vdot(&a, &a) * test_vdot(&b, &b), 16 * FSW_TEST_EPS * na * na * nb * nb);
        assert_vec_close(d, a, 16 * FSW_TEST_EPS);
        {
            fsw_vec3_t u;
            assert_int_equal(fsw_vec3_normalize(&a, &u), FSW_OK);
            assert_close(test_vnorm(&u), 1.0, 8 * FSW_TEST_EPS);
            assert_close(test_vdot(&u, &a), test_vnorm(&a), 16 * FSW_TEST_EPS * test_vnorm(&a));
        }
    }
}

static void test_normalize_guards(void **st)
{
    fsw_vec3_t u = test_vec(5, 5, 5);
    fsw_quat_t q, qo;
    const fsw_vec3_t zero = test_vec(0, 0, 0), tiny = test_vec(1e-20, 0, 0);
    const fsw_vec3_t vnan = test_vec(test_nan(), 0, 0), vinf = test_vec(0, test_inf(), 0);
    assert_int_equal(fsw_vec3_normalize(&zero, &u), FSW_ERR_INPUT);
    assert_vec_close(u, zero, 0.0);
    u = test_vec(5, 5, 5);
    assert_int_equal(fsw_vec3_normalize(&tiny, &u), FSW_ERR_INPUT);
    assert_vec_close(u, zero, 0.0);
    assert_int_equal(fsw_vec3_normalize(&vnan, &u), FSW_ERR_INPUT);
    assert_vec_close(u, zero, 0.0);
    assert_int_equal(fsw_vec3_normalize(&vinf, &u), FSW_ERR_INPUT);
    assert_vec_close(u, zero, 0.0);
    assert_int_equal(fsw_vec3_normalize(NULL, &u), FSW_ERR_NULL);
    assert_int_equal(fsw_vec3_normalize(&zero, NULL), FSW_ERR_NULL);

    q.x = q.y = q.z = q.w = FSW_C(0.0);
    assert_int_equal(fsw_quat_normalize(&q, &qo), FSW_ERR_INPUT);
    assert_true(qo.w == FSW_C(1.0) && qo.x == FSW_C(0.0));
    q.x = (fsw_real_t)test_nan();
    assert_int_equal(fsw_quat_normalize(&q, &qo), FSW_ERR_INPUT);
    assert_true(qo.w == FSW_C(1.0));
    q.x = (fsw_real_t)test_inf();
    assert_int_equal(fsw_quat_normalize(&q, &qo), FSW_ERR_INPUT);
    assert_int_equal(fsw_quat_normalize(NULL, &qo), FSW_ERR_NULL);
    /* w >= 0 representation, same rotation */
    q.x = FSW_C(0.0); q.y = FSW_C(0.6); q.z = FSW_C(0.0); q.w = -FSW_C(0.8);
    assert_int_equal(fsw_quat_normalize(&q, &qo), FSW_OK);
    assert_true(qo.w > 0.0);
    assert_quat_same_rotation(qo, q, 4 * FSW_TEST_EPS);
    /* a scaled quaternion normalises to the unit one */
    q.x = FSW_C(3.0); q.y = FSW_C(0.0); q.z = FSW_C(0.0); q.w = FSW_C(4.0);
    assert_int_equal(fsw_quat_normalize(&q, &qo), FSW_OK);
    assert_close(qo.x, 0.6, 4 * FSW_TEST_EPS);
    assert_close(qo.w, 0.8, 4 * FSW_TEST_EPS);
}

static void test_dcm_to_quat_bad_input_is_finite(void **st)
{
    fsw_mat3_t a = fsw_mat3_identity();
    fsw_quat_t q;
    a.m[1][2] = (fsw_real_t)test_nan();
    q = fsw_dcm_to_quat(&a);
    assert_true(test_quat_finite(&q));
    a = fsw_mat3_identity();
    a.m[0][0] = (fsw_real_t)test_inf();
    q = fsw_dcm_to_quat(&a);
    assert_true(test_quat_finite(&q));
}

static void test_angle_between(void **st)
{
    test_rng_t r = test_rng(10);
    int k;
    for (k = 0; k < N_RANDOM; ++k) {
        const fsw_quat_t p = test_rng_quat(&r);
        const fsw_vec3_t n = test_rng_unit(&r);
        const double ang = test_rng_range(&r, 0.05, TEST_PI - 0.05);
        const fsw_quat_t d = fsw_quat_from_axis_angle(&n, (fsw_real_t)ang);
        const fsw_quat_t q = fsw_quat_mul(&d, &p);
        /* acos loses precision near its ends: sqrt(eps) there; 0.05 rad
         * margins keep it at ~eps / sin(ang/2). */
        assert_close(fsw_quat_angle_between(&p, &q), ang, 64 * FSW_TEST_EPS / sin(0.025));
        assert_close(fsw_quat_angle_between(&q, &p), ang, 64 * FSW_TEST_EPS / sin(0.025));
    }
    {
        fsw_quat_t p = fsw_quat_identity(), q = fsw_quat_identity();
        q.x = (fsw_real_t)test_nan();
        assert_true(isfinite((double)fsw_quat_angle_between(&p, &q)));
        /* q and -q: zero angle */
        q = p;
        q.w = -q.w;
        assert_close(fsw_quat_angle_between(&p, &q), 0.0, 0.0);
    }
}

static void test_clamp_and_saturation(void **st)
{
    fsw_vec3_t out;
    const fsw_real_t lim = FSW_C(0.3);
    assert_close(fsw_clamp((fsw_real_t)test_nan(), -lim, lim), 0.0, 0.0);
    assert_close(fsw_clamp((fsw_real_t)test_inf(), -lim, lim), lim, 0.0);
    assert_close(fsw_clamp(-(fsw_real_t)test_inf(), -lim, lim), -lim, 0.0);
    assert_close(fsw_clamp(FSW_C(0.1), -lim, lim), 0.1, FSW_TEST_EPS);

    {   /* per axis: each component clipped on its own */
        const fsw_vec3_t a = test_vec(1.0, -0.1, -5.0);
        assert_true(fsw_vec3_saturate_axis(&a, lim, &out));
        assert_vec_close(out, test_vec(0.3, -0.1, -0.3), FSW_TEST_EPS);
    }
    {
        const fsw_vec3_t a = test_vec(test_nan(), test_inf(), -test_inf());
        assert_true(fsw_vec3_saturate_axis(&a, lim, &out));
        assert_vec_close(out, test_vec(0.0, 0.3, -0.3), FSW_TEST_EPS);
    }
    {
        const fsw_vec3_t a = test_vec(0.1, -0.2, 0.3);
        assert_false(fsw_vec3_saturate_axis(&a, lim, &out));
        assert_vec_close(out, a, 0.0);
        assert_false(fsw_vec3_saturate_dir(&a, lim, &out));
        assert_vec_close(out, a, 0.0);
    }
    {   /* direction kept: out parallel to a, largest component at the limit */
        test_rng_t r = test_rng(11);
        int k;
        for (k = 0; k < N_RANDOM; ++k) {
            const fsw_vec3_t a = test_rng_vec(&r, 10.0);
            const bool sat = fsw_vec3_saturate_dir(&a, lim, &out);
            const fsw_vec3_t c = fsw_vec3_cross(&a, &out);
            double peak = 0.0;
            int i;
            for (i = 0; i < 3; ++i) {
                peak = fmax(peak, fabs((double)out.v[i]));
            }
            assert_true(peak <= (double)lim * (1.0 + 2 * FSW_TEST_EPS));
            assert_true(test_vnorm(&c) <= 16 * FSW_TEST_EPS * test_vnorm(&a) * test_vnorm(&out) + 1e-30);
            assert_true(test_vdot(&a, &out) >= 0.0);
            if (sat) {
                assert_close(peak, lim, 2 * FSW_TEST_EPS);
            }
        }
    }
    {
        const fsw_vec3_t a = test_vec(test_nan(), 0.0, 0.0);
        assert_true(fsw_vec3_saturate_dir(&a, lim, &out));
        assert_vec_close(out, test_vec(0, 0, 0), 0.0);
    }
}

static void test_mat3_consistency(void **st)
{
    test_rng_t r = test_rng(12);
    int k;
    for (k = 0; k < 100; ++k) {
        const fsw_quat_t q = test_rng_quat(&r);
        const fsw_mat3_t a = fsw_quat_to_dcm(&q);
        const fsw_mat3_t at = fsw_mat3_transpose(&a);
        const fsw_vec3_t v = test_rng_vec(&r, 1.0);
        const fsw_vec3_t x1 = fsw_mat3_tmul_vec(&a, &v), x2 = fsw_mat3_mul_vec(&at, &v);
        const fsw_mat3_t id = fsw_mat3_identity();
        const fsw_mat3_t ai = fsw_mat3_mul(&a, &id);
        assert_vec_close(x1, x2, 0.0);
        assert_mat_close(ai, a, 0.0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_product_composes_dcm),
        cmocka_unit_test(test_conjugate_is_inverse),
        cmocka_unit_test(test_dcm_orthogonal),
        cmocka_unit_test(test_quat_dcm_round_trip),
        cmocka_unit_test(test_axis_angle_is_frame_rotation),
        cmocka_unit_test(test_kinematics_finite_difference),
        cmocka_unit_test(test_kinematics_integrates_to_rotation),
        cmocka_unit_test(test_skew_matrices),
        cmocka_unit_test(test_vec_basics),
        cmocka_unit_test(test_normalize_guards),
        cmocka_unit_test(test_dcm_to_quat_bad_input_is_finite),
        cmocka_unit_test(test_angle_between),
        cmocka_unit_test(test_clamp_and_saturation),
        cmocka_unit_test(test_mat3_consistency),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
