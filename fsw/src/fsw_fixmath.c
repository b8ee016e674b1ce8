/* Fixed-point kernels of the attitude law (fsw_fixmath.h). */
#include "fsw_fixmath.h"

/* 1/sqrt(1 + (i + 1/2)/16) in Q31, i = 0..47 (y in [1, 4)): the seed is
 * within 1.6 % of the truth, which three Newton steps take below 2^-31. */
static const uint32_t RSQRT_SEED[48] = {
    2114695713u, 2053387115u, 1997119227u, 1945237133u, 1897199172u, 1852552937u, 1810917218u, 1771968208u,
    1735428857u, 1701060526u, 1668656406u, 1638036256u, 1609042172u, 1581535151u, 1555392273u, 1530504391u,
    1506774204u, 1484114654u, 1462447584u, 1441702596u, 1421816090u, 1402730445u, 1384393311u, 1366757007u,
    1349778000u, 1333416450u, 1317635818u, 1302402522u, 1287685637u, 1273456629u, 1259689126u, 1246358707u,
    1233442724u, 1220920139u, 1208771378u, 1196978204u, 1185523604u, 1174391680u, 1163567563u, 1153037323u,
    1142787899u, 1132807028u, 1123083182u, 1113605518u, 1104363818u, 1095348453u, 1086550331u, 1077960865u};

/* 1/(1 + (i + 1/2)/16) in Q31, i = 0..15 (y in [1, 2)): within 3.1 %. */
static const uint32_t RECIP_SEED[16] = {
    2082408386u, 1963413621u, 1857283155u, 1762037865u, 1676084798u, 1598127366u, 1527099483u, 1462116526u,
    1402438301u, 1347440720u, 1296593901u, 1249445032u, 1205604855u, 1164736894u, 1126548799u, 1090785345u};

/* atan(2^-i) in Q30. */
static const int32_t ATAN_Q30[28] = {
    843314857, 497837829, 263043837, 133525159, 67021687, 33543516, 16775851, 8388437, 4194283, 2097149,
    1048576, 524288, 262144, 131072, 65536, 32768, 16384, 8192, 4096, 2048, 1024, 512, 256, 128, 64, 32, 16, 8};

/* a b exactly; on ARMv6-M from four 16 x 16 products (the middle sum in
 * 64 bits: two 32-bit partial products may add up to 2^33). */
static uint64_t umul(uint32_t a, uint32_t b)
{
#if defined(__ARM_ARCH_6M__)
    const uint32_t al = a & 0xFFFFu, ah = a >> 16, bl = b & 0xFFFFu, bh = b >> 16;
    const uint64_t mid = (uint64_t)(al * bh) + (uint64_t)(ah * bl);
    return ((uint64_t)(ah * bh) << 32) + (mid << 16) + (uint64_t)(al * bl);
#else
    return (uint64_t)a * b;
#endif
}

static int bitlen64(uint64_t x)
{
    const uint32_t hi = (uint32_t)(x >> 32);
    return (hi != 0u) ? 32 + fsw_q_bitlen32(hi) : fsw_q_bitlen32((uint32_t)x);
}

uint32_t fsw_qm_rsqrt(uint64_t x, int *e)
{
    int k, t, i;
    uint32_t y, r;
    if (x == 0u) {
        *e = 0;
        return 0u;
    }
    /* x' = x 2^(2t) with 61 or 62 bits, y = x' 2^-60 in [1, 4) (Q30) */
    k = bitlen64(x);
    t = (k <= 62) ? (62 - k) / 2 : -1;
    x = (t >= 0) ? x << (2 * t) : x >> 2;
    y = (uint32_t)(x >> 30);
    r = RSQRT_SEED[(y >> 26) - 16u];
    for (i = 0; i < 3; ++i) {
        /* r (3 - y r^2) / 2 in Q31; y r^2 stays near 1, so each term fits */
        const uint32_t r2 = (uint32_t)(umul(r, r) >> 31);
        const uint64_t yr2 = umul(y, r2) >> 30;
        const uint32_t h = (uint32_t)(((UINT64_C(3) << 31) - yr2) >> 1);
        r = (uint32_t)((umul(r, h) + (UINT64_C(1) << 30)) >> 31);
    }
    /* 1/sqrt(x) = 2^t 2^-30 / sqrt(y) = r 2^-(61 - t), returned in Q30 so
     * that it fits a signed operand */
    *e = 60 - t;
    return (r + 1u) >> 1;
}

