/* Swarm slot guidance (fsw_slots.h): the law against the closed-form
 * time-optimal bang-bang solution of the double integrator e'' = a, |a| <= A
 * (the HCW along-track model), the dead band, staleness and bad frames. */
#include "fsw_test.h"
#include "fsw_slots.h"
#include "fsw_cycle.h"

/* Minimum time from (e, v) to (0, 0) with |e''| <= A (closed form). */
static double bang_bang_time(double e, double v, double A)
{
    const double s = e + v * fabs(v) / (2.0 * A);
    if (s > 0.0) {
        return (v + 2.0 * sqrt(0.5 * v * v + A * e)) / A;
    }
    return (-v + 2.0 * sqrt(0.5 * v * v - A * e)) / A;
}

/* The law flown on the double integrator (1 s steps, double precision state):
 * it reaches |e| < 1 m, |v| small within 1.25 x the bang-bang time and
 * never later than its bound allows; the pure law (lin -> 0) is the bang-bang. */
static void test_profile_vs_closed_form(void **st)
{
    static const double cases[][2] = {{27500.0, 0.0}, {-27500.0, 0.0}, {5000.0, 0.1}, {-12000.0, -0.2}};
    const double A = 3.0 * 0.5 * 3.9e-6;     /* own half authority of Table 1 */
    size_t i;
    (void)st;
    for (i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        double e = cases[i][0], v = cases[i][1], t = 0.0;
        const double tb = bang_bang_time(e, v, A);
        double t_hit = -1.0;
        while (t < 3.0 * tb) {
            const double a = (double)fsw_slots_accel((fsw_real_t)e, (fsw_real_t)v, (fsw_real_t)A, FSW_C(100.0));
            assert_true(fabs(a) <= A * (1.0 + 1e-6));
            v += a;
            e += v;
            t += 1.0;
            if (t_hit < 0.0 && fabs(e) < 100.0 && fabs(v) < 0.01) {
                t_hit = t;
            }
        }
        assert_true(t_hit > 0.0);
        assert_true(t_hit >= 0.95 * tb);      /* nothing beats the optimum */
        assert_true(t_hit <= 1.25 * tb);      /* and the linear band costs little */
        assert_true(fabs(e) < 5.0 && fabs(v) < 1e-3);   /* settled, no limit cycle */
    }
    /* bad inputs: no command */
    assert_true(fsw_slots_accel((fsw_real_t)test_nan(), FSW_C(0.0), FSW_C(1e-5), FSW_C(100.0)) == FSW_C(0.0));
    assert_true(fsw_slots_accel(FSW_C(1.0), FSW_C(0.0), FSW_C(0.0), FSW_C(100.0)) == FSW_C(0.0));
}

static void step(fsw_slots_state_t *s, double t, bool isl, double dx, double c1, double age, fsw_slots_out_t *o)
{
    fsw_slots_in_t in;
    in.t_ms = test_ms(t);
    in.isl_new = isl;
    in.dx_m = (fsw_real_t)dx;
    in.c1_m = (fsw_real_t)c1;
    in.age_s = (fsw_real_t)age;
    in.omega_rad_s = FSW_C(1.148e-3);
    in.u_max_m_s2 = FSW_C(3.9e-6);
    in.executing = true;
    assert_int_equal(fsw_slots_step(s, &in, o), FSW_OK);
}

