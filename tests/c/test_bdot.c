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
        fsw_bdot_in_t in = {0};
        fsw_bdot_out_t o;
        in.dbdt_T_s = test_rng_vec(&r, scale);
        in.dbdt_valid = true;
        assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
        /* In fixed point a command below half the dipole LSB rounds to 0 (then
         * it opposes nothing); every larger one opposes dB/dt. */
        if (!(FSW_TEST_FIXED && 3e4 * test_vnorm(&in.dbdt_T_s) < 2.0 * FSW_TEST_QHALF(FSW_Q_DIPOLE))) {
            assert_true(test_vdot(&o.dipole_Am2, &in.dbdt_T_s) < 0.0);
        }
        for (i = 0; i < 3; ++i) {
            assert_true(fabs((double)o.dipole_Am2.v[i]) <= 0.3 * (1 + FSW_TEST_EPS));
            assert_true((double)o.dipole_Am2.v[i] * in.dbdt_T_s.v[i] <= 0.0);
        }
        if (o.saturated) {
            assert_true(o.faults & FSW_FAULT_CTRL_SAT);
        } else {
            /* linear region: exactly -k dB/dt (one multiply: 1 eps; in fixed
             * point the rounding of dB/dt to Q40, times k, and of m to Q24) */
            for (i = 0; i < 3; ++i) {
                assert_close(o.dipole_Am2.v[i], -3e4 * in.dbdt_T_s.v[i],
                             2 * FSW_TEST_EPS * 3e4 * fabs((double)in.dbdt_T_s.v[i])
                                 + 3e4 * FSW_TEST_QHALF(FSW_Q_FIELD) + FSW_TEST_QHALF(FSW_Q_DIPOLE));
            }
            assert_int_equal(o.faults, 0);
        }
    }
}

static void test_saturation_per_axis(void **st)
{
    fsw_bdot_state_t s = make_default();
    fsw_bdot_in_t in = {0};
    fsw_bdot_out_t o;
    in.dbdt_valid = true;
    in.dbdt_T_s = test_vec(1e-3, -2e-7, -1e30); /* x and z saturate, y linear; z overflows k dB/dt in float */
    assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
    assert_true(o.saturated);
    assert_close(o.dipole_Am2.v[0], -0.3, 0.3 * FSW_TEST_EPS);
    assert_close(o.dipole_Am2.v[1], 3e4 * 2e-7,
                 4 * FSW_TEST_EPS * 6e-3 + 3e4 * FSW_TEST_QHALF(FSW_Q_FIELD) + FSW_TEST_QHALF(FSW_Q_DIPOLE));
    assert_close(o.dipole_Am2.v[2], 0.3, 0.3 * FSW_TEST_EPS);
}

