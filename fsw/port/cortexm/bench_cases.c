/* The benchmark table. One row = one (function, input set) pair; the timing
 * table reports, per name, the worst case over its rows. To benchmark a new
 * step function: write its setup_/run_ pair below (inputs from canned.h) and
 * add one row per input set to bench_cases[]. Modules are compiled in only
 * when their source exists (FSW_HAVE_<MODULE> from mk/cross.mk); the timing
 * report marks a missing module "not yet built".
 * Harness state lives in statics: this is the test fixture, not flight code. */
#include <stddef.h>
#include <math.h>
#include "bench.h"
#include "canned.h"
#include "fsw_math.h"
#include "fsw_libm.h"
#include "port.h"

static canned_sample_t smp;
/* The orbital rate of the canned 6711 km orbit (canned.c), for the rows that model motion on it. */
#define BENCH_W0_RAD_S FSW_C(1.1484e-3)
static fsw_real_t nan_r;

#define ROW(name, func, variant, setup, run) {name, func, variant, setup, run, 0}
/* A row whose note() reports the state reached (mode, faults). */
#define ROWN(name, func, variant, setup, run, note) {name, func, variant, setup, run, note}

static void setup_none(void) {}
static void run_null(void) {}

/* ---- fsw_math: the primitives the step functions are built from ---- */
static fsw_quat_t m_q, m_p, m_qo;
static fsw_mat3_t m_a;
static fsw_vec3_t m_v, m_vo;
static fsw_real_t m_r;
static fsw_status_t m_st;

static void setup_math_nominal(void)
{
    canned_sample(17u, &smp);
    m_q = smp.q_body_orb;
    m_p = smp.q_orb_eci;
    m_a = fsw_quat_to_dcm(&m_q);
    m_v = smp.b_body_T;
}
static void setup_math_nan(void)
{
    setup_math_nominal();
    nan_r = (fsw_real_t)NAN;
    m_q.y = nan_r;
    m_v.v[1] = nan_r;
    m_a.m[1][1] = nan_r;
}
/* Shepperd's other branches: a 170 deg rotation makes the trace negative. */
static void setup_math_large_angle(void)
{
    fsw_vec3_t axis = fsw_vec3(FSW_C(0.0), FSW_C(0.6), FSW_C(0.8));
    setup_math_nominal();
    m_q = fsw_quat_from_axis_angle(&axis, FSW_C(2.967));
    m_a = fsw_quat_to_dcm(&m_q);
    m_v = fsw_vec3(FSW_C(1.0e3), FSW_C(-2.0e3), FSW_C(0.5));
}
static void run_quat_to_dcm(void) { m_a = fsw_quat_to_dcm(&m_q); }
static void run_dcm_to_quat(void) { m_qo = fsw_dcm_to_quat(&m_a); }
static void run_quat_mul(void) { m_qo = fsw_quat_mul(&m_p, &m_q); }
static void run_quat_normalize(void) { m_st = fsw_quat_normalize(&m_q, &m_qo); }
static void run_vec3_normalize(void) { m_st = fsw_vec3_normalize(&m_v, &m_vo); }
static void run_quat_rotate(void) { m_vo = fsw_quat_rotate(&m_q, &m_v); }
static void run_axis_angle(void) { m_qo = fsw_quat_from_axis_angle(&m_v, m_q.x); }
static void run_angle_between(void) { m_r = fsw_quat_angle_between(&m_p, &m_q); }
static void run_saturate_axis(void) { (void)fsw_vec3_saturate_axis(&m_v, CANNED_M_MAX_AM2, &m_vo); }



/* ---- magnetometer filter ---- */
#if FSW_HAVE_MAGFILTER
#include "fsw_magfilter.h"
static fsw_magfilter_config_t mf_cfg;
static fsw_magfilter_state_t mf_st;
static fsw_magfilter_in_t mf_in;
static fsw_magfilter_out_t mf_out;
/* The warm-up runs the step the row measures: the float and the fixed-point
 * steps keep their histories in different fields. */
static bool mf_fix;
static void mf_step(void)
{
    (void)(mf_fix ? fsw_magfilter_step_fix(&mf_st, &mf_in, &mf_out) : fsw_magfilter_step(&mf_st, &mf_in, &mf_out));
}

static void mf_sample(uint32_t k)
{
    canned_sample(k, &smp);
    mf_in.t_ms = smp.t_ms;
    mf_in.b_raw_T = smp.b_body_T;
}
static void setup_mf_first(void)
{
    (void)fsw_magfilter_config_default(&mf_cfg);
    (void)fsw_magfilter_init(&mf_st, &mf_cfg);
    mf_sample(0u);
}
/* After a few accepted samples: low-pass and dB/dt both running. */
static void setup_mf_nominal(void)
{
    uint32_t k;
    setup_mf_first();
    for (k = 0u; k < 4u; ++k) {
        mf_sample(k);
        mf_step();
    }
    mf_sample(4u);
}
static void setup_mf_nan(void)
{
    setup_mf_nominal();
    mf_in.b_raw_T.v[2] = (fsw_real_t)NAN;
}
/* Saturated sensor: far above the plausible |B| range. */
static void setup_mf_range(void)
{
    setup_mf_nominal();
    mf_in.b_raw_T = fsw_vec3(FSW_C(2.0e-3), FSW_C(-2.0e-3), FSW_C(2.0e-3));
}
/* A spike within the |B| range: the jump test rejects it. */
static void setup_mf_spike(void)
{
    setup_mf_nominal();
    mf_in.b_raw_T = fsw_vec3_scale(&mf_in.b_raw_T, FSW_C(-1.0));
}
static void run_mf(void) { (void)fsw_magfilter_step(&mf_st, &mf_in, &mf_out); }
/* The fixed-point step on the same input sets (docs/fixed-point.md). */
static void run_mf_fix(void) { (void)fsw_magfilter_step_fix(&mf_st, &mf_in, &mf_out); }
static void setup_mf_first_fix(void) { mf_fix = true; setup_mf_first(); }
static void setup_mf_nominal_fix(void) { mf_fix = true; setup_mf_nominal(); }
static void setup_mf_nan_fix(void) { mf_fix = true; setup_mf_nan(); }
static void setup_mf_range_fix(void) { mf_fix = true; setup_mf_range(); }
static void setup_mf_spike_fix(void) { mf_fix = true; setup_mf_spike(); }
#define MAGFILTER_ROWS \
    ROW("magfilter", "fsw_magfilter_step", "first", setup_mf_first, run_mf), \
    ROW("magfilter", "fsw_magfilter_step", "nominal", setup_mf_nominal, run_mf), \
    ROW("magfilter", "fsw_magfilter_step", "nan", setup_mf_nan, run_mf), \
    ROW("magfilter", "fsw_magfilter_step", "saturated", setup_mf_range, run_mf), \
    ROW("magfilter", "fsw_magfilter_step", "spike", setup_mf_spike, run_mf), \
    ROW("magfilter.fix", "fsw_magfilter_step_fix", "first", setup_mf_first_fix, run_mf_fix), \
    ROW("magfilter.fix", "fsw_magfilter_step_fix", "nominal", setup_mf_nominal_fix, run_mf_fix), \
    ROW("magfilter.fix", "fsw_magfilter_step_fix", "nan", setup_mf_nan_fix, run_mf_fix), \
    ROW("magfilter.fix", "fsw_magfilter_step_fix", "saturated", setup_mf_range_fix, run_mf_fix), \
    ROW("magfilter.fix", "fsw_magfilter_step_fix", "spike", setup_mf_spike_fix, run_mf_fix),
#else
#define MAGFILTER_ROWS
#endif

/* ---- B-dot ---- */
#if FSW_HAVE_BDOT
#include "fsw_bdot.h"
static fsw_bdot_config_t bd_cfg;
static fsw_bdot_state_t bd_st;
static fsw_bdot_in_t bd_in;
static fsw_bdot_out_t bd_out;
static void setup_bd_nominal(void)
{
    (void)fsw_bdot_config_default(&bd_cfg);
    (void)fsw_bdot_init(&bd_st, &bd_cfg);
    /* dB/dt = -Omega x B at 1 deg/s per axis, ~0.5 uT/s. */
    canned_sample(3u, &smp);
    bd_in.dbdt_T_s = fsw_vec3_cross(&smp.b_body_T, &smp.rate_body_orb_rad_s);
    bd_in.dbdt_valid = true;
}
static void setup_bd_invalid(void)
{
    setup_bd_nominal();
    bd_in.dbdt_valid = false;
}
static void setup_bd_nan(void)
{
    setup_bd_nominal();
    bd_in.dbdt_T_s.v[0] = (fsw_real_t)NAN;
}
/* Fast tumble: every axis clips at m_max. */
static void setup_bd_saturated(void)
{
    setup_bd_nominal();
    bd_in.dbdt_T_s = fsw_vec3(FSW_C(3.0e-5), FSW_C(-3.0e-5), FSW_C(3.0e-5));
}
static void run_bd(void) { (void)fsw_bdot_step(&bd_st, &bd_in, &bd_out); }
static void run_bd_fix(void) { (void)fsw_bdot_step_fix(&bd_st, &bd_in, &bd_out); }
#define BDOT_ROWS \
    ROW("bdot", "fsw_bdot_step", "nominal", setup_bd_nominal, run_bd), \
    ROW("bdot", "fsw_bdot_step", "invalid", setup_bd_invalid, run_bd), \
    ROW("bdot", "fsw_bdot_step", "nan", setup_bd_nan, run_bd), \
    ROW("bdot", "fsw_bdot_step", "saturated", setup_bd_saturated, run_bd), \
    ROW("bdot.fix", "fsw_bdot_step_fix", "nominal", setup_bd_nominal, run_bd_fix), \
    ROW("bdot.fix", "fsw_bdot_step_fix", "invalid", setup_bd_invalid, run_bd_fix), \
    ROW("bdot.fix", "fsw_bdot_step_fix", "nan", setup_bd_nan, run_bd_fix), \
    ROW("bdot.fix", "fsw_bdot_step_fix", "saturated", setup_bd_saturated, run_bd_fix),