static void test_deadband_stale_and_bad_frames(void **st)
{
    fsw_slots_config_t c;
    fsw_slots_state_t s;
    fsw_slots_out_t o;
    (void)st;
    assert_int_equal(fsw_slots_config_default(&c), FSW_OK);
    c.enabled = 1u;
    c.target_m = FSW_C(5000.0);
    c.hold_law = 0u;                          /* the dead band (the regulator: test_hold_*) */
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    /* nothing yet: neutral level, stale */
    step(&s, 1.0, false, 0.0, 0.0, 0.0, &o);
    assert_true(o.level == FSW_C(0.5) && !o.valid && (o.faults & FSW_FAULT_REL_STALE) != 0u);
    /* behind the slot (e = -5000 m): to move ahead, drop lower and faster: MORE drag
     * (u < 0 lowers c1, and the drift -3 w c1 turns positive) */
    step(&s, 2.0, true, 0.0, 0.0, 1.0, &o);
    assert_true(o.valid && o.level > FSW_C(0.5) && o.u_cmd_m_s2 < FSW_C(0.0) && o.faults == 0u);
    assert_close(o.err_m, -5000.0, 1e-3);
    /* in the slot, no drift: hold at the neutral level */
    step(&s, 3.0, true, 5010.0, 0.1, 0.0, &o);
    assert_true(o.hold && o.level == FSW_C(0.5));
    /* a small error inside the exit band keeps the hold (hysteresis) */
    step(&s, 4.0, true, 5070.0, 0.1, 0.0, &o);
    assert_true(o.hold);
    step(&s, 5.0, true, 5100.0, 0.1, 0.0, &o);
    assert_true(!o.hold && o.level < FSW_C(0.5));      /* ahead: less drag */
    /* bad frames are refused and flagged; the state goes on from the last good one */
    step(&s, 6.0, true, (double)test_nan(), 0.0, 0.0, &o);
    assert_true((o.faults & FSW_FAULT_REL_INVALID) != 0u && o.valid);
    step(&s, 7.0, true, 3e5, 0.0, 0.0, &o);
    assert_true((o.faults & FSW_FAULT_REL_INVALID) != 0u);
    step(&s, 8.0, true, 0.0, (double)test_inf(), 0.0, &o);
    assert_true((o.faults & FSW_FAULT_REL_INVALID) != 0u);
    /* no frame for longer than isl_age_max_s: neutral and stale */
    step(&s, 5.0 + 601.0, false, 0.0, 0.0, 0.0, &o);
    assert_true(!o.valid && o.level == FSW_C(0.5) && (o.faults & FSW_FAULT_REL_STALE) != 0u);
    /* latency: the measurement is propagated over its age (drift -3 w c1 age) */
    step(&s, 700.0, true, 5000.0, 10.0, 100.0, &o);
    assert_close(o.err_m, -3.0 * 1.148e-3 * 10.0 * 100.0, 1e-2);
    /* a level range: neutral in its middle, the commands inside it */
    c.level_min = FSW_C(0.5);
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    step(&s, 1.0, true, 0.0, 0.0, 0.0, &o);
    assert_true(o.level > FSW_C(0.75) && o.level <= FSW_C(1.0));
    step(&s, 2.0, true, 10000.0, 0.0, 0.0, &o);
    assert_true(o.level < FSW_C(0.75) && o.level >= FSW_C(0.5));
    step(&s, 3.0, false, 0.0, 0.0, 0.0, &o);
    step(&s, 1000.0, false, 0.0, 0.0, 0.0, &o);
    assert_true(o.level == FSW_C(0.75) && !o.valid);
}

/* The slot law's input at 1 s steps of the tests' double integrator: a link frame every 10 s
 * without age, at 340 km's mean motion w and the tests' authority. */
static fsw_slots_in_t hold_in(double t, double dx_m, double c1_m, double w, bool executing)
{
    fsw_slots_in_t in;
    in.t_ms = test_ms(t);
    in.isl_new = fmod(t, 10.0) == 0.0;
    in.dx_m = (fsw_real_t)dx_m;
    in.c1_m = (fsw_real_t)c1_m;
    in.age_s = FSW_C(0.0);
    in.omega_rad_s = (fsw_real_t)w;
    in.u_max_m_s2 = FSW_C(3.9e-6);
    in.executing = executing;
    return in;
}

/* A world where the commands realise only half of what they ask (relative to the reference):
 * the learned authority finds k ~ 0.5 and the satellite then reaches its slot without the
 * overshoot the unlearned law makes. Frames every 10 s carry the true (e, c1). */
