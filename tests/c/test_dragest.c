/* Drag authority from the orbital energy (fsw_dragest): the energy against
 * closed forms and along a drag-free two-body + J2 orbit; the estimate of the
 * density ratio c from an orbit integrated here in double with drag c x the
 * assumed density (same A(alpha), co-rotating atmosphere); the window's rules
 * (min_window_s, restarts on a refused fix, an invalid attitude, a gap, time
 * going backwards), the clamps, faults and the config's ranges. */
#include "fsw_test.h"
#include "fsw_dragest.h"
#include "fsw_field.h"

#define MU FSW_MU_EARTH_M3_S2_VALUE
#define RE FSW_R_EARTH_M_VALUE
#define J2E FSW_J2_EARTH_VALUE
#define WE FSW_FIELD_EARTH_RATE_RAD_S_VALUE

/* ---- reference orbit in double: two-body + J2 + drag with density c x rho_assumed ---- */
typedef struct {
    double r[3], v[3], t;
    double c;                   /* true / assumed density */
    double rho, Ca, m, a_cos, a_sin;
} orb_t;

/* The attitude the orbit flies and the estimator is told: alpha in [0.2, 0.8] rad, 1000 s period. */
static double alpha_of(double t)
{
    return 0.5 + 0.3 * sin(2.0 * TEST_PI * t / 1000.0);
}

static double area_of(const orb_t *o, double alpha)
{
    return o->a_cos * fabs(cos(alpha)) + o->a_sin * sin(alpha);
}

static void orb_acc(const orb_t *o, double t, const double r[3], const double v[3], double a[3])
{
    const double rn = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    const double zr2 = r[2] * r[2] / (rn * rn);
    const double kj = 1.5 * J2E * MU * RE * RE / pow(rn, 5.0);
    const double vrel[3] = {v[0] + WE * r[1], v[1] - WE * r[0], v[2]};
    const double vr = sqrt(vrel[0] * vrel[0] + vrel[1] * vrel[1] + vrel[2] * vrel[2]);
    const double kd = 0.5 * o->Ca * o->c * o->rho * area_of(o, alpha_of(t)) / o->m * vr;
    int i;
    for (i = 0; i < 3; ++i) {
        a[i] = -MU * r[i] / (rn * rn * rn) - kd * vrel[i];
    }
    a[0] -= kj * r[0] * (1.0 - 5.0 * zr2);
    a[1] -= kj * r[1] * (1.0 - 5.0 * zr2);
    a[2] -= kj * r[2] * (3.0 - 5.0 * zr2);
}

static void orb_rk4(orb_t *o, double h)
{
    double k1r[3], k1v[3], k2r[3], k2v[3], k3r[3], k3v[3], k4r[3], k4v[3], rt[3], vt[3];
    int i;
    for (i = 0; i < 3; ++i) {
        k1r[i] = o->v[i];
    }
    orb_acc(o, o->t, o->r, o->v, k1v);
    for (i = 0; i < 3; ++i) {
        rt[i] = o->r[i] + 0.5 * h * k1r[i];
        vt[i] = o->v[i] + 0.5 * h * k1v[i];
        k2r[i] = vt[i];
    }
    orb_acc(o, o->t + 0.5 * h, rt, vt, k2v);
    for (i = 0; i < 3; ++i) {
        rt[i] = o->r[i] + 0.5 * h * k2r[i];
        vt[i] = o->v[i] + 0.5 * h * k2v[i];
        k3r[i] = vt[i];
    }
    orb_acc(o, o->t + 0.5 * h, rt, vt, k3v);
    for (i = 0; i < 3; ++i) {
        rt[i] = o->r[i] + h * k3r[i];
        vt[i] = o->v[i] + h * k3v[i];
        k4r[i] = vt[i];
    }
    orb_acc(o, o->t + h, rt, vt, k4v);
    for (i = 0; i < 3; ++i) {
        o->r[i] += h / 6.0 * (k1r[i] + 2.0 * k2r[i] + 2.0 * k3r[i] + k4r[i]);
        o->v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
    }
    o->t += h;
}

/* E in double, written from the potential -mu/r + mu J2 R^2 P2(z/r) / r^3. */
static double orb_energy(const double r[3], const double v[3])
{
    const double rn = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    const double sz = r[2] / rn;
    return 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - MU / rn
           + MU * J2E * RE * RE * (1.5 * sz * sz - 0.5) / (rn * rn * rn);
}