#else
#define BDOT_ROWS
#endif

/* ---- PD controller (12) ---- */
#if FSW_HAVE_PD
#include "fsw_pd.h"
static fsw_pd_config_t pd_cfg;
static fsw_pd_state_t pd_st;
static fsw_pd_in_t pd_in;
static fsw_pd_out_t pd_out;
static void setup_pd_nominal(void)
{
    fsw_vec3_t axis = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(1.0));
    (void)fsw_pd_config_default(&pd_cfg);
    (void)fsw_pd_init(&pd_st, &pd_cfg);
    canned_sample(5u, &smp);
    pd_in.b_body_T = smp.b_body_T;
    pd_in.b_valid = true;
    /* Near the target: 2 deg off, 0.05 deg/s. */
    pd_in.q_target_orb = fsw_quat_from_axis_angle(&axis, FSW_C(0.5));
    axis = fsw_vec3(FSW_C(0.6), FSW_C(0.0), FSW_C(0.8));
    {
        fsw_quat_t dq = fsw_quat_from_axis_angle(&axis, FSW_C(0.035));
        pd_in.q_body_orb = fsw_quat_mul(&dq, &pd_in.q_target_orb);
    }
    pd_in.rate_body_orb_rad_s = fsw_vec3(FSW_C(8e-4), FSW_C(-5e-4), FSW_C(3e-4));
    pd_in.att_valid = true;
}
/* Canned tumble far from the target: the command saturates. */
static void setup_pd_saturated(void)
{
    setup_pd_nominal();
    pd_in.q_body_orb = smp.q_body_orb;
    pd_in.rate_body_orb_rad_s = smp.rate_body_orb_rad_s;
}
static void setup_pd_nan(void)
{
    setup_pd_nominal();
    pd_in.q_body_orb.z = (fsw_real_t)NAN;
}
static void run_pd(void) { (void)fsw_pd_step(&pd_st, &pd_in, &pd_out); }
#define PD_ROWS \
    ROW("pd", "fsw_pd_step", "nominal", setup_pd_nominal, run_pd), \
    ROW("pd", "fsw_pd_step", "saturated", setup_pd_saturated, run_pd), \
    ROW("pd", "fsw_pd_step", "nan", setup_pd_nan, run_pd),
#else
#define PD_ROWS
#endif

/* ---- orbit frame and propagation ---- */
#if FSW_HAVE_ORBIT
#include "fsw_orbit.h"
static fsw_orbit_frame_t ob_frame;
static fsw_vec3_t ob_r, ob_v;
static fsw_real_t ob_dt;
static void setup_ob_nominal(void)
{
    canned_sample(7u, &smp);
    ob_r = smp.r_eci_m;
    ob_v = smp.v_eci_m_s;
    ob_dt = CANNED_DT_S;
}
static void setup_ob_nan(void)
{
    setup_ob_nominal();
    ob_v.v[1] = (fsw_real_t)NAN;
}
/* Ten missed fixes: the cycle carries the orbit over 10 s. */
static void setup_ob_gap(void)
{
    setup_ob_nominal();
    ob_dt = FSW_C(10.0);
}
static void run_ob_frame(void) { (void)fsw_orbit_frame(&ob_r, &ob_v, &ob_frame); }
static void run_ob_prop(void) { (void)fsw_orbit_propagate(&ob_r, &ob_v, ob_dt); }
#define ORBIT_ROWS \
    ROW("orbit.frame", "fsw_orbit_frame", "nominal", setup_ob_nominal, run_ob_frame), \
    ROW("orbit.frame", "fsw_orbit_frame", "nan", setup_ob_nan, run_ob_frame), \
    ROW("orbit.propagate", "fsw_orbit_propagate", "dt-1s", setup_ob_nominal, run_ob_prop), \
    ROW("orbit.propagate", "fsw_orbit_propagate", "dt-10s", setup_ob_gap, run_ob_prop),
#else
#define ORBIT_ROWS
#endif

/* ---- onboard density proxy: the factor every 10 s, the bulge's axis every 600 s ---- */
#if FSW_HAVE_DENSITY
#include "fsw_density.h"
static fsw_density_config_t dn_cfg;
static fsw_vec3_t dn_r, dn_axis;
static fsw_real_t dn_f, dn_days;
static void setup_dn_nominal(void)
{
    canned_sample(7u, &smp);
    (void)fsw_density_config_default(&dn_cfg);
    dn_r = smp.r_eci_m;
    dn_days = FSW_C(9131.5) + FSW_C(881.25);    /* 2027-06-01T06:00 */
    (void)fsw_density_bulge_axis(&dn_cfg, dn_days, &dn_axis);
}
static void setup_dn_nan(void)
{
    setup_dn_nominal();
    dn_r.v[2] = (fsw_real_t)NAN;
}
static void run_dn_factor(void) { (void)fsw_density_factor(&dn_cfg, &dn_r, &dn_axis, &dn_f); }
static void run_dn_axis(void) { (void)fsw_density_bulge_axis(&dn_cfg, dn_days, &dn_axis); }
#define DENSITY_ROWS \
    ROW("density", "fsw_density_factor", "factor", setup_dn_nominal, run_dn_factor), \
    ROW("density", "fsw_density_factor", "nan", setup_dn_nan, run_dn_factor), \
    ROW("density", "fsw_density_bulge_axis", "axis", setup_dn_nominal, run_dn_axis),
#else
#define DENSITY_ROWS
#endif

/* ---- onboard field model (inclined dipole) ---- */
#if FSW_HAVE_FIELD && FSW_HAVE_ORBIT
#include "fsw_field.h"
static fsw_field_config_t fd_cfg;
static fsw_orbit_frame_t fd_frame;
static fsw_vec3_t fd_b;
static fsw_time_ms_t fd_t;
static void setup_fd_nominal(void)
{
    (void)fsw_field_config_default(&fd_cfg);
    canned_sample(9u, &smp);
    (void)fsw_orbit_frame(&smp.r_eci_m, &smp.v_eci_m_s, &fd_frame);
    fd_t = smp.t_ms;
}
/* Ten years in: the same fixed-point path (the cost does not grow with time). */
static void setup_fd_late(void)
{
    setup_fd_nominal();
    fd_t = UINT64_C(315576000000) + smp.t_ms;
}
/* A position outside the orbit shell: the early exit. */
static void setup_fd_bad(void)
{
    setup_fd_nominal();
    fd_frame.r_eci_m.v[0] = (fsw_real_t)NAN;
}
static void run_fd(void) { (void)fsw_field_orb(&fd_cfg, &fd_frame, fd_t, &fd_b); }
#define FIELD_ROWS \
    ROW("field", "fsw_field_orb", "nominal", setup_fd_nominal, run_fd), \
    ROW("field", "fsw_field_orb", "ten_years", setup_fd_late, run_fd), \
    ROW("field", "fsw_field_orb", "nan", setup_fd_bad, run_fd),
#else
#define FIELD_ROWS
#endif

/* ---- onboard IGRF: one synthesis per degree, and the interpolating tracker ---- */
#if FSW_HAVE_IGRF && FSW_HAVE_ORBIT
#include "fsw_igrf.h"
static fsw_igrf_config_t ig_cfg;
static fsw_igrf_state_t ig_st;
static fsw_orbit_frame_t ig_frame;
static fsw_vec3_t ig_r, ig_v, ig_b;
static fsw_time_ms_t ig_t;
/* The canned orbit at 2027-06-02 (epoch day 882) with an Earth angle beyond
 * pi/4 (theta0 = 2 rad), where newlib's sinf/cosf take their longer path. */
static void ig_base(uint8_t degree)
{
    (void)fsw_igrf_config_default(&ig_cfg);
    ig_cfg.degree = degree;
    ig_cfg.epoch_day = 882u;
    ig_cfg.earth_rot_angle0_rad = FSW_C(2.0);
    canned_sample(9u, &smp);
    ig_r = smp.r_eci_m;
    ig_v = smp.v_eci_m_s;
    ig_t = smp.t_ms;
    (void)fsw_orbit_frame(&ig_r, &ig_v, &ig_frame);
}
#define IG_SETUP_N(n) static void setup_ig_n##n(void) { ig_base((uint8_t)(n)); }
IG_SETUP_N(1) IG_SETUP_N(2) IG_SETUP_N(3) IG_SETUP_N(4) IG_SETUP_N(5) IG_SETUP_N(6) IG_SETUP_N(7)
IG_SETUP_N(8) IG_SETUP_N(9) IG_SETUP_N(10) IG_SETUP_N(11) IG_SETUP_N(12) IG_SETUP_N(13)
static void setup_ig_nan(void)
{
    ig_base((uint8_t)FSW_IGRF_DEGREE_MAX);
    ig_r.v[1] = (fsw_real_t)NAN;
}
static void run_ig_eval(void) { (void)fsw_igrf_eci_at(&ig_cfg, &ig_r, ig_t, &ig_b); }
/* The tracker with the default configuration (degree and interval as flown):
 * the first call (a new segment: one synthesis, its start), the second (its
 * end: one synthesis and the f, g prediction), a cycle inside a segment
 * (none), the cycle that starts the next segment (one, with the prediction),
 * a NaN velocity. */