static void test_invalid_input_gives_zero(void **st)
{
    fsw_bdot_state_t s = make_default();
    fsw_bdot_in_t in = {0};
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
        fsw_bdot_in_t bi = {0};
        fsw_bdot_out_t bo;
        tp_field_body(&p, b);
        mi.t_ms = test_ms(p.t);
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

/* The Table 1 satellite in orbit under B-dot with the magnetometer filter in
 * the loop: 340 km, 51.6 deg, direct-dipole field (14), gravity gradient (13),
 * 300 nT magnetometer noise, 1 Hz cycle, dipole held 1 s, initial rate
 * [1, 1, 1] deg/s from a random attitude (seed). spin_ref (body axes, rad/s)
 * is handed to B-dot with the filtered field; zero = classical B-dot. Rates
 * are Omega, relative to the orbital frame; "dev" is |Omega - spin_ref|. */
typedef struct {
    double t_reach;        /* first time dev < 0.5 deg/s [s], -1 if never */
    double dev_max_after;  /* max dev after t_reach [rad/s] */
    double dev_end;        /* dev at the end [rad/s] */
    double dev_last_mean, dev_last_max;         /* dev over the last orbit [rad/s] */
    double wz_last_mean, wz_last_min, wz_last_max; /* Omega_z over the last orbit [rad/s] */
    double wn_last_max;    /* |Omega| over the last orbit, max [rad/s] */
    double zy_last_mean;   /* body z . y_orb (orbit normal), mean over the last orbit */
    int n_not_ok;          /* steps where fsw_bdot_step did not return FSW_OK */
} orbit_run_t;

#define ORBIT_STEPS 5400   /* ~ one orbit at 340 km (5474 s) in 1 s steps */

static orbit_run_t run_in_orbit(uint64_t seed, const double spin_ref[3], int n_steps)
{
    test_rng_t r = test_rng(seed);
    test_plant_t p;
    fsw_bdot_state_t s = make_default();
    fsw_magfilter_config_t mc;
    fsw_magfilter_state_t ms;
    const fsw_quat_t q0 = test_rng_quat(&r);
    const fsw_mat3_t a0 = fsw_quat_to_dcm(&q0);
    orbit_run_t out;
    double om[3];
    int i, j, k, n_last = 0;
    (void)fsw_magfilter_config_default(&mc);
    assert_int_equal(fsw_magfilter_init(&ms, &mc), FSW_OK);
    tp_init_paper(&p);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            p.A[i][j] = a0.m[i][j];
        }
        p.w[i] = 1.0 * TEST_DEG;
    }
    memset(&out, 0, sizeof out);
    out.t_reach = -1.0;
    out.wz_last_min = HUGE_VAL;
    out.wz_last_max = -HUGE_VAL;
    for (k = 0; k < n_steps; ++k) {
        double b[3], m[3], dev = 0.0, wn = 0.0;
        const double dist[3] = {0, 0, 0};
        fsw_magfilter_in_t mi;
        fsw_magfilter_out_t mo;
        fsw_bdot_in_t bi = {0};
        fsw_bdot_out_t bo;
        tp_field_body(&p, b);
        mi.t_ms = test_ms(p.t);
        mi.b_raw_T = test_vec(b[0] + 300e-9 * test_rng_normal(&r), b[1] + 300e-9 * test_rng_normal(&r),
                              b[2] + 300e-9 * test_rng_normal(&r));
        (void)fsw_magfilter_step(&ms, &mi, &mo);
        bi.dbdt_T_s = mo.dbdt_T_s;
        bi.dbdt_valid = mo.dbdt_valid;
        bi.b_T = mo.b_filt_T;
        bi.spin_ref_rad_s = test_vec(spin_ref[0], spin_ref[1], spin_ref[2]);
        /* the filter's first sample has no derivative yet (MAG_INVALID) */
        out.n_not_ok += (fsw_bdot_step(&s, &bi, &bo) != FSW_OK && mo.dbdt_valid);
        for (i = 0; i < 3; ++i) {
            m[i] = bo.dipole_Am2.v[i];
            assert_true(fabs(m[i]) <= 0.3 * (1 + FSW_TEST_EPS));
        }
        tp_advance(&p, m, dist, 1.0, 0.5);
        tp_rel_rate(&p, (const double(*)[3])p.A, p.w, om);
        for (i = 0; i < 3; ++i) {
            dev += (om[i] - spin_ref[i]) * (om[i] - spin_ref[i]);
            wn += om[i] * om[i];
        }
        dev = sqrt(dev);
        wn = sqrt(wn);
        if (out.t_reach < 0.0 && dev < 0.5 * TEST_DEG) {
            out.t_reach = p.t;
        }
        if (out.t_reach >= 0.0) {
            out.dev_max_after = fmax(out.dev_max_after, dev);
        }
        if (k >= n_steps - ORBIT_STEPS) {
            out.dev_last_mean += dev;
            out.dev_last_max = fmax(out.dev_last_max, dev);
            out.wz_last_mean += om[2];
            out.wz_last_min = fmin(out.wz_last_min, om[2]);
            out.wz_last_max = fmax(out.wz_last_max, om[2]);
            out.wn_last_max = fmax(out.wn_last_max, wn);
            out.zy_last_mean += p.A[2][1];
            ++n_last;
        }
        out.dev_end = dev;
    }
    out.dev_last_mean /= n_last;
    out.wz_last_mean /= n_last;
    out.zy_last_mean /= n_last;
    return out;
}

