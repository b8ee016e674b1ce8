/* Q-format arithmetic for the fixed-point build of the high-rate control path
 * (magnetometer filter, B-dot, the mode manager's rate and error checks;
 * docs/fixed-point.md). A Qf value is a signed 32-bit integer q standing for
 * q 2^-f. Every operation here is defined for every input: products are
 * formed in 64 bits from operands whose bounds are stated, right shifts of
 * negative numbers are written so that no implementation-defined or undefined
 * behaviour is involved, and results that do not fit saturate.
 *
 * The modules keep their fsw_real_t interfaces; these conversions are the
 * boundary. fsw_q_from_real reads the bits of a float, so the conversion costs
 * a few integer instructions on a CPU without an FPU instead of a soft-float
 * multiply and conversion. */
#ifndef FSW_FIX_H
#define FSW_FIX_H

#include <stdint.h>
#include <string.h>
#include "fsw_types.h"
#include "fsw_libm.h"

/* Formats, one per quantity (range = +-2^(31-f) in its unit):
 *   FSW_Q_FIELD  Q40: field and bias [T], dB/dt [T/s]   LSB 0.91 pT,  range +-1.95 mT
 *   FSW_Q_CAL    Q28: calibration matrix [-]            LSB 3.7e-9,   range +-8
 *   FSW_Q_COEF   Q30: low-pass coefficient [-]          LSB 9.3e-10,  range +-2
 *   FSW_Q_RATE   Q24: rates [rad/s], angles [rad], the jump test's spin x dt [rad]
 *                                                       LSB 6.0e-8,   range +-128
 *   FSW_Q_DIPOLE Q24: dipole [A m^2]                    LSB 6.0e-8,   range +-128
 * The B-dot gain is carried as its float significand and exponent (fsw_q_decode). */
#define FSW_Q_FIELD 40
#define FSW_Q_CAL 28
#define FSW_Q_COEF 30
#define FSW_Q_RATE 24
#define FSW_Q_DIPOLE 24
/* The end of Q40: the largest field [T] or dB/dt [T/s] the formats hold. */
#define FSW_Q_FIELD_RANGE FSW_C(1.953125e-3)

typedef int32_t fsw_q_t;
typedef struct { fsw_q_t v[3]; } fsw_qvec3_t;

#define FSW_Q_MAX INT32_MAX
#define FSW_Q_MIN (-INT32_MAX) /* symmetric: negation never overflows */

/** @brief A 64-bit intermediate saturated to the Q range [FSW_Q_MIN, FSW_Q_MAX].
 * @param[in] x  any 64-bit value.
 * @return x clamped to [-(2^31 - 1), 2^31 - 1]. */
static inline fsw_q_t fsw_q_sat64(int64_t x)
{
    return (x > (int64_t)FSW_Q_MAX) ? FSW_Q_MAX : (x < (int64_t)FSW_Q_MIN) ? FSW_Q_MIN : (fsw_q_t)x;
}

/** @brief a b, exactly. ARMv6-M has no 32 x 32 -> 64 multiply and GCC calls
 * libgcc's 64 x 64 one for it; four 16 x 16 -> 32 products cost about half.
 * |a|, |b| <= 2^31: the middle sum < 2^32, the product <= 2^62.
 * @param[in] a  factor, any int32_t.
 * @param[in] b  factor, any int32_t.
 * @return the exact product a b. */
static inline int64_t fsw_q_smull16(int32_t a, int32_t b)
{
    const uint32_t ua = (a < 0) ? 0u - (uint32_t)a : (uint32_t)a;
    const uint32_t ub = (b < 0) ? 0u - (uint32_t)b : (uint32_t)b;
    const uint32_t al = ua & 0xFFFFu, ah = ua >> 16, bl = ub & 0xFFFFu, bh = ub >> 16;
    const uint64_t p = ((uint64_t)(ah * bh) << 32) + ((uint64_t)(al * bh + ah * bl) << 16) + al * bl;
    return ((a < 0) != (b < 0)) ? -(int64_t)p : (int64_t)p;
}

/** @brief a b exactly in 64 bits: fsw_q_smull16 on ARMv6-M, the compiler's
 * multiply elsewhere.
 * @param[in] a  factor, any int32_t.
 * @param[in] b  factor, any int32_t.
 * @return the exact product a b. */
static inline int64_t fsw_q_smull(int32_t a, int32_t b)
{
#if defined(__ARM_ARCH_6M__)
    return fsw_q_smull16(a, b);
#else
    return (int64_t)a * b;
#endif
}