static double fly(double realised, bool learn_on, double *k_out, double *overshoot_m)
{
    fsw_slots_config_t c;
    fsw_slots_state_t s;
    fsw_slots_out_t o;
    const double w = 1.148e-3;
    double e = -20000.0, c1 = 0.0, t = 0.0, t_in = -1.0, worst = 0.0;
    (void)fsw_slots_config_default(&c);
    c.enabled = 1u;
    c.k_window_s = learn_on ? FSW_C(5400.0) : FSW_C(0.0);
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    o.u_cmd_m_s2 = FSW_C(0.0);
    while (t < 72.0 * 3600.0) {
        fsw_slots_in_t in;
        in = hold_in(t, e, c1, w, true);
        assert_int_equal(fsw_slots_step(&s, &in, &o), FSW_OK);
        c1 += realised * (double)o.u_cmd_m_s2 / w;
        e += -3.0 * w * c1;
        t += 1.0;
        if (t_in < 0.0 && fabs(e) < 100.0) {
            t_in = t;
        }
        if (t_in >= 0.0 && fabs(e) > worst) {
            worst = fabs(e);
        }
    }
    *k_out = (double)o.k;
    *overshoot_m = worst;
    return t_in;
}

static void test_learned_authority(void **st)
{
    double k, over_learned, over_plain;
    (void)st;
    (void)fly(0.5, true, &k, &over_learned);
    assert_true(k > 0.4 && k < 0.6);
    (void)fly(0.5, false, &k, &over_plain);
    assert_true(k == 1.0);
    assert_true(over_learned < 200.0);        /* within the dead band's reach after arrival */
    assert_true(over_plain > 2.0 * over_learned);
}

/* The orbit mean: frames carrying a 300 m once-per-orbit swing on top of a steady drift; after one
 * period of buckets the steered error is the secular part (within a few metres), not the swing. */
static void test_orbit_mean_error(void **st)
{
    fsw_slots_config_t c;
    fsw_slots_state_t s;
    fsw_slots_out_t o;
    const double w = 1.148e-3, c1 = 0.2;
    double t, worst = 0.0;
    (void)st;
    (void)fsw_slots_config_default(&c);
    c.enabled = 1u;
    c.k_window_s = FSW_C(0.0);
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    for (t = 1.0; t < 4.0 * 5473.0; t += 1.0) {
        fsw_slots_in_t in;
        const double e_sec = 2000.0 - 3.0 * w * c1 * t;
        in = hold_in(t, e_sec + 300.0 * sin(w * t), c1, w, false);               /* no commanded change: c1 stays */
        assert_int_equal(fsw_slots_step(&s, &in, &o), FSW_OK);
        if (t > 1.2 * 5473.0) {
            assert_true(o.mean_valid);
            if (fabs((double)o.err_m - e_sec) > worst) {
                worst = fabs((double)o.err_m - e_sec);
            }
        } else if (t < 5400.0) {
            assert_false(o.mean_valid);
        }
    }
    assert_true(worst < 10.0);              /* 300 m of swing gone: what is left is the buckets' edges */
}

