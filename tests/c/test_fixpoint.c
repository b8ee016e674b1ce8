/* Fixed-point steps (docs/fixed-point.md) against the float ones: the Q
 * primitives at their edges, then fsw_magfilter_step_fix, fsw_bdot_step_fix
 * and fsw_modes_step_fix on the same random sequences as the float steps
 * (fixed seeds), over the whole input ranges, with NaN/inf/out-of-range
 * inputs mixed in. Decisions (status, valid flags, faults, modes) must be
 * identical; values agree within bounds derived from the formats:
 *   b_cal   16 eps |B| (float) + 7.5 LSB40 + 1.5 LSB28 |d|    (fixed)
 *   b_filt  b_cal's bound + u / a_min, u the per-step error of both filters
 *   dB/dt   2 b_filt's bound / dt + 1 LSB40 + 2^-29 |dB/dt| (the reciprocal of dt)
 *   dipole  2 eps |m| (float) + k (2 LSB40/2 + |B| LSB24 + |w| LSB40) + LSB24/2 (fixed)
 * Built in every variant: under -fsanitize=undefined (make test-c-asan) every
 * shift and product of the fixed-point code is checked. In the -DFSW_FIXED
 * build the public steps are the fixed ones, so only the primitives are
 * tested there. */
#include "fsw_test.h"
#include "fsw_fix.h"
#include "fsw_magfilter.h"
#include "fsw_bdot.h"
#include "fsw_modes.h"

#define LSB(f) ldexp(1.0, -(f))

/* ---- primitives ---------------------------------------------------------- */

static void test_conversions(void **st)
{
    fsw_q_t q;
    test_rng_t r = test_rng(1701);
    int k;
    (void)st;
    assert_int_equal(fsw_q_from_real((fsw_real_t)test_nan(), FSW_Q_FIELD, &q), FSW_ERR_INPUT);
    assert_int_equal(q, 0);
    assert_int_equal(fsw_q_from_real((fsw_real_t)test_inf(), FSW_Q_RATE, &q), FSW_ERR_INPUT);
    assert_int_equal(fsw_q_from_real((fsw_real_t)-test_inf(), FSW_Q_RATE, &q), FSW_ERR_INPUT);
    /* the ends of Q24: 128 and beyond saturate with the sign, just below converts */
    assert_int_equal(fsw_q_from_real(FSW_C(128.0), FSW_Q_RATE, &q), FSW_ERR_RANGE);
    assert_int_equal(q, FSW_Q_MAX);
    assert_int_equal(fsw_q_from_real(FSW_C(-1e30), FSW_Q_RATE, &q), FSW_ERR_RANGE);
    assert_int_equal(q, FSW_Q_MIN);
    assert_int_equal(fsw_q_from_real(FSW_C(127.99998), FSW_Q_RATE, &q), FSW_OK);
    assert_true(q > 0 && q <= FSW_Q_MAX);
    /* zero, -0, subnormals, half an LSB rounds away from zero */
    assert_int_equal(fsw_q_from_real(FSW_C(-0.0), FSW_Q_RATE, &q), FSW_OK);
    assert_int_equal(q, 0);
    assert_int_equal(fsw_q_from_real((fsw_real_t)ldexp(1.0, -25), FSW_Q_RATE, &q), FSW_OK);
    assert_int_equal(q, 1);
    assert_int_equal(fsw_q_from_real((fsw_real_t)-ldexp(1.0, -25), FSW_Q_RATE, &q), FSW_OK);
    assert_int_equal(q, -1);
    assert_int_equal(fsw_q_from_real((fsw_real_t)ldexp(1.0, -27), FSW_Q_RATE, &q), FSW_OK);
    assert_int_equal(q, 0);
    assert_true(fsw_q_to_real(0, FSW_Q_FIELD) == FSW_C(0.0));
    assert_true(fsw_q_to_real(FSW_Q_MIN, FSW_Q_RATE) < FSW_C(-127.9));
    /* Q to float from the bits (the FPU-less targets' path, tested in every
     * build): the same float as the integer conversion
     * (ties to even at 25 and more significant bits) times 2^-f */
    {
        const int32_t edge[] = {1, -1, 16777215, 16777216, 16777217, 33554433, 33554435, -33554435,
                                100000007, INT32_MAX, -INT32_MAX};
        size_t i;
        for (i = 0; i < sizeof edge / sizeof edge[0]; ++i) {
            assert_true((double)fsw_q_to_real(edge[i], FSW_Q_RATE) == ldexp((double)(fsw_real_t)edge[i], -FSW_Q_RATE));
            assert_true((double)fsw_q_to_float_bits(edge[i], FSW_Q_RATE) == ldexp((double)(float)edge[i], -FSW_Q_RATE));
        }
        for (k = 0; k < 100000; ++k) {
            const int32_t v = (int32_t)(uint32_t)test_rng_u64(&r) >> (int)(test_rng_u64(&r) % 31u);
            if (v != INT32_MIN && v != 0) {
                assert_true((double)fsw_q_to_real(v, FSW_Q_FIELD) == ldexp((double)(fsw_real_t)v, -FSW_Q_FIELD));
                assert_true((double)fsw_q_to_float_bits(v, FSW_Q_FIELD) == ldexp((double)(float)v, -FSW_Q_FIELD));
            }
        }
    }
    /* round trip: within half an LSB plus the float's own rounding of the result */
    for (k = 0; k < 20000; ++k) {
        const int f = (k % 3 == 0) ? FSW_Q_FIELD : (k % 3 == 1) ? FSW_Q_RATE : FSW_Q_CAL;
        const double range = ldexp(1.0, 31 - f);
        const double x = test_rng_range(&r, -range, range) * pow(10.0, -test_rng_range(&r, 0.0, 6.0));
        const fsw_real_t xr = (fsw_real_t)x;
        assert_int_equal(fsw_q_from_real(xr, f, &q), FSW_OK);
        assert_close(fsw_q_to_real(q, f), xr, 0.5 * LSB(f) + FSW_TEST_EPS * fabs(x) * 2.0);
        assert_close((double)q, ldexp((double)xr, f), 0.5);
    }
}