/* 340 km, e = 0.001 (perigee on x), 51.6 deg: the paper's orbit, a little eccentric. */
static orb_t orb_start(double c, const fsw_dragest_config_t *cfg)
{
    const double a = RE + 340e3, e = 0.001, inc = 51.6 * TEST_DEG;
    const double rp = a * (1.0 - e), vp = sqrt(MU * (1.0 + e) / rp);
    orb_t o;
    o.r[0] = rp;
    o.r[1] = 0.0;
    o.r[2] = 0.0;
    o.v[0] = 0.0;
    o.v[1] = vp * cos(inc);
    o.v[2] = vp * sin(inc);
    o.t = 0.0;
    o.c = c;
    o.rho = (double)cfg->rho_kg_m3;
    o.Ca = (double)cfg->Ca;
    o.m = (double)cfg->mass_kg;
    o.a_cos = (double)cfg->area_cos_m2;
    o.a_sin = (double)cfg->area_sin_m2;
    return o;
}

static double orb_period(const orb_t *o)
{
    const double rn = sqrt(o->r[0] * o->r[0] + o->r[1] * o->r[1] + o->r[2] * o->r[2]);
    const double v2 = o->v[0] * o->v[0] + o->v[1] * o->v[1] + o->v[2] * o->v[2];
    const double a = 1.0 / (2.0 / rn - v2 / MU);
    return 2.0 * TEST_PI * sqrt(a * a * a / MU);
}

static fsw_dragest_in_t fix_of(const orb_t *o, double period_s)
{
    fsw_dragest_in_t in;
    in.t_ms = test_ms(o->t);
    in.fix_new = true;
    in.r_eci_m = test_vec(o->r[0], o->r[1], o->r[2]);
    in.v_eci_m_s = test_vec(o->v[0], o->v[1], o->v[2]);
    in.att_valid = true;
    in.alpha_rad = (fsw_real_t)alpha_of(o->t);
    in.period_s = (fsw_real_t)period_s;
    return in;
}

static fsw_dragest_state_t make(const fsw_dragest_config_t *c)
{
    fsw_dragest_state_t s;
    assert_int_equal(fsw_dragest_init(&s, c), FSW_OK);
    return s;
}

/* Steps the orbit by 1 s and feeds the fix, n times; the last output in *out. */
static void fly(orb_t *o, fsw_dragest_state_t *s, double period_s, uint32_t n, fsw_dragest_out_t *out)
{
    uint32_t i;
    for (i = 0u; i < n; ++i) {
        fsw_dragest_in_t in;
        orb_rk4(o, 1.0);
        in = fix_of(o, period_s);
        assert_int_equal(fsw_dragest_step(s, &in, out), FSW_OK);
        assert_int_equal(out->faults, 0u);
    }
}

/* ---- the energy ---- */

static void test_energy_closed_forms(void **st)
{
    /* Equator: P2(0) = -1/2; pole: P2(1) = 1. Tolerance: each of v^2/2 and mu/r carries
     * a few roundings (inputs and operations) of its own size, 8 eps of their sum. */
    static const double radii[] = {6.7e6, 7.0e6, 4.2e7};
    size_t i;
    (void)st;
    for (i = 0; i < sizeof radii / sizeof radii[0]; ++i) {
        const double r = radii[i], v = sqrt(MU / r) * 1.01;
        const double tol = 8.0 * FSW_TEST_EPS * (0.5 * v * v + MU / r);
        const fsw_vec3_t ve = test_vec(0.0, v, 0.0), vp = test_vec(v, 0.0, 0.0);
        const fsw_vec3_t re = test_vec(r, 0.0, 0.0), rp = test_vec(0.0, 0.0, r);
        fsw_real_t e;
        assert_true(fsw_dragest_energy(&re, &ve, &e));
        assert_close(e, 0.5 * v * v - MU / r - 0.5 * MU * J2E * RE * RE / (r * r * r), tol);
        assert_true(fsw_dragest_energy(&rp, &vp, &e));
        assert_close(e, 0.5 * v * v - MU / r + MU * J2E * RE * RE / (r * r * r), tol);
    }
}