static void test_config(void **st)
{
    fsw_slots_config_t c;
    fsw_cycle_config_t cc;
    fsw_real_t v, lo, hi;
    uint32_t i;
    (void)st;
    assert_int_equal(fsw_slots_config_default(&c), FSW_OK);
    assert_int_equal(fsw_slots_config_check(&c), FSW_OK);
    /* the slot_* keys are the module's table, reached through the cycle's registry */
    assert_int_equal(fsw_cycle_config_default(&cc, 3u), FSW_OK);
    assert_int_equal(fsw_cycle_config_set(&cc, "slot_target_m", FSW_C(-2500.0)), FSW_OK);
    assert_int_equal(fsw_cycle_config_get(&cc, "slot_target_m", &v), FSW_OK);
    assert_true(v == FSW_C(-2500.0) && cc.slots.target_m == FSW_C(-2500.0));
    assert_int_equal(fsw_cycle_config_set(&cc, "slot_mode", FSW_C(0.5)), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_set(&cc, "slot_lin_m", (fsw_real_t)test_nan()), FSW_ERR_CONFIG);
    assert_int_equal(fsw_cycle_config_range("slot_auth_frac", &lo, &hi), FSW_OK);
    assert_true(lo == FSW_C(0.05) && hi == FSW_C(1.0));
    c.db_exit_m = FSW_C(10.0);                /* exit inside enter: refused */
    assert_int_equal(fsw_slots_config_check(&c), FSW_ERR_CONFIG);
    (void)fsw_slots_config_default(&c);
    c.level_min = FSW_C(0.8);                 /* an empty level range: refused */
    c.level_max = FSW_C(0.8);
    assert_int_equal(fsw_slots_config_check(&c), FSW_ERR_CONFIG);
    (void)fsw_slots_config_default(&c);
    c.auth_frac = FSW_C(0.0);                 /* a row outside its range: refused */
    assert_int_equal(fsw_slots_config_check(&c), FSW_ERR_CONFIG);
    for (i = 0u; i < fsw_slots_params.n; ++i) {
        assert_int_equal(fsw_cycle_config_get(&cc, fsw_slots_params.rows[i].key, &v), FSW_OK);
    }
    assert_true(i == 19u);
    (void)fsw_slots_config_default(&c);
    c.hold_tau_e_s = FSW_C(0.5) * c.hold_tau_c_s;   /* an outer loop faster than the inner: refused */
    assert_int_equal(fsw_slots_config_check(&c), FSW_ERR_CONFIG);
    c.hold_law = 0u;                                 /* the dead band does not use them */
    assert_int_equal(fsw_slots_config_check(&c), FSW_OK);
}

/* ---- the hold regulator (hold_law 1) on the HCW double integrator ----------------------------
 * World: c1' = u / w + d0 (d0: the reference's motion), e' = -3 w c1, 1 s steps; ISL frames every
 * 10 s with the true (e, c1) plus Gaussian noise, age 0. Defaults of fsw_slots_config_default
 * except where a test says. */
typedef struct {
    double e0_m, c1_0_m, d0_m_s, sigma_dx_m, sigma_c1_m, hours, t_stat_s;
    uint8_t law;
    double tau_d_s, db_enter_m, db_exit_m, drift_max_m;
    double t_exec_off0_s, t_exec_off1_s;       /* not executing in [off0, off1) (own drag = neutral) */
} hold_case_t;

typedef struct {
    double max_drift_m;          /* max |-6 pi c1| (truth) after t_stat_s */
    double max_err_m;            /* max |e| (truth) after t_stat_s */
    double e_end_m, c1_end_m, d_end_m_s, level_end, level_orbit_ago;
    double max_abs_c1_m;         /* after t_stat_s */
    unsigned hold_entries;
    bool hold_end;
    double t_first_hold_s;
} hold_result_t;