static void test_nonneg_decode_rshift_sqrt(void **st)
{
    fsw_q_t q, mant;
    int e2, k;
    test_rng_t r = test_rng(1702);
    (void)st;
    /* the float test x >= 0 && finite, -0 included, a tiny negative excluded */
    assert_true(fsw_q_nonneg(FSW_C(-0.0), FSW_Q_RATE, &q));
    assert_false(fsw_q_nonneg(FSW_C(-1e-30), FSW_Q_RATE, &q));
    assert_false(fsw_q_nonneg((fsw_real_t)test_nan(), FSW_Q_RATE, &q));
    assert_false(fsw_q_nonneg((fsw_real_t)test_inf(), FSW_Q_RATE, &q));
    assert_true(fsw_q_nonneg(FSW_C(1e30), FSW_Q_RATE, &q) && q == FSW_Q_MAX);
    assert_int_equal(fsw_q_decode((fsw_real_t)test_nan(), &mant, &e2), FSW_ERR_INPUT);
    for (k = 0; k < 10000; ++k) {
        const fsw_real_t x = (fsw_real_t)(test_rng_range(&r, -1.0, 1.0) * pow(10.0, test_rng_range(&r, -20.0, 20.0)));
        assert_int_equal(fsw_q_decode(x, &mant, &e2), FSW_OK);
        assert_true(mant < (1 << 24) && mant > -(1 << 24));
        /* the float's own significand: exact (double: 24 of its bits) */
        assert_close(ldexp((double)mant, e2), x, FSW_TEST_FIXED || sizeof(fsw_real_t) == 4 ? 0.0 : ldexp(fabs((double)x), -23));
    }
    /* the ARMv6-M product (every build tests it; the M0+ build uses it) */
    {
        const int32_t edge[] = {0, 1, -1, 65535, 65536, -65536, INT32_MAX, -INT32_MAX, INT32_MIN};
        size_t i, j;
        for (i = 0; i < sizeof edge / sizeof edge[0]; ++i) {
            for (j = 0; j < sizeof edge / sizeof edge[0]; ++j) {
                assert_true(fsw_q_smull16(edge[i], edge[j]) == (int64_t)edge[i] * edge[j]);
            }
        }
        for (k = 0; k < 100000; ++k) {
            const int32_t a = (int32_t)(uint32_t)test_rng_u64(&r), b = (int32_t)(uint32_t)test_rng_u64(&r);
            assert_true(fsw_q_smull16(a, b) == (int64_t)a * b);
            assert_true(fsw_q_smull(a, b) == (int64_t)a * b);
        }
    }
    /* rounding shifts: halves away from zero, symmetric */
    assert_true(fsw_q_rshift(3, 1) == 2 && fsw_q_rshift(-3, 1) == -2 && fsw_q_rshift(-2, 1) == -1);
    assert_true(fsw_q_rshift(INT64_C(4611686018427387903), 62) == 1);
    assert_true(fsw_q_rshift(-INT64_C(4611686018427387903), 62) == -1);
    /* the square root: exact below 2^32, within 2^-15 below the truth above */
    assert_true(fsw_q_isqrt64(0u) == 0u && fsw_q_isqrt64(1u) == 1u && fsw_q_isqrt64(0xFFFFFFFFu) == 65535u);
    {
        const uint64_t big = UINT64_C(3) << 62; /* the largest squared norm of a Q vector */
        const double s = sqrt((double)big);
        assert_true(fsw_q_isqrt64(big) <= s && fsw_q_isqrt64(big) >= s * (1.0 - ldexp(1.0, -15)));
    }
    for (k = 0; k < 20000; ++k) {
        const uint64_t x = test_rng_u64(&r) >> (int)(test_rng_u64(&r) % 63u + 1u);
        const double s = sqrt((double)x), g = (double)fsw_q_isqrt64(x);
        assert_true(g <= s + 1e-9 * s && g >= s * (1.0 - ldexp(1.0, -15)) - 1.0);
    }
}

