/* Fixed-point kernels of the attitude law (fsw_fixmath.h). */
#include "fsw_fixmath.h"

/* 1/sqrt(1 + (i + 1/2)/64) in Q31, i = 0..191 (y in [1, 4)): the seed is
 * within 3.9e-3 of the truth, 7.9e-10 after two Newton steps. */
static const uint32_t RSQRT_SEED[192] = {
    2139143874u, 2122751726u, 2106730729u, 2091067086u, 2075747707u, 2060760163u, 2046092644u, 2031733922u,
    2017673311u, 2003900636u, 1990406202u, 1977180765u, 1964215505u, 1951502003u, 1939032214u, 1926798450u,
    1914793358u, 1903009903u, 1891441346u, 1880081235u, 1868923385u, 1857961863u, 1847190978u, 1836605270u,
    1826199490u, 1815968600u, 1805907755u, 1796012296u, 1786277740u, 1776699774u, 1767274245u, 1757997150u,
    1748864636u, 1739872984u, 1731018611u, 1722298059u, 1713707990u, 1705245183u, 1696906526u, 1688689013u,
    1680589738u, 1672605894u, 1664734763u, 1656973720u, 1649320221u, 1641771805u, 1634326089u, 1626980766u,
    1619733600u, 1612582423u, 1605525136u, 1598559701u, 1591684144u, 1584896547u, 1578195052u, 1571577853u,
    1565043197u, 1558589383u, 1552214758u, 1545917715u, 1539696693u, 1533550174u, 1527476684u, 1521474788u,
    1515543090u, 1509680232u, 1503884893u, 1498155787u, 1492491662u, 1486891298u, 1481353508u, 1475877137u,
    1470461055u, 1465104167u, 1459805400u, 1454563712u, 1449378085u, 1444247527u, 1439171070u, 1434147770u,
    1429176706u, 1424256978u, 1419387709u, 1414568043u, 1409797142u, 1405074190u, 1400398389u, 1395768961u,
    1391185142u, 1386646190u, 1382151377u, 1377699992u, 1373291341u, 1368924744u, 1364599536u, 1360315069u,
    1356070705u, 1351865825u, 1347699819u, 1343572091u, 1339482060u, 1335429155u, 1331412818u, 1327432501u,
    1323487671u, 1319577802u, 1315702382u, 1311860907u, 1308052885u, 1304277832u, 1300535277u, 1296824755u,
    1293145812u, 1289498003u, 1285880891u, 1282294047u, 1278737053u, 1275209495u, 1271710972u, 1268241085u,
    1264799448u, 1261385678u, 1257999402u, 1254640252u, 1251307868u, 1248001897u, 1244721991u, 1241467811u,
    1238239020u, 1235035292u, 1231856302u, 1228701736u, 1225571280u, 1222464631u, 1219381487u, 1216321553u,
    1213284541u, 1210270165u, 1207278145u, 1204308207u, 1201360079u, 1198433497u, 1195528200u, 1192643930u,
    1189780435u, 1186937467u, 1184114781u, 1181312139u, 1178529303u, 1175766042u, 1173022127u, 1170297333u,
    1167591440u, 1164904229u, 1162235487u, 1159585004u, 1156952571u, 1154337986u, 1151741047u, 1149161556u,
    1146599320u, 1144054146u, 1141525847u, 1139014236u, 1136519130u, 1134040351u, 1131577719u, 1129131062u,
    1126700207u, 1124284984u, 1121885226u, 1119500771u, 1117131454u, 1114777118u, 1112437604u, 1110112758u,
    1107802427u, 1105506461u, 1103224711u, 1100957032u, 1098703280u, 1096463311u, 1094236988u, 1092024170u,
    1089824724u, 1087638513u, 1085465407u, 1083305275u, 1081157988u, 1079023419u, 1076901444u, 1074791939u
};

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
    r = RSQRT_SEED[(y >> 24) - 64u];
    for (i = 0; i < 2; ++i) {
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

fsw_q_t fsw_qm_atan2_unit(fsw_q_t y, fsw_q_t x)
{
    int32_t cx = x >> 1, cy = y >> 1, z = 0, t;
    int i;
    /* (x, y) / 2: the CORDIC gain 1.65 and the sqrt(2) of the first turn
     * stay below 2^31 */
    for (i = 0; i < 16; ++i) {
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
    /* the rest, |.| < atan(2^-15): y / x with x = K16 |(x, y)| / 2 = K16 2^29,
     * so y / x in Q30 is y 2 / K16 (Q30 of 1/K16 = 652032874), to 3e-14 rad */
    t = (int32_t)fsw_q_rshift(fsw_q_smull(cy, 652032874), 29);
    return z + t;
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