static hold_result_t fly_hold(const hold_case_t *hc, double *e_track, double track_dt_s, size_t n_track)
{
    fsw_slots_config_t c;
    fsw_slots_state_t s;
    fsw_slots_out_t o;
    hold_result_t r;
    const double w = 1.148e-3, T = 2.0 * TEST_PI / w;
    double e = hc->e0_m, c1 = hc->c1_0_m, t = 0.0;
    const double t_end = hc->hours * 3600.0;
    bool was_hold = false;
    test_rng_t rng = test_rng(16u);
    size_t j = 0;
    (void)fsw_slots_config_default(&c);
    c.enabled = 1u;
    c.k_window_s = FSW_C(0.0);
    c.hold_law = hc->law;
    c.hold_tau_d_s = (fsw_real_t)hc->tau_d_s;
    c.db_enter_m = (fsw_real_t)hc->db_enter_m;
    c.db_exit_m = (fsw_real_t)hc->db_exit_m;
    c.hold_drift_max_m = (fsw_real_t)hc->drift_max_m;
    c.db_c1_m = FSW_C(0.15);
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    r.max_drift_m = r.max_err_m = r.max_abs_c1_m = 0.0;
    r.hold_entries = 0u;
    r.level_orbit_ago = 0.5;
    r.t_first_hold_s = -1.0;
    o.level = FSW_C(0.5);
    while (t < t_end) {
        fsw_slots_in_t in;
        const bool exec = !(t >= hc->t_exec_off0_s && t < hc->t_exec_off1_s);
        in = hold_in(t, e + hc->sigma_dx_m * test_rng_normal(&rng), c1 + hc->sigma_c1_m * test_rng_normal(&rng), w, exec);
        assert_int_equal(fsw_slots_step(&s, &in, &o), FSW_OK);
        assert_true(o.level >= FSW_C(0.0) && o.level <= FSW_C(1.0) && o.faults == 0u);
        if (o.hold && !was_hold) {
            ++r.hold_entries;
            if (r.t_first_hold_s < 0.0) {
                r.t_first_hold_s = t;
            }
        }
        was_hold = o.hold;
        if (e_track != 0 && j < n_track && t >= (double)j * track_dt_s) {
            e_track[j++] = e;
        }
        if (t_end - t <= T && t_end - t > T - 1.0) {
            r.level_orbit_ago = (double)o.level;
        }
        c1 += (exec ? (double)o.u_cmd_m_s2 / w : 0.0) + hc->d0_m_s;
        e += -3.0 * w * c1;
        t += 1.0;
        if (t >= hc->t_stat_s) {
            r.max_drift_m = fmax(r.max_drift_m, fabs(6.0 * TEST_PI * c1));
            r.max_err_m = fmax(r.max_err_m, fabs(e));
            r.max_abs_c1_m = fmax(r.max_abs_c1_m, fabs(c1));
        }
    }
    r.e_end_m = e;
    r.c1_end_m = c1;
    r.d_end_m_s = (double)o.dist_m_s;
    r.level_end = (double)o.level;
    r.hold_end = o.hold;
    return r;
}

static hold_case_t hold_case(double e0_m, double d0_m_s)
{
    hold_case_t hc;
    hc.e0_m = e0_m;
    hc.c1_0_m = 0.0;
    hc.d0_m_s = d0_m_s;
    hc.sigma_dx_m = hc.sigma_c1_m = 0.0;
    hc.hours = 48.0;
    hc.t_stat_s = 0.0;
    hc.law = 1u;
    hc.tau_d_s = 3600.0;
    hc.db_enter_m = 30.0;
    hc.db_exit_m = 200.0;
    hc.drift_max_m = 4.0;
    hc.t_exec_off0_s = hc.t_exec_off1_s = -1.0;
    return hc;
}

/* Unsaturated, no disturbance: once the orbit mean is valid (one period after entry, c1_ref = 0
 * before, so nothing moves) the cascade is e'' + e'/tau_c + e/(tau_e tau_c) = 0, critically
 * damped at tau_e = 4 tau_c: e(s) = e0 (1 + s/tau) exp(-s/tau), tau = 2 tau_c. Its peak c1,
 * 3 w tau_c... below c1_lim here (drift_max 1000 m: no clamp). */