/** @brief x 2^-n rounded to nearest (ties away from zero), 1 <= n <= 62, |x| < 2^62:
 * on magnitudes, so that no negative number is shifted.
 * @param[in] x  value, |x| < 2^62.
 * @param[in] n  shift, 1..62.
 * @return round(x 2^-n). */
static inline int64_t fsw_q_rshift(int64_t x, int n)
{
    const uint64_t half = (uint64_t)1 << (n - 1);
    if (x >= 0) {
        return (int64_t)(((uint64_t)x + half) >> n);
    }
    return -(int64_t)(((uint64_t)(-x) + half) >> n);
}

/** @brief a b 2^-n; |a|, |b| <= 2^31 - 1 so |a b| < 2^62.
 * @param[in] a  Q value.
 * @param[in] b  Q value.
 * @param[in] n  fraction bits to drop, 1..62 (the formats' f of a plus that of b
 *               minus the result's).
 * @return round(a b 2^-n), in 64 bits (not saturated: the caller does that). */
static inline int64_t fsw_q_mul(fsw_q_t a, fsw_q_t b, int n)
{
    return fsw_q_rshift(fsw_q_smull(a, b), n);
}

/** @brief Saturating sum a + b in one Q format.
 * @param[in] a  Q value.
 * @param[in] b  Q value, same format.
 * @return a + b, saturated to [FSW_Q_MIN, FSW_Q_MAX]. */
static inline fsw_q_t fsw_q_add(fsw_q_t a, fsw_q_t b)
{
    return fsw_q_sat64((int64_t)a + (int64_t)b);
}

/** @brief Saturating difference a - b in one Q format.
 * @param[in] a  Q value.
 * @param[in] b  Q value, same format.
 * @return a - b, saturated to [FSW_Q_MIN, FSW_Q_MAX]. */
static inline fsw_q_t fsw_q_sub(fsw_q_t a, fsw_q_t b)
{
    return fsw_q_sat64((int64_t)a - (int64_t)b);
}

/** @brief Squared norm of a Q vector, exactly.
 * @param[in] a  the vector (format Qf), not NULL (not checked).
 * @return |a|^2 in Q(2f), unsigned 64 bits (each square < 2^62). */
static inline uint64_t fsw_q_norm2(const fsw_qvec3_t *a)
{
    /* Each square < 2^62: the sum of three fits 64 unsigned bits. */
    return (uint64_t)fsw_q_smull(a->v[0], a->v[0]) + (uint64_t)fsw_q_smull(a->v[1], a->v[1])
         + (uint64_t)fsw_q_smull(a->v[2], a->v[2]);
}

/** @brief Number of significant bits of x (0 for 0), by halving: five steps.
 * @param[in] x  any value.
 * @return 0..32. */
static inline int fsw_q_bitlen32(uint32_t x)
{
    int n = 0;
    if (x >= 0x10000u) { x >>= 16; n += 16; }
    if (x >= 0x100u) { x >>= 8; n += 8; }
    if (x >= 0x10u) { x >>= 4; n += 4; }
    if (x >= 0x4u) { x >>= 2; n += 2; }
    if (x >= 0x2u) { x >>= 1; n += 1; }
    return n + (int)x;
}

/** @brief floor(sqrt(x)) of a 32-bit value, bit by bit from its leading bit (no
 * divide: the M0+ has none).
 * @param[in] x  any value.
 * @return floor(sqrt(x)), 0..65535. */
