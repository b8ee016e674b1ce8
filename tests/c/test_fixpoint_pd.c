/* The attitude law's fixed-point step (fsw_pd_step_fix, docs/fixed-point.md)
 * against the float law (fsw_pd_step) and against law 1 evaluated in double
 * precision on the same inputs and on the constants the fixed step holds
 * (fsw_pd_q_t), over the whole input ranges: field magnitudes from 1e-9 T to
 * 1e-3 T and the exponent's extremes, non-unit quaternions from 1e-10 to
 * 1e10, rates up to 10 rad/s (held to 4 rad/s per axis), every reference,
 * orbit rates valid and not, and several configurations. Decisions (status,
 * faults) must be identical to the float law's, and the saturation too where
 * the reference's peak is farther from m_max than the dipole bound; values
 * agree within bounds derived from the formats (unit quantities in Q15, 15-bit
 * significands elsewhere; see bound_unsat). Then the kernels at their edges,
 * and NaN/inf and out-of-range inputs one by one. Under -fsanitize=undefined (make
 * test-c-asan) every shift and product of the fixed step is checked. */
#include "fsw_test.h"
#include "fsw_pd.h"
#include "fsw_target.h"
#include "fsw_fixmath.h"

#define LSB(f) ldexp(1.0, -(f))

/* The fixed step's formats (fsw_pd.c): unit quantities in Q15, rates with
 * 14 bits of the largest, everything else 15-bit significands, so D = 2^-15
 * is the unit of every error below.
 * Unit quaternion: the input's rounding (half an LSB of 2^-14 of the largest
 * component, <= D |q| per component, 2 D as a 4-vector), 1/sqrt's 1.5 D and
 * the Q15 rounding (D as a 4-vector): |du| <= 4.5 D. A DCM entry is a
 * quadratic form of norm 1 in u: 2 |du| + the rounding, EPS_A = 9.5 D. */
#define D15 ldexp(1.0, -15)
#define EPS_A (9.5 * D15)

/* ---- kernels ------------------------------------------------------------- */

static void test_kernels(void **st)
{
    (void)st;
    /* n 2^e < m 2^te, at the edges of the comparison */
    assert_true(fsw_qm_below(1u, -1, 0x80000000u, -31));   /* 0.5 < 1 */
    assert_false(fsw_qm_below(1u, 0, 0x80000000u, -31));   /* 1 < 1 */
    assert_true(fsw_qm_below(0u, 0, 0x80000000u, -200));
    assert_false(fsw_qm_below(UINT64_C(0x8000000000000001), 0, 0x80000000u, 32)); /* 2^63 + 1 < 2^63 */
    assert_true(fsw_qm_below(UINT64_C(0x7FFFFFFFFFFFFFFF), 0, 0x80000000u, 32));
}

/* The 32-bit kernels of the law: 1/sqrt, sqrt and 1/x at every bit length
 * (and the ends of each), atan2 of Q15 points near the unit circle, the
 * 32-bit shifts, the 15-bit constants and the conversion back to float. */
static void test_kernels16(void **st)
{
    test_rng_t r = test_rng(2105);
    int k, e;
    (void)st;
    assert_true(fsw_qm_rsqrt16(0u, &e) == 0u && fsw_qm_recip16(0u, &e) == 0u && fsw_qm_sqrt16(0u) == 0u);
    for (k = 0; k < 200000; ++k) {
        const int sh = (int)(test_rng_u64(&r) % 32u);
        uint32_t x = (uint32_t)(test_rng_u64(&r) >> 32) >> sh, q;
        if (k < 64) {
            x = (k < 32) ? (1u << (k % 32)) : ~0u >> (k % 32);
        }
        if (x == 0u) {
            continue;
        }
        q = fsw_qm_rsqrt16(x, &e);
        assert_true(q >= (1u << 15) && q <= (1u << 16));
        assert_close(ldexp((double)q, -e) * sqrt((double)x), 1.0, 1.5 * ldexp(1.0, -15));
        q = fsw_qm_recip16(x, &e);
        assert_true(q >= (1u << 14) && q <= (1u << 16));
        assert_close(ldexp((double)q, -e) * (double)x, 1.0, 3.5 * ldexp(1.0, -15));
        assert_close((double)fsw_qm_sqrt16(x), sqrt((double)x), 1.5 * ldexp(1.0, -15) * sqrt((double)x) + 0.5);
    }
    /* atan2 of Q15 points with a norm up to 2^-12 off: within 2e-7 rad of the
     * points' own angle */
    assert_close((double)fsw_qm_atan2_q15(0, 1 << 15) * LSB(30), 0.0, 1e-7);
    assert_close((double)fsw_qm_atan2_q15(1 << 15, 0) * LSB(30), TEST_PI / 2.0, 1e-7);
    for (k = 0; k < 200000; ++k) {
        const double th = (k < 1000) ? (TEST_PI / 2.0) * k / 999.0 : test_rng_range(&r, 0.0, TEST_PI / 2.0);
        const double rr = 1.0 + test_rng_range(&r, -1.0, 1.0) * ldexp(1.0, -12);
        const fsw_q_t y = (fsw_q_t)lround(ldexp(rr * sin(th), 15)), x = (fsw_q_t)lround(ldexp(rr * cos(th), 15));
        assert_close((double)fsw_qm_atan2_q15(y, x) * LSB(30), atan2((double)y, (double)x), 2e-7);
    }
    /* 32-bit shifts: rounding on the magnitude, saturating left, nothing beyond 31 */
    assert_true(fsw_q_rs32(5, 1) == 3 && fsw_q_rs32(-5, 1) == -3 && fsw_q_rs32(-4, 1) == -2 && fsw_q_rs32(INT32_MAX, 40) == 0);
    assert_true(fsw_q_rs32(INT32_MAX, 1) == 1073741824 && fsw_q_rs32(-INT32_MAX, 31) == -1);
    assert_true(fsw_q_sh32(3, -2) == 12 && fsw_q_sh32(-3, -2) == -12 && fsw_q_sh32(7, 0) == 7);
    assert_true(fsw_q_sh32(1 << 29, -2) == INT32_MAX && fsw_q_sh32(-(1 << 29), -2) == -INT32_MAX);
    assert_true(fsw_q_sh32(1, -31) == INT32_MAX && fsw_q_sh32((1 << 29) - 1, -1) == (1 << 30) - 2);
    {
        fsw_qk_t kq;
        assert_int_equal(fsw_qm_k15(FSW_C(0.3), &kq), FSW_OK);
        assert_true(kq.m >= (1 << 14) && kq.m <= (1 << 15));
        assert_close(ldexp((double)kq.m, kq.e), 0.3, ldexp(0.3, -15));
        assert_int_equal(fsw_qm_k15(FSW_C(-1.0), &kq), FSW_OK);
        assert_true(kq.m == -(1 << 14) && kq.e == -14);
        assert_int_equal(fsw_qm_k15((fsw_real_t)test_nan(), &kq), FSW_ERR_INPUT);
    }
    for (k = 0; k < 20000; ++k) {
        const int32_t m = (int32_t)(test_rng_u64(&r) >> 33) - (1 << 30);
        const int ex = (int)(test_rng_u64(&r) % 200u) - 140;
        const double want = ldexp((double)m, ex);
        const double got = (double)fsw_qm_to_real32(m, ex);
        if (sizeof(fsw_real_t) == 4 && fabs(want) < (double)FLT_MIN) {
            assert_true(got == 0.0 || fabs(got - want) <= FSW_TEST_EPS * fabs(want));
        } else if (sizeof(fsw_real_t) == 4 && fabs(want) > (double)FLT_MAX) {
            assert_true(fsw_isfinite((fsw_real_t)got));
        } else {
            assert_close(got, want, FSW_TEST_EPS * fabs(want));
        }
    }
}