static void test_hold_regulator_closed_form(void **st)
{
    enum { N = 200 };
    static double track[N];
    const double w = 1.148e-3, T = 2.0 * TEST_PI / w, tau = 2.0 * 1800.0, dt = 300.0;
    hold_case_t hc = hold_case(25.0, 0.0);
    hold_result_t r;
    double worst = 0.0, t1;
    size_t j;
    (void)st;
    hc.drift_max_m = 1000.0;
    hc.hours = (double)N * dt / 3600.0;
    r = fly_hold(&hc, track, dt, N);
    assert_true(r.hold_entries == 1u && r.hold_end && r.t_first_hold_s == 0.0);
    /* the mean is valid from the step after a full period of 60 s buckets (FSW_SLOTS_BUCKETS) */
    t1 = 60.0 * floor(T / 60.0 + 0.5) + 60.0;
    for (j = 0; j < N; ++j) {
        const double tt = (double)j * dt, sx = (tt - t1) / tau;
        const double ecf = tt < t1 ? 25.0 : 25.0 * (1.0 + sx) * exp(-sx);
        worst = fmax(worst, fabs(track[j] - ecf));
    }
    print_message("hold regulator vs closed form: worst |e - e_cf| %.3f m of 25 m\n", worst);
    assert_true(worst < 0.02 * 25.0);        /* 1 s steps, 10 s frames and 60 s buckets against tau = 3600 s */
    assert_true(fabs(r.e_end_m) < 0.1 && fabs(r.c1_end_m) < 1e-3);
}

/* The drift limit: from 300 m off (hold entered that far out on purpose) the regulator asks for at
 * most hold_drift_max_m per orbit; c1 follows c1_ref with a first-order lag, so never beyond it, and
 * the slot is reached in about 300 m / 4 m = 75 orbits (114 h). */
static void test_hold_drift_limit(void **st)
{
    hold_case_t hc = hold_case(300.0, 0.0);
    hold_result_t r;
    (void)st;
    hc.db_enter_m = 1000.0;
    hc.db_exit_m = 2000.0;
    hc.hours = 160.0;
    r = fly_hold(&hc, 0, 0.0, 0);
    print_message("drift limit 4 m/orbit: max %.3f m/orbit, final e %.3f m\n", r.max_drift_m, r.e_end_m);
    assert_true(r.max_drift_m <= 4.0 * (1.0 + 1e-3));
    assert_true(r.max_drift_m > 3.9);        /* and it uses it */
    assert_true(fabs(r.e_end_m) < 1.0);
}

/* A step of the reference's motion d0 (one neighbour of twelve at alpha = 90 deg instead of its
 * neutral: 1/12 of 0.25 u_max, over w) while holding the slot. With the observer the c1 loop sees
 * d0 exp(-t/tau_d), so c1 peaks at d0 tau_c tau_d / (tau_d - tau_c) in continuous time (tau_c 1800,
 * tau_d 3600: 900 d0 at t = tau_d ln 2); the outer loop lowers that, the observer's update once per
 * 10 s frame raises it a little (1 % allowed); d converges to d0, e and c1 to 0,
 * and the level to a constant (no limit cycle). The dead band under the same step cycles:
 * it enters and leaves the hold again and again and its drift reaches 2 db_c1 and beyond. */
static void test_hold_regulator_rejects_the_reference_motion(void **st)
{
    const double w = 1.148e-3, d0 = 0.25 * 3.9e-6 / 12.0 / w;
    hold_case_t hc = hold_case(0.0, d0);
    hold_result_t r, r0, rdb;
    (void)st;
    r = fly_hold(&hc, 0, 0.0, 0);
    print_message("step d0 %.3g m/s: peak c1 %.4f m (bound %.4f), final e %.3f m, d/d0 %.4f\n", d0,
                  r.max_abs_c1_m, 900.0 * d0, r.e_end_m, r.d_end_m_s / d0);
    assert_true(r.hold_entries == 1u && r.hold_end);
    assert_true(r.max_abs_c1_m <= 900.0 * d0 * 1.01);
    assert_true(fabs(r.d_end_m_s / d0 - 1.0) < 0.01);
    assert_true(fabs(r.e_end_m) < 0.5 && fabs(r.c1_end_m) < 1e-3);
    assert_true(fabs(r.level_end - r.level_orbit_ago) < 1e-4);     /* settled: a fixed point */
    /* without the observer: the outer loop alone, peak c1 near d0 tau_c, e offset 3 w tau_e tau_c d0 */
    hc.tau_d_s = 0.0;
    r0 = fly_hold(&hc, 0, 0.0, 0);
    print_message("  no observer: peak c1 %.4f m (d0 tau_c %.4f), final e %.3f m (3 w tau_e tau_c d0 %.3f)\n",
                  r0.max_abs_c1_m, 1800.0 * d0, r0.e_end_m, 3.0 * w * 7200.0 * 1800.0 * d0);
    assert_true(r0.max_abs_c1_m > r.max_abs_c1_m && r0.max_abs_c1_m <= 1800.0 * d0 * 1.01);
    assert_close(r0.e_end_m, -3.0 * w * 7200.0 * 1800.0 * d0, 0.05 * 3.0 * w * 7200.0 * 1800.0 * d0);
    /* the dead band */
    hc.law = 0u;
    hc.db_exit_m = 70.0;
    hc.t_stat_s = 6.0 * 3600.0;
    rdb = fly_hold(&hc, 0, 0.0, 0);
    print_message("  dead band: %u hold entries, max drift %.2f m/orbit after 6 h\n", rdb.hold_entries,
                  rdb.max_drift_m);
    assert_true(rdb.hold_entries > 3u);
    assert_true(rdb.max_drift_m >= 6.0 * TEST_PI * 2.0 * 0.15);
}