static void test_detumbles_table1_rate_in_orbit(void **st)
{
    /* Table 1: initial rate [1, 1, 1] deg/s, 3U inertia, 340 km, 51.6 deg,
     * direct-dipole field (14), gravity gradient (13), 300 nT magnetometer
     * noise, 1 Hz cycle. Mode logic enters ACQUIRE at |Omega| < 0.5 deg/s:
     * B-dot must get there well within one orbit (measured: ~1000 s) and
     * stay there for the rest of 3 orbits. */
    const double zero[3] = {0, 0, 0};
    int sd;
    for (sd = 0; sd < 3; ++sd) {
        const orbit_run_t o = run_in_orbit(33 + (uint64_t)sd, zero, 3 * ORBIT_STEPS);
        /* B-dot makes the body follow the field (which turns at ~2 w0): the
         * rate relative to the orbital frame has a floor of order 0.1 deg/s */
        print_message("Table 1 tumble, seed %d: |Omega| < 0.5 deg/s after %.0f s; after 3 orbits %.3f deg/s "
                      "(max after reaching 0.5: %.3f)\n", sd, o.t_reach, o.dev_end / TEST_DEG, o.dev_max_after / TEST_DEG);
        assert_int_equal(o.n_not_ok, 0);
        assert_true(o.t_reach > 0.0 && o.t_reach < 3000.0);
        assert_true(o.dev_max_after < 0.5 * TEST_DEG * 1.5);
    }
}

static void test_spin_ref_linear_region(void **st)
{
    /* m = -k (dB/dt + spin_ref x B) wherever no axis saturates: inputs drawn
     * so that it never does (k |dB/dt_i| <= 0.06, k |(s x B)_i| <= k 2 * 0.05
     * * 5e-5 = 0.15: at most 0.21 < 0.3 A m^2; |s| <= 0.087 < spin_max),
     * reference in double from the same (rounded) inputs. Rounding of the
     * flight sum: two products and a difference in the cross product, the
     * addition and the scaling by k (exact in float) - at most ~4 eps of
     * k (|dB/dt_i| + |s_j B_k| + |s_k B_j|). */
    fsw_bdot_state_t s = make_default();
    test_rng_t r = test_rng(34);
    int k, i, n_checked;
    for (k = 0; k < 5000; ++k) {
        fsw_bdot_in_t in = {0};
        fsw_bdot_out_t o;
        double sb[3], mag[3];
        in.dbdt_T_s = test_rng_vec(&r, 2e-6);
        in.dbdt_valid = true;
        in.b_T = test_rng_vec(&r, 5e-5);
        in.spin_ref_rad_s = test_rng_vec(&r, 0.05);
        assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
        assert_false(o.saturated);
        assert_int_equal(o.faults, 0);
        {
            double sd[3], bd[3];
            for (i = 0; i < 3; ++i) {
                sd[i] = in.spin_ref_rad_s.v[i];
                bd[i] = in.b_T.v[i];
            }
            tp_cross(sd, bd, sb);
            for (i = 0; i < 3; ++i) {
                mag[i] = fabs(sd[(i + 1) % 3] * bd[(i + 2) % 3]) + fabs(sd[(i + 2) % 3] * bd[(i + 1) % 3]);
            }
        }
        for (i = 0; i < 3; ++i) {
            const double want = -3e4 * ((double)in.dbdt_T_s.v[i] + sb[i]);
            /* fixed point: dB/dt, spin and B rounded to Q40/Q24/Q40 (the spin's
             * error times |B| <= 1.5e-4 T), w x B to Q40, m to Q24 */
            assert_close(o.dipole_Am2.v[i], want,
                         4 * FSW_TEST_EPS * 3e4 * (fabs((double)in.dbdt_T_s.v[i]) + mag[i])
                             + 3e4 * (2.0 * FSW_TEST_QHALF(FSW_Q_FIELD) + 2.0 * FSW_TEST_QHALF(FSW_Q_RATE) * 1.5e-4
                                      + 2.0 * 0.05 * FSW_TEST_QHALF(FSW_Q_FIELD))
                             + FSW_TEST_QHALF(FSW_Q_DIPOLE));
        }
    }
    /* the torque it makes in a field fixed in the reference frame (dB/dt =
     * -w x B): m x B = k |B|^2 (s - w)_perp, zero when the body spins at s */
    for (k = 0, n_checked = 0; k < 1000; ++k) {
        fsw_bdot_in_t in = {0};
        fsw_bdot_out_t o;
        const fsw_vec3_t w = test_rng_vec(&r, 0.03), sr = test_rng_vec(&r, 0.03), b = test_rng_vec(&r, 5e-5);
        double wd[3], sd[3], bd[3], wxb[3], tq[3], dw[3], bb = 0.0, dwb = 0.0, md[3], scale;
        for (i = 0; i < 3; ++i) {
            wd[i] = w.v[i];
            sd[i] = sr.v[i];
            bd[i] = b.v[i];
        }
        tp_cross(wd, bd, wxb);
        in.dbdt_T_s = test_vec(-wxb[0], -wxb[1], -wxb[2]);
        in.dbdt_valid = true;
        in.b_T = b;
        in.spin_ref_rad_s = sr;
        assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
        if (o.saturated) {
            continue;
        }
        for (i = 0; i < 3; ++i) {
            md[i] = o.dipole_Am2.v[i];
            dw[i] = sd[i] - wd[i];
            bb += bd[i] * bd[i];
            dwb += dw[i] * bd[i];
        }
        tp_cross(md, bd, tq);
        /* rounding: the dipole is good to ~8 eps of k |B| (|w| + |s|) per axis */
        scale = 3e4 * bb * (test_vnorm(&w) + test_vnorm(&sr));
        {
            /* fixed point: the per-axis dipole error of the linear-region
             * test above, twice (two terms of m x B) times |B| */
            const double dm = 3e4 * (2.0 * FSW_TEST_QHALF(FSW_Q_FIELD) + 2.0 * FSW_TEST_QHALF(FSW_Q_RATE) * test_vnorm(&b)
                                     + 2.0 * test_vnorm(&sr) * FSW_TEST_QHALF(FSW_Q_FIELD))
                            + FSW_TEST_QHALF(FSW_Q_DIPOLE);
            for (i = 0; i < 3; ++i) {
                assert_close(tq[i], 3e4 * (bb * dw[i] - dwb * bd[i]), 32 * FSW_TEST_EPS * scale + 2.0 * dm * test_vnorm(&b));
            }
        }
        ++n_checked;
    }
    assert_true(n_checked > 900); /* few draws saturate */
}

