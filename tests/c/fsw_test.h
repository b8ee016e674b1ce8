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
#include <math.h>
#include <float.h>
#include <cmocka.h>
#include "fsw_types.h"
#include "fsw_math.h"

#ifdef FSW_REAL_DOUBLE
#define FSW_TEST_EPS (DBL_EPSILON / 2.0)
#define FSW_TEST_VARIANT "double"
#else
#define FSW_TEST_EPS ((double)FLT_EPSILON / 2.0)
#define FSW_TEST_VARIANT "float"
#endif

#define TEST_PI 3.14159265358979323846
#define TEST_DEG (TEST_PI / 180.0)

/* splitmix64: tiny, full-period, good enough for test vectors. */
typedef struct { uint64_t s; } test_rng_t;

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

#endif /* FSW_TEST_H */