static void test_block(void **st)
{
    fsw_q_t q[4];
    int f, k, i;
    test_rng_t r = test_rng(2102);
    (void)st;
    {
        const fsw_real_t z[3] = {FSW_C(0.0), FSW_C(-0.0), FSW_C(1e-45)};
        /* zeros and a float subnormal: nothing to scale (a double holds 1e-45) */
        assert_int_equal(fsw_qm_from_real_block(z, 3, q, &f), sizeof(fsw_real_t) == 4 ? FSW_ERR_RANGE : FSW_OK);
        assert_true(q[0] == 0 && q[1] == 0 && (q[2] == 0) == (sizeof(fsw_real_t) == 4));
    }
    {
        fsw_real_t x[3] = {FSW_C(1.0), (fsw_real_t)test_nan(), FSW_C(2.0)};
        assert_int_equal(fsw_qm_from_real_block(x, 3, q, &f), FSW_ERR_INPUT);
        assert_true(q[0] == 0 && q[1] == 0 && q[2] == 0);
        x[1] = (fsw_real_t)-test_inf();
        assert_int_equal(fsw_qm_from_real_block(x, 3, q, &f), FSW_ERR_INPUT);
    }
    for (k = 0; k < 50000; ++k) {
        fsw_real_t x[4];
        double mx = 0.0;
        const double sc = pow(10.0, test_rng_range(&r, -28.0, 37.0));
        for (i = 0; i < 4; ++i) {
            x[i] = (fsw_real_t)(test_rng_range(&r, -1.0, 1.0) * sc * pow(10.0, -test_rng_range(&r, 0.0, 8.0) * (i & 1)));
            mx = fmax(mx, fabs((double)x[i]));
        }
        assert_int_equal(fsw_qm_from_real_block(x, 4, q, &f), FSW_OK);
        for (i = 0; i < 4; ++i) {
            /* half an LSB; a subnormal float is 0 (fsw_q_from_real) */
            assert_close(ldexp((double)q[i], -f), (double)x[i],
                         fmax(0.5 * ldexp(1.0, -f) * 1.0000001, sizeof(fsw_real_t) == 4 ? (double)FLT_MIN : 0.0));
        }
        assert_true(ldexp(mx, f) >= ldexp(1.0, 29) && ldexp(mx, f) <= ldexp(1.0, 30));
    }
}

/* ---- law 1 in double precision on the fixed step's constants -------------- */

typedef struct {
    double m[3], s[3], att, ff[3];
    double ff_scale[3]; /* J_i times the sum of |terms| of f_i [N m] */
    double ff_rate[3];  /* the absolute errors of f's terms times J_i [N m] */
    double t_scale;  /* |td| + |mu Q^-1 b| + |nu Q^-1 g| [N m]: the torque terms */
    double peak;     /* max |m_i| before saturation */
    double bnorm;
    double wmax;     /* largest |Omega_i|, |ref_i|, w0: the rates' format has 2^-27 of it */
    double sx;       /* |zb across the flow| */
    double a_scale;  /* wn^2 |e| + 2 zeta wn |n_b.Omega| + |n_b.f| + |kin| [rad/s^2]: a_n's terms */
    double fmag;     /* |f| [rad/s^2] */
    double w0;       /* the orbit rate the law uses (0: none) */
    double onorm;    /* |Omega| (held to 4 rad/s per axis) [rad/s] */
    double td[3], tau[3], an, jeff, mu, nu, r1, r2, m11, m12, m22, qbn, qgn;
    double ferr;     /* |error of f| the fixed step may make [rad/s^2] (as ff's bound / J) */
} ref_t;

static double kval(const fsw_qk_t *k) { return ldexp((double)k->m, k->e); }

static void unit_d(const fsw_quat_t *q, double u[4])
{
    const double n = sqrt((double)q->x * q->x + (double)q->y * q->y + (double)q->z * q->z + (double)q->w * q->w);
    u[0] = q->x / n;
    u[1] = q->y / n;
    u[2] = q->z / n;
    u[3] = q->w / n;
}