#ifndef FSW_FIXED
/* ---- magnetometer filter --------------------------------------------------- */

typedef struct {
    fsw_magfilter_state_t f, q;
    fsw_magfilter_config_t c;
    double tol_cal, tol_filt, a_min;
    int n_dbdt, n_reject, n_spike;
} mf_pair_t;

static void mf_pair_init(mf_pair_t *p, test_rng_t *r)
{
    int i, j;
    (void)fsw_magfilter_config_default(&p->c);
    p->c.bias_T = test_rng_vec(r, 5e-6);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            p->c.scale.m[i][j] = (fsw_real_t)((i == j ? 1.0 : 0.0) + test_rng_range(r, -0.05, 0.05));
        }
    }
    assert_int_equal(fsw_magfilter_init(&p->f, &p->c), FSW_OK);
    assert_int_equal(fsw_magfilter_init(&p->q, &p->c), FSW_OK);
    assert_true(p->q.q.ok);
    /* |B| <= 80 uT, |d| <= 100 uT; the scale's row sums of |s| <= 1.1 */
    p->tol_cal = 16.0 * FSW_TEST_EPS * 8e-5 + (3.0 * 1.1 + 1.5 + 1.5) * LSB(FSW_Q_FIELD) + 1.5 * LSB(FSW_Q_CAL) * 1e-4;
    /* dt in [0.1, 3] s and tau 2 s: a >= 0.1 / 2.1. Per step, both filters
     * round the update (float 4 eps |B|, fixed LSB40 / 2) and a (float 2 eps,
     * fixed LSB30 / 2) times |b_cal - b_filt| <= 2 b_max. */
    p->a_min = 0.1 / 2.1;
    p->tol_filt = p->tol_cal
                + (4.0 * FSW_TEST_EPS * 8e-5 + 0.5 * LSB(FSW_Q_FIELD) + (2.0 * FSW_TEST_EPS + 0.5 * LSB(FSW_Q_COEF)) * 1.6e-4)
                      / p->a_min;
    p->n_dbdt = p->n_reject = p->n_spike = 0;
}

