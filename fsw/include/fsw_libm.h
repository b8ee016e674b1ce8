/* The only door to libm. A fixed-point or FPU-less port replaces this header.
 * Every wrapper takes and returns fsw_real_t so no call promotes to double. */
#ifndef FSW_LIBM_H
#define FSW_LIBM_H

#include <math.h>
#include "fsw_types.h"

#ifdef FSW_REAL_DOUBLE
/** @brief Square root (sqrtf in the float build, sqrt in the double build).
 * @param[in] x  argument, >= 0 for a real result.
 * @return sqrt(x); NaN for x < 0. */
static inline fsw_real_t fsw_sqrt(fsw_real_t x) { return sqrt(x); }
/** @brief Sine.
 * @param[in] x  angle [rad], finite.
 * @return sin(x). */
static inline fsw_real_t fsw_sin(fsw_real_t x) { return sin(x); }
/** @brief Cosine.
 * @param[in] x  angle [rad], finite.
 * @return cos(x). */
static inline fsw_real_t fsw_cos(fsw_real_t x) { return cos(x); }
/** @brief Four-quadrant arctangent of y / x.
 * @param[in] y  ordinate, any unit.
 * @param[in] x  abscissa, same unit.
 * @return the angle [rad] in [-pi, pi]. */
static inline fsw_real_t fsw_atan2(fsw_real_t y, fsw_real_t x) { return atan2(y, x); }
/** @brief Arcsine.
 * @param[in] x  argument in [-1, 1].
 * @return asin(x) [rad] in [-pi/2, pi/2]; NaN outside [-1, 1]. */
static inline fsw_real_t fsw_asin(fsw_real_t x) { return asin(x); }
/** @brief Arccosine.
 * @param[in] x  argument in [-1, 1].
 * @return acos(x) [rad] in [0, pi]; NaN outside [-1, 1]. */
static inline fsw_real_t fsw_acos(fsw_real_t x) { return acos(x); }
/** @brief Absolute value.
 * @param[in] x  any value.
 * @return |x|. */
static inline fsw_real_t fsw_fabs(fsw_real_t x) { return fabs(x); }
/** @brief x 2^e.
 * @param[in] x  significand, any value.
 * @param[in] e  binary exponent.
 * @return x 2^e (infinite or 0 beyond the type's range). */
static inline fsw_real_t fsw_ldexp(fsw_real_t x, int e) { return ldexp(x, e); }
/** @brief Splits x into a significand in [0.5, 1) and a power of two.
 * @param[in]  x  any finite value.
 * @param[out] e  the exponent with x = result 2^e, not NULL (not checked).
 * @return the significand, with |result| in [0.5, 1), or 0 for x = 0. */
static inline fsw_real_t fsw_frexp(fsw_real_t x, int *e) { return frexp(x, e); }
/** @brief Exponential.
 * @param[in] x  argument; the callers hold it to a range where e^x is finite.
 * @return e^x. */
static inline fsw_real_t fsw_exp(fsw_real_t x) { return exp(x); }
#else
/* The float build: the same wrappers, documented in the branch above. */
static inline fsw_real_t fsw_sqrt(fsw_real_t x) { return sqrtf(x); }
static inline fsw_real_t fsw_sin(fsw_real_t x) { return sinf(x); }
static inline fsw_real_t fsw_cos(fsw_real_t x) { return cosf(x); }
static inline fsw_real_t fsw_atan2(fsw_real_t y, fsw_real_t x) { return atan2f(y, x); }
static inline fsw_real_t fsw_asin(fsw_real_t x) { return asinf(x); }
static inline fsw_real_t fsw_acos(fsw_real_t x) { return acosf(x); }
static inline fsw_real_t fsw_fabs(fsw_real_t x) { return fabsf(x); }
static inline fsw_real_t fsw_ldexp(fsw_real_t x, int e) { return ldexpf(x, e); }
static inline fsw_real_t fsw_frexp(fsw_real_t x, int *e) { return frexpf(x, e); }
static inline fsw_real_t fsw_exp(fsw_real_t x) { return expf(x); }
#endif

/** @brief Whether x is neither NaN nor infinite.
 * @param[in] x  any value.
 * @return true when x is finite. */
static inline bool fsw_isfinite(fsw_real_t x) { return isfinite(x) != 0; }

#define FSW_PI FSW_C(3.14159265358979323846)

#endif /* FSW_LIBM_H */