static void test_energy_refuses_bad_state(void **st)
{
    const fsw_vec3_t r = test_vec(7e6, 0.0, 0.0), v = test_vec(0.0, 7.5e3, 0.0), z = test_vec(0.0, 0.0, 0.0);
    const fsw_vec3_t rn = test_vec(test_nan(), 0.0, 0.0), vi = test_vec(0.0, test_inf(), 0.0);
    fsw_real_t e = FSW_C(1.0);
    (void)st;
    assert_false(fsw_dragest_energy(&z, &v, &e));
    assert_true(e == FSW_C(0.0));
    e = FSW_C(1.0);
    assert_false(fsw_dragest_energy(&rn, &v, &e));
    assert_true(e == FSW_C(0.0));
    assert_false(fsw_dragest_energy(&r, &vi, &e));
    assert_false(fsw_dragest_energy(NULL, &v, &e));
    assert_false(fsw_dragest_energy(&r, NULL, &e));
    assert_false(fsw_dragest_energy(&r, &v, NULL));
}

static void test_energy_conserved_without_drag(void **st)
{
    /* One orbit of two-body + J2 without drag, 1 s RK4 (its energy error is ~1e-6 J/kg):
     * E from the flight code stays within its rounding of the first fix's (the J2 term
     * alone swings by ~5e4 J/kg around an inclined orbit, so a wrong P2 shows).
     * Tolerance: 2 x 8 eps (v^2/2 + mu/r) for the two energies differenced, plus the
     * double reference's 1e-3 J/kg. */
    fsw_dragest_config_t c;
    orb_t o;
    double e0_fsw = 0.0, e0_ref = 0.0, worst = 0.0, tol, sq = 0.0;
    uint32_t i;
    (void)st;
    (void)fsw_dragest_config_default(&c);
    o = orb_start(0.0, &c);
    tol = 16.0 * FSW_TEST_EPS * (3.0 * MU / (RE + 340e3)) + 1e-3;
    for (i = 0u; i <= 5500u; ++i) {
        const fsw_vec3_t r = test_vec(o.r[0], o.r[1], o.r[2]), v = test_vec(o.v[0], o.v[1], o.v[2]);
        fsw_real_t e;
        assert_true(fsw_dragest_energy(&r, &v, &e));
        if (i == 0u) {
            e0_fsw = (double)e;
            e0_ref = orb_energy(o.r, o.v);
        } else {
            const double d = fabs((double)e - e0_fsw);
            worst = (d > worst) ? d : worst;
            assert_close(orb_energy(o.r, o.v), e0_ref, 1e-3);
        }
        sq += ((double)e - orb_energy(o.r, o.v)) * ((double)e - orb_energy(o.r, o.v));
        orb_rk4(&o, 1.0);
    }
    print_message("E of a fix against the double reference: rms %.3g J/kg; worst drift %.3g J/kg (%s)\n",
                  sqrt(sq / 5501.0), worst, FSW_TEST_VARIANT);
    if (!(worst <= tol)) {
        print_error("energy drift %.3g J/kg > %.3g\n", worst, tol);
        fail();
    }
}

/* ---- the estimate ---- */

/* c x the assumed density, one orbit and a bit: k = c. The estimate's error is the float
 * rounding of E differenced between two bucket means over the window: sigma_fix ~
 * eps (v^2 + mu/r) (input and operation roundings of each term, ~7 J/kg in float), a
 * bucket mean of 60 fixes sqrt(60) smaller, the difference of two sqrt(2) larger; 5 sigma
 * of it over the window's dissipation c W_window (~230 c J/kg per orbit here), plus 1e-5
 * (the trapezoid integral of W at 1 s and the reference's RK4, both far below). */
static void check_ratio(double c)
{
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    orb_t o;
    double period, e_start, w_window, tol;
    (void)fsw_dragest_config_default(&cfg);
    s = make(&cfg);
    o = orb_start(c, &cfg);
    period = orb_period(&o);
    e_start = orb_energy(o.r, o.v);
    fly(&o, &s, period, (uint32_t)(period + 400.0), &out);
    assert_true(out.valid);
    assert_true(out.updates > 0u);
    /* the window is the longest whole number of buckets within one period */
    assert_close(out.window_s, floor(period / 60.0) * 60.0, 0.5);
    /* this orbit's dissipation over the window (at least a period's share of the run's) */
    w_window = (e_start - orb_energy(o.r, o.v)) / c * ((double)out.window_s / o.t);
    tol = 5.0 * sqrt(2.0 / 60.0) * FSW_TEST_EPS * 2.0 * MU / (RE + 340e3) / (c * w_window) + 1e-5;
    print_message("c = %.2f: k = %.5f, window %.0f s, dissipation %.1f J/kg, tol %.3g (%s)\n", c, (double)out.k,
                  (double)out.window_s, c * w_window, tol, FSW_TEST_VARIANT);
    assert_close(out.k / c, 1.0, tol);
}