static void ig_track_base(void)
{
    ig_base((uint8_t)FSW_IGRF_DEGREE_MAX);
    (void)fsw_igrf_config_default(&ig_cfg);
    ig_cfg.epoch_day = 882u;
    ig_cfg.earth_rot_angle0_rad = FSW_C(2.0);
    (void)fsw_igrf_init(&ig_st, &ig_cfg);
}
static void ig_track_to(uint32_t k)
{
    canned_sample(k, &smp);
    ig_r = smp.r_eci_m;
    ig_v = smp.v_eci_m_s;
    ig_t = smp.t_ms;
    (void)fsw_orbit_frame(&ig_r, &ig_v, &ig_frame);
}
static void run_ig_track(void);
static void setup_ig_restart(void) { ig_track_base(); }
static void setup_ig_end(void)
{
    ig_track_base();
    run_ig_track();
    ig_track_to(10u);
}
static void setup_ig_interp(void)
{
    setup_ig_end();
    run_ig_track();
    ig_track_to(11u);
}
static void setup_ig_advance(void)
{
    setup_ig_end();
    run_ig_track();
    ig_track_to(9u + ig_cfg.interval_ms / CANNED_DT_MS);
}
static void setup_ig_track_nan(void)
{
    setup_ig_interp();
    ig_v.v[0] = (fsw_real_t)NAN;
}
static void run_ig_track(void) { (void)fsw_igrf_track_orb(&ig_st, &ig_frame, &ig_v, ig_t, &ig_b); }
#define IGRF_ROWS \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n1", setup_ig_n1, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n2", setup_ig_n2, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n3", setup_ig_n3, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n4", setup_ig_n4, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n5", setup_ig_n5, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n6", setup_ig_n6, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n7", setup_ig_n7, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n8", setup_ig_n8, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n9", setup_ig_n9, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n10", setup_ig_n10, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n11", setup_ig_n11, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n12", setup_ig_n12, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "n13", setup_ig_n13, run_ig_eval), \
    ROW("igrf.eval", "fsw_igrf_eci_at", "nan", setup_ig_nan, run_ig_eval), \
    ROW("igrf.track", "fsw_igrf_track_orb", "restart", setup_ig_restart, run_ig_track), \
    ROW("igrf.track", "fsw_igrf_track_orb", "end", setup_ig_end, run_ig_track), \
    ROW("igrf.track", "fsw_igrf_track_orb", "interp", setup_ig_interp, run_ig_track), \
    ROW("igrf.track", "fsw_igrf_track_orb", "advance", setup_ig_advance, run_ig_track), \
    ROW("igrf.track", "fsw_igrf_track_orb", "nan", setup_ig_track_nan, run_ig_track),
#else
#define IGRF_ROWS
#endif

/* ---- drag-angle guidance (1)-(5) ---- */
#if FSW_HAVE_GUIDANCE
#include "fsw_guidance.h"
static fsw_guid_config_t gd_cfg;
static fsw_guid_state_t gd_st;
static fsw_guid_in_t gd_in;
static fsw_guid_out_t gd_out;
static void gd_input(uint32_t k)
{
    canned_sample(k, &smp);
    gd_in.t_ms = smp.t_ms;
    gd_in.rel_valid = true;
    gd_in.rel_pos_m = smp.rel_pos_m;
    gd_in.rel_vel_m_s = smp.rel_vel_m_s;
    gd_in.executing = true;
    gd_in.r_valid = true;
    gd_in.r_norm_m = fsw_vec3_norm(&smp.r_eci_m);
}
/* The first valid relative state: an immediate update. */
static void setup_gd_first(void)
{
    (void)fsw_guid_config_default(&gd_cfg, 1u);
    (void)fsw_guid_init(&gd_st, &gd_cfg);
    gd_input(1u);
}
/* Between boundaries: held values. */
static void setup_gd_hold(void)
{
    setup_gd_first();
    (void)fsw_guid_step(&gd_st, &gd_in, &gd_out);
    gd_input(2u);
}
/* Crossing t = k dT: a recomputation. */
static void setup_gd_boundary(void)
{
    setup_gd_hold();
    (void)fsw_guid_step(&gd_st, &gd_in, &gd_out);
    gd_in.t_ms = (fsw_time_ms_t)gd_st.dT_ms + 500u;
}
/* Large drift: |u| above u_max, the extreme attitudes. */
static void setup_gd_saturated(void)
{
    setup_gd_first();
    gd_in.rel_vel_m_s = fsw_vec3(FSW_C(0.5), FSW_C(0.01), FSW_C(0.01));
}
/* Nearly zero drift (C1 ~ 1 mm): |u| below u_max, the interior allocation. */
static void setup_gd_unsaturated(void)
{
    setup_gd_first();
    gd_in.rel_pos_m = fsw_vec3(FSW_C(-5.1), FSW_C(0.15), FSW_C(0.0));
    gd_in.rel_vel_m_s = fsw_vec3(FSW_C(1.0e-6), FSW_C(-0.015), FSW_C(0.0));
}
static void setup_gd_nan(void)
{
    setup_gd_first();
    gd_in.rel_vel_m_s.v[0] = (fsw_real_t)NAN;
    gd_in.r_norm_m = (fsw_real_t)NAN;
}
/* Mean drift with the learned authority and a box: a full window of buckets (one orbit of 1 s
 * steps), the counted step closes a bucket: ring push, window sums over the period, RLS update
 * (the worst step; the other 59 of each minute only add to the bucket). */
static void setup_gd_mean_common(uint32_t t_end_ms, uint8_t mean_drift, uint8_t gain_learn)
{
    uint32_t t;
    (void)fsw_guid_config_default(&gd_cfg, 1u);
    gd_cfg.mean_drift = mean_drift;
    gd_cfg.gain_learn = gain_learn;
    gd_cfg.area_cos_m2 = FSW_C(0.01);
    gd_cfg.area_sin_m2 = FSW_C(0.0433);
    (void)fsw_guid_init(&gd_st, &gd_cfg);
    gd_input(1u);
    for (t = 0u; t < t_end_ms; t += 1000u) {
        gd_in.t_ms = t;
        (void)fsw_guid_step(&gd_st, &gd_in, &gd_out);
    }
    gd_in.t_ms = t_end_ms;
}
static void setup_gd_mean_push(void) { setup_gd_mean_common(100u * FSW_GUID_BUCKET_MS - 5000u, 1u, 1u); }
static void setup_gd_mean_fill(void) { setup_gd_mean_common(100u * FSW_GUID_BUCKET_MS + 30000u, 1u, 1u); }
/* The drift observer (mean_drift 2, its own authority): the bucket step adds the Kalman filter's
 * propagation and update to the window's sums. */
static void setup_gd_obs_push(void) { setup_gd_mean_common(100u * FSW_GUID_BUCKET_MS - 5000u, 2u, 0u); }
static void setup_gd_obs_fill(void) { setup_gd_mean_common(100u * FSW_GUID_BUCKET_MS + 30000u, 2u, 0u); }
static void run_gd(void) { (void)fsw_guid_step(&gd_st, &gd_in, &gd_out); }
#define GUIDANCE_ROWS \
    ROW("guidance", "fsw_guid_step", "first", setup_gd_first, run_gd), \
    ROW("guidance", "fsw_guid_step", "hold", setup_gd_hold, run_gd), \
    ROW("guidance", "fsw_guid_step", "boundary", setup_gd_boundary, run_gd), \
    ROW("guidance", "fsw_guid_step", "saturated", setup_gd_saturated, run_gd), \
    ROW("guidance", "fsw_guid_step", "unsaturated", setup_gd_unsaturated, run_gd), \
    ROW("guidance", "fsw_guid_step", "nan", setup_gd_nan, run_gd), \
    ROW("guidance.mean", "fsw_guid_step", "bucket", setup_gd_mean_push, run_gd), \
    ROW("guidance.mean", "fsw_guid_step", "fill", setup_gd_mean_fill, run_gd), \
    ROW("guidance.observer", "fsw_guid_step", "bucket", setup_gd_obs_push, run_gd), \
    ROW("guidance.observer", "fsw_guid_step", "fill", setup_gd_obs_fill, run_gd),
#else
#define GUIDANCE_ROWS
#endif

/* ---- mode manager ---- */
#if FSW_HAVE_MODES
#include "fsw_modes.h"
static fsw_modes_config_t md_cfg;
static fsw_modes_state_t md_st;
static fsw_modes_in_t md_in;
static fsw_modes_out_t md_out;
static void setup_md_first(void)
{
    (void)fsw_modes_config_default(&md_cfg);
    (void)fsw_modes_init(&md_st, &md_cfg);
    md_in.dt_ms = CANNED_DT_MS;
    md_in.b_valid = true;
    md_in.dbdt_valid = true;
    md_in.att_valid = true;
    md_in.rate_norm_rad_s = FSW_C(0.002);
    md_in.att_err_rad = FSW_C(0.1);
}
/* The step that ends the acquisition dwell: a mode transition. */
static void setup_md_transition(void)
{
    int k;
    setup_md_first();
    for (k = 0; k < 200; ++k) {
        (void)fsw_modes_step(&md_st, &md_in, &md_out);
        if (md_out.changed) {
            break;
        }
    }
    /* Replay from a fresh state up to one step before the change. */
    {
        int n = k;
        setup_md_first();
        for (k = 0; k < n; ++k) {
            (void)fsw_modes_step(&md_st, &md_in, &md_out);
        }
    }
}
static void setup_md_fault(void)
{
    setup_md_first();
    md_in.b_valid = false;
    md_in.att_valid = false;
    md_in.rate_norm_rad_s = (fsw_real_t)NAN;
}
static void run_md(void) { (void)fsw_modes_step(&md_st, &md_in, &md_out); }
static void run_md_fix(void) { (void)fsw_modes_step_fix(&md_st, &md_in, &md_out); }
#define MODES_ROWS \
    ROW("modes", "fsw_modes_step", "first", setup_md_first, run_md), \
    ROW("modes", "fsw_modes_step", "transition", setup_md_transition, run_md), \
    ROW("modes", "fsw_modes_step", "fault", setup_md_fault, run_md), \
    ROW("modes.fix", "fsw_modes_step_fix", "first", setup_md_first, run_md_fix), \
    ROW("modes.fix", "fsw_modes_step_fix", "transition", setup_md_transition, run_md_fix), \
    ROW("modes.fix", "fsw_modes_step_fix", "fault", setup_md_fault, run_md_fix),