/* The ISL noise of swarm12 (1 m, 0.05 m per frame) at the slot: the regulator's drift stays a
 * small part of the 10 m per orbit tolerance (a frame's c1 noise alone is 0.94 m per orbit) and e
 * within metres. */
static void test_hold_regulator_under_noise(void **st)
{
    hold_case_t hc = hold_case(0.0, 0.0);
    hold_result_t r;
    (void)st;
    hc.sigma_dx_m = 1.0;
    hc.sigma_c1_m = 0.05;
    hc.t_stat_s = 3.0 * 3600.0;
    r = fly_hold(&hc, 0, 0.0, 0);
    print_message("noise: max drift %.3f m/orbit, max |e| %.2f m after 3 h\n", r.max_drift_m, r.max_err_m);
    assert_true(r.hold_entries == 1u && r.hold_end);
    assert_true(r.max_drift_m < 1.0);
    assert_true(r.max_err_m < 2.0);
}

/* Fault paths: out of FORMATION the observer does not learn the own unknown drag (the world gives
 * the satellite a large c1 rate while not executing: d must not follow it); a stale link leaves
 * the hold at the neutral level with REL_STALE and resets the observer; the frames back, it holds
 * again. */
static void test_hold_fault_paths(void **st)
{
    const double w = 1.148e-3, d0 = 0.25 * 3.9e-6 / 12.0 / w;
    fsw_slots_config_t c;
    fsw_slots_state_t s;
    fsw_slots_out_t o;
    double t, c1 = 0.0, e = 0.0, d_before = 0.0;
    (void)st;
    (void)fsw_slots_config_default(&c);
    c.enabled = 1u;
    c.k_window_s = FSW_C(0.0);
    c.db_exit_m = FSW_C(200.0);
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    for (t = 0.0; t < 20000.0; t += 1.0) {
        fsw_slots_in_t in;
        const bool exec = t < 12000.0 || t >= 12600.0;
        in = hold_in(t, e, c1, w, exec);
        assert_int_equal(fsw_slots_step(&s, &in, &o), FSW_OK);
        if (t == 11999.0) {
            d_before = (double)o.dist_m_s;
        }
        if (!exec) {
            assert_true(o.hold && (double)o.dist_m_s == d_before);     /* frozen */
        }
        /* not executing: the own drag at alpha = 90 deg, 0.25 u_max more than the neutral */
        c1 += (exec ? (double)o.u_cmd_m_s2 / w : -0.25 * 3.9e-6 / w) + d0;
        e += -3.0 * w * c1;
    }
    assert_true(d_before > 0.5 * d0 && o.hold);
    assert_close(o.dist_m_s, d0, 0.05 * d0);
    /* the link goes silent: stale after isl_age_max_s, neutral, observer reset; back: hold again */
    step(&s, 20000.0 + 601.0, false, 0.0, 0.0, 0.0, &o);
    assert_true(!o.valid && !o.hold && o.level == FSW_C(0.5) && (o.faults & FSW_FAULT_REL_STALE) != 0u);
    assert_true(o.dist_m_s == FSW_C(0.0));
    step(&s, 20000.0 + 602.0, true, 1.0, 0.01, 0.0, &o);
    assert_true(o.valid && o.hold && o.dist_m_s == FSW_C(0.0) && o.faults == 0u);
    /* a refused frame in the hold: flagged, the hold and the observer go on from the good state */
    step(&s, 20000.0 + 603.0, true, (double)test_nan(), 0.0, 0.0, &o);
    assert_true((o.faults & FSW_FAULT_REL_INVALID) != 0u && o.hold && fsw_isfinite(o.dist_m_s));
}