static void test_ratio_low(void **st) { (void)st; check_ratio(0.3); }
static void test_ratio_nominal(void **st) { (void)st; check_ratio(1.0); }
static void test_ratio_high(void **st) { (void)st; check_ratio(2.5); }

static void test_no_drag_clamps_to_k_min(void **st)
{
    /* Without drag dE is rounding only: k ~ 0, clamped to k_min, and valid. */
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    orb_t o;
    double period;
    (void)st;
    (void)fsw_dragest_config_default(&cfg);
    s = make(&cfg);
    o = orb_start(0.0, &cfg);
    period = orb_period(&o);
    fly(&o, &s, period, 6000u, &out);
    assert_true(out.valid);
    assert_true(out.k == cfg.k_min);
}

static void test_clamps_to_configured_bounds(void **st)
{
    /* c = 2.5 with k_max = 2 reads 2; c = 0.3 with k_min = 0.5 reads 0.5. */
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    orb_t o;
    (void)st;
    (void)fsw_dragest_config_default(&cfg);
    cfg.k_max = FSW_C(2.0);
    s = make(&cfg);
    o = orb_start(2.5, &cfg);
    fly(&o, &s, orb_period(&o), 1500u, &out);
    assert_true(out.valid);
    assert_true(out.k == FSW_C(2.0));
    (void)fsw_dragest_config_default(&cfg);
    cfg.k_min = FSW_C(0.5);
    s = make(&cfg);
    o = orb_start(0.3, &cfg);
    fly(&o, &s, orb_period(&o), 1500u, &out);
    assert_true(out.valid);
    assert_true(out.k == FSW_C(0.5));
}

/* Fixes every 1 s from t = 1 s: bucket b (t in [60 b, 60 b + 60) s) closes at the first fix of
 * bucket b + 1; the window spans whole buckets, so the first estimate comes when bucket
 * ceil(min_window / 60) closes, at (ceil(min_window / 60) + 1) x 60 s. Before: k = 1, invalid. */
static void check_first_estimate(double min_window_s)
{
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    orb_t o;
    double period;
    const uint32_t t_first = (uint32_t)((ceil(min_window_s / 60.0) + 1.0) * 60.0);
    (void)fsw_dragest_config_default(&cfg);
    cfg.min_window_s = (fsw_real_t)min_window_s;
    s = make(&cfg);
    o = orb_start(1.0, &cfg);
    period = orb_period(&o);
    fly(&o, &s, period, t_first - 1u, &out);
    assert_false(out.valid);
    assert_true(out.k == FSW_C(1.0));
    assert_int_equal(out.updates, 0u);
    fly(&o, &s, period, 1u, &out);
    assert_true(out.valid);
    assert_int_equal(out.updates, 1u);
    assert_true((double)out.window_s >= min_window_s);
    assert_close(out.window_s, ceil(min_window_s / 60.0) * 60.0, 0.5);
}

static void test_estimate_after_min_window(void **st)
{
    (void)st;
    check_first_estimate(1200.0);
    check_first_estimate(630.0);
}

/* A valid estimate, then `disturb` at the next second; afterwards good fixes again. The window
 * restarted: no new estimate until a window of min_window_s has been rebuilt after it, k and valid
 * held meanwhile. Returns the faults the disturbing step reported. */
typedef void (*disturb_fn)(fsw_dragest_in_t *in, orb_t *o);

static uint32_t check_restart(disturb_fn disturb)
{
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    fsw_dragest_in_t in;
    orb_t o;
    double period, t_restart;
    fsw_real_t k_held;
    uint32_t u_held, faults, n = 0u;
    (void)fsw_dragest_config_default(&cfg);
    s = make(&cfg);
    o = orb_start(1.0, &cfg);
    period = orb_period(&o);
    fly(&o, &s, period, 1500u, &out);
    assert_true(out.valid);
    k_held = out.k;
    u_held = out.updates;
    orb_rk4(&o, 1.0);
    in = fix_of(&o, period);
    disturb(&in, &o);
    assert_int_equal(fsw_dragest_step(&s, &in, &out), FSW_OK);
    faults = out.faults;
    t_restart = 0.001 * (double)in.t_ms;   /* the refused or restarting fix's time */
    assert_true(out.k == k_held);
    assert_true(out.valid);
    /* rebuilt from the next fix's bucket: the earliest estimate closes bucket + 21 */
    while (out.updates == u_held && n < 3000u) {
        fly(&o, &s, period, 1u, &out);
        if (out.updates == u_held) {
            assert_true(out.k == k_held);
        }
        ++n;
    }
    assert_true(out.updates == u_held + 1u);
    assert_true(o.t - t_restart >= 1200.0);
    assert_true(o.t - t_restart <= 1200.0 + 2.0 * 60.0);
    assert_true((double)out.window_s >= 1200.0);
    return faults;
}