#else
#define MODES_ROWS
#endif

/* ---- magnetometer-only EKF (update and predict, as the cycle calls them) ---- */
#if FSW_HAVE_EKF && FSW_HAVE_FIELD && FSW_HAVE_ORBIT
#include "fsw_ekf.h"
#include "fsw_field.h"
static fsw_ekf_config_t ek_cfg;
static fsw_ekf_state_t ek_st, ek_warm_st[2];
static fsw_field_config_t ek_fcfg;
static fsw_orbit_frame_t ek_frame;
static fsw_vec3_t ek_meas, ek_model, ek_dipole;
static fsw_real_t ek_dt;
static uint32_t ek_faults;
static bool ek_warm[2];
/* Seeded and running for EK_WARM cycles (uncounted), like the cycle recipe:
 * update with the torquers off, then predict over the period. */
#define EK_WARM 30u

/* Sensor and model at step k: the truth attitude applied to the onboard
 * model field, so the innovations are those of a healthy filter. */
static void ek_inputs(uint32_t k)
{
    canned_sample(k, &smp);
    (void)fsw_orbit_frame(&smp.r_eci_m, &smp.v_eci_m_s, &ek_frame);
    (void)fsw_field_orb(&ek_fcfg, &ek_frame, smp.t_ms, &ek_model);
    ek_meas = fsw_quat_rotate(&smp.q_body_orb, &ek_model);
    ek_dipole = fsw_vec3(FSW_C(0.05), FSW_C(-0.1), FSW_C(0.02));
    ek_dt = CANNED_DT_S;
}
/* full: the 15-state filter of sil/scenarios/real.toml (residual dipole + aerodynamic disturbance
 * states); otherwise the default, whose second disturbance state is NONE (12 states carried). */
static void ek_seed_cfg(bool full)
{
    (void)fsw_ekf_config_default(&ek_cfg);
    if (full) {
        ek_cfg.dist_model = (uint8_t)FSW_EKF_DIST_DIPOLE;
        ek_cfg.sigma0_tau_Nm = FSW_C(1e-2);
        ek_cfg.q_tau_Nm2_s = FSW_C(0.0);
        ek_cfg.dist2_model = (uint8_t)FSW_EKF_DIST_AERO;
        ek_cfg.sigma0_dist2 = FSW_C(1e-6);
        ek_cfg.q_dist2 = FSW_C(1e-18);
        /* real.toml's offset; the drag-sign test itself runs only after a trial, which these
         * filters (EK_WARM updates after their seed) have not passed (fsw-ekf.md, "Cost") */
        ek_cfg.aero_cp_m = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(-0.01));
        /* real.toml's box: the aerodynamic state scaled by the area the flow sees */
        ek_cfg.aero_face_m2 = fsw_vec3(FSW_C(0.034), FSW_C(0.034), FSW_C(0.01));
    }
    (void)fsw_field_config_default(&ek_fcfg);
    (void)fsw_ekf_init(&ek_st, &ek_cfg);
    ek_inputs(0u);
}
static void setup_ek_seed(void) { ek_seed_cfg(false); }
static void ek_warmup(bool full)
{
    uint32_t k;
    if (ek_warm[full]) {
        return;
    }
    ek_seed_cfg(full);
    for (k = 0u; k < EK_WARM; ++k) {
        ek_inputs(k);
        (void)fsw_ekf_update(&ek_st, &ek_meas, &ek_model, &ek_faults);
        (void)fsw_ekf_predict(&ek_st, &ek_dipole, &ek_frame, ek_dt, &ek_faults);
    }
    ek_warm_st[full] = ek_st;
    ek_warm[full] = true;
}
static void ek_update_cfg(bool full)
{
    ek_warmup(full);
    ek_st = ek_warm_st[full];
    ek_inputs(EK_WARM);
}
static void setup_ek_update(void) { ek_update_cfg(false); }
static void setup_ek_update15(void) { ek_update_cfg(true); }
/* A sample 20 uT off: the chi-square gate rejects it. */
static void setup_ek_outlier(void)
{
    setup_ek_update();
    ek_meas.v[0] += FSW_C(2.0e-5);
}
static void setup_ek_nan(void)
{
    setup_ek_update();
    ek_meas.v[2] = (fsw_real_t)NAN;
}
/* Predict after the first update of a fresh filter (seeded, covariance large). */
static void setup_ek_predict_first(void)
{
    setup_ek_seed();
    (void)fsw_ekf_update(&ek_st, &ek_meas, &ek_model, &ek_faults);
}
static void setup_ek_predict(void)
{
    setup_ek_update();
    (void)fsw_ekf_update(&ek_st, &ek_meas, &ek_model, &ek_faults);
}
static void setup_ek_predict15(void)
{
    setup_ek_update15();
    (void)fsw_ekf_update(&ek_st, &ek_meas, &ek_model, &ek_faults);
}
/* The torquers saturated and a NaN dipole component (counts as 0). */
static void setup_ek_predict_sat(void)
{
    setup_ek_predict();
    ek_dipole = fsw_vec3(FSW_C(5.0), (fsw_real_t)NAN, FSW_C(-5.0));
}
static void run_ek_update(void) { (void)fsw_ekf_update(&ek_st, &ek_meas, &ek_model, &ek_faults); }
static void run_ek_predict(void) { (void)fsw_ekf_predict(&ek_st, &ek_dipole, &ek_frame, ek_dt, &ek_faults); }
#define EKF_ROWS \
    ROW("ekf.update", "fsw_ekf_update", "first-seed", setup_ek_seed, run_ek_update), \
    ROW("ekf.update", "fsw_ekf_update", "nominal", setup_ek_update, run_ek_update), \
    ROW("ekf.update", "fsw_ekf_update", "outlier", setup_ek_outlier, run_ek_update), \
    ROW("ekf.update", "fsw_ekf_update", "nan", setup_ek_nan, run_ek_update), \
    ROW("ekf.update", "fsw_ekf_update", "15-state", setup_ek_update15, run_ek_update), \
    ROW("ekf.predict", "fsw_ekf_predict", "after-seed", setup_ek_predict_first, run_ek_predict), \
    ROW("ekf.predict", "fsw_ekf_predict", "nominal", setup_ek_predict, run_ek_predict), \
    ROW("ekf.predict", "fsw_ekf_predict", "saturated", setup_ek_predict_sat, run_ek_predict), \
    ROW("ekf.predict", "fsw_ekf_predict", "15-state", setup_ek_predict15, run_ek_predict),
#else
#define EKF_ROWS
#endif

/* ---- CAN codec: the frames of one cycle ---- */
#if FSW_HAVE_CODEC
#include "fsw_codec.h"
static fsw_can_frame_t cd_frame;
static fsw_can_dipole_t cd_dipole;
static fsw_can_mag_t cd_mag;
static fsw_can_tlm_status_t cd_status;
static void setup_cd_dipole(void)
{
    cd_dipole.m_x_Am2 = FSW_C(0.1234);
    cd_dipole.m_y_Am2 = FSW_C(-0.2999);
    cd_dipole.m_z_Am2 = FSW_C(0.0421);
    cd_dipole.counter = 4711u;
}
/* Beyond the signal range and NaN: clamped, FSW_ERR_RANGE. */
static void setup_cd_dipole_range(void)
{
    setup_cd_dipole();
    cd_dipole.m_x_Am2 = FSW_C(3.0);
    cd_dipole.m_y_Am2 = (fsw_real_t)NAN;
}
static void setup_cd_mag(void)
{
    canned_sample(3u, &smp);
    cd_mag.b_x_T = smp.b_body_T.v[0];
    cd_mag.b_y_T = smp.b_body_T.v[1];
    cd_mag.b_z_T = smp.b_body_T.v[2];
    cd_mag.status = 1u;
    cd_mag.counter = 17u;
    (void)fsw_codec_pack_mag(&cd_mag, 1u, &cd_frame);
}
/* A frame of the wrong length: rejected. */
static void setup_cd_mag_bad(void)
{
    setup_cd_mag();
    cd_frame.dlc = 6u;
}
static void setup_cd_status(void)
{
    cd_status.counter = 9u;
    cd_status.mode = 3u;
    cd_status.ekf_status = 3u;
    cd_status.faults = 0x0800u;
    cd_status.alpha_req_rad = FSW_C(1.2);
    cd_status.alpha_est_rad = FSW_C(1.18);
}
static void run_cd_pack_dipole(void) { (void)fsw_codec_pack_dipole(&cd_dipole, 1u, &cd_frame); }
static void run_cd_unpack_mag(void) { (void)fsw_codec_unpack_mag(&cd_frame, &cd_mag); }
static void run_cd_pack_status(void) { (void)fsw_codec_pack_tlm_status(&cd_status, 1u, &cd_frame); }
#define CODEC_ROWS \
    ROW("codec.pack", "fsw_codec_pack_dipole", "dipole", setup_cd_dipole, run_cd_pack_dipole), \
    ROW("codec.pack", "fsw_codec_pack_dipole", "dipole-range", setup_cd_dipole_range, run_cd_pack_dipole), \
    ROW("codec.pack", "fsw_codec_pack_tlm_status", "tlm-status", setup_cd_status, run_cd_pack_status), \
    ROW("codec.unpack", "fsw_codec_unpack_mag", "mag", setup_cd_mag, run_cd_unpack_mag), \
    ROW("codec.unpack", "fsw_codec_unpack_mag", "mag-bad-dlc", setup_cd_mag_bad, run_cd_unpack_mag),