static void test_spin_ref_faults(void **st)
{
    /* A bad spin reference (non-finite, or |s| above spin_max: the norm, not
     * per axis) must not stop detumbling: the output is exactly the classical
     * B-dot one (s = 0, bit for bit), FSW_FAULT_CONFIG, FSW_ERR_INPUT; and b_T
     * is then not read. A valid nonzero s with a non-finite b_T: zero dipole,
     * FSW_FAULT_MAG_INVALID. s = 0: b_T is not read, FSW_OK. */
    fsw_bdot_state_t s = make_default();
    const double nan = test_nan(), inf = test_inf();
    const fsw_vec3_t bad_s[] = {test_vec(nan, 0, 0), test_vec(0, 0, nan), test_vec(inf, 0, 0), test_vec(0, -inf, 0),
                                test_vec(0, 0, 0.11), test_vec(-0.2, 0, 0), test_vec(0.06, 0.06, 0.06),
                                test_vec(1e30, 1e30, 1e30)};
    const fsw_vec3_t bad_b[] = {test_vec(nan, 0, 0), test_vec(0, inf, 0), test_vec(0, 0, -inf)};
    /* one linear, one saturating dB/dt */
    const fsw_vec3_t dbdt[] = {test_vec(1e-6, -2e-6, 3e-7), test_vec(1e-4, -2e-6, 3e-7)};
    size_t i, j, d;
    for (d = 0; d < sizeof dbdt / sizeof dbdt[0]; ++d) {
        fsw_bdot_in_t in = {0}, plain = {0};
        fsw_bdot_out_t o, op;
        plain.dbdt_T_s = dbdt[d];
        plain.dbdt_valid = true;
        plain.b_T = test_vec(2e-5, -1e-5, 3e-5);
        assert_int_equal(fsw_bdot_step(&s, &plain, &op), FSW_OK);
        assert_int_equal(op.saturated, d == 1);
        for (i = 0; i < sizeof bad_s / sizeof bad_s[0]; ++i) {
            for (j = 0; j <= sizeof bad_b / sizeof bad_b[0]; ++j) {
                in = plain;
                in.spin_ref_rad_s = bad_s[i];
                if (j > 0) {
                    in.b_T = bad_b[j - 1];
                }
                assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_ERR_INPUT);
                assert_true(memcmp(&o.dipole_Am2, &op.dipole_Am2, sizeof o.dipole_Am2) == 0);
                assert_int_equal(o.saturated, op.saturated);
                assert_int_equal(o.faults, FSW_FAULT_CONFIG | op.faults);
            }
        }
        /* s = 0 with a non-finite field: the field is not needed, plain B-dot */
        for (j = 0; j < sizeof bad_b / sizeof bad_b[0]; ++j) {
            in = plain;
            in.b_T = bad_b[j];
            assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
            assert_true(memcmp(&o.dipole_Am2, &op.dipole_Am2, sizeof o.dipole_Am2) == 0);
            assert_int_equal(o.faults, op.faults);
        }
        /* valid nonzero s with a non-finite field: zero dipole, MAG_INVALID */
        for (j = 0; j < sizeof bad_b / sizeof bad_b[0]; ++j) {
            in = plain;
            in.spin_ref_rad_s = test_vec(0, 0, 1.5 * TEST_DEG);
            in.b_T = bad_b[j];
            assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_ERR_INPUT);
            assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
            assert_false(o.saturated);
            assert_int_equal(o.faults, FSW_FAULT_MAG_INVALID);
        }
        /* just inside spin_max (0.1 rad/s) is accepted and used */
        in = plain;
        in.spin_ref_rad_s = test_vec(0.0, 0.0, 0.099);
        assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_OK);
        assert_false(o.faults & FSW_FAULT_CONFIG);
        assert_true(memcmp(&o.dipole_Am2, &op.dipole_Am2, sizeof o.dipole_Am2) != 0);
    }
    /* spin_max = 0: only the classical law is accepted */
    {
        fsw_bdot_config_t c;
        fsw_bdot_state_t s0;
        fsw_bdot_in_t in = {0};
        fsw_bdot_out_t o;
        (void)fsw_bdot_config_default(&c);
        c.spin_max_rad_s = FSW_C(0.0);
        assert_int_equal(fsw_bdot_init(&s0, &c), FSW_OK);
        in.dbdt_T_s = dbdt[0];
        in.dbdt_valid = true;
        in.b_T = test_vec(2e-5, -1e-5, 3e-5);
        assert_int_equal(fsw_bdot_step(&s0, &in, &o), FSW_OK);
        in.spin_ref_rad_s = test_vec(0, 0, 1e-6);
        assert_int_equal(fsw_bdot_step(&s0, &in, &o), FSW_ERR_INPUT);
        assert_int_equal(o.faults, FSW_FAULT_CONFIG);
    }
    /* an invalid dB/dt wins over everything: zero dipole, MAG_INVALID only */
    {
        fsw_bdot_in_t in = {0};
        fsw_bdot_out_t o;
        in.dbdt_T_s = dbdt[0];
        in.dbdt_valid = false;
        in.spin_ref_rad_s = test_vec(nan, 0, 0);
        assert_int_equal(fsw_bdot_step(&s, &in, &o), FSW_ERR_INPUT);
        assert_vec_close(o.dipole_Am2, test_vec(0, 0, 0), 0.0);
        assert_int_equal(o.faults, FSW_FAULT_MAG_INVALID);
    }
    /* config: spin_max must be finite and >= 0 */
    {
        fsw_bdot_config_t c, bad;
        fsw_bdot_state_t z;
        (void)fsw_bdot_config_default(&c);
        assert_close(c.spin_max_rad_s, 0.1, 0.1 * FSW_TEST_EPS);
        bad = c; bad.spin_max_rad_s = (fsw_real_t)nan;
        assert_int_equal(fsw_bdot_config_check(&bad), FSW_ERR_CONFIG);
        assert_int_equal(fsw_bdot_init(&z, &bad), FSW_ERR_CONFIG);
        bad = c; bad.spin_max_rad_s = -FSW_C(0.01);
        assert_int_equal(fsw_bdot_config_check(&bad), FSW_ERR_CONFIG);
        bad = c; bad.spin_max_rad_s = (fsw_real_t)inf;
        assert_int_equal(fsw_bdot_config_check(&bad), FSW_ERR_CONFIG);
        bad = c; bad.spin_max_rad_s = FSW_C(0.0);
        assert_int_equal(fsw_bdot_config_check(&bad), FSW_OK);
    }
}