uint32_t fsw_qm_recip(uint64_t x, int *e)
{
    int s, i;
    uint32_t y, r;
    if (x == 0u) {
        *e = 0;
        return 0u;
    }
    /* x' = x 2^s in [2^62, 2^63), y = x' 2^-62 in [1, 2) (Q31) */
    s = 63 - bitlen64(x);
    x = (s >= 0) ? x << s : x >> 1;
    y = (uint32_t)(x >> 31);
    r = RECIP_SEED[(y >> 27) - 16u];
    for (i = 0; i < 3; ++i) {
        /* r (2 - y r) in Q31 */
        const uint64_t yr = umul(y, r) >> 31;
        const uint32_t h = (uint32_t)((UINT64_C(1) << 32) - yr);
        r = (uint32_t)((umul(r, h) + (UINT64_C(1) << 30)) >> 31);
    }
    *e = 92 - s;
    return (r + 1u) >> 1;
}

/* v 2^-i toward zero, on the magnitude (no negative number is shifted). */
static int32_t shr_mag(int32_t v, int i)
{
    return (v >= 0) ? (int32_t)((uint32_t)v >> i) : -(int32_t)((0u - (uint32_t)v) >> i);
}

fsw_q_t fsw_qm_atan2(uint64_t y, uint64_t x)
{
    const uint64_t m = (y > x) ? y : x;
    int32_t cx, cy, z = 0;
    int k, i;
    if (m == 0u) {
        return 0;
    }
    /* the larger in [2^28, 2^29): the CORDIC gain 1.65 and the sqrt(2) of
     * the rotation keep x below 2^31 */
    k = bitlen64(m);
    if (k > 29) {
        cx = (int32_t)(x >> (k - 29));
        cy = (int32_t)(y >> (k - 29));
    } else {
        cx = (int32_t)(x << (29 - k));
        cy = (int32_t)(y << (29 - k));
    }
    for (i = 0; i < 28; ++i) {
        const int32_t dx = shr_mag(cy, i), dy = shr_mag(cx, i);
        if (cy > 0) {
            cx += dx;
            cy -= dy;
            z += ATAN_Q30[i];
        } else if (cy < 0) {
            cx -= dx;
            cy += dy;
            z -= ATAN_Q30[i];
        } else {
            break;
        }
    }
    return z;
}

int64_t fsw_qm_shift(int64_t x, int n)
{
    if (n > 62) {
        return 0;
    }
    if (n > 0) {
        return fsw_q_rshift(x, n);
    }
    if (x == 0 || n == 0) {
        return x;
    }
    if (n < -60 || x > (FSW_QM_SAT >> -n) || x < -(FSW_QM_SAT >> -n)) {
        return (x > 0) ? FSW_QM_SAT : -FSW_QM_SAT;
    }
    return x * ((int64_t)1 << -n);
}

int fsw_qm_fit30(const int64_t *v, int n)
{
    uint64_t m = 0u;
    int i, k;
    for (i = 0; i < n; ++i) {
        const uint64_t a = (v[i] < 0) ? 0u - (uint64_t)v[i] : (uint64_t)v[i];
        m = (a > m) ? a : m;
    }
    k = bitlen64(m);
    return (k > 30) ? k - 30 : 0;
}

int64_t fsw_qm_kmul(const fsw_qk_t *k, int32_t x, int fx, int fout)
{
    /* |m| < 2^24, |x| < 2^31: the product is below 2^55 */
    return fsw_qm_shift(fsw_q_smull(k->m, x), fx - fout - k->e);
}