#else
#define CODEC_ROWS
#endif

/* ---- the full flight cycle ---- */
#if FSW_HAVE_CYCLE
/* Inputs that a perfectly tracking satellite would see: attitude = the last
 * commanded target, rate 0.01 deg/s, field consistent with that attitude. */
static void cycle_tracking_in(uint32_t k, const fsw_quat_t *q_body_orb, fsw_cycle_in_t *in)
{
    canned_cycle_in(k, in);
    canned_sample(k, &smp);
    in->q_body_orb = *q_body_orb;
    in->rate_body_orb_rad_s = fsw_vec3(FSW_C(1.7e-4), FSW_C(-1.0e-4), FSW_C(0.8e-4));
    in->mag_body_T = fsw_quat_rotate(q_body_orb, &smp.b_orb_T);
}

/* The tracking attitude follows the commanded target at up to 2 deg per
 * cycle: a jump (the target changes when FORMATION starts) would otherwise be
 * rejected by the magnetometer filter's jump test. */
static fsw_quat_t cy_slew(const fsw_quat_t *q, const fsw_quat_t *target)
{
    const fsw_real_t step = FSW_C(0.035);
    fsw_real_t ang = fsw_quat_angle_between(q, target);
    fsw_quat_t t = *target, m, out;
    fsw_real_t f;
    if (ang <= step) {
        return *target;
    }
    if (q->x * t.x + q->y * t.y + q->z * t.z + q->w * t.w < FSW_C(0.0)) {
        t.x = -t.x;
        t.y = -t.y;
        t.z = -t.z;
        t.w = -t.w;
    }
    f = step / ang;
    m.x = q->x + f * (t.x - q->x);
    m.y = q->y + f * (t.y - q->y);
    m.z = q->z + f * (t.z - q->z);
    m.w = q->w + f * (t.w - q->w);
    (void)fsw_quat_normalize(&m, &out);
    return out;
}

static fsw_cycle_config_t cy_cfg;
static fsw_cycle_state_t cy_st;
static fsw_cycle_in_t cy_in;
static fsw_cycle_out_t cy_out;
/* Snapshots taken once during the warm-up, copied by each setup. */
static fsw_cycle_state_t cy_acq, cy_form;
static fsw_cycle_out_t cy_acq_out;
static fsw_quat_t cy_form_q;
static uint32_t cy_acq_k, cy_form_k;
static bool cy_warm;

/* Guidance interval shortened to 100 s (config key guid_dT_s) so that the
 * warm-up reaches a guidance boundary within a few hundred cycles. */
#define CY_DT_GUID_S FSW_C(100.0)

static void cy_init(uint8_t att_source)
{
    (void)fsw_cycle_config_default(&cy_cfg, 1u);
    (void)fsw_cycle_config_set(&cy_cfg, "att_source", (fsw_real_t)att_source);
    (void)fsw_cycle_config_set(&cy_cfg, "guid_dT_s", CY_DT_GUID_S);
    (void)fsw_cycle_init(&cy_st, &cy_cfg);
}

static void cy_warmup(void)
{
    uint32_t k;
    fsw_quat_t q;
    if (cy_warm) {
        return;
    }
    cy_init((uint8_t)FSW_ATT_SOURCE_TRUTH);
    canned_sample(0u, &smp);
    q = smp.q_body_orb;
    for (k = 0u; k < 400u; ++k) {
        cycle_tracking_in(k, &q, &cy_in);
        (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out);
        q = cy_slew(&q, &cy_out.q_target_orb);
        if (cy_out.mode == (uint8_t)FSW_MODE_ACQUIRE && cy_acq_k == 0u) {
            cy_acq = cy_st;
            cy_acq_out = cy_out;
            cy_acq_k = k + 1u;
        }
        if (cy_out.mode == (uint8_t)FSW_MODE_FORMATION) {
            cy_form = cy_st;
            cy_form_q = q;
            cy_form_k = k + 1u;
            break;
        }
    }
    cy_warm = true;
}

static void setup_cy_first(void)
{
    cy_init((uint8_t)FSW_ATT_SOURCE_TRUTH);
    canned_cycle_in(0u, &cy_in);
}
/* Tumbling at the separation rate: B-dot. */
static void setup_cy_detumble(void)
{
    uint32_t k;
    setup_cy_first();
    for (k = 0u; k < 5u; ++k) {
        canned_cycle_in(k, &cy_in);
        (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out);
    }
    canned_cycle_in(5u, &cy_in);
}
/* ACQUIRE, 0.4 rad off the target: PD at its limit. */
static void setup_cy_acquire(void)
{
    fsw_vec3_t axis = fsw_vec3(FSW_C(0.0), FSW_C(0.6), FSW_C(0.8));
    fsw_quat_t dq = fsw_quat_from_axis_angle(&axis, FSW_C(0.4));
    fsw_quat_t q;
    cy_warmup();
    cy_st = cy_acq;
    q = fsw_quat_mul(&dq, &cy_acq_out.q_target_orb);
    cycle_tracking_in(cy_acq_k, &q, &cy_in);
}
/* FORMATION, tracking, between guidance boundaries. */
static void setup_cy_formation(void)
{
    cy_warmup();
    cy_st = cy_form;
    cycle_tracking_in(cy_form_k, &cy_form_q, &cy_in);
}
/* FORMATION, the cycle that crosses a guidance boundary (recomputes u, alpha). */
static void setup_cy_boundary(void)
{
    uint32_t k, k_b;
    fsw_quat_t q;
    cy_warmup();
    cy_st = cy_form;
    q = cy_form_q;
    k_b = ((cy_form_k / 100u) + 1u) * 100u;
    for (k = cy_form_k; k < k_b; ++k) {
        cycle_tracking_in(k, &q, &cy_in);
        (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out);
        q = cy_slew(&q, &cy_out.q_target_orb);
    }
    cycle_tracking_in(k_b, &q, &cy_in);
}
/* FORMATION, then a NaN field and relative state: the fallback paths. */
static void setup_cy_nan(void)
{
    setup_cy_formation();
    cy_in.mag_body_T.v[1] = (fsw_real_t)NAN;
    cy_in.rel_vel_m_s.v[0] = (fsw_real_t)NAN;
    cy_in.q_body_orb.w = (fsw_real_t)NAN;
}
/* FORMATION, nothing new arrived this cycle (hold and propagate). */
static void setup_cy_nothing_new(void)
{
    setup_cy_formation();
    cy_in.mag_new = false;
    cy_in.gnss_new = false;
    cy_in.rel_new = false;
    cy_in.att_new = false;
}
/* Attitude source EKF (config att_source = 1): the first cycle (the EKF seeds
 * on it), a steady cycle after CY_EKF_WARM tumbling cycles, and a NaN field. */
#define CY_EKF_WARM 30u
/* The EKF cycle with field model fm after CY_EKF_WARM tumbling cycles, stepped
 * on to cycle k_end and given that cycle's input. One warm state is kept (for
 * the last slot asked, recomputed when the slot changes: the rows of a slot are
 * adjacent): a cycle state is 7.3 kB and the image has 64 kB of RAM. */
static fsw_cycle_state_t cy_ekf_warm_st;
static uint32_t cy_ekf_warm_slot = 0xFFFFFFFFu;
/* real: sil/scenarios/real.toml's filter (15 states: a residual-dipole and an
 * aerodynamic disturbance state) with the onboard IGRF, and its guidance (the
 * drift observer with the authority from the orbit's energy, the box's
 * faces); its warm state is the third slot. */
