/* Shared helpers of the cmocka unit tests: a seeded local PRNG (no global
 * state: each test owns its generator), random vectors and rotations, and
 * tolerance-aware comparisons.
 *
 * Tolerances are multiples of FSW_TEST_EPS, the unit roundoff of fsw_real_t
 * (2^-24 float, 2^-53 double), so one number states the claim for both builds;
 * each test says why its multiple is what it is (docs/testing.md). */
#ifndef FSW_TEST_H
#define FSW_TEST_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include <float.h>
#include <cmocka.h>
#include "fsw_types.h"
#include "fsw_constants.h"
#include "fsw_math.h"
#include "fsw_time.h"

#ifdef FSW_REAL_DOUBLE
#define FSW_TEST_EPS (DBL_EPSILON / 2.0)
#define FSW_TEST_VARIANT "double"
#else
#define FSW_TEST_EPS ((double)FLT_EPSILON / 2.0)
#define FSW_TEST_VARIANT "float"
#endif

/* The fixed-point build (-DFSW_FIXED, docs/fixed-point.md) rounds each value
 * it converts to its Q format: FSW_TEST_QHALF(f) is that rounding, half an LSB
 * of Qf, in the fixed build and 0 in the others, so that a tolerance states
 * both builds' claims in one expression. */
#ifdef FSW_FIXED
#define FSW_TEST_FIXED 1
#else
#define FSW_TEST_FIXED 0
#endif
#define FSW_TEST_QHALF(f) (FSW_TEST_FIXED ? ldexp(0.5, -(f)) : 0.0)

/* Mission time of t_s seconds (t_s >= 0), the nearest whole ms. */
static inline fsw_time_ms_t test_ms(double t_s)
{
    return (fsw_time_ms_t)llround(t_s * 1000.0);
}

#define TEST_DAY_MS UINT64_C(86400000)

#define TEST_PI 3.14159265358979323846
#define TEST_DEG (TEST_PI / 180.0)

/* splitmix64: tiny, full-period, good enough for test vectors. */
typedef struct { uint64_t s; } test_rng_t;

/* The DCM of a quaternion (x, y, z, w) in double, A(q) mapping the reference
 * frame to the body (Shuster's convention, as fsw_quat_to_dcm): the tests'
 * double-precision references use it. */
static inline void test_dcm_d(const double q[4], double a[3][3])
{
    const double x = q[0], y = q[1], z = q[2], w = q[3];
    a[0][0] = w * w + x * x - y * y - z * z;
    a[0][1] = 2.0 * (x * y + w * z);
    a[0][2] = 2.0 * (x * z - w * y);
    a[1][0] = 2.0 * (x * y - w * z);
    a[1][1] = w * w - x * x + y * y - z * z;
    a[1][2] = 2.0 * (y * z + w * x);
    a[2][0] = 2.0 * (x * z + w * y);
    a[2][1] = 2.0 * (y * z - w * x);
    a[2][2] = w * w - x * x - y * y + z * z;
}

static inline test_rng_t test_rng(uint64_t seed)
{
    test_rng_t r;
    r.s = seed;
    return r;
}

static inline uint64_t test_rng_u64(test_rng_t *r)
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static inline double test_rng_uniform(test_rng_t *r)
{
    return (double)(test_rng_u64(r) >> 11) * (1.0 / 9007199254740992.0);
}

static inline double test_rng_range(test_rng_t *r, double lo, double hi)
{
    return lo + (hi - lo) * test_rng_uniform(r);
}

static inline double test_rng_normal(test_rng_t *r)
{
    /* Box-Muller; 1 - u keeps the log argument in (0, 1]. */
    const double u1 = 1.0 - test_rng_uniform(r);
    const double u2 = test_rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * TEST_PI * u2);
}

static inline fsw_vec3_t test_vec(double x, double y, double z)
{
    return fsw_vec3((fsw_real_t)x, (fsw_real_t)y, (fsw_real_t)z);
}