static inline uint32_t fsw_q_isqrt32(uint32_t x)
{
    uint32_t r = 0u, bit;
    if (x == 0u) {
        return 0u;
    }
    bit = 1u << ((fsw_q_bitlen32(x) - 1) & ~1);
    while (bit != 0u) {
        if (x >= r + bit) {
            x -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    return r;
}

/** @brief sqrt(x) within a relative 2^-15 below (never above): x is shifted right by
 * the even count that makes it fit 32 bits, which keeps its 31 leading bits.
 * @param[in] x  any value.
 * @return an integer square root of x, at most sqrt(x) and within 2^-15 of it. */
static inline uint32_t fsw_q_isqrt64(uint64_t x)
{
    const int s = (fsw_q_bitlen32((uint32_t)(x >> 32)) + 1) & ~1;
    return fsw_q_isqrt32((uint32_t)(x >> s)) << (s / 2);
}

/** @brief x 2^f to Qf (rounded to nearest; subnormal floats give 0).
 * @param[in]  x  value in the quantity's unit, any (NaN and inf refused).
 * @param[in]  f  fraction bits of the format, one of the FSW_Q_* formats.
 * @param[out] q  the Q value, not NULL (not checked).
 * @return FSW_OK; FSW_ERR_RANGE when |x 2^f| does not fit (saturated with the sign
 *         of x); FSW_ERR_INPUT for NaN and inf (*q = 0). */
static inline fsw_status_t fsw_q_from_real(fsw_real_t x, int f, fsw_q_t *q)
{
#ifdef FSW_REAL_DOUBLE
    fsw_real_t y;
    if (!fsw_isfinite(x)) {
        *q = 0;
        return FSW_ERR_INPUT;
    }
    y = fsw_ldexp(x, f);
    if (y >= 2147483647.0 || y <= -2147483647.0) {
        *q = (y > 0.0) ? FSW_Q_MAX : FSW_Q_MIN;
        return FSW_ERR_RANGE;
    }
    *q = (fsw_q_t)((y >= 0.0) ? y + 0.5 : y - 0.5);
    return FSW_OK;
#else
    uint32_t bits, mant;
    int e, sh;
    fsw_q_t mag;
    memcpy(&bits, &x, sizeof bits);
    e = (int)((bits >> 23) & 0xFFu);
    if (e == 0xFF) {
        *q = 0;
        return FSW_ERR_INPUT;
    }
    if (e == 0) {
        *q = 0; /* subnormal: below every LSB used here */
        return FSW_OK;
    }
    mant = (bits & 0x7FFFFFu) | 0x800000u;
    /* |x| 2^f = mant 2^(e - 150 + f) */
    sh = e - 150 + f;
    if (sh >= 8) {
        *q = (bits >> 31) ? FSW_Q_MIN : FSW_Q_MAX;
        return FSW_ERR_RANGE;
    }
    if (sh >= 0) {
        mag = (fsw_q_t)(mant << sh);
    } else if (sh > -25) {
        mag = (fsw_q_t)((mant + (1u << (-sh - 1))) >> (-sh));
    } else {
        mag = 0;
    }
    *q = (bits >> 31) ? -mag : mag;
    return FSW_OK;
#endif
}

/** @brief Finite x as mant 2^e2 with |mant| < 2^24 (a float's own significand and
 * exponent): a gain carried this way keeps every bit of the float's. 0 gives
 * mant 0.
 * @param[in]  x     any value (NaN and inf refused).
 * @param[out] mant  the signed significand, |mant| < 2^24; not NULL (not checked).
 * @param[out] e2    the exponent with x = mant 2^e2; not NULL (not checked).
 * @return FSW_OK; FSW_ERR_INPUT for NaN and inf (mant 0, e2 0). */
static inline fsw_status_t fsw_q_decode(fsw_real_t x, fsw_q_t *mant, int *e2)
{
#ifdef FSW_REAL_DOUBLE
    int e;
    fsw_real_t fr;
    *mant = 0;
    *e2 = 0;
    if (!fsw_isfinite(x)) {
        return FSW_ERR_INPUT;
    }
    fr = fsw_frexp(x, &e); /* |fr| in [0.5, 1) */
    *mant = (fsw_q_t)fsw_ldexp(fr, 24);
    *e2 = e - 24;
    return FSW_OK;
#else
    uint32_t bits, m;
    int e;
    memcpy(&bits, &x, sizeof bits);
    e = (int)((bits >> 23) & 0xFFu);
    if (e == 0xFF) {
        *mant = 0;
        *e2 = 0;
        return FSW_ERR_INPUT;
    }
    m = (e == 0) ? 0u : ((bits & 0x7FFFFFu) | 0x800000u); /* subnormals: 0 */
    *mant = (bits >> 31) ? -(fsw_q_t)m : (fsw_q_t)m;
    *e2 = e - 150;
    return FSW_OK;
#endif
}

/** @brief The float test x >= 0 && finite (true for -0), and x in Qf (saturated)
 * when it holds: a negative x that rounds to 0 must still fail.
 * @param[in]  x  value, any.
 * @param[in]  f  fraction bits of the format.
 * @param[out] q  x in Qf as fsw_q_from_real writes it; not NULL (not checked).
 * @return true when x is finite and >= 0. */
static inline bool fsw_q_nonneg(fsw_real_t x, int f, fsw_q_t *q)
{
    const fsw_status_t st = fsw_q_from_real(x, f, q);
#ifdef FSW_REAL_DOUBLE
    return st != FSW_ERR_INPUT && x >= 0.0;
#else
    uint32_t bits;
    memcpy(&bits, &x, sizeof bits);
    return st != FSW_ERR_INPUT && (bits <= 0x7FFFFFFFu || bits == 0x80000000u);
#endif
}

/** @brief Qf (q != 0) to float, assembled from its bits: the significand rounded to
 * 24 bits, to nearest with ties to even (what the integer-to-float conversion
 * does, so the result is the same float), and the exponent with 2^-f applied.
 * No soft-float call.
 * @param[in] q  Q value, not 0.
 * @param[in] f  fraction bits, 0 < f < 100.
 * @return q 2^-f as a float. */
static inline float fsw_q_to_float_bits(fsw_q_t q, int f)
{
    float x;
    uint32_t u, m, bits;
    int n;
    u = (q < 0) ? 0u - (uint32_t)q : (uint32_t)q;
    n = fsw_q_bitlen32(u); /* 1..31 */
    if (n > 24) {
        const int sh = n - 24;
        const uint32_t rem = u & ((1u << sh) - 1u), half = 1u << (sh - 1);
        m = u >> sh;
        if (rem > half || (rem == half && (m & 1u) != 0u)) {
            ++m;
            if (m == (1u << 24)) {
                m >>= 1;
                ++n;
            }
        }
    } else {
        m = u << (24 - n);
    }
    /* the exponent of 2^(n-1) 2^-f, biased: >= 127 - 99 > 0 */
    bits = ((q < 0) ? 0x80000000u : 0u) | ((uint32_t)(n - 1 - f + 127) << 23) | (m & 0x7FFFFFu);
    memcpy(&x, &bits, sizeof x);
    return x;
}

/** @brief Qf to fsw_real_t. With an FPU the integer conversion is one instruction and
 * 2^-f goes to the exponent (exact); without one (an Arm CPU without __ARM_FP)
 * the same float from its bits.
 * @param[in] q  Q value, any.
 * @param[in] f  fraction bits, 0 < f < 100.
 * @return q 2^-f (0 for q = 0). */
static inline fsw_real_t fsw_q_to_real(fsw_q_t q, int f)
{
#ifdef FSW_REAL_DOUBLE
    return fsw_ldexp((fsw_real_t)q, -f);
#else
    fsw_real_t x;
    uint32_t bits;
    if (q == 0) {
        return FSW_C(0.0);
    }
#if defined(__arm__) && !defined(__ARM_FP)
    return fsw_q_to_float_bits(q, f);
#endif
    x = (fsw_real_t)q;
    memcpy(&bits, &x, sizeof bits);
    /* |q| >= 1 has a biased exponent >= 127 > f: no underflow. */
    bits -= (uint32_t)f << 23;
    memcpy(&x, &bits, sizeof x);
    return x;
#endif
}

/** @brief A vector to Qf, component by component (fsw_q_from_real).
 * @param[in]  x  the vector, not NULL (not checked).
 * @param[in]  f  fraction bits of the format.
 * @param[out] q  the Q vector, not NULL (not checked).
 * @return FSW_ERR_INPUT if any component is non-finite (all zero), else
 *         FSW_ERR_RANGE if any saturated, else FSW_OK. */
static inline fsw_status_t fsw_qvec3_from_real(const fsw_vec3_t *x, int f, fsw_qvec3_t *q)
{
    fsw_status_t st = FSW_OK;
    int i;
    for (i = 0; i < 3; ++i) {
        const fsw_status_t si = fsw_q_from_real(x->v[i], f, &q->v[i]);
        if (si == FSW_ERR_INPUT) {
            q->v[0] = q->v[1] = q->v[2] = 0;
            return FSW_ERR_INPUT;
        }
        if (si != FSW_OK) {
            st = si;
        }
    }
    return st;
}

/** @brief A Q vector to fsw_real_t, component by component (fsw_q_to_real).
 * @param[in] q  the Q vector, not NULL (not checked).
 * @param[in] f  fraction bits of the format.
 * @return q 2^-f. */
static inline fsw_vec3_t fsw_qvec3_to_real(const fsw_qvec3_t *q, int f)
{
    fsw_vec3_t x;
    int i;
    for (i = 0; i < 3; ++i) {
        x.v[i] = fsw_q_to_real(q->v[i], f);
    }
    return x;
}

#endif /* FSW_FIX_H */
