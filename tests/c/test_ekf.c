/* Magnetometer-only EKF: prediction against closed forms, the covariance
 * propagation against a finite-difference Jacobian of the filter's own state
 * propagation, convergence from an unknown attitude on a simulated orbit,
 * covariance health over long random runs, and input/outlier/divergence
 * handling. The truth simulator below is the test's own, in double: circular
 * orbit in closed form, the tilted dipole in spherical components, rigid body
 * with gravity gradient, control and disturbance torques by RK4 at 0.1 s. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "fsw_ekf.h"
#include "fsw_field.h"
#include "fsw_test.h"
#include "fsw_orbit.h"
#include "fsw_math.h"

#define PI 3.14159265358979323846
#define MU FSW_MU_EARTH_M3_S2_VALUE
#define WE 7.2921150e-5
#define DEG (PI / 180.0)

#ifdef FSW_REAL_DOUBLE
#define IS_DOUBLE 1
#else
#define IS_DOUBLE 0
#endif

/* ------------------------------------------------------------ utilities */

static uint64_t rng_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ULL;
}

static double urand(uint64_t *s)
{
    return ((double)(rng_next(s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

static double nrand(uint64_t *s)
{
    const double u1 = urand(s), u2 = urand(s);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * PI * u2);
}

/* quaternion (x, y, z, w), Shuster product (the DCM: test_dcm_d of fsw_test.h) */
static void dq_mul(const double p[4], const double q[4], double r[4])
{
    r[0] = p[3] * q[0] + q[3] * p[0] - (p[1] * q[2] - p[2] * q[1]);
    r[1] = p[3] * q[1] + q[3] * p[1] - (p[2] * q[0] - p[0] * q[2]);
    r[2] = p[3] * q[2] + q[3] * p[2] - (p[0] * q[1] - p[1] * q[0]);
    r[3] = p[3] * q[3] - (p[0] * q[0] + p[1] * q[1] + p[2] * q[2]);
}

static void dq_normalize(double q[4])
{
    const double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    int i;
    for (i = 0; i < 4; ++i) {
        q[i] /= n;
    }
}

static void mv(const double A[3][3], const double v[3], double r[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        r[i] = A[i][0] * v[0] + A[i][1] * v[1] + A[i][2] * v[2];
    }
}

static void cross(const double a[3], const double b[3], double r[3])
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

static double norm3(const double a[3])
{
    return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

static fsw_vec3_t fv(const double x[3])
{
    return fsw_vec3((fsw_real_t)x[0], (fsw_real_t)x[1], (fsw_real_t)x[2]);
}

static fsw_quat_t fq(const double q[4])
{
    fsw_quat_t r;
    r.x = (fsw_real_t)q[0];
    r.y = (fsw_real_t)q[1];
    r.z = (fsw_real_t)q[2];
    r.w = (fsw_real_t)q[3];
    return r;
}

/* Error angles of the estimate, body axes, with q_true = dq(e) (x) q_est:
 * e = 2 vec(q_true (x) q_est^-1) (sign-fixed). */
static void att_error(const double qt[4], const fsw_quat_t *qe, double e[3])
{
    const double qi[4] = {-(double)qe->x, -(double)qe->y, -(double)qe->z, (double)qe->w};
    double d[4];
    int i;
    dq_mul(qt, qi, d);
    if (d[3] < 0.0) {
        for (i = 0; i < 4; ++i) {
            d[i] = -d[i];
        }
    }
    for (i = 0; i < 3; ++i) {
        e[i] = 2.0 * d[i];
    }
}

/* Angle of q_true (x) q_est^-1 by atan2, not acos of the dot product: a
 * float quaternion's norm is 1 only to 6e-8, which acos turns into a false
 * 7e-4 rad. */
static double att_error_angle(const double qt[4], const fsw_quat_t *qe)
{
    const double qi[4] = {-(double)qe->x, -(double)qe->y, -(double)qe->z, (double)qe->w};
    double d[4];
    dq_mul(qt, qi, d);
    return 2.0 * atan2(sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), fabs(d[3]));
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double percentile(double *v, size_t n, double p)
{
    size_t k;
    qsort(v, n, sizeof v[0], cmp_double);
    k = (size_t)(p * (double)(n - 1) + 0.5);
    return v[k];
}

/* --------------------------------------------------------- truth model */

typedef struct {
    double a, inc, raan, u0, n;  /* circular orbit */
    double theta0;               /* Earth rotation angle at t = 0 */
    double J[3];
    double q[4];                 /* q_body_orb */
    double w[3];                 /* absolute body rate */
    double tau_const[3];         /* disturbance torque, body, N m */
    double m_res[3];             /* residual dipole, body, A m^2: torque m_res x B */
    double aero_c[3];            /* F_drag r_cp, body, N m: torque x_flow x aero_c, x_flow = A e1 */
    double aero_face[3];         /* a box's faces across each body axis, m^2: aero_c is then the torque at */
    double aero_area_ref;        /* this projected area, and scales with A_x |f_x| + A_y |f_y| + A_z |f_z| */
    double tau_sigma;            /* white part, held per control period */
    double tau_hold[3];
    double bias[3];              /* magnetometer bias, T */
    double bias_rw;              /* T / sqrt(s) */
    double mag_sigma;            /* T */
    double t;
    uint64_t rng;
} truth_t;

static void truth_orbit(const truth_t *tr, double t, double r[3], double v[3], double A_oi[3][3])
{
    const double u = tr->u0 + tr->n * t;
    const double P[3] = {cos(tr->raan), sin(tr->raan), 0.0};
    const double Q[3] = {-sin(tr->raan) * cos(tr->inc), cos(tr->raan) * cos(tr->inc), sin(tr->inc)};
    double h[3], x[3], y[3], z[3], rn, hn;
    int k;
    for (k = 0; k < 3; ++k) {
        r[k] = tr->a * (cos(u) * P[k] + sin(u) * Q[k]);
        v[k] = tr->a * tr->n * (-sin(u) * P[k] + cos(u) * Q[k]);
    }
    rn = norm3(r);
    cross(r, v, h);
    hn = norm3(h);
    for (k = 0; k < 3; ++k) {
        z[k] = r[k] / rn;
        y[k] = h[k] / hn;
    }
    cross(y, z, x);
    for (k = 0; k < 3; ++k) {
        A_oi[0][k] = x[k];
        A_oi[1][k] = y[k];
        A_oi[2][k] = z[k];
    }
}

/* Tilted dipole from the spherical components of the degree-1 potential
 * (independent of the flight code's Cartesian form), orbital axes, tesla. */
static void truth_field_orb(const truth_t *tr, double t, double b_orb[3])
{
    const double g10 = -29350.0, g11 = -1410.3, h11 = 4545.5, a = 6371.2e3;
    const double th_e = tr->theta0 + WE * t, ce = cos(th_e), se = sin(th_e);
    double r[3], v[3], A[3][3], x[3], rr, th, ph, f, br, bt, bp, be[3], bi[3];
    truth_orbit(tr, t, r, v, A);
    x[0] = ce * r[0] + se * r[1];
    x[1] = -se * r[0] + ce * r[1];
    x[2] = r[2];
    rr = norm3(x);
    th = acos(x[2] / rr);
    ph = atan2(x[1], x[0]);
    f = pow(a / rr, 3.0);
    br = 2.0 * f * (g10 * cos(th) + (g11 * cos(ph) + h11 * sin(ph)) * sin(th));
    bt = f * (g10 * sin(th) - (g11 * cos(ph) + h11 * sin(ph)) * cos(th));
    bp = f * (g11 * sin(ph) - h11 * cos(ph));
    be[0] = br * sin(th) * cos(ph) + bt * cos(th) * cos(ph) - bp * sin(ph);
    be[1] = br * sin(th) * sin(ph) + bt * cos(th) * sin(ph) + bp * cos(ph);
    be[2] = br * cos(th) - bt * sin(th);
    bi[0] = 1e-9 * (ce * be[0] - se * be[1]);
    bi[1] = 1e-9 * (se * be[0] + ce * be[1]);
    bi[2] = 1e-9 * be[2];
    mv(A, bi, b_orb);
}

static void truth_deriv(const truth_t *tr, const double q[4], const double w[3], const double m[3],
                        const double b_orb[3], double dq[4], double dw[3])
{
    double A[3][3], c[3], jc[3], jw[3], om[3], b[3], t1[3], t2[3], t3[3], mt[3], xf[3], ta[3];
    int i;
    test_dcm_d(q, A);
    for (i = 0; i < 3; ++i) {
        c[i] = A[i][2];
        om[i] = w[i] - tr->n * A[i][1];
        jc[i] = tr->J[i] * c[i];
        jw[i] = tr->J[i] * w[i];
    }
    /* (10) with the paper's W: qdot = 1/2 (q0 Om + q x Om), q0dot = -1/2 q.Om */
    dq[0] = 0.5 * (q[3] * om[0] + (q[1] * om[2] - q[2] * om[1]));
    dq[1] = 0.5 * (q[3] * om[1] + (q[2] * om[0] - q[0] * om[2]));
    dq[2] = 0.5 * (q[3] * om[2] + (q[0] * om[1] - q[1] * om[0]));
    dq[3] = -0.5 * (q[0] * om[0] + q[1] * om[1] + q[2] * om[2]);
    mv(A, b_orb, b);
    for (i = 0; i < 3; ++i) {
        mt[i] = m[i] + tr->m_res[i];
        xf[i] = A[i][0];
    }
    cross(mt, b, t1);
    cross(c, jc, t2);
    cross(w, jw, t3);
    cross(xf, tr->aero_c, ta);
    if (tr->aero_area_ref > 0.0) {
        const double sc = (tr->aero_face[0] * fabs(xf[0]) + tr->aero_face[1] * fabs(xf[1]) +
                           tr->aero_face[2] * fabs(xf[2])) / tr->aero_area_ref;
        for (i = 0; i < 3; ++i) {
            ta[i] *= sc;
        }
    }
    for (i = 0; i < 3; ++i) {
        dw[i] = (t1[i] + 3.0 * tr->n * tr->n * t2[i] + tr->tau_const[i] + tr->tau_hold[i] + ta[i] - t3[i]) / tr->J[i];
    }
}

/* Advance dt with dipole m (held), RK4 at <= 0.1 s; the field is evaluated
 * at each sub-step's start and middle. */
static void truth_step(truth_t *tr, const double m[3], double dt)
{
    const int nsub = (int)ceil(dt / 0.1 - 1e-9);
    const double h = dt / nsub;
    int k, i;
    for (i = 0; i < 3; ++i) {
        tr->tau_hold[i] = tr->tau_sigma * nrand(&tr->rng);
    }
    for (k = 0; k < nsub; ++k) {
        double b0[3], b1[3], b2[3], k1q[4], k2q[4], k3q[4], k4q[4], k1w[3], k2w[3], k3w[3], k4w[3], qt[4], wt[3];
        truth_field_orb(tr, tr->t, b0);
        truth_field_orb(tr, tr->t + 0.5 * h, b1);
        truth_field_orb(tr, tr->t + h, b2);
        truth_deriv(tr, tr->q, tr->w, m, b0, k1q, k1w);
        for (i = 0; i < 4; ++i) qt[i] = tr->q[i] + 0.5 * h * k1q[i];
        for (i = 0; i < 3; ++i) wt[i] = tr->w[i] + 0.5 * h * k1w[i];
        truth_deriv(tr, qt, wt, m, b1, k2q, k2w);
        for (i = 0; i < 4; ++i) qt[i] = tr->q[i] + 0.5 * h * k2q[i];
        for (i = 0; i < 3; ++i) wt[i] = tr->w[i] + 0.5 * h * k2w[i];
        truth_deriv(tr, qt, wt, m, b1, k3q, k3w);
        for (i = 0; i < 4; ++i) qt[i] = tr->q[i] + h * k3q[i];
        for (i = 0; i < 3; ++i) wt[i] = tr->w[i] + h * k3w[i];
        truth_deriv(tr, qt, wt, m, b2, k4q, k4w);
        for (i = 0; i < 4; ++i) tr->q[i] += h / 6.0 * (k1q[i] + 2.0 * (k2q[i] + k3q[i]) + k4q[i]);
        for (i = 0; i < 3; ++i) tr->w[i] += h / 6.0 * (k1w[i] + 2.0 * (k2w[i] + k3w[i]) + k4w[i]);
        dq_normalize(tr->q);
        tr->t += h;
    }
    for (i = 0; i < 3; ++i) {
        tr->bias[i] += tr->bias_rw * sqrt(dt) * nrand(&tr->rng);
    }
}

/* Magnetometer reading now (torquers off): A b_orb + bias + noise. */
static void truth_mag(truth_t *tr, double b_meas[3], double b_true_body[3])
{
    double A[3][3], bo[3];
    int i;
    truth_field_orb(tr, tr->t, bo);
    test_dcm_d(tr->q, A);
    mv(A, bo, b_true_body);
    for (i = 0; i < 3; ++i) {
        b_meas[i] = b_true_body[i] + tr->bias[i] + tr->mag_sigma * nrand(&tr->rng);
    }
}

static void random_quat(uint64_t *s, double q[4])
{
    int i;
    for (i = 0; i < 4; ++i) {
        q[i] = nrand(s);
    }
    dq_normalize(q);
}

/* The paper's pair: 340 km, ISS inclination, J of Table 1, 300 nT noise. */
static void truth_default(truth_t *tr, uint64_t seed)
{
    int i;
    memset(tr, 0, sizeof *tr);
    tr->rng = seed * 0x9E3779B97F4A7C15ULL + 1u;
    tr->a = 6378137.0 + 340e3;
    tr->inc = 51.6 * DEG;
    tr->raan = 2.0 * PI * urand(&tr->rng);
    tr->u0 = 2.0 * PI * urand(&tr->rng);
    tr->theta0 = 2.0 * PI * urand(&tr->rng);
    tr->n = sqrt(MU / (tr->a * tr->a * tr->a));
    tr->J[0] = 1.2e-2;
    tr->J[1] = 1.1e-2;
    tr->J[2] = 0.5e-2;
    random_quat(&tr->rng, tr->q);
    for (i = 0; i < 3; ++i) {
        tr->bias[i] = 500e-9 * nrand(&tr->rng);
    }
    tr->bias_rw = 1e-9;
    tr->mag_sigma = 300e-9;
}

/* Frame and model field of the flight side, from the (float) GNSS state. */
static void flight_inputs(const truth_t *tr, const fsw_field_config_t *fc, fsw_orbit_frame_t *fr, fsw_vec3_t *b_orb)
{
    double r[3], v[3], A[3][3];
    fsw_vec3_t rv, vv;
    truth_orbit(tr, tr->t, r, v, A);
    rv = fv(r);
    vv = fv(v);
    assert_int_equal(fsw_orbit_frame(&rv, &vv, fr), FSW_OK);
    assert_int_equal(fsw_field_orb(fc, fr, (fsw_time_ms_t)llround(tr->t * 1000.0), b_orb), FSW_OK);
}

static void field_cfg_for(const truth_t *tr, fsw_field_config_t *fc)
{
    assert_int_equal(fsw_field_config_default(fc), FSW_OK);
    fc->earth_rot_angle0_rad = (fsw_real_t)tr->theta0;
}

/* EKF run statistics */
typedef struct {
    int conv_cycle;           /* first cycle with status CONVERGED, -1 never */
    double err_p50_deg, err_p95_deg, err_max_deg;
    double rate_err_p95_deg_s;
    double frac_in_3sigma;    /* per-axis error within 3 sigma, after convergence */
    double nees_axis;         /* mean of (e_i / sigma_i)^2 over axes and cycles: 1 if consistent */
    double err_at_conv_deg;   /* error when CONVERGED was first declared */
    double err_max_after_conv_deg; /* worst error from the first CONVERGED on */
    double err_max_converged_deg;  /* worst error while the status says CONVERGED */
    double conv_fraction;     /* fraction of the cycles after the first CONVERGED spent CONVERGED */
    double late_err_p50_deg;  /* median error over the second half of the run, whatever the status */
    double late_sig_p50_deg;  /* median sigma_att_max over the same cycles */
    double late_in3;          /* per-axis 3-sigma fraction over the same cycles */
    int late_false_conv;      /* cycles CONVERGED with an error beyond 9 deg (second half) */
    double bias_err_nT;       /* at the end */
    double tau_err_rel;       /* |tau_est - tau| / |tau| at the end (0 if tau = 0) */
    double dist_err_rel[2];   /* the same for each disturbance state against the truth of its model */
    uint32_t resets, switches, outliers;
    uint32_t sign_resets;     /* of resets: by the drag-sign test */
    int final_status;
} run_stats_t;

/* Test-side controllers (on the truth: they exercise the filter's control
 * torque model and put the body in the motions the flight loop will). */
enum { CTRL_OFF = 0, CTRL_BDOT = 1, CTRL_PD = 2, CTRL_BDOT_THEN_PD = 3, CTRL_RANDOM = 4 };
typedef struct {
    int mode;
    double t_switch_s;   /* CTRL_BDOT_THEN_PD */
    double k_bdot;       /* A m^2 per T/s */
    double k_w, k_a;     /* (12) gains */
    double m_max;
    double b_prev[3];
    int have_prev;
} ctrl_t;

static void ctrl_init(ctrl_t *c, int mode)
{
    memset(c, 0, sizeof *c);
    c->mode = mode;
    c->t_switch_s = 3000.0;
    c->k_bdot = 3e5;
    c->k_w = 2e5;
    c->k_a = 1e2;
    c->m_max = 0.3;
}

static void ctrl_dipole(ctrl_t *c, truth_t *tr, const double b_meas[3], double m[3])
{
    int i, mode = c->mode;
    double peak = 0.0;
    m[0] = m[1] = m[2] = 0.0;
    if (mode == CTRL_BDOT_THEN_PD) {
        mode = (tr->t < c->t_switch_s) ? CTRL_BDOT : CTRL_PD;
    }
    if (mode == CTRL_BDOT) {
        if (c->have_prev) {
            for (i = 0; i < 3; ++i) {
                m[i] = -c->k_bdot * (b_meas[i] - c->b_prev[i]);
            }
        }
    } else if (mode == CTRL_PD) {
        /* (12) towards the Lagrange target (x_t = y_orb, z_t = z_orb) on the
         * true attitude and the measured field */
        static const double At[3][3] = {{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}};
        double A[3][3], Abt[3][3], om[3], S[3], t1[3], t2[3];
        int j, k;
        test_dcm_d(tr->q, A);
        for (i = 0; i < 3; ++i) {
            om[i] = tr->w[i] - tr->n * A[i][1];
            for (j = 0; j < 3; ++j) {
                Abt[i][j] = 0.0;
                for (k = 0; k < 3; ++k) {
                    Abt[i][j] += A[i][k] * At[j][k];
                }
            }
        }
        S[0] = Abt[1][2] - Abt[2][1];
        S[1] = Abt[2][0] - Abt[0][2];
        S[2] = Abt[0][1] - Abt[1][0];
        cross(b_meas, om, t1);
        cross(b_meas, S, t2);
        for (i = 0; i < 3; ++i) {
            m[i] = -c->k_w * t1[i] - c->k_a * t2[i];
        }
    } else if (mode == CTRL_RANDOM) {
        for (i = 0; i < 3; ++i) {
            m[i] = c->m_max * (2.0 * urand(&tr->rng) - 1.0);
        }
    }
    for (i = 0; i < 3; ++i) {
        c->b_prev[i] = b_meas[i];
        peak = fabs(m[i]) > peak ? fabs(m[i]) : peak;
    }
    c->have_prev = 1;
    if (peak > c->m_max) {
        for (i = 0; i < 3; ++i) {
            m[i] *= c->m_max / peak;
        }
    }
}

/* Runs the truth and the EKF for `cycles` 1 s periods with dipole commands
 * from `ctrl` (NULL: torquers off). Statistics after `settle` cycles
 * past the first CONVERGED. */
static void run_ekf(truth_t *tr, const fsw_ekf_config_t *cfg, int cycles, int settle, ctrl_t *ctrl,
                    run_stats_t *rs)
{
    fsw_ekf_state_t *s = malloc(sizeof *s);
    fsw_field_config_t fc;
    double *errs = malloc(sizeof(double) * (size_t)cycles);
    double *rerrs = malloc(sizeof(double) * (size_t)cycles);
    double *lerr = malloc(sizeof(double) * (size_t)cycles), *lsig = malloc(sizeof(double) * (size_t)cycles);
    size_t nl = 0, nl_in = 0;
    size_t ne = 0, n_in = 0, n_ax = 0, n_conv = 0;
    double nees = 0.0;
    int k;
    assert_non_null(s);
    field_cfg_for(tr, &fc);
    assert_int_equal(fsw_ekf_init(s, cfg), FSW_OK);
    memset(rs, 0, sizeof *rs);
    rs->conv_cycle = -1;
    for (k = 0; k < cycles; ++k) {
        double bm[3], bt[3], m[3] = {0.0, 0.0, 0.0};
        fsw_vec3_t bmv, bo, mvv;
        fsw_orbit_frame_t fr;
        fsw_ekf_out_t out;
        uint32_t faults = 0;
        truth_mag(tr, bm, bt);
        flight_inputs(tr, &fc, &fr, &bo);
        bmv = fv(bm);
        (void)fsw_ekf_update(s, &bmv, &bo, &faults);
        (void)fsw_ekf_get(s, &out);
        if (out.status == FSW_EKF_CONVERGED && rs->conv_cycle < 0) {
            rs->conv_cycle = k;
            rs->err_at_conv_deg = att_error_angle(tr->q, &out.q_body_orb) / DEG;
            rs->err_max_after_conv_deg = 0.0;
        }
        if (k >= cycles / 2 && s->seeded) {
            double e3[3];
            int i;
            lerr[nl] = att_error_angle(tr->q, &out.q_body_orb) / DEG;
            lsig[nl] = (double)out.sigma_att_max_rad / DEG;
            att_error(tr->q, &out.q_body_orb, e3);
            for (i = 0; i < 3; ++i) {
                nl_in += fabs(e3[i]) <= 3.0 * (double)out.sigma_att_rad.v[i];
            }
            rs->late_false_conv += (out.status == FSW_EKF_CONVERGED && lerr[nl] > 9.0) ? 1 : 0;
            nl++;
        }
        if (rs->conv_cycle >= 0 && s->seeded) {
            const double e = att_error_angle(tr->q, &out.q_body_orb) / DEG;
            rs->err_max_after_conv_deg = (e > rs->err_max_after_conv_deg) ? e : rs->err_max_after_conv_deg;
            if (out.status == FSW_EKF_CONVERGED) {
                rs->err_max_converged_deg = (e > rs->err_max_converged_deg) ? e : rs->err_max_converged_deg;
                n_conv++;
            }
        }
        if (rs->conv_cycle >= 0 && k >= rs->conv_cycle + settle && s->seeded) {
            double e[3], A[3][3], om_true[3];
            int i;
            att_error(tr->q, &out.q_body_orb, e);
            errs[ne] = att_error_angle(tr->q, &out.q_body_orb) / DEG;
            test_dcm_d(tr->q, A);
            for (i = 0; i < 3; ++i) {
                om_true[i] = tr->w[i] - tr->n * A[i][1] - (double)out.rate_body_orb_rad_s.v[i];
                n_ax++;
                if (fabs(e[i]) <= 3.0 * (double)out.sigma_att_rad.v[i]) {
                    n_in++;
                }
                nees += (e[i] / (double)out.sigma_att_rad.v[i]) * (e[i] / (double)out.sigma_att_rad.v[i]);
            }
            rerrs[ne] = norm3(om_true) / DEG;
            ne++;
        }
        if (ctrl != NULL) {
            ctrl_dipole(ctrl, tr, bm, m);
        }
        mvv = fv(m);
        (void)fsw_ekf_predict(s, &mvv, &fr, FSW_C(1.0), &faults);
        truth_step(tr, m, 1.0);
    }
    if (ne > 0) {
        rs->err_max_deg = percentile(errs, ne, 1.0);
        rs->err_p50_deg = percentile(errs, ne, 0.5);
        rs->err_p95_deg = percentile(errs, ne, 0.95);
        rs->rate_err_p95_deg_s = percentile(rerrs, ne, 0.95);
        rs->frac_in_3sigma = (double)n_in / (double)n_ax;
        rs->nees_axis = nees / (double)n_ax;
    } else {
        rs->nees_axis = 1e9;
        rs->err_max_deg = rs->err_p50_deg = rs->err_p95_deg = rs->rate_err_p95_deg_s = 1e9;
        rs->frac_in_3sigma = 0.0;
    }
    {
        fsw_ekf_out_t out;
        double d = 0.0;
        int i;
        (void)fsw_ekf_get(s, &out);
        for (i = 0; i < 3; ++i) {
            d += ((double)out.bias_T.v[i] - tr->bias[i]) * ((double)out.bias_T.v[i] - tr->bias[i]);
        }
        rs->bias_err_nT = sqrt(d) * 1e9;
        d = 0.0;
        for (i = 0; i < 3; ++i) {
            d += ((double)out.tau_Nm.v[i] - tr->tau_const[i]) * ((double)out.tau_Nm.v[i] - tr->tau_const[i]);
        }
        rs->tau_err_rel = norm3(tr->tau_const) > 0.0 ? sqrt(d) / norm3(tr->tau_const) : 0.0;
        {
            const uint8_t models[2] = {cfg->dist_model, cfg->dist2_model};
            const fsw_vec3_t *est[2] = {&out.tau_Nm, &out.dist2};
            int k;
            for (k = 0; k < 2; ++k) {
                const double *ref = models[k] == FSW_EKF_DIST_DIPOLE ? tr->m_res
                                    : models[k] == FSW_EKF_DIST_AERO ? tr->aero_c : tr->tau_const;
                d = 0.0;
                for (i = 0; i < 3; ++i) {
                    d += ((double)est[k]->v[i] - ref[i]) * ((double)est[k]->v[i] - ref[i]);
                }
                rs->dist_err_rel[k] = norm3(ref) > 0.0 ? sqrt(d) / norm3(ref) : 0.0;
            }
        }
        rs->final_status = out.status;
    }
    rs->conv_fraction = (rs->conv_cycle >= 0) ? (double)n_conv / (double)(cycles - rs->conv_cycle) : 0.0;
    rs->late_err_p50_deg = nl > 0 ? percentile(lerr, nl, 0.5) : 1e9;
    rs->late_sig_p50_deg = nl > 0 ? percentile(lsig, nl, 0.5) : 1e9;
    rs->late_in3 = nl > 0 ? (double)nl_in / (3.0 * (double)nl) : 0.0;
    free(lerr);
    free(lsig);
    rs->resets = s->n_resets;
    rs->sign_resets = s->n_sign_resets;
    rs->switches = s->n_hyp_switches;
    rs->outliers = s->n_outliers;
    free(errs);
    free(rerrs);
    free(s);
}

/* ---------------------------------------------------------------- tests */


#ifdef FSW_REAL_DOUBLE
#define TOL_SPIN_RAD 1e-6
#define TOL_REL_RATE 1e-7
#define TOL_FD 2.5e-4
#define TOL_JOSEPH 1e-9
#else
/* float: 600 steps, each rounding the unit quaternion at 6e-8 and
 * renormalising: a random walk of ~1.5e-6 rad plus the float rate's
 * 6e-8 relative error times 31 rad of turn (2e-6 rad) */
#define TOL_SPIN_RAD 3e-5
#define TOL_REL_RATE 2e-5
#define TOL_FD 2.5e-4
/* float: the update's ~10 roundings of 6e-8 on each entry, relative to the prior's scale */
#define TOL_JOSEPH 2e-5
#endif

static int seeds_from_env(int dflt)
{
    const char *v = getenv("EKF_TEST_SEEDS");
    const int n = (v != NULL) ? atoi(v) : dflt;
    return (n >= 1 && n <= 1000) ? n : dflt;
}

static void cfg_default(fsw_ekf_config_t *c)
{
    assert_int_equal(fsw_ekf_config_default(c), FSW_OK);
}

/* A filter seeded at q (double) with absolute rate w, orbit rates w0, n2. */
static void seeded_filter(fsw_ekf_state_t *s, const fsw_ekf_config_t *cfg, const double q[4], const double w[3],
                          double w0, double n2)
{
    fsw_orbit_frame_t fr;
    fsw_quat_t fq4 = fq(q);
    fsw_vec3_t fw = fv(w);
    memset(&fr, 0, sizeof fr);
    fr.omega0_rad_s = (fsw_real_t)w0;
    fr.n2_rad2_s2 = (fsw_real_t)n2;
    assert_int_equal(fsw_ekf_init(s, cfg), FSW_OK);
    /* a zero-length predict is rejected; an orbit with no propagation is
     * passed through a NULL dipole and the smallest dt to store w0, n^2 */
    assert_int_equal(fsw_ekf_predict(s, NULL, &fr, FSW_C(1e-6), NULL), FSW_ERR_NOT_READY);
    assert_int_equal(fsw_ekf_seed(s, &fq4, &fw, FSW_C(0.01), FSW_C(1e-4)), FSW_OK);
}

static void predict_n(fsw_ekf_state_t *s, int n, double w0, double n2, const fsw_vec3_t *m)
{
    fsw_orbit_frame_t fr;
    int k;
    memset(&fr, 0, sizeof fr);
    fr.omega0_rad_s = (fsw_real_t)w0;
    fr.n2_rad2_s2 = (fsw_real_t)n2;
    for (k = 0; k < n; ++k) {
        assert_int_equal(fsw_ekf_predict(s, m, &fr, FSW_C(1.0), NULL), FSW_OK);
    }
}

static void test_config_default_and_check(void **st)
{
    fsw_ekf_config_t c, bad;
    fsw_ekf_state_t s;
    fsw_vec3_t b = fsw_vec3(FSW_C(2e-5), FSW_C(1e-5), FSW_C(3e-5));
    (void)st;
    cfg_default(&c);
    assert_int_equal(fsw_ekf_config_check(&c), FSW_OK);
    assert_true(c.mag_sigma_T == FSW_C(300e-9));
    assert_true(c.inertia_kg_m2.v[0] == FSW_C(1.2e-2) && c.inertia_kg_m2.v[2] == FSW_C(0.5e-2));
    bad = c;
    bad.mag_sigma_T = (fsw_real_t)NAN;
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.inertia_kg_m2.v[1] = FSW_C(-1.0);
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.n_hyp = 0;
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.div_nis = FSW_C(1.0); /* below conv_nis_max */
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.dt_max_s = (fsw_real_t)INFINITY;
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.use_sigma_rad = FSW_C(0.0);
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    assert_true(c.aero_cp_m.v[0] == FSW_C(0.0) && c.aero_cp_m.v[2] == FSW_C(0.0) && c.aero_sign_updates == 120u);
    bad = c;
    bad.aero_cp_m.v[1] = (fsw_real_t)NAN;
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    bad = c;
    bad.aero_cp_m.v[2] = FSW_C(-1.5); /* a centre of pressure 1.5 m away: a unit slip */
    assert_int_equal(fsw_ekf_config_check(&bad), FSW_ERR_CONFIG);
    /* a bad config leaves the filter OFF and every call refuses to run */
    assert_int_equal(fsw_ekf_init(&s, &bad), FSW_ERR_CONFIG);
    assert_int_equal(s.status, FSW_EKF_OFF);
    assert_int_equal(fsw_ekf_update(&s, &b, &b, NULL), FSW_ERR_NOT_READY);
    assert_int_equal(fsw_ekf_predict(&s, &b, NULL, FSW_C(1.0), NULL), FSW_ERR_NOT_READY);
    assert_int_equal(fsw_ekf_config_check(NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_ekf_init(NULL, &c), FSW_ERR_NULL);
    assert_int_equal(fsw_ekf_update(NULL, &b, &b, NULL), FSW_ERR_NULL);
}

static void test_unseeded_outputs(void **st)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t s;
    fsw_ekf_out_t out;
    (void)st;
    cfg_default(&c);
    assert_int_equal(fsw_ekf_init(&s, &c), FSW_OK);
    assert_int_equal(s.status, FSW_EKF_INITIALISING);
    assert_int_equal(fsw_ekf_get(&s, &out), FSW_ERR_NOT_READY);
    assert_true(out.q_body_orb.w == FSW_C(1.0) && out.sigma_att_max_rad == FSW_C(0.0) && !out.usable);
    assert_int_equal(out.status, FSW_EKF_INITIALISING);
    assert_int_equal(fsw_ekf_predict(&s, NULL, NULL, FSW_C(1.0), NULL), FSW_ERR_INPUT); /* no orbit yet */
}

/* Torque-free spin about a principal axis with no orbital rate: the body
 * turns at the constant rate, q(t) = q_axis(w t) (x) q0, and the rate stays. */
static void test_predict_single_axis_spin_closed_form(void **st)
{
    fsw_ekf_config_t c;
    int axis;
    (void)st;
    cfg_default(&c);
    c.q_att_rad2_s = c.q_torque_Nm2_s = c.q_bias_T2_s = c.q_tau_Nm2_s = FSW_C(0.0);
    for (axis = 0; axis < 3; ++axis) {
        fsw_ekf_state_t s;
        fsw_ekf_out_t out;
        uint64_t r = 77u + (uint64_t)axis;
        double q0[4], w[3] = {0.0, 0.0, 0.0}, qa[4], qt[4];
        const double rate = 3.0 * DEG, T = 600.0;
        random_quat(&r, q0);
        w[axis] = (axis == 1) ? -rate : rate;
        seeded_filter(&s, &c, q0, w, 0.0, 0.0);
        predict_n(&s, (int)T, 0.0, 0.0, NULL);
        /* frame rotation by w T about the axis: axis-angle quaternion */
        qa[0] = qa[1] = qa[2] = 0.0;
        qa[axis] = sin(0.5 * w[axis] * T);
        qa[3] = cos(0.5 * w[axis] * T);
        dq_mul(qa, q0, qt);
        assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
        print_message("spin about body axis %d for %.0f s (%.1f rad): attitude error %.2e rad\n", axis, T,
                      fabs(w[axis]) * T, att_error_angle(qt, &out.q_body_orb));
        assert_true(att_error_angle(qt, &out.q_body_orb) < TOL_SPIN_RAD);
        assert_true(fabs((double)out.omega_rad_s.v[axis] - w[axis]) < TOL_REL_RATE * rate);
        assert_true(fabs((double)out.omega_rad_s.v[(axis + 1) % 3]) < TOL_REL_RATE * rate);
    }
}

/* Axisymmetric body (J1 = J2): the transverse rate turns about the symmetry
 * axis at lambda = (J3 - J1)/J1 w3 while w3 stays; the inertial angular
 * momentum A^T J w and the energy are constant. */
static void test_predict_axisymmetric_nutation_closed_form(void **st)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t s;
    fsw_ekf_out_t out;
    const double J1 = 1.2e-2, J3 = 0.5e-2, w1 = 0.02, w3 = 0.05, T = 300.0;
    const double lam = (J3 - J1) / J1 * w3;
    double q0[4] = {0.1, -0.2, 0.3, 0.9}, w[3] = {w1, 0.0, w3}, H0[3], H1[3], A[3][3], qn[4], Jw[3];
    double e0, e1;
    int i;
    (void)st;
    cfg_default(&c);
    c.inertia_kg_m2 = fsw_vec3(FSW_C(1.2e-2), FSW_C(1.2e-2), FSW_C(0.5e-2));
    c.q_att_rad2_s = c.q_torque_Nm2_s = c.q_bias_T2_s = c.q_tau_Nm2_s = FSW_C(0.0);
    dq_normalize(q0);
    seeded_filter(&s, &c, q0, w, 0.0, 0.0);
    test_dcm_d(q0, A);
    for (i = 0; i < 3; ++i) {
        Jw[i] = (i == 2 ? J3 : J1) * w[i];
    }
    for (i = 0; i < 3; ++i) {
        H0[i] = A[0][i] * Jw[0] + A[1][i] * Jw[1] + A[2][i] * Jw[2];
    }
    e0 = 0.5 * (J1 * w1 * w1 + J3 * w3 * w3);
    predict_n(&s, (int)T, 0.0, 0.0, NULL);
    assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
    {
        const double wx = (double)out.omega_rad_s.v[0], wy = (double)out.omega_rad_s.v[1],
                     wz = (double)out.omega_rad_s.v[2];
        const double ex = w1 * cos(lam * T), ey = w1 * sin(lam * T);
        print_message("nutation: lambda T = %.3f rad, rate error (%.2e, %.2e, %.2e) rad/s\n", lam * T, wx - ex,
                      wy - ey, wz - w3);
        assert_true(fabs(wx - ex) < TOL_REL_RATE * w3 && fabs(wy - ey) < TOL_REL_RATE * w3);
        assert_true(fabs(wz - w3) < TOL_REL_RATE * w3);
        e1 = 0.5 * (J1 * (wx * wx + wy * wy) + J3 * wz * wz);
        Jw[0] = J1 * wx;
        Jw[1] = J1 * wy;
        Jw[2] = J3 * wz;
    }
    qn[0] = (double)out.q_body_orb.x;
    qn[1] = (double)out.q_body_orb.y;
    qn[2] = (double)out.q_body_orb.z;
    qn[3] = (double)out.q_body_orb.w;
    test_dcm_d(qn, A);
    for (i = 0; i < 3; ++i) {
        H1[i] = A[0][i] * Jw[0] + A[1][i] * Jw[1] + A[2][i] * Jw[2];
    }
    {
        const double dH = sqrt((H1[0] - H0[0]) * (H1[0] - H0[0]) + (H1[1] - H0[1]) * (H1[1] - H0[1]) +
                               (H1[2] - H0[2]) * (H1[2] - H0[2]));
        print_message("nutation: |dH|/|H| = %.2e, dE/E = %.2e\n", dH / norm3(H0), fabs(e1 - e0) / e0);
        /* the inertial H direction fixes the attitude about two axes: its
         * change bounds the attitude error of the propagation */
        assert_true(dH / norm3(H0) < 10.0 * TOL_REL_RATE);
        assert_true(fabs(e1 - e0) / e0 < 10.0 * TOL_REL_RATE);
    }
}

/* The Lagrange attitude (max-inertia axis on the orbit normal, min-inertia
 * axis radial) at rest in the orbital frame, Omega = 0, i.e. omega = A (0, w0, 0):
 * gravity-gradient and gyroscopic torques vanish, so q_body_orb and Omega
 * stay put for a whole orbit. A wrong sign of the orbital rate in (6) would
 * turn the body at 2 w0 (45 deg in 100 s). */
static void test_predict_rest_in_orbital_frame(void **st)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t s;
    fsw_ekf_out_t out;
    const double a = 6378137.0 + 340e3, w0 = sqrt(MU / (a * a * a));
    /* A_body_orb rows: x_b = y_orb, y_b = -x_orb, z_b = z_orb: a 90 deg turn about z */
    const double qL[4] = {0.0, 0.0, sin(0.25 * PI), cos(0.25 * PI)};
    double A[3][3], w[3];
    int i, k;
    (void)st;
    cfg_default(&c);
    c.q_att_rad2_s = c.q_torque_Nm2_s = c.q_bias_T2_s = c.q_tau_Nm2_s = FSW_C(0.0);
    test_dcm_d(qL, A);
    assert_true(fabs(A[0][1] - 1.0) < 1e-12 && fabs(A[1][0] + 1.0) < 1e-12);
    for (i = 0; i < 3; ++i) {
        w[i] = A[i][1] * w0;
    }
    seeded_filter(&s, &c, qL, w, w0, w0 * w0);
    for (k = 0; k < 6; ++k) {
        predict_n(&s, 915, w0, w0 * w0, NULL);
        assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
        assert_true(att_error_angle(qL, &out.q_body_orb) < 1e-4);
        assert_true(norm3((double[3]){(double)out.rate_body_orb_rad_s.v[0], (double)out.rate_body_orb_rad_s.v[1],
                                      (double)out.rate_body_orb_rad_s.v[2]}) < 1e-7);
    }
    print_message("rest in orbital frame for %d s: attitude drift %.2e rad\n", 6 * 915,
                  att_error_angle(qL, &out.q_body_orb));
}

/* Gravity-gradient pitch libration about the Lagrange attitude: small pitch
 * about the orbit normal oscillates at w0 sqrt(3 (J_along - J_radial) / J_normal)
 * = w0 sqrt(3 (1.1 - 0.5) / 1.2) = 1.2247 w0 (the paper's (13) linearised). */
static void test_predict_gravity_gradient_pitch_libration(void **st)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t s;
    const double a = 6378137.0 + 340e3, w0 = sqrt(MU / (a * a * a));
    const double wlib = w0 * sqrt(3.0 * (1.1 - 0.5) / 1.2);
    const double qL[4] = {0.0, 0.0, sin(0.25 * PI), cos(0.25 * PI)};
    const double th0 = 2.0 * DEG;
    const double qp[4] = {sin(0.5 * th0), 0.0, 0.0, cos(0.5 * th0)}; /* about body x = orbit normal */
    double q0[4], A[3][3], w[3], prev = 0.0, t_cross[8];
    int i, k, nc = 0;
    (void)st;
    cfg_default(&c);
    c.q_att_rad2_s = c.q_torque_Nm2_s = c.q_bias_T2_s = c.q_tau_Nm2_s = FSW_C(0.0);
    dq_mul(qp, qL, q0);
    test_dcm_d(q0, A);
    for (i = 0; i < 3; ++i) {
        w[i] = A[i][1] * w0; /* Omega = 0: released at rest at the pitch offset */
    }
    seeded_filter(&s, &c, q0, w, w0, w0 * w0);
    for (k = 1; k <= 12000 && nc < 8; ++k) {
        fsw_ekf_out_t out;
        double e[3];
        predict_n(&s, 1, w0, w0 * w0, NULL);
        (void)fsw_ekf_get(&s, &out);
        att_error(qL, &out.q_body_orb, e); /* qL = dq(e) (x) q: e = -pitch */
        if (k > 1 && ((prev < 0.0) != (e[0] < 0.0))) {
            /* linear interpolation of the zero crossing */
            t_cross[nc++] = (double)(k - 1) + prev / (prev - e[0]);
        }
        prev = e[0];
        assert_true(fabs(e[1]) < 1e-4 && fabs(e[2]) < 1e-4); /* stays a pure pitch motion */
    }
    assert_true(nc >= 5);
    {
        const double period = 2.0 * (t_cross[nc - 1] - t_cross[0]) / (double)(nc - 1);
        const double expect = 2.0 * PI / wlib;
        print_message("pitch libration period %.1f s, small-angle closed form %.1f s (%.3f %%)\n", period, expect,
                      100.0 * (period - expect) / expect);
        /* at 2 deg amplitude the finite-amplitude lengthening is theta^2/16 = 8e-5 */
        assert_true(fabs(period - expect) / expect < 2e-3);
    }
}

/* Known control torque: at rest (inertial frame, no gravity gradient) with
 * dipole m in the field B, omega after dt is J^-1 (m x B) d dt, d = duty. */
static void test_predict_control_torque_and_duty(void **st)
{
    fsw_ekf_config_t c;
    int pass;
    (void)st;
    for (pass = 0; pass < 3; ++pass) {
        fsw_ekf_state_t s;
        fsw_ekf_out_t out;
        const double q0[4] = {0.0, 0.0, 0.0, 1.0}, w[3] = {0.0, 0.0, 0.0};
        const double B[3] = {20e-6, -10e-6, 30e-6}, m[3] = {0.2, -0.1, 0.15};
        const double duty = pass == 0 ? 1.0 : 0.4;
        double tq[3], dw;
        fsw_vec3_t b = fv(B), mm = fv(m);
        int i;
        cfg_default(&c);
        c.ctrl_duty = (fsw_real_t)duty;
        c.q_att_rad2_s = c.q_torque_Nm2_s = c.q_bias_T2_s = c.q_tau_Nm2_s = FSW_C(0.0);
        seeded_filter(&s, &c, q0, w, 0.0, 0.0);
        /* a consistent sample (body = orbital frame) fixes the control field */
        assert_int_equal(fsw_ekf_update(&s, &b, &b, NULL), FSW_OK);
        for (i = 0; i < 3; ++i) {
            assert_true(fabs((double)s.omega_rad_s.v[i]) < 1e-9);
        }
        predict_n(&s, 1, 0.0, 0.0, &mm);
        assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
        cross(m, B, tq);
        dw = duty * sqrt(pow(tq[0] / (double)c.inertia_kg_m2.v[0], 2) + pow(tq[1] / (double)c.inertia_kg_m2.v[1], 2) +
                         pow(tq[2] / (double)c.inertia_kg_m2.v[2], 2));
        for (i = 0; i < 3; ++i) {
            const double expect = tq[i] / (double)c.inertia_kg_m2.v[i] * duty;
            /* the body turns by ~1e-4 rad in the step, so B seen in body axes
             * changes by that fraction: 1e-3 relative bound */
            assert_true(fabs((double)out.omega_rad_s.v[i] - expect) < 1e-3 * dw);
        }
    }
}

#define NX FSW_EKF_N

/* The covariance propagation P+ = Phi P Phi^T against a central-difference
 * Jacobian of the filter's own nonlinear propagation (no process noise),
 * with a strong control torque (m x B / J ~ 2e-3 rad/s^2) and 1.5 deg/s:
 * checks every block of F (gyroscopic, gravity gradient, control torque and
 * its bias and rate couplings, torque state) and the second-order transition
 * matrix. What remains is third order, (F h)^3 / 6 ~ 1e-5..1e-4 in units of
 * the perturbation scales; a missing second-order term shows at >= 5e-4
 * (this test found two: the turning of the held control field with the
 * body, 1.7e-3, and of its bias error, 5.3e-4). */
/* w0: orbital rate (rad/s), n^2 = w0^2 (the gravity-gradient strength). */
static double fd_jacobian_worst_at(uint8_t dist1, uint8_t dist2, const fsw_vec3_t *p1, const fsw_vec3_t *p2,
                                   double sc_p1, double sc_p2, double w0)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t base, s1;
    const double q0[4] = {0.3, -0.5, 0.2, 0.78}, w[3] = {0.02, -0.012, 0.015};
    const double sc[NX] = {1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-4, 0.1, 0.1, 0.1, sc_p1, sc_p1, sc_p1, sc_p2, sc_p2, sc_p2};
    fsw_vec3_t m = fsw_vec3(FSW_C(0.2), FSW_C(-0.1), FSW_C(0.15));
    double Phi[NX][NX], qn[4], worst = 0.0;
    int i, j, k, wi = -1, wj = -1;
    cfg_default(&c);
    c.q_att_rad2_s = c.q_torque_Nm2_s = c.q_bias_T2_s = c.q_tau_Nm2_s = c.q_dist2 = FSW_C(0.0);
    c.dist_model = dist1;
    c.dist2_model = dist2;
    memcpy(qn, q0, sizeof qn);
    dq_normalize(qn);
    seeded_filter(&base, &c, qn, w, w0, w0 * w0);
    base.bias_uT = fsw_vec3(FSW_C(0.3), FSW_C(-0.2), FSW_C(0.1));
    base.tau_uNm = *p1;
    base.dist2 = *p2;
    base.b_ctrl_orb_uT = fsw_vec3(FSW_C(20.0), FSW_C(-10.0), FSW_C(30.0));
    base.b_ctrl_valid = true;
    base.b_ctrl_age_s = FSW_C(0.0);
    for (i = 0; i < NX; ++i) {
        for (j = 0; j < NX; ++j) {
            base.P[i][j] = (i == j) ? (fsw_real_t)(sc[i] * sc[i]) : FSW_C(0.0);
        }
    }
    s1 = base;
    predict_n(&s1, 1, w0, w0 * w0, &m);
    for (k = 0; k < NX; ++k) {
        double outp[2][NX];
        int sgn;
        for (sgn = 0; sgn < 2; ++sgn) {
            fsw_ekf_state_t sp = base;
            const double d = (sgn == 0 ? 1.0 : -1.0) * sc[k];
            if (k < 3) {
                /* q_true = dq(d e_k) (x) q; keep the body-axes control field */
                double dq[4] = {0.0, 0.0, 0.0, 1.0}, qb[4], qp[4], Ab[3][3], Ap[3][3], bb[3], bo[3];
                dq[k] = 0.5 * d;
                dq_normalize(dq);
                qb[0] = (double)base.q_body_orb.x;
                qb[1] = (double)base.q_body_orb.y;
                qb[2] = (double)base.q_body_orb.z;
                qb[3] = (double)base.q_body_orb.w;
                dq_mul(dq, qb, qp);
                test_dcm_d(qb, Ab);
                test_dcm_d(qp, Ap);
                bo[0] = (double)base.b_ctrl_orb_uT.v[0];
                bo[1] = (double)base.b_ctrl_orb_uT.v[1];
                bo[2] = (double)base.b_ctrl_orb_uT.v[2];
                mv(Ab, bo, bb);
                for (i = 0; i < 3; ++i) {
                    bo[i] = Ap[0][i] * bb[0] + Ap[1][i] * bb[1] + Ap[2][i] * bb[2];
                }
                sp.q_body_orb = fq(qp);
                sp.b_ctrl_orb_uT = fv(bo);
            } else if (k < 6) {
                sp.omega_rad_s.v[k - 3] += (fsw_real_t)d;
            } else if (k < 9) {
                /* a bias error moves the true control field: B = B_meas - b */
                double Ab[3][3], qb[4], db[3] = {0.0, 0.0, 0.0};
                qb[0] = (double)base.q_body_orb.x;
                qb[1] = (double)base.q_body_orb.y;
                qb[2] = (double)base.q_body_orb.z;
                qb[3] = (double)base.q_body_orb.w;
                test_dcm_d(qb, Ab);
                db[k - 6] = d;
                sp.bias_uT.v[k - 6] += (fsw_real_t)d;
                for (i = 0; i < 3; ++i) {
                    sp.b_ctrl_orb_uT.v[i] -= (fsw_real_t)(Ab[0][i] * db[0] + Ab[1][i] * db[1] + Ab[2][i] * db[2]);
                }
            } else if (k < 12) {
                sp.tau_uNm.v[k - 9] += (fsw_real_t)d;
            } else {
                sp.dist2.v[k - 12] += (fsw_real_t)d;
            }
            predict_n(&sp, 1, w0, w0 * w0, &m);
            {
                double qt[4] = {(double)sp.q_body_orb.x, (double)sp.q_body_orb.y, (double)sp.q_body_orb.z,
                                (double)sp.q_body_orb.w};
                double e[3];
                att_error(qt, &s1.q_body_orb, e);
                for (i = 0; i < 3; ++i) {
                    outp[sgn][i] = e[i];
                    outp[sgn][3 + i] = (double)sp.omega_rad_s.v[i] - (double)s1.omega_rad_s.v[i];
                    outp[sgn][6 + i] = (double)sp.bias_uT.v[i] - (double)s1.bias_uT.v[i];
                    outp[sgn][9 + i] = (double)sp.tau_uNm.v[i] - (double)s1.tau_uNm.v[i];
                    outp[sgn][12 + i] = (double)sp.dist2.v[i] - (double)s1.dist2.v[i];
                }
            }
        }
        for (i = 0; i < NX; ++i) {
            Phi[i][k] = (outp[0][i] - outp[1][i]) / (2.0 * sc[k]);
        }
    }
    /* compare in units of the scales: (P_ij - (Phi S Phi^T)_ij) / (s_i s_j) */
    for (i = 0; i < NX; ++i) {
        for (j = 0; j < NX; ++j) {
            double ref = 0.0, e;
            for (k = 0; k < NX; ++k) {
                ref += Phi[i][k] * sc[k] * sc[k] * Phi[j][k];
            }
            e = fabs((double)s1.P[i][j] - ref) / (sc[i] * sc[j]);
            if (e > worst) {
                worst = e;
                wi = i;
                wj = j;
            }
        }
    }
    print_message("Phi P Phi^T vs finite-difference Jacobian, disturbance models %d + %d: worst scaled difference "
                  "%.2e at (%d, %d)\n", dist1, dist2, worst, wi, wj);
    return worst;
}

