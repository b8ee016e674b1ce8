/* Onboard IGRF synthesis and its interpolating tracker; formulas and
 * conventions in fsw_igrf.h. */
#include "fsw_igrf.h"
#include "fsw_field.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define IGRF_MAGIC 0x49475246u /* "IGRF" */
/* FSW_C pastes its argument: one level more lets the macro expand first. */
#define IGRF_REAL(x) FSW_C(x)
#define R_REF_M IGRF_REAL(FSW_IGRF_R_REF_M_VALUE)
/* 86400000 ms per day = 1024 x 84375: whole days without a 64-bit division. */
#define DAY_KMS 84375u

static fsw_vec3_t zero3(void)
{
    return fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
}

fsw_status_t fsw_igrf_config_default(fsw_igrf_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->degree = (uint8_t)FSW_IGRF_DEGREE_MAX;
    cfg->secular_variation = 1u;
    cfg->epoch_day = 0u;
    cfg->interval_ms = 10000u;
    cfg->earth_rot_angle0_rad = FSW_C(0.0);
    return FSW_OK;
}

fsw_status_t fsw_igrf_config_check(const fsw_igrf_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (cfg->degree < 1u || cfg->degree > (uint8_t)FSW_IGRF_DEGREE_MAX || cfg->secular_variation > 1u
        || cfg->epoch_day > FSW_IGRF_DAY_MAX || cfg->interval_ms > FSW_IGRF_INTERVAL_MS_MAX
        || !(fsw_fabs(cfg->earth_rot_angle0_rad) <= FSW_C(1.0e3))) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

uint32_t fsw_igrf_day(const fsw_igrf_config_t *cfg, fsw_time_ms_t t_ms)
{
    uint32_t day = cfg->epoch_day;
    if (cfg->secular_variation != 0u) {
        const uint64_t t_k = t_ms >> 10; /* units of 1.024 s */
        /* Beyond the cap the exact count does not matter (and may not fit 32 bits). */
        const uint32_t days = (t_k >= (uint64_t)FSW_IGRF_DAY_MAX * DAY_KMS) ? FSW_IGRF_DAY_MAX
                                                                            : (uint32_t)t_k / DAY_KMS;
        day += days;
    }
    return (day > FSW_IGRF_DAY_MAX) ? FSW_IGRF_DAY_MAX : day;
}

/* Sums of one order-m column: sum over n of (n+1) rho^(n+2) Q g, ... h (s),
 * of rho^(n+2) dQ/dt g, ... h (d) and of rho^(n+2) Q g, ... h (e). */
typedef struct {
    fsw_real_t sg, sh, dg, dh, eg, eh;
} column_t;

/* One term (n, m) of the column: the recursion from (qa, da) at n-1 and
 * (qb, db) at n-2, the result written over (qb, db), and its sums. np1 = n + 1. */
static inline void column_term(const fsw_igrf_term_t *t, fsw_real_t f, fsw_real_t tr, fsw_real_t rho,
                               fsw_real_t r2, fsw_real_t np1, fsw_real_t qa, fsw_real_t da, fsw_real_t *qb,
                               fsw_real_t *db, column_t *c)
{
    const fsw_real_t a1 = t->ka * tr;
    const fsw_real_t b1 = t->kb * r2;
    const fsw_real_t q = a1 * qa - b1 * *qb;
    const fsw_real_t d = t->ka * rho * qa + a1 * da - b1 * *db;
    const fsw_real_t g = t->g_nT + f * t->dg_nT;
    const fsw_real_t h = t->h_nT + f * t->dh_nT;
    const fsw_real_t qg = q * g, qh = q * h;
    c->eg += qg;
    c->eh += qh;
    c->sg += np1 * qg;
    c->sh += np1 * qh;
    c->dg += d * g;
    c->dh += d * h;
    *qb = q;
    *db = d;
}

/* The synthesis at an Earth-fixed position, coefficients at date fraction f
 * (0 at 2025.0, 1 at 2030.0) to degree nmax; nT. |r| checked here. */
static fsw_status_t synth(uint32_t nmax, fsw_real_t f, const fsw_vec3_t *r, fsw_vec3_t *b_nT)
{
    const fsw_igrf_term_t *t = fsw_igrf_table;
    fsw_real_t rn, inv, ux, uy, uz, rho, tr, r2, seed;
    fsw_real_t s = FSW_C(0.0), gx = FSW_C(0.0), gy = FSW_C(0.0), gz = FSW_C(0.0);
    fsw_real_t c = FSW_C(1.0), sn = FSW_C(0.0); /* C_m, S_m: (Re, Im) (ux + i uy)^m */
    fsw_real_t ud;
    uint32_t m;
    if (!fsw_vec3_isfinite(r)) {
        return FSW_ERR_INPUT;
    }
    rn = fsw_vec3_norm(r);
    if (!(rn >= FSW_ORBIT_R_MIN_M && rn <= FSW_ORBIT_R_MAX_M)) {
        return FSW_ERR_INPUT;
    }
    inv = FSW_C(1.0) / rn;
    ux = r->v[0] * inv;
    uy = r->v[1] * inv;
    uz = r->v[2] * inv;
    rho = R_REF_M * inv; /* in [0.064, 1.062] */
    tr = uz * rho;
    r2 = rho * rho;
    seed = r2; /* rho^(m+2) Q_mm, m = 0 */
    for (m = 0u; m <= nmax; ++m) {
        /* The column of order m: (q1, d1), (q2, d2) = rho^(n+2) Q_nm and its
         * t-derivative at the two previous degrees. */
        fsw_real_t q1 = seed, q2 = FSW_C(0.0), d1 = FSW_C(0.0), d2 = FSW_C(0.0);
        fsw_real_t cp = FSW_C(0.0), sp = FSW_C(0.0); /* C_m-1, S_m-1 */
        column_t col = {FSW_C(0.0), FSW_C(0.0), FSW_C(0.0), FSW_C(0.0), FSW_C(0.0), FSW_C(0.0)};
        fsw_real_t np1;
        uint32_t n;
        if (m > 0u) {
            /* The diagonal term: Q_mm from Q_m-1,m-1, no t-dependence. */
            const fsw_real_t g = t->g_nT + f * t->dg_nT;
            const fsw_real_t h = t->h_nT + f * t->dh_nT;
            cp = c;
            sp = sn;
            c = cp * ux - sp * uy;
            sn = sp * ux + cp * uy;
            seed *= rho * t->ka;
            q1 = seed;
            np1 = (fsw_real_t)(m + 1u);
            col.eg = q1 * g;
            col.eh = q1 * h;
            col.sg = np1 * col.eg;
            col.sh = np1 * col.eh;
            ++t;
            n = m + 1u;
        } else {
            n = 1u;
        }
        np1 = (fsw_real_t)(n + 1u);
        /* Two degrees per pass, the pairs trading places, so no value is copied. */
        for (; n + 1u <= nmax; n += 2u, t += 2) {
            column_term(&t[0], f, tr, rho, r2, np1, q1, d1, &q2, &d2, &col);
            column_term(&t[1], f, tr, rho, r2, np1 + FSW_C(1.0), q2, d2, &q1, &d1, &col);
            np1 += FSW_C(2.0);
        }
        if (n <= nmax) {
            column_term(t, f, tr, rho, r2, np1, q1, d1, &q2, &d2, &col);
            ++t;
        }
        t += (uint32_t)FSW_IGRF_DEGREE_MAX - nmax; /* the column's terms above nmax */
        s += c * col.sg + sn * col.sh;
        gz += c * col.dg + sn * col.dh;
        if (m > 0u) {
            const fsw_real_t fm = (fsw_real_t)m;
            gx += fm * (cp * col.eg + sp * col.eh);
            gy += fm * (cp * col.eh - sp * col.eg);
        }
    }
    /* B = (s + u.G) u - G */
    ud = s + ux * gx + uy * gy + uz * gz;
    b_nT->v[0] = ud * ux - gx;
    b_nT->v[1] = ud * uy - gy;
    b_nT->v[2] = ud * uz - gz;
    return FSW_OK;
}

static fsw_real_t date_fraction(const fsw_igrf_config_t *cfg, fsw_time_ms_t t_ms)
{
    return (fsw_real_t)fsw_igrf_day(cfg, t_ms) * (FSW_C(1.0) / (fsw_real_t)FSW_IGRF_TABLE_SPAN_DAYS);
}

fsw_status_t fsw_igrf_ecef(const fsw_igrf_config_t *cfg, const fsw_vec3_t *r_ecef_m, fsw_time_ms_t t_ms,
                           fsw_vec3_t *b_ecef_T)
{
    fsw_vec3_t b;
    fsw_status_t st;
    if (cfg == 0 || r_ecef_m == 0 || b_ecef_T == 0) {
        return FSW_ERR_NULL;
    }
    *b_ecef_T = zero3();
    if (fsw_igrf_config_check(cfg) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    st = synth(cfg->degree, date_fraction(cfg, t_ms), r_ecef_m, &b);
    if (st == FSW_OK) {
        *b_ecef_T = fsw_vec3_scale(&b, FSW_C(1.0e-9));
    }
    return st;
}

/* ECI in and out, the Earth turned by the fixed-point angle of t_ms; cfg checked. */
static fsw_status_t eci_at(const fsw_igrf_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_time_ms_t t_ms,
                           fsw_vec3_t *b_eci_T)
{
    const fsw_real_t theta = fsw_field_earth_angle_of(cfg->earth_rot_angle0_rad, t_ms);
    const fsw_real_t c = fsw_cos(theta), sn = fsw_sin(theta);
    fsw_vec3_t x, b;
    fsw_status_t st;
    /* ECI -> Earth-fixed: Rz(-theta). */
    x = fsw_vec3(c * r_eci_m->v[0] + sn * r_eci_m->v[1], c * r_eci_m->v[1] - sn * r_eci_m->v[0], r_eci_m->v[2]);
    st = synth(cfg->degree, date_fraction(cfg, t_ms), &x, &b);
    if (st != FSW_OK) {
        return st;
    }
    /* Earth-fixed -> ECI: Rz(theta), nT -> T. */
    *b_eci_T = fsw_vec3(FSW_C(1.0e-9) * (c * b.v[0] - sn * b.v[1]), FSW_C(1.0e-9) * (sn * b.v[0] + c * b.v[1]),
                        FSW_C(1.0e-9) * b.v[2]);
    return FSW_OK;
}

fsw_status_t fsw_igrf_eci_at(const fsw_igrf_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_time_ms_t t_ms,
                             fsw_vec3_t *b_eci_T)
{
    fsw_status_t st;
    if (cfg == 0 || r_eci_m == 0 || b_eci_T == 0) {
        return FSW_ERR_NULL;
    }
    *b_eci_T = zero3();
    if (fsw_igrf_config_check(cfg) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    if (!fsw_vec3_isfinite(r_eci_m)) {
        return FSW_ERR_INPUT;
    }
    st = eci_at(cfg, r_eci_m, t_ms, b_eci_T);
    if (st != FSW_OK) {
        *b_eci_T = zero3();
    }
    return st;
}

fsw_status_t fsw_igrf_init(fsw_igrf_state_t *s, const fsw_igrf_config_t *cfg)
{
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    s->magic = 0u;
    s->seg_ok = false;
    s->seg_end_ok = false;
    s->seg_t0_ms = 0u;
    s->seg_b0_T = zero3();
    s->seg_b1_T = zero3();
    s->syntheses = 0u;
    s->inv_interval_ms = FSW_C(0.0);
    if (fsw_igrf_config_check(cfg) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    s->cfg = *cfg;
    if (cfg->interval_ms > 0u) {
        s->inv_interval_ms = FSW_C(1.0) / (fsw_real_t)cfg->interval_ms;
    }
    s->magic = IGRF_MAGIC;
    return FSW_OK;
}

fsw_status_t fsw_igrf_reset(fsw_igrf_state_t *s)
{
    if (s == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != IGRF_MAGIC) {
        return FSW_ERR_CONFIG;
    }
    s->seg_ok = false;
    return FSW_OK;
}

static bool rv_ok(const fsw_vec3_t *r, const fsw_vec3_t *v)
{
    fsw_real_t rn, vn;
    if (!fsw_vec3_isfinite(r) || !fsw_vec3_isfinite(v)) {
        return false;
    }
    rn = fsw_vec3_norm(r);
    vn = fsw_vec3_norm(v);
    return rn >= FSW_ORBIT_R_MIN_M && rn <= FSW_ORBIT_R_MAX_M && vn >= FSW_ORBIT_V_MIN_M_S
           && vn <= FSW_ORBIT_V_MAX_M_S;
}

/* Lagrange f, g series (two-body, to tau^4), r and v valid. In units where
 * every intermediate is of order one or a plain LEO number: u = mu/r^3 ~ 1e-6. */
static fsw_vec3_t predict(const fsw_vec3_t *r, const fsw_vec3_t *v, fsw_real_t tau)
{
    const fsw_real_t r2 = fsw_vec3_dot(r, r);
    const fsw_real_t inv_r2 = FSW_C(1.0) / r2;
    const fsw_real_t rn = fsw_sqrt(r2);
    /* mu / r^3 formed in km (mu = 3.986e5 km^3/s^2) so that r^3 stays far below the float limit. */
    const fsw_real_t rk = rn * FSW_C(1.0e-3);
    const fsw_real_t u = (FSW_MU_EARTH_M3_S2 * FSW_C(1.0e-9)) / (rk * rk * rk);
    const fsw_real_t p = fsw_vec3_dot(r, v) * inv_r2;
    const fsw_real_t q = fsw_vec3_dot(v, v) * inv_r2 - u;
    const fsw_real_t t2 = tau * tau;
    const fsw_real_t ff = FSW_C(1.0) - FSW_C(0.5) * u * t2 + FSW_C(0.5) * u * p * t2 * tau
                          + (u / FSW_C(24.0)) * (FSW_C(3.0) * q - FSW_C(15.0) * p * p + u) * t2 * t2;
    const fsw_real_t gg = tau - (u / FSW_C(6.0)) * t2 * tau + FSW_C(0.25) * u * p * t2 * t2;
    fsw_vec3_t out;
    int i;
    for (i = 0; i < 3; ++i) {
        out.v[i] = ff * r->v[i] + gg * v->v[i];
    }
    return out;
}

fsw_status_t fsw_igrf_predict(const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s, fsw_real_t tau_s,
                              fsw_vec3_t *r_out_m)
{
    if (r_eci_m == 0 || v_eci_m_s == 0 || r_out_m == 0) {
        return FSW_ERR_NULL;
    }
    *r_out_m = *r_eci_m;
    if (!rv_ok(r_eci_m, v_eci_m_s)
        || !(tau_s >= FSW_C(0.0) && tau_s <= (fsw_real_t)FSW_IGRF_INTERVAL_MS_MAX * FSW_C(1.0e-3))) {
        return FSW_ERR_INPUT;
    }
    *r_out_m = predict(r_eci_m, v_eci_m_s, tau_s);
    return FSW_OK;
}

/* The segment's end at t1_ms from (r, v) at t_ms <= t1_ms; the start value if
 * the predicted position is refused. */
static void segment_end(fsw_igrf_state_t *s, const fsw_vec3_t *r, const fsw_vec3_t *v, fsw_time_ms_t t_ms,
                        fsw_time_ms_t t1_ms)
{
    const fsw_vec3_t r1 = predict(r, v, (fsw_real_t)(uint32_t)(t1_ms - t_ms) * FSW_C(1.0e-3));
    ++s->syntheses;
    if (eci_at(&s->cfg, &r1, t1_ms, &s->seg_b1_T) != FSW_OK) {
        s->seg_b1_T = s->seg_b0_T;
    }
}

fsw_status_t fsw_igrf_track(fsw_igrf_state_t *s, const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s,
                            fsw_time_ms_t t_ms, fsw_vec3_t *b_eci_T)
{
    uint32_t len;
    fsw_real_t w;
    int i;
    if (s == 0 || r_eci_m == 0 || v_eci_m_s == 0 || b_eci_T == 0) {
        return FSW_ERR_NULL;
    }
    *b_eci_T = zero3();
    if (s->magic != IGRF_MAGIC) {
        return FSW_ERR_CONFIG;
    }
    if (!rv_ok(r_eci_m, v_eci_m_s) || t_ms > FSW_TIME_MS_MAX) {
        return FSW_ERR_INPUT;
    }
    len = s->cfg.interval_ms;
    if (len == 0u) {
        ++s->syntheses;
        return eci_at(&s->cfg, r_eci_m, t_ms, b_eci_T);
    }
    if (s->seg_ok && t_ms >= s->seg_t0_ms && t_ms - s->seg_t0_ms < (uint64_t)len) {
        /* Inside the segment: its end, if the cycle that started it left it. */
        if (!s->seg_end_ok) {
            segment_end(s, r_eci_m, v_eci_m_s, t_ms, s->seg_t0_ms + len);
            s->seg_end_ok = true;
        }
    } else if (s->seg_ok && s->seg_end_ok && t_ms >= s->seg_t0_ms && t_ms - s->seg_t0_ms < 2u * (uint64_t)len) {
        /* The next segment, from the end of this one. */
        s->seg_t0_ms += len;
        s->seg_b0_T = s->seg_b1_T;
        segment_end(s, r_eci_m, v_eci_m_s, t_ms, s->seg_t0_ms + len);
    } else {
        /* A new segment from here (first call, time went back, a gap): its
         * start now, its end on the next call, one synthesis each. */
        ++s->syntheses;
        if (eci_at(&s->cfg, r_eci_m, t_ms, &s->seg_b0_T) != FSW_OK) {
            s->seg_ok = false;
            return FSW_ERR_INPUT;
        }
        s->seg_t0_ms = t_ms;
        s->seg_ok = true;
        s->seg_end_ok = false;
        *b_eci_T = s->seg_b0_T;
        return FSW_OK;
    }
    w = (fsw_real_t)(uint32_t)(t_ms - s->seg_t0_ms) * s->inv_interval_ms;
    for (i = 0; i < 3; ++i) {
        b_eci_T->v[i] = s->seg_b0_T.v[i] + w * (s->seg_b1_T.v[i] - s->seg_b0_T.v[i]);
    }
    return FSW_OK;
}

fsw_status_t fsw_igrf_track_orb(fsw_igrf_state_t *s, const fsw_orbit_frame_t *orbit, const fsw_vec3_t *v_eci_m_s,
                                fsw_time_ms_t t_ms, fsw_vec3_t *b_orb_T)
{
    fsw_vec3_t b_eci;
    fsw_status_t st;
    if (s == 0 || orbit == 0 || v_eci_m_s == 0 || b_orb_T == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_igrf_track(s, &orbit->r_eci_m, v_eci_m_s, t_ms, &b_eci);
    if (st != FSW_OK) {
        *b_orb_T = zero3();
        return st;
    }
    *b_orb_T = fsw_mat3_mul_vec(&orbit->A_orb_eci, &b_eci);
    return FSW_OK;
}

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_igrf_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM("igrf_degree", FSW_PARAM_U8, fsw_igrf_config_t, degree, FSW_C(1.0), (fsw_real_t)FSW_IGRF_DEGREE_MAX),
    FSW_PARAM_U8("igrf_secular_variation", fsw_igrf_config_t, secular_variation, 0.0, 1.0),
    FSW_PARAM("igrf_epoch_day", FSW_PARAM_U16, fsw_igrf_config_t, epoch_day, FSW_C(0.0), (fsw_real_t)FSW_IGRF_DAY_MAX),
    FSW_PARAM("igrf_interval_ms", FSW_PARAM_U32, fsw_igrf_config_t, interval_ms, FSW_C(0.0), (fsw_real_t)FSW_IGRF_INTERVAL_MS_MAX)
};

const fsw_param_table_t fsw_igrf_params = FSW_PARAM_TABLE(PARAMS);