static void test_spin_ref_held_in_orbit(void **st)
{
    /* The Table 1 tumble with spin_ref = (0, 0, +-1.5 deg/s) (body z, the
     * long, minimum-inertia axis), 3 orbits. Torque k |B|^2 (s - w)_perp:
     * across B the rate error decays with J/(k |B|^2) ~ 200..600 s; along B
     * it is untouched until B has turned, which the spin itself does for the
     * x and y components (B in body axes turns about z with the 240 s spin
     * period) and the orbit does for z (B along z is rare and brief). So the
     * last orbit must show the spin.
     * What the law holds is the spin s relative to the field: dB/dt = -s x B.
     * The dipole field (14) turns in the orbital frame about +y_orb once per
     * orbit (mean rate w0 = 0.066 deg/s, peaks ~2 w0), so the body settles
     * into Omega = s + w0 y_orb; that is a torque-free pure spin only with z
     * on the orbit normal, where the body goes (measured z.y_orb ~ +-0.99).
     * Asserted: (a) the mean of Omega_z over orbit 3 equals s_z + w0 <z.y_orb>
     * to 0.02 deg/s (0.3 w0: the field's uneven turn rate and the gravity
     * gradient, 3 w0^2 dJ / (k |B|^2) ~ 0.06 deg/s, average out over the
     * orbit; a 10% error in the s x B term moves it by 0.15 deg/s); (b)
     * |Omega - s| < 0.2 deg/s at every step of orbit 3 (the field's 2 w0 peak
     * plus margin; measured max 0.11); (c) Omega_z within s +- 0.3 deg/s at
     * every step; (d) the classical law in the same simulator and seeds ends
     * near rest (|Omega| < 0.3 deg/s over orbit 3, measured 0.15): the spin is
     * the reference's doing. A sign slip in s x B would settle at -s: the
     * -1.5 deg/s case tells the two apart. Figures printed. */
    const double wz = 1.5 * TEST_DEG, zero[3] = {0, 0, 0};
    test_plant_t p;
    int sd, sg;
    tp_init_paper(&p);
    for (sd = 0; sd < 3; ++sd) {
        const orbit_run_t plain = run_in_orbit(33 + (uint64_t)sd, zero, 3 * ORBIT_STEPS);
        for (sg = -1; sg <= 1; sg += 2) {
            const double ref[3] = {0, 0, sg * wz};
            const orbit_run_t o = run_in_orbit(33 + (uint64_t)sd, ref, 3 * ORBIT_STEPS);
            const double pred = sg * wz + p.w0 * o.zy_last_mean;
            print_message("spin ref (0, 0, %+.1f) deg/s, seed %d: |Omega - s| < 0.5 deg/s after %.0f s; orbit 3: "
                          "|Omega - s| mean %.3f max %.3f deg/s, Omega_z mean %+.4f (s_z + w0 <z.y_orb> %+.4f, "
                          "z.y_orb %+.3f) in [%+.3f, %+.3f] deg/s; classical B-dot: Omega_z in [%+.3f, %+.3f], "
                          "|Omega| max %.3f deg/s\n",
                          sg * 1.5, sd, o.t_reach, o.dev_last_mean / TEST_DEG, o.dev_last_max / TEST_DEG,
                          o.wz_last_mean / TEST_DEG, pred / TEST_DEG, o.zy_last_mean, o.wz_last_min / TEST_DEG,
                          o.wz_last_max / TEST_DEG, plain.wz_last_min / TEST_DEG, plain.wz_last_max / TEST_DEG,
                          plain.wn_last_max / TEST_DEG);
            assert_int_equal(o.n_not_ok, 0);
            assert_true(o.t_reach > 0.0 && o.t_reach < 2.0 * ORBIT_STEPS);
            assert_close(o.wz_last_mean, pred, 0.02 * TEST_DEG);
            assert_true(o.dev_last_max < 0.2 * TEST_DEG);
            assert_true(sg * o.wz_last_min > 1.2 * TEST_DEG && sg * o.wz_last_max < 1.8 * TEST_DEG);
            assert_true(plain.wn_last_max < 0.3 * TEST_DEG);
        }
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
        cmocka_unit_test(test_spin_ref_linear_region),
        cmocka_unit_test(test_spin_ref_faults),
        cmocka_unit_test(test_spin_ref_held_in_orbit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