static void cy_ekf_real_cfg(void)
{
    (void)fsw_cycle_config_set(&cy_cfg, "guid_mean_drift", FSW_C(2.0));
    (void)fsw_cycle_config_set(&cy_cfg, "guid_gain_learn", FSW_C(2.0));
    (void)fsw_cycle_config_set(&cy_cfg, "guid_area_end_m2", FSW_C(0.01));
    (void)fsw_cycle_config_set(&cy_cfg, "guid_area_side_m2", FSW_C(0.034));
    (void)fsw_cycle_config_set(&cy_cfg, "guid_area_side2_m2", FSW_C(0.034));
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_dist_model", (fsw_real_t)FSW_EKF_DIST_DIPOLE);
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_sigma0_tau_Nm", FSW_C(1e-2));
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_q_tau_Nm2_s", FSW_C(0.0));
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_dist2_model", (fsw_real_t)FSW_EKF_DIST_AERO);
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_sigma0_dist2", FSW_C(1e-6));
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_q_dist2", FSW_C(1e-18));
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_aero_cp_z_m", FSW_C(-0.01));
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_aero_by_area", FSW_C(1.0));
    (void)fsw_cycle_config_set(&cy_cfg, "rho_proxy", FSW_C(1.0));
}
static void cy_ekf_to_cfg(fsw_field_model_t fm, bool real, uint32_t k_end)
{
    uint32_t k;
    const uint32_t slot = real ? 2u : (uint32_t)fm;
    if (cy_ekf_warm_slot != slot) {
        (void)fsw_cycle_config_default(&cy_cfg, 1u);
        (void)fsw_cycle_config_set(&cy_cfg, "att_source", (fsw_real_t)FSW_ATT_SOURCE_EKF);
        (void)fsw_cycle_config_set(&cy_cfg, "guid_dT_s", CY_DT_GUID_S);
        (void)fsw_cycle_config_set(&cy_cfg, "field_model", (fsw_real_t)fm);
        if (real) {
            cy_ekf_real_cfg();
        }
        (void)fsw_cycle_init(&cy_st, &cy_cfg);
        for (k = 0u; k < CY_EKF_WARM; ++k) {
            canned_cycle_in(k, &cy_in);
            cy_in.att_new = false;
            (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out);
        }
        cy_ekf_warm_st = cy_st;
        cy_ekf_warm_slot = slot;
    }
    cy_st = cy_ekf_warm_st;
    for (k = CY_EKF_WARM; k < k_end; ++k) {
        canned_cycle_in(k, &cy_in);
        cy_in.att_new = false;
        (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out);
    }
    canned_cycle_in(k_end, &cy_in);
    cy_in.att_new = false;
}
static void cy_ekf_to(fsw_field_model_t fm, uint32_t k_end) { cy_ekf_to_cfg(fm, false, k_end); }
static void setup_cy_ekf_first(void)
{
    cy_init((uint8_t)FSW_ATT_SOURCE_EKF);
    canned_cycle_in(0u, &cy_in);
    cy_in.att_new = false;
}
static void setup_cy_ekf(void) { cy_ekf_to(FSW_FIELD_MODEL_DIPOLE, CY_EKF_WARM); }
static void setup_cy_ekf_nan(void)
{
    setup_cy_ekf();
    cy_in.mag_body_T.v[1] = (fsw_real_t)NAN;
}
/* The EKF with the onboard IGRF (field_model 1, degree 13, one synthesis per
 * 10 s): cycle 30, which starts the next interpolation segment (the worst
 * cycle: one synthesis), and cycle 31, inside the segment (the other nine
 * cycles of ten). */
static void setup_cy_igrf_synth(void) { cy_ekf_to(FSW_FIELD_MODEL_IGRF, CY_EKF_WARM); }
static void setup_cy_igrf_interp(void) { cy_ekf_to(FSW_FIELD_MODEL_IGRF, CY_EKF_WARM + 1u); }
/* The same two cycles with real.toml's configuration, and the two once-a-minute
 * cycles: at 55 s the guidance closes its bucket (the drift observer's update),
 * at 60 s the energy estimator closes its own in the cycle of a synthesis. */
static void setup_cy_real_synth(void) { cy_ekf_to_cfg(FSW_FIELD_MODEL_IGRF, true, CY_EKF_WARM); }
static void setup_cy_real_interp(void) { cy_ekf_to_cfg(FSW_FIELD_MODEL_IGRF, true, CY_EKF_WARM + 1u); }
static void setup_cy_real_gbucket(void) { cy_ekf_to_cfg(FSW_FIELD_MODEL_IGRF, true, 55u); }
static void setup_cy_real_ebucket(void) { cy_ekf_to_cfg(FSW_FIELD_MODEL_IGRF, true, 60u); }
/* real.toml's cycle in FORMATION: the EKF converged, law 1 and the guidance's allocation flying. The
 * bench closes the loop with a rigid body of the filter's own inertia (Euler's equations, gravity
 * gradient, the commanded dipole against the model field, 10 sub-steps a cycle), so the filter sees a
 * motion its model explains; the counts do not depend on how well (the branches are the converged
 * filter's: update accepted, no underweighting). The filter is seeded at the truth, its trial and
 * convergence counts and the mode manager's dwells shortened: counters only, the cost of a cycle does
 * not depend on them. */
#define CY_FORM_MAX 900u
static fsw_cycle_state_t cy_form_real_st;
static uint32_t cy_form_real_k = 0u;
/* Mission time of the plant's cycle 0. The rows at day 60 fly the same minutes past 2^32 ms, where the
 * cycles that cross a period divide a 33-bit mission time (fsw_time_period_index): a multiple of the
 * guidance's 300 s interval, so every row meets the same cycle of its minute. */
#define CY_DAY60_MS UINT64_C(5184000000)
static fsw_time_ms_t cy_t0_ms = 0u, cy_form_real_t0_ms = 0u;
/* The FORMATION rows' warm-up ends in the first cycle 31 s into a minute with the filter CONVERGED;
 * with cy_orbit set, once the guidance's drift observer has seen a period (mean_valid) and the energy
 * estimator gives the authority from a full window as well (the orbit rows: more than 5,400
 * cycles, the energy window alone being 5,400 s long). */
static bool cy_orbit = false, cy_form_real_orbit = false;
#define CY_ORBIT_MAX 9000u
#define CY_ORBIT_WINDOW_S FSW_C(5400.0) /* the energy window at its longest: 90 buckets, a period */
static fsw_quat_t cy_pl_q, cy_form_pl_q;
static fsw_vec3_t cy_pl_w, cy_form_pl_w;
/* The field the plant flies in is the onboard model's, tracked as the flight tracks it (one synthesis
 * per interval, interpolated: a synthesis every cycle would dominate the soft-float targets' setup):
 * the canned axial dipole is ~11 deg off it and would keep the filter on its trial. */
static fsw_igrf_state_t cy_pl_igrf;
static void cy_plant_field(uint32_t k)
{
    fsw_vec3_t b_eci;
    canned_sample(k, &smp);
    smp.t_ms += cy_t0_ms;
    if (fsw_igrf_track(&cy_pl_igrf, &smp.r_eci_m, &smp.v_eci_m_s, smp.t_ms, &b_eci) == FSW_OK) {
        smp.b_orb_T = fsw_quat_rotate(&smp.q_orb_eci, &b_eci);
    }
}
/* One cycle of the rigid body: explicit Euler over 10 sub-steps (the filter's process noise covers
 * the difference from its RK4), the dipole held over the period as the torquers hold it. */