/* Components uniform in [-scale, scale]. */
static inline fsw_vec3_t test_rng_vec(test_rng_t *r, double scale)
{
    return test_vec(test_rng_range(r, -scale, scale), test_rng_range(r, -scale, scale),
                    test_rng_range(r, -scale, scale));
}

static inline fsw_vec3_t test_rng_unit(test_rng_t *r)
{
    double x, y, z, n;
    do {
        x = test_rng_normal(r);
        y = test_rng_normal(r);
        z = test_rng_normal(r);
        n = sqrt(x * x + y * y + z * z);
    } while (n < 1e-6);
    return test_vec(x / n, y / n, z / n);
}

/* Uniform random rotation (normalised 4D Gaussian), w >= 0. */
static inline fsw_quat_t test_rng_quat(test_rng_t *r)
{
    double v[4], n = 0.0;
    int i;
    fsw_quat_t q;
    do {
        n = 0.0;
        for (i = 0; i < 4; ++i) {
            v[i] = test_rng_normal(r);
            n += v[i] * v[i];
        }
        n = sqrt(n);
    } while (n < 1e-6);
    if (v[3] < 0.0) {
        n = -n;
    }
    q.x = (fsw_real_t)(v[0] / n);
    q.y = (fsw_real_t)(v[1] / n);
    q.z = (fsw_real_t)(v[2] / n);
    q.w = (fsw_real_t)(v[3] / n);
    return q;
}

static inline double test_vnorm(const fsw_vec3_t *a)
{
    return sqrt((double)a->v[0] * a->v[0] + (double)a->v[1] * a->v[1] + (double)a->v[2] * a->v[2]);
}

static inline double test_vdot(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    return (double)a->v[0] * b->v[0] + (double)a->v[1] * b->v[1] + (double)a->v[2] * b->v[2];
}

static inline int test_vec_finite(const fsw_vec3_t *a)
{
    return isfinite((double)a->v[0]) && isfinite((double)a->v[1]) && isfinite((double)a->v[2]);
}

static inline int test_quat_finite(const fsw_quat_t *q)
{
    return isfinite((double)q->x) && isfinite((double)q->y) && isfinite((double)q->z) && isfinite((double)q->w);
}

