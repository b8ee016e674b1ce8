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
        in.t_ms = test_ms(t);
        in.isl_new = fmod(t, 10.0) == 0.0;
        in.dx_m = (fsw_real_t)e;
        in.c1_m = (fsw_real_t)c1;
        in.age_s = FSW_C(0.0);
        in.omega_rad_s = (fsw_real_t)w;
        in.u_max_m_s2 = FSW_C(3.9e-6);
        in.executing = true;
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
        in.t_ms = test_ms(t);
        in.isl_new = fmod(t, 10.0) == 0.0;
        in.dx_m = (fsw_real_t)(e_sec + 300.0 * sin(w * t));
        in.c1_m = (fsw_real_t)c1;
        in.age_s = FSW_C(0.0);
        in.omega_rad_s = (fsw_real_t)w;
        in.u_max_m_s2 = FSW_C(3.9e-6);
        in.executing = false;               /* no commanded change: c1 stays */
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
    assert_true(i == 14u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_profile_vs_closed_form),
        cmocka_unit_test(test_deadband_stale_and_bad_frames),
        cmocka_unit_test(test_learned_authority),
        cmocka_unit_test(test_orbit_mean_error),
        cmocka_unit_test(test_config),
    };
    return cmocka_run_group_tests_name("slots (" FSW_TEST_VARIANT ")", tests, NULL, NULL);
}