static void cy_plant_step(uint32_t k, const fsw_vec3_t *m_Am2)
{
    const fsw_vec3_t J = cy_cfg.ekf.inertia_kg_m2;
    const fsw_real_t w0 = BENCH_W0_RAD_S, h = FSW_C(0.1);
    uint32_t i;
    int a;
    cy_plant_field(k);
    for (i = 0u; i < 10u; ++i) {
        const fsw_mat3_t A = fsw_quat_to_dcm(&cy_pl_q);
        const fsw_vec3_t c = fsw_vec3(A.m[0][2], A.m[1][2], A.m[2][2]);
        const fsw_vec3_t y = fsw_vec3(A.m[0][1], A.m[1][1], A.m[2][1]);
        const fsw_vec3_t b = fsw_mat3_mul_vec(&A, &smp.b_orb_T);
        const fsw_vec3_t jw = fsw_vec3(J.v[0] * cy_pl_w.v[0], J.v[1] * cy_pl_w.v[1], J.v[2] * cy_pl_w.v[2]);
        const fsw_vec3_t jc = fsw_vec3(J.v[0] * c.v[0], J.v[1] * c.v[1], J.v[2] * c.v[2]);
        const fsw_vec3_t gyro = fsw_vec3_cross(&cy_pl_w, &jw), gg = fsw_vec3_cross(&c, &jc);
        const fsw_vec3_t mb = fsw_vec3_cross(m_Am2, &b);
        fsw_vec3_t om;
        fsw_quat_t dq, qn;
        for (a = 0; a < 3; ++a) {
            om.v[a] = cy_pl_w.v[a] - w0 * y.v[a];
        }
        dq = fsw_quat_derivative(&cy_pl_q, &om);
        qn.x = cy_pl_q.x + h * dq.x;
        qn.y = cy_pl_q.y + h * dq.y;
        qn.z = cy_pl_q.z + h * dq.z;
        qn.w = cy_pl_q.w + h * dq.w;
        (void)fsw_quat_normalize(&qn, &cy_pl_q);
        for (a = 0; a < 3; ++a) {
            cy_pl_w.v[a] += h * (mb.v[a] - gyro.v[a] + FSW_C(3.0) * w0 * w0 * gg.v[a]) / J.v[a];
        }
    }
}
static void cy_plant_in(uint32_t k)
{
    canned_cycle_in(k, &cy_in);
    cy_in.t_ms += cy_t0_ms;
    cy_plant_field(k);
    cy_in.att_new = false;
    cy_in.mag_body_T = fsw_quat_rotate(&cy_pl_q, &smp.b_orb_T);
}
static void cy_form_real_warm(void)
{
    uint32_t k;
    fsw_vec3_t w;
    if (cy_form_real_k != 0u && cy_form_real_t0_ms == cy_t0_ms && cy_form_real_orbit == cy_orbit) {
        return;
    }
    cy_form_real_k = 0u;
    cy_form_real_t0_ms = cy_t0_ms;
    cy_form_real_orbit = cy_orbit;
    cy_ekf_to_cfg(FSW_FIELD_MODEL_IGRF, true, CY_EKF_WARM); /* configures cy_cfg (the warm state is not used) */
    cy_cfg.ekf.trial_updates = 5u;
    (void)fsw_cycle_config_set(&cy_cfg, "ekf_conv_updates", FSW_C(5.0));
    (void)fsw_cycle_config_set(&cy_cfg, "mode_rate_acq_enter_rad_s", FSW_C(0.05236));
    (void)fsw_cycle_config_set(&cy_cfg, "mode_rate_detumble_enter_rad_s", FSW_C(0.0785));
    (void)fsw_cycle_config_set(&cy_cfg, "mode_acq_dwell_s", FSW_C(5.0));
    (void)fsw_cycle_config_set(&cy_cfg, "mode_form_dwell_s", FSW_C(5.0));
    (void)fsw_cycle_init(&cy_st, &cy_cfg);
    (void)fsw_igrf_init(&cy_pl_igrf, &cy_cfg.igrf);
    cy_ekf_warm_slot = 0xFFFFFFFFu; /* cy_cfg was changed under the warm slot */
    canned_sample(0u, &smp);
    cy_pl_q = smp.q_body_orb;
    { /* at rest in the orbital frame: the absolute rate is the orbit's, w0 along its normal */
        const fsw_mat3_t A = fsw_quat_to_dcm(&cy_pl_q);
        cy_pl_w = fsw_vec3(BENCH_W0_RAD_S * A.m[0][1], BENCH_W0_RAD_S * A.m[1][1], BENCH_W0_RAD_S * A.m[2][1]);
    }
    for (k = 0u; k < (cy_orbit ? CY_ORBIT_MAX : CY_FORM_MAX); ++k) {
        cy_plant_in(k);
        (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out);
        if (k == 0u) {
            w = cy_pl_w;
            (void)fsw_ekf_seed(&cy_st.ekf, &cy_pl_q, &w, FSW_C(0.01), FSW_C(1e-3));
        }
        if (cy_out.mode == (uint8_t)FSW_MODE_FORMATION && cy_out.ekf_status == (uint8_t)FSW_EKF_CONVERGED &&
            (k + 1u) % 60u == 31u &&
            (!cy_orbit || (cy_st.guid.mean_valid && cy_st.guid.kf_init && cy_st.dragest.valid &&
                           cy_st.dragest.window_s >= CY_ORBIT_WINDOW_S))) {
            cy_plant_step(k, &cy_out.dipole_Am2);
            cy_form_real_st = cy_st;
            cy_form_pl_q = cy_pl_q;
            cy_form_pl_w = cy_pl_w;
            cy_form_real_k = k + 1u;
            break;
        }
        cy_plant_step(k, &cy_out.dipole_Am2);
    }
    if (cy_form_real_k == 0u) { /* the rows would count some other cycle: fail the run instead */
        port_puts(cy_orbit ? "bench: cycle.ekf.real.formation.orbit never reached the drift observer and the energy window\n"
                           : "bench: cycle.ekf.real.formation never reached FORMATION with the filter CONVERGED\n");
        port_exit(3);
    }
}
/* k_off cycles after the warm cycle (31 s into a minute: an interpolation cycle). */
static void cy_form_real_to(uint32_t k_off)
{
    uint32_t k;
    cy_form_real_warm();
    cy_st = cy_form_real_st;
    cy_pl_q = cy_form_pl_q;
    cy_pl_w = cy_form_pl_w;
    for (k = cy_form_real_k; k < cy_form_real_k + k_off; ++k) {
        cy_plant_in(k);
        (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out);
        cy_plant_step(k, &cy_out.dipole_Am2);
    }
    cy_plant_in(k);
}
/* Which warm-up (its mission-time offset, the orbit condition), then k_off cycles after it. */
static void cy_form_real_at(fsw_time_ms_t t0_ms, bool orbit, uint32_t k_off)
{
    cy_t0_ms = t0_ms;
    cy_orbit = orbit;
    cy_form_real_to(k_off);
}
static void setup_cy_real_form_interp(void) { cy_form_real_at(0u, false, 0u); }
static void setup_cy_real_form_synth(void) { cy_form_real_at(0u, false, 9u); }
static void setup_cy_real_form_gbucket(void) { cy_form_real_at(0u, false, 24u); }
static void setup_cy_real_form_ebucket(void) { cy_form_real_at(0u, false, 29u); }
static void setup_cy_real_late_interp(void) { cy_form_real_at(CY_DAY60_MS, false, 0u); }
static void setup_cy_real_late_synth(void) { cy_form_real_at(CY_DAY60_MS, false, 9u); }
static void setup_cy_real_late_gbucket(void) { cy_form_real_at(CY_DAY60_MS, false, 24u); }
static void setup_cy_real_late_ebucket(void) { cy_form_real_at(CY_DAY60_MS, false, 29u); }
#if defined(BENCH_ORBIT_ROWS)
static void setup_cy_real_orbit_interp(void) { cy_form_real_at(0u, true, 0u); }
static void setup_cy_real_orbit_synth(void) { cy_form_real_at(0u, true, 9u); }
static void setup_cy_real_orbit_gbucket(void) { cy_form_real_at(0u, true, 24u); }
static void setup_cy_real_orbit_ebucket(void) { cy_form_real_at(0u, true, 29u); }
#endif
static void run_cy(void) { (void)fsw_cycle_step(&cy_st, &cy_in, &cy_out); }
static void note_cy(void)
{
    port_puts(" mode ");
    port_put_int((int32_t)cy_out.mode);
    port_puts(" faults ");
    port_put_int((int32_t)cy_out.faults);
    port_puts(" ekf_status ");
    port_put_int((int32_t)cy_out.ekf_status);
    port_puts("\n");
}
/* The orbit rows warm up over more than 5,400 closed-loop cycles, about 10 minutes of QEMU's per-instruction
 * trace: their own M4F build (make timing-orbit, -DBENCH_ORBIT_ROWS), not every make timing's. */