/* At the paper's 340 km orbit. */
static double fd_jacobian_worst(uint8_t dist1, uint8_t dist2, const fsw_vec3_t *p1, const fsw_vec3_t *p2,
                                double sc_p1, double sc_p2)
{
    const double a = 6378137.0 + 340e3;
    return fd_jacobian_worst_at(dist1, dist2, p1, p2, sc_p1, sc_p2, sqrt(MU / (a * a * a)));
}

static void test_covariance_propagation_matches_fd_jacobian(void **st)
{
    const fsw_vec3_t tau = fsw_vec3(FSW_C(0.1), FSW_C(-0.05), FSW_C(0.2));
    const fsw_vec3_t zero = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    (void)st;
    assert_true(fd_jacobian_worst((uint8_t)FSW_EKF_DIST_CONST, (uint8_t)FSW_EKF_DIST_NONE, &tau, &zero, 0.1, 0.1) <
                TOL_FD);
}

/* The same oracle for the structured disturbance states: a residual dipole
 * (p x B, mA m^2, with the control field's turning) and the aerodynamic
 * torque x_flow x p (uN m, which also turns with an attitude error), each in
 * either slot, and a constant torque in the second slot. */
static void test_disturbance_models_match_fd_jacobian(void **st)
{
    const fsw_vec3_t dip = fsw_vec3(FSW_C(3.0), FSW_C(-2.0), FSW_C(5.0));   /* mA m^2 */
    const fsw_vec3_t aero = fsw_vec3(FSW_C(0.4), FSW_C(-0.3), FSW_C(0.6));  /* uN m */
    const fsw_vec3_t tau = fsw_vec3(FSW_C(0.1), FSW_C(-0.05), FSW_C(0.2));
    (void)st;
    assert_true(fd_jacobian_worst((uint8_t)FSW_EKF_DIST_DIPOLE, (uint8_t)FSW_EKF_DIST_AERO, &dip, &aero, 1.0, 0.1) <
                TOL_FD);
    assert_true(fd_jacobian_worst((uint8_t)FSW_EKF_DIST_AERO, (uint8_t)FSW_EKF_DIST_DIPOLE, &aero, &dip, 0.1, 1.0) <
                TOL_FD);
    assert_true(fd_jacobian_worst((uint8_t)FSW_EKF_DIST_DIPOLE, (uint8_t)FSW_EKF_DIST_CONST, &dip, &tau, 1.0, 0.1) <
                TOL_FD);
}