static void mf_pair_step(mf_pair_t *p, fsw_time_ms_t t_ms, fsw_vec3_t raw, double dt_s)
{
    fsw_magfilter_in_t in;
    fsw_magfilter_out_t of, oq;
    fsw_status_t sf, sq;
    in.t_ms = t_ms;
    in.b_raw_T = raw;
    sf = fsw_magfilter_step(&p->f, &in, &of);
    sq = fsw_magfilter_step_fix(&p->q, &in, &oq);
    assert_int_equal(sq, sf);
    assert_int_equal(oq.b_valid, of.b_valid);
    assert_int_equal(oq.dbdt_valid, of.dbdt_valid);
    assert_int_equal(oq.faults, of.faults);
    assert_int_equal(p->q.spike_count, p->f.spike_count);
    assert_vec_close(oq.b_cal_T, of.b_cal_T, p->tol_cal);
    assert_vec_close(oq.b_filt_T, of.b_filt_T, p->tol_filt);
    /* the float's dB/dt also divides by its float dt (2 eps) */
    assert_vec_close(oq.dbdt_T_s, of.dbdt_T_s,
                     2.0 * p->tol_filt / dt_s + LSB(FSW_Q_FIELD)
                         + (4.0 * FSW_TEST_EPS + ldexp(1.0, -29)) * test_vnorm(&of.dbdt_T_s));
    p->n_dbdt += of.dbdt_valid;
    p->n_reject += !of.b_valid;
}

static void test_magfilter_equivalence(void **st)
{
    test_rng_t r = test_rng(1703);
    int run, k;
    (void)st;
    for (run = 0; run < 40; ++run) {
        static mf_pair_t p;
        fsw_time_ms_t t_ms = 1000u * (fsw_time_ms_t)(1 + run);
        const double w = test_rng_range(&r, 0.0, 0.3), bmag = test_rng_range(&r, 2e-5, 6e-5);
        const fsw_vec3_t axis = test_rng_unit(&r);
        double ang = 0.0;
        mf_pair_init(&p, &r);
        for (k = 0; k < 400; ++k) {
            const double u = test_rng_uniform(&r);
            const double dt = (u < 0.8) ? 1.0 : (u < 0.95) ? test_rng_range(&r, 0.1, 3.0) : test_rng_range(&r, 5.5, 20.0);
            const uint64_t dt_ms = (uint64_t)llround(dt * 1000.0);
            double b[3], raw[3], c, s;
            int i;
            fsw_vec3_t v;
            t_ms += dt_ms;
            ang += w * (double)dt_ms * 1e-3;
            /* a field of constant magnitude turning about `axis` at w, plus noise */
            c = cos(ang);
            s = sin(ang);
            {
                const double e0[3] = {axis.v[1], -axis.v[0], 0.0};
                const double n0 = sqrt(e0[0] * e0[0] + e0[1] * e0[1]) + 1e-30;
                const double e1[3] = {e0[0] / n0, e0[1] / n0, 0.0};
                const double e2[3] = {axis.v[1] * e1[2] - axis.v[2] * e1[1], axis.v[2] * e1[0] - axis.v[0] * e1[2],
                                      axis.v[0] * e1[1] - axis.v[1] * e1[0]};
                for (i = 0; i < 3; ++i) {
                    b[i] = bmag * (c * e1[i] + s * e2[i]) + 3e-7 * test_rng_normal(&r);
                }
            }
            /* the two filters see the same raw reading; b_cal = S b, |S b| < 1.2 |b| */
            for (i = 0; i < 3; ++i) {
                raw[i] = b[i] + (double)p.c.bias_T.v[i];
            }
            v = test_vec(raw[0], raw[1], raw[2]);
            /* faults mixed in: spike, NaN, inf, below/above |B| range, beyond Q40, time backwards */
            if (u > 0.97) {
                const int kind = (int)(test_rng_u64(&r) % 7u);
                if (kind == 0) {
                    v = fsw_vec3_scale(&v, FSW_C(-1.0));
                    ++p.n_spike;
                } else if (kind == 1) {
                    v.v[test_rng_u64(&r) % 3u] = (fsw_real_t)test_nan();
                } else if (kind == 2) {
                    v.v[1] = (fsw_real_t)-test_inf();
                } else if (kind == 3) {
                    v = fsw_vec3_scale(&v, FSW_C(0.05));
                } else if (kind == 4) {
                    v = fsw_vec3_scale(&v, FSW_C(4.0));
                } else if (kind == 5) {
                    v.v[0] = FSW_C(1e30);
                } else {
                    /* out of order: this sample only, the clock goes on */
                    mf_pair_step(&p, t_ms - 2u * dt_ms, v, dt);
                    continue;
                }
            }
            mf_pair_step(&p, t_ms, v, dt);
        }
        assert_true(p.n_dbdt > 200);
    }
}