static void dist_nan_r(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->r_eci_m.v[0] = (fsw_real_t)test_nan(); }
static void dist_inf_v(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->v_eci_m_s.v[2] = (fsw_real_t)test_inf(); }
static void dist_r_low(fsw_dragest_in_t *in, orb_t *o)
{
    (void)o;
    in->r_eci_m = fsw_vec3_scale(&in->r_eci_m, FSW_C(5.9e6) / fsw_vec3_norm(&in->r_eci_m));
}
static void dist_r_high(fsw_dragest_in_t *in, orb_t *o)
{
    (void)o;
    in->r_eci_m = fsw_vec3_scale(&in->r_eci_m, FSW_C(5.1e7) / fsw_vec3_norm(&in->r_eci_m));
}
static void dist_v_low(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->v_eci_m_s = test_vec(900.0, 0.0, 0.0); }
static void dist_v_high(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->v_eci_m_s = test_vec(0.0, 2.1e4, 0.0); }
static void dist_alpha(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->alpha_rad = FSW_C(1.6); }
static void dist_alpha_nan(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->alpha_rad = (fsw_real_t)test_nan(); }
static void dist_att(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->att_valid = false; }
/* 11 s without a fix (fix_gap_max_s 10): the orbit flies on, the next fix is late. */
static void dist_gap(fsw_dragest_in_t *in, orb_t *o)
{
    uint32_t i;
    for (i = 0u; i < 11u; ++i) {
        orb_rk4(o, 1.0);
    }
    *in = fix_of(o, 5400.0);
}
/* the clock 5 s back (and the same instant again: not a new fix either) */
static void dist_back(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->t_ms -= 6000u; }
static void dist_same(fsw_dragest_in_t *in, orb_t *o) { (void)o; in->t_ms -= 1000u; }

static void test_bad_fix_restarts_with_fault(void **st)
{
    (void)st;
    assert_int_equal(check_restart(dist_nan_r), FSW_FAULT_GNSS_INVALID);
    assert_int_equal(check_restart(dist_inf_v), FSW_FAULT_GNSS_INVALID);
    assert_int_equal(check_restart(dist_r_low), FSW_FAULT_GNSS_INVALID);
    assert_int_equal(check_restart(dist_r_high), FSW_FAULT_GNSS_INVALID);
    assert_int_equal(check_restart(dist_v_low), FSW_FAULT_GNSS_INVALID);
    assert_int_equal(check_restart(dist_v_high), FSW_FAULT_GNSS_INVALID);
    /* an alpha beyond [0, pi/2] from an attitude called usable is the attitude's fault, not the fix's */
    assert_int_equal(check_restart(dist_alpha), FSW_FAULT_ATT_INVALID);
    assert_int_equal(check_restart(dist_alpha_nan), FSW_FAULT_ATT_INVALID);
}

static void test_attitude_gap_time_restart_without_fault(void **st)
{
    (void)st;
    assert_int_equal(check_restart(dist_att), 0u);
    assert_int_equal(check_restart(dist_gap), 0u);
    assert_int_equal(check_restart(dist_back), 0u);
    assert_int_equal(check_restart(dist_same), 0u);
}

static void test_gap_at_limit_keeps_window(void **st)
{
    /* fixes 10 s apart (= fix_gap_max_s) keep the window: estimates continue every bucket */
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    orb_t o;
    double period;
    uint32_t i, u0;
    (void)st;
    (void)fsw_dragest_config_default(&cfg);
    s = make(&cfg);
    o = orb_start(1.0, &cfg);
    period = orb_period(&o);
    fly(&o, &s, period, 1500u, &out);
    u0 = out.updates;
    for (i = 0u; i < 30u; ++i) {
        fsw_dragest_in_t in;
        uint32_t j;
        for (j = 0u; j < 10u; ++j) {
            orb_rk4(&o, 1.0);
        }
        in = fix_of(&o, period);
        assert_int_equal(fsw_dragest_step(&s, &in, &out), FSW_OK);
    }
    assert_true(out.updates >= u0 + 4u);
    assert_close(out.k, 1.0, 0.2);
}