int64_t fsw_qm_kmul64(const fsw_qk_t *k, int64_t x, int fx, int fout)
{
    const int s = fsw_qm_fit30(&x, 1);
    const int32_t xs = (int32_t)((s > 0) ? fsw_q_rshift(x, s) : x);
    return fsw_qm_shift(fsw_q_smull(k->m, xs), fx - s - fout - k->e);
}

int64_t fsw_qm_mul64(int64_t a, int fa, int32_t b, int fb, int fout)
{
    const int s = fsw_qm_fit30(&a, 1);
    const int32_t as = (int32_t)((s > 0) ? fsw_q_rshift(a, s) : a);
    return fsw_qm_shift(fsw_q_smull(as, b), fa - s + fb - fout);
}

fsw_real_t fsw_qm_to_real64(int64_t x, int f)
{
    const int s = fsw_qm_fit30(&x, 1);
    const fsw_q_t q = fsw_q_sat64((s > 0) ? fsw_q_rshift(x, s) : x);
    /* q 2^-30 (below 1, exact to the float's rounding), then 2^(30 - f + s)
     * on the exponent */
    fsw_real_t y = fsw_q_to_real(q, 30);
    const int d = 30 - f + s;
#ifdef FSW_REAL_DOUBLE
    return fsw_ldexp(y, d);
#else
    uint32_t bits;
    int e;
    if (q == 0) {
        return FSW_C(0.0);
    }
    memcpy(&bits, &y, sizeof bits);
    e = (int)((bits >> 23) & 0xFFu) + d;
    if (e <= 0) {
        return FSW_C(0.0); /* below 2^-126: the flush a subnormal gets in fsw_q_from_real */
    }
    if (e >= 0xFF) {
        e = 0xFE; /* beyond the float's range: its largest binade (no caller gets here) */
    }
    bits = (bits & 0x807FFFFFu) | ((uint32_t)e << 23);
    memcpy(&y, &bits, sizeof bits);
    return y;
#endif
}

fsw_status_t fsw_qm_from_real_block(const fsw_real_t *x, int n, fsw_q_t *q, int *f)
{
    int i, emax = 0;
    for (i = 0; i < n; ++i) {
        q[i] = 0;
    }
    *f = 0;
    for (i = 0; i < n; ++i) {
        int e;
#ifdef FSW_REAL_DOUBLE
        if (!fsw_isfinite(x[i])) {
            return FSW_ERR_INPUT;
        }
        if (x[i] == 0.0) {
            continue;
        }
        (void)fsw_frexp(x[i], &e);
        e += 2000; /* above every exponent of a zero: "none yet" stays 0 */
#else
        uint32_t bits;
        memcpy(&bits, &x[i], sizeof bits);
        e = (int)((bits >> 23) & 0xFFu);
        if (e == 0xFF) {
            return FSW_ERR_INPUT;
        }
#endif
        emax = (e > emax) ? e : emax;
    }
    if (emax == 0) {
        return FSW_ERR_RANGE;
    }
#ifdef FSW_REAL_DOUBLE
    *f = 30 - (emax - 2000);
#else
    *f = 156 - emax;
#endif
    for (i = 0; i < n; ++i) {
        (void)fsw_q_from_real(x[i], *f, &q[i]);
    }
    return FSW_OK;
}

bool fsw_qm_below(uint64_t n, int e, uint32_t m, int te)
{
    int k;
    uint32_t nn;
    int en;
    if (n == 0u) {
        return true;
    }
    k = bitlen64(n);
    nn = (uint32_t)((k > 32) ? n >> (k - 32) : n << (32 - k));
    en = e + k - 32;
    return (en != te) ? en < te : nn < m;
}

fsw_status_t fsw_qm_k(fsw_real_t x, fsw_qk_t *k)
{
    return fsw_q_decode(x, &k->m, &k->e);
}