/* Edges: the largest accepted b_max, a raw axis at the end of Q40, a gap of
 * exactly gap_max, the spike counter's restart, and a configuration that
 * does not fit the formats (refused by the fixed step, as uninitialised). */
static void test_magfilter_edges(void **st)
{
    fsw_magfilter_config_t c;
    fsw_magfilter_state_t f, q;
    fsw_magfilter_in_t in;
    fsw_magfilter_out_t of, oq;
    int k;
    (void)st;
    (void)fsw_magfilter_config_default(&c);
    c.b_max_T = FSW_MAGFILTER_Q_B_MAX_T;
    assert_int_equal(fsw_magfilter_init(&f, &c), FSW_OK);
    assert_int_equal(fsw_magfilter_init(&q, &c), FSW_OK);
    assert_true(q.q.ok);
    for (k = 0; k < 12; ++k) {
        /* 1.9 mT and its opposite: the largest fields and jumps the formats meet */
        const fsw_real_t v = (k % 2 == 0) ? FSW_C(1.9e-3) : FSW_C(-1.9e-3);
        in.t_ms = 1000u * (fsw_time_ms_t)(k + 1) + ((k == 5) ? 3000u : 0u);
        in.b_raw_T = fsw_vec3(v, FSW_C(0.0), FSW_C(0.0));
        assert_int_equal(fsw_magfilter_step_fix(&q, &in, &oq), fsw_magfilter_step(&f, &in, &of));
        assert_int_equal(oq.b_valid, of.b_valid);
        assert_int_equal(oq.faults, of.faults);
        assert_int_equal(q.spike_count, f.spike_count);
        assert_vec_close(oq.b_cal_T, of.b_cal_T, 16.0 * FSW_TEST_EPS * 2e-3 + 2.0 * LSB(FSW_Q_FIELD));
    }
    /* a raw axis beyond +-1.95 mT: rejected as out of range by both */
    in.t_ms += 1000u;
    in.b_raw_T = fsw_vec3(FSW_C(2.0e-3), FSW_C(0.0), FSW_C(0.0));
    assert_int_equal(fsw_magfilter_step_fix(&q, &in, &oq), FSW_ERR_INPUT);
    assert_int_equal(fsw_magfilter_step(&f, &in, &of), FSW_ERR_INPUT);
    assert_int_equal(oq.faults, FSW_FAULT_MAG_INVALID);
    /* configurations beyond the formats: the fixed step refuses them */
    c.b_max_T = FSW_C(2e-3);
    assert_int_equal(fsw_magfilter_init(&q, &c), FSW_OK);
    assert_false(q.q.ok);
    assert_int_equal(fsw_magfilter_step_fix(&q, &in, &oq), FSW_ERR_CONFIG);
    assert_false(oq.b_valid);
    assert_int_equal(oq.faults, FSW_FAULT_MAG_INVALID);
    (void)fsw_magfilter_config_default(&c);
    c.scale.m[0][1] = FSW_C(9.0);
    assert_int_equal(fsw_magfilter_init(&q, &c), FSW_OK);
    assert_false(q.q.ok);
    (void)fsw_magfilter_config_default(&c);
    c.gap_max_s = FSW_C(61.0);
    assert_int_equal(fsw_magfilter_init(&q, &c), FSW_OK);
    assert_false(q.q.ok);
}