/* At the paper's orbit the gravity-gradient blocks of Phi (3 n^2 ~ 4e-6 s^-2) stay below TOL_FD, so a wrong
 * term there would pass the oracle: the same comparison in an orbit with n^2 = 8e-5 s^-2 (w0 = 8.9e-3 rad/s,
 * within the filter's accepted range) makes those terms 70 times larger, and the faster orbital rate turns
 * the field and the flow axis faster in body axes (the Fwp' terms of the dipole and aerodynamic models). */
static void test_gravity_gradient_matches_fd_jacobian(void **st)
{
    const fsw_vec3_t dip = fsw_vec3(FSW_C(3.0), FSW_C(-2.0), FSW_C(5.0));   /* mA m^2 */
    const fsw_vec3_t aero = fsw_vec3(FSW_C(0.4), FSW_C(-0.3), FSW_C(0.6));  /* uN m */
    const fsw_vec3_t tau = fsw_vec3(FSW_C(0.1), FSW_C(-0.05), FSW_C(0.2));
    const fsw_vec3_t zero = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    const double w0 = sqrt(8e-5);
    (void)st;
    assert_true(fd_jacobian_worst_at((uint8_t)FSW_EKF_DIST_CONST, (uint8_t)FSW_EKF_DIST_NONE, &tau, &zero, 0.1, 0.1,
                                     w0) < TOL_FD);
    assert_true(fd_jacobian_worst_at((uint8_t)FSW_EKF_DIST_AERO, (uint8_t)FSW_EKF_DIST_CONST, &aero, &tau, 0.1, 0.1,
                                     w0) < TOL_FD);
    assert_true(fd_jacobian_worst_at((uint8_t)FSW_EKF_DIST_DIPOLE, (uint8_t)FSW_EKF_DIST_AERO, &dip, &aero, 1.0, 0.1,
                                     w0) < TOL_FD);
}