static void cross_d(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot_d(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* The attitude error and S from q_r = qb (x) qt^-1, as exact as double gets. */
static void ref_s_att(const double p[4], const double t[4], ref_t *o)
{
    const double q[4] = {-t[0], -t[1], -t[2], t[3]};
    double v[3], w;
    int i;
    v[0] = p[3] * q[0] + q[3] * p[0] - (p[1] * q[2] - p[2] * q[1]);
    v[1] = p[3] * q[1] + q[3] * p[1] - (p[2] * q[0] - p[0] * q[2]);
    v[2] = p[3] * q[2] + q[3] * p[2] - (p[0] * q[1] - p[1] * q[0]);
    w = p[3] * q[3] - (p[0] * q[0] + p[1] * q[1] + p[2] * q[2]);
    for (i = 0; i < 3; ++i) {
        o->s[i] = 4.0 * w * v[i];
    }
    o->att = 2.0 * atan2(sqrt(dot_d(v, v)), fabs(w));
}

/* a_n and n_b of law 1 (fsw_pd.c alpha_geometry, alpha_known_accel). */
static double ref_accel(const fsw_pd_state_t *s, const double a[3][3], const double at[3][3], const double om[3],
                        double w0, double n_b[3], ref_t *o)
{
    const fsw_pd_q_t *q = &s->q;
    const double zb[3] = {a[2][0], a[2][1], a[2][2]};
    const double sgn = (zb[0] < 0.0) ? -1.0 : 1.0, sx = sqrt(zb[1] * zb[1] + zb[2] * zb[2]);
    const double e = atan2(sx, fabs(zb[0])) - atan2(sqrt(at[2][1] * at[2][1] + at[2][2] * at[2][2]), fabs(at[2][0]));
    double n_orb[3] = {0.0, -sgn, 0.0}, kin = 0.0, f[3] = {0.0, 0.0, 0.0}, wo[3];
    int i, j;
    o->sx = sx;
    if (sx > 1e-3) {
        double zd[3], sd, nd[3];
        n_orb[1] = -sgn * zb[2] / sx;
        n_orb[2] = sgn * zb[1] / sx;
        for (j = 0; j < 3; ++j) {
            wo[j] = a[0][j] * om[0] + a[1][j] * om[1] + a[2][j] * om[2];
        }
        cross_d(wo, zb, zd);
        sd = (zb[1] * zd[1] + zb[2] * zd[2]) / sx;
        nd[0] = 0.0;
        nd[1] = -sgn * zd[2] / sx - n_orb[1] * sd / sx;
        nd[2] = sgn * zd[1] / sx - n_orb[2] * sd / sx;
        kin = dot_d(nd, wo);
    }
    for (i = 0; i < 3; ++i) {
        n_b[i] = a[i][1] * n_orb[1] + a[i][2] * n_orb[2];
        o->ff[i] = 0.0;
        o->ff_scale[i] = 0.0;
        o->ff_rate[i] = 0.0;
    }
    if (w0 > 0.0 && w0 < 0.1) {
        for (i = 0; i < 3; ++i) {
            const int jj = (i + 1) % 3, kk = (i + 2) % 3;
            const double wj = om[jj] + w0 * a[jj][1], wk = om[kk] + w0 * a[kk][1];
            f[i] = kval(&q->c[i]) * (3.0 * w0 * w0 * a[jj][2] * a[kk][2] - wj * wk)
                 - w0 * (a[jj][1] * om[kk] - a[kk][1] * om[jj]);
            o->ff[i] = -kval(&q->j[i]) * f[i];
            /* the terms' sizes (times the relative error below) and the rates'
             * error (each 2^-14 wmax: conversion and w = Omega + w0 e2) through them */
            o->ff_scale[i] = kval(&q->j[i]) * (fabs(kval(&q->c[i])) * (3.0 * w0 * w0 * fabs(a[jj][2] * a[kk][2]) + fabs(wj * wk))
                                               + w0 * (fabs(a[jj][1] * om[kk]) + fabs(a[kk][1] * om[jj])));
            /* absolute errors: the DCM entries (EPS_A 9.5 2^-15 each) in
             * e3_j e3_k, w0 e2 and e2 x Omega; the rates' half LSB hw (2^-14
             * of wmax): three in w (Omega's and w0's conversions, the sum's
             * rounding), six times w0 in 3 w0^2 e3_j e3_k (w0 twice, the
             * rounding of w0 e3_j e3_k), three in e2 x Omega and w0's own
             * times |e2 x Omega| <= |Omega| */
            {
                const double ea = 9.5 * ldexp(1.0, -15), hw = ldexp(o->wmax, -14);
                const double onorm = sqrt(dot_d(om, om));
                o->ff_rate[i] = kval(&q->j[i])
                              * (fabs(kval(&q->c[i])) * (6.0 * w0 * w0 * ea + (fabs(wj) + fabs(wk)) * (w0 * ea + 3.0 * hw)
                                                         + 6.0 * w0 * hw)
                                 + w0 * (2.0 * ea * onorm + 3.0 * hw) + hw * onorm);
            }
        }
    }
    o->ferr = 0.0;
    for (i = 0; i < 3; ++i) {
        /* the fixed step's f_i within ff's bound / J_i (test_law_equivalence) */
        const double fe = (8.0 * D15 * o->ff_scale[i] + o->ff_rate[i]) / kval(&q->j[i]);
        o->ferr += fe * fe;
    }
    o->ferr = sqrt(o->ferr);
    o->a_scale = fabs(kval(&q->wn2) * e) + fabs(kval(&q->z2wn) * dot_d(n_b, om)) + fabs(dot_d(n_b, f)) + fabs(kin);
    o->fmag = sqrt(dot_d(f, f));
    o->onorm = sqrt(dot_d(om, om));
    o->w0 = (w0 > 0.0 && w0 < 0.1) ? w0 : 0.0;
    return -kval(&q->wn2) * e - kval(&q->z2wn) * dot_d(n_b, om) - dot_d(n_b, f) - kin;
}

static void ref_law(const fsw_pd_state_t *s, const fsw_pd_in_t *in, ref_t *o)
{
    const fsw_pd_q_t *q = &s->q;
    double qb[4], qt[4], a[3][3], at[3][3], om[3], ref[3], b[3], bh[3], n_b[3], g[3], gh[3], td[3];
    double qb_[3], qg[3], tau[3], an, gn, m11, m12, m22, r1, r2, det, mu = 0.0, nu = 0.0, peak = 0.0;
    int i;
    unit_d(&in->q_body_orb, qb);
    unit_d(&in->q_target_orb, qt);
    ref_s_att(qb, qt, o);
    test_dcm_d(qb, a);
    test_dcm_d(qt, at);
    for (i = 0; i < 3; ++i) {
        om[i] = fmax(-4.0, fmin(4.0, (double)in->rate_body_orb_rad_s.v[i]));
        ref[i] = in->rate_ref_rad_s.v[i];
        b[i] = in->b_body_T.v[i];
    }
    if (!(dot_d(ref, ref) <= 0.01)) {
        ref[0] = ref[1] = ref[2] = 0.0;
    }
    o->wmax = ((double)in->omega0_rad_s > 0.0 && (double)in->omega0_rad_s < 0.1) ? (double)in->omega0_rad_s : 0.0;
    for (i = 0; i < 3; ++i) {
        o->wmax = fmax(o->wmax, fmax(fabs(om[i]), fabs(ref[i])));
    }
    o->bnorm = sqrt(dot_d(b, b));
    {
        /* w0 as the fixed step holds it: its float's significand (24 bits of a double) */
        fsw_qk_t k0;
        (void)fsw_qm_k(in->omega0_rad_s, &k0);
        const double w0 = (double)in->omega0_rad_s;
        an = ref_accel(s, a, at, om, (w0 > 0.0 && w0 < 0.1) ? kval(&k0) : 0.0, n_b, o);
    }
    for (i = 0; i < 3; ++i) {
        bh[i] = b[i] / o->bnorm;
        g[i] = n_b[i] * kval(&q->jn[i]);
        td[i] = kval(&q->kw[i]) * (om[i] - ref[i]);
    }
    gn = sqrt(dot_d(g, g));
    for (i = 0; i < 3; ++i) {
        gh[i] = g[i] / gn;
        qb_[i] = bh[i];
        qg[i] = gh[i];
    }
    qb_[2] *= kval(&q->iq);
    qg[2] *= kval(&q->iq);
    /* the system in (mu, |g| nu) with g = n_b J_min / J, as the fixed step */
    m11 = dot_d(bh, qb_);
    m12 = dot_d(bh, qg);
    m22 = dot_d(gh, qg) * kval(&q->eps1);
    r1 = -dot_d(bh, td);
    r2 = an * kval(&q->jmin) / gn - dot_d(gh, td);
    det = m11 * m22 - m12 * m12;
    if (det > 0.0) {
        mu = (r1 * m22 - m12 * r2) / det;
        nu = (m11 * r2 - m12 * r1) / det;
    }
    o->t_scale = 0.0;
    for (i = 0; i < 3; ++i) {
        tau[i] = td[i] + mu * qb_[i] + nu * qg[i];
    }
    o->t_scale = sqrt(dot_d(td, td)) + fabs(mu) * sqrt(dot_d(qb_, qb_)) + fabs(nu) * sqrt(dot_d(qg, qg));
    for (i = 0; i < 3; ++i) {
        o->td[i] = td[i];
        o->tau[i] = tau[i];
    }
    o->an = an;
    o->jeff = kval(&q->jmin) / gn;
    o->mu = mu;
    o->nu = nu;
    o->r1 = r1;
    o->r2 = r2;
    o->m11 = m11;
    o->m12 = m12;
    o->m22 = m22;
    o->qbn = sqrt(dot_d(qb_, qb_));
    o->qgn = sqrt(dot_d(qg, qg));
    cross_d(bh, tau, o->m);
    for (i = 0; i < 3; ++i) {
        o->m[i] /= o->bnorm;
        peak = fmax(peak, fabs(o->m[i]));
    }
    o->peak = peak;
    if (peak > (double)s->cfg.m_max_Am2) {
        for (i = 0; i < 3; ++i) {
            o->m[i] *= (double)s->cfg.m_max_Am2 / peak;
        }
    }
}


/* The direction error of n_b: (zb_y, zb_z) / sx turns by sqrt 2 EPS_A / sx
 * (above sx = 1e-3; below, n_b is a column of A), 1/sqrt and the roundings 3 D,
 * and the rotation by A another EPS_A. */
static double err_n(const ref_t *o)
{
    return EPS_A * (1.0 + 1.5 / fmax(o->sx, 1e-3)) + 3.0 * D15;
}

/* The dipole error bound before saturation, stage by stage (D = 2^-15;
 * fsw_pd.c's formats), first order in each error, with the 2x2 solve's
 * perturbation bound taken exactly:
 *  b_hat (vector): the field's 15-bit block (sqrt 3 halves of 2^-14), 1/sqrt
 *    1.5 D, its Q15 rounding (sqrt 3 halves of 2^-15): ERR_B = 4.1 D;
 *  n_b: err_n; g_hat = J^-1 n_b / |.| turns by up to J_max/J_min err_n, plus
 *    its 14-bit block (sqrt 3 halves of 2^-13), 1/sqrt and Q15: + 5.8 D;
 *  td = k_w (Omega - ref): its 14-bit block 3.5 D |td| and the rates' half
 *    LSBs (hw = 2^-14 of the largest rate, two per axis) through |k_w|;
 *  a_n: the two alpha angles (zb within sqrt 3 EPS_A each, the square root
 *    and CORDIC 2 D) through wn^2, n_b's direction through 2 zeta wn Omega
 *    and f, f's own error (ff's bound / J), kin's (its |Omega|^2 / sx scale
 *    times 2 err_n + 4 EPS_A, the rates' 8 hw |Omega| / sx), the four terms'
 *    15-bit narrowings and sums 3 D;
 *  r1 = -b.td, r2 = a_n J_min / |g'| - g.td (J_min / |g'| 4.5 D);
 *  M: m11 = b.Pb (2 ERR_B), m12 (ERR_B + err_g), m22 (2 (1 + eps) err_g),
 *    each rounded (D, m22 2 D);
 *  the solve: |dx| <= |M^-1| (|dr| + 3.5 D |r| + |dM| |x|) / (1 - |M^-1| |dM|)
 *    (the right-hand sides' 14-bit block) plus 1/det's 3.5 D and the 15-bit
 *    mu, nu (2 D) of |x|; tau's part |S| |dx| + |mu| |dPb| + |nu| |dPg|,
 *    |S| <= |Pb| + |Pg|;
 *  tau: td's error, the solve's, its sums and 14-bit block (3.5 D of the
 *    terms' sum T);
 *  m = b x tau / |B|: b's direction (ERR_B), the cross product's 15-bit
 *    block (1.8 D) and 1/|B| (2 D), times |tau|. */
#define ERR_B (4.1 * D15)
static double bound_unsat(const fsw_pd_state_t *s, const ref_t *o, double j_max, double j_min)
{
    const fsw_pd_q_t *q = &s->q;
    const double kw = fmax(fmax(fabs(kval(&q->kw[0])), fabs(kval(&q->kw[1]))), fabs(kval(&q->kw[2])));
    const double sxm = fmax(o->sx, 1e-3), en = err_n(o), hw = ldexp(o->wmax, -14);
    const double eg = j_max / j_min * en + 5.8 * D15, eps1 = kval(&q->eps1);
    const double tdn = sqrt(o->td[0] * o->td[0] + o->td[1] * o->td[1] + o->td[2] * o->td[2]);
    const double taun = sqrt(o->tau[0] * o->tau[0] + o->tau[1] * o->tau[1] + o->tau[2] * o->tau[2]);
    const double dtd = 3.5 * D15 * tdn + 2.0 * hw * sqrt(3.0) * kw;
    const double dkin = (o->sx > 1e-3) ? o->onorm * o->onorm / sxm * (2.0 * en + 4.0 * EPS_A) + 8.0 * hw * o->onorm / sxm : 0.0;
    const double dan = kval(&q->wn2) * 2.0 * (sqrt(3.0) * EPS_A + 2.0 * D15)
                     + kval(&q->z2wn) * (en * o->onorm + sqrt(3.0) * hw) + en * o->fmag + o->ferr + dkin
                     + 3.0 * D15 * o->a_scale;
    const double dr1 = ERR_B * tdn + dtd, dr2 = o->jeff * (dan + 4.5 * D15 * fabs(o->an)) + eg * tdn + dtd;
    const double dm11 = 2.0 * ERR_B + D15, dm12 = ERR_B + eg + D15, dm22 = 2.0 * eps1 * eg + 2.0 * D15;
    const double dmn = sqrt(dm11 * dm11 + 2.0 * dm12 * dm12 + dm22 * dm22);
    const double tr = o->m11 + o->m22, det = o->m11 * o->m22 - o->m12 * o->m12;
    const double rn = sqrt(o->r1 * o->r1 + o->r2 * o->r2), xn = sqrt(o->mu * o->mu + o->nu * o->nu);
    double dtau;
    if (det > 0.0) {
        const double minv = 2.0 / (tr - sqrt(fmax(tr * tr - 4.0 * det, 0.0))); /* 1 / lambda_min */
        double dx;
        if (minv * dmn >= 1.0) {
            return HUGE_VAL; /* the perturbation may make the system singular */
        }
        dx = minv * (sqrt(dr1 * dr1 + dr2 * dr2) + 3.5 * D15 * rn + dmn * xn) / (1.0 - minv * dmn) + 5.5 * D15 * xn;
        dtau = dtd + (o->qbn + o->qgn) * dx + fabs(o->mu) * (ERR_B + 0.5 * D15) + fabs(o->nu) * (eg + 0.5 * D15);
    } else {
        dtau = dtd;
    }
    dtau += 3.5 * D15 * o->t_scale;
    return (dtau + taun * (ERR_B + 1.8 * D15 + 2.0 * D15)) / o->bnorm;
}

/* Saturated, the same relative to the unsaturated peak, plus the ratio
 * m_i / peak (1/peak 3.5 D, two 15-bit narrowings 2 D). */
static double bound_m(const fsw_pd_state_t *s, const ref_t *o, double j_max, double j_min)
{
    const double m_max = (double)s->cfg.m_max_Am2, rel = bound_unsat(s, o, j_max, j_min);
    return ((o->peak > m_max) ? rel * m_max / o->peak + 6.0 * D15 * m_max : rel);
}

/* Whether the saturation decision may differ from the float law's: the
 * reference's peak within the fixed step's error of m_max. */
static bool near_sat(const fsw_pd_state_t *s, const ref_t *o, double j_max, double j_min)
{
    return fabs(o->peak - (double)s->cfg.m_max_Am2) <= bound_unsat(s, o, j_max, j_min);
}

/* ---- equivalence over the input ranges --------------------------------- */

static void config_variant(fsw_pd_config_t *c, int v)
{
    (void)fsw_pd_config_default(c);
    if (v == 1) {
        c->alpha_q_roll = FSW_C(4.0);
        c->alpha_eps = FSW_C(0.5);
        c->alpha_k_roll = FSW_C(2e5);
    } else if (v == 2) {
        c->inertia_kg_m2 = test_vec(0.03, 0.01, 0.002);
        c->alpha_wn_rad_s = FSW_C(0.2);
        c->alpha_zeta = FSW_C(2.0);
        c->alpha_eps = FSW_C(1e-3);
        c->m_max_Am2 = FSW_C(1.5);
    } else if (v == 3) {
        c->alpha_k_w = FSW_C(0.0);
        c->b_ref_T = FSW_C(5e-5);
        c->alpha_q_roll = FSW_C(1e4);
    }
}

static void random_input(test_rng_t *r, int k, fsw_pd_in_t *in)
{
    fsw_vec3_t u = test_rng_unit(r);
    const int kind = k % 10;
    double bmag = pow(10.0, test_rng_range(r, -5.3, -4.2)), wmag = pow(10.0, test_rng_range(r, -6.0, -1.0));
    if (kind == 7) {
        bmag = pow(10.0, test_rng_range(r, -9.0, -3.0));
    } else if (kind == 8) {
        bmag = pow(10.0, test_rng_range(r, -9.0, 15.0));
        wmag = pow(10.0, test_rng_range(r, -9.0, 1.0));
    }
    in->b_body_T = fsw_vec3_scale(&u, (fsw_real_t)bmag);
    in->b_valid = true;
    in->q_target_orb = fsw_target_quat((fsw_real_t)test_rng_range(r, 0.0, 0.5 * TEST_PI));
    if (kind < 4) {
        in->q_body_orb = test_rng_quat(r);
    } else {
        fsw_vec3_t ax = test_rng_unit(r);
        const fsw_quat_t dq = fsw_quat_from_axis_angle(&ax, (fsw_real_t)pow(10.0, test_rng_range(r, -5.0, 0.3)));
        in->q_body_orb = fsw_quat_mul(&dq, &in->q_target_orb);
    }
    if (kind == 9) {
        /* non-unit quaternions: the law normalises them */
        const fsw_real_t sc = (fsw_real_t)pow(10.0, test_rng_range(r, -10.0, 10.0));
        in->q_body_orb.x *= sc;
        in->q_body_orb.y *= sc;
        in->q_body_orb.z *= sc;
        in->q_body_orb.w *= sc;
        in->q_target_orb.w *= (fsw_real_t)test_rng_range(r, 0.5, 2.0);
    }
    u = test_rng_unit(r);
    in->rate_body_orb_rad_s = fsw_vec3_scale(&u, (fsw_real_t)wmag);
    in->att_valid = true;
    in->omega0_rad_s = (k % 7 == 0) ? FSW_C(0.0) : (fsw_real_t)test_rng_range(r, 9e-4, 1.3e-3);
    in->rate_ref_rad_s = fsw_vec3(FSW_C(0.0), FSW_C(0.0), (k % 3 == 0) ? FSW_C(0.0) : FSW_C(0.02618));
    if (k % 11 == 0) {
        in->rate_ref_rad_s = test_rng_vec(r, 0.05);
    }
}

static void test_law_equivalence(void **st)
{
    test_rng_t r = test_rng(2103);
    double worst_fix = 0.0, worst_flt = 0.0, worst_s = 0.0, worst_att = 0.0, flight_abs = 0.0;
    double flight[3] = {0.0, 0.0, 0.0}; /* flight configuration, 5..63 uT, rates <= 0.1 rad/s: |dm| over m_max */
    int n_flight = 0, n_flight_near = 0;
    int k, v, i, n_sat = 0, n_clip = 0, n_near = 0;
    (void)st;
    for (v = 0; v < 4; ++v) {
        fsw_pd_config_t c;
        fsw_pd_state_t sf, sq;
        config_variant(&c, v);
        assert_int_equal(fsw_pd_init(&sf, &c), FSW_OK);
        assert_int_equal(fsw_pd_init(&sq, &c), FSW_OK);
        assert_true(sq.q.ok == 1u);
        for (k = 0; k < 30000; ++k) {
            fsw_pd_in_t in;
            fsw_pd_out_t of, oq;
            ref_t o;
            fsw_status_t a, b;
            double eb, tol, jm, jn;
            bool clipped, near;
            random_input(&r, k, &in);
            a = fsw_pd_step(&sf, &in, &of);
            b = fsw_pd_step_fix(&sq, &in, &oq);
            /* beyond 4 rad/s per axis the fixed step holds the rate there
             * (docs/fixed-point.md): its saturation follows the reference's */
            clipped = fabs((double)in.rate_body_orb_rad_s.v[0]) > 4.0 || fabs((double)in.rate_body_orb_rad_s.v[1]) > 4.0
                   || fabs((double)in.rate_body_orb_rad_s.v[2]) > 4.0;
            assert_int_equal(a, b);
            if (a != FSW_OK || test_vnorm(&in.b_body_T) < 1e-10) {
                if (!clipped) {
                    assert_int_equal(of.faults, oq.faults);
                    assert_int_equal(of.saturated, oq.saturated);
                }
                continue;
            }
            ref_law(&sq, &in, &o);
            jm = fmax(fmax((double)c.inertia_kg_m2.v[0], (double)c.inertia_kg_m2.v[1]), (double)c.inertia_kg_m2.v[2]);
            jn = fmin(fmin((double)c.inertia_kg_m2.v[0], (double)c.inertia_kg_m2.v[1]), (double)c.inertia_kg_m2.v[2]);
            near = near_sat(&sq, &o, jm, jn);
            n_near += near;
            if (!clipped && !near) {
                assert_int_equal(of.faults, oq.faults);
                assert_int_equal(of.saturated, oq.saturated);
            } else if (!clipped) {
                /* within the fixed step's error of m_max: only the saturation may differ */
                assert_int_equal(of.faults & ~FSW_FAULT_CTRL_SAT, oq.faults & ~FSW_FAULT_CTRL_SAT);
                assert_int_equal(oq.saturated, (oq.faults & FSW_FAULT_CTRL_SAT) != 0u);
            }
            if (clipped && !near) {
                n_clip++;
                assert_int_equal(oq.saturated, o.peak > (double)c.m_max_Am2);
                assert_int_equal(oq.faults, oq.saturated ? FSW_FAULT_CTRL_SAT : 0u);
            }
            eb = bound_m(&sq, &o, jm, jn);
            if (v == 0 && k % 10 < 7) {
                double dm = 0.0;
                for (i = 0; i < 3; ++i) {
                    dm = fmax(dm, fabs((double)oq.dipole_Am2.v[i] - o.m[i]));
                }
                dm /= (double)c.m_max_Am2;
                flight_abs = fmax(flight_abs, dm);
                n_flight++;
                n_flight_near += near;
                flight[0] += dm > 1e-4;
                flight[1] += dm > 1e-3;
                flight[2] += dm > 1e-2;
            }
            for (i = 0; i < 3; ++i) {
                const double dq = fabs((double)oq.dipole_Am2.v[i] - o.m[i]) - FSW_TEST_EPS * fabs(o.m[i]);
                const double df = fabs((double)of.dipole_Am2.v[i] - o.m[i]);
                worst_fix = fmax(worst_fix, dq / eb);
                worst_flt = clipped ? worst_flt : fmax(worst_flt, df / eb);
                assert_true(dq <= eb);
                assert_true(fabs((double)oq.dipole_Am2.v[i]) <= (double)c.m_max_Am2);
                /* S = 4 w v: each unit quaternion within 4.5 D, q_r within
                 * their sum plus its Q15 rounding (10 D as a 4-vector), so
                 * 4 (|w| + |v_i|) 10 D <= 4 sqrt 2 10 D; plus the float output */
                tol = 57.0 * D15 + 2.0 * FSW_TEST_EPS * fabs(o.s[i]);
                worst_s = fmax(worst_s, fabs((double)oq.s_vec.v[i] - o.s[i]) / tol);
                assert_close(oq.s_vec.v[i], o.s[i], tol);
                /* ff = -J f: f's terms narrowed to 15 bits, rounded and summed
                 * (8 D of each), their inputs' absolute errors (ff_rate), and
                 * the float output */
                assert_close(oq.ff_torque_Nm.v[i], o.ff[i], 8.0 * D15 * o.ff_scale[i] + o.ff_rate[i] + FSW_TEST_EPS * fabs(o.ff[i]));
                assert_true(oq.i_torque_Nm.v[i] == FSW_C(0.0));
            }
            /* the angle 2 atan2(|v|, |w|): q_r within 10 D, |v|'s square root
             * 2 D, the CORDIC 2e-7 rad, doubled */
            tol = 2.0 * (12.0 * D15 + 2e-7);
            worst_att = fmax(worst_att, fabs((double)oq.att_err_rad - o.att) / tol);
            assert_close(oq.att_err_rad, o.att, tol);
            n_sat += oq.saturated;
        }
    }
    print_message("pd fixed: worst dipole error %.3g of its bound (float law: %.3g of it), S %.3g, angle %.3g; "
                  "%d saturated, %d beyond 4 rad/s, %d within the bound of m_max\n", worst_fix, worst_flt, worst_s, worst_att,
                  n_sat, n_clip, n_near);
    print_message("pd fixed, flight configuration, %d inputs of 5..63 uT and <= 0.1 rad/s: dipole error above 1e-4, 1e-3, "
                  "1e-2 of m_max in %.0f, %.0f, %.0f of them, worst %.3g of m_max; %d within the bound of m_max\n",
                  n_flight, flight[0], flight[1], flight[2], flight_abs, n_flight_near);
}

/* One input against the float law: identical status, faults and saturated
 * flag (but for the saturation within the fixed step's error of m_max);
 * dipole within the bound of the double-precision reference. */
static void check_one(fsw_pd_state_t *sf, fsw_pd_state_t *sq, const fsw_pd_in_t *in, fsw_status_t want)
{
    fsw_pd_out_t of, oq;
    const fsw_status_t a = fsw_pd_step(sf, in, &of), b = fsw_pd_step_fix(sq, in, &oq);
    const fsw_real_t *j = sq->cfg.inertia_kg_m2.v;
    const double jm = (double)fmax(fmax(j[0], j[1]), j[2]), jn = (double)fmin(fmin(j[0], j[1]), j[2]);
    bool near = false, have = false;
    ref_t o;
    int i;
    assert_int_equal(a, want);
    assert_int_equal(b, want);
    if ((a == FSW_OK || (a == FSW_ERR_INPUT && of.faults == FSW_FAULT_CONFIG)) && test_vnorm(&in->b_body_T) > 1e-10
        && of.dipole_Am2.v[0] != FSW_C(0.0)) {
        ref_law(sq, in, &o);
        have = true;
        near = near_sat(sq, &o, jm, jn);
    }
    if (near) {
        assert_int_equal(of.faults & ~FSW_FAULT_CTRL_SAT, oq.faults & ~FSW_FAULT_CTRL_SAT);
        assert_int_equal(oq.saturated, (oq.faults & FSW_FAULT_CTRL_SAT) != 0u);
    } else {
        assert_int_equal(of.faults, oq.faults);
        assert_int_equal(of.saturated, oq.saturated);
    }
    for (i = 0; i < 3; ++i) {
        assert_true(fsw_isfinite(oq.dipole_Am2.v[i]) && fsw_isfinite(oq.s_vec.v[i]) && fsw_isfinite(oq.ff_torque_Nm.v[i]));
        if (of.dipole_Am2.v[i] == FSW_C(0.0)) {
            assert_true(oq.dipole_Am2.v[i] == FSW_C(0.0));
        }
        if (have) {
            assert_close(oq.dipole_Am2.v[i], o.m[i], bound_m(sq, &o, jm, jn) + FSW_TEST_EPS * fabs(o.m[i]));
        }
    }
}

static void test_law_edges(void **st)
{
    fsw_pd_config_t c;
    fsw_pd_state_t sf, sq, bad;
    fsw_pd_in_t in0, in;
    fsw_pd_out_t out;
    test_rng_t r = test_rng(2104);
    const fsw_real_t nan = (fsw_real_t)test_nan(), inf = (fsw_real_t)test_inf();
    int k;
    (void)st;
    (void)fsw_pd_config_default(&c);
    assert_int_equal(fsw_pd_init(&sf, &c), FSW_OK);
    assert_int_equal(fsw_pd_init(&sq, &c), FSW_OK);
    do {
        random_input(&r, 5, &in0);
        in0.rate_ref_rad_s = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.02618));
        in0.omega0_rad_s = FSW_C(1.1e-3);
    } while (fsw_pd_step(&sf, &in0, &out) != FSW_OK || out.saturated);
    check_one(&sf, &sq, &in0, FSW_OK);
    /* no state, an uninitialised one, a configuration the fixed step does not run */
    assert_int_equal(fsw_pd_step_fix(0, &in0, &out), FSW_ERR_NULL);
    assert_int_equal(fsw_pd_step_fix(&sq, 0, &out), FSW_ERR_NULL);
    assert_int_equal(fsw_pd_step_fix(&sq, &in0, 0), FSW_ERR_NULL);
    bad = sq;
    bad.magic = 0u;
    assert_int_equal(fsw_pd_step_fix(&bad, &in0, &out), FSW_ERR_CONFIG);
    assert_int_equal(out.faults, FSW_FAULT_CONFIG);
    c.law = 0u;
    assert_int_equal(fsw_pd_init(&bad, &c), FSW_OK);
    assert_true(bad.q.ok == 0u);
    assert_int_equal(fsw_pd_step_fix(&bad, &in0, &out), FSW_ERR_CONFIG);
    (void)fsw_pd_config_default(&c);
    {
        /* beyond the formats: refused by the -DFSW_FIXED build's init */
        fsw_pd_config_t cb[5];
        int i;
        for (i = 0; i < 5; ++i) {
            (void)fsw_pd_config_default(&cb[i]);
        }
        cb[0].inertia_kg_m2.v[2] = cb[0].inertia_kg_m2.v[0] / FSW_C(1100.0);
        cb[1].alpha_q_roll = FSW_C(0.5);
        cb[2].alpha_eps = FSW_C(2.0);
        cb[3].alpha_k_w = FSW_C(2e9);
        cb[4].alpha_k_roll = FSW_C(1e9);
        cb[4].b_ref_T = FSW_C(1e-4); /* (k_w + k_roll) b_ref^2 = 10 N m s/rad */
        for (i = 0; i < 5; ++i) {
            const fsw_status_t si = fsw_pd_init(&bad, &cb[i]);
            assert_int_equal(si, FSW_TEST_FIXED ? FSW_ERR_CONFIG : FSW_OK);
            if (si == FSW_OK) {
                assert_true(bad.q.ok == 0u);
                assert_int_equal(fsw_pd_step_fix(&bad, &in0, &out), FSW_ERR_CONFIG);
            }
        }
    }
    /* the field: invalid, NaN, inf, zero, below 1e-10 T, |B|^2 overflowing */
    in = in0;
    in.b_valid = false;
    check_one(&sf, &sq, &in, FSW_ERR_INPUT);
    for (k = 0; k < 3; ++k) {
        in = in0;
        in.b_body_T.v[k] = (k == 1) ? -inf : (k == 2) ? inf : nan;
        check_one(&sf, &sq, &in, FSW_ERR_INPUT);
    }
    in = in0;
    in.b_body_T = fsw_vec3(FSW_C(0.0), FSW_C(-0.0), FSW_C(0.0));
    check_one(&sf, &sq, &in, FSW_OK);
    in.b_body_T = fsw_vec3(FSW_C(5e-11), FSW_C(-5e-11), FSW_C(5e-11)); /* |B|^2 = 7.5e-21 */
    check_one(&sf, &sq, &in, FSW_OK);
    in.b_body_T = fsw_vec3(FSW_C(7e-11), FSW_C(-7e-11), FSW_C(7e-11)); /* 1.5e-20 */
    check_one(&sf, &sq, &in, FSW_OK);
    in.b_body_T = fsw_vec3(FSW_C(1e18), FSW_C(-2e18), FSW_C(1e17)); /* 5e36, finite */
    check_one(&sf, &sq, &in, FSW_OK);
    in.b_body_T = fsw_vec3(FSW_C(1e19), FSW_C(-2e19), FSW_C(1e17)); /* overflows a float */
    check_one(&sf, &sq, &in, (sizeof(fsw_real_t) == 4) ? FSW_ERR_INPUT : FSW_OK);
    /* the attitude: invalid, rate NaN/inf, quaternions zero, NaN, below
     * FSW_NORM_EPS, overflowing; with the field invalid too */
    in = in0;
    in.att_valid = false;
    check_one(&sf, &sq, &in, FSW_ERR_INPUT);
    in.b_valid = false;
    check_one(&sf, &sq, &in, FSW_ERR_INPUT);
    for (k = 0; k < 12; ++k) {
        fsw_quat_t *q;
        in = in0;
        q = (k < 6) ? &in.q_body_orb : &in.q_target_orb;
        switch (k % 6) {
        case 0: in.rate_body_orb_rad_s.v[k / 6] = nan; break;
        case 1: in.rate_body_orb_rad_s.v[2 - k / 6] = -inf; break;
        case 2: q->x = q->y = q->z = q->w = FSW_C(0.0); break;
        case 3: q->w = nan; break;
        case 4: q->x = FSW_C(3e-13); q->y = q->z = FSW_C(0.0); q->w = FSW_C(-4e-13); break; /* 5e-13 */
        default: q->x = FSW_C(3e19); q->w = FSW_C(1e19); break; /* |q|^2 overflows a float */
        }
        check_one(&sf, &sq, &in, (k % 6 == 5 && sizeof(fsw_real_t) != 4) ? FSW_OK : FSW_ERR_INPUT);
    }
    in = in0;
    in.q_body_orb.x = FSW_C(3e-12); /* |q| = 5e-12: accepted */
    in.q_body_orb.y = in.q_body_orb.z = FSW_C(0.0);
    in.q_body_orb.w = FSW_C(4e-12);
    check_one(&sf, &sq, &in, FSW_OK);
    in.q_body_orb.x = FSW_C(3e18); /* |q| = 5e18: accepted */
    in.q_body_orb.w = FSW_C(4e18);
    check_one(&sf, &sq, &in, FSW_OK);
    /* the reference: refused (NaN, inf, beyond 0.1 rad/s) means rest, CONFIG */
    for (k = 0; k < 4; ++k) {
        in = in0;
        in.rate_ref_rad_s.v[k % 3] = (k == 0) ? nan : (k == 1) ? -inf : (k == 2) ? FSW_C(0.11) : FSW_C(1e30);
        check_one(&sf, &sq, &in, FSW_ERR_INPUT);
    }
    in.rate_ref_rad_s = fsw_vec3(FSW_C(0.057), FSW_C(-0.057), FSW_C(0.057)); /* 0.0987: accepted */
    check_one(&sf, &sq, &in, FSW_OK);
    /* the orbit rate: no feed-forward when not in (0, 0.1) or not finite */
    for (k = 0; k < 5; ++k) {
        const fsw_real_t w0[5] = {FSW_C(0.0), FSW_C(-1e-3), FSW_C(0.1), FSW_C(0.2), FSW_C(0.0)};
        in = in0;
        in.omega0_rad_s = (k == 4) ? nan : w0[k];
        check_one(&sf, &sq, &in, FSW_OK);
        (void)fsw_pd_step_fix(&sq, &in, &out);
        assert_true(out.ff_torque_Nm.v[0] == FSW_C(0.0) && out.ff_torque_Nm.v[1] == FSW_C(0.0)
                    && out.ff_torque_Nm.v[2] == FSW_C(0.0));
    }
    /* saturation on both sides of m_max: scale the field down until it binds */
    for (k = 0; k < 2000; ++k) {
        fsw_pd_out_t of, oq;
        double peak = 0.0;
        int i;
        random_input(&r, 4, &in);
        (void)fsw_pd_step(&sf, &in, &of);
        for (i = 0; i < 3; ++i) {
            peak = fmax(peak, fabs((double)of.dipole_Am2.v[i]));
        }
        if (of.saturated || peak == 0.0) {
            continue;
        }
        /* m ~ 1/|B|: |B| peak / m_max (1 -+ 1e-4) puts the peak just above or below */
        in.b_body_T = fsw_vec3_scale(&in.b_body_T, (fsw_real_t)(peak / (double)c.m_max_Am2 * ((k & 1) ? 1.0001 : 0.9999)));
        check_one(&sf, &sq, &in, FSW_OK);
        (void)fsw_pd_step_fix(&sq, &in, &oq);
        for (i = 0; i < 3; ++i) {
            assert_true(fabs((double)oq.dipole_Am2.v[i]) <= (double)c.m_max_Am2);
        }
    }
    /* rates beyond 4 rad/s per axis are held there: a finite, saturated
     * command across B, where the float law's arithmetic overflows at 1e30 */
    in = in0;
    in.rate_body_orb_rad_s = fsw_vec3(FSW_C(1e30), FSW_C(-5.0), FSW_C(3e10));
    assert_int_equal(fsw_pd_step_fix(&sq, &in, &out), FSW_OK);
    assert_true(out.saturated && out.faults == FSW_FAULT_CTRL_SAT);
    {
        /* across B to the direction error of b (2 2^-15, in the cross product and
         * in this test's b) times |m| <= sqrt 3 m_max */
        const double mb = test_vdot(&out.dipole_Am2, &in.b_body_T) / test_vnorm(&in.b_body_T);
        assert_close(mb, 0.0, 4.0 * ldexp(1.0, -15) * sqrt(3.0) * (double)c.m_max_Am2);
        assert_close(fmax(fmax(fabs((double)out.dipole_Am2.v[0]), fabs((double)out.dipole_Am2.v[1])),
                          fabs((double)out.dipole_Am2.v[2])), (double)c.m_max_Am2, 0.0);
    }
    assert_int_equal(fsw_pd_step(&sf, &in, &out), (FSW_TEST_FIXED || sizeof(fsw_real_t) != 4) ? FSW_OK : FSW_ERR_INPUT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kernels),
        cmocka_unit_test(test_kernels16),
        cmocka_unit_test(test_block),
        cmocka_unit_test(test_law_equivalence),
        cmocka_unit_test(test_law_edges),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