/* ---- B-dot ------------------------------------------------------------------ */

static void bdot_compare(fsw_bdot_state_t *s, const fsw_bdot_in_t *in, double k, int *n_sat)
{
    fsw_bdot_out_t of, oq;
    const fsw_status_t sf = fsw_bdot_step(s, in, &of), sq = fsw_bdot_step_fix(s, in, &oq);
    const double m_max = (double)s->cfg.m_max_Am2;
    const double bn = fsw_vec3_isfinite(&in->b_T) ? test_vnorm(&in->b_T) : 0.0;
    const double wn = fsw_vec3_isfinite(&in->spin_ref_rad_s) ? test_vnorm(&in->spin_ref_rad_s) : 0.0;
    /* k times the rounding of dB/dt and w x B (Q40), of w (Q24) times |B| and
     * of B (Q40) times |w|, then of m (Q24) */
    const double dm = k * (2.0 * 0.5 * LSB(FSW_Q_FIELD) + 2.0 * 0.5 * LSB(FSW_Q_RATE) * bn + 2.0 * wn * 0.5 * LSB(FSW_Q_FIELD))
                    + 0.5 * LSB(FSW_Q_DIPOLE);
    int i;
    bool tie = false;
    assert_int_equal(sq, sf);
    for (i = 0; i < 3; ++i) {
        const double mf = (double)of.dipole_Am2.v[i], mq = (double)oq.dipole_Am2.v[i];
        const double tol = dm + 4.0 * FSW_TEST_EPS * fabs(mf);
        /* Within tol of m_max either may clip: then both are within tol of it. */
        assert_close(mq, mf, tol);
        if (fabs(fabs(mf) - m_max) > tol) {
            assert_int_equal(fabs(mq) == m_max, fabs(mf) == m_max);
        } else {
            tie = true;
        }
        assert_true(fabs(mq) <= m_max);
    }
    assert_int_equal(oq.faults & ~(uint32_t)FSW_FAULT_CTRL_SAT, of.faults & ~(uint32_t)FSW_FAULT_CTRL_SAT);
    assert_int_equal((oq.faults & FSW_FAULT_CTRL_SAT) != 0u, oq.saturated);
    if (!tie) {
        assert_int_equal(oq.saturated, of.saturated);
    }
    *n_sat += of.saturated;
}

static void test_bdot_equivalence(void **st)
{
    test_rng_t r = test_rng(1704);
    fsw_bdot_config_t c;
    fsw_bdot_state_t s;
    int k, n_sat = 0;
    (void)st;
    (void)fsw_bdot_config_default(&c);
    assert_int_equal(fsw_bdot_init(&s, &c), FSW_OK);
    for (k = 0; k < 50000; ++k) {
        fsw_bdot_in_t in = {0};
        const double u = test_rng_uniform(&r);
        /* |dB/dt| from 1e-13 T/s (below the LSB) to 1e-2 T/s (deep saturation) */
        in.dbdt_T_s = test_rng_vec(&r, pow(10.0, test_rng_range(&r, -13.0, -2.0)));
        in.dbdt_valid = test_rng_uniform(&r) > 0.02;
        in.b_T = test_rng_vec(&r, 6e-5);
        in.spin_ref_rad_s = (u < 0.5) ? test_vec(0.0, 0.0, 0.0) : test_rng_vec(&r, 0.07);
        if (u > 0.97) {
            const int kind = (int)(test_rng_u64(&r) % 6u);
            if (kind == 0) {
                in.dbdt_T_s.v[1] = (fsw_real_t)test_nan();
            } else if (kind == 1) {
                in.dbdt_T_s.v[2] = (fsw_real_t)test_inf();
            } else if (kind == 2) {
                in.dbdt_T_s.v[0] = FSW_C(-1e30);
            } else if (kind == 3) {
                in.spin_ref_rad_s.v[0] = (fsw_real_t)test_nan();
            } else if (kind == 4) {
                in.spin_ref_rad_s = test_vec(0.0, 1e3, 0.0);
            } else {
                in.spin_ref_rad_s = test_vec(0.01, 0.0, 0.0);
                in.b_T.v[2] = (fsw_real_t)test_inf();
            }
        }
        bdot_compare(&s, &in, 3e4, &n_sat);
    }
    assert_true(n_sat > 5000 && n_sat < 45000);
}