/* ------------------------------------------------ convergence scenarios */

typedef struct {
    const char *name;
    int ctrl;
    double rate0_deg_s;     /* per-axis 1 sigma of the initial Omega */
    double tau_const_Nm;    /* (t, -t, t/2) body axes */
    int cycles;
    /* pass criteria */
    double conv_max_s;      /* CONVERGED no later than this */
    double p95_max_deg;     /* error after convergence (+600 s), 95th percentile */
    double err_max_deg;     /* any error while CONVERGED (and when first declared) */
    double in3_min;         /* fraction of per-axis errors inside 3 sigma */
} scenario_t;

static void scenario_truth(const scenario_t *sc, uint64_t seed, truth_t *tr)
{
    double A[3][3];
    int i;
    truth_default(tr, seed);
    test_dcm_d(tr->q, A);
    for (i = 0; i < 3; ++i) {
        tr->w[i] = sc->rate0_deg_s * DEG * nrand(&tr->rng) + tr->n * A[i][1];
    }
    tr->tau_const[0] = sc->tau_const_Nm;
    tr->tau_const[1] = -sc->tau_const_Nm;
    tr->tau_const[2] = 0.5 * sc->tau_const_Nm;
}

/* From an unknown attitude (random truth, seeded from one field sample with
 * hypothesis 0): CONVERGED within the time limit; no false convergence (the
 * error when CONVERGED is declared, and at any time while it is held, inside
 * the 3 x conv_sigma_rad = 9 deg that the status promises); the error after
 * convergence within bounds and consistent with the filter's own covariance.
 * The p95 bounds are argued in docs/fsw-ekf.md: one sample fixes two
 * attitude axes to sigma_B / |B| = 0.34..0.69 deg, so twice the
 * single-sample noise (1.4 deg) where the motion keeps the rotation about
 * the field observable (A); while the PD holds the body nearly still in the
 * orbital frame (B, C) that rotation is seen only through the slow turn of
 * the field, the filter's sigma grows to several degrees (the status drops
 * to CONVERGING) and the p95 bound is 4 deg. Consistency: at least 90 % of
 * the per-axis errors inside 3 sigma (a Gaussian gives 99.7 %: the filter is
 * mostly conservative, a few runs are overconfident by up to 1.5x, see the
 * NEES printed). EKF_TEST_SEEDS=N runs N seeds per scenario (default 3). */
static void test_convergence_from_unknown_attitude(void **st)
{
    static const scenario_t scs[] = {
        {"A slow tumble, torquers off, 1e-7 N m", CTRL_OFF, 0.1, 1e-7, 9000, 6000.0, 1.4, 9.0, 0.9},
        {"B B-dot from 1 deg/s, PD after 3000 s, 1e-7 N m", CTRL_BDOT_THEN_PD, 1.0, 1e-7, 10800, 9000.0, 4.0, 9.0, 0.9},
        {"C PD near the Lagrange attitude, 5e-7 N m (worst case)", CTRL_PD, 0.1, 5e-7, 9000, 7200.0, 4.0, 9.0, 0.9},
    };
    const int nseeds = seeds_from_env(3);
    fsw_ekf_config_t c;
    size_t k;
    int failures = 0;
    (void)st;
    cfg_default(&c);
    /* Ablations for docs/fsw-ekf.md (the pass criteria are those of the defaults) */
    if (getenv("EKF_TEST_CONV_UPDATES") != NULL) {
        c.conv_updates = (uint16_t)atoi(getenv("EKF_TEST_CONV_UPDATES"));
    }
    if (getenv("EKF_TEST_UNDERWEIGHT") != NULL) {
        c.underweight = (fsw_real_t)atof(getenv("EKF_TEST_UNDERWEIGHT"));
    }
    if (getenv("EKF_TEST_UNDERWEIGHT_SIGMA") != NULL) {
        c.underweight_sigma_rad = (fsw_real_t)atof(getenv("EKF_TEST_UNDERWEIGHT_SIGMA"));
    }
    assert_int_equal(fsw_ekf_config_check(&c), FSW_OK);
    for (k = 0; k < sizeof scs / sizeof scs[0]; ++k) {
        const scenario_t *sc = &scs[k];
        double *conv = malloc(sizeof(double) * (size_t)nseeds), *p50 = malloc(sizeof(double) * (size_t)nseeds);
        double *p95 = malloc(sizeof(double) * (size_t)nseeds);
        double *rp95 = malloc(sizeof(double) * (size_t)nseeds), *berr = malloc(sizeof(double) * (size_t)nseeds);
        double *terr = malloc(sizeof(double) * (size_t)nseeds);
        double worst_max = 0.0, worst_at_conv = 0.0, min_in3 = 1.0, max_nees = 0.0;
        int seed;
        assert_non_null(conv);
        assert_non_null(p50);
        assert_non_null(p95);
        assert_non_null(rp95);
        assert_non_null(berr);
        assert_non_null(terr);
        for (seed = 1; seed <= nseeds; ++seed) {
            truth_t tr;
            ctrl_t ctrl;
            run_stats_t rs;
            int ok;
            scenario_truth(sc, (uint64_t)seed, &tr);
            ctrl_init(&ctrl, sc->ctrl);
            run_ekf(&tr, &c, sc->cycles, 600, &ctrl, &rs);
            ok = rs.conv_cycle >= 0 && rs.conv_cycle <= sc->conv_max_s && rs.err_at_conv_deg < sc->err_max_deg &&
                 rs.err_max_converged_deg < sc->err_max_deg && rs.err_p95_deg < sc->p95_max_deg &&
                 rs.frac_in_3sigma >= sc->in3_min;
            print_message("  %c seed %2d: CONVERGED at %5d s (error %.2f deg, worst while CONVERGED %.2f deg, %.0f %% "
                          "of the time after), then p50 %.2f p95 %.2f worst %.2f deg, rate p95 %.4f deg/s, NEES/axis "
                          "%.2f, in 3 sigma %.3f, bias error %.0f nT, %u resets, %u hypothesis switches%s\n",
                          sc->name[0], seed, rs.conv_cycle, rs.err_at_conv_deg, rs.err_max_converged_deg,
                          100.0 * rs.conv_fraction, rs.err_p50_deg, rs.err_p95_deg, rs.err_max_after_conv_deg,
                          rs.rate_err_p95_deg_s, rs.nees_axis, rs.frac_in_3sigma, rs.bias_err_nT, rs.resets,
                          rs.switches, ok ? "" : "  <-- FAIL");
            failures += ok ? 0 : 1;
            conv[seed - 1] = rs.conv_cycle < 0 ? 1e9 : (double)rs.conv_cycle;
            p50[seed - 1] = rs.err_p50_deg;
            p95[seed - 1] = rs.err_p95_deg;
            worst_max = rs.err_max_converged_deg > worst_max ? rs.err_max_converged_deg : worst_max;
            worst_at_conv = rs.err_at_conv_deg > worst_at_conv ? rs.err_at_conv_deg : worst_at_conv;
            min_in3 = rs.frac_in_3sigma < min_in3 ? rs.frac_in_3sigma : min_in3;
            max_nees = rs.nees_axis > max_nees ? rs.nees_axis : max_nees;
            rp95[seed - 1] = rs.rate_err_p95_deg_s;
            berr[seed - 1] = rs.bias_err_nT;
            terr[seed - 1] = rs.tau_err_rel;
        }
        print_message("%s: %d seeds, CONVERGED at median %.0f s / latest %.0f s; after convergence median p50 "
                      "%.2f deg, median p95 %.2f deg, worst p95 %.2f deg, worst error while CONVERGED %.2f deg (%.2f deg "
                      "when declared), min 3-sigma fraction %.3f, worst NEES/axis %.2f; median rate error p95 %.4f "
                      "deg/s, median final bias error %.0f nT, median final torque error %.1f %%\n",
                      sc->name, nseeds, percentile(conv, (size_t)nseeds, 0.5), percentile(conv, (size_t)nseeds, 1.0),
                      percentile(p50, (size_t)nseeds, 0.5), percentile(p95, (size_t)nseeds, 0.5),
                      percentile(p95, (size_t)nseeds, 1.0), worst_max, worst_at_conv, min_in3, max_nees,
                      percentile(rp95, (size_t)nseeds, 0.5), percentile(berr, (size_t)nseeds, 0.5),
                      100.0 * percentile(terr, (size_t)nseeds, 0.5));
        free(rp95);
        free(berr);
        free(terr);
        free(conv);
        free(p50);
        free(p95);
    }
    assert_int_equal(failures, 0);
}

