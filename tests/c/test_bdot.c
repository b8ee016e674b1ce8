/* B-dot: m = -k dB/dt, per-axis saturation, fault fallbacks, and the
 * physics: the torque removes kinetic energy, and the Table 1 tumble
 * ([1, 1, 1] deg/s) is damped in orbit with the magnetometer filter in the loop. */
#include "fsw_test.h"
#include "fsw_bdot.h"
#include "fsw_magfilter.h"

static fsw_bdot_state_t make_default(void)
{
    fsw_bdot_config_t c;
    fsw_bdot_state_t s;
    assert_int_equal(fsw_bdot_config_default(&c), FSW_OK);
    assert_int_equal(fsw_bdot_init(&s, &c), FSW_OK);
    return s;
}

static void test_config(void **st)
{
    fsw_bdot_config_t c, d;
    fsw_bdot_state_t s;
    assert_int_equal(fsw_bdot_config_default(&c), FSW_OK);
    assert_close(c.m_max_Am2, 0.3, 0.3 * FSW_TEST_EPS);
    assert_int_equal(fsw_bdot_config_default(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_bdot_config_check(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_bdot_init(NULL, &c), FSW_ERR_NULL);
    d = c; d.gain_Am2_s_T = -FSW_C(1.0);
    assert_int_equal(fsw_bdot_init(&s, &d), FSW_ERR_CONFIG);
    d = c; d.gain_Am2_s_T = (fsw_real_t)test_nan();
    assert_int_equal(fsw_bdot_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.m_max_Am2 = FSW_C(0.0);
    assert_int_equal(fsw_bdot_config_check(&d), FSW_ERR_CONFIG);
    d = c; d.m_max_Am2 = (fsw_real_t)test_inf();
    assert_int_equal(fsw_bdot_config_check(&d), FSW_ERR_CONFIG);
}

static void test_opposes_dbdt_and_bounded(void **st)
{
    /* Random dB/dt over nine decades, including saturating ones: every axis
     * opposes its dB/dt component (hence m . dB/dt < 0) and |m_i| <= m_max. */
    fsw_bdot_state_t s = make_default();
    test_rng_t r = test_rng(31);
    int k, i;
    for (k = 0; k < 5000; ++k) {
        const double scale = pow(10.0, test_rng_range(&r, -12.0, -3.0));
        fsw_bdot_in_t in;
        fsw_bdot_out_t o;
        in.dbdt_T_s = test_rng_vec(&r, scale);
        in.dbdt_valid = true;
        assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
        assert_true(test_vdot(&o.dipole_Am2, &in.dbdt_T_s) < 0.0);
        for (i = 0; i < 3; ++i) {
            assert_true(fabs((double)o.dipole_Am2.v[i]) <= 0.3 * (1 + FSW_TEST_EPS));
            assert_true((double)o.dipole_Am2.v[i] * in.dbdt_T_s.v[i] <= 0.0);
        }
        if (o.saturated) {
            assert_true(o.faults & FSW_FAULT_CTRL_SAT);
        } else {
            /* linear region: exactly -k dB/dt (one multiply: 1 eps) */
            for (i = 0; i < 3; ++i) {
                assert_close(o.dipole_Am2.v[i], -3e4 * in.dbdt_T_s.v[i], 2 * FSW_TEST_EPS * 3e4 * fabs((double)in.dbdt_T_s.v[i]));
            }
            assert_int_equal(o.faults, 0);
        }
    }
}

static void test_saturation_per_axis(void **st)
{
    fsw_bdot_state_t s = make_default();
    fsw_bdot_in_t in;
    fsw_bdot_out_t o;
    in.dbdt_valid = true;
    in.dbdt_T_s = test_vec(1e-3, -2e-7, -1e30); /* x and z saturate, y linear; z overflows k dB/dt in float */
    assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
    assert_true(o.saturated);
    assert_close(o.dipole_Am2.v[0], -0.3, 0.3 * FSW_TEST_EPS);
    assert_close(o.dipole_Am2.v[1], 3e4 * 2e-7, 4 * FSW_TEST_EPS * 6e-3);
    assert_close(o.dipole_Am2.v[2], 0.3, 0.3 * FSW_TEST_EPS);
}

static void test_invalid_input_gives_zero(void **st)
{
    fsw_bdot_state_t s = make_default();
    fsw_bdot_in_t in;
    fsw_bdot_out_t o;
    const fsw_vec3_t bad[] = {test_vec(test_nan(), 0, 0), test_vec(0, test_inf(), 0), test_vec(0, 0, -test_inf())};
    size_t i;
    in.dbdt_T_s = test_vec(1e-7, 1e-7, 1e-7);
    in.dbdt_valid = false;
    assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_ERR_INPUT);
    assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    assert_true(o.faults & FSW_FAULT_MAG_INVALID);
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        in.dbdt_T_s = bad[i];
        in.dbdt_valid = true;
        assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_ERR_INPUT);
        assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
        assert_true(o.faults & FSW_FAULT_MAG_INVALID);
    }
    /* zero dB/dt: zero dipole, nominal */
    in.dbdt_T_s = test_vec(0, 0, 0);
    assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
    assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    assert_int_equal(fsw_bdot_step(NULL, &in, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_bdot_step(&s, NULL, &o), FSW_ERR_NULL);
    assert_int_equal(fsw_bdot_step(&s, &in, NULL), FSW_ERR_NULL);
    {
        fsw_bdot_state_t z;
        memset(&z, 0, sizeof z);
        in.dbdt_T_s = test_vec(1e-7, 0, 0);
        assert_int_equal(fsw_bdot_step(&z, &in, &o), FSW_ERR_CONFIG);
        assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
    }
}

/* Run B-dot with the magnetometer filter on the test plant for n_steps of 1 s;
 * returns the kinetic energy of the rate relative to the reference frame. */
static double rel_energy(const test_plant_t *p)
{
    double om[3], e = 0.0;
    int i;
    tp_rel_rate(p, (const double(*)[3])p->A, p->w, om);
    for (i = 0; i < 3; ++i) {
        e += 0.5 * p->J[i] * om[i] * om[i];
    }
    return e;
}

typedef struct {
    double e0, e_end, max_rise, wperp_ratio;
} fixed_field_run_t;

/* No orbit, field fixed in inertial space, B-dot with the filter in the
 * loop, dipole held 1 s. sign = -1 flips the command: the check that these
 * assertions can fail. */
static fixed_field_run_t run_fixed_field(test_rng_t *r, double sign, int n_steps)
{
    test_plant_t p;
    fsw_bdot_state_t s = make_default();
    fsw_magfilter_config_t mc;
    fsw_magfilter_state_t ms;
    const fsw_vec3_t w0 = test_rng_vec(r, 3.0 * TEST_DEG);
    const double bf[3] = {2e-5 * test_rng_normal(r), 2e-5 * test_rng_normal(r), 2e-5 * test_rng_normal(r)};
    fixed_field_run_t out;
    double e_prev, e = 0.0;
    int k, i;
    (void)fsw_magfilter_config_default(&mc);
    assert_int_equal(fsw_magfilter_init(&ms, &mc), FSW_OK);
    tp_init_paper(&p);
    p.w0 = 0.0;
    p.b0_T = 0.0;
    for (i = 0; i < 3; ++i) {
        p.b_fixed_T[i] = bf[i];
        p.w[i] = w0.v[i];
    }
    out.e0 = e_prev = rel_energy(&p);
    out.max_rise = 0.0;
    for (k = 0; k < n_steps; ++k) {
        double b[3], m[3];
        const double dist[3] = {0, 0, 0};
        fsw_magfilter_in_t mi;
        fsw_magfilter_out_t mo;
        fsw_bdot_in_t bi;
        fsw_bdot_out_t bo;
        tp_field_body(&p, b);
        mi.t_s = (fsw_real_t)p.t;
        mi.b_raw_T = test_vec(b[0], b[1], b[2]);
        (void)fsw_magfilter_step(&ms, &mi, &mo);
        bi.dbdt_T_s = mo.dbdt_T_s;
        bi.dbdt_valid = mo.dbdt_valid;
        (void)fsw_bdot_step(&s, &bi, &bo);
        for (i = 0; i < 3; ++i) {
            m[i] = sign * bo.dipole_Am2.v[i];
        }
        tp_advance(&p, m, dist, 1.0, 0.25);
        e = rel_energy(&p);
        out.max_rise = fmax(out.max_rise, (e - e_prev) / out.e0);
        e_prev = e;
    }
    out.e_end = e;
    {
        double b[3], wb = 0.0, bb = 0.0, wperp2 = 0.0;
        tp_field_body(&p, b);
        for (i = 0; i < 3; ++i) {
            wb += p.w[i] * b[i];
            bb += b[i] * b[i];
        }
        for (i = 0; i < 3; ++i) {
            const double c = p.w[i] - wb / bb * b[i];
            wperp2 += c * c;
        }
        out.wperp_ratio = sqrt(wperp2 / test_vdot(&w0, &w0));
    }
    return out;
}

static void test_dissipates_energy_in_fixed_field(void **st)
{
    /* The B-dot power -k |B|^2 |w_perp|^2 is never positive: the kinetic
     * energy must not rise, and the rate across B must vanish (B-dot cannot
     * touch the spin along B; a spin about B that is not about a principal
     * axis precesses into the controllable plane and is bled off too).
     * Rise tolerance: while w_perp is large the lagged command (filter tau
     * 2 s + 1 s hold, w * lag < 0.3 rad) still opposes it; once only the spin
     * along B is left the tiny w_perp precesses and the lag can give a
     * positive power of ~1e-9 of the energy per step. 1e-8 e0 bounds that,
     * while the flipped command gains 8e-3 .. 0.85 e0 in its worst step. */
    test_rng_t r = test_rng(32);
    int sd;
    for (sd = 0; sd < 5; ++sd) {
        test_rng_t r_flip = r; /* same initial state for the flipped run */
        const fixed_field_run_t good = run_fixed_field(&r, 1.0, 3000);
        const fixed_field_run_t flip = run_fixed_field(&r_flip, -1.0, 300);
        print_message("fixed field, seed %d: energy %.3g -> %.3g J, |w_perp|/|w0| %.2g, max rise %.2g e0 "
                      "(flipped command: max rise %.2g e0)\n",
                      sd, good.e0, good.e_end, good.wperp_ratio, good.max_rise, flip.max_rise);
        assert_true(good.max_rise <= 1e-8);
        assert_true(good.e_end < good.e0);
        assert_true(good.wperp_ratio < 0.02);
        assert_true(flip.max_rise > 1e-5);
    }
}

static void test_detumbles_table1_rate_in_orbit(void **st)
{
    /* Table 1: initial rate [1, 1, 1] deg/s, 3U inertia, 340 km, 51.6 deg,
     * direct-dipole field (14), gravity gradient (13), 300 nT magnetometer
     * noise, 1 Hz cycle. Mode logic enters ACQUIRE at |Omega| < 0.5 deg/s:
     * B-dot must get there well within one orbit (measured: ~1000 s) and
     * stay there for the rest of 3 orbits. */
    int sd, k;
    for (sd = 0; sd < 3; ++sd) {
        test_rng_t r = test_rng(33 + (uint64_t)sd);
        test_plant_t p;
        fsw_bdot_state_t s = make_default();
        fsw_magfilter_config_t mc;
        fsw_magfilter_state_t ms;
        const fsw_quat_t q0 = test_rng_quat(&r);
        const fsw_mat3_t a0 = fsw_quat_to_dcm(&q0);
        double t_reach = -1.0, om[3], wn = 0.0;
        int i, j;
        (void)fsw_magfilter_config_default(&mc);
        assert_int_equal(fsw_magfilter_init(&ms, &mc), FSW_OK);
        tp_init_paper(&p);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                p.A[i][j] = a0.m[i][j];
            }
            p.w[i] = 1.0 * TEST_DEG;
        }
        double w_max_after = 0.0;
        for (k = 0; k < 3 * 5400; ++k) {
            double b[3], m[3];
            const double dist[3] = {0, 0, 0};
            fsw_magfilter_in_t mi;
            fsw_magfilter_out_t mo;
            fsw_bdot_in_t bi;
            fsw_bdot_out_t bo;
            tp_field_body(&p, b);
            mi.t_s = (fsw_real_t)p.t;
            mi.b_raw_T = test_vec(b[0] + 300e-9 * test_rng_normal(&r), b[1] + 300e-9 * test_rng_normal(&r),
                                  b[2] + 300e-9 * test_rng_normal(&r));
            (void)fsw_magfilter_step(&ms, &mi, &mo);
            bi.dbdt_T_s = mo.dbdt_T_s;
            bi.dbdt_valid = mo.dbdt_valid;
            (void)fsw_bdot_step(&s, &bi, &bo);
            for (i = 0; i < 3; ++i) {
                m[i] = bo.dipole_Am2.v[i];
                assert_true(fabs(m[i]) <= 0.3 * (1 + FSW_TEST_EPS));
            }
            tp_advance(&p, m, dist, 1.0, 0.5);
            tp_rel_rate(&p, (const double(*)[3])p.A, p.w, om);
            wn = sqrt(om[0] * om[0] + om[1] * om[1] + om[2] * om[2]);
            if (t_reach < 0.0 && wn < 0.5 * TEST_DEG) {
                t_reach = p.t;
            }
            if (t_reach >= 0.0) {
                w_max_after = fmax(w_max_after, wn);
            }
        }
        /* B-dot makes the body follow the field (which turns at ~2 w0): the
         * rate relative to the orbital frame has a floor of order 0.1 deg/s */
        print_message("Table 1 tumble, seed %d: |Omega| < 0.5 deg/s after %.0f s; after 3 orbits %.3f deg/s "
                      "(max after reaching 0.5: %.3f)\n", sd, t_reach, wn / TEST_DEG, w_max_after / TEST_DEG);
        assert_true(t_reach > 0.0 && t_reach < 3000.0);
        assert_true(w_max_after < 0.5 * TEST_DEG * 1.5);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config),
        cmocka_unit_test(test_opposes_dbdt_and_bounded),
        cmocka_unit_test(test_saturation_per_axis),
        cmocka_unit_test(test_invalid_input_gives_zero),
        cmocka_unit_test(test_dissipates_energy_in_fixed_field),
        cmocka_unit_test(test_detumbles_table1_rate_in_orbit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