/* The ends of the gain's range (the shift of the product leaves 1..62) and of
 * m_max, the linear/saturated boundary, and |spin_ref| at spin_max. Gains
 * whose command a saturated dB/dt would not saturate are refused. */
static void test_bdot_edges(void **st)
{
    const double gains[] = {0.0, 160.0, 3e4, 1e9, 1e12};
    const double refused[] = {1e-12, 1e-6, 1.0, 150.0};
    fsw_bdot_config_t c;
    fsw_bdot_state_t s;
    fsw_bdot_in_t in = {0};
    size_t g;
    int k, n_sat = 0;
    (void)st;
    for (g = 0; g < sizeof gains / sizeof gains[0]; ++g) {
        test_rng_t r = test_rng(1705 + g);
        (void)fsw_bdot_config_default(&c);
        c.gain_Am2_s_T = (fsw_real_t)gains[g];
        assert_int_equal(fsw_bdot_init(&s, &c), FSW_OK);
        for (k = 0; k < 2000; ++k) {
            in.dbdt_valid = true;
            in.dbdt_T_s = test_rng_vec(&r, pow(10.0, test_rng_range(&r, -12.0, 1.0)));
            in.spin_ref_rad_s = test_vec(0.0, 0.0, 0.0);
            bdot_compare(&s, &in, gains[g], &n_sat);
        }
    }
    for (g = 0; g < sizeof refused / sizeof refused[0]; ++g) {
        fsw_bdot_out_t o;
        (void)fsw_bdot_config_default(&c);
        c.gain_Am2_s_T = (fsw_real_t)refused[g];
        assert_int_equal(fsw_bdot_init(&s, &c), FSW_TEST_FIXED ? FSW_ERR_CONFIG : FSW_OK);
        in.dbdt_valid = true;
        in.dbdt_T_s = test_vec(1e-6, 0.0, 0.0);
        assert_int_equal(fsw_bdot_step_fix(&s, &in, &o), FSW_ERR_CONFIG);
        assert_int_equal(o.faults, FSW_FAULT_CONFIG);
        assert_true(o.dipole_Am2.v[0] == FSW_C(0.0));
    }
    /* exactly at the clip: m = k dB/dt = m_max (+-1 LSB of dB/dt) */
    (void)fsw_bdot_config_default(&c);
    assert_int_equal(fsw_bdot_init(&s, &c), FSW_OK);
    for (k = -3; k <= 3; ++k) {
        in.dbdt_T_s = test_vec(-1e-5 + k * LSB(FSW_Q_FIELD), 1e-5 - k * LSB(FSW_Q_FIELD), 0.0);
        bdot_compare(&s, &in, 3e4, &n_sat);
    }
    /* |spin_ref| = spin_max (0.1) and just beyond: both accept then both refuse */
    in.dbdt_T_s = test_vec(1e-7, 0.0, 0.0);
    in.b_T = test_vec(0.0, 3e-5, 0.0);
    in.spin_ref_rad_s = test_vec(0.0, 0.0, 0.0999);
    bdot_compare(&s, &in, 3e4, &n_sat);
    in.spin_ref_rad_s = test_vec(0.0, 0.0, 0.1001);
    bdot_compare(&s, &in, 3e4, &n_sat);
    /* uninitialised: the same refusal */
    s.magic = 0u;
    bdot_compare(&s, &in, 3e4, &n_sat);
}