static void cfg_structured(fsw_ekf_config_t *c);

/* The covariance update is the Joseph form: P+ = (I - K H) P (I - K H)^T + K R K^T with the gain the
 * filter uses (K = P H^T Sg^-1, Sg = (1 + beta) H P H^T + R: underweighted while sigma_att_max is above
 * underweight_sigma_rad, beta = 0 below), evaluated here in double from the filter's own prior, for
 * both gains and with both disturbance states carried. */
static void test_update_is_the_joseph_form(void **st)
{
    fsw_ekf_state_t *s = malloc(sizeof *s);
    fsw_ekf_config_t c;
    const double q[4] = {0.1, -0.2, 0.3, 0.927}, w[3] = {0.01, -0.02, 0.015};
    const double w0 = 1.1e-3, n2 = 1.2e-6;
    const fsw_vec3_t m = fsw_vec3(FSW_C(0.05), FSW_C(-0.02), FSW_C(0.03));
    const double sig0[2] = {0.005, 0.2};
    int pass;
    (void)st;
    assert_non_null(s);
    cfg_structured(&c);
    for (pass = 0; pass < 2; ++pass) {
        static double P[FSW_EKF_N][FSW_EKF_N], H[3][FSW_EKF_N], PHt[FSW_EKF_N][3], K[FSW_EKF_N][3];
        static double IKH[FSW_EKF_N][FSW_EKF_N], T[FSW_EKF_N][FSW_EKF_N], Pn[FSW_EKF_N][FSW_EKF_N];
        double Sg[3][3], Si[3][3], bp[3], bo_d[3] = {12.0, -25.0, 31.0}, A[3][3], det, beta, r, worst = 0.0;
        double scale = 0.0, qd[4];
        fsw_vec3_t bm, bo;
        int i, j, k, a;
        seeded_filter(s, &c, q, w, w0, n2);
        {
            fsw_quat_t fq4 = fq(q);
            fsw_vec3_t fw = fv(w);
            assert_int_equal(fsw_ekf_seed(s, &fq4, &fw, (fsw_real_t)sig0[pass], FSW_C(1e-3)), FSW_OK);
        }
        predict_n(s, 5, w0, n2, &m);
        for (i = 0; i < FSW_EKF_N; ++i) {
            for (j = 0; j < FSW_EKF_N; ++j) {
                P[i][j] = (double)s->P[i][j];
            }
        }
        beta = ((double)s->sigma_att_max_rad > (double)c.underweight_sigma_rad) ? (double)c.underweight : 0.0;
        assert_true(pass == 0 ? beta == 0.0 : beta > 0.0);
        qd[0] = (double)s->q_body_orb.x;
        qd[1] = (double)s->q_body_orb.y;
        qd[2] = (double)s->q_body_orb.z;
        qd[3] = (double)s->q_body_orb.w;
        test_dcm_d(qd, A);
        mv(A, bo_d, bp);
        memset(H, 0, sizeof H);
        /* dz = [bp x] dtheta + db (uT) */
        H[0][1] = -bp[2];
        H[0][2] = bp[1];
        H[1][0] = bp[2];
        H[1][2] = -bp[0];
        H[2][0] = -bp[1];
        H[2][1] = bp[0];
        for (a = 0; a < 3; ++a) {
            H[a][FSW_EKF_IX_BIAS + a] = 1.0;
        }
        r = (double)c.mag_sigma_T * 1e6 * (double)c.mag_sigma_T * 1e6;
        for (i = 0; i < FSW_EKF_N; ++i) {
            for (a = 0; a < 3; ++a) {
                PHt[i][a] = 0.0;
                for (k = 0; k < FSW_EKF_N; ++k) {
                    PHt[i][a] += P[i][k] * H[a][k];
                }
            }
        }
        for (a = 0; a < 3; ++a) {
            for (j = 0; j < 3; ++j) {
                double v = 0.0;
                for (k = 0; k < FSW_EKF_N; ++k) {
                    v += H[a][k] * PHt[k][j];
                }
                Sg[a][j] = (1.0 + beta) * v + (a == j ? r : 0.0);
            }
        }
        det = Sg[0][0] * (Sg[1][1] * Sg[2][2] - Sg[1][2] * Sg[2][1]) -
              Sg[0][1] * (Sg[1][0] * Sg[2][2] - Sg[1][2] * Sg[2][0]) +
              Sg[0][2] * (Sg[1][0] * Sg[2][1] - Sg[1][1] * Sg[2][0]);
        for (a = 0; a < 3; ++a) {
            for (j = 0; j < 3; ++j) {
                const int a1 = (j + 1) % 3, a2 = (j + 2) % 3, b1 = (a + 1) % 3, b2 = (a + 2) % 3;
                Si[a][j] = (Sg[a1][b1] * Sg[a2][b2] - Sg[a1][b2] * Sg[a2][b1]) / det;
            }
        }
        for (i = 0; i < FSW_EKF_N; ++i) {
            for (a = 0; a < 3; ++a) {
                K[i][a] = PHt[i][0] * Si[0][a] + PHt[i][1] * Si[1][a] + PHt[i][2] * Si[2][a];
            }
        }
        for (i = 0; i < FSW_EKF_N; ++i) {
            for (j = 0; j < FSW_EKF_N; ++j) {
                IKH[i][j] = (i == j ? 1.0 : 0.0) - (K[i][0] * H[0][j] + K[i][1] * H[1][j] + K[i][2] * H[2][j]);
            }
        }
        for (i = 0; i < FSW_EKF_N; ++i) {
            for (j = 0; j < FSW_EKF_N; ++j) {
                T[i][j] = 0.0;
                for (k = 0; k < FSW_EKF_N; ++k) {
                    T[i][j] += IKH[i][k] * P[k][j];
                }
            }
        }
        for (i = 0; i < FSW_EKF_N; ++i) {
            for (j = 0; j < FSW_EKF_N; ++j) {
                Pn[i][j] = r * (K[i][0] * K[j][0] + K[i][1] * K[j][1] + K[i][2] * K[j][2]);
                for (k = 0; k < FSW_EKF_N; ++k) {
                    Pn[i][j] += T[i][k] * IKH[j][k];
                }
            }
        }
        /* a sample on the prediction (zero innovation): the update moves P, not the state */
        bo = fsw_vec3(FSW_C(12e-6), FSW_C(-25e-6), FSW_C(31e-6));
        {
            fsw_vec3_t bpf = fsw_quat_rotate(&s->q_body_orb, &bo);
            for (a = 0; a < 3; ++a) {
                bm.v[a] = bpf.v[a] + s->bias_uT.v[a] * FSW_C(1e-6);
            }
        }
        assert_int_equal(fsw_ekf_update(s, &bm, &bo, NULL), FSW_OK);
        for (i = 0; i < FSW_EKF_N; ++i) {
            scale = fmax(scale, fabs(P[i][i]));
        }
        for (i = 0; i < FSW_EKF_N; ++i) {
            for (j = 0; j < FSW_EKF_N; ++j) {
                const double d = fabs((double)s->P[i][j] - Pn[i][j]) / sqrt(fmax(P[i][i] * P[j][j], 1e-300));
                worst = fmax(worst, d);
            }
        }
        print_message("  %s gain (beta %.1f): worst |P+ - Joseph| %.2e of sqrt(P_ii P_jj)\n",
                      pass == 0 ? "optimal" : "underweighted", beta, worst);
        assert_true(worst < TOL_JOSEPH);
    }
    free(s);
}

/* White disturbance torque on top of the constant 1e-7 N m: the paper's
 * "Gaussian 5e-7 N m" drawn anew every 1 s period (the simulator's
 * const_gaussian case) is a white torque of PSD sigma^2 dt = 2.5e-13
 * N^2 m^2 s: 1e-4 rad/s^2 of angular-acceleration noise per axis on the z
 * axis, which wipes out the dynamics that reveal the rotation about the
 * field. Three levels, with q_torque set to match: at 2.5e-15 every seed
 * converges; at 2.5e-15 and 2.5e-14 the median error of the second half is
 * below 2 deg with at least 90 % of the per-axis errors inside 3 sigma
 * (whether or not the 30-minute CONVERGED test is passed: sigma hovers near
 * its 3 deg threshold at 2.5e-14); at 2.5e-13 the filter cannot converge and
 * must stay honest: never CONVERGED with an error beyond the 9 deg the status
 * promises. The printed figures are the ones quoted in docs/fsw-ekf.md. */

/* real.toml's structured disturbance states: a residual dipole (constant) and
 * the aerodynamic torque */
static void cfg_structured(fsw_ekf_config_t *c)
{
    cfg_default(c);
    c->dist_model = (uint8_t)FSW_EKF_DIST_DIPOLE;
    c->sigma0_tau_Nm = FSW_C(1e-2);
    c->q_tau_Nm2_s = FSW_C(0.0);
    c->dist2_model = (uint8_t)FSW_EKF_DIST_AERO;
    c->sigma0_dist2 = FSW_C(1e-6);
}

/* A residual dipole (5e-3 A m^2, ~1.5e-7 N m) and the aerodynamic torque of a
 * centre-of-pressure offset (F r = 4e-7 N m across the long axis) turn in body
 * axes with the field and with the flow direction. With the residual-dipole
 * and aerodynamic states the filter estimates both and the attitude stays at
 * near scenario A's accuracy (measured p95 2.0 deg against A's 0.4..0.5:
 * six more unknowns learned from a slow tumble, CONVERGED later, at ~5500 s);
 * with the constant-torque state instead (the default) the same truth never
 * converges, or is several times worse. */
static void test_structured_disturbance_states(void **st)
{
    static const scenario_t sc = {"", CTRL_OFF, 0.1, 0.0, 9000, 0.0, 0.0, 0.0, 0.0};
    fsw_ekf_config_t cs, cc;
    run_stats_t rs, rc;
    truth_t tr;
    ctrl_t ctrl;
    (void)st;
    cfg_structured(&cs);
    assert_int_equal(fsw_ekf_config_check(&cs), FSW_OK);
    cfg_default(&cc);
    {
        /* the same truth for both filters */
        const fsw_ekf_config_t *cfgs[2] = {&cs, &cc};
        run_stats_t *stats[2] = {&rs, &rc};
        int k;
        for (k = 0; k < 2; ++k) {
            scenario_truth(&sc, 5u, &tr);
            tr.m_res[2] = 5e-3;
            tr.aero_c[0] = 1e-7;
            tr.aero_c[1] = 4e-7;
            ctrl_init(&ctrl, sc.ctrl);
            run_ekf(&tr, cfgs[k], sc.cycles, 600, &ctrl, stats[k]);
        }
    }
    print_message("residual dipole + aerodynamic torque: structured states CONVERGED at %d s, p50 %.2f p95 %.2f deg, "
                  "in 3 sigma %.3f, dipole error %.1f %%, aero error %.1f %%; constant-torque state: CONVERGED at %d s, "
                  "p50 %.2f p95 %.2f deg, in 3 sigma %.3f\n",
                  rs.conv_cycle, rs.err_p50_deg, rs.err_p95_deg, rs.frac_in_3sigma, 100.0 * rs.dist_err_rel[0],
                  100.0 * rs.dist_err_rel[1], rc.conv_cycle, rc.err_p50_deg, rc.err_p95_deg, rc.frac_in_3sigma);
    assert_true(rs.conv_cycle >= 0);
    assert_true(rs.conv_cycle <= 7200);
    assert_true(rs.err_p95_deg < 2.5);
    assert_true(rs.frac_in_3sigma > 0.9);
    assert_true(rs.dist_err_rel[0] < 0.1);
    assert_true(rs.dist_err_rel[1] < 0.2);
    assert_true(rc.conv_cycle < 0 || rc.err_p95_deg > 2.0 * rs.err_p95_deg);
}

/* A box's aerodynamic torque scales with the area the flow sees: x1.41 between
 * a side face-on and edge-on (four times a roll turn), x3.4 from end-on to
 * broadside. The truth above with that scaling (a 10 x 10 x 34 cm box, 4e-7
 * N m across the long axis at broadside) and a roll of 1.5 deg/s about the long
 * axis, as the flight cycle flies with this filter: with the faces in its
 * configuration (aero_face_m2) the aerodynamic state is carried over to the
 * area of each step and learns the torque per unit area; without them it is a
 * random walk of the torque itself. The filter with the faces is more accurate
 * (p95) and consistent, and its state is the truth's torque at the area of the
 * last step. */
static void test_aero_state_scaled_by_box_area(void **st)
{
    static const scenario_t sc = {"", CTRL_OFF, 0.1, 0.0, 9000, 0.0, 0.0, 0.0, 0.0};
    static const double faces[3] = {0.034, 0.034, 0.01};
    fsw_ekf_config_t cf, cn;
    run_stats_t rf, rn;
    truth_t tr;
    ctrl_t ctrl;
    const fsw_ekf_config_t *cfgs[2] = {&cf, &cn};
    run_stats_t *stats[2] = {&rf, &rn};
    int k, i;
    (void)st;
    cfg_structured(&cf);
    cf.q_dist2 = FSW_C(1e-18);
    cn = cf;
    for (i = 0; i < 3; ++i) {
        cf.aero_face_m2.v[i] = (fsw_real_t)faces[i];
    }
    assert_int_equal(fsw_ekf_config_check(&cf), FSW_OK);
    for (k = 0; k < 2; ++k) {
        scenario_truth(&sc, 5u, &tr);
        tr.m_res[2] = 5e-3;
        tr.aero_c[0] = 1e-7;
        tr.aero_c[1] = 4e-7;
        for (i = 0; i < 3; ++i) {
            tr.aero_face[i] = faces[i];
        }
        tr.aero_area_ref = faces[0];
        tr.w[2] += 1.5 * DEG;
        ctrl_init(&ctrl, sc.ctrl);
        run_ekf(&tr, cfgs[k], sc.cycles, 600, &ctrl, stats[k]);
    }
    print_message("box-scaled aerodynamic torque, rolling: with the faces CONVERGED at %d s, p50 %.2f p95 %.2f deg, "
                  "in 3 sigma %.3f; without: CONVERGED at %d s, p50 %.2f p95 %.2f deg, in 3 sigma %.3f\n",
                  rf.conv_cycle, rf.err_p50_deg, rf.err_p95_deg, rf.frac_in_3sigma, rn.conv_cycle, rn.err_p50_deg,
                  rn.err_p95_deg, rn.frac_in_3sigma);
    assert_true(rf.conv_cycle >= 0);
    assert_true(rf.frac_in_3sigma > 0.9);
    assert_true(rn.conv_cycle < 0 || rf.err_p95_deg < 0.5 * rn.err_p95_deg);
}