/* The regulator's level range and its authority: its command stays in [level_min, level_max]
 * and is the wanted c1 rate over the k learned while phasing (measured in swarm12: taking the
 * command as realised, k = 1, and leaving the mismatch to the observer held worse). */
static void test_hold_level_range_and_authority(void **st)
{
    fsw_slots_config_t c;
    fsw_slots_state_t s;
    fsw_slots_out_t o, o_k1;
    (void)st;
    (void)fsw_slots_config_default(&c);
    c.enabled = 1u;
    c.k_window_s = FSW_C(0.0);
    c.level_min = FSW_C(0.25);
    c.db_enter_m = FSW_C(100.0);
    c.db_c1_m = FSW_C(3.0);
    c.db_exit_m = FSW_C(500.0);
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    /* at the slot, c1 = -2.5 m (47 m per orbit ahead): c1' = 2.5 / tau_c wanted, a level of
     * 0.625 - w 2.5 / (tau_c u_max) = 0.216: clamped at level_min; the other way 1.034: level_max */
    step(&s, 1.0, true, 0.0, -2.5, 0.0, &o);
    assert_true(o.hold && o.level == FSW_C(0.25));
    step(&s, 2.0, true, 0.0, 2.5, 0.0, &o);
    assert_true(o.hold && o.level == FSW_C(1.0));
    /* outside the hold the phasing law: neutral - auth_frac (0.75 / 2) = 0.325 */
    step(&s, 3.0, true, 3000.0, 0.0, 0.0, &o);
    assert_true(!o.hold);
    assert_close(o.level, 0.325, 1e-5);
    /* k: a small c1 error answered with 1/k times the k = 1 command */
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    step(&s, 1.0, true, 0.0, 0.01, 0.0, &o_k1);
    assert_int_equal(fsw_slots_init(&s, &c), FSW_OK);
    s.k = FSW_C(0.5);                          /* as if learned while phasing */
    step(&s, 1.0, true, 0.0, 0.01, 0.0, &o);
    assert_true(o.hold && o_k1.hold && o_k1.level > FSW_C(0.625));
    assert_close(o.level - 0.625, 2.0 * ((double)o_k1.level - 0.625), 1e-5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_profile_vs_closed_form),
        cmocka_unit_test(test_deadband_stale_and_bad_frames),
        cmocka_unit_test(test_learned_authority),
        cmocka_unit_test(test_orbit_mean_error),
        cmocka_unit_test(test_config),
        cmocka_unit_test(test_hold_regulator_closed_form),
        cmocka_unit_test(test_hold_drift_limit),
        cmocka_unit_test(test_hold_regulator_rejects_the_reference_motion),
        cmocka_unit_test(test_hold_regulator_under_noise),
        cmocka_unit_test(test_hold_fault_paths),
        cmocka_unit_test(test_hold_level_range_and_authority),
    };
    return cmocka_run_group_tests_name("slots (" FSW_TEST_VARIANT ")", tests, NULL, NULL);
}