#if defined(BENCH_ORBIT_ROWS)
#define CYCLE_ORBIT_ROWS \
    ROWN("cycle.ekf.real.formation.orbit", "fsw_cycle_step", "interp", setup_cy_real_orbit_interp, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation.orbit", "fsw_cycle_step", "synthesis", setup_cy_real_orbit_synth, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation.orbit", "fsw_cycle_step", "guidance-bucket", setup_cy_real_orbit_gbucket, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation.orbit", "fsw_cycle_step", "energy-bucket-synthesis", setup_cy_real_orbit_ebucket, run_cy, note_cy),
#else
#define CYCLE_ORBIT_ROWS
#endif
#define CYCLE_ROWS \
    ROWN("cycle", "fsw_cycle_step", "first", setup_cy_first, run_cy, note_cy), \
    ROWN("cycle", "fsw_cycle_step", "detumble", setup_cy_detumble, run_cy, note_cy), \
    ROWN("cycle", "fsw_cycle_step", "acquire-saturated", setup_cy_acquire, run_cy, note_cy), \
    ROWN("cycle", "fsw_cycle_step", "formation", setup_cy_formation, run_cy, note_cy), \
    ROWN("cycle", "fsw_cycle_step", "formation-boundary", setup_cy_boundary, run_cy, note_cy), \
    ROWN("cycle", "fsw_cycle_step", "nan", setup_cy_nan, run_cy, note_cy), \
    ROWN("cycle", "fsw_cycle_step", "nothing-new", setup_cy_nothing_new, run_cy, note_cy), \
    ROWN("cycle.ekf", "fsw_cycle_step", "first", setup_cy_ekf_first, run_cy, note_cy), \
    ROWN("cycle.ekf", "fsw_cycle_step", "nominal", setup_cy_ekf, run_cy, note_cy), \
    ROWN("cycle.ekf", "fsw_cycle_step", "nan", setup_cy_ekf_nan, run_cy, note_cy), \
    ROWN("cycle.ekf.igrf", "fsw_cycle_step", "synthesis", setup_cy_igrf_synth, run_cy, note_cy), \
    ROWN("cycle.ekf.igrf", "fsw_cycle_step", "interp", setup_cy_igrf_interp, run_cy, note_cy), \
    ROWN("cycle.ekf.real", "fsw_cycle_step", "synthesis", setup_cy_real_synth, run_cy, note_cy), \
    ROWN("cycle.ekf.real", "fsw_cycle_step", "interp", setup_cy_real_interp, run_cy, note_cy), \
    ROWN("cycle.ekf.real", "fsw_cycle_step", "guidance-bucket", setup_cy_real_gbucket, run_cy, note_cy), \
    ROWN("cycle.ekf.real", "fsw_cycle_step", "energy-bucket-synthesis", setup_cy_real_ebucket, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation", "fsw_cycle_step", "interp", setup_cy_real_form_interp, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation", "fsw_cycle_step", "synthesis", setup_cy_real_form_synth, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation", "fsw_cycle_step", "guidance-bucket", setup_cy_real_form_gbucket, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation", "fsw_cycle_step", "energy-bucket-synthesis", setup_cy_real_form_ebucket, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation.day60", "fsw_cycle_step", "interp", setup_cy_real_late_interp, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation.day60", "fsw_cycle_step", "synthesis", setup_cy_real_late_synth, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation.day60", "fsw_cycle_step", "guidance-bucket", setup_cy_real_late_gbucket, run_cy, note_cy), \
    ROWN("cycle.ekf.real.formation.day60", "fsw_cycle_step", "energy-bucket-synthesis", setup_cy_real_late_ebucket, run_cy, note_cy), \
    CYCLE_ORBIT_ROWS
#else
#define CYCLE_ROWS
#endif

/* ---- drag authority from the orbital energy (guidance gain_learn = 2) ---- */
#if FSW_HAVE_DRAGEST
#include "fsw_dragest.h"
static fsw_dragest_config_t de_cfg;
static fsw_dragest_state_t de_st;
static fsw_dragest_in_t de_in;
static fsw_dragest_out_t de_out;
/* A 340 km circular orbit at 51.6 deg, a GNSS fix at t_ms (no dynamics needed: only the step's path
 * is counted, and a constant energy gives k at k_min, a clamp like any other). */
static void de_input(uint32_t t_ms)
{
    const fsw_real_t r_m = FSW_C(6.711e6), v_m_s = FSW_C(7706.6), w_rad_s = BENCH_W0_RAD_S;
    const fsw_real_t ci = FSW_C(0.6217), si = FSW_C(0.7833);
    const fsw_real_t u = w_rad_s * (FSW_C(0.001) * (fsw_real_t)t_ms);
    const fsw_real_t cu = fsw_cos(u), su = fsw_sin(u);
    de_in.t_ms = t_ms;
    de_in.fix_new = true;
    de_in.r_eci_m = fsw_vec3(r_m * cu, r_m * su * ci, r_m * su * si);
    de_in.v_eci_m_s = fsw_vec3(-v_m_s * su, v_m_s * cu * ci, v_m_s * cu * si);
    de_in.att_valid = true;
    de_in.alpha_rad = FSW_C(0.6);
    /* the longest period the step accepts: 127 buckets of the 128-bucket ring in the window */
    de_in.period_s = FSW_C(7680.0);
}
/* 1 s fixes up to t_end_ms (excluded), the counted step's fix at t_end_ms. */
static void de_run_up_to(uint32_t t_end_ms)
{
    uint32_t t;
    (void)fsw_dragest_config_default(&de_cfg);
    (void)fsw_dragest_init(&de_st, &de_cfg);
    for (t = 0u; t < t_end_ms; t += 1000u) {
        de_input(t);
        (void)fsw_dragest_step(&de_st, &de_in, &de_out);
    }
    de_input(t_end_ms);
}
/* A fix inside a bucket: its energy and power join the bucket's sums (59 of every 60 cycles). */
static void setup_de_fix(void) { de_run_up_to(129u * FSW_DRAGEST_BUCKET_MS + 30000u); }
/* The fix that closes a bucket with the ring full: push, the window search over 127 buckets, k. */
static void setup_de_bucket(void) { de_run_up_to(130u * FSW_DRAGEST_BUCKET_MS); }
/* A refused (non-finite) fix: the window restarts. */
static void setup_de_nan(void)
{
    setup_de_fix();
    de_in.v_eci_m_s.v[1] = (fsw_real_t)NAN;
}
static void run_de(void) { (void)fsw_dragest_step(&de_st, &de_in, &de_out); }
#define DRAGEST_ROWS \
    ROW("dragest", "fsw_dragest_step", "fix", setup_de_fix, run_de), \
    ROW("dragest", "fsw_dragest_step", "bucket", setup_de_bucket, run_de), \
    ROW("dragest", "fsw_dragest_step", "nan", setup_de_nan, run_de),
#else
#define DRAGEST_ROWS
#endif

/* ---- the node: CAN frames in, one cycle per tick, reply frames out ---- */
#if FSW_HAVE_NODE && FSW_HAVE_CODEC && FSW_HAVE_CYCLE
#include "fsw_node.h"
static canned_sink_t nd_sink;
static fsw_node_t nd;
static fsw_cycle_config_t nd_cfg;
static fsw_can_frame_t nd_frames[8], nd_frame;
static uint32_t nd_n_frames;

static void nd_frames_for(uint32_t k)
{
    nd_n_frames = canned_frames(k, 1u, nd_frames);
}
static void nd_init(void)
{
    fsw_can_port_t port;
    canned_sink_port(&nd_sink, &port);
    (void)fsw_cycle_config_default(&nd_cfg, 1u);
    (void)fsw_cycle_config_set(&nd_cfg, "att_source", FSW_C(0.0));
    (void)fsw_node_init(&nd, 1u, FSW_NODE_LOCKSTEP, &nd_cfg, &port);
}
/* Node running for 5 ticks; the sensor frames of tick 5 handled except the last. */
static void nd_warm(uint32_t n_sensor)
{
    uint32_t k, i;
    nd_init();
    for (k = 1u; k <= 5u; ++k) {
        nd_frames_for(k);
        for (i = 0u; i < nd_n_frames; ++i) {
            (void)fsw_node_handle(&nd, &nd_frames[i]);
        }
    }
    nd_frames_for(6u);
    for (i = 0u; i < n_sensor; ++i) {
        (void)fsw_node_handle(&nd, &nd_frames[i]);
    }
}
static void setup_nd_sensor(void)
{
    nd_warm(6u);
    nd_frame = nd_frames[6];
}
static void setup_nd_mag(void)
{
    nd_warm(0u);
    nd_frame = nd_frames[0];
}
/* Our identifier with dlc 5: dropped and counted. */
static void setup_nd_bad_length(void)
{
    setup_nd_mag();
    nd_frame.dlc = 5u;
}
/* A MAG value outside its signal's range (raw 0x8000 on b_x): dropped. */
static void setup_nd_bad_range(void)
{
    setup_nd_mag();
    nd_frame.data[0] = 0x00u;
    nd_frame.data[1] = 0x80u;
}
static void setup_nd_foreign(void)
{
    setup_nd_mag();
    nd_frame.id = 0x123u;
    nd_frame.flags = 0u;
}
/* The first tick after init (every sensor frame of it handled). */
static void setup_nd_tick_first(void)
{
    uint32_t i;
    nd_init();
    nd_frames_for(1u);
    for (i = 0u; i + 1u < nd_n_frames; ++i) {
        (void)fsw_node_handle(&nd, &nd_frames[i]);
    }
    nd_frame = nd_frames[nd_n_frames - 1u];
}
static void setup_nd_tick(void)
{
    nd_warm(7u);
    nd_frame = nd_frames[7];
}
/* A tick whose sensor frames never came: missing-sensor path, cycle on held values. */
static void setup_nd_tick_missing(void)
{
    nd_warm(0u);
    nd_frame = nd_frames[7];
}
static void run_nd(void)
{
    nd_sink.n = 0u;
    (void)fsw_node_handle(&nd, &nd_frame);
}
#define NODE_ROWS \
    ROW("node.frame", "fsw_node_handle", "att-rate", setup_nd_sensor, run_nd), \
    ROW("node.frame", "fsw_node_handle", "mag", setup_nd_mag, run_nd), \
    ROW("node.frame", "fsw_node_handle", "bad-length", setup_nd_bad_length, run_nd), \
    ROW("node.frame", "fsw_node_handle", "bad-range", setup_nd_bad_range, run_nd), \
    ROW("node.frame", "fsw_node_handle", "foreign", setup_nd_foreign, run_nd), \
    ROW("node.tick", "fsw_node_handle", "first", setup_nd_tick_first, run_nd), \
    ROW("node.tick", "fsw_node_handle", "tick", setup_nd_tick, run_nd), \
    ROW("node.tick", "fsw_node_handle", "tick-no-sensors", setup_nd_tick_missing, run_nd),
#else
#define NODE_ROWS
#endif

const bench_case_t bench_cases[] = {
    /* harness overhead: the markers and an empty run(), included in every row */
    ROW("null", "", "harness", setup_none, run_null),

    ROW("math.quat_to_dcm", "fsw_quat_to_dcm", "nominal", setup_math_nominal, run_quat_to_dcm),
    ROW("math.quat_to_dcm", "fsw_quat_to_dcm", "nan", setup_math_nan, run_quat_to_dcm),
    ROW("math.dcm_to_quat", "fsw_dcm_to_quat", "nominal", setup_math_nominal, run_dcm_to_quat),
    ROW("math.dcm_to_quat", "fsw_dcm_to_quat", "large-angle", setup_math_large_angle, run_dcm_to_quat),
    ROW("math.dcm_to_quat", "fsw_dcm_to_quat", "nan", setup_math_nan, run_dcm_to_quat),
    ROW("math.quat_mul", "fsw_quat_mul", "nominal", setup_math_nominal, run_quat_mul),
    ROW("math.quat_normalize", "fsw_quat_normalize", "nominal", setup_math_nominal, run_quat_normalize),
    ROW("math.quat_normalize", "fsw_quat_normalize", "nan", setup_math_nan, run_quat_normalize),
    ROW("math.vec3_normalize", "fsw_vec3_normalize", "nominal", setup_math_nominal, run_vec3_normalize),
    ROW("math.vec3_normalize", "fsw_vec3_normalize", "nan", setup_math_nan, run_vec3_normalize),
    ROW("math.quat_rotate", "fsw_quat_rotate", "nominal", setup_math_nominal, run_quat_rotate),
    ROW("math.axis_angle", "fsw_quat_from_axis_angle", "nominal", setup_math_nominal, run_axis_angle),
    ROW("math.axis_angle", "fsw_quat_from_axis_angle", "large-angle", setup_math_large_angle, run_axis_angle),
    ROW("math.angle_between", "fsw_quat_angle_between", "nominal", setup_math_nominal, run_angle_between),
    ROW("math.saturate_axis", "fsw_vec3_saturate_axis", "nominal", setup_math_nominal, run_saturate_axis),
    ROW("math.saturate_axis", "fsw_vec3_saturate_axis", "saturated", setup_math_large_angle, run_saturate_axis),

    MAGFILTER_ROWS
    BDOT_ROWS
    PD_ROWS
    ORBIT_ROWS
    DENSITY_ROWS
    FIELD_ROWS
    IGRF_ROWS
    GUIDANCE_ROWS
    DRAGEST_ROWS
    MODES_ROWS
    EKF_ROWS
    CODEC_ROWS
    CYCLE_ROWS
    NODE_ROWS
};

const uint32_t bench_n_cases = (uint32_t)(sizeof bench_cases / sizeof bench_cases[0]);