/* Without faces, or without an aerodynamic state, the rescaling is off: it
 * records no area, so it never scales (that the filter's results then keep
 * their bits is held by the SIL runs' timeseries, docs/fsw-ekf.md); with
 * faces, a predict carries the
 * aerodynamic block over to the new area, r = A_now / A_last, the state times r
 * and the block's covariance rows and columns times r. */
/* One predict of b against a copy (ref) without faces whose aerodynamic state and
 * its rows and columns of P were scaled by r by hand: equal, bit for bit. */
static void predict_against_hand_scaled(fsw_ekf_state_t *b, fsw_ekf_state_t *ref, const fsw_orbit_frame_t *fr,
                                        fsw_real_t r)
{
    int i, j;
    *ref = *b;
    ref->cfg.aero_face_m2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    for (i = 0; i < 3; ++i) {
        ref->dist2.v[i] *= r;
    }
    /* P is symmetric (the filter writes each entry with its mirror): rows and columns times r
     * are the cross terms times r and the block's own times r^2 */
    for (i = 0; i < FSW_EKF_N; ++i) {
        for (j = 0; j < FSW_EKF_N; ++j) {
            assert_true(ref->P[i][j] == ref->P[j][i]);
        }
    }
    for (i = 0; i < FSW_EKF_N; ++i) {
        for (j = 0; j < 3; ++j) {
            if (i >= FSW_EKF_IX_DIST2) {
                ref->P[i][FSW_EKF_IX_DIST2 + j] *= r * r;
            } else {
                ref->P[i][FSW_EKF_IX_DIST2 + j] *= r;
                ref->P[FSW_EKF_IX_DIST2 + j][i] = ref->P[i][FSW_EKF_IX_DIST2 + j];
            }
        }
    }
    assert_int_equal(fsw_ekf_predict(b, NULL, fr, FSW_C(1.0), NULL), FSW_OK);
    assert_int_equal(fsw_ekf_predict(ref, NULL, fr, FSW_C(1.0), NULL), FSW_OK);
    for (i = 0; i < 3; ++i) {
        assert_true(b->dist2.v[i] == ref->dist2.v[i]);
    }
    for (i = 0; i < FSW_EKF_N; ++i) {
        for (j = 0; j < FSW_EKF_N; ++j) {
            assert_true(b->P[i][j] == ref->P[i][j]);
        }
    }
}

static void test_aero_rescale_change_of_variables(void **st)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t *a = malloc(sizeof *a), *b = malloc(sizeof *b);
    const fsw_vec3_t ax = fsw_vec3(FSW_C(0.3), FSW_C(-0.5), FSW_C(0.8));
    const fsw_quat_t q = fsw_quat_from_axis_angle(&ax, FSW_C(0.7));
    fsw_vec3_t w = fsw_vec3(FSW_C(0.001), FSW_C(-0.002), FSW_C(0.026));
    fsw_orbit_frame_t fr;
    int i;
    (void)st;
    assert_non_null(a);
    assert_non_null(b);
    memset(&fr, 0, sizeof fr);
    fr.omega0_rad_s = FSW_C(0.00115);
    fr.n2_rad2_s2 = FSW_C(0.00115) * FSW_C(0.00115);
    cfg_structured(&c);
    assert_int_equal(fsw_ekf_init(a, &c), FSW_OK);
    assert_int_equal(fsw_ekf_seed(a, &q, &w, FSW_C(0.02), FSW_C(1e-3)), FSW_OK);
    for (i = 0; i < 3; ++i) {
        a->dist2.v[i] = FSW_C(0.1) * (fsw_real_t)(i + 1);
        a->P[FSW_EKF_IX_ATT + i][FSW_EKF_IX_DIST2 + i] = a->P[FSW_EKF_IX_DIST2 + i][FSW_EKF_IX_ATT + i] = FSW_C(1e-5);
    }
    *b = *a;
    for (i = 0; i < 3; ++i) {
        b->cfg.aero_face_m2.v[i] = FSW_C(0.034);
    }
    b->cfg.aero_face_m2.v[2] = FSW_C(0.01);
    /* without faces: nothing changes (the same call sequence, bit for bit) */
    {
        fsw_ekf_state_t *a2 = malloc(sizeof *a2);
        assert_non_null(a2);
        *a2 = *a;
        a2->cfg.dist2_model = (uint8_t)FSW_EKF_DIST_NONE; /* no AERO state: off as well */
        assert_true(a->aero_ref_m2 == FSW_C(0.0));
        assert_int_equal(fsw_ekf_predict(a, NULL, &fr, FSW_C(1.0), NULL), FSW_OK);
        assert_true(a->aero_ref_m2 == FSW_C(0.0));
        assert_int_equal(fsw_ekf_predict(a2, NULL, &fr, FSW_C(1.0), NULL), FSW_OK);
        assert_true(a2->aero_ref_m2 == FSW_C(0.0));
        free(a2);
    }
    /* the first predict with faces records the area and scales nothing */
    {
        fsw_ekf_state_t *ref = malloc(sizeof *ref);
        fsw_real_t area0, area1, r;
        const fsw_mat3_t A0 = fsw_quat_to_dcm(&b->q_body_orb);
        assert_non_null(ref);
        area0 = FSW_C(0.034) * (fsw_real_t)fabs(A0.m[0][0]) + FSW_C(0.034) * (fsw_real_t)fabs(A0.m[1][0]) +
                FSW_C(0.01) * (fsw_real_t)fabs(A0.m[2][0]);
        *ref = *b;
        ref->cfg.aero_face_m2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        assert_int_equal(fsw_ekf_predict(b, NULL, &fr, FSW_C(1.0), NULL), FSW_OK);
        assert_int_equal(fsw_ekf_predict(ref, NULL, &fr, FSW_C(1.0), NULL), FSW_OK);
        assert_true(fabs((double)(b->aero_ref_m2 - area0)) < 1e-7);
        for (i = 0; i < 3; ++i) {
            assert_true(b->dist2.v[i] == ref->dist2.v[i]);
        }
        /* the second scales the block by the area ratio before it propagates: the
         * same as propagating a copy whose block was scaled by hand */
        {
            const fsw_mat3_t A1 = fsw_quat_to_dcm(&b->q_body_orb);
            area1 = FSW_C(0.034) * (fsw_real_t)fabs(A1.m[0][0]) + FSW_C(0.034) * (fsw_real_t)fabs(A1.m[1][0]) +
                    FSW_C(0.01) * (fsw_real_t)fabs(A1.m[2][0]);
        }
        r = area1 / b->aero_ref_m2;
        assert_true(fabs((double)r - 1.0) > 1e-4); /* the roll moved the area */
        predict_against_hand_scaled(b, ref, &fr, r);
        /* the density factor multiplies the area: with 1.5 set, the next predict scales by
         * 1.5 A_now / A_last; a refused factor (NaN, inf, 0, negative, beyond 1e4) is kept */
        {
            static const double bad[] = {0.0, -1.0, 2e4, 5e-5};
            const fsw_mat3_t A2 = fsw_quat_to_dcm(&b->q_body_orb);
            const fsw_real_t area2 = FSW_C(0.034) * (fsw_real_t)fabs(A2.m[0][0]) +
                                     FSW_C(0.034) * (fsw_real_t)fabs(A2.m[1][0]) +
                                     FSW_C(0.01) * (fsw_real_t)fabs(A2.m[2][0]);
            assert_true(b->aero_rho_rel == FSW_C(1.0));
            assert_int_equal(fsw_ekf_set_density(b, FSW_C(1.5)), FSW_OK);
            for (i = 0; i < 6; ++i) {
                const double v = (i < 4) ? bad[i] : (i == 4) ? test_nan() : test_inf();
                assert_int_equal(fsw_ekf_set_density(b, (fsw_real_t)v), FSW_ERR_INPUT);
            }
            assert_int_equal(fsw_ekf_set_density(NULL, FSW_C(1.0)), FSW_ERR_NULL);
            assert_true(b->aero_rho_rel == FSW_C(1.5));
            r = area2 * FSW_C(1.5) / b->aero_ref_m2;
            predict_against_hand_scaled(b, ref, &fr, r);
            assert_true(b->aero_ref_m2 == area2 * FSW_C(1.5));
        }
        free(ref);
    }
    /* a plate seen edge-on (a face across z only, the flow along x): below 5 % of the face nothing
     * is scaled and the last area is kept (the predict leaves a disturbance mean as it is) */
    {
        const fsw_real_t keep = b->aero_ref_m2;
        const fsw_vec3_t p0 = b->dist2;
        b->cfg.aero_face_m2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.01));
        b->q_body_orb = fsw_quat_identity();
        assert_int_equal(fsw_ekf_predict(b, NULL, &fr, FSW_C(1.0), NULL), FSW_OK);
        assert_true(b->aero_ref_m2 == keep);
        assert_true(memcmp(&b->dist2, &p0, sizeof p0) == 0);
    }
    free(a);
    free(b);
}

/* The drag-sign test (fsw-ekf.md, "Health"): the aerodynamic state p = F_drag
 * r_cp can only point along the centre-of-pressure offset. The same truth as
 * above (p along (1, 4, 0) 1e-7 N m) is estimated with the true direction and
 * the test off, with the true direction, with it reversed, and reversed with
 * the test off: with the true direction the test never fires and the run is
 * the one without it (the same CONVERGED second, resets, p95 and worst
 * error); with the reversed one the converged
 * filter's state contradicts it and the test resets the filter. */
static void test_drag_sign_test(void **st)
{
    static const scenario_t sc = {"", CTRL_OFF, 0.1, 0.0, 9000, 0.0, 0.0, 0.0, 0.0};
    const double u[3] = {1.0 / sqrt(17.0), 4.0 / sqrt(17.0), 0.0};
    run_stats_t rs[4];
    fsw_ekf_config_t c;
    truth_t tr;
    ctrl_t ctrl;
    int k, i;
    (void)st;
    for (k = 0; k < 4; ++k) {
        cfg_structured(&c);
        for (i = 0; i < 3; ++i) {
            /* 1 cm: k = 0 and 1 the truth's direction, 2 and 3 reversed */
            c.aero_cp_m.v[i] = (fsw_real_t)((k < 2) ? 0.01 * u[i] : -0.01 * u[i]);
        }
        if (k == 0 || k == 3) {
            c.aero_sign_updates = 0; /* the test off */
        }
        assert_int_equal(fsw_ekf_config_check(&c), FSW_OK);
        scenario_truth(&sc, 5u, &tr);
        tr.m_res[2] = 5e-3;
        tr.aero_c[0] = 1e-7;
        tr.aero_c[1] = 4e-7;
        ctrl_init(&ctrl, sc.ctrl);
        run_ekf(&tr, &c, sc.cycles, 600, &ctrl, &rs[k]);
    }
    print_message("drag-sign test: true direction, off: CONVERGED at %d s, p95 %.2f deg, %u resets; true direction: %u resets "
                  "(%u by the test); reversed: %u by the test, CONVERGED at %d s; reversed, off: %u by it\n",
                  rs[0].conv_cycle, rs[0].err_p95_deg, rs[0].resets, rs[1].resets, rs[1].sign_resets,
                  rs[2].sign_resets, rs[2].conv_cycle, rs[3].sign_resets);
    assert_true(rs[0].conv_cycle >= 0 && rs[0].err_p95_deg < 2.5);
    assert_int_equal(rs[1].sign_resets, 0u);
    assert_int_equal(rs[1].conv_cycle, rs[0].conv_cycle);
    assert_int_equal(rs[1].resets, rs[0].resets);
    assert_true(rs[1].err_p95_deg == rs[0].err_p95_deg && rs[1].err_max_deg == rs[0].err_max_deg);
    assert_true(rs[2].sign_resets >= 1u);
    assert_int_equal(rs[3].sign_resets, 0u);
}

/* The health step of every update (fsw_ekf_internal.h), driven here directly: the rule below is its
 * subject, and a whole filter run cannot hold an attitude right while its aerodynamic state is wrong. */
bool fsw_ekf_health(fsw_ekf_state_t *s, fsw_real_t nis, uint32_t *faults);

/* A seeded filter past its trial, its aerodynamic state (dist2) at -0.4 uN m along r_cp = u with a
 * variance of 1e-4 (uN m)^2 and no correlation: 3 sigma is 0.03, so every update fails the test. */
static void against_r_cp(fsw_ekf_state_t *s, const double u[3])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        s->dist2.v[i] = (fsw_real_t)(-0.4 * u[i]);
        for (j = 0; j < FSW_EKF_N; ++j) {
            s->P[FSW_EKF_IX_DIST2 + i][j] = FSW_C(0.0);
            s->P[j][FSW_EKF_IX_DIST2 + i] = FSW_C(0.0);
        }
        s->P[FSW_EKF_IX_DIST2 + i][FSW_EKF_IX_DIST2 + i] = FSW_C(1e-4);
    }
}

/* Before a hypothesis has been CONVERGED, the drag-sign test's first failure restarts the aerodynamic
 * state alone (its size along r_cp with drag's sign, its initial variance, uncorrelated; no reset),
 * and its second failure resets the filter. Once CONVERGED (a confident slip) the first failure
 * resets, as every failure did before the restart. Each failure is aero_sign_updates + 1 updates. */
static void test_drag_sign_restarts_the_aero_state(void **st)
{
    fsw_ekf_state_t *s = malloc(sizeof *s);
    fsw_ekf_config_t c;
    const double u[3] = {1.0 / sqrt(17.0), 4.0 / sqrt(17.0), 0.0};
    const fsw_quat_t q = fsw_quat_identity();
    const fsw_vec3_t w = fsw_vec3(FSW_C(0.0), FSW_C(-1.1e-3), FSW_C(0.0));
    uint32_t faults;
    int pass, k, i, j;
    (void)st;
    assert_non_null(s);
    cfg_structured(&c);
    for (i = 0; i < 3; ++i) {
        c.aero_cp_m.v[i] = (fsw_real_t)(0.01 * u[i]);
    }
    for (pass = 0; pass < 2; ++pass) {
        assert_int_equal(fsw_ekf_init(s, &c), FSW_OK);
        assert_int_equal(fsw_ekf_seed(s, &q, &w, FSW_C(0.01), FSW_C(1e-4)), FSW_OK);
        s->status = (uint8_t)((pass == 0) ? FSW_EKF_CONVERGING : FSW_EKF_CONVERGED);
        s->converged_once = pass == 1;
        s->phase_updates = (uint16_t)(c.trial_updates + 1u);
        against_r_cp(s, u);
        for (k = 0; k <= (int)c.aero_sign_updates; ++k) {
            faults = 0u;
            assert_false(s->aero_restarted || s->n_sign_resets > 0u);
            (void)fsw_ekf_health(s, FSW_C(3.0), &faults);
        }
        if (pass == 1) { /* CONVERGED: the first failure resets */
            assert_int_equal(s->n_aero_restarts, 0u);
            assert_int_equal(s->n_sign_resets, 1u);
            assert_false(s->seeded);
            assert_true((faults & FSW_FAULT_EKF_DIVERGED) != 0u);
            continue;
        }
        /* the first failure: the state restarted, the filter kept */
        assert_true(s->seeded && s->aero_restarted);
        assert_int_equal(s->n_aero_restarts, 1u);
        assert_int_equal(s->n_resets, 0u);
        assert_int_equal(faults, 0u);
        for (i = 0; i < 3; ++i) {
            assert_true(fabs((double)s->dist2.v[i] - 0.4 * u[i]) < 1e-6);
            for (j = 0; j < FSW_EKF_N; ++j) {
                const bool in_block = j >= FSW_EKF_IX_DIST2;
                const double want = (in_block && j - FSW_EKF_IX_DIST2 == i) ? 1.0 : 0.0; /* (1e-6 N m)^2 in uN m */
                assert_true(fabs((double)s->P[FSW_EKF_IX_DIST2 + i][j] - want) < 1e-6);
                assert_true(fabs((double)s->P[j][FSW_EKF_IX_DIST2 + i] - want) < 1e-6);
            }
        }
        /* the second: a reset */
        against_r_cp(s, u);
        for (k = 0; k <= (int)c.aero_sign_updates && s->seeded; ++k) {
            faults = 0u;
            (void)fsw_ekf_health(s, FSW_C(3.0), &faults);
        }
        assert_int_equal(k, (int)c.aero_sign_updates + 1);
        assert_false(s->seeded);
        assert_int_equal(s->n_sign_resets, 1u);
        assert_int_equal(s->n_aero_restarts, 1u);
        assert_true((faults & FSW_FAULT_EKF_DIVERGED) != 0u);
    }
    free(s);
}