/* |a - b| <= tol, with a message naming what failed. */
#define assert_close(a, b, tol)                                                                    \
    do {                                                                                           \
        const double a_ = (double)(a), b_ = (double)(b), t_ = (double)(tol);                       \
        if (!(fabs(a_ - b_) <= t_)) {                                                              \
            print_error("%s = %.17g, %s = %.17g, |diff| %.3g > tol %.3g\n", #a, a_, #b, b_,       \
                        fabs(a_ - b_), t_);                                                        \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

#define assert_vec_close(a, b, tol)                                                                \
    do {                                                                                           \
        const fsw_vec3_t av_ = (a), bv_ = (b);                                                     \
        assert_close(av_.v[0], bv_.v[0], tol);                                                     \
        assert_close(av_.v[1], bv_.v[1], tol);                                                     \
        assert_close(av_.v[2], bv_.v[2], tol);                                                     \
    } while (0)

#define assert_mat_close(a, b, tol)                                                                \
    do {                                                                                           \
        int i_, j_;                                                                                \
        for (i_ = 0; i_ < 3; ++i_) {                                                               \
            for (j_ = 0; j_ < 3; ++j_) {                                                           \
                assert_close((a).m[i_][j_], (b).m[i_][j_], tol);                                   \
            }                                                                                      \
        }                                                                                          \
    } while (0)

/* q and -q are the same rotation. */
#define assert_quat_same_rotation(p, q, tol)                                                       \
    do {                                                                                           \
        const fsw_quat_t p_ = (p), q_ = (q);                                                       \
        const double d_ = (double)p_.x * q_.x + (double)p_.y * q_.y + (double)p_.z * q_.z           \
                        + (double)p_.w * q_.w;                                                     \
        const double sg_ = (d_ < 0.0) ? -1.0 : 1.0;                                                \
        assert_close(p_.x, sg_ * q_.x, tol);                                                       \
        assert_close(p_.y, sg_ * q_.y, tol);                                                       \
        assert_close(p_.z, sg_ * q_.z, tol);                                                       \
        assert_close(p_.w, sg_ * q_.w, tol);                                                       \
    } while (0)

/* Non-finite values every input check must survive. */
static inline double test_nan(void) { return (double)NAN; }
static inline double test_inf(void) { return (double)INFINITY; }


/* ---- rigid-body attitude plant in a circular orbit (double precision) ----
 * An independent reference for the closed-loop tests: Euler's equations (7)
 * for the absolute rate, A_body_orb kinematics dA/dt = -[Omega x] A with
 * Omega = w - A (0, w0, 0) (paper (6)), gravity-gradient torque (13) and the
 * direct-dipole field (14) in the orbital frame: B_orb = B0 (cos u sin i,
 * cos i, -2 sin u sin i), u = w0 t. RK4 with the dipole held (zero-order
 * hold) over each control period, as on the satellite. */
typedef struct {
    double J[3];          /* principal inertia [kg m^2] */
    double w0;            /* orbit rate [rad/s] of the reference frame; 0 = inertial reference, no gravity gradient */
    double wu;            /* rate of the argument of latitude in the field model (normally w0) */
    double incl;          /* inclination [rad] */
    double b0_T;          /* dipole field scale mu_e / r^3; 0 = use b_fixed_T */
    double b_fixed_T[3];  /* field fixed in the reference frame when b0_T == 0 */
    double A[3][3];       /* A_body_orb */
    double w[3];          /* absolute body rate, body axes */
    double t;
    double gg_scale;      /* 1 = gravity gradient (13) on; 0 = off (isolates the controller) */
} test_plant_t;

#define TEST_MU_E_T_M3 7.812e15   /* paper: 7.812e6 km^3 kg s^-2 A^-1 */
#define TEST_MU_M3_S2 FSW_MU_EARTH_M3_S2_VALUE

static inline void tp_cross(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static inline void tp_matvec(const double A[3][3], const double v[3], double r[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        r[i] = A[i][0] * v[0] + A[i][1] * v[1] + A[i][2] * v[2];
    }
}

/* Field in the reference (orbital) frame at time t. */
static inline void tp_field_ref(const test_plant_t *p, double t, double b[3])
{
    if (p->b0_T == 0.0) {
        b[0] = p->b_fixed_T[0];
        b[1] = p->b_fixed_T[1];
        b[2] = p->b_fixed_T[2];
    } else {
        const double u = p->wu * t;
        b[0] = p->b0_T * cos(u) * sin(p->incl);
        b[1] = p->b0_T * cos(p->incl);
        b[2] = -2.0 * p->b0_T * sin(u) * sin(p->incl);
    }
}

static inline void tp_field_body(const test_plant_t *p, double b[3])
{
    double br[3];
    tp_field_ref(p, p->t, br);
    tp_matvec(p->A, br, b);
}

/* Omega = w - A (0, w0, 0): rate relative to the orbital frame. */
static inline void tp_rel_rate(const test_plant_t *p, const double A[3][3], const double w[3], double om[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        om[i] = w[i] - A[i][1] * p->w0;
    }
}

static inline void tp_deriv(const test_plant_t *p, double t, const double A[3][3], const double w[3],
                            const double m[3], const double dist[3], double dA[3][3], double dw[3])
{
    double br[3], bb[3], M[3], om[3], e3[3], Je3[3], gg[3], Jw[3], wJw[3];
    int i, j;
    tp_field_ref(p, t, br);
    tp_matvec(A, br, bb);
    tp_cross(m, bb, M);
    if (p->w0 != 0.0) {
        for (i = 0; i < 3; ++i) {
            e3[i] = A[i][2];
            Je3[i] = p->J[i] * e3[i];
        }
        tp_cross(e3, Je3, gg);
        for (i = 0; i < 3; ++i) {
            M[i] += p->gg_scale * 3.0 * p->w0 * p->w0 * gg[i];
        }
    }
    for (i = 0; i < 3; ++i) {
        M[i] += dist[i];
        Jw[i] = p->J[i] * w[i];
    }
    tp_cross(w, Jw, wJw);
    for (i = 0; i < 3; ++i) {
        dw[i] = (M[i] - wJw[i]) / p->J[i];
    }
    tp_rel_rate(p, A, w, om);
    /* dA/dt = -[om x] A: column j is -(om x A[:, j]) */
    for (j = 0; j < 3; ++j) {
        double col[3], r[3];
        for (i = 0; i < 3; ++i) {
            col[i] = A[i][j];
        }
        tp_cross(om, col, r);
        for (i = 0; i < 3; ++i) {
            dA[i][j] = -r[i];
        }
    }
}

/* Gram-Schmidt on the rows keeps A a rotation despite integration error. */
static inline void tp_orthonormalise(double A[3][3])
{
    int i, k;
    for (i = 0; i < 3; ++i) {
        double n;
        for (k = 0; k < i; ++k) {
            const double d = A[i][0] * A[k][0] + A[i][1] * A[k][1] + A[i][2] * A[k][2];
            A[i][0] -= d * A[k][0];
            A[i][1] -= d * A[k][1];
            A[i][2] -= d * A[k][2];
        }
        n = sqrt(A[i][0] * A[i][0] + A[i][1] * A[i][1] + A[i][2] * A[i][2]);
        A[i][0] /= n;
        A[i][1] /= n;
        A[i][2] /= n;
    }
}

/* Advance by dt with dipole m held and a constant disturbance torque, RK4 substeps of h. */
static inline void tp_advance(test_plant_t *p, const double m[3], const double dist[3], double dt, double h)
{
    int n = (int)ceil(dt / h - 1e-9), s, i, j;
    h = dt / n;
    for (s = 0; s < n; ++s) {
        double kA[4][3][3], kw[4][3], At[3][3], wt[3];
        int st;
        for (st = 0; st < 4; ++st) {
            const double c = (st == 0) ? 0.0 : (st == 3 ? 1.0 : 0.5);
            for (i = 0; i < 3; ++i) {
                wt[i] = p->w[i] + (st ? c * h * kw[st - 1][i] : 0.0);
                for (j = 0; j < 3; ++j) {
                    At[i][j] = p->A[i][j] + (st ? c * h * kA[st - 1][i][j] : 0.0);
                }
            }
            tp_deriv(p, p->t + c * h, (const double(*)[3])At, wt, m, dist, kA[st], kw[st]);
        }
        for (i = 0; i < 3; ++i) {
            p->w[i] += h / 6.0 * (kw[0][i] + 2.0 * kw[1][i] + 2.0 * kw[2][i] + kw[3][i]);
            for (j = 0; j < 3; ++j) {
                p->A[i][j] += h / 6.0 * (kA[0][i][j] + 2.0 * kA[1][i][j] + 2.0 * kA[2][i][j] + kA[3][i][j]);
            }
        }
        p->t += h;
        tp_orthonormalise(p->A);
    }
}

/* Rotation matrix of the frame rotation by angle about unit axis n
 * (Shuster: cos I + (1 - cos) n n^T - sin [n x]), written independently of fsw_math. */
static inline void tp_rot(const double n[3], double ang, double R[3][3])
{
    const double c = cos(ang), s = sin(ang);
    R[0][0] = c + (1 - c) * n[0] * n[0];        R[0][1] = (1 - c) * n[0] * n[1] + s * n[2]; R[0][2] = (1 - c) * n[0] * n[2] - s * n[1];
    R[1][0] = (1 - c) * n[1] * n[0] - s * n[2]; R[1][1] = c + (1 - c) * n[1] * n[1];        R[1][2] = (1 - c) * n[1] * n[2] + s * n[0];
    R[2][0] = (1 - c) * n[2] * n[0] + s * n[1]; R[2][1] = (1 - c) * n[2] * n[1] - s * n[0]; R[2][2] = c + (1 - c) * n[2] * n[2];
}

static inline void tp_matmul(const double A[3][3], const double B[3][3], double C[3][3])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
        }
    }
}

