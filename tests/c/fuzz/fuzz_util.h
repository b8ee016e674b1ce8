/* Shared pieces of the libFuzzer targets (mk/fuzz.mk, docs/testing.md):
 * a reader that turns the fuzzer's bytes into typed values (running dry
 * yields zeros, so every input is a complete test), and FUZZ_CHECK, which
 * aborts with the failed condition so libFuzzer saves the input. */
#ifndef FUZZ_UTIL_H
#define FUZZ_UTIL_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fsw_types.h"

#define FUZZ_CHECK(cond)                                                                  \
    do {                                                                                  \
        if (!(cond)) {                                                                    \
            fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
            abort();                                                                      \
        }                                                                                 \
    } while (0)

typedef struct {
    const uint8_t *p;
    size_t n;
} fuzz_reader_t;

static inline size_t fuzz_left(const fuzz_reader_t *r)
{
    return r->n;
}

static inline uint8_t fuzz_u8(fuzz_reader_t *r)
{
    uint8_t v = 0u;
    if (r->n > 0u) {
        v = r->p[0];
        r->p++;
        r->n--;
    }
    return v;
}

static inline uint16_t fuzz_u16(fuzz_reader_t *r)
{
    const uint16_t lo = fuzz_u8(r);
    return (uint16_t)(lo | (uint16_t)(fuzz_u8(r) << 8));
}

static inline uint32_t fuzz_u32(fuzz_reader_t *r)
{
    const uint32_t lo = fuzz_u16(r);
    return lo | ((uint32_t)fuzz_u16(r) << 16);
}

static inline uint64_t fuzz_u64(fuzz_reader_t *r)
{
    const uint64_t lo = fuzz_u32(r);
    return lo | ((uint64_t)fuzz_u32(r) << 32);
}

/* Any fsw_real_t bit pattern: NaNs, infinities, subnormals, everything. */
static inline fsw_real_t fuzz_real_bits(fuzz_reader_t *r)
{
    fsw_real_t x;
#ifdef FSW_REAL_DOUBLE
    const uint64_t b = fuzz_u64(r);
#else
    const uint32_t b = fuzz_u32(r);
#endif
    memcpy(&x, &b, sizeof x);
    return x;
}

/* A value near `nominal`: most inputs should be plausible enough to reach
 * the deep states (a converging filter, FORMATION), some anything at all.
 * Selector byte: 0..191 nominal +- a fraction of `spread`, 192..223 a special
 * value, 224..255 raw bits. */
static inline fsw_real_t fuzz_real_near(fuzz_reader_t *r, double nominal, double spread)
{
    const uint8_t sel = fuzz_u8(r);
    if (sel < 192u) {
        const int16_t k = (int16_t)fuzz_u16(r);
        return (fsw_real_t)(nominal + spread * ((double)k / 32768.0));
    }
    if (sel < 224u) {
        static const double special[] = {0.0, -0.0, 1e-30, -1e-30, 1e30, -1e30, 3.4e38, -3.4e38,
                                         INFINITY, -INFINITY, NAN, 1.0, -1.0, 1e-45, 6.7e6, 4e9};
        return (fsw_real_t)special[sel % (sizeof special / sizeof special[0])];
    }
    return fuzz_real_bits(r);
}

static inline fsw_vec3_t fuzz_vec_near(fuzz_reader_t *r, double x, double y, double z, double spread)
{
    fsw_vec3_t v;
    v.v[0] = fuzz_real_near(r, x, spread);
    v.v[1] = fuzz_real_near(r, y, spread);
    v.v[2] = fuzz_real_near(r, z, spread);
    return v;
}

static inline int fuzz_finite(fsw_real_t x)
{
    return isfinite(x) != 0;
}

#endif /* FUZZ_UTIL_H */