/* A divergence reset keeps the structured disturbance states as the next
 * seed's means: the residual dipole as it was, the aerodynamic state as its
 * size along aero_cp_m with drag's sign; a constant torque, a state outside
 * its envelope or an aerodynamic state without a known offset restart at 0. */
static void diverge_and_reseed(fsw_ekf_state_t *s, const fsw_vec3_t *p1, const fsw_vec3_t *p2)
{
    const fsw_vec3_t b = fsw_vec3(FSW_C(2e-5), FSW_C(1e-5), FSW_C(3e-5));
    const fsw_vec3_t zero = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    uint32_t faults = 0;
    assert_int_equal(fsw_ekf_update(s, &b, &b, &faults), FSW_OK); /* seeds */
    assert_true(s->seeded);
    s->tau_uNm = *p1;
    s->dist2 = *p2;
    s->omega_rad_s = fsw_vec3(FSW_C(1.0), FSW_C(0.0), FSW_C(0.0)); /* beyond rate_max: divergence */
    (void)fsw_ekf_predict(s, &zero, NULL, FSW_C(1.0), &faults);
    assert_true((faults & FSW_FAULT_EKF_DIVERGED) != 0u);
    assert_false(s->seeded);
    assert_int_equal(fsw_ekf_update(s, &b, &b, &faults), FSW_OK); /* the next seed */
    assert_true(s->seeded);
}

static void test_reset_keeps_structured_disturbances(void **st)
{
    const fsw_vec3_t dip = fsw_vec3(FSW_C(1.0), FSW_C(-2.0), FSW_C(4.0));    /* mA m^2 */
    const fsw_vec3_t aero = fsw_vec3(FSW_C(0.1), FSW_C(0.2), FSW_C(0.3));    /* uN m: against -z */
    fsw_ekf_config_t c;
    fsw_ekf_state_t *s = malloc(sizeof *s);
    (void)st;
    assert_non_null(s);
    cfg_structured(&c);
    c.aero_cp_m = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(-0.01));
    assert_int_equal(fsw_ekf_init(s, &c), FSW_OK);
    diverge_and_reseed(s, &dip, &aero);
    assert_true(s->tau_uNm.v[0] == dip.v[0] && s->tau_uNm.v[1] == dip.v[1] && s->tau_uNm.v[2] == dip.v[2]);
    assert_true(s->dist2.v[0] == FSW_C(0.0) && s->dist2.v[1] == FSW_C(0.0));
    assert_true(fabs((double)s->dist2.v[2] + 0.3) < 1e-6);  /* |p . c| along c = -z */
    /* the covariance restarts at sigma0: the kept values are means, not knowledge */
    assert_true(fabs(sqrt((double)s->P[9][9]) - 10.0) < 1e-3 && fabs(sqrt((double)s->P[12][12]) - 1.0) < 1e-4);
    /* outside its envelope (|dipole| > dipole_max 1 A m^2): not kept; offset unknown: aero not kept */
    s->cfg.aero_cp_m = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    {
        const fsw_vec3_t big = fsw_vec3(FSW_C(2000.0), FSW_C(0.0), FSW_C(0.0));
        diverge_and_reseed(s, &big, &aero);
    }
    assert_true(s->tau_uNm.v[0] == FSW_C(0.0) && s->dist2.v[2] == FSW_C(0.0));
    /* a constant-torque state restarts at zero (the paper's filter, as before) */
    cfg_default(&c);
    assert_int_equal(fsw_ekf_init(s, &c), FSW_OK);
    {
        const fsw_vec3_t tau = fsw_vec3(FSW_C(0.3), FSW_C(0.1), FSW_C(-0.2));
        diverge_and_reseed(s, &tau, &tau);
    }
    assert_true(s->tau_uNm.v[0] == FSW_C(0.0) && s->tau_uNm.v[2] == FSW_C(0.0));
    free(s);
}

static void test_white_disturbance_levels(void **st)
{
    static const double psd[] = {2.5e-15, 2.5e-14, 2.5e-13};
    const int nseeds = seeds_from_env(3);
    size_t l;
    (void)st;
    for (l = 0; l < sizeof psd / sizeof psd[0]; ++l) {
        fsw_ekf_config_t c;
        double *p50 = malloc(sizeof(double) * (size_t)nseeds), *lerr = malloc(sizeof(double) * (size_t)nseeds);
        double *lsig = malloc(sizeof(double) * (size_t)nseeds), *lin3 = malloc(sizeof(double) * (size_t)nseeds);
        int seed, nconv = 0, false_conv = 0;
        assert_non_null(p50);
        assert_non_null(lerr);
        assert_non_null(lsig);
        assert_non_null(lin3);
        cfg_default(&c);
        c.q_torque_Nm2_s = (fsw_real_t)psd[l];
        for (seed = 1; seed <= nseeds; ++seed) {
            truth_t tr;
            ctrl_t ctrl;
            run_stats_t rs;
            static const scenario_t sc = {"", CTRL_BDOT_THEN_PD, 1.0, 1e-7, 10800, 0.0, 0.0, 0.0, 0.0};
            scenario_truth(&sc, 200u + (uint64_t)seed, &tr);
            tr.tau_sigma = sqrt(psd[l] / 1.0); /* held over each 1 s period */
            ctrl_init(&ctrl, sc.ctrl);
            run_ekf(&tr, &c, sc.cycles, 600, &ctrl, &rs);
            nconv += rs.conv_cycle >= 0 && rs.conv_cycle <= 9000;
            false_conv += rs.late_false_conv + (rs.conv_cycle >= 0 && rs.err_at_conv_deg > 9.0);
            p50[seed - 1] = rs.conv_cycle >= 0 ? rs.err_p50_deg : 1e9;
            lerr[seed - 1] = rs.late_err_p50_deg;
            lsig[seed - 1] = rs.late_sig_p50_deg;
            lin3[seed - 1] = rs.late_in3;
        }
        print_message("white torque PSD %.1e N^2 m^2 s (+1e-7 N m constant), %d seeds: %d CONVERGED by 9000 s; "
                      "median p50 after convergence %.2f deg; second half: median error %.1f deg, median "
                      "sigma_max %.1f deg, median 3-sigma fraction %.3f; false CONVERGED %d\n",
                      psd[l], nseeds, nconv, percentile(p50, (size_t)nseeds, 0.5),
                      percentile(lerr, (size_t)nseeds, 0.5), percentile(lsig, (size_t)nseeds, 0.5),
                      percentile(lin3, (size_t)nseeds, 0.5), false_conv);
        assert_int_equal(false_conv, 0);
        if (psd[l] < 1e-14) {
            assert_int_equal(nconv, nseeds);
        }
        if (psd[l] < 1e-13) {
            /* converged or not, the estimate is good and honest */
            assert_true(percentile(lerr, (size_t)nseeds, 0.5) < 2.0);
            assert_true(percentile(lin3, (size_t)nseeds, 0.5) >= 0.9);
        }
        free(p50);
        free(lerr);
        free(lsig);
        free(lin3);
    }
}

/* ------------------------------------------------- covariance health */

static void snapshot_est(const fsw_ekf_state_t *s, fsw_ekf_state_t *snap)
{
    memcpy(snap, s, sizeof *snap);
}

/* q, omega, bias, torque and P bit for bit */
static int est_equal(const fsw_ekf_state_t *a, const fsw_ekf_state_t *b)
{
    return memcmp(&a->q_body_orb, &b->q_body_orb, sizeof a->q_body_orb) == 0 &&
           memcmp(&a->omega_rad_s, &b->omega_rad_s, sizeof a->omega_rad_s) == 0 &&
           memcmp(&a->bias_uT, &b->bias_uT, sizeof a->bias_uT) == 0 &&
           memcmp(&a->tau_uNm, &b->tau_uNm, sizeof a->tau_uNm) == 0 && memcmp(a->P, b->P, sizeof a->P) == 0;
}

/* Long runs with random dipoles redrawn every second, rates up to a few
 * deg/s, 2 % outliers, 1 % NaN/inf samples, 5 % dropped samples:
 * after every call P is exactly symmetric and Cholesky-positive-definite,
 * and the state stays finite. */
/* The default second disturbance state (NONE) stays out of P: zero off its diagonal and zero itself, which
 * is what lets predict and update leave its three states out of the matrix work. */
static bool inactive_dist2_decoupled(const fsw_ekf_state_t *s)
{
    int i, j;
    for (i = FSW_EKF_IX_DIST2; i < FSW_EKF_N; ++i) {
        for (j = 0; j < FSW_EKF_N; ++j) {
            if (j != i && (s->P[i][j] != FSW_C(0.0) || s->P[j][i] != FSW_C(0.0))) {
                return false;
            }
        }
        if (s->dist2.v[i - FSW_EKF_IX_DIST2] != FSW_C(0.0)) {
            return false;
        }
    }
    return true;
}

static void test_covariance_spd_over_long_random_runs(void **st)
{
    fsw_ekf_config_t c;
    int seed, n_checks = 0;
    uint32_t injected = 0, counted = 0;
    (void)st;
    cfg_default(&c);
    assert_int_equal(c.dist2_model, FSW_EKF_DIST_NONE);
    for (seed = 1; seed <= 3; ++seed) {
        truth_t tr;
        ctrl_t ctrl;
        fsw_ekf_state_t *s = malloc(sizeof *s);
        fsw_field_config_t fc;
        int k, i;
        assert_non_null(s);
        truth_default(&tr, 100u + (uint64_t)seed);
        for (i = 0; i < 3; ++i) {
            tr.w[i] = 1.5 * DEG * nrand(&tr.rng);
        }
        tr.tau_const[0] = 2e-7;
        ctrl_init(&ctrl, CTRL_RANDOM);
        /* random known torques up to 1.5e-6 N m, redrawn every second */
        ctrl.m_max = 0.05;
        field_cfg_for(&tr, &fc);
        assert_int_equal(fsw_ekf_init(s, &c), FSW_OK);
        for (k = 0; k < 6000; ++k) {
            double bm[3], bt[3], m[3];
            const double u = urand(&tr.rng);
            fsw_vec3_t bmv, bo, mv3;
            fsw_orbit_frame_t fr;
            uint32_t faults = 0;
            truth_mag(&tr, bm, bt);
            flight_inputs(&tr, &fc, &fr, &bo);
            if (u < 0.02) {
                for (i = 0; i < 3; ++i) {
                    bm[i] += 15e-6 * nrand(&tr.rng);
                }
                if (s->seeded && s->sigma_att_max_rad < FSW_C(0.05)) {
                    injected++;
                }
            } else if (u < 0.025) {
                bm[k % 3] = NAN;
            } else if (u < 0.03) {
                bm[(k + 1) % 3] = (k & 1) ? INFINITY : -INFINITY;
            }
            bmv = fv(bm);
            if (u < 0.03 || u >= 0.08) { /* 5 % of the cycles have no sample */
                const uint32_t before = s->n_outliers;
                const bool confident = s->seeded && s->sigma_att_max_rad < FSW_C(0.05);
                (void)fsw_ekf_update(s, &bmv, &bo, &faults);
                if (u < 0.02 && confident) {
                    counted += s->n_outliers - before;
                }
                if (s->seeded) {
                    assert_true(fsw_ekf_covariance_spd(s));
                    n_checks++;
                }
            }
            ctrl_dipole(&ctrl, &tr, bm, m);
            mv3 = fv(m);
            (void)fsw_ekf_predict(s, &mv3, &fr, FSW_C(1.0), &faults);
            if (s->seeded) {
                assert_true(fsw_ekf_covariance_spd(s));
                assert_true(fsw_quat_isfinite(&s->q_body_orb) && fsw_vec3_isfinite(&s->omega_rad_s));
                assert_true(inactive_dist2_decoupled(s));
                n_checks++;
            }
            truth_step(&tr, m, 1.0);
        }
        print_message("random run %d: status %d, %u outliers gated, %u input rejects, %u resets\n", seed, s->status,
                      s->n_outliers, s->n_input_rejects, s->n_resets);
        assert_true(s->n_input_rejects > 0);
        free(s);
    }
    print_message("%d SPD checks passed; %u of %u 15 uT spikes injected while sigma_att < 3 deg were gated\n", n_checks,
                  counted, injected);
    /* a 15 uT (1 sigma per axis) spike is ~50 sigma_B: it can hide only when it
     * happens to lie along the predicted field; allow 5 % slipping through */
    assert_true(injected >= 50u);
    assert_true(counted * 100u >= injected * 95u);
}

/* A converged filter on scenario A, and the inputs of its next cycle. */
static void converge_slow_tumble(truth_t *tr, fsw_ekf_state_t *s, fsw_field_config_t *fc, uint64_t seed)
{
    static const scenario_t sc = {"", CTRL_OFF, 0.1, 1e-7, 0, 0.0, 0.0, 0.0, 0.0};
    fsw_ekf_config_t c;
    int k;
    cfg_default(&c);
    scenario_truth(&sc, seed, tr);
    field_cfg_for(tr, fc);
    assert_int_equal(fsw_ekf_init(s, &c), FSW_OK);
    for (k = 0; k < 9000 && s->status != FSW_EKF_CONVERGED; ++k) {
        double bm[3], bt[3];
        const double m[3] = {0.0, 0.0, 0.0};
        fsw_vec3_t bmv, bo, zero = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        fsw_orbit_frame_t fr;
        truth_mag(tr, bm, bt);
        flight_inputs(tr, fc, &fr, &bo);
        bmv = fv(bm);
        (void)fsw_ekf_update(s, &bmv, &bo, NULL);
        (void)fsw_ekf_predict(s, &zero, &fr, FSW_C(1.0), NULL);
        truth_step(tr, m, 1.0);
    }
    assert_int_equal(s->status, FSW_EKF_CONVERGED);
}