/* ---- mode manager --------------------------------------------------------------- */

static double modes_value(test_rng_t *r, double thr_lo, double thr_hi)
{
    const double u = test_rng_uniform(r);
    if (u < 0.02) {
        return test_nan();
    }
    if (u < 0.03) {
        return (u < 0.025) ? test_inf() : -1e-9;
    }
    if (u < 0.04) {
        return 1e30;
    }
    /* mostly around the thresholds, never within 2 LSB of one (a tie is a
     * rounding of the threshold, not a decision) */
    for (;;) {
        const double x = test_rng_range(r, 0.0, 1.5 * thr_hi);
        if (fabs(x - thr_lo) > 2.0 * LSB(FSW_Q_RATE) && fabs(x - thr_hi) > 2.0 * LSB(FSW_Q_RATE)) {
            return x;
        }
    }
}

static void test_modes_equivalence(void **st)
{
    test_rng_t r = test_rng(1706);
    fsw_modes_config_t c;
    fsw_modes_state_t f, q;
    int k, changes = 0, seen[4] = {0, 0, 0, 0};
    (void)st;
    (void)fsw_modes_config_default(&c);
    c.acq_dwell_s = FSW_C(5.0);
    c.form_dwell_s = FSW_C(5.0);
    c.form_exit_dwell_s = FSW_C(5.0);
    c.detumble_dwell_s = FSW_C(3.0);
    c.fault_reset_s = FSW_C(20.0);
    assert_int_equal(fsw_modes_init(&f, &c), FSW_OK);
    assert_int_equal(fsw_modes_init(&q, &c), FSW_OK);
    for (k = 0; k < 200000; ++k) {
        fsw_modes_in_t in;
        fsw_modes_out_t of, oq;
        const int phase = (k / 500) % 4;
        in.dt_ms = 1000u;
        in.b_valid = test_rng_uniform(&r) > 0.01;
        in.dbdt_valid = test_rng_uniform(&r) > 0.01;
        in.att_valid = test_rng_uniform(&r) > 0.01;
        /* phases that favour each transition in turn */
        in.rate_norm_rad_s = (fsw_real_t)modes_value(&r, (double)c.rate_acq_enter_rad_s,
                                                     (double)c.rate_detumble_enter_rad_s) * (phase == 0 ? 0.5 : 1.0);
        in.att_err_rad = (fsw_real_t)modes_value(&r, (double)c.err_form_enter_rad, (double)c.err_form_exit_rad)
                       * (phase == 1 ? 0.2 : 1.0);
        assert_int_equal(fsw_modes_step_fix(&q, &in, &oq), fsw_modes_step(&f, &in, &of));
        assert_int_equal(oq.mode, of.mode);
        assert_int_equal(oq.nominal, of.nominal);
        assert_int_equal(oq.changed, of.changed);
        changes += of.changed;
        seen[of.nominal & 3u] = 1;
    }
    assert_true(changes > 100);
    assert_true(seen[1] && seen[2] && seen[3]);
    /* uninitialised: SAFE from both */
    q.magic = 0u;
    {
        fsw_modes_in_t in = {0};
        fsw_modes_out_t oq;
        assert_int_equal(fsw_modes_step_fix(&q, &in, &oq), FSW_ERR_CONFIG);
        assert_int_equal(oq.mode, FSW_MODE_SAFE);
    }
}
#endif /* !FSW_FIXED */

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_conversions),
        cmocka_unit_test(test_nonneg_decode_rshift_sqrt),
#ifndef FSW_FIXED
        cmocka_unit_test(test_magfilter_equivalence),
        cmocka_unit_test(test_magfilter_edges),
        cmocka_unit_test(test_bdot_equivalence),
        cmocka_unit_test(test_bdot_edges),
        cmocka_unit_test(test_modes_equivalence),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
