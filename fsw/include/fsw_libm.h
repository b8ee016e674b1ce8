/* The only door to libm. A fixed-point or FPU-less port replaces this header.
 * Every wrapper takes and returns fsw_real_t so no call promotes to double. */
#ifndef FSW_LIBM_H
#define FSW_LIBM_H

#include <math.h>
#include "fsw_types.h"

#ifdef FSW_REAL_DOUBLE
static inline fsw_real_t fsw_sqrt(fsw_real_t x) { return sqrt(x); }
static inline fsw_real_t fsw_sin(fsw_real_t x) { return sin(x); }
static inline fsw_real_t fsw_cos(fsw_real_t x) { return cos(x); }
static inline fsw_real_t fsw_atan2(fsw_real_t y, fsw_real_t x) { return atan2(y, x); }
static inline fsw_real_t fsw_asin(fsw_real_t x) { return asin(x); }
static inline fsw_real_t fsw_acos(fsw_real_t x) { return acos(x); }
static inline fsw_real_t fsw_fabs(fsw_real_t x) { return fabs(x); }
static inline fsw_real_t fsw_ldexp(fsw_real_t x, int e) { return ldexp(x, e); }
static inline fsw_real_t fsw_frexp(fsw_real_t x, int *e) { return frexp(x, e); }
#else
static inline fsw_real_t fsw_sqrt(fsw_real_t x) { return sqrtf(x); }
static inline fsw_real_t fsw_sin(fsw_real_t x) { return sinf(x); }
static inline fsw_real_t fsw_cos(fsw_real_t x) { return cosf(x); }
static inline fsw_real_t fsw_atan2(fsw_real_t y, fsw_real_t x) { return atan2f(y, x); }
static inline fsw_real_t fsw_asin(fsw_real_t x) { return asinf(x); }
static inline fsw_real_t fsw_acos(fsw_real_t x) { return acosf(x); }
static inline fsw_real_t fsw_fabs(fsw_real_t x) { return fabsf(x); }
static inline fsw_real_t fsw_ldexp(fsw_real_t x, int e) { return ldexpf(x, e); }
static inline fsw_real_t fsw_frexp(fsw_real_t x, int *e) { return frexpf(x, e); }
#endif

/* isfinite is a type-generic macro in C99: no promotion. */
static inline bool fsw_isfinite(fsw_real_t x) { return isfinite(x) != 0; }

#define FSW_PI FSW_C(3.14159265358979323846)

#endif /* FSW_LIBM_H */