static void test_bad_measurements_rejected_state_untouched(void **st)
{
    truth_t tr;
    fsw_field_config_t fc;
    fsw_ekf_state_t *s = malloc(sizeof *s), *snap = malloc(sizeof *snap);
    double bm[3], bt[3];
    fsw_vec3_t bo, good;
    fsw_orbit_frame_t fr;
    const fsw_real_t nan = (fsw_real_t)NAN, inf = (fsw_real_t)INFINITY;
    size_t i;
    (void)st;
    assert_non_null(s);
    assert_non_null(snap);
    converge_slow_tumble(&tr, s, &fc, 11u);
    truth_mag(&tr, bm, bt);
    flight_inputs(&tr, &fc, &fr, &bo);
    good = fv(bm);
    {
        const fsw_vec3_t bad[] = {
            fsw_vec3(nan, good.v[1], good.v[2]), fsw_vec3(good.v[0], inf, good.v[2]),
            fsw_vec3(good.v[0], good.v[1], -inf), fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0)),
            fsw_vec3(FSW_C(1e-3), FSW_C(0.0), FSW_C(0.0)),  /* 1000 uT: beyond any LEO field */
            fsw_vec3(FSW_C(1e-6), FSW_C(1e-6), FSW_C(0.0)), /* 1.4 uT: below */
        };
        for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
            uint32_t faults = 0;
            const uint32_t rejects = s->n_input_rejects;
            snapshot_est(s, snap);
            assert_int_equal(fsw_ekf_update(s, &bad[i], &bo, &faults), FSW_ERR_INPUT);
            assert_true(est_equal(s, snap));
            assert_int_equal(s->status, snap->status);
            assert_true(s->nis_avg == snap->nis_avg && s->n_updates == snap->n_updates &&
                        s->n_outliers == snap->n_outliers);
            assert_int_equal(s->n_input_rejects, rejects + 1u);
            assert_true((faults & FSW_FAULT_MAG_INVALID) != 0u);
            /* a bad model field (GNSS fault upstream) is rejected the same way */
            faults = 0;
            snapshot_est(s, snap);
            assert_int_equal(fsw_ekf_update(s, &good, &bad[i], &faults), FSW_ERR_INPUT);
            assert_true(est_equal(s, snap));
            assert_true((faults & FSW_FAULT_MAG_INVALID) == 0u);
        }
        assert_int_equal(fsw_ekf_update(s, NULL, &bo, NULL), FSW_ERR_INPUT);
        assert_int_equal(fsw_ekf_update(s, &good, NULL, NULL), FSW_ERR_INPUT);
    }
    /* the filter is still healthy: the good sample is accepted */
    assert_int_equal(fsw_ekf_update(s, &good, &bo, NULL), FSW_OK);
    assert_int_equal(s->status, FSW_EKF_CONVERGED);
    free(s);
    free(snap);
}

static void test_outlier_gated_and_counted(void **st)
{
    truth_t tr;
    fsw_field_config_t fc;
    fsw_ekf_state_t *s = malloc(sizeof *s), *snap = malloc(sizeof *snap);
    double bm[3], bt[3];
    fsw_vec3_t bo, spiked, good;
    fsw_orbit_frame_t fr;
    uint32_t faults = 0;
    (void)st;
    assert_non_null(s);
    assert_non_null(snap);
    converge_slow_tumble(&tr, s, &fc, 12u);
    truth_mag(&tr, bm, bt);
    flight_inputs(&tr, &fc, &fr, &bo);
    good = fv(bm);
    /* 5 uT across the field: ~17 sigma_B, NIS ~ 280 against the 16.3 gate */
    {
        double u[3], e[3] = {1.0, 0.0, 0.0}, n;
        int i;
        cross(bm, e, u);
        n = norm3(u);
        for (i = 0; i < 3; ++i) {
            u[i] = bm[i] + 5e-6 * u[i] / n;
        }
        spiked = fv(u);
    }
    snapshot_est(s, snap);
    assert_int_equal(fsw_ekf_update(s, &spiked, &bo, &faults), FSW_OK);
    assert_true((faults & FSW_FAULT_EKF_OUTLIER) != 0u);
    assert_int_equal(s->n_outliers, snap->n_outliers + 1u);
    assert_int_equal(s->n_updates, snap->n_updates);
    assert_true(est_equal(s, snap));
    assert_true(s->nis_last > s->cfg.gate_nis);
    print_message("5 uT spike across the field: NIS %.0f (gate %.2f)\n", (double)s->nis_last, (double)s->cfg.gate_nis);
    /* the next good sample goes through */
    faults = 0;
    assert_int_equal(fsw_ekf_update(s, &good, &bo, &faults), FSW_OK);
    assert_int_equal(faults & FSW_FAULT_EKF_OUTLIER, 0u);
    assert_int_equal(s->n_updates, snap->n_updates + 1u);
    free(s);
    free(snap);
}

static void test_predict_bad_inputs(void **st)
{
    truth_t tr;
    fsw_field_config_t fc;
    fsw_ekf_state_t *s = malloc(sizeof *s), *a = malloc(sizeof *a), *b = malloc(sizeof *b);
    fsw_orbit_frame_t fr, bad_fr;
    fsw_vec3_t bo, zero = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    fsw_vec3_t nanm = fsw_vec3((fsw_real_t)NAN, FSW_C(0.1), FSW_C(0.0));
    fsw_vec3_t m = fsw_vec3(FSW_C(0.0), FSW_C(0.1), FSW_C(0.0));
    const fsw_real_t bad_dt[] = {(fsw_real_t)NAN, FSW_C(0.0), FSW_C(-1.0), FSW_C(10.5), (fsw_real_t)INFINITY};
    size_t i;
    (void)st;
    assert_non_null(s);
    assert_non_null(a);
    assert_non_null(b);
    converge_slow_tumble(&tr, s, &fc, 13u);
    flight_inputs(&tr, &fc, &fr, &bo);
    for (i = 0; i < sizeof bad_dt / sizeof bad_dt[0]; ++i) {
        snapshot_est(s, a);
        assert_int_equal(fsw_ekf_predict(s, &zero, &fr, bad_dt[i], NULL), FSW_ERR_INPUT);
        assert_true(est_equal(s, a));
    }
    /* NaN dipole component: propagated as 0 (what the actuator does), flagged */
    *a = *s;
    *b = *s;
    assert_int_equal(fsw_ekf_predict(a, &nanm, &fr, FSW_C(1.0), NULL), FSW_ERR_INPUT);
    assert_int_equal(fsw_ekf_predict(b, &m, &fr, FSW_C(1.0), NULL), FSW_OK);
    assert_true(est_equal(a, b));
    /* invalid or missing orbit: the last valid rates are used, flagged */
    *a = *s;
    *b = *s;
    bad_fr = fr;
    bad_fr.omega0_rad_s = (fsw_real_t)NAN;
    assert_int_equal(fsw_ekf_predict(a, &zero, &bad_fr, FSW_C(1.0), NULL), FSW_ERR_INPUT);
    assert_int_equal(fsw_ekf_predict(b, &zero, &fr, FSW_C(1.0), NULL), FSW_OK);
    assert_true(est_equal(a, b));
    *a = *s;
    assert_int_equal(fsw_ekf_predict(a, &zero, NULL, FSW_C(1.0), NULL), FSW_ERR_INPUT);
    assert_true(est_equal(a, b));
    /* a 3 s gap is propagated in 1 s sub-steps: same as three 1 s calls */
    *a = *s;
    *b = *s;
    assert_int_equal(fsw_ekf_predict(a, &zero, &fr, FSW_C(3.0), NULL), FSW_OK);
    for (i = 0; i < 3; ++i) {
        assert_int_equal(fsw_ekf_predict(b, &zero, &fr, FSW_C(1.0), NULL), FSW_OK);
    }
    assert_true(att_error_angle((double[4]){(double)a->q_body_orb.x, (double)a->q_body_orb.y,
                                            (double)a->q_body_orb.z, (double)a->q_body_orb.w},
                                &b->q_body_orb) < 1e-5);
    assert_int_equal(fsw_ekf_predict(NULL, &zero, &fr, FSW_C(1.0), NULL), FSW_ERR_NULL);
    free(s);
    free(a);
    free(b);
}

/* A converged filter whose measurements suddenly belong to a body turned by
 * 90 deg (an undetected sensor swap, or an estimate gone wrong): every sample
 * is gated, the run of rejections declares divergence within max_rejects + 1
 * cycles (FSW_FAULT_EKF_DIVERGED, status DIVERGED), and the filter
 * re-initialises from the field and converges again. */
static void test_divergence_detected_reset_and_recovery(void **st)
{
    truth_t tr;
    fsw_field_config_t fc;
    fsw_ekf_state_t *s = malloc(sizeof *s);
    int k, reset_at = -1, reconv_at = -1;
    (void)st;
    assert_non_null(s);
    converge_slow_tumble(&tr, s, &fc, 14u);
    {
        const double qx[4] = {sin(0.25 * PI), 0.0, 0.0, cos(0.25 * PI)};
        double qn[4];
        dq_mul(qx, tr.q, qn);
        memcpy(tr.q, qn, sizeof qn);
    }
    for (k = 0; k < 9000 && reconv_at < 0; ++k) {
        double bm[3], bt[3];
        const double m[3] = {0.0, 0.0, 0.0};
        fsw_vec3_t bmv, bo, zero = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        fsw_orbit_frame_t fr;
        uint32_t faults = 0;
        fsw_status_t r;
        truth_mag(&tr, bm, bt);
        flight_inputs(&tr, &fc, &fr, &bo);
        bmv = fv(bm);
        r = fsw_ekf_update(s, &bmv, &bo, &faults);
        if ((faults & FSW_FAULT_EKF_DIVERGED) != 0u) {
            assert_int_equal(r, FSW_ERR_NUMERIC);
            assert_int_equal(s->status, FSW_EKF_DIVERGED);
            assert_true(reset_at < 0);
            reset_at = k;
        }
        if (reset_at >= 0 && s->status == FSW_EKF_CONVERGED) {
            reconv_at = k;
        }
        (void)fsw_ekf_predict(s, &zero, &fr, FSW_C(1.0), &faults);
        truth_step(&tr, m, 1.0);
    }
    print_message("90 deg jump: divergence reset after %d samples, converged again %d s later\n", reset_at + 1,
                  reconv_at - reset_at);
    assert_true(reset_at >= 0 && reset_at <= (int)s->cfg.max_rejects + 1);
    /* re-initialisation may itself reset a hypothesis that failed late */
    assert_true(s->n_resets >= 1u);
    assert_true(reconv_at > 0);
    free(s);
}

/* Magnetometer outage after convergence: predict alone grows P; once the
 * attitude trace passes 3 div_sigma^2 the filter resets (covariance blow-up)
 * instead of reporting a meaningless estimate. */
static void test_covariance_blowup_resets(void **st)
{
    truth_t tr;
    fsw_field_config_t fc;
    fsw_ekf_state_t *s = malloc(sizeof *s);
    fsw_vec3_t bo, zero = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    fsw_orbit_frame_t fr;
    int k, reset_at = -1;
    (void)st;
    assert_non_null(s);
    converge_slow_tumble(&tr, s, &fc, 15u);
    flight_inputs(&tr, &fc, &fr, &bo);
    for (k = 0; k < 20000 && reset_at < 0; ++k) {
        uint32_t faults = 0;
        const fsw_status_t r = fsw_ekf_predict(s, &zero, &fr, FSW_C(1.0), &faults);
        if ((faults & FSW_FAULT_EKF_DIVERGED) != 0u) {
            assert_int_equal(r, FSW_ERR_NUMERIC);
            reset_at = k;
        } else {
            assert_true(fsw_ekf_covariance_spd(s));
        }
    }
    print_message("no magnetometer: covariance blow-up reset after %d s\n", reset_at + 1);
    /* q_torque alone grows sigma_att as 2e-5 rad/s^1/2 t^3/2 / sqrt(3): ~1500 s
     * to reach 0.7 rad; certainly not within the first minutes */
    assert_true(reset_at > 300);
    assert_int_equal(s->status, FSW_EKF_DIVERGED);
    assert_int_equal(s->n_resets, 1u);
    free(s);
}

static void test_seed_api(void **st)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t s, snap;
    fsw_quat_t q = fsw_quat_identity(), badq = q;
    fsw_vec3_t w = fsw_vec3(FSW_C(0.0), FSW_C(0.001), FSW_C(0.0)), fast = fsw_vec3(FSW_C(1.0), FSW_C(0.0), FSW_C(0.0));
    fsw_ekf_out_t out;
    (void)st;
    cfg_default(&c);
    assert_int_equal(fsw_ekf_init(&s, &c), FSW_OK);
    badq.w = FSW_C(2.0);
    snap = s;
    assert_int_equal(fsw_ekf_seed(&s, &badq, &w, FSW_C(0.1), FSW_C(1e-3)), FSW_ERR_INPUT);
    assert_int_equal(fsw_ekf_seed(&s, &q, &fast, FSW_C(0.1), FSW_C(1e-3)), FSW_ERR_INPUT);
    assert_int_equal(fsw_ekf_seed(&s, &q, &w, (fsw_real_t)NAN, FSW_C(1e-3)), FSW_ERR_INPUT);
    assert_int_equal(fsw_ekf_seed(&s, &q, &w, FSW_C(0.1), FSW_C(-1.0)), FSW_ERR_INPUT);
    assert_memory_equal(&s, &snap, sizeof s);
    assert_int_equal(fsw_ekf_seed(&s, &q, &w, FSW_C(0.1), FSW_C(1e-3)), FSW_OK);
    assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
    assert_int_equal(out.status, FSW_EKF_INITIALISING);
    assert_true(fabs((double)out.sigma_att_max_rad - 0.1) < 1e-5 && !out.usable);
    assert_true(fsw_ekf_covariance_spd(&s));
}

/* use_sigma_rad: a filter that was CONVERGED once stops being usable while its
 * attitude sigma is above the limit (weak observability), and is usable again
 * below it; the estimate itself is not touched. */
static void test_usable_needs_sigma_below_limit(void **st)
{
    fsw_ekf_config_t c;
    fsw_ekf_state_t s;
    fsw_quat_t q = fsw_quat_identity();
    fsw_vec3_t w = fsw_vec3(FSW_C(0.0), FSW_C(0.001), FSW_C(0.0));
    fsw_ekf_out_t out;
    (void)st;
    cfg_default(&c);
    c.use_sigma_rad = FSW_C(0.05);
    assert_int_equal(fsw_ekf_init(&s, &c), FSW_OK);
    assert_int_equal(fsw_ekf_seed(&s, &q, &w, FSW_C(0.1), FSW_C(1e-3)), FSW_OK);
    s.converged_once = true; /* as after a CONVERGED phase */
    assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
    assert_true(out.sigma_att_max_rad > c.use_sigma_rad && !out.usable);
    s.sigma_att_max_rad = FSW_C(0.04);
    assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
    assert_true(out.usable);
    s.cfg.use_sigma_rad = FSW_C(4.0); /* default: no limit */
    s.sigma_att_max_rad = FSW_C(0.5);
    assert_int_equal(fsw_ekf_get(&s, &out), FSW_OK);
    assert_true(out.usable);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_default_and_check),
        cmocka_unit_test(test_usable_needs_sigma_below_limit),
        cmocka_unit_test(test_unseeded_outputs),
        cmocka_unit_test(test_seed_api),
        cmocka_unit_test(test_predict_single_axis_spin_closed_form),
        cmocka_unit_test(test_predict_axisymmetric_nutation_closed_form),
        cmocka_unit_test(test_predict_rest_in_orbital_frame),
        cmocka_unit_test(test_predict_gravity_gradient_pitch_libration),
        cmocka_unit_test(test_predict_control_torque_and_duty),
        cmocka_unit_test(test_covariance_propagation_matches_fd_jacobian),
        cmocka_unit_test(test_disturbance_models_match_fd_jacobian),
        cmocka_unit_test(test_gravity_gradient_matches_fd_jacobian),
        cmocka_unit_test(test_structured_disturbance_states),
        cmocka_unit_test(test_aero_state_scaled_by_box_area),
        cmocka_unit_test(test_aero_rescale_change_of_variables),
        cmocka_unit_test(test_drag_sign_test),
        cmocka_unit_test(test_drag_sign_restarts_the_aero_state),
        cmocka_unit_test(test_reset_keeps_structured_disturbances),
        cmocka_unit_test(test_predict_bad_inputs),
        cmocka_unit_test(test_bad_measurements_rejected_state_untouched),
        cmocka_unit_test(test_outlier_gated_and_counted),
        cmocka_unit_test(test_divergence_detected_reset_and_recovery),
        cmocka_unit_test(test_covariance_blowup_resets),
        cmocka_unit_test(test_covariance_spd_over_long_random_runs),
        cmocka_unit_test(test_convergence_from_unknown_attitude),
        cmocka_unit_test(test_update_is_the_joseph_form),
        cmocka_unit_test(test_white_disturbance_levels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