/* Angle [rad] of the rotation A B^T. */
static inline double tp_angle_between(const double A[3][3], const double B[3][3])
{
    double tr = 0.0, c;
    int i, k;
    for (i = 0; i < 3; ++i) {
        for (k = 0; k < 3; ++k) {
            tr += A[i][k] * B[i][k];
        }
    }
    c = 0.5 * (tr - 1.0);
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    return acos(c);
}

/* Quaternion (scalar last, w >= 0) of a rotation matrix, for feeding fsw
 * functions; Shepperd's method, written here independently of fsw_math. */
static inline fsw_quat_t tp_quat_of(const double A[3][3])
{
    const double tr = A[0][0] + A[1][1] + A[2][2];
    double x, y, z, w, n;
    fsw_quat_t q;
    if (tr > A[0][0] && tr > A[1][1] && tr > A[2][2]) {
        w = 0.5 * sqrt(1.0 + tr);
        x = (A[1][2] - A[2][1]) / (4.0 * w);
        y = (A[2][0] - A[0][2]) / (4.0 * w);
        z = (A[0][1] - A[1][0]) / (4.0 * w);
    } else if (A[0][0] > A[1][1] && A[0][0] > A[2][2]) {
        x = 0.5 * sqrt(1.0 + A[0][0] - A[1][1] - A[2][2]);
        w = (A[1][2] - A[2][1]) / (4.0 * x);
        y = (A[0][1] + A[1][0]) / (4.0 * x);
        z = (A[0][2] + A[2][0]) / (4.0 * x);
    } else if (A[1][1] > A[2][2]) {
        y = 0.5 * sqrt(1.0 + A[1][1] - A[0][0] - A[2][2]);
        w = (A[2][0] - A[0][2]) / (4.0 * y);
        x = (A[0][1] + A[1][0]) / (4.0 * y);
        z = (A[1][2] + A[2][1]) / (4.0 * y);
    } else {
        z = 0.5 * sqrt(1.0 + A[2][2] - A[0][0] - A[1][1]);
        w = (A[0][1] - A[1][0]) / (4.0 * z);
        x = (A[0][2] + A[2][0]) / (4.0 * z);
        y = (A[1][2] + A[2][1]) / (4.0 * z);
    }
    n = sqrt(x * x + y * y + z * z + w * w);
    if (w < 0.0) {
        n = -n;
    }
    q.x = (fsw_real_t)(x / n);
    q.y = (fsw_real_t)(y / n);
    q.z = (fsw_real_t)(z / n);
    q.w = (fsw_real_t)(w / n);
    return q;
}

/* The satellites of Table 1 at 340 km. */
static inline void tp_init_paper(test_plant_t *p)
{
    const double r = 6.711e6;
    int i, j;
    p->J[0] = 1.2e-2;
    p->J[1] = 1.1e-2;
    p->J[2] = 0.5e-2;
    p->w0 = sqrt(TEST_MU_M3_S2 / (r * r * r));
    p->wu = p->w0;
    p->incl = 51.6 * TEST_DEG;
    p->b0_T = TEST_MU_E_T_M3 / (r * r * r);
    for (i = 0; i < 3; ++i) {
        p->b_fixed_T[i] = 0.0;
        p->w[i] = 0.0;
        for (j = 0; j < 3; ++j) {
            p->A[i][j] = (i == j) ? 1.0 : 0.0;
        }
    }
    p->t = 0.0;
    p->gg_scale = 1.0;
}

#endif /* FSW_TEST_H */
