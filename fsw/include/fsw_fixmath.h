/* Fixed-point kernels of the attitude law's -DFSW_FIXED step (fsw_pd.c,
 * docs/fixed-point.md). Every product in them is of two operands below 2^16
 * in magnitude, one 32-bit multiply (MULS on the M0+, which has no 32 x 32
 * -> 64 multiply and no divide): a reciprocal square root by interpolation
 * in a table, the square root and the reciprocal from it, a first-quadrant
 * CORDIC atan2 of Q15 points, float vectors converted with a common exponent
 * (a unit vector keeps its bits whatever its magnitude), 15-bit constants,
 * rounding 32-bit shifts on magnitudes, and the conversion back to float.
 * Every operation is defined for every input. */
#ifndef FSW_FIXMATH_H
#define FSW_FIXMATH_H

#include "fsw_fix.h"

/* A constant k = m 2^e (fsw_qm_k: the float's own significand; fsw_qm_k15: 15 bits of it). */
typedef struct {
    fsw_q_t m;
    int e;
} fsw_qk_t;

/** @brief x[0..n-1] in a common format Q*f whose largest |q[i]| is in [2^29, 2^30].
 * @param[in]  x  the values, n of them, not NULL (not checked).
 * @param[in]  n  how many, >= 1.
 * @param[out] q  the fixed-point values, n of them.
 * @param[out] f  their common fraction bits.
 * @return FSW_OK; FSW_ERR_RANGE when every x[i] is 0 or subnormal (q all 0);
 *         FSW_ERR_INPUT for a NaN or inf (q all 0). */
fsw_status_t fsw_qm_from_real_block(const fsw_real_t *x, int n, fsw_q_t *q, int *f);
/** @brief n 2^e < m 2^te (exact but for the bits of n below its 32 leading ones).
 * @param[in] n   left significand, > 0.
 * @param[in] e   its exponent.
 * @param[in] m   right significand, in [2^31, 2^32).
 * @param[in] te  its exponent.
 * @return true when n 2^e < m 2^te. */
bool fsw_qm_below(uint64_t n, int e, uint32_t m, int te);
/** @brief A constant of the fixed step from a float (init only).
 * @param[in]  x  the value.
 * @param[out] k  its significand and exponent, not NULL (not checked).
 * @return FSW_OK; FSW_ERR_INPUT for NaN/inf. */
fsw_status_t fsw_qm_k(fsw_real_t x, fsw_qk_t *k);

/* ---- 32-bit kernels: products of operands below 2^16 (MULS on the M0+) ---- */

/** @brief round(x 2^-n) on the magnitude (no negative number is shifted); 0 for n >= 32.
 * @param[in] x  any value but INT32_MIN.
 * @param[in] n  the right shift, >= 1.
 * @return round(x 2^-n), ties away from zero. */
static inline int32_t fsw_q_rs32(int32_t x, int n)
{
    uint32_t u;
    if (n >= 32) {
        return 0;
    }
    u = (x < 0) ? 0u - (uint32_t)x : (uint32_t)x;
    u = ((u >> (n - 1)) + 1u) >> 1;
    return (x < 0) ? -(int32_t)u : (int32_t)u;
}

/** @brief x 2^-n: rounded for n > 0, for n < 0 saturated at +-(2^31 - 1).
 * @param[in] x  any value but INT32_MIN.
 * @param[in] n  the right shift (negative: a left shift).
 * @return x 2^-n. */
static inline int32_t fsw_q_sh32(int32_t x, int n)
{
    if (n > 0) {
        return fsw_q_rs32(x, n);
    }
    if (n == 0 || x == 0) {
        return x;
    }
    if (n < -30 || x > (INT32_MAX >> -n) || x < -(INT32_MAX >> -n)) {
        return (x > 0) ? INT32_MAX : -INT32_MAX;
    }
    return x * ((int32_t)1 << -n);
}

/** @brief 1/sqrt(x) = rho 2^-*e for x > 0, rho in [2^15, 2^16], relative error
 * below 1.5 2^-15: linear interpolation in a 193-node table (2.3e-5) and the
 * roundings of the nodes and of the interpolation (2^-17 each). No product
 * above 32 bits.
 * @param[in]  x  the argument (any scale the caller tracks).
 * @param[out] e  the result's exponent, not NULL (not checked).
 * @return rho (0 for x = 0). */
uint32_t fsw_qm_rsqrt16(uint32_t x, int *e);
/** @brief sqrt(x) for a 32-bit x (a Q2f value gives Qf), within 1.5 2^-15 relative
 * plus half an LSB (fsw_qm_rsqrt16's rho times x, in two 16 x 16 halves).
 * @param[in] x  any value.
 * @return sqrt(x), rounded (0 for 0). */
uint32_t fsw_qm_sqrt16(uint32_t x);
/** @brief 1/x = r 2^-*e for x > 0, r in [2^14, 2^16], relative error below 3.5 2^-15
 * (fsw_qm_rsqrt16 squared, then rounded to 2^-16).
 * @param[in]  x  the argument.
 * @param[out] e  the result's exponent, not NULL (not checked).
 * @return r (0 for x = 0). */
uint32_t fsw_qm_recip16(uint32_t x, int *e);
/** @brief atan2(y, x) of a point near the unit circle in Q15: 12 CORDIC steps in Q29,
 * then the remaining angle (below atan 2^-11) as y / x with x known from the gain.
 * Within 2e-7 rad of atan2(y, x) for x^2 + y^2 within 2^-12 of 1: the rest's
 * relative error is the norm's (2^-12 of up to 2^-11 rad, 1.2e-7), the
 * steps' truncations and the gain's 12 bits below 5e-8.
 * @param[in] y  sine, Q15, 0 .. 2^15 + 8.
 * @param[in] x  cosine, Q15, 0 .. 2^15 + 8.
 * @return the angle [rad] in Q30, 0 .. pi/2. */
fsw_q_t fsw_qm_atan2_q15(fsw_q_t y, fsw_q_t x);
/** @brief x[0..n-1] in a common format Q*f whose largest |q[i]| is in [2^(bits-1), 2^bits].
 * @param[in]  x     the values, n of them, not NULL (not checked).
 * @param[in]  n     how many, >= 1.
 * @param[in]  bits  the largest one's bits, 8..30.
 * @param[out] q     the fixed-point values, n of them.
 * @param[out] f     their common fraction bits.
 * @return as fsw_qm_from_real_block. */
fsw_status_t fsw_qm_from_real_block_bits(const fsw_real_t *x, int n, int bits, fsw_q_t *q, int *f);
/** @brief m 2^e to fsw_real_t (below 2^-126 it is 0, beyond the float's range its largest binade).
 * @param[in] m  the significand, any but INT32_MIN.
 * @param[in] e  the exponent, any.
 * @return m 2^e. */
fsw_real_t fsw_qm_to_real32(int32_t m, int e);
/** @brief A constant of the fixed step from a float, its significand rounded to 15 bits
 * (|m| in [2^14, 2^15], so that its product with a 16-bit operand fits 31 bits; init only).
 * @param[in]  x  the value.
 * @param[out] k  its significand and exponent, not NULL (not checked).
 * @return FSW_OK; FSW_ERR_INPUT for NaN/inf. */
fsw_status_t fsw_qm_k15(fsw_real_t x, fsw_qk_t *k);

#endif /* FSW_FIXMATH_H */