static void test_no_new_data_no_new_estimate(void **st)
{
    /* A GNSS outage (cycles without fix_new): the bucket in progress is closed once, then
     * nothing new enters the window, so no new estimate and k held. A window rebuilt after
     * the clock went back leaves the ring's later slots from the earlier window: an empty
     * bucket close must not read them. */
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    fsw_dragest_in_t in;
    orb_t o;
    double period;
    uint32_t i, u0;
    fsw_real_t k0;
    (void)st;
    (void)fsw_dragest_config_default(&cfg);
    s = make(&cfg);
    o = orb_start(1.0, &cfg);
    period = orb_period(&o);
    o.t = 6000.0;
    fly(&o, &s, period, 3000u, &out);       /* ring slots 0..49: buckets 100..149 */
    o.t -= 6000.0;                          /* the clock back: a new window, buckets 50..74 in slots 0..24 */
    fly(&o, &s, period, 1500u, &out);
    assert_true(out.valid);
    u0 = out.updates;
    k0 = out.k;
    in = fix_of(&o, period);
    for (i = 1u; i <= 600u; ++i) {
        in.t_ms = test_ms(o.t + (double)i);
        in.fix_new = false;
        assert_int_equal(fsw_dragest_step(&s, &in, &out), FSW_OK);
    }
    assert_true(out.updates <= u0 + 1u);    /* the one close of the bucket in progress */
    assert_close(out.k, k0, 0.05);
}

/* ---- what the energy does not model ---- */

/* EGM96 (un-normalised): J3, C22, S22. */
#define TEST_J3 (-2.5327e-6)
#define TEST_C22 1.5745e-6
#define TEST_S22 (-0.9039e-6)

/* Potential energy beyond two-body + J2 [J/kg]: the zonal J3 (static) or the sectorial C22/S22
 * (turning with the Earth, Greenwich on x at t = 0). */
static double u_extra(int tess, const double r[3], double t)
{
    const double rn = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    if (tess) {
        const double th = WE * t;
        const double xe = cos(th) * r[0] + sin(th) * r[1], ye = -sin(th) * r[0] + cos(th) * r[1];
        return -MU * RE * RE / pow(rn, 5.0) * 3.0 * (TEST_C22 * (xe * xe - ye * ye) + 2.0 * TEST_S22 * xe * ye);
    } else {
        const double sz = r[2] / rn;
        return MU * TEST_J3 * pow(RE / rn, 3.0) / rn * 0.5 * (5.0 * sz * sz * sz - 3.0 * sz);
    }
}

/* One orbit-length window's change of the two-body + J2 energy without drag, with J3 or C22/S22
 * in the field (central-difference gradient, 1 m: its error is far below 1e-6 m/s^2 x 1 s). */
