/* Fixed-point kernels of the attitude law (fsw_fixmath.h). */
#include "fsw_fixmath.h"

/* atan(2^-i) in Q30. */
static const int32_t ATAN_Q30[28] = {
    843314857, 497837829, 263043837, 133525159, 67021687, 33543516, 16775851, 8388437, 4194283, 2097149,
    1048576, 524288, 262144, 131072, 65536, 32768, 16384, 8192, 4096, 2048, 1024, 512, 256, 128, 64, 32, 16, 8};

static int bitlen64(uint64_t x)
{
    const uint32_t hi = (uint32_t)(x >> 32);
    return (hi != 0u) ? 32 + fsw_q_bitlen32(hi) : fsw_q_bitlen32((uint32_t)x);
}

/* v 2^-i toward zero, on the magnitude (no negative number is shifted). */
static int32_t shr_mag(int32_t v, int i)
{
    return (v >= 0) ? (int32_t)((uint32_t)v >> i) : -(int32_t)((0u - (uint32_t)v) >> i);
}

/* A non-finite component: all zero. */
static fsw_status_t refuse(fsw_q_t *q, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        q[i] = 0;
    }
    return FSW_ERR_INPUT;
}

fsw_status_t fsw_qm_from_real_block(const fsw_real_t *x, int n, fsw_q_t *q, int *f)
{
    return fsw_qm_from_real_block_bits(x, n, 30, q, f);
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

/* ---- 32-bit kernels of the attitude law (products of 16-bit operands) ---- */

/* 2^16 / sqrt(1 + i/64) - 2^15, i = 0..192 (nodes over y in [1, 4]): linear
 * interpolation between them is within 2.3e-5 of 1/sqrt (h^2/8 max |f''|). */
static const uint16_t RSQ_NODE[193] = {
    32768u, 32262u, 31767u, 31284u, 30811u, 30349u, 29896u, 29454u, 29020u, 28595u, 28179u, 27772u,
    27372u, 26980u, 26596u, 26219u, 25849u, 25486u, 25130u, 24780u, 24437u, 24099u, 23767u, 23442u,
    23121u, 22806u, 22497u, 22192u, 21893u, 21598u, 21308u, 21023u, 20742u, 20465u, 20193u, 19925u,
    19661u, 19401u, 19144u, 18892u, 18643u, 18397u, 18155u, 17917u, 17682u, 17450u, 17221u, 16995u,
    16773u, 16553u, 16336u, 16122u, 15911u, 15702u, 15497u, 15293u, 15093u, 14895u, 14699u, 14505u,
    14314u, 14126u, 13939u, 13755u, 13573u, 13393u, 13215u, 13039u, 12865u, 12694u, 12524u, 12356u,
    12189u, 12025u, 11862u, 11702u, 11542u, 11385u, 11229u, 11075u, 10923u, 10772u, 10622u, 10475u,
    10328u, 10183u, 10040u, 9898u, 9757u, 9618u, 9480u, 9344u, 9209u, 9075u, 8942u, 8811u,
    8681u, 8552u, 8424u, 8297u, 8172u, 8048u, 7925u, 7803u, 7682u, 7562u, 7443u, 7325u,
    7209u, 7093u, 6978u, 6864u, 6752u, 6640u, 6529u, 6419u, 6310u, 6202u, 6095u, 5988u,
    5883u, 5778u, 5675u, 5572u, 5470u, 5368u, 5268u, 5168u, 5069u, 4971u, 4874u, 4777u,
    4681u, 4586u, 4492u, 4398u, 4305u, 4212u, 4121u, 4030u, 3940u, 3850u, 3761u, 3673u,
    3585u, 3498u, 3411u, 3325u, 3240u, 3156u, 3072u, 2988u, 2905u, 2823u, 2741u, 2660u,
    2579u, 2499u, 2420u, 2341u, 2262u, 2185u, 2107u, 2030u, 1954u, 1878u, 1803u, 1728u,
    1653u, 1579u, 1506u, 1433u, 1360u, 1288u, 1217u, 1145u, 1075u, 1004u, 935u, 865u,
    796u, 728u, 659u, 592u, 524u, 457u, 391u, 325u, 259u, 194u, 129u, 64u,
    0u};

uint32_t fsw_qm_rsqrt16(uint32_t x, int *e)
{
    int s;
    uint32_t y, i, fr, t0, d;
    if (x == 0u) {
        *e = 0;
        return 0u;
    }
    /* y = x 2^s in [2^30, 2^32), s even: Y = y 2^-30 in [1, 4) */
    s = (32 - fsw_q_bitlen32(x)) & ~1;
    y = x << s;
    i = (y >> 24) - 64u;
    fr = (y >> 8) & 0xFFFFu;
    t0 = RSQ_NODE[i];
    d = t0 - RSQ_NODE[i + 1u]; /* <= 507: d fr < 2^25 */
    /* 1/sqrt(x) = 2^(s/2) 2^-15 / sqrt(Y) = rho 2^-(31 - s/2), rho = 2^16 / sqrt(Y) */
    *e = 31 - s / 2;
    return 32768u + t0 - ((d * fr + 0x8000u) >> 16);
}

uint32_t fsw_qm_sqrt16(uint32_t x)
{
    int s, er;
    uint32_t y, r, p;
    if (x == 0u) {
        return 0u;
    }
    s = (32 - fsw_q_bitlen32(x)) & ~1;
    y = x << s;
    r = fsw_qm_rsqrt16(y, &er); /* y normalised: rho = 2^16 / sqrt(Y) */
    /* sqrt(y) = y rho 2^-31 = (y_hi rho + (y_lo rho) 2^-16) 2^-15, each part
     * below 2^32 (y_hi rho = sqrt(Y) 2^30 <= 2^31); sqrt(x) = sqrt(y) 2^(-s/2) */
    p = (y >> 16) * r + (((y & 0xFFFFu) * r) >> 16);
    return ((p >> (14 + s / 2)) + 1u) >> 1;
}

uint32_t fsw_qm_recip16(uint32_t x, int *e)
{
    int er;
    const uint32_t r = fsw_qm_rsqrt16(x, &er);
    if (x == 0u) {
        *e = 0;
        return 0u;
    }
    /* 1/x = rho^2 2^-2er = (rho^2 2^-16) 2^-(2er - 16); rho <= 2^16 */
    *e = 2 * er - 16;
    return (r >= 65536u) ? 65536u : (r * r + 0x8000u) >> 16;
}

fsw_q_t fsw_qm_atan2_q15(fsw_q_t y, fsw_q_t x)
{
    /* (x, y) in Q29: the CORDIC gain 1.65 and the sqrt(2) of the first turn
     * stay below 2^31 */
    int32_t cx = x * 16384, cy = y * 16384, z = 0;
    int i;
    for (i = 0; i < 12; ++i) {
        const int32_t dx = shr_mag(cy, i), dy = shr_mag(cx, i);
        if (cy >= 0) {
            cx += dx;
            cy -= dy;
            z += ATAN_Q30[i];
        } else {
            cx -= dx;
            cy += dy;
            z -= ATAN_Q30[i];
        }
    }
    /* the rest, |.| <= atan(2^-11): y / x with x = K12 2^29 (the unit circle),
     * y / x in Q30 = cy 2 / K12, 2 / K12 = 2487 2^-11; |cy| < 2^19 */
    return z + fsw_q_rs32(cy * 2487, 11);
}

fsw_status_t fsw_qm_from_real_block_bits(const fsw_real_t *x, int n, int bits, fsw_q_t *q, int *f)
{
    int i, emax = 0;
    *f = 0;
    for (i = 0; i < n; ++i) {
        int e;
        q[i] = 0;
#ifdef FSW_REAL_DOUBLE
        if (!fsw_isfinite(x[i])) {
            return refuse(q, n);
        }
        if (x[i] == 0.0) {
            continue;
        }
        (void)fsw_frexp(x[i], &e);
        e += 2000; /* above every exponent of a zero: "none yet" stays 0 */
#else
        uint32_t b;
        const fsw_real_t xi = x[i]; /* a local: the 4-byte copy stays inline */
        memcpy(&b, &xi, sizeof b);
        e = (int)((b >> 23) & 0xFFu);
        if (e == 0xFF) {
            return refuse(q, n);
        }
#endif
        emax = (e > emax) ? e : emax;
    }
    if (emax == 0) {
        return FSW_ERR_RANGE;
    }
#ifdef FSW_REAL_DOUBLE
    *f = bits - (emax - 2000);
#else
    *f = 126 + bits - emax;
#endif
    for (i = 0; i < n; ++i) {
        (void)fsw_q_from_real(x[i], *f, &q[i]);
    }
    return FSW_OK;
}

fsw_real_t fsw_qm_to_real32(int32_t m, int e)
{
    /* m 2^-30 (below 2, exact to the float's rounding), then 2^(30 + e) on
     * the exponent */
    fsw_real_t y = fsw_q_to_real(m, 30);
    const int d = 30 + e;
#ifdef FSW_REAL_DOUBLE
    return fsw_ldexp(y, d);
#else
    uint32_t bits;
    int ex;
    if (m == 0) {
        return FSW_C(0.0);
    }
    memcpy(&bits, &y, sizeof bits);
    ex = (int)((bits >> 23) & 0xFFu) + d;
    if (ex <= 0) {
        return FSW_C(0.0); /* below 2^-126: the flush a subnormal gets in fsw_q_from_real */
    }
    if (ex >= 0xFF) {
        ex = 0xFE; /* beyond the float's range: its largest binade */
    }
    bits = (bits & 0x807FFFFFu) | ((uint32_t)ex << 23);
    memcpy(&y, &bits, sizeof bits);
    return y;
#endif
}

fsw_status_t fsw_qm_k15(fsw_real_t x, fsw_qk_t *k)
{
    const fsw_status_t st = fsw_q_decode(x, &k->m, &k->e);
    if (st == FSW_OK && k->m != 0) {
        /* 24 bits to 15, rounded: |m| in [2^14, 2^15] */
        k->m = (fsw_q_t)fsw_q_rshift(k->m, 9);
        k->e += 9;
    }
    return st;
}