static void extra_windows(int tess, double *swing, double *win_max, double *win_rms)
{
    enum { N = 6 * 5460 };
    static double e[N];
    const double a = RE + 340e3, inc = 51.6 * TEST_DEG, h = 1.0;
    double r[3] = {a, 0.0, 0.0}, v[3], t = 0.0, lo = 1e30, hi = -1e30, sq = 0.0;
    int k, i, st, n = 0;
    v[0] = 0.0;
    v[1] = sqrt(MU / a) * cos(inc);
    v[2] = sqrt(MU / a) * sin(inc);
    *win_max = 0.0;
    for (k = 0; k < N; ++k) {
        double kr[4][3], kv[4][3];
        e[k] = orb_energy(r, v);
        lo = e[k] < lo ? e[k] : lo;
        hi = e[k] > hi ? e[k] : hi;
        for (st = 0; st < 4; ++st) {
            const double c = (st == 0) ? 0.0 : (st == 3 ? 1.0 : 0.5);
            double rt[3], vt[3], g[3];
            orb_t o;
            for (i = 0; i < 3; ++i) {
                rt[i] = r[i] + (st ? c * h * kr[st - 1][i] : 0.0);
                vt[i] = v[i] + (st ? c * h * kv[st - 1][i] : 0.0);
            }
            o.c = 0.0;
            o.rho = 0.0;
            o.Ca = 0.0;
            o.m = 1.0;
            o.a_cos = 0.0;
            o.a_sin = 0.0;
            orb_acc(&o, t + c * h, rt, vt, g);
            for (i = 0; i < 3; ++i) {
                double rp[3] = {rt[0], rt[1], rt[2]}, rm[3] = {rt[0], rt[1], rt[2]};
                rp[i] += 1.0;
                rm[i] -= 1.0;
                kv[st][i] = g[i] - (u_extra(tess, rp, t + c * h) - u_extra(tess, rm, t + c * h)) / 2.0;
                kr[st][i] = vt[i];
            }
        }
        for (i = 0; i < 3; ++i) {
            r[i] += h / 6.0 * (kr[0][i] + 2.0 * kr[1][i] + 2.0 * kr[2][i] + kr[3][i]);
            v[i] += h / 6.0 * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
        t += h;
    }
    for (k = 5460; k < N; ++k) {
        const double d = e[k] - e[k - 5460];
        *win_max = fabs(d) > *win_max ? fabs(d) : *win_max;
        sq += d * d;
        ++n;
    }
    *swing = hi - lo;
    *win_rms = sqrt(sq / n);
}

static void test_unmodelled_harmonics(void **st)
{
    /* The claims of docs/fsw-guidance.md "What it assumes": a zonal term swings E along the orbit
     * but cancels over a whole-orbit window (5460 s of the 5480 s period T: the 20 s between them
     * move it by at most 2 pi x 20 / T x 3 (P3's harmonics) of the half swing, 3.4 %); a sectorial one
     * does not cancel (the Earth turns 23 deg under the orbit): one window's change of E is a
     * sizeable part of its swing (more than 10 %), of the order of the dissipation at c = 1. */
    const double a = RE + 340e3, T = 2.0 * TEST_PI * sqrt(a * a * a / MU);
    double sw, wmax, wrms;
    (void)st;
    extra_windows(0, &sw, &wmax, &wrms);
    print_message("J3: E swing %.1f J/kg peak to peak; one window: max %.2f, rms %.2f J/kg\n", sw, wmax, wrms);
    assert_true(sw > 50.0);
    assert_true(wmax <= 2.0 * TEST_PI * (T - 5460.0) / T * 3.0 * 0.5 * sw);
    extra_windows(1, &sw, &wmax, &wrms);
    print_message("C22/S22: E swing %.1f J/kg peak to peak; one window: max %.1f, rms %.1f J/kg\n", sw, wmax,
                  wrms);
    assert_true(wrms > 0.1 * sw);
}

/* ---- faults and config ---- */

static void test_null_and_uninitialised(void **st)
{
    fsw_dragest_config_t c;
    fsw_dragest_state_t s;
    fsw_dragest_in_t in;
    fsw_dragest_out_t out;
    (void)st;
    assert_int_equal(fsw_dragest_config_default(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_dragest_config_check(NULL), FSW_ERR_NULL);
    (void)fsw_dragest_config_default(&c);
    assert_int_equal(fsw_dragest_init(NULL, &c), FSW_ERR_NULL);
    assert_int_equal(fsw_dragest_init(&s, NULL), FSW_ERR_NULL);
    memset(&in, 0, sizeof in);
    memset(&s, 0, sizeof s);
    assert_int_equal(fsw_dragest_step(NULL, &in, &out), FSW_ERR_NULL);
    assert_int_equal(fsw_dragest_step(&s, NULL, &out), FSW_ERR_NULL);
    assert_int_equal(fsw_dragest_step(&s, &in, NULL), FSW_ERR_NULL);
    /* never initialised */
    memset(&out, 0x55, sizeof out);
    assert_int_equal(fsw_dragest_step(&s, &in, &out), FSW_ERR_CONFIG);
    assert_true(out.k == FSW_C(1.0));
    assert_false(out.valid);
    assert_int_equal(out.updates, 0u);
    assert_int_equal(out.faults, FSW_FAULT_CONFIG);
    /* a refused config leaves the state unusable, even one that was initialised before */
    assert_int_equal(fsw_dragest_init(&s, &c), FSW_OK);
    c.Ca = FSW_C(0.0);
    assert_int_equal(fsw_dragest_init(&s, &c), FSW_ERR_CONFIG);
    assert_int_equal(fsw_dragest_step(&s, &in, &out), FSW_ERR_CONFIG);
    assert_int_equal(out.faults, FSW_FAULT_CONFIG);
}

typedef struct {
    size_t off;
    double lo, hi;   /* the accepted range's ends */
} member_t;

static void test_config_ranges(void **st)
{
    static const member_t m[] = {
        {offsetof(fsw_dragest_config_t, rho_kg_m3), 1e-16, 1e-6},
        {offsetof(fsw_dragest_config_t, Ca), 0.1, 10.0},
        {offsetof(fsw_dragest_config_t, mass_kg), 0.1, 1e4},
        {offsetof(fsw_dragest_config_t, area_cos_m2), 0.0, 100.0},
        {offsetof(fsw_dragest_config_t, area_sin_m2), 1e-4, 100.0},
        {offsetof(fsw_dragest_config_t, k_min), 0.01, 1.0},
        {offsetof(fsw_dragest_config_t, k_max), 1.0, 100.0},
        {offsetof(fsw_dragest_config_t, min_window_s), 60.0, 7200.0},
        {offsetof(fsw_dragest_config_t, fix_gap_max_s), 1.0, 600.0},
    };
    fsw_dragest_config_t d;
    size_t i;
    (void)st;
    assert_int_equal(fsw_dragest_config_default(&d), FSW_OK);
    assert_int_equal(fsw_dragest_config_check(&d), FSW_OK);
    for (i = 0; i < sizeof m / sizeof m[0]; ++i) {
        /* just outside each end (an end at 0: -1e-6, -0.0 being 0), NaN, infinities */
        const double bad[] = {m[i].lo == 0.0 ? -1e-6 : m[i].lo * 0.99, m[i].hi * 1.01, test_nan(), test_inf(),
                              -test_inf()};
        const double good[] = {m[i].lo, m[i].hi};
        size_t j;
        for (j = 0; j < sizeof bad / sizeof bad[0]; ++j) {
            fsw_dragest_config_t c = d;
            fsw_dragest_state_t s;
            *(fsw_real_t *)(void *)((char *)&c + m[i].off) = (fsw_real_t)bad[j];
            if (fsw_dragest_config_check(&c) != FSW_ERR_CONFIG) {
                print_error("member %zu value %g accepted\n", i, bad[j]);
                fail();
            }
            assert_int_equal(fsw_dragest_init(&s, &c), FSW_ERR_CONFIG);
        }
        for (j = 0; j < sizeof good / sizeof good[0]; ++j) {
            fsw_dragest_config_t c = d;
            *(fsw_real_t *)(void *)((char *)&c + m[i].off) = (fsw_real_t)good[j];
            if (fsw_dragest_config_check(&c) != FSW_OK) {
                print_error("member %zu value %g refused\n", i, good[j]);
                fail();
            }
        }
    }
}

static void test_period_fallback(void **st)
{
    /* a period outside [600, 7680] s is replaced by 5400 s: the window stays within it */
    fsw_dragest_config_t cfg;
    fsw_dragest_state_t s;
    fsw_dragest_out_t out;
    orb_t o;
    (void)st;
    (void)fsw_dragest_config_default(&cfg);
    s = make(&cfg);
    o = orb_start(1.0, &cfg);
    fly(&o, &s, test_nan(), 6000u, &out);
    assert_true(out.valid);
    assert_close(out.window_s, 5400.0, 0.5);
    s = make(&cfg);
    o = orb_start(1.0, &cfg);
    fly(&o, &s, 1e5, 6000u, &out);
    assert_close(out.window_s, 5400.0, 0.5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_energy_closed_forms),
        cmocka_unit_test(test_energy_refuses_bad_state),
        cmocka_unit_test(test_energy_conserved_without_drag),
        cmocka_unit_test(test_ratio_low),
        cmocka_unit_test(test_ratio_nominal),
        cmocka_unit_test(test_ratio_high),
        cmocka_unit_test(test_no_drag_clamps_to_k_min),
        cmocka_unit_test(test_clamps_to_configured_bounds),
        cmocka_unit_test(test_estimate_after_min_window),
        cmocka_unit_test(test_bad_fix_restarts_with_fault),
        cmocka_unit_test(test_attitude_gap_time_restart_without_fault),
        cmocka_unit_test(test_gap_at_limit_keeps_window),
        cmocka_unit_test(test_no_new_data_no_new_estimate),
        cmocka_unit_test(test_unmodelled_harmonics),
        cmocka_unit_test(test_null_and_uninitialised),
        cmocka_unit_test(test_config_ranges),
        cmocka_unit_test(test_period_fallback),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
